"""Actuator models uF = A(u): the dead-zone fault of eq. (2) and a fault-free actuator.

Every actuator here is piecewise linear in u: on piece p, uF = slope_p u + offset_p, with the
pieces separated by increasing break points. The exact alpha-dot solve of Scheme 1 uses that
form directly (one linear equation per piece), so any fault written this way works with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import finite_scalar

__all__ = ["Actuator", "NoFault", "DeadZone"]


class Actuator:
    """Base class: a piecewise-linear map from the commanded u to the applied uF."""

    def pieces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return (breaks, slopes, offsets) with ``len(slopes) == len(breaks) + 1``."""
        raise NotImplementedError

    def __call__(self, u) -> np.ndarray:
        """Apply the actuator to ``u`` (array_like)."""
        u = np.asarray(u, dtype=np.float64)
        breaks, slopes, offsets = self.pieces()
        piece = np.searchsorted(breaks, u, side="right")
        return slopes[piece] * u + offsets[piece]


@dataclass(frozen=True)
class NoFault(Actuator):
    """uF = u."""

    def pieces(self):
        return np.empty(0), np.array([1.0]), np.array([0.0])


@dataclass(frozen=True)
class DeadZone(Actuator):
    """Dead-zone of eq. (2): slope ``omega`` > 0, break points ``b_left``, ``b_right`` > 0.

    uF = omega (u - b_right) for u >= b_right, 0 for -b_left < u < b_right,
    omega (u + b_left) for u <= -b_left.
    """

    omega: float
    b_right: float
    b_left: float

    def __post_init__(self) -> None:
        finite_scalar("omega", self.omega, positive_only=True)
        finite_scalar("b_right", self.b_right, positive_only=True)
        finite_scalar("b_left", self.b_left, positive_only=True)

    def pieces(self):
        w = float(self.omega)
        return (
            np.array([-self.b_left, self.b_right], dtype=float),
            np.array([w, 0.0, w]),
            np.array([w * self.b_left, 0.0, -w * self.b_right]),
        )

    def decomposition(self, u) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (3)-(4): return (omega u, phi) with uF = omega u + phi, |phi| bounded."""
        u = np.asarray(u, dtype=np.float64)
        linear = self.omega * u
        return linear, self(u) - linear
