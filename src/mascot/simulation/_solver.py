"""The single-rate loop: a block of states stepped together with adaptive steps.

``advance`` integrates a ``Block`` of states (every state of the network, or one follower's
states, see ``_byfollower``) from ``st[ST_T]`` to ``t_end`` with the pieces of ``numerics``: the
tableau's trial steps until one passes the error test (``attempt``), the extrema of every
accepted step (``record``), the dense output onto the grid, and a record of the block's x and v
for the followers that hear it. The loop can pause after the first accepted step that passes
``t_pause`` and be resumed with the same state, which gives exactly the step sequence of an
uninterrupted run (used for progress bars). A step size that is not finite, or that falls below
10 spacings of max(|t|, t_end/1000), stops the solve, and ``_monitor.classify_failure`` names the
stop.

What a kind of loop reads of the closed loop is its ``evaluate``, ``record`` and ``finish``
(here: the whole network's ``rhs``; ``_sampled.evaluate_held`` between a digital controller's
samples).
``_plant.py`` copies ``advance`` and the numerics it calls into each generated module once per
kind, with those three bound; ``rhs`` is then a global numba inlines and caches on disk.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ._generated import finish, record, rhs
from ._monitor import DIVERGED, MAX_STEPS, RUNNING, SUCCESS, classify_failure, record_step
from .numerics.control import smallest_step
from .numerics.dense import FEED_ROWS, dop853_rows, fill_grid, keep_step
from .numerics.step import ST_GRID, ST_STATUS, ST_T, attempt, resume, save, take
from .numerics.tableaux import DENSE_DOP853


class Block(NamedTuple):
    """The states a loop integrates, ``own`` (indices into the full state), and a record of their
    accepted steps for whoever reads them: when ``rec_t`` is not empty, each step's start, length
    and interpolant of x and v (``own[q_x]``, ``own[q_v]``) go to row ``rec_n[0]`` of ``rec_*``,
    and the loop returns (status RUNNING) when they are full, to be resumed with larger ones."""

    own: np.ndarray
    rec_t: np.ndarray
    rec_h: np.ndarray
    rec_c: np.ndarray
    rec_n: np.ndarray
    q_x: int
    q_v: int


@njit(cache=True)
def whole(size):
    """The ``Block`` of every state, with no record."""
    return Block(np.arange(size), np.empty(0), np.empty(0), np.zeros((0, 2, FEED_ROWS)), np.zeros(1, np.int64), 0, 0)


class Network(NamedTuple):
    """What ``evaluate_network`` needs: the packed parameters and the evaluation counters."""

    p: tuple
    counters: np.ndarray


def evaluate_network(ctx, t, y, dy, sig):
    rhs(t, y, ctx.p, dy, sig, ctx.counters)


def record_network(ctx, t_new, y_new, slot, mon):
    return record_step(t_new, y_new, slot, mon)


def finish_network(ctx, y):
    return None


class Scratch(NamedTuple):
    """The work arrays of ``advance`` for a block of m states: the stage derivatives ``k`` (with
    DOP853's extra stages), the dense rows, the new state, one stage and the stage sums."""

    k: np.ndarray
    dense: np.ndarray
    y_new: np.ndarray
    stage: np.ndarray
    sums: np.ndarray
    no_sig: np.ndarray


@njit(cache=True)
def scratch(tab, m):
    """The ``Scratch`` of a block of m states stepped with tableau ``tab``."""
    k = np.empty((tab.b.size + 1 + tab.c_extra.size, m))
    return Scratch(k, np.empty((tab.d.shape[0] + 3, m)), np.empty(m), np.empty(m), np.empty(m), np.empty((0, 0)))


def advance(ctx, y, fy, st, t_end, t_pause, grid, out, opts, mon, block):
    """Integrate ``block``'s states from st[ST_T] until t_end (or the first step past t_pause);
    y, fy (full length) updated in place; ``out[g]`` receives them at ``grid[g]`` for every grid
    time passed; ``opts`` a ``StepOptions``; ``mon`` what ``record`` watches (its signals
    receive those of every trial step); ``st`` the solver state (``ST_*``), read and written."""
    own = block.own
    m = own.size
    yl = np.empty(m)
    fl = np.empty(m)
    for q in range(m):
        yl[q] = y[own[q]]
        fl[q] = fy[own[q]]
    failed = steps_until(ctx, yl, fl, st, t_end, t_pause, grid, out, opts, mon, block, scratch(opts.tab, m))
    for q in range(m):
        y[own[q]] = yl[q]
        fy[own[q]] = fl[q]
    finish(ctx, y)
    if failed:
        st[ST_STATUS] = classify_failure(int(st[ST_STATUS]), st[ST_T], y, fy, mon)


def steps_until(ctx, y, fy, st, t_end, t_pause, grid, out, opts, mon, block, work):
    """The steps of ``advance`` over the block's own states ``y``, ``fy`` (gathered there); whether
    the solve failed (its status, in ``st``, still to be named by ``classify_failure``).

    Compiled without reference counting (see ``_plant._loop_source``): each step passes the
    monitor, the block and the options on, and counting their arrays' references cost 15 % of a
    Case 1 solve."""
    tab = opts.tab
    own = block.own
    k = work.k
    dense = work.dense
    y_new = work.y_new
    f_new = k[tab.b.size]
    sig = mon.signals
    rec_n = block.rec_n
    rec_size = block.rec_t.size
    dense7 = tab.dense_kind == DENSE_DOP853
    recording = rec_size > 0
    t, h, steps, rejected, err_previous = resume(st)
    gi = int(st[ST_GRID])
    status = RUNNING
    failed = False
    while True:
        if t >= t_end:
            status = SUCCESS
            break
        if opts.max_steps > 0 and steps >= opts.max_steps:
            status = MAX_STEPS
            break
        if t > t_pause or (recording and rec_n[0] >= rec_size):
            break
        status, t_new, hh, h, err_previous, rejections = attempt(
            ctx, t, h, t_end, smallest_step(t, t_end), y, fy, k, y_new, work.stage, work.sums, opts, sig,
            work.no_sig, err_previous,
        )  # fmt: skip
        rejected += rejections
        if status != RUNNING:
            failed = True
            break
        # The envelope slot of t_new: the first grid time >= t_new.
        slot = gi
        while slot < grid.size and grid[slot] < t_new:
            slot += 1
        status = record(ctx, t_new, y_new, slot, mon)
        if status != RUNNING:
            break
        if dense7 and (recording or (gi < grid.size and grid[gi] <= t_new)):
            dop853_rows(ctx, t, hh, y, fy, y_new, k, dense, work.stage, work.sums, tab, work.no_sig)
        if recording:
            keep_step(block, t, hh, y, k, dense, dense7)
        gi = fill_grid(out, own, grid, gi, t, hh, t_new, y, fy, y_new, f_new, dense, dense7)
        t = t_new
        steps += 1
        if take(y, fy, y_new, f_new, opts.max_abs):
            status = DIVERGED
            failed = True
            break
    st[ST_GRID] = gi
    save(st, t, h, status, steps, rejected, err_previous)
    return failed
