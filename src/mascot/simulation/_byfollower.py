"""One follower's solve, with the followers it hears read from the dense output of their solves.

When no cycle runs through the followers' graph, the closed loop is block lower-triangular:
follower i's equations read its own states and the x, v of the followers it hears, nothing else.
The followers can then be solved one at a time, everyone heard before whoever hears them, each
with its own adaptive steps and its own error norm (RMS over its states, SciPy's scale), and a
neighbour's x and v at any stage time come from the interpolant of the neighbour's accepted
steps: SciPy's for either method (RK45's 4th-order, DOP853's 7th-order one).
``mascot.simulation.byfollower`` orders the solves and shares them between the runs of a sweep.

``advance_follower`` is compiled per plant by ``_plant.py`` with ``rhs`` bound to the generated
``rhs_subset``, like ``_multirate.advance_multirate``.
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
from ._multirate import DENSE_P  # noqa: F401  (read by the generated module)
from ._solver import (  # noqa: F401  (read by the generated module)
    ERROR_DOP853,
    ST_ERR_PREVIOUS,
    ST_GRID,
    ST_H,
    ST_REJECTED,
    ST_STATUS,
    ST_STEPS,
    ST_T,
    hermite,
    smallest_step,
)

# Coefficients kept per recorded step and variable (x, v): the value at the step's start, then
# DOP853's seven interpolant rows, or RK45's four (times h; the last three unused).
FEED_ROWS = 8


def feed_value(q, tau, feed_ptr, feed_t, feed_h, feed_c, cursor, var, dense7):
    """Variable ``var`` (0: x, 1: v) of neighbour ``q`` at time ``tau``, from its recorded steps
    ``feed_ptr[q]:feed_ptr[q + 1]``; ``cursor[q]``: the step last read (stage times move slowly)."""
    lo = feed_ptr[q]
    hi = feed_ptr[q + 1]
    m = cursor[q]
    while m + 1 < hi and tau > feed_t[m] + feed_h[m]:
        m += 1
    while m > lo and tau < feed_t[m]:
        m -= 1
    cursor[q] = m
    x = (tau - feed_t[m]) / feed_h[m]
    if dense7:
        # As _solver.advance's DOP853 interpolant: nested, even positions from the last take x.
        acc = 0.0
        for r in range(6, -1, -1):
            acc += feed_c[m, var, 1 + r]
            acc *= x if (6 - r) % 2 == 0 else 1.0 - x
        return feed_c[m, var, 0] + acc
    acc = 0.0
    power = x
    for r in range(4):
        acc += feed_c[m, var, 1 + r] * power
        power *= x
    return feed_c[m, var, 0] + acc


def feed_neighbours(stage, tau, n, nb, feed_ptr, feed_t, feed_h, feed_c, cursor, dense7):
    """x and v of every neighbour ``nb`` at time ``tau`` into ``stage`` (see ``feed_value``)."""
    for r in range(nb.size):
        j = nb[r]
        stage[j] = feed_value(r, tau, feed_ptr, feed_t, feed_h, feed_c, cursor, 0, dense7)
        stage[n + j] = feed_value(r, tau, feed_ptr, feed_t, feed_h, feed_c, cursor, 1, dense7)


def advance_follower(rhs, y, fy, st, t_end, t_pause, grid, out, p, tab, rtol, atol, max_steps, max_abs, counters,
                     mon, fol):  # fmt: skip
    """Integrate follower ``agent[0]``'s states from st[ST_T] until t_end (or the first step past
    t_pause, status RUNNING, to be resumed with the same steps); y, fy updated in place.

    As ``_solver.advance`` (same step-size control and failure names), over the follower's state
    indices ``own`` alone. ``fol`` = (agent, needed, own, nb, feed_ptr, feed_t, feed_h, feed_c,
    cursor, rec_t, rec_h, rec_c, rec_n): ``needed`` is the agent and the followers it hears, ``nb``
    those it hears, whose x and v are read from their recorded steps (``feed_*``, see
    ``feed_value``) at every stage; when ``rec_t`` is not empty, each accepted step's start,
    length and interpolant of the agent's x and v are written at row ``rec_n[0]`` of ``rec_*``,
    and the solve returns (status RUNNING) when they are full, to be resumed with larger ones.
    """
    agent, needed, own, nb, feed_ptr, feed_t, feed_h, feed_c, cursor, rec_t, rec_h, rec_c, rec_n = fol
    n = p[0].n
    i_agent = agent[0]
    a = tab.a
    b = tab.b
    c = tab.c
    e = tab.e
    e3 = tab.e3
    e5 = tab.e5
    d = tab.d
    sig = mon.signals
    n_stages = b.size
    dop853 = tab.error_kind == ERROR_DOP853
    dense7 = dop853
    n_extra = tab.c_extra.size
    m_own = own.size
    n_nb = nb.size
    recording = rec_t.size > 0
    beta = tab.beta
    expo = -1.0 / (tab.error_order + 1.0) + 0.75 * beta
    err_previous = st[ST_ERR_PREVIOUS]
    # The follower's states gathered into contiguous arrays (the stage sums vectorise over them);
    # the full-length ``stage`` and ``deriv`` are what the right-hand side reads and writes.
    yl = np.empty(m_own)
    fl = np.empty(m_own)
    for q in range(m_own):
        yl[q] = y[own[q]]
        fl[q] = fy[own[q]]
    k = np.empty((n_stages + 1 + n_extra, m_own))
    dense = np.empty((d.shape[0] + 3, m_own))
    y_new = np.empty(m_own)
    f_new = np.empty(m_own)
    sums = np.empty(m_own)
    stage = y.copy()
    deriv = np.empty(y.size)
    empty_sig = np.empty((0, 0))
    # Where the follower's x and v sit among its own states (for the record).
    q_x = 0
    q_v = 0
    for q in range(m_own):
        if own[q] == i_agent:
            q_x = q
        if own[q] == n + i_agent:
            q_v = q
    t = st[ST_T]
    h = st[ST_H]
    gi = int(st[ST_GRID])
    steps = int(st[ST_STEPS])
    rejected = int(st[ST_REJECTED])
    status = RUNNING
    failed = False
    while True:
        if t >= t_end:
            status = SUCCESS
            break
        if max_steps > 0 and steps >= max_steps:
            status = MAX_STEPS
            break
        if t > t_pause:
            break
        if recording and rec_n[0] >= rec_t.size:
            break
        min_step = smallest_step(t, t_end)
        rejected_here = False
        while True:
            if not (h >= min_step):
                status = STEP_TOO_SMALL
                break
            t_new = t + h
            if t_new >= t_end:
                t_new = t_end
            hh = t_new - t
            for q in range(m_own):
                k[0, q] = fl[q]
            for s in range(1, n_stages):
                for q in range(m_own):
                    sums[q] = 0.0
                for j in range(s):
                    coef = a[s, j]
                    for q in range(m_own):
                        sums[q] += coef * k[j, q]
                for q in range(m_own):
                    stage[own[q]] = yl[q] + hh * sums[q]
                ts = t + c[s] * hh
                feed_neighbours(stage, ts, n, nb, feed_ptr, feed_t, feed_h, feed_c, cursor, dense7)
                rhs(ts, stage, p, deriv, empty_sig, counters, agent, needed)
                for q in range(m_own):
                    k[s, q] = deriv[own[q]]
            for q in range(m_own):
                sums[q] = 0.0
            for j in range(n_stages):
                coef = b[j]
                for q in range(m_own):
                    sums[q] += coef * k[j, q]
            for q in range(m_own):
                y_new[q] = yl[q] + hh * sums[q]
                stage[own[q]] = y_new[q]
            feed_neighbours(stage, t_new, n, nb, feed_ptr, feed_t, feed_h, feed_c, cursor, dense7)
            rhs(t_new, stage, p, deriv, sig, counters, agent, needed)
            for q in range(m_own):
                f_new[q] = deriv[own[q]]
                k[n_stages, q] = f_new[q]
            if dop853:
                err5 = 0.0
                err3 = 0.0
                for q in range(m_own):
                    scale = atol + max(abs(yl[q]), abs(y_new[q])) * rtol
                    a5 = 0.0
                    a3 = 0.0
                    for j in range(n_stages + 1):
                        a5 += e5[j] * k[j, q]
                        a3 += e3[j] * k[j, q]
                    err5 += (a5 / scale) ** 2
                    err3 += (a3 / scale) ** 2
                if err5 == 0.0 and err3 == 0.0:
                    err = 0.0
                else:
                    err = hh * err5 / math.sqrt((err5 + 0.01 * err3) * m_own)
            else:
                for q in range(m_own):
                    sums[q] = 0.0
                for j in range(n_stages + 1):
                    coef = e[j]
                    for q in range(m_own):
                        sums[q] += coef * k[j, q]
                err = 0.0
                for q in range(m_own):
                    scale = atol + max(abs(yl[q]), abs(y_new[q])) * rtol
                    err += (hh * sums[q] / scale) ** 2
                err = math.sqrt(err / m_own)
            if err < 1.0:
                factor = 10.0 if err == 0.0 else min(10.0, max(0.2, 0.9 * err**expo * err_previous**beta))
                err_previous = max(err, 1e-4)
                if rejected_here:
                    factor = min(factor, 1.0)
                h = hh * factor
                break
            if err == err:
                h = hh * max(0.2, 0.9 * err**expo)
            else:
                h = hh * 0.2
            rejected_here = True
            rejected += 1
        if status != RUNNING:
            failed = True
            break
        slot = gi
        while slot < grid.size and grid[slot] < t_new:
            slot += 1
        # ``stage`` holds the accepted state (own states and neighbours at t_new).
        status = record_agents(t_new, stage, slot, mon, agent, 1, False)
        if status != RUNNING:
            break
        on_grid = gi < grid.size and grid[gi] <= t_new
        if dense7 and (recording or on_grid):
            # DOP853's interpolant: three more stages, then seven coefficient rows (as advance).
            for s in range(n_extra):
                row = n_stages + 1 + s
                for q in range(m_own):
                    sums[q] = 0.0
                for j in range(row):
                    coef = tab.a_extra[s, j]
                    for q in range(m_own):
                        sums[q] += coef * k[j, q]
                for q in range(m_own):
                    stage[own[q]] = yl[q] + hh * sums[q]
                ts = t + tab.c_extra[s] * hh
                feed_neighbours(stage, ts, n, nb, feed_ptr, feed_t, feed_h, feed_c, cursor, dense7)
                rhs(ts, stage, p, deriv, empty_sig, counters, agent, needed)
                for q in range(m_own):
                    k[row, q] = deriv[own[q]]
            for q in range(m_own):
                delta = y_new[q] - yl[q]
                dense[0, q] = delta
                dense[1, q] = hh * fl[q] - delta
                dense[2, q] = 2.0 * delta - hh * (f_new[q] + fl[q])
            for r in range(d.shape[0]):
                for q in range(m_own):
                    sums[q] = 0.0
                for j in range(k.shape[0]):
                    coef = d[r, j]
                    for q in range(m_own):
                        sums[q] += coef * k[j, q]
                for q in range(m_own):
                    dense[3 + r, q] = hh * sums[q]
        if recording:
            m = rec_n[0]
            rec_t[m] = t
            rec_h[m] = hh
            for var in range(2):
                q = q_x if var == 0 else q_v
                rec_c[m, var, 0] = yl[q]
                if dense7:
                    for r in range(7):
                        rec_c[m, var, 1 + r] = dense[r, q]
                else:
                    for col in range(4):
                        acc = 0.0
                        for j in range(7):
                            acc += k[j, q] * DENSE_P[j, col]
                        rec_c[m, var, 1 + col] = hh * acc
            rec_n[0] = m + 1
        while gi < grid.size and grid[gi] <= t_new:
            x = (grid[gi] - t) / hh
            if dense7:
                for q in range(m_own):
                    acc = 0.0
                    for r in range(dense.shape[0] - 1, -1, -1):
                        acc += dense[r, q]
                        acc *= x if (dense.shape[0] - 1 - r) % 2 == 0 else 1.0 - x
                    out[gi, own[q]] = yl[q] + acc
            else:
                h00, h10, h01, h11 = hermite(x)
                for q in range(m_own):
                    out[gi, own[q]] = h00 * yl[q] + h10 * hh * fl[q] + h01 * y_new[q] + h11 * hh * f_new[q]
            gi += 1
        t = t_new
        steps += 1
        bad = False
        for q in range(m_own):
            yl[q] = y_new[q]
            fl[q] = f_new[q]
            if not (abs(y_new[q]) <= max_abs):
                bad = True
        if bad:
            status = DIVERGED
            failed = True
            break
    # Back into the full-length state: the follower's own entries (and its derivative).
    for q in range(m_own):
        y[own[q]] = yl[q]
        fy[own[q]] = fl[q]
    for r in range(n_nb):
        j = nb[r]
        y[j] = stage[j]
        y[n + j] = stage[n + j]
    if failed:
        status = classify_failure(status, t, y, fy, mon)
    st[ST_T] = t
    st[ST_H] = h
    st[ST_GRID] = gi
    st[ST_STATUS] = status
    st[ST_STEPS] = steps
    st[ST_REJECTED] = rejected
    st[ST_ERR_PREVIOUS] = err_previous
