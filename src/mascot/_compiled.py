"""Compiled pieces shared by the simulator and the controller kernels (cached on disk by numba).

Each mirrors a Python object: ``leader_eval`` a ``Leader``, ``actuator_eval`` an ``Actuator``'s
pieces, ``compose_pieces`` a ``Chain`` of actuators; ``solve_alpha_dot`` is the exact alpha-dot
root of Scheme 1 through a piecewise-linear actuator.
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


@njit(cache=True, inline="always")
def fast_tanh(x):
    """tanh from one exp: about twice as fast as libm's tanh, error within a few 1e-16 absolute."""
    e = math.exp(-2.0 * abs(x))
    t = (1.0 - e) / (1.0 + e)
    return t if x >= 0.0 else -t


@njit(cache=True)
def actuator_eval(u, breaks, slopes, offsets):
    """uF of a piecewise-linear actuator (pieces separated by increasing ``breaks``)."""
    return actuator_eval_row(u, breaks.reshape(1, -1), slopes.reshape(1, -1), offsets.reshape(1, -1), 0)


@njit(cache=True, inline="always")
def actuator_eval_row(u, breaks, slopes, offsets, i):
    """``actuator_eval`` of follower i's pieces, row i of the plant's (n, pieces) arrays.

    Indexing the rows instead of slicing them keeps the right-hand side free of array views,
    whose reference counts cost more than this arithmetic; inlined (numba IR) into its callers,
    as ``solve_alpha_dot_row``, so that the agent loop around it keeps its values in registers.
    """
    p = 0
    while p < breaks.shape[1] and u >= breaks[i, p]:
        p += 1
    return slopes[i, p] * u + offsets[i, p]


@njit(cache=True)
def compose_pieces(b1, s1, o1, b2, s2, o2, breaks, slopes, offsets):
    """Pieces of A2(A1(u)) for piecewise-linear A1 (b1, s1, o1) and A2 (b2, s2, o2), written in place.

    The breaks are A1's and, on each piece of A1 with a nonzero slope, the u where A1(u) crosses a
    break of A2; repeated breaks are dropped. Unused trailing entries get break +inf (never
    reached) and repeat the last piece, so the output size is fixed:
    ``len(b1) + (len(b1) + 1) * len(b2)`` breaks.
    """
    count = 0
    for p in range(s1.size):
        lo = b1[p - 1] if p > 0 else -np.inf
        hi = b1[p] if p < b1.size else np.inf
        if p > 0:
            breaks[count] = lo
            count += 1
        if s1[p] != 0.0:
            for b in b2:
                u = (b - o1[p]) / s1[p]
                if lo < u < hi:
                    breaks[count] = u
                    count += 1
    # Sort (a few entries) and drop repeats.
    for a in range(1, count):
        value = breaks[a]
        c = a - 1
        while c >= 0 and breaks[c] > value:
            breaks[c + 1] = breaks[c]
            c -= 1
        breaks[c + 1] = value
    kept = 0
    for a in range(count):
        if kept == 0 or breaks[a] > breaks[kept - 1]:
            breaks[kept] = breaks[a]
            kept += 1
    for a in range(kept, breaks.size):
        breaks[a] = np.inf
    # Each composed piece: A1's piece at a point inside it, then A2's piece at A1 of that point.
    for p in range(kept + 1):
        if kept == 0:
            point = 0.0
        elif p == 0:
            point = breaks[0] - 1.0
        elif p == kept:
            point = breaks[kept - 1] + 1.0
        else:
            point = 0.5 * (breaks[p - 1] + breaks[p])
        k1 = 0
        while k1 < b1.size and point >= b1[k1]:
            k1 += 1
        inner = s1[k1] * point + o1[k1]
        k2 = 0
        while k2 < b2.size and inner >= b2[k2]:
            k2 += 1
        slopes[p] = s2[k2] * s1[k1]
        offsets[p] = s2[k2] * o1[k1] + o2[k2]
    for p in range(kept + 1, slopes.size):
        slopes[p] = slopes[kept]
        offsets[p] = offsets[kept]


@njit(cache=True)
def solve_alpha_dot(c0, k, beta, r, breaks, slopes, offsets):
    """Solve y = c0 + k A(beta (r - y)) for y = alpha' exactly, A piecewise linear.

    Returns (y, ambiguous, failed, denominator): ``ambiguous`` when some piece has
    1 + k s beta <= 0 (the root need not be unique; the root nearest to c0 is taken), ``failed``
    when no piece holds a root (degenerate case; c0 + k A(beta (r - c0)) is returned), and
    ``denominator`` 1 + k s beta of the piece holding the returned root (y grows like its
    inverse: near zero the equation is singular; exactly 1 on a flat piece).
    """
    return solve_alpha_dot_row(c0, k, beta, r, breaks.reshape(1, -1), slopes.reshape(1, -1), offsets.reshape(1, -1), 0)


@njit(cache=True, inline="always")
def solve_alpha_dot_row(c0, k, beta, r, breaks, slopes, offsets, i):
    """``solve_alpha_dot`` with follower i's pieces, row i of the plant's (n, pieces) arrays."""
    n_pieces = slopes.shape[1]
    best = 0.0
    best_denom = 1.0
    found = False
    ambiguous = False
    for p in range(n_pieces):
        s = slopes[i, p]
        denom = 1.0 + k * s * beta
        if denom <= 0.0:
            ambiguous = True
        if abs(denom) < 1e-300:
            continue
        y = (c0 + k * (s * beta * r + offsets[i, p])) / denom
        u = beta * (r - y)
        tol = 1e-12 * (1.0 + abs(u))
        lo = breaks[i, p - 1] if p > 0 else -np.inf
        hi = breaks[i, p] if p < n_pieces - 1 else np.inf
        if lo - tol <= u <= hi + tol:
            if not found or abs(y - c0) < abs(best - c0):
                best = y
                best_denom = denom
            found = True
    if not found:
        return c0 + k * actuator_eval_row(beta * (r - c0), breaks, slopes, offsets, i), ambiguous, True, 0.0
    return best, ambiguous, False, best_denom
