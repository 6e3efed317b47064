"""Follower dynamics of eq. (1) with the actuator of eq. (2), stacked over agents.

    x_i' = a1_i v_i + f(x, v)_i + delta1(t)_i
    v_i' = a2_i uF_i + g(x, v)_i + delta2(t)_i

``f`` and ``g`` are array functions: they take the stacked positions and velocities (shape (n,))
and return shape (n,) (or a scalar, broadcast to every agent); ``delta1`` and ``delta2`` take the
time t. Heterogeneous agents are written inside these functions (for example with a per-agent
parameter array). They must be numba-compilable: NumPy ufuncs and the ``math`` module.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._validation import per_agent

__all__ = ["Agents", "zero_drift", "zero_disturbance"]


def zero_drift(x, v):
    """f = 0 or g = 0."""
    return np.zeros_like(x)


def zero_disturbance(t):
    """delta = 0."""
    return 0.0


@dataclass(frozen=True, eq=False)
class Agents:
    """n followers with signed input gains and unknown drift and disturbance terms.

    Parameters
    ----------
    a1, a2 : float or array_like, shape (n,)
        Nonzero input gains of the two layers; either sign (the unknown control direction).
    x0, v0 : array_like, shape (n,)
        Initial positions and velocities; their length sets n.
    f, g : callable ``(x, v) -> array``
        Drift terms of the two layers.
    delta1, delta2 : callable ``t -> array or float``
        Bounded disturbances.
    """

    x0: np.ndarray
    v0: np.ndarray
    a1: np.ndarray
    a2: np.ndarray
    f: Callable = zero_drift
    g: Callable = zero_drift
    delta1: Callable = zero_disturbance
    delta2: Callable = zero_disturbance

    def __post_init__(self) -> None:
        n = int(np.size(self.x0))
        if n == 0:
            raise ValueError("x0: at least one agent is needed")
        object.__setattr__(self, "x0", per_agent("x0", self.x0, n))
        for name in ("v0", "a1", "a2"):
            object.__setattr__(self, name, per_agent(name, getattr(self, name), n))
        for name in ("a1", "a2"):
            gains = getattr(self, name)
            if np.any(gains == 0):
                zero = ", ".join(str(i + 1) for i in np.flatnonzero(gains == 0))
                raise ValueError(f"{name}: input gains must be nonzero (agent(s) {zero} have 0)")
        for name in ("f", "g", "delta1", "delta2"):
            if not callable(getattr(self, name)):
                raise TypeError(f"{name}: expected a callable, got {getattr(self, name)!r}")
        self._check_outputs()

    @property
    def n(self) -> int:
        """Number of followers."""
        return self.x0.size

    def _check_outputs(self) -> None:
        x, v = np.array(self.x0), np.array(self.v0)
        for name, call in (
            ("f", lambda: self.f(x, v)),
            ("g", lambda: self.g(x, v)),
            ("delta1", lambda: self.delta1(0.0)),
            ("delta2", lambda: self.delta2(0.0)),
        ):
            try:
                out = np.asarray(call(), dtype=float)
            except Exception as exc:  # a user function: report which one failed and why
                raise ValueError(f"{name}: calling it at the initial state failed: {exc!r}") from exc
            if out.shape not in ((), (self.n,)):
                raise ValueError(f"{name}: must return a scalar or shape ({self.n},), got shape {out.shape}")
            if not np.all(np.isfinite(out)):
                raise ValueError(f"{name}: returned a non-finite value at the initial state")
