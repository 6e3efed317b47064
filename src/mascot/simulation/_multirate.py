"""Multirate Dormand-Prince 5(4): every follower steps with its own step size.

In a large network a few followers at a time need short steps and the rest could take far longer
ones, but a single-rate solver steps every follower with the shortest. ``advance_multirate``
refines recursively, in the manner of Savcenco, Hundsdorfer and Verwer (BIT 47, 2007): a macro
step of length H is taken by every follower; a follower whose own error norm (RMS over its
states, with SciPy's scale ``atol + rtol max(|y|, |y_new|)``) exceeds 1 is stepped again over two
half steps, together with the followers that hear it (their stages used its rejected ones), and
so on, halving, until each follower's own step passes. A follower outside the set being refined
enters the refined steps through the 4th-order dense output (SciPy's RK45 interpolant) of its
accepted step: its x and v, which is all a neighbour reads of it. H is set so that the 70 %
quantile of the followers' errors at the top level is about 1 (SciPy's factors, 0.2 to 10); the
other 30 % are refined. Every follower is at the same time at the end of each macro step, where
the solve may pause, and where a run that stops partway through a macro step reports its time.

The extrema, the alpha-dot denominator and the escape watch of ``_monitor`` are folded per
follower at each of its accepted steps (``record_agents``), and the output grid is filled per
follower by the same cubic Hermite interpolation as ``_solver.advance``.

Like ``_solver.advance``, ``advance_multirate`` is compiled per plant by ``_plant.py`` with
``rhs`` bound to the generated ``rhs_subset`` (the right-hand side of a set of followers).
"""

from __future__ import annotations

import math

import numpy as np

from ._monitor import (  # noqa: F401  (read by the generated module)
    DIVERGED,
    MAX_STEPS,
    RUNNING,
    STEP_TOO_SMALL,
    SUCCESS,
    classify_failure,
    record_agents,
)
from ._solver import (  # noqa: F401  (read by the generated module)
    ST_GRID,
    ST_H,
    ST_REJECTED,
    ST_STATUS,
    ST_STEPS,
    ST_T,
    hermite,
    smallest_step,
)

# Layout of the multirate statistics array.
MR_EVALUATIONS, MR_DEEPEST = range(2)
MR_STATS = 2
# The top level's error quantile that the macro step aims at 1, and the deepest halving.
QUANTILE = 0.7
MAX_LEVEL = 40

# SciPy's RK45 dense output: y(t + x h) = y + h sum_j (K^T P)_j x^(j+1).
DENSE_P = np.array(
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


def advance_multirate(rhs, y, fy, st, t_end, t_pause, grid, out, p, tab, rtol, atol, max_steps, max_abs, counters,
                      mon, mr):  # fmt: skip
    """Integrate from st[ST_T] until t_end (or the first macro step past t_pause), multirate.

    Arguments as ``_solver.advance`` (``tab``: the RK45 ``Tableau``), and ``mr`` = (own_ptr,
    own_idx, child_ptr, child, stats): follower a's state indices ``own_idx[own_ptr[a]:own_ptr[a
    + 1]]``; the followers that hear a, ``child[child_ptr[a]:child_ptr[a + 1]]``; ``stats``
    (``MR_*``) accumulates the follower evaluations and the deepest level reached.
    ``st[ST_STEPS]`` counts macro steps, ``st[ST_REJECTED]`` follower steps that were refined.
    """
    own_ptr, own_idx, child_ptr, child, stats = mr
    plant = p[0]
    indptr = plant.indptr
    indices = plant.indices
    a = tab.a
    b = tab.b
    c = tab.c
    e = tab.e
    sig = mon.signals
    n = plant.n
    size = y.size
    n_grid = grid.size
    act = np.empty((MAX_LEVEL + 1, n), dtype=np.int64)
    count = np.zeros(MAX_LEVEL + 1, dtype=np.int64)
    t_start = np.empty(MAX_LEVEL + 1)
    t_stop = np.empty(MAX_LEVEL + 1)
    second = np.zeros(MAX_LEVEL + 1, dtype=np.bool_)
    k = np.empty((7, size))
    stage = np.empty(size)
    y_new = np.empty(size)
    err = np.empty(n)
    refine = np.zeros(n, dtype=np.int64)
    mark = np.full(n, -1, dtype=np.int64)
    heard = np.full(n, -1, dtype=np.int64)
    needed = np.empty(n, dtype=np.int64)
    accepted = np.empty(n, dtype=np.int64)
    states = np.empty(size, dtype=np.int64)
    gi = np.full(n, int(st[ST_GRID]), dtype=np.int64)
    dense_t = np.zeros(n)
    dense_h = np.ones(n)
    dense = np.zeros((n, 2, 5))
    empty_sig = np.empty((0, 0))
    stamp = 0
    t = st[ST_T]
    h = st[ST_H]
    steps = int(st[ST_STEPS])
    refined = int(st[ST_REJECTED])
    h_next = h
    status = RUNNING
    while True:
        if t >= t_end:
            status = SUCCESS
            break
        if t > t_pause:
            break
        if max_steps > 0 and steps >= max_steps:
            status = MAX_STEPS
            break
        min_step = smallest_step(t, t_end)
        if not (h >= min_step):
            status = classify_failure(STEP_TOO_SMALL, t, y, fy, mon)
            break
        for i in range(n):
            act[0, i] = i
            gi[i] = int(st[ST_GRID])
        count[0] = n
        level = 0
        t_start[0] = t
        t_stop[0] = t_end if t + h >= t_end else t + h
        while True:
            # One RK45 step of the followers act[level, :m] over [t_start, t_stop].
            m = count[level]
            t0 = t_start[level]
            hh = t_stop[level] - t0
            t_new = t_stop[level]
            stamp += 1
            nn = 0
            for i in range(m):
                f = act[level, i]
                mark[f] = stamp
                heard[f] = stamp
                needed[nn] = f
                nn += 1
            # The followers they hear that are not stepped with them: x and v from dense output.
            for i in range(m):
                f = act[level, i]
                for edge in range(indptr[f], indptr[f + 1]):
                    j = indices[edge]
                    if heard[j] != stamp:
                        heard[j] = stamp
                        needed[nn] = j
                        nn += 1
            # The states of the stepped followers (at the top level every state, in order).
            ns = 0
            if m == n:
                for idx in range(size):
                    states[idx] = idx
                ns = size
            else:
                for i in range(m):
                    f = act[level, i]
                    for q in range(own_ptr[f], own_ptr[f + 1]):
                        states[ns] = own_idx[q]
                        ns += 1
            for r in range(ns):
                idx = states[r]
                k[0, idx] = fy[idx]
            for s in range(1, 7):
                for r in range(ns):
                    idx = states[r]
                    acc = 0.0
                    if s < 6:
                        for j in range(s):
                            acc += a[s, j] * k[j, idx]
                    else:
                        for j in range(6):
                            acc += b[j] * k[j, idx]
                    stage[idx] = y[idx] + hh * acc
                ts = t0 + c[s] * hh if s < 6 else t_new
                for i in range(m, nn):
                    j = needed[i]
                    theta = (ts - dense_t[j]) / dense_h[j]
                    xj = dense[j, 0, 0]
                    vj = dense[j, 1, 0]
                    power = theta
                    for r in range(4):
                        xj += dense_h[j] * dense[j, 0, r + 1] * power
                        vj += dense_h[j] * dense[j, 1, r + 1] * power
                        power *= theta
                    stage[j] = xj
                    stage[n + j] = vj
                rhs(ts, stage, p, k[s], sig if s == 6 else empty_sig, counters, act[level, :m], needed[:nn])
            stats[MR_EVALUATIONS] += 6.0 * m
            if level > stats[MR_DEEPEST]:
                stats[MR_DEEPEST] = level
            for i in range(m):
                f = act[level, i]
                total = 0.0
                for q in range(own_ptr[f], own_ptr[f + 1]):
                    idx = own_idx[q]
                    y_new[idx] = stage[idx]
                    acc = 0.0
                    for j in range(7):
                        acc += e[j] * k[j, idx]
                    scale = atol + max(abs(y[idx]), abs(y_new[idx])) * rtol
                    total += (hh * acc / scale) ** 2
                value = math.sqrt(total / (own_ptr[f + 1] - own_ptr[f]))
                err[i] = value if value == value else math.inf
                refine[f] = stamp if err[i] > 1.0 else 0
            if level == 0:
                # The next macro step brings the QUANTILE of the top level's errors to about 1
                # (err is not read again in this step, so it is sorted in place).
                err[:m].sort()
                q_err = err[min(n - 1, int(QUANTILE * n))]
                factor = 10.0 if q_err == 0.0 else min(10.0, max(0.2, 0.9 * q_err**-0.2))
                h_next = hh * factor
            # The followers that hear a refined one are refined with it: their stages used its.
            for i in range(m):
                f = act[level, i]
                if refine[f] == stamp:
                    for edge in range(child_ptr[f], child_ptr[f + 1]):
                        j = child[edge]
                        if mark[j] == stamp and refine[j] != stamp:
                            refine[j] = -stamp
            n_ref = 0
            n_acc = 0
            for i in range(m):
                f = act[level, i]
                if refine[f] == stamp or refine[f] == -stamp:
                    if level < MAX_LEVEL:
                        act[level + 1, n_ref] = f
                    n_ref += 1
                else:
                    accepted[n_acc] = f
                    n_acc += 1
            refined += n_ref
            if n_acc > 0:
                slot = np.searchsorted(grid, t_new)
                status = record_agents(t_new, y_new, slot, mon, accepted, n_acc, False)
                if status != RUNNING:
                    break
                bad = False
                for i in range(n_acc):
                    f = accepted[i]
                    while gi[f] < n_grid and grid[gi[f]] <= t_new:
                        h00, h10, h01, h11 = hermite((grid[gi[f]] - t0) / hh)
                        for q in range(own_ptr[f], own_ptr[f + 1]):
                            idx = own_idx[q]
                            value = h00 * y[idx] + h10 * hh * fy[idx] + h01 * y_new[idx] + h11 * hh * k[6, idx]
                            out[gi[f], idx] = value
                        gi[f] += 1
                    dense_t[f] = t0
                    dense_h[f] = hh
                    for r in range(2):
                        idx = f if r == 0 else n + f
                        dense[f, r, 0] = y[idx]
                        for col in range(4):
                            acc = 0.0
                            for j in range(7):
                                acc += k[j, idx] * DENSE_P[j, col]
                            dense[f, r, col + 1] = acc
                    for q in range(own_ptr[f], own_ptr[f + 1]):
                        idx = own_idx[q]
                        y[idx] = y_new[idx]
                        fy[idx] = k[6, idx]
                        if not (abs(y_new[idx]) <= max_abs):
                            bad = True
                if bad:
                    status = classify_failure(DIVERGED, t_new, y, fy, mon)
                    break
            if n_ref > 0:
                if level == MAX_LEVEL or not (0.5 * hh >= min_step):
                    status = classify_failure(STEP_TOO_SMALL, t0, y, fy, mon)
                    break
                count[level + 1] = n_ref
                level += 1
                t_start[level] = t0
                t_stop[level] = t0 + 0.5 * hh
                second[level] = False
                continue
            # This interval is done: on to the second half of the deepest unfinished level.
            while level > 0 and second[level]:
                level -= 1
            if level == 0:
                break
            second[level] = True
            t_start[level] = t_stop[level]
            t_stop[level] = t_stop[level - 1]
        if status != RUNNING:
            break
        t = t_stop[0]
        steps += 1
        st[ST_GRID] = gi[0]
        h = h_next
    if status != RUNNING and status != SUCCESS:
        # Stopped partway through a macro step: the rows of the grid every follower has passed.
        lowest = gi[0]
        for i in range(n):
            lowest = min(lowest, gi[i])
        st[ST_GRID] = lowest
    st[ST_T] = t
    st[ST_H] = h
    st[ST_STATUS] = status
    st[ST_STEPS] = steps
    st[ST_REJECTED] = refined
