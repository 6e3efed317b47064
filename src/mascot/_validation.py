"""Input checks shared by the problem and controller objects.

Every check raises ``ValueError`` (or ``TypeError``) whose message starts with the name of the
field, so that a wrong input is reported where it enters, never deep inside NumPy or numba.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def as_float_array(name: str, value, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a read-only float64 array, checking finiteness and shape."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name}: expected numbers, got {value!r}") from exc
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: every entry must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def per_agent(name: str, value, n: int) -> np.ndarray:
    """Broadcast a scalar or a length-``n`` sequence to a read-only float64 array of shape (n,)."""
    arr = as_float_array(name, value)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    elif arr.shape != (n,):
        raise ValueError(f"{name}: expected a scalar or one value per agent ({n}), got shape {arr.shape}")
    arr.setflags(write=False)
    return arr


def positive(name: str, arr: np.ndarray, *, allow_zero: bool = False) -> np.ndarray:
    """Check that every entry of ``arr`` is > 0 (or >= 0)."""
    bad = arr < 0 if allow_zero else arr <= 0
    if np.any(bad):
        sign = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name}: every entry must be {sign}, got {np.asarray(arr).tolist()}")
    return arr


def finite_scalar(name: str, value, *, positive_only: bool = False) -> float:
    """Return ``value`` as a finite float (optionally > 0)."""
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name}: expected a number, got {value!r}") from exc
    if not np.isfinite(out):
        raise ValueError(f"{name}: must be finite, got {out}")
    if positive_only and out <= 0:
        raise ValueError(f"{name}: must be > 0, got {out}")
    return out


def choice(name: str, value: str, options: Sequence[str]) -> str:
    """Check that ``value`` is one of ``options``."""
    if value not in options:
        raise ValueError(f"{name}: unknown option {value!r}; choose one of {', '.join(map(repr, options))}")
    return value


# Most output times one solve saves by default (each is a row of every state and signal in memory).
MAX_OUTPUT_TIMES = 10_000_000
