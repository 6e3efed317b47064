"""Compiled closed-loop kernel of Scheme 1, shared by the right-hand side and the derived signals.

One function, ``closed_loop``, evaluates the whole closed loop at (t, y): it writes the state
derivative into ``dy`` and, when ``sig`` has rows, every named signal into ``sig``. The solver
calls it for the derivative; after the solve the same function is called on the saved states for
the signals, so nothing is recomputed differently or kept hidden between solver calls.

Everything here is cached on disk by numba (``cache=True``); only the thin layer that calls the
user's plant functions is compiled per process (see ``_engine.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Rows of the signal array, in order.
SIGNALS = (
    "x",
    "v",
    "x_d",
    "dx",
    "z1",
    "z2",
    "alpha",
    "alpha_dot",
    "u",
    "uF",
    "kappa1",
    "kappa2",
    "N1",
    "N2",
    "W1_norm",
    "W2_norm",
)
N_SIGNALS = len(SIGNALS)

# Rows of the per-agent gain matrix.
GAIN_ROWS = ("rho1", "rho2", "gamma1", "gamma2", "eta1", "eta2", "eps1", "eps2")

# Counters written by the kernel (summed over every right-hand-side evaluation, rejected
# stages included).
COUNTERS = ("nfev", "alpha_dot_ambiguous", "alpha_dot_failures")

# Rows of the scratch workspace (the last entry of the packed problem).
WORK_ROWS = 9

MODE_EXACT = 0
MODE_FILTERED = 1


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
    r = math.sqrt(abs(k))
    return k * math.cos(r), math.cos(r) - 0.5 * r * math.sin(r)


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

    Returns (y, ambiguous, failed): ``ambiguous`` when some piece has 1 + k s beta <= 0 (the
    root need not be unique; the root nearest to c0 is taken), ``failed`` when no piece holds a
    root (degenerate case; c0 + k A(beta (r - c0)) is returned).
    """
    n_pieces = slopes.size
    best = 0.0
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
            found = True
    if not found:
        return c0 + k * actuator_eval(beta * (r - c0), breaks, slopes, offsets), ambiguous, True
    return best, ambiguous, False


@njit(cache=True)
def closed_loop(t, y, fx, gx, d1, d2, p, dy, sig, counters):
    """Evaluate the Scheme 1 closed loop at (t, y).

    ``fx, gx, d1, d2``: the plant terms f, g, delta1, delta2 at (t, y), shape (n,).
    ``p``: the packed problem (see ``_engine.pack``); its last entry is a scratch workspace, so
    no array is allocated per call. Writes dy; writes sig when it has rows.
    """
    (
        n,
        m,
        indptr,
        indices,
        weights,
        pin,
        a1,
        a2,
        gains,
        centres,
        inv_var,
        leader,
        act_breaks,
        act_slopes,
        act_offsets,
        theta,
        tau,
        mode,
        nuss_code,
        work,
    ) = p
    m1 = m + 1
    x = y[0:n]
    v = y[n : 2 * n]
    k1 = y[2 * n : 3 * n]
    k2 = y[3 * n : 4 * n]
    w1 = y[4 * n : 4 * n + n * m1]
    w2 = y[4 * n + n * m1 : 4 * n + 2 * n * m1]
    off_af = 4 * n + 2 * n * m1
    xd, xd1, xd2 = leader_eval(t, leader)
    counters[0] += 1.0

    xdot = work[4, :n]
    for i in range(n):
        xdot[i] = a1[i] * v[i] + fx[i] + d1[i]
        dy[i] = xdot[i]

    logit = work[5, :m]
    phi = work[6, :m]
    dlog = work[7, :m]
    vlog = work[8, :m]
    write_sig = sig.shape[0] > 0
    for i in range(n):
        rho1 = gains[0, i]
        rho2 = gains[1, i]
        gamma1 = gains[2, i]
        gamma2 = gains[3, i]
        eta1 = gains[4, i]
        eta2 = gains[5, i]
        eps1 = gains[6, i]
        eps2 = gains[7, i]
        xi = x[i]
        vi = v[i]
        # Consensus error (12), its time derivative, and the sums of the fuzzy inputs
        # X = [x_i, v_i, x_j (j in N_i), x_d]: the basis needs only count, sum and sum of squares.
        z1 = pin[i] * (xi - xd)
        z1dot = pin[i] * (xdot[i] - xd1)
        s_sum = xi + vi + xd
        s_sq = xi * xi + vi * vi + xd * xd
        # Time derivatives of the sums along everything except v_i' (handled through dphi/dv).
        sd_sum = xdot[i] + xd1
        sd_sq = 2.0 * (xi * xdot[i] + xd * xd1)
        n_inputs = 3.0
        for e in range(indptr[i], indptr[i + 1]):
            j = indices[e]
            w = weights[e]
            xj = x[j]
            z1 += w * (xi - xj)
            z1dot += w * (xdot[i] - xdot[j])
            s_sum += xj
            s_sq += xj * xj
            sd_sum += xdot[j]
            sd_sq += 2.0 * xj * xdot[j]
            n_inputs += 1.0
        # phi = softmax of log-memberships (log space: stays finite far from every centre).
        top = -np.inf
        for l in range(m):
            c = centres[l]
            logit[l] = -0.5 * inv_var[l] * (s_sq - 2.0 * c * s_sum + n_inputs * c * c)
            if logit[l] > top:
                top = logit[l]
        total = 0.0
        for l in range(m):
            phi[l] = math.exp(logit[l] - top)
            total += phi[l]
        mean_d = 0.0
        mean_v = 0.0
        for l in range(m):
            phi[l] /= total
            c = centres[l]
            dlog[l] = -0.5 * inv_var[l] * (sd_sq - 2.0 * c * sd_sum)
            vlog[l] = -inv_var[l] * (vi - c)
            mean_d += phi[l] * dlog[l]
            mean_v += phi[l] * vlog[l]

        # First layer: s1, alpha and the adaptive laws (23), (25), (26), (28).
        base1 = i * m1
        th1 = math.tanh(eps1 * z1 / theta)
        last1 = eps1 * th1 - xd1
        s1 = w1[base1 + m] * last1 + rho1 * z1
        for l in range(m):
            s1 += w1[base1 + l] * phi[l]
        n1, dn1 = nussbaum_eval(nuss_code, k1[i])
        alpha = n1 * s1
        k1dot = z1 * s1
        z2 = vi - alpha
        ow1 = 4 * n + base1
        w1dot_phi = 0.0
        for l in range(m):
            wd = gamma1 * (phi[l] * z1 - eta1 * w1[base1 + l])
            dy[ow1 + l] = wd
            w1dot_phi += wd * phi[l]
        wd = gamma1 * (last1 * z1 - eta1 * w1[base1 + m])
        dy[ow1 + m] = wd
        w1dot_phi += wd * last1
        dy[2 * n + i] = k1dot

        # Second layer regressor (37) and the part of s2 (39) without alpha'.
        th2 = math.tanh(eps2 * z2 / theta)
        last2 = eps2 * th2
        r = w2[base1 + m] * last2 + (0.5 + rho2) * z2
        for l in range(m):
            r += w2[base1 + l] * phi[l]
        n2, _ = nussbaum_eval(nuss_code, k2[i])

        breaks = act_breaks[i]
        slopes = act_slopes[i]
        offsets = act_offsets[i]
        if mode == MODE_EXACT:
            # alpha' = p + q v_i': p along everything but v_i', q = d alpha / d v_i.
            ds1 = w1dot_phi + rho1 * z1dot
            ds1 += w1[base1 + m] * (eps1 * eps1 / theta * (1.0 - th1 * th1) * z1dot - xd2)
            dphi_v = 0.0
            for l in range(m):
                ds1 += w1[base1 + l] * phi[l] * (dlog[l] - mean_d)
                dphi_v += w1[base1 + l] * phi[l] * (vlog[l] - mean_v)
            p_i = dn1 * k1dot * s1 + n1 * ds1
            q_i = n1 * dphi_v
            c0 = p_i + q_i * (gx[i] + d2[i])
            alpha_dot, ambiguous, failed = solve_alpha_dot(c0, q_i * a2[i], n2, r, breaks, slopes, offsets)
            if ambiguous:
                counters[1] += 1.0
            if failed:
                counters[2] += 1.0
        else:
            alpha_dot = (alpha - y[off_af + i]) / tau
            dy[off_af + i] = alpha_dot

        s2 = r - alpha_dot
        u = n2 * s2
        uf = actuator_eval(u, breaks, slopes, offsets)
        dy[n + i] = a2[i] * uf + gx[i] + d2[i]
        dy[3 * n + i] = z2 * s2
        ow2 = 4 * n + n * m1 + base1
        w1n = 0.0
        w2n = 0.0
        for l in range(m):
            dy[ow2 + l] = gamma2 * (phi[l] * z2 - eta2 * w2[base1 + l])
            w1n += w1[base1 + l] ** 2
            w2n += w2[base1 + l] ** 2
        dy[ow2 + m] = gamma2 * (last2 * z2 - eta2 * w2[base1 + m])
        w1n += w1[base1 + m] ** 2
        w2n += w2[base1 + m] ** 2

        if write_sig:
            sig[0, i] = xi
            sig[1, i] = vi
            sig[2, i] = xd
            sig[3, i] = xi - xd
            sig[4, i] = z1
            sig[5, i] = z2
            sig[6, i] = alpha
            sig[7, i] = alpha_dot
            sig[8, i] = u
            sig[9, i] = uf
            sig[10, i] = k1[i]
            sig[11, i] = k2[i]
            sig[12, i] = n1
            sig[13, i] = n2
            sig[14, i] = math.sqrt(w1n)
            sig[15, i] = math.sqrt(w2n)
