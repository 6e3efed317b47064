"""Benchmark: a multirate Dormand-Prince scheme on large random trees, against the single-rate one.

Run by hand: ``python bench/multirate.py [--sizes 64,256,1024] [--t1 30] [--reference-rtol 1e-9]``.
Is a multirate scheme worth building into mascot? This script answers it on the problems of
``bench/scaling.py`` (Case 1's dynamics and Scheme 1 with exact alpha-dot, eq. (12)-(42), on
``Graph.random_tree(n, seed=0)``) with a hand-written right-hand side per follower (shared with
no mascot code, like ``bench/handwritten.py``): follower a's 18 derivatives from its own states
and its parent's x and v (in a tree every follower hears one other agent).

- **single-rate**: SciPy's RK45 (Dormand-Prince 5(4), its step control and RMS error norm over
  all states), what mascot runs; checked against ``mascot.simulate`` (steps and final positions).
- **multirate**: recursive refinement in the manner of Savcenco, Hundsdorfer and Verwer (2007). A
  macro step of length H is taken by every follower; a follower whose own error norm (RMS over its
  18 states) exceeds 1 is refined, with its children (the followers that hear it, whose stages used
  its inaccurate ones; ``--buffer`` levels of them), over two half steps, recursively (at most
  ``--levels`` halvings); followers outside the refined set enter the refined steps through the
  4th-order dense output of their accepted step (x and v, the only coupling). H is set so that
  the ``--quantile`` of the followers' errors at the top level is about 1 (the rest are refined).

Both are run at the same rtol/atol (1e-6, 1e-9) and compared with a single-rate run at
``--reference-rtol``: the largest error in x over followers at t1, and its RMS. Printed per size:
wall time, steps (macro steps for multirate), follower evaluations (one follower's right-hand side
once), and the errors. The multirate scheme controls every follower's own error, which the shared
RMS norm of the single-rate scheme does not (it averages over n followers).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from numba import njit
from scaling import problem_of

import mascot
from mascot.simulation._engine import initial_state as mascot_initial_state

M = 6
M1 = M + 1
S = 4 + 2 * M1  # per follower: x, v, kappa1, kappa2, W1 (7), W2 (7)
IX, IV, IK1, IK2, IW1, IW2 = 0, 1, 2, 3, 4, 4 + M1
CENTRES = np.array([2.5, 1.5, 0.5, -0.5, -1.5, -2.5])
A1, A2 = 1.5, 2.0
OMEGA, B_RIGHT, B_LEFT = 1.5, 0.3, 0.1
RHO1, RHO2, GAMMA1, GAMMA2, ETA1, ETA2, EPS1, EPS2, THETA = 50.0, 10.0, 10.0, 10.0, 20.0, 20.0, 0.1, 0.1, 0.01

# Dormand-Prince 5(4): SciPy's RK45 tableau, error weights and dense-output matrix P.
C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
A = np.zeros((7, 7))
A[1, :1] = [1 / 5]
A[2, :2] = [3 / 40, 9 / 40]
A[3, :3] = [44 / 45, -56 / 15, 32 / 9]
A[4, :4] = [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729]
A[5, :5] = [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]
A[6, :6] = [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]
B = A[6, :6].copy()
E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
P = np.array(
    [
        [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0, 0, 0, 0],
        [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
        [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]
)


@njit(cache=True)
def follower_rhs(t, ya, parent, xp, vp, dya):
    """Follower a's 18 derivatives (Case 1 plant, dead-zone, Scheme 1 with exact alpha', eq. (12)-(42));
    ``parent`` < 0: it hears the leader (pinned); else (xp, vp) are its parent's x and v."""
    xd = 0.2 + 0.5 * math.sin(t)
    xd1 = 0.5 * math.cos(t)
    xd2 = -0.5 * math.sin(t)
    xi = ya[IX]
    vi = ya[IV]
    xdot = A1 * vi + xi * math.exp(-1.5 * xi) + 0.01 * math.sin(t)
    dya[IX] = xdot
    if parent < 0:
        z1 = xi - xd
        z1dot = xdot - xd1
        xdotp = 0.0
    else:
        xdotp = A1 * vp + xp * math.exp(-1.5 * xp) + 0.01 * math.sin(t)
        z1 = xi - xp
        z1dot = xdot - xdotp
    logit = np.empty(M)
    phi = np.empty(M)
    dlog = np.empty(M)
    vlog = np.empty(M)
    top = -1e300
    for l in range(M):
        c = CENTRES[l]
        s = (xi - c) ** 2 + (vi - c) ** 2 + (xd - c) ** 2
        if parent >= 0:
            s += (xp - c) ** 2
        logit[l] = -0.5 * s
        top = max(top, logit[l])
    total = 0.0
    for l in range(M):
        phi[l] = math.exp(logit[l] - top)
        total += phi[l]
    if not total > 0.0:  # an overflowed stage (a coarse step too long for a stiff follower): NaN, refined
        total = math.nan
    mean_d = 0.0
    mean_v = 0.0
    for l in range(M):
        phi[l] /= total
        c = CENTRES[l]
        d = -(xi - c) * xdot - (xd - c) * xd1
        if parent >= 0:
            d -= (xp - c) * xdotp
        dlog[l] = d
        vlog[l] = -(vi - c)
        mean_d += phi[l] * d
        mean_v += phi[l] * vlog[l]
    th1 = math.tanh(EPS1 * z1 / THETA)
    last1 = EPS1 * th1 - xd1
    s1 = ya[IW1 + M] * last1 + RHO1 * z1
    for l in range(M):
        s1 += ya[IW1 + l] * phi[l]
    k1 = ya[IK1]
    n1 = k1 * k1 * math.cos(k1)
    dn1 = 2.0 * k1 * math.cos(k1) - k1 * k1 * math.sin(k1)
    alpha = n1 * s1
    k1dot = z1 * s1
    z2 = vi - alpha
    w1dot_phi = 0.0
    for l in range(M):
        wd = GAMMA1 * (phi[l] * z1 - ETA1 * ya[IW1 + l])
        dya[IW1 + l] = wd
        w1dot_phi += wd * phi[l]
    wd = GAMMA1 * (last1 * z1 - ETA1 * ya[IW1 + M])
    dya[IW1 + M] = wd
    w1dot_phi += wd * last1
    dya[IK1] = k1dot
    th2 = math.tanh(EPS2 * z2 / THETA)
    last2 = EPS2 * th2
    r = ya[IW2 + M] * last2 + (0.5 + RHO2) * z2
    for l in range(M):
        r += ya[IW2 + l] * phi[l]
    k2 = ya[IK2]
    n2 = k2 * k2 * math.cos(k2)
    ds1 = w1dot_phi + RHO1 * z1dot + ya[IW1 + M] * (EPS1 * EPS1 / THETA * (1.0 - th1 * th1) * z1dot - xd2)
    dphi_v = 0.0
    for l in range(M):
        ds1 += ya[IW1 + l] * phi[l] * (dlog[l] - mean_d)
        dphi_v += ya[IW1 + l] * phi[l] * (vlog[l] - mean_v)
    p = dn1 * k1dot * s1 + n1 * ds1
    q = n1 * dphi_v
    gd = 0.3 * math.sin(xi) * math.cos(vi) + 0.01 * math.cos(t)
    c0 = p + q * gd
    k = q * A2
    # The root of alpha' = c0 + k DZ(n2 (r - alpha')) piece by piece, the nearest to c0 when several.
    best = math.inf
    alpha_dot = c0
    u_try = n2 * (r - c0)
    if -B_LEFT < u_try < B_RIGHT:
        best = 0.0
    den = 1.0 + k * OMEGA * n2
    if den != 0.0:
        yr = (c0 + k * OMEGA * (n2 * r - B_RIGHT)) / den
        if n2 * (r - yr) >= B_RIGHT and abs(yr - c0) < best:
            best = abs(yr - c0)
            alpha_dot = yr
        yl = (c0 + k * OMEGA * (n2 * r + B_LEFT)) / den
        if n2 * (r - yl) <= -B_LEFT and abs(yl - c0) < best:
            alpha_dot = yl
    s2 = r - alpha_dot
    u = n2 * s2
    if u >= B_RIGHT:
        uf = OMEGA * (u - B_RIGHT)
    elif u <= -B_LEFT:
        uf = OMEGA * (u + B_LEFT)
    else:
        uf = 0.0
    dya[IV] = A2 * uf + gd
    dya[IK2] = z2 * s2
    for l in range(M):
        dya[IW2 + l] = GAMMA2 * (phi[l] * z2 - ETA2 * ya[IW2 + l])
    dya[IW2 + M] = GAMMA2 * (last2 * z2 - ETA2 * ya[IW2 + M])


@njit(cache=True)
def network_rhs(t, y, parent, dy):
    for a in range(y.shape[0]):
        p = parent[a]
        xp = y[p, IX] if p >= 0 else 0.0
        vp = y[p, IV] if p >= 0 else 0.0
        follower_rhs(t, y[a], p, xp, vp, dy[a])


@njit(cache=True)
def initial_step(y, f0, parent, t1, rtol, atol):
    """Hairer, Norsett and Wanner's starting step, as SciPy's ``select_initial_step`` (order 4)."""
    n = y.size
    d0 = 0.0
    d1 = 0.0
    yf = y.ravel()
    ff = f0.ravel()
    for i in range(n):
        sc = atol + abs(yf[i]) * rtol
        d0 += (yf[i] / sc) ** 2
        d1 += (ff[i] / sc) ** 2
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    stage = y + h0 * f0
    f1 = np.empty_like(y)
    network_rhs(h0, stage, parent, f1)
    d2 = 0.0
    f1f = f1.ravel()
    for i in range(n):
        sc = atol + abs(yf[i]) * rtol
        d2 += ((f1f[i] - ff[i]) / sc) ** 2
    d2 = math.sqrt(d2 / n) / h0
    h1 = max(1e-6, h0 * 1e-3) if (d1 <= 1e-15 and d2 <= 1e-15) else (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    return min(100 * h0, h1, t1)


@njit(cache=True)
def single_rate(y0, parent, t1, rtol, atol):
    """SciPy's RK45 over every follower at once; returns (y(t1), steps, follower evaluations)."""
    n = y0.shape[0]
    y = y0.copy()
    k = np.empty((7, n, S))
    stage = np.empty((n, S))
    y_new = np.empty((n, S))
    network_rhs(0.0, y, parent, k[0])
    h = initial_step(y, k[0], parent, t1, rtol, atol)
    evaluations = 2 * n
    t = 0.0
    steps = 0
    while t < t1:
        rejected = False
        while True:
            t_new = min(t + h, t1)
            hh = t_new - t
            for s in range(1, 7):
                for a in range(n):
                    for i in range(S):
                        acc = 0.0
                        for j in range(s):
                            acc += A[s, j] * k[j, a, i]
                        stage[a, i] = y[a, i] + hh * acc
                if s == 6:
                    y_new[:] = stage
                network_rhs(t + C[s] * hh, stage, parent, k[s])
            evaluations += 6 * n
            err = 0.0
            for a in range(n):
                for i in range(S):
                    acc = 0.0
                    for j in range(7):
                        acc += E[j] * k[j, a, i]
                    sc = atol + max(abs(y[a, i]), abs(y_new[a, i])) * rtol
                    err += (hh * acc / sc) ** 2
            err = math.sqrt(err / (n * S))
            if err < 1.0:
                factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err**-0.2)
                if rejected:
                    factor = min(factor, 1.0)
                h = hh * factor
                break
            if not err < math.inf or hh < 1e-14:
                return y, -steps, evaluations
            h = hh * max(0.2, 0.9 * err**-0.2)
            rejected = True
        t = t_new
        steps += 1
        y[:] = y_new
        k[0] = k[6]
    return y, steps, evaluations


@njit(cache=True)
def coupling_input(p, s, pos, stamp, mark, stage, dense_t, dense_h, dense):
    """(x, v) of follower p at time s: its stage values when it is stepped in the same set, else its
    dense output over its last accepted step."""
    if mark[p] == stamp:
        return stage[pos[p], IX], stage[pos[p], IV]
    theta = (s - dense_t[p]) / dense_h[p]
    x = dense[p, 0, 0]
    v = dense[p, 1, 0]
    power = theta
    for j in range(4):
        x += dense_h[p] * dense[p, 0, j + 1] * power
        v += dense_h[p] * dense[p, 1, j + 1] * power
        power *= theta
    return x, v


@njit(cache=True)
def multirate(y0, parent, children_ptr, children, t1, rtol, atol, quantile, buffer, levels):
    """Recursive multirate RK45 (see the module docstring); returns (y(t1), macro steps, follower
    evaluations, evaluations per level, deepest level used); macro steps < 0 if a follower could
    not meet the tolerance at the deepest level."""
    n = y0.shape[0]
    y = y0.copy()
    fy = np.empty((n, S))
    network_rhs(0.0, y, parent, fy)
    h_macro = initial_step(y, fy, parent, t1, rtol, atol)
    evaluations = 2 * n
    per_level = np.zeros(levels + 1, dtype=np.int64)
    # Per level: the active followers, their stages, new states and errors (indexed by position).
    act = np.empty((levels + 1, n), dtype=np.int64)
    count = np.zeros(levels + 1, dtype=np.int64)
    t_start = np.empty(levels + 1)
    t_end = np.empty(levels + 1)
    second = np.zeros(levels + 1, dtype=np.bool_)
    k = np.empty((7, n, S))
    stage = np.empty((n, S))
    y_new = np.empty((n, S))
    err = np.empty(n)
    refine = np.zeros(n, dtype=np.int64)
    pos = np.empty(n, dtype=np.int64)
    mark = np.full(n, -1, dtype=np.int64)
    dense_t = np.zeros(n)
    dense_h = np.ones(n)
    dense = np.zeros((n, 2, 5))
    for a in range(n):
        dense[a, 0, 0] = y[a, IX]
        dense[a, 1, 0] = y[a, IV]
    stamp = 0
    t = 0.0
    macro_steps = 0
    deepest = 0
    errors0 = np.empty(n)
    while t < t1:
        h_macro = min(h_macro, t1 - t)
        count[0] = n
        for a in range(n):
            act[0, a] = a
        level = 0
        t_start[0] = t
        t_end[0] = t + h_macro if t + h_macro < t1 else t1
        while True:
            # One RK45 step of the active set over [t_start, t_end] at this level.
            m = count[level]
            t0 = t_start[level]
            hh = t_end[level] - t0
            stamp += 1
            for i in range(m):
                a = act[level, i]
                mark[a] = stamp
                pos[a] = i
                for q in range(S):
                    k[0, i, q] = fy[a, q]
            for s in range(1, 7):
                for i in range(m):
                    a = act[level, i]
                    for q in range(S):
                        acc = 0.0
                        for j in range(s):
                            acc += A[s, j] * k[j, i, q]
                        stage[i, q] = y[a, q] + hh * acc
                ts = t0 + C[s] * hh
                for i in range(m):
                    a = act[level, i]
                    p = parent[a]
                    xp = 0.0
                    vp = 0.0
                    if p >= 0:
                        xp, vp = coupling_input(p, ts, pos, stamp, mark, stage, dense_t, dense_h, dense)
                    follower_rhs(ts, stage[i], p, xp, vp, k[s, i])
                if s == 6:
                    for i in range(m):
                        for q in range(S):
                            y_new[i, q] = stage[i, q]
            evaluations += 6 * m
            per_level[level] += 6 * m
            if level > deepest:
                deepest = level
            for i in range(m):
                a = act[level, i]
                e = 0.0
                for q in range(S):
                    acc = 0.0
                    for j in range(7):
                        acc += E[j] * k[j, i, q]
                    sc = atol + max(abs(y[a, q]), abs(y_new[i, q])) * rtol
                    e += (hh * acc / sc) ** 2
                e = math.sqrt(e / S)
                err[i] = e if e == e else math.inf
                refine[a] = stamp if err[i] > 1.0 else 0
            if level == 0:
                errors0[:m] = err[:m]
            # The refined set: the followers over tolerance and, ``buffer`` generations down, the
            # followers that hear them (their stages used the failed ones').
            for _ in range(buffer):
                for i in range(m):
                    a = act[level, i]
                    if refine[a] == stamp:
                        for e in range(children_ptr[a], children_ptr[a + 1]):
                            c = children[e]
                            if mark[c] == stamp and refine[c] != stamp:
                                refine[c] = -stamp  # marked in this pass, expanded in the next
                for i in range(m):
                    a = act[level, i]
                    if refine[a] == -stamp:
                        refine[a] = stamp
            nref = 0
            for i in range(m):
                a = act[level, i]
                if refine[a] == stamp:
                    if level < levels:
                        act[level + 1, nref] = a
                    nref += 1
                    continue
                # Accepted: new state, derivative at the end (FSAL), dense output of x and v.
                dense[a, 0, 0] = y[a, IX]
                dense[a, 1, 0] = y[a, IV]
                for q in range(S):
                    y[a, q] = y_new[i, q]
                    fy[a, q] = k[6, i, q]
                dense_t[a] = t0
                dense_h[a] = hh
                for r in range(2):
                    q = IX if r == 0 else IV
                    for j in range(4):
                        acc = 0.0
                        for s in range(7):
                            acc += k[s, i, q] * P[s, j]
                        dense[a, r, j + 1] = acc
            if nref > 0:
                if level == levels:
                    return y, -macro_steps - 1, evaluations, per_level, deepest
                count[level + 1] = nref
                level += 1
                t_start[level] = t0
                t_end[level] = t0 + 0.5 * hh
                second[level] = False
                continue
            # This interval is done: go on with the second half of the deepest unfinished level.
            while level > 0 and second[level]:
                level -= 1
            if level == 0:
                break
            second[level] = True
            t_start[level] = t_end[level]
            t_end[level] = t_end[level - 1]
        macro_steps += 1
        t = t_end[0]
        # The next macro step: the ``quantile`` of the top level's errors to about 1 (SciPy's factors).
        errors0.sort()
        eq = errors0[min(n - 1, int(quantile * n))]
        factor = 5.0 if eq == 0.0 else min(5.0, max(0.2, 0.9 * eq**-0.2))
        h_macro = (t_end[0] - t_start[0]) * factor
    return y, macro_steps, evaluations, per_level, deepest


def error(y: np.ndarray, reference: np.ndarray) -> str:
    """Largest and RMS error of the followers' x against the reference."""
    d = np.abs(y[:, IX] - reference[:, IX])
    return f"{d.max():.2e} / {np.sqrt(np.mean(d**2)):.2e}"


def tree_of(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    graph = mascot.Graph.random_tree(n, seed=0)
    indptr, indices = graph.csr[0], graph.csr[1]
    parent = np.full(n, -1, dtype=np.int64)
    for a in range(n):
        heard = indices[indptr[a] : indptr[a + 1]]
        assert heard.size <= 1, "a tree: every follower hears at most one other"
        if heard.size:
            parent[a] = heard[0]
    kids = [np.flatnonzero(parent == a) for a in range(n)]
    ptr = np.concatenate([[0], np.cumsum([k.size for k in kids])]).astype(np.int64)
    return parent, ptr, np.concatenate(kids).astype(np.int64) if n > 1 else np.zeros(0, np.int64)


def state_of(n: int) -> np.ndarray:
    """mascot's initial state of ``problem_of(n)`` in the layout of this script (n, 18)."""
    problem, controller = problem_of(n), mascot.paper_controller()
    flat = mascot_initial_state(problem, controller)
    y = np.empty((n, S))
    y[:, IX] = flat[:n]
    y[:, IV] = flat[n : 2 * n]
    y[:, IK1] = flat[2 * n : 3 * n]
    y[:, IK2] = flat[3 * n : 4 * n]
    y[:, IW1 : IW1 + M1] = flat[4 * n : 4 * n + n * M1].reshape(n, M1)
    y[:, IW2 : IW2 + M1] = flat[4 * n + n * M1 :].reshape(n, M1)
    return y


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="64,256,1024")
    parser.add_argument("--t1", type=float, default=30.0)
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument("--atol", type=float, default=1e-9)
    parser.add_argument("--reference-rtol", type=float, default=1e-9)
    parser.add_argument("--quantile", type=float, default=0.7)
    parser.add_argument("--buffer", type=int, default=1)
    parser.add_argument("--levels", type=int, default=12)
    parser.add_argument("--check", type=int, default=64, help="check single-rate against mascot up to this size")
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]

    parent, ptr, kids = tree_of(8)
    y0 = state_of(8)
    single_rate(y0, parent, 0.01, 1e-6, 1e-9)  # compile
    multirate(y0, parent, ptr, kids, 0.01, 1e-6, 1e-9, args.quantile, args.buffer, args.levels)
    print(f"Case 1 dynamics on random trees, {args.t1:g} s, rtol {args.rtol:g}, atol {args.atol:g}; errors against")
    print(f"single-rate at rtol {args.reference_rtol:g}; multirate: quantile {args.quantile}, buffer {args.buffer}")
    print()
    print("| followers | scheme | wall time (s) | steps | follower evaluations | max / RMS error of x(t1) |")
    print("|---|---|---|---|---|---|")
    notes = []
    for n in sizes:
        parent, ptr, kids = tree_of(n)
        y0 = state_of(n)
        start = time.perf_counter()
        y_sr, steps, ev_sr = single_rate(y0, parent, args.t1, args.rtol, args.atol)
        wall_sr = time.perf_counter() - start
        start = time.perf_counter()
        y_mr, macro, ev_mr, per_level, deepest = multirate(
            y0, parent, ptr, kids, args.t1, args.rtol, args.atol, args.quantile, args.buffer, args.levels
        )
        wall_mr = time.perf_counter() - start
        ref, ref_steps, _ = single_rate(y0, parent, args.t1, args.reference_rtol, args.reference_rtol * 1e-3)

        failed = " (failed)" if macro < 0 or steps < 0 or ref_steps < 0 else ""
        print(f"| {n} | single-rate (SciPy's RK45) | {wall_sr:.2f} | {steps} | {ev_sr:,} | {error(y_sr, ref)} |")
        mr_row = f"| {n} | multirate{failed} | {wall_mr:.2f} | {macro} macro | {ev_mr:,} | {error(y_mr, ref)} |"
        print(mr_row, flush=True)
        levels = " ".join(f"{int(v):,}" for v in per_level[: deepest + 1])
        notes.append(
            f"{n} followers: multirate {wall_sr / wall_mr:.2f} x faster, {ev_sr / ev_mr:.2f} x fewer evaluations; "
            f"max |x_multirate - x_single| {np.abs(y_mr[:, IX] - y_sr[:, IX]).max():.2e}; reference {ref_steps} "
            f"steps; evaluations by level {levels}"
        )
        if n <= args.check:
            solver = mascot.SolverOptions(method="RK45", rtol=args.rtol, atol=args.atol, parallel_agents=0)
            r = mascot.simulate(problem_of(n), mascot.paper_controller(), t1=args.t1, solver=solver)
            dx = np.abs(r.x[-1] - y_sr[:, IX]).max()
            notes.append(f"{n} followers: mascot.simulate takes {r.stats['steps']} steps, max |x - x_single| {dx:.1e}")
    print()
    for line in notes:
        print(line)


if __name__ == "__main__":
    main()
