"""Leader trajectories x_d(t) with their first and second derivatives.

Every leader is one form: a polynomial plus a sum of sinusoids,

    x_d(t) = sum_k c_k t^k + sum_m A_m sin(w_m t + p_m),

so that the compiled simulator evaluates any of them without a Python call.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_float_array
from ..params import Param
from ..registry import LEADERS, form

__all__ = ["Leader"]


@dataclass(frozen=True, eq=False)
class Leader:
    """Leader trajectory: polynomial ``coefficients`` (ascending powers) plus sinusoids.

    Parameters
    ----------
    coefficients : array_like
        c_0, c_1, ... of the polynomial part (may be empty).
    amplitudes, frequencies, phases : array_like
        A_m, w_m (rad/s) and p_m (rad) of the sinusoids; equal lengths.
    """

    coefficients: np.ndarray = ()
    amplitudes: np.ndarray = ()
    frequencies: np.ndarray = ()
    phases: np.ndarray = ()

    def __post_init__(self) -> None:
        for name in ("coefficients", "amplitudes", "frequencies", "phases"):
            arr = as_float_array(name, getattr(self, name)).reshape(-1)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        m = self.amplitudes.size
        for name in ("frequencies", "phases"):
            if getattr(self, name).size != m:
                raise ValueError(f"{name}: expected one per amplitude ({m}), got {getattr(self, name).size}")

    @classmethod
    @form(LEADERS, "sinusoid", frequency=Param("number", positive=True))
    def sinusoid(
        cls, offset: float = 0.0, amplitude: float = 1.0, frequency: float = 1.0, phase: float = 0.0
    ) -> Leader:
        """x_d = offset + amplitude sin(frequency t + phase); the paper's is ``sinusoid(0.2, 0.5)``."""
        return cls([offset], [amplitude], [frequency], [phase])

    @classmethod
    @form(LEADERS, "constant")
    def constant(cls, value: float) -> Leader:
        """x_d = value."""
        return cls([value])

    @classmethod
    @form(LEADERS, "polynomial", coefficients=Param("numbers"))
    def polynomial(cls, coefficients) -> Leader:
        """x_d = sum_k coefficients[k] t^k."""
        return cls(coefficients)

    @classmethod
    @form(
        LEADERS,
        "sum_of_sinusoids",
        amplitudes=Param("numbers"),
        frequencies=Param("numbers", positive=True),
        phases=Param("numbers"),
    )
    def sum_of_sinusoids(cls, amplitudes, frequencies, phases=None, offset: float = 0.0) -> Leader:
        """x_d = offset + sum_m amplitudes[m] sin(frequencies[m] t + phases[m])."""
        amplitudes = np.atleast_1d(amplitudes)
        phases = np.zeros(amplitudes.size) if phases is None else phases
        return cls([offset], amplitudes, frequencies, phases)

    def packed(self) -> np.ndarray:
        """Flat array for the compiled evaluator: [n_poly, c..., n_sin, A..., w..., p...]."""
        return np.concatenate(
            [
                [self.coefficients.size],
                self.coefficients,
                [self.amplitudes.size],
                self.amplitudes,
                self.frequencies,
                self.phases,
            ]
        )

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return (x_d, x_d', x_d'') at times ``t``."""
        t = np.asarray(t, dtype=np.float64)
        pos = np.zeros_like(t)
        vel = np.zeros_like(t)
        acc = np.zeros_like(t)
        for k, c in enumerate(self.coefficients):
            pos = pos + c * t**k
            if k >= 1:
                vel = vel + k * c * t ** (k - 1)
            if k >= 2:
                acc = acc + k * (k - 1) * c * t ** (k - 2)
        for a, w, p in zip(self.amplitudes, self.frequencies, self.phases, strict=True):
            pos = pos + a * np.sin(w * t + p)
            vel = vel + a * w * np.cos(w * t + p)
            acc = acc - a * w * w * np.sin(w * t + p)
        return pos, vel, acc
