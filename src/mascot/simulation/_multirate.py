"""Multirate Runge-Kutta (either tableau): every follower steps with its own step size.

In a large network a few followers at a time need short steps and the rest could take far longer
ones, but a single-rate solver steps every follower with the shortest. ``advance_multirate``
refines recursively, in the manner of Savcenco, Hundsdorfer and Verwer (BIT 47, 2007): a macro
step of length H is taken by every follower; a follower whose own error norm (RMS over its
states, with SciPy's scale ``atol + rtol max(|y|, |y_new|)``) exceeds 1 is stepped again over two
half steps, together with the followers that hear it (their stages used its rejected ones) and
any follower downstream of it that a refined follower hears (on a graph with cycles, it would
otherwise feed the refined follower a value computed from its own rejected step), and so on,
halving, until each follower's own step passes. With DOP853 every follower downstream of it is
refined too: the three stages of its dense output would read the refined followers' stages, which
on graphs with cycles of 24 followers were not finite. A follower outside the set being refined
enters the refined steps through the dense output of its accepted step (SciPy's 4th-order
interpolant of RK45, DOP853's own 7th-order one): its x and v, which is all a neighbour reads of
it. H is set so that the 70 % quantile of the followers' errors at the top level is about 1 (the
tableau's step control, factors 0.2 to 10); the other 30 % are refined. Every follower is at
the same time at the end of each macro step, where the solve may pause, and where a run that
stops partway through a macro step reports its time.

The extrema, the alpha-dot denominator and the escape watch of ``_monitor`` are folded per
follower at each of its accepted steps (``record_agents``), and the output grid is filled per
follower by the same dense output as ``_solver.advance``.

The steps are ``numerics``' ``rk_stages`` and ``error_norm`` over the refined followers' states
gathered into one block, follower after follower; ``_byfollower.evaluate_coupled`` is what they
read of the closed loop (the followers they hear that are not refined with them, from the dense
output of their accepted steps). ``_plant.py`` copies this module's functions into each generated module, with
``rhs_subset`` (the right-hand side of a set of followers) bound.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ._byfollower import Coupled
from ._monitor import DIVERGED, MAX_STEPS, RUNNING, STEP_TOO_SMALL, SUCCESS, classify_failure, record_agents
from .numerics.control import accepted_factor, exponent, smallest_step
from .numerics.dense import FEED_ROWS, Feed, dop853_rows, fill_grid, record_rows
from .numerics.step import ST_GRID, error_norm, resume, rk_stages, save, take
from .numerics.tableaux import DENSE_DOP853

# Layout of the multirate statistics array.
MR_EVALUATIONS, MR_DEEPEST = range(2)
MR_STATS = 2
# The top level's error quantile that the macro step aims at 1, and the deepest halving.
QUANTILE = 0.7
MAX_LEVEL = 40


class Layout(NamedTuple):
    """Follower a's state indices ``own_idx[own_ptr[a]:own_ptr[a + 1]]`` (x, v, then its
    controller's); the followers that hear a, ``child[child_ptr[a]:child_ptr[a + 1]]``; ``stats``
    (``MR_*``) accumulates the follower evaluations and the deepest level reached."""

    own_ptr: np.ndarray
    own_idx: np.ndarray
    child_ptr: np.ndarray
    child: np.ndarray
    stats: np.ndarray


@njit(cache=True)
def _collect(level_agents, m, plant, layout, stamp, mark, heard, needed, states, offset):
    """``needed`` (the stepped followers, then those they hear) and the block ``states`` with each
    follower's start ``offset``; (nn, ns). Marks the stepped followers with ``stamp``."""
    nn = 0
    for i in range(m):
        f = level_agents[i]
        mark[f] = stamp
        heard[f] = stamp
        needed[nn] = f
        nn += 1
    for i in range(m):
        f = level_agents[i]
        for edge in range(plant.indptr[f], plant.indptr[f + 1]):
            j = plant.indices[edge]
            if heard[j] != stamp:
                heard[j] = stamp
                needed[nn] = j
                nn += 1
    ns = 0
    for i in range(m):
        f = level_agents[i]
        offset[i] = ns
        for q in range(layout.own_ptr[f], layout.own_ptr[f + 1]):
            states[ns] = layout.own_idx[q]
            ns += 1
    offset[m] = ns
    return nn, ns


@njit(cache=True)
def _split(level_agents, m, level, plant, layout, stamp, err, refine, mark, act, accepted, down, whole):
    """Mark for refinement every stepped follower whose error exceeds 1, the followers stepped
    with it that hear it (their stages used its), and every follower stepped with it downstream
    of it that a refined follower hears (it would read, from the accepted step, a value computed
    from the discarded stages: on a graph with cycles its own); with ``whole``, every follower
    stepped with it downstream of it. The next level's followers into ``act[level + 1]``, the
    accepted ones into ``accepted``; (n_refined, n_accepted). ``down``: scratch of n entries
    (marks the followers downstream)."""
    top = 0
    for i in range(m):
        f = level_agents[i]
        refine[f] = stamp if err[i] > 1.0 else 0
        down[f] = 0
    for i in range(m):
        f = level_agents[i]
        if refine[f] == stamp:
            down[f] = stamp
            accepted[top] = f  # a worklist: ``accepted`` is free until the split below
            top += 1
    while top > 0:
        top -= 1
        f = accepted[top]
        for edge in range(layout.child_ptr[f], layout.child_ptr[f + 1]):
            j = layout.child[edge]
            if mark[j] == stamp and down[j] != stamp:
                down[j] = stamp
                accepted[top] = j
                top += 1
            if mark[j] == stamp and refine[j] == 0 and (whole or refine[f] == stamp):
                refine[j] = -stamp
    changed = not whole  # with ``whole`` every follower downstream is refined already
    while changed:
        changed = False
        for i in range(m):
            f = level_agents[i]
            if refine[f] != 0:
                for edge in range(plant.indptr[f], plant.indptr[f + 1]):
                    j = plant.indices[edge]
                    if mark[j] == stamp and down[j] == stamp and refine[j] == 0:
                        refine[j] = -stamp
                        changed = True
    n_ref = 0
    n_acc = 0
    for i in range(m):
        f = level_agents[i]
        if refine[f] != 0:
            if level < MAX_LEVEL:
                act[level + 1, n_ref] = f
            n_ref += 1
        else:
            accepted[n_acc] = f
            n_acc += 1
    return n_ref, n_acc


@njit(cache=True)
def _take_accepted(stepped, accepted, offset, states, position, out, grid, gi, t0, hh, t_new, y_block, f_block,
                   y_new, k, n_stages, dense, dense7, feed, y, fy, max_abs):  # fmt: skip
    """The accepted followers' step into the full state, the output grid and the feed (their x
    and v: the first two of a follower's states, see ``Layout``); whether one diverged."""
    for i in range(stepped.size):
        position[stepped[i]] = i
    bad = False
    for f in accepted:
        a, b = offset[position[f]], offset[position[f] + 1]
        f_new = k[n_stages, a:b]
        gi[f] = fill_grid(out, states[a:b], grid, gi[f], t0, hh, t_new, y_block[a:b], f_block[a:b], y_new[a:b],
                          f_new, dense[:, a:b], dense7)  # fmt: skip
        feed.t[f] = t0
        feed.h[f] = hh
        record_rows(feed.c[f, 0], 0, y_block[a:b], k[:, a:b], dense[:, a:b], hh, dense7)
        record_rows(feed.c[f, 1], 1, y_block[a:b], k[:, a:b], dense[:, a:b], hh, dense7)
        bad = take(y_block[a:b], f_block[a:b], y_new[a:b], f_new, max_abs) or bad
        for r in range(a, b):
            y[states[r]] = y_block[r]
            fy[states[r]] = f_block[r]
    return bad


@njit(cache=True)
def _kth_smallest(values, work, m, k):
    """The k-th smallest of values[:m] (from 0), selected in ``work`` (Hoare's quickselect; no
    array made, so that the macro-step loop needs no reference counting)."""
    for i in range(m):
        work[i] = values[i]
    lo = 0
    hi = m - 1
    while lo < hi:
        pivot = work[(lo + hi) // 2]
        i = lo
        j = hi
        while i <= j:
            while work[i] < pivot:
                i += 1
            while work[j] > pivot:
                j -= 1
            if i <= j:
                work[i], work[j] = work[j], work[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            return work[k]
    return work[k]


@njit(cache=True)
def _next_interval(level, second, t_start, t_stop):
    """After an interval is done: the second half of the deepest unfinished level (0: the macro
    step is done)."""
    while level > 0 and second[level]:
        level -= 1
    if level > 0:
        second[level] = True
        t_start[level] = t_stop[level]
        t_stop[level] = t_stop[level - 1]
    return level


class Scratch(NamedTuple):
    """The work arrays of ``multirate_steps`` (see ``_scratch``)."""

    act: np.ndarray
    level_count: np.ndarray
    t_start: np.ndarray
    t_stop: np.ndarray
    second: np.ndarray
    k_buffer: np.ndarray
    dense_buffer: np.ndarray
    yl: np.ndarray
    fl: np.ndarray
    y_new: np.ndarray
    stage: np.ndarray
    sums: np.ndarray
    y_full: np.ndarray
    err: np.ndarray
    err_scratch: np.ndarray
    refine: np.ndarray
    mark: np.ndarray
    heard: np.ndarray
    needed: np.ndarray
    accepted: np.ndarray
    states: np.ndarray
    offset: np.ndarray
    position: np.ndarray
    gi: np.ndarray
    feed: Feed
    scratch_stage: np.ndarray
    scratch_deriv: np.ndarray
    no_sig: np.ndarray


@njit(cache=True)
def _scratch(n, size, n_rows, dense_rows, grid_row, dense7):
    """The work arrays of ``advance_multirate`` for n followers and ``size`` states."""
    # Each follower's last accepted step, for the followers that hear it (one step each).
    feed = Feed(np.arange(n + 1), np.zeros(n), np.ones(n), np.zeros((n, 2, FEED_ROWS)), np.arange(n), dense7)
    return Scratch(
        np.empty((MAX_LEVEL + 1, n), dtype=np.int64), np.zeros(MAX_LEVEL + 1, dtype=np.int64),
        np.empty(MAX_LEVEL + 1), np.empty(MAX_LEVEL + 1), np.zeros(MAX_LEVEL + 1, dtype=np.bool_),
        np.empty(n_rows * size), np.empty(dense_rows * size), np.empty(size), np.empty(size), np.empty(size),
        np.empty(size), np.empty(size), np.empty(size), np.empty(n), np.empty(n), np.zeros(n, dtype=np.int64),
        np.full(n, -1, dtype=np.int64), np.full(n, -1, dtype=np.int64), np.empty(n, dtype=np.int64),
        np.empty(n, dtype=np.int64), np.empty(size, dtype=np.int64), np.empty(n + 1, dtype=np.int64),
        np.empty(n, dtype=np.int64), np.full(n, grid_row, dtype=np.int64), feed, np.empty(size), np.empty(size),
        np.empty((0, 0)),
    )  # fmt: skip


def advance_multirate(net, y, fy, st, t_end, t_pause, grid, out, opts, mon, layout):
    """Integrate from st[ST_T] until t_end (or the first macro step past t_pause), multirate.

    Arguments as ``_solver.advance``, with ``net`` the ``Network`` (parameters, counters) and
    ``layout`` the ``Layout`` of the followers' states. ``st[ST_STEPS]`` counts macro steps,
    ``st[ST_REJECTED]`` follower steps that were refined.
    """
    tab = opts.tab
    n_rows = tab.b.size + 1 + tab.c_extra.size
    work = _scratch(net.p[0].n, y.size, n_rows, tab.d.shape[0] + 3, int(st[ST_GRID]), tab.dense_kind == DENSE_DOP853)
    multirate_steps(net, y, fy, st, t_end, t_pause, grid, out, opts, mon, layout, work)


def multirate_steps(net, y, fy, st, t_end, t_pause, grid, out, opts, mon, layout, work):
    """The macro steps of ``advance_multirate``, with its ``Scratch``. Compiled without reference
    counting, as ``_solver.steps_until``: it allocates nothing."""
    plant = net.p[0]
    n = plant.n
    tab = opts.tab
    n_stages = tab.b.size
    dense7 = tab.dense_kind == DENSE_DOP853
    n_rows = n_stages + 1 + tab.c_extra.size
    (act, count, t_start, t_stop, second, k_buffer, dense_buffer, yl, fl, y_new, stage, sums, y_full, err,
     err_scratch, refine, mark, heard, needed, accepted, states, offset, position, gi, feed, scratch_stage,
     scratch_deriv, no_sig) = work  # the fields of Scratch, in order  # fmt: skip
    expo = exponent(tab)
    stamp = 0
    t, h, steps, refined, err_previous = resume(st)
    h_next = h
    status = RUNNING
    while True:
        if t >= t_end:
            status = SUCCESS
            break
        if t > t_pause:
            break
        if opts.max_steps > 0 and steps >= opts.max_steps:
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
            # One step of the followers act[level, :m] over [t_start, t_stop], as one block.
            m = count[level]
            t0 = t_start[level]
            hh = t_stop[level] - t0
            t_new = t_stop[level]
            stamp += 1
            nn, ns = _collect(act[level], m, plant, layout, stamp, mark, heard, needed, states, offset)
            for r in range(ns):
                yl[r] = y[states[r]]
                fl[r] = fy[states[r]]
            k = k_buffer[: n_rows * ns].reshape((n_rows, ns))
            ctx = Coupled(net.p, net.counters, act[level, :m], needed[:nn], states[:ns], needed[m:nn], needed[m:nn], n,
                          feed, scratch_stage, scratch_deriv)  # fmt: skip
            rk_stages(ctx, t0, hh, t_new, yl[:ns], fl[:ns], k, y_new[:ns], stage[:ns], sums[:ns], tab, mon.signals,
                      no_sig)  # fmt: skip
            layout.stats[MR_EVALUATIONS] += float(n_stages * m)
            if level > layout.stats[MR_DEEPEST]:
                layout.stats[MR_DEEPEST] = level
            for i in range(m):
                a, b = offset[i], offset[i + 1]
                value = error_norm(tab, k[:, a:b], yl[a:b], y_new[a:b], hh, opts.rtol, opts.atol, sums[a:b])
                err[i] = value if value == value else math.inf
            if level == 0:
                # The next macro step brings the QUANTILE of the top level's errors to about 1.
                q_err = _kth_smallest(err, err_scratch, m, min(n - 1, int(QUANTILE * n)))
                h_next = hh * accepted_factor(q_err, err_previous, expo, tab.beta, False)
                err_previous = max(q_err, 1e-4)
            n_ref, n_acc = _split(act[level], m, level, plant, layout, stamp, err, refine, mark, act, accepted,
                                  position, dense7)  # fmt: skip
            refined += n_ref
            if n_acc > 0:
                for r in range(ns):
                    y_full[states[r]] = y_new[r]
                slot = np.searchsorted(grid, t_new)
                status = record_agents(t_new, y_full, slot, mon, accepted, n_acc, False)
                if status != RUNNING:
                    break
                dense = dense_buffer[: (tab.d.shape[0] + 3) * ns].reshape((tab.d.shape[0] + 3, ns))
                if dense7:
                    dop853_rows(ctx, t0, hh, yl[:ns], fl[:ns], y_new[:ns], k, dense, stage[:ns], sums[:ns], tab, no_sig)
                    layout.stats[MR_EVALUATIONS] += float(tab.c_extra.size * m)
                bad = _take_accepted(
                    act[level, :m], accepted[:n_acc], offset, states, position, out, grid, gi, t0, hh, t_new, yl, fl,
                    y_new, k, n_stages, dense, dense7, feed, y, fy, opts.max_abs,
                )  # fmt: skip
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
            level = _next_interval(level, second, t_start, t_stop)
            if level == 0:
                break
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
    save(st, t, h, status, steps, refined, err_previous)
