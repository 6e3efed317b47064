"""Scheme 1 with a kernel that allocates an array per call (for ``bench/handwritten.py``).

Such a kernel cannot be compiled into mascot's lean right-hand side (no reference counting), so
mascot uses the reference-counted build for it; the arithmetic is Scheme 1's.
"""

from __future__ import annotations

import numba
import numpy as np

import mascot
from mascot.control.scheme1 import scheme1_kernel

_inlined = numba.njit(inline="always")(scheme1_kernel.py_func)


@numba.njit(cache=True)
def allocating_kernel(t, yc, plant, env, q, dyc, u, sig, counters):
    held = np.empty(1)
    held[0] = t
    _inlined(held[0], yc, plant, env, q, dyc, u, sig, counters)


class AllocatingScheme1(mascot.Scheme1):
    """Scheme 1, its kernel allocating."""

    kernel = allocating_kernel
