"""Dense output: the solution between the ends of an accepted step.

Three interpolants: the cubic Hermite one from the values and derivatives at both ends (RK45's
output grid), SciPy's 4th-order one of RK45 (``RK45_P``: what a neighbour reads of an RK45 solve),
and DOP853's own 7th-order one (three more stages, ``dop853_rows``). A ``Feed`` holds recorded steps
of one or more followers' x and v (a value and seven coefficient rows each) and ``feed_value``
reads them at any time: the neighbours of a follower solved alone (``advance_coupled``) and of
the followers being refined (``advance_multirate``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .._generated import evaluate
from .step import combine, weighted_sum
from .tableaux import RK45_P

# Coefficients kept per recorded step and variable (x, v): the value at the step's start, then
# DOP853's seven interpolant rows, or RK45's four (times h; the last three unused).
FEED_ROWS = 8


class Feed(NamedTuple):
    """Recorded steps: those of source ``r`` are rows ``ptr[r]:ptr[r + 1]``, each starting at
    ``t`` with length ``h`` and coefficients ``c[row, var]`` (var 0: x, 1: v; see ``FEED_ROWS``);
    ``cursor[r]``: the row last read (stage times move slowly); ``dense7``: DOP853's rows."""

    ptr: np.ndarray
    t: np.ndarray
    h: np.ndarray
    c: np.ndarray
    cursor: np.ndarray
    dense7: bool


def no_feed(dense7: bool) -> Feed:
    """A ``Feed`` with no source (one unread row, so that every array has an element)."""
    ptr = np.zeros(1, dtype=np.int64)
    return Feed(ptr, np.zeros(1), np.ones(1), np.zeros((1, 2, FEED_ROWS)), ptr.copy(), dense7)


@njit(cache=True)
def hermite(s):
    """The cubic Hermite weights at s in [0, 1] of (y0, h f0, y1, h f1) over one step."""
    return (1.0 + 2.0 * s) * (1.0 - s) ** 2, s * (1.0 - s) ** 2, s * s * (3.0 - 2.0 * s), s * s * (s - 1.0)


@njit(cache=True)
def dop853_increment(rows, x):
    """y(t + x h) - y(t) from DOP853's seven rows of one state (as scipy's Dop853DenseOutput):
    F0 x + F1 x(1-x) + F2 x^2(1-x) + ..., nested; counting from the last row, even positions
    take x and odd ones 1 - x."""
    last = rows.size - 1
    acc = 0.0
    for r in range(last, -1, -1):
        acc += rows[r]
        acc *= x if (last - r) % 2 == 0 else 1.0 - x
    return acc


def dop853_rows(ctx, t, hh, y, fy, y_new, k, dense, stage, sums, tab, no_sig):
    """DOP853's interpolant of the accepted step (t, y) -> (t + hh, y_new): three more stages
    (k's last rows), then the seven rows ``dense``."""
    n_stages = tab.b.size
    for s in range(tab.c_extra.size):
        row = n_stages + 1 + s
        combine(y, k, tab.a_extra, s, row, hh, stage, sums)
        evaluate(ctx, t + tab.c_extra[s] * hh, stage, k[row], no_sig)
    for q in range(y.size):
        delta = y_new[q] - y[q]
        dense[0, q] = delta
        dense[1, q] = hh * fy[q] - delta
        dense[2, q] = 2.0 * delta - hh * (k[n_stages, q] + fy[q])
    for r in range(tab.d.shape[0]):
        weighted_sum(k, tab.d[r], k.shape[0], sums)
        for q in range(y.size):
            dense[3 + r, q] = hh * sums[q]


@njit(cache=True, inline="always")
def fill_grid(out, own, grid, gi, t, hh, t_new, y, fy, y_new, f_new, dense, dense7):
    """Rows ``out[g, own]`` for every grid time in (t, t_new] from gi on, from DOP853's rows or
    the cubic Hermite interpolant; the next grid index."""
    while gi < grid.size and grid[gi] <= t_new:
        x = (grid[gi] - t) / hh
        if dense7:
            for q in range(own.size):
                out[gi, own[q]] = y[q] + dop853_increment(dense[:, q], x)
        else:
            h00, h10, h01, h11 = hermite(x)
            for q in range(own.size):
                out[gi, own[q]] = h00 * y[q] + h10 * hh * fy[q] + h01 * y_new[q] + h11 * hh * f_new[q]
        gi += 1
    return gi


@njit(cache=True)
def record_rows(c, q, y, k, dense, hh, dense7):
    """The feed coefficients ``c`` (FEED_ROWS) of state q over an accepted step of length hh."""
    c[0] = y[q]
    if dense7:
        for r in range(7):
            c[1 + r] = dense[r, q]
        return
    for col in range(4):
        acc = 0.0
        for j in range(7):
            acc += k[j, q] * RK45_P[j, col]
        c[1 + col] = hh * acc


@njit(cache=True, inline="always")
def feed_value(feed, r, tau, var):
    """Variable ``var`` (0: x, 1: v) of source ``r`` of ``feed`` at time ``tau``."""
    lo = feed.ptr[r]
    hi = feed.ptr[r + 1]
    m = feed.cursor[r]
    while m + 1 < hi and tau > feed.t[m] + feed.h[m]:
        m += 1
    while m > lo and tau < feed.t[m]:
        m -= 1
    feed.cursor[r] = m
    x = (tau - feed.t[m]) / feed.h[m]
    if feed.dense7:
        return feed.c[m, var, 0] + dop853_increment(feed.c[m, var, 1:], x)
    acc = 0.0
    power = x
    for col in range(4):
        acc += feed.c[m, var, 1 + col] * power
        power *= x
    return feed.c[m, var, 0] + acc


@njit(cache=True)
def keep_step(block, t, hh, y, k, dense, dense7):
    """Row ``block.rec_n[0]`` of the block's record: the step (t, hh) and the feed coefficients
    of its x and v (see ``Feed``)."""
    m = block.rec_n[0]
    block.rec_t[m] = t
    block.rec_h[m] = hh
    record_rows(block.rec_c[m, 0], block.q_x, y, k, dense, hh, dense7)
    record_rows(block.rec_c[m, 1], block.q_v, y, k, dense, hh, dense7)
    block.rec_n[0] = m + 1
