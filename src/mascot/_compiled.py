"""Compiled pieces shared by the simulator and the controller kernels (cached on disk by numba).

Each mirrors a Python object: ``leader_eval`` a ``Leader``, ``actuator_eval`` an ``Actuator``'s
pieces, ``nussbaum_eval`` a ``Nussbaum`` function's code; ``solve_alpha_dot`` is the exact
alpha-dot root of Scheme 1 through a piecewise-linear actuator.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def leader_eval(t, packed):
    """(x_d, x_d', x_d'') of the packed leader at time t."""
    n_poly = int(packed[0])
    pos = 0.0
    vel = 0.0
    acc = 0.0
    tk = 1.0  # t**k
    tk1 = 0.0  # t**(k-1)
    tk2 = 0.0  # t**(k-2)
    for k in range(n_poly):
        c = packed[1 + k]
        pos += c * tk
        vel += k * c * tk1
        acc += k * (k - 1) * c * tk2
        tk2 = tk1
        tk1 = tk
        tk = tk * t
    base = 1 + n_poly
    n_sin = int(packed[base])
    for m in range(n_sin):
        a = packed[base + 1 + m]
        w = packed[base + 1 + n_sin + m]
        p = packed[base + 1 + 2 * n_sin + m]
        s = math.sin(w * t + p)
        pos += a * s
        vel += a * w * math.cos(w * t + p)
        acc -= a * w * w * s
    return pos, vel, acc


@njit(cache=True)
def fast_tanh(x):
    """tanh from one exp: about twice as fast as libm's tanh, error within a few 1e-16 absolute."""
    e = math.exp(-2.0 * abs(x))
    t = (1.0 - e) / (1.0 + e)
    return t if x >= 0.0 else -t


@njit(cache=True)
def nussbaum_eval(code, k):
    """(N(k), N'(k)) of the Nussbaum function with the given code (see control/nussbaum.py)."""
    if code == 0:
        c = math.cos(k)
        s = math.sin(k)
        return k * k * c, 2.0 * k * c - k * k * s
    if code == 1:
        c = math.cos(k)
        s = math.sin(k)
        return k * k * s, 2.0 * k * s + k * k * c
    if code == 2:
        e = math.exp(k * k)
        c = math.cos(0.5 * math.pi * k)
        s = math.sin(0.5 * math.pi * k)
        return e * c, e * (2.0 * k * c - 0.5 * math.pi * s)
    if code == 3:
        r = math.sqrt(abs(k))
        return k * math.cos(r), math.cos(r) - 0.5 * r * math.sin(r)
    # Codes 4 and 5: FixedGain, the gain -d of an assumed control direction d = +1 or -1.
    if code == 4:
        return -1.0, 0.0
    return 1.0, 0.0


@njit(cache=True)
def actuator_eval(u, breaks, slopes, offsets):
    """uF of a piecewise-linear actuator (pieces separated by increasing ``breaks``)."""
    p = 0
    while p < breaks.size and u >= breaks[p]:
        p += 1
    return slopes[p] * u + offsets[p]


@njit(cache=True)
def solve_alpha_dot(c0, k, beta, r, breaks, slopes, offsets):
    """Solve y = c0 + k A(beta (r - y)) for y = alpha' exactly, A piecewise linear.

    Returns (y, ambiguous, failed, denominator): ``ambiguous`` when some piece has
    1 + k s beta <= 0 (the root need not be unique; the root nearest to c0 is taken), ``failed``
    when no piece holds a root (degenerate case; c0 + k A(beta (r - c0)) is returned), and
    ``denominator`` 1 + k s beta of the piece holding the returned root (y grows like its
    inverse: near zero the equation is singular; exactly 1 on a flat piece).
    """
    n_pieces = slopes.size
    best = 0.0
    best_denom = 1.0
    found = False
    ambiguous = False
    for p in range(n_pieces):
        s = slopes[p]
        denom = 1.0 + k * s * beta
        if denom <= 0.0:
            ambiguous = True
        if abs(denom) < 1e-300:
            continue
        y = (c0 + k * (s * beta * r + offsets[p])) / denom
        u = beta * (r - y)
        tol = 1e-12 * (1.0 + abs(u))
        lo = breaks[p - 1] if p > 0 else -np.inf
        hi = breaks[p] if p < n_pieces - 1 else np.inf
        if lo - tol <= u <= hi + tol:
            if not found or abs(y - c0) < abs(best - c0):
                best = y
                best_denom = denom
            found = True
    if not found:
        return c0 + k * actuator_eval(beta * (r - c0), breaks, slopes, offsets), ambiguous, True, 0.0
    return best, ambiguous, False, best_denom
