"""One explicit Runge-Kutta step over a contiguous block of states, with its error norm.

The block is what a loop integrates: every state of the network, or one follower's states
gathered together (``advance_coupled``), or the followers being refined (``advance_multirate``).
The right-hand side is reached through ``evaluate(ctx, t, block_state, block_derivative, sig)``:
the loop's own function, which scatters the block into the full state, supplies what the block
reads from outside it (neighbours' x and v from their dense output) and gathers the derivative.
``rk_stages`` and ``attempt`` call it, so they are among the functions ``_plant.py`` copies into
each generated module once per kind of loop; the others here are compiled once for all.

Stage sums run with the state index innermost (contiguous, vectorised), each entry summed over
the stages in the order of a stage-innermost loop: the same numbers either way.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit

from .._generated import evaluate
from .._monitor import RUNNING, STEP_TOO_SMALL
from .control import accepted_factor, rejected_factor
from .tableaux import ERROR_DOP853, Tableau

# Layout of the solver state array a loop resumes from.
ST_T, ST_H, ST_GRID, ST_STATUS, ST_STEPS, ST_REJECTED, ST_ERR_PREVIOUS = range(7)
ST_SIZE = 7


@njit(cache=True, inline="always")
def resume(st):
    """(t, h, steps, rejected, err_previous) of a solver state, to go on from."""
    return st[ST_T], st[ST_H], int(st[ST_STEPS]), int(st[ST_REJECTED]), st[ST_ERR_PREVIOUS]


@njit(cache=True, inline="always")
def save(st, t, h, status, steps, rejected, err_previous):
    """Write back what ``resume`` reads, and the status (the grid row is each loop's own)."""
    st[ST_T] = t
    st[ST_H] = h
    st[ST_STATUS] = status
    st[ST_STEPS] = steps
    st[ST_REJECTED] = rejected
    st[ST_ERR_PREVIOUS] = err_previous


class StepOptions(NamedTuple):
    """What a loop's steps obey: the tableau, the tolerances, the step cap (0: none) and the
    bound on |state| beyond which a solve stops as diverged."""

    tab: Tableau
    rtol: float
    atol: float
    max_steps: int
    max_abs: float


@njit(cache=True, inline="always")
def weighted_sum(k, coefs, count, sums):
    """sums = sum over j < count of coefs[j] k[j]."""
    m = sums.size
    for q in range(m):
        sums[q] = 0.0
    for j in range(count):
        coef = coefs[j]
        for q in range(m):
            sums[q] += coef * k[j, q]


@njit(cache=True, inline="always")
def combine(y, k, coefs, row, count, hh, out, sums):
    """out = y + hh sum over j < count of coefs[row, j] k[j]: a stage, or the new state (the
    coefficient matrix and its row, not a view of the row: no array made per stage)."""
    m = sums.size
    for q in range(m):
        sums[q] = 0.0
    for j in range(count):
        coef = coefs[row, j]
        for q in range(m):
            sums[q] += coef * k[j, q]
    for q in range(y.size):
        out[q] = y[q] + hh * sums[q]


@njit(cache=True, inline="always")
def error_norm(tab, k, y, y_new, hh, rtol, atol, sums):
    """The RMS error estimate of a step, scaled as SciPy's (``atol + rtol max(|y|, |y_new|)``):
    RK45's 4th-order difference, or DOP853's blend of its 5th- and 3rd-order estimates."""
    m = y.size
    n_stages = tab.b.size
    if tab.error_kind == ERROR_DOP853:
        err5 = 0.0
        err3 = 0.0
        for q in range(m):
            scale = atol + max(abs(y[q]), abs(y_new[q])) * rtol
            a5 = 0.0
            a3 = 0.0
            for j in range(n_stages + 1):
                a5 += tab.e5[j] * k[j, q]
                a3 += tab.e3[j] * k[j, q]
            err5 += (a5 / scale) ** 2
            err3 += (a3 / scale) ** 2
        if err5 == 0.0 and err3 == 0.0:
            return 0.0
        return hh * err5 / math.sqrt((err5 + 0.01 * err3) * m)
    weighted_sum(k, tab.e, n_stages + 1, sums)
    err = 0.0
    for q in range(m):
        scale = atol + max(abs(y[q]), abs(y_new[q])) * rtol
        err += (hh * sums[q] / scale) ** 2
    return math.sqrt(err / m)


@njit(cache=True, inline="always")
def take(y, fy, y_new, f_new, max_abs):
    """y, fy = y_new, f_new; whether some new state is beyond max_abs (or not finite)."""
    bad = False
    for q in range(y.size):
        y[q] = y_new[q]
        fy[q] = f_new[q]
        if not (abs(y_new[q]) <= max_abs):
            bad = True
    return bad


def rk_stages(ctx, t, hh, t_new, y, fy, k, y_new, stage, sums, tab, sig, no_sig):
    """The stages of one step from (t, y) to t_new = t + hh (as rounded), fy = f(t, y): k[0] = fy,
    k[s] the stage derivatives, y_new the new state and k[n_stages] its derivative, evaluated
    with the signal rows ``sig`` (the stages with ``no_sig``, which has none)."""
    n_stages = tab.b.size
    for q in range(y.size):
        k[0, q] = fy[q]
    for s in range(1, n_stages):
        combine(y, k, tab.a, s, s, hh, stage, sums)
        evaluate(ctx, t + tab.c[s] * hh, stage, k[s], no_sig)
    combine(y, k, tab.b.reshape((1, n_stages)), 0, n_stages, hh, y_new, sums)
    evaluate(ctx, t_new, y_new, k[n_stages], sig)


def attempt(ctx, t, h, t_end, min_step, y, fy, k, y_new, stage, sums, opts, sig, no_sig, err_previous):
    """Trial steps from (t, y) from length h on, shrunk until one passes the error test.

    Returns (status, t_new, hh, h_next, err_previous, rejections): RUNNING and the accepted
    step (y_new, k), or STEP_TOO_SMALL when the step fell below ``min_step`` or is not finite.
    """
    tab = opts.tab
    expo = -1.0 / (tab.error_order + 1.0) + 0.75 * tab.beta
    rejected_here = False
    rejections = 0
    while True:
        # Written so that a NaN step (a non-finite error estimate) also stops.
        if not (h >= min_step):
            return STEP_TOO_SMALL, t, 0.0, h, err_previous, rejections
        t_new = t + h
        if t_new >= t_end:
            t_new = t_end
        hh = t_new - t
        rk_stages(ctx, t, hh, t_new, y, fy, k, y_new, stage, sums, tab, sig, no_sig)
        err = error_norm(tab, k, y, y_new, hh, opts.rtol, opts.atol, sums)
        if err < 1.0:
            factor = accepted_factor(err, err_previous, expo, tab.beta, rejected_here)
            return RUNNING, t_new, hh, hh * factor, max(err, 1e-4), rejections
        # Also taken when err is NaN (a non-finite stage): shrink and retry.
        h = hh * rejected_factor(err, expo)
        rejected_here = True
        rejections += 1
