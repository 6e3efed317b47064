"""Nussbaum gain functions (Definition 1 of the paper).

A Nussbaum function N satisfies limsup_{s->inf} (1/s) int_0^s N = +inf and
liminf_{s->inf} (1/s) int_0^s N = -inf. A new one is one class::

    @njit(cache=True)
    def my_compiled(k, c):           # (N(k), N'(k)); c is ``parameter`` (0.0 unless overridden)
        return ..., ...

    @dataclass(frozen=True)
    class MyNussbaum(Nussbaum, key="mine"):
        compiled = my_compiled
        formula = "..."
        def value_and_derivative(self, kappa): ...   # the same in NumPy

Defining it registers it: scenario files (``nussbaum = "mine"``), sweeps and the simulator find
it. Its integer ``code`` is assigned by the registry; the simulator compiles a dispatch over the
functions a run's controllers hold and hands it to the kernels as ``env.nussbaum``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from ..registry import NUSSBAUM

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
    """Base class of Nussbaum functions; see the module docstring for a new one."""

    key: ClassVar[str] = ""
    code: ClassVar[int] = -1
    compiled: ClassVar[Callable]
    formula: ClassVar[str] = ""

    def __init_subclass__(cls, key: str | None = None, **kwargs):
        super().__init_subclass__(**kwargs)
        if key is not None:
            if not callable(cls.__dict__.get("compiled")):
                raise TypeError(f"{cls.__name__}: a registered Nussbaum function needs a compiled (k, c) function")
            cls.compiled = staticmethod(cls.__dict__["compiled"])
            cls.key = key
            cls.code = NUSSBAUM.add(key, cls)

    @property
    def parameter(self) -> float:
        """The constant c handed to ``compiled(k, c)`` (0.0 unless a subclass needs one)."""
        return 0.0

    def describe(self) -> dict:
        """The scenario-file form: ``{"type": key}`` plus any fields."""
        from dataclasses import fields, is_dataclass

        extra: dict[str, object] = {}
        if is_dataclass(self):
            extra = {f.name: getattr(self, f.name) for f in fields(self)}
        return {"type": self.key, **extra}

    def __call__(self, kappa) -> np.ndarray:
        """N(kappa)."""
        return self.value_and_derivative(kappa)[0]

    def derivative(self, kappa) -> np.ndarray:
        """dN/dkappa."""
        return self.value_and_derivative(kappa)[1]

    def value_and_derivative(self, kappa) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError


@njit(cache=True)
def kappa2cos(k, c):
    """(N, N') of k^2 cos k."""
    co = math.cos(k)
    s = math.sin(k)
    return k * k * co, 2.0 * k * co - k * k * s


@njit(cache=True)
def kappa2sin(k, c):
    """(N, N') of k^2 sin k."""
    co = math.cos(k)
    s = math.sin(k)
    return k * k * s, 2.0 * k * s + k * k * co


@njit(cache=True)
def expcos(k, c):
    """(N, N') of exp(k^2) cos(pi k / 2)."""
    e = math.exp(k * k)
    co = math.cos(0.5 * math.pi * k)
    s = math.sin(0.5 * math.pi * k)
    return e * co, e * (2.0 * k * co - 0.5 * math.pi * s)


@njit(cache=True)
def kappacossqrt(k, c):
    """(N, N') of k cos sqrt|k|."""
    r = math.sqrt(abs(k))
    return k * math.cos(r), math.cos(r) - 0.5 * r * math.sin(r)


@njit(cache=True)
def fixed(k, c):
    """The constant gain c = -direction of FixedGain."""
    return c, 0.0


@dataclass(frozen=True)
class KappaSquaredCos(Nussbaum, key="kappa2cos"):
    """N(k) = k^2 cos(k), the paper's choice."""

    compiled = kappa2cos
    formula = "κ² cos κ"

    def value_and_derivative(self, kappa):
        k = np.asarray(kappa, dtype=float)
        return k * k * np.cos(k), 2 * k * np.cos(k) - k * k * np.sin(k)


@dataclass(frozen=True)
class KappaSquaredSin(Nussbaum, key="kappa2sin"):
    """N(k) = k^2 sin(k)."""

    compiled = kappa2sin
    formula = "κ² sin κ"

    def value_and_derivative(self, kappa):
        k = np.asarray(kappa, dtype=float)
        return k * k * np.sin(k), 2 * k * np.sin(k) + k * k * np.cos(k)


@dataclass(frozen=True)
class ExpSquaredCos(Nussbaum, key="expcos"):
    """N(k) = exp(k^2) cos(pi k / 2); it overflows float64 beyond |k| of about 26."""

    compiled = expcos
    formula = "exp(κ²) cos(πκ/2)"

    def value_and_derivative(self, kappa):
        k = np.asarray(kappa, dtype=float)
        e = np.exp(k * k)
        c, s = np.cos(np.pi * k / 2), np.sin(np.pi * k / 2)
        return e * c, e * (2 * k * c - np.pi / 2 * s)


@dataclass(frozen=True)
class KappaCosSqrt(Nussbaum, key="kappacossqrt"):
    """N(k) = k cos(sqrt|k|)."""

    compiled = kappacossqrt
    formula = "κ cos √|κ|"

    def value_and_derivative(self, kappa):
        k = np.asarray(kappa, dtype=float)
        r = np.sqrt(np.abs(k))
        # d/dk sqrt|k| = sign(k) / (2 r); k * sign(k) = |k| = r^2, so the product stays finite at 0.
        return k * np.cos(r), np.cos(r) - 0.5 * r * np.sin(r)


@dataclass(frozen=True)
class FixedGain(Nussbaum, key="fixed"):
    """Not a Nussbaum function: the constant gain N = -direction of an assumed control direction.

    With ``direction`` = sign(a) the laws of Scheme 1 become negative feedback (alpha = -s1,
    u = -s2), the known-direction design; with the wrong sign they become positive feedback.
    It exists as a baseline that shows what the Nussbaum gain buys.
    """

    direction: int = 1
    compiled = fixed

    def __post_init__(self) -> None:
        if self.direction not in (1, -1):
            raise ValueError(f"direction: must be +1 or -1, got {self.direction!r}")

    @property
    def parameter(self) -> float:
        return -float(self.direction)

    @property
    def formula(self) -> str:  # type: ignore[override]
        return f"N = {-self.direction:+d} (assumed direction {self.direction:+d})"

    def value_and_derivative(self, kappa):
        k = np.asarray(kappa, dtype=float)
        return np.full_like(k, -float(self.direction)), np.zeros_like(k)


def nussbaum(name: str = "kappa2cos") -> Nussbaum:
    """A registered Nussbaum function by key.

    Parameters
    ----------
    name : str
        ``kappa2cos``, ``kappa2sin``, ``expcos``, ``kappacossqrt`` or the key of one you defined.
    """
    if name not in NUSSBAUM or name == "fixed":
        choices = [k for k in NUSSBAUM if k != "fixed"]
        raise ValueError(f"nussbaum: unknown function {name!r}; choose one of {', '.join(choices)}")
    return NUSSBAUM.get(name)()
