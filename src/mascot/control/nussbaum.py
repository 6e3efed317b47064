"""Nussbaum gain functions (Definition 1 of the paper).

A Nussbaum function N satisfies limsup_{s->inf} (1/s) int_0^s N = +inf and
liminf_{s->inf} (1/s) int_0^s N = -inf. Each class here carries an integer ``code`` that the
compiled simulator dispatches on, a NumPy evaluation and its derivative (needed by exact
alpha-dot).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "Nussbaum",
    "KappaSquaredCos",
    "KappaSquaredSin",
    "ExpSquaredCos",
    "KappaCosSqrt",
    "FixedGain",
    "nussbaum",
]


class Nussbaum:
    """Base class of Nussbaum functions; subclasses set ``code`` and ``formula``."""

    code: int = -1
    formula: str = ""

    def __call__(self, kappa) -> np.ndarray:
        """N(kappa)."""
        return self.value_and_derivative(kappa)[0]

    def derivative(self, kappa) -> np.ndarray:
        """dN/dkappa."""
        return self.value_and_derivative(kappa)[1]

    def value_and_derivative(self, kappa) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError


@dataclass(frozen=True)
class KappaSquaredCos(Nussbaum):
    """N(k) = k^2 cos(k), the paper's choice."""

    code = 0
    formula = "κ² cos κ"

    def value_and_derivative(self, kappa):
        k = np.asarray(kappa, dtype=float)
        return k * k * np.cos(k), 2 * k * np.cos(k) - k * k * np.sin(k)


@dataclass(frozen=True)
class KappaSquaredSin(Nussbaum):
    """N(k) = k^2 sin(k)."""

    code = 1
    formula = "κ² sin κ"

    def value_and_derivative(self, kappa):
        k = np.asarray(kappa, dtype=float)
        return k * k * np.sin(k), 2 * k * np.sin(k) + k * k * np.cos(k)


@dataclass(frozen=True)
class ExpSquaredCos(Nussbaum):
    """N(k) = exp(k^2) cos(pi k / 2); it overflows float64 beyond |k| of about 26."""

    code = 2
    formula = "exp(κ²) cos(πκ/2)"

    def value_and_derivative(self, kappa):
        k = np.asarray(kappa, dtype=float)
        e = np.exp(k * k)
        c, s = np.cos(np.pi * k / 2), np.sin(np.pi * k / 2)
        return e * c, e * (2 * k * c - np.pi / 2 * s)


@dataclass(frozen=True)
class KappaCosSqrt(Nussbaum):
    """N(k) = k cos(sqrt|k|)."""

    code = 3
    formula = "κ cos √|κ|"

    def value_and_derivative(self, kappa):
        k = np.asarray(kappa, dtype=float)
        r = np.sqrt(np.abs(k))
        # d/dk sqrt|k| = sign(k) / (2 r); k * sign(k) = |k| = r^2, so the product stays finite at 0.
        return k * np.cos(r), np.cos(r) - 0.5 * r * np.sin(r)


@dataclass(frozen=True)
class FixedGain(Nussbaum):
    """Not a Nussbaum function: the constant gain N = -direction of an assumed control direction.

    With ``direction`` = sign(a) the laws of Scheme 1 become negative feedback (alpha = -s1,
    u = -s2), the known-direction design; with the wrong sign they become positive feedback.
    It exists as a baseline that shows what the Nussbaum gain buys.
    """

    direction: int = 1

    def __post_init__(self) -> None:
        if self.direction not in (1, -1):
            raise ValueError(f"direction: must be +1 or -1, got {self.direction!r}")

    @property
    def code(self) -> int:  # type: ignore[override]
        return 4 if self.direction == 1 else 5

    @property
    def formula(self) -> str:  # type: ignore[override]
        return f"N = {-self.direction:+d} (assumed direction {self.direction:+d})"

    def value_and_derivative(self, kappa):
        k = np.asarray(kappa, dtype=float)
        return np.full_like(k, -float(self.direction)), np.zeros_like(k)


_BY_NAME = {
    "kappa2cos": KappaSquaredCos,
    "kappa2sin": KappaSquaredSin,
    "expcos": ExpSquaredCos,
    "kappacossqrt": KappaCosSqrt,
}


def nussbaum(name: str = "kappa2cos") -> Nussbaum:
    """Return a Nussbaum function by name: ``kappa2cos``, ``kappa2sin``, ``expcos``, ``kappacossqrt``."""
    if name not in _BY_NAME:
        raise ValueError(f"nussbaum: unknown function {name!r}; choose one of {', '.join(_BY_NAME)}")
    return _BY_NAME[name]()
