"""Compiled explicit Runge-Kutta integrator with adaptive steps (Dormand-Prince 5(4), DOP853).

The step-size control is SciPy's (``scipy.integrate.RK45`` / ``DOP853``): same tableaux, error
norms, safety factor 0.9 and step factors in [0.2, 10]. With ``step_control="PI"`` the factor is
Hairer's stabilised (Lund) PI control of DOPRI5 and DOP853 instead,
``0.9 err^-(1/(q+1) - 0.75 beta) err_prev^beta`` with beta = 0.04 (``err_prev``: the error of the
last accepted step, at least 1e-4); it damps the alternation of accepted and rejected steps where
stability, not accuracy, limits the step. Each method is a ``Tableau`` that carries
its own dense output: for RK45 a cubic Hermite interpolation between accepted steps from the
values and derivatives at both ends (both known after every step); for DOP853 the method's own
7th-order interpolant (three more stages on a step that passes an output time). The loop can
pause after the first accepted step that passes ``t_pause`` and be resumed with the same state,
which gives exactly the step sequence of an uninterrupted run (used for progress bars).

``initial_step`` and ``advance`` are written with the right-hand side ``rhs`` as their first
parameter but are never compiled from here: ``_plant.py`` compiles them per plant with ``rhs``
bound as a global, which lets numba inline it and cache the result on disk.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from . import _dop853

# The status codes, read by the generated module, and the watch functions ``advance`` calls.
from ._monitor import (  # noqa: F401
    DIVERGED,
    ESCAPED,
    MAX_STEPS,
    RUNNING,
    SINGULAR,
    STEP_TOO_SMALL,
    SUCCESS,
    classify_failure,
    record_step,
)

# Layout of the solver state array.
ST_T, ST_H, ST_GRID, ST_STATUS, ST_STEPS, ST_REJECTED, ST_ERR_PREVIOUS = range(7)


# Error estimators and dense outputs the compiled loop knows.
ERROR_RK45, ERROR_DOP853 = 0, 1
DENSE_HERMITE, DENSE_DOP853 = 0, 1


class Tableau(NamedTuple):
    """An explicit Runge-Kutta method with its error estimate and dense output, for ``advance``.

    ``a, b, c``: the stages; ``e`` (RK45) or ``e3, e5`` (DOP853): error weights over the stages
    and the FSAL stage; ``error_order``: the exponent of the step-size control; ``error_kind``
    and ``dense_kind``: which estimator and which interpolant (``ERROR_*``, ``DENSE_*``);
    ``a_extra, c_extra, d``: the extra stages and coefficients of DOP853's interpolant (empty
    otherwise); ``beta``: the PI coefficient of the step-size control (0: SciPy's control).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    e: np.ndarray
    e3: np.ndarray
    e5: np.ndarray
    error_order: int
    error_kind: int
    dense_kind: int
    a_extra: np.ndarray
    c_extra: np.ndarray
    d: np.ndarray
    beta: float


METHODS = ("RK45", "DOP853")
STEP_CONTROLS = ("I", "PI")
# Hairer's default for the stabilised step-size control (DOPRI5's WORK(5)).
PI_BETA = 0.04


def tableau(method: str, step_control: str = "I") -> Tableau:
    """The ``Tableau`` of ``RK45`` (Dormand-Prince 5(4)) or ``DOP853`` (8(5,3)), float64, with the
    step-size control ``"I"`` (SciPy's) or ``"PI"`` (Hairer's stabilised one)."""
    if step_control not in STEP_CONTROLS:
        raise ValueError(f"step_control: unknown step-size control {step_control!r}; choose 'I' or 'PI'")
    beta = PI_BETA if step_control == "PI" else 0.0
    if method == "RK45":
        a = np.array(
            [
                [0, 0, 0, 0, 0, 0],
                [1 / 5, 0, 0, 0, 0, 0],
                [3 / 40, 9 / 40, 0, 0, 0, 0],
                [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
                [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
                [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
            ]
        )
        b = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
        c = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1])
        e = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
        none = np.zeros((0, 0))
        return Tableau(
            a, b, c, e, np.zeros(7), np.zeros(7), 4, ERROR_RK45, DENSE_HERMITE, none, np.zeros(0), none, beta
        )
    if method == "DOP853":
        s = _dop853.N_STAGES
        return Tableau(
            np.ascontiguousarray(_dop853.A, dtype=np.float64),
            np.asarray(_dop853.B, dtype=np.float64),
            np.asarray(_dop853.C, dtype=np.float64),
            np.zeros(s + 1),
            np.asarray(_dop853.E3, dtype=np.float64),
            np.asarray(_dop853.E5, dtype=np.float64),
            7,
            ERROR_DOP853,
            DENSE_DOP853,
            np.ascontiguousarray(_dop853.A_EXTRA, dtype=np.float64),
            np.asarray(_dop853.C_EXTRA, dtype=np.float64),
            np.ascontiguousarray(_dop853.D, dtype=np.float64),
            beta,
        )
    raise ValueError(f"method: unknown integrator {method!r}; choose 'RK45' or 'DOP853'")


@njit(cache=True)
def smallest_step(t, t_end):
    """The step below which a solve stops: ten spacings of t, but never of a t below 1e-3 t_end
    (near t = 0 the spacing is 5e-324, and a run whose derivatives are enormous from the start
    would crawl on 1e-21 s steps for ever)."""
    t_scale = max(abs(t), 1e-3 * abs(t_end))
    return 10.0 * abs(np.nextafter(t_scale, np.inf) - t_scale)


@njit(cache=True)
def hermite(s):
    """The cubic Hermite weights at s in [0, 1] of (y0, h f0, y1, h f1) over one step."""
    return (1.0 + 2.0 * s) * (1.0 - s) ** 2, s * (1.0 - s) ** 2, s * s * (3.0 - 2.0 * s), s * s * (s - 1.0)


def initial_step(rhs, t0, y0, f0, p, rtol, atol, order, t_span, counters):
    """Hairer, Norsett & Wanner's starting step, as ``scipy.integrate._ivp.common.select_initial_step``."""
    n = y0.size
    d0 = 0.0
    d1 = 0.0
    for k in range(n):
        scale = atol + abs(y0[k]) * rtol
        d0 += (y0[k] / scale) ** 2
        d1 += (f0[k] / scale) ** 2
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_span)
    if not (h0 > 0.0):
        return 0.0  # a non-finite or vanishing start: ``advance`` stops at once and names why
    y1 = y0 + h0 * f0
    f1 = np.empty(n)
    rhs(t0 + h0, y1, p, f1, np.empty((0, 0)), counters)
    d2 = 0.0
    for k in range(n):
        scale = atol + abs(y0[k]) * rtol
        d2 += ((f1[k] - f0[k]) / scale) ** 2
    d2 = math.sqrt(d2 / n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / (order + 1))
    return min(100 * h0, h1, t_span)


def advance(rhs, y, fy, st, t_end, t_pause, grid, out, p, tab, rtol, atol, max_steps, max_abs, counters, mon):
    """Integrate from st[ST_T] until t_end (or the first step past t_pause); y, fy updated in place.

    ``out[k]`` receives the state at ``grid[k]`` for every grid time passed, from the method's
    dense output. ``tab`` is a ``Tableau``. ``mon`` is what
    ``_monitor.record_step`` watches; its first entry receives the signals of every trial step.
    A step size that is not finite, or that falls below 10 spacings of max(|t|, t_end/1000),
    stops the solve, and ``_monitor.classify_failure`` names the stop.
    """
    a = tab.a
    b = tab.b
    c = tab.c
    e = tab.e
    e3 = tab.e3
    e5 = tab.e5
    sig = mon.signals
    n_stages = b.size
    dop853 = tab.error_kind == ERROR_DOP853
    dense7 = tab.dense_kind == DENSE_DOP853
    n_extra = tab.c_extra.size
    n = y.size
    beta = tab.beta
    # SciPy's exponent -1/(q+1) when beta = 0 (then err_previous**beta is 1: SciPy's control exactly).
    expo = -1.0 / (tab.error_order + 1.0) + 0.75 * beta
    err_previous = st[ST_ERR_PREVIOUS]
    k = np.empty((n_stages + 1 + n_extra, n))
    dense = np.empty((tab.d.shape[0] + 3, n))
    y_new = np.empty(n)
    f_new = np.empty(n)
    stage = np.empty(n)
    sums = np.empty(n)
    empty_sig = np.empty((0, 0))
    t = st[ST_T]
    h = st[ST_H]
    gi = int(st[ST_GRID])
    steps = int(st[ST_STEPS])
    rejected = int(st[ST_REJECTED])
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
        rejected_here = False
        while True:
            # Written so that a NaN step (a non-finite error estimate) also stops.
            if not (h >= min_step):
                status = STEP_TOO_SMALL
                break
            t_new = t + h
            if t_new >= t_end:
                t_new = t_end
            hh = t_new - t
            for i in range(n):
                k[0, i] = fy[i]
            # Stage sums with the state index innermost (contiguous, vectorised), each entry summed
            # over the stages in the same order as a stage-innermost loop would: the same numbers.
            for s in range(1, n_stages):
                for i in range(n):
                    sums[i] = 0.0
                for j in range(s):
                    coef = a[s, j]
                    for i in range(n):
                        sums[i] += coef * k[j, i]
                for i in range(n):
                    stage[i] = y[i] + hh * sums[i]
                rhs(t + c[s] * hh, stage, p, k[s], empty_sig, counters)
            for i in range(n):
                sums[i] = 0.0
            for j in range(n_stages):
                coef = b[j]
                for i in range(n):
                    sums[i] += coef * k[j, i]
            for i in range(n):
                y_new[i] = y[i] + hh * sums[i]
            rhs(t_new, y_new, p, f_new, sig, counters)
            for i in range(n):
                k[n_stages, i] = f_new[i]
            if dop853:
                err5 = 0.0
                err3 = 0.0
                for i in range(n):
                    scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                    a5 = 0.0
                    a3 = 0.0
                    for j in range(n_stages + 1):
                        a5 += e5[j] * k[j, i]
                        a3 += e3[j] * k[j, i]
                    err5 += (a5 / scale) ** 2
                    err3 += (a3 / scale) ** 2
                if err5 == 0.0 and err3 == 0.0:
                    err = 0.0
                else:
                    err = hh * err5 / math.sqrt((err5 + 0.01 * err3) * n)
            else:
                for i in range(n):
                    sums[i] = 0.0
                for j in range(n_stages + 1):
                    coef = e[j]
                    for i in range(n):
                        sums[i] += coef * k[j, i]
                err = 0.0
                for i in range(n):
                    scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                    err += (hh * sums[i] / scale) ** 2
                err = math.sqrt(err / n)
            if err < 1.0:
                # The lower bound 0.2 only binds under PI control (SciPy's factor is >= 0.9 here).
                factor = 10.0 if err == 0.0 else min(10.0, max(0.2, 0.9 * err**expo * err_previous**beta))
                err_previous = max(err, 1e-4)
                if rejected_here:
                    factor = min(factor, 1.0)
                h = hh * factor
                break
            # Also taken when err is NaN (a non-finite stage): shrink and retry.
            if err == err:
                h = hh * max(0.2, 0.9 * err**expo)
            else:
                h = hh * 0.2
            rejected_here = True
            rejected += 1
        if status != RUNNING:
            status = classify_failure(status, t, y, fy, mon)
            break
        # The envelope slot of t_new: the first grid time >= t_new.
        slot = gi
        while slot < grid.size and grid[slot] < t_new:
            slot += 1
        status = record_step(t_new, y_new, slot, mon)
        if status != RUNNING:
            break
        if dense7 and gi < grid.size and grid[gi] <= t_new:
            # DOP853's interpolant (as scipy's Dop853DenseOutput): three more stages, then seven
            # coefficient rows F; y(t + x h) = y + F0 x + F1 x(1-x) + F2 x^2(1-x) + ... (nested).
            for s in range(n_extra):
                row = n_stages + 1 + s
                for i in range(n):
                    acc = 0.0
                    for j in range(row):
                        acc += tab.a_extra[s, j] * k[j, i]
                    stage[i] = y[i] + hh * acc
                rhs(t + tab.c_extra[s] * hh, stage, p, k[row], empty_sig, counters)
            for i in range(n):
                delta = y_new[i] - y[i]
                dense[0, i] = delta
                dense[1, i] = hh * fy[i] - delta
                dense[2, i] = 2.0 * delta - hh * (f_new[i] + fy[i])
            for r in range(tab.d.shape[0]):
                for i in range(n):
                    acc = 0.0
                    for j in range(k.shape[0]):
                        acc += tab.d[r, j] * k[j, i]
                    dense[3 + r, i] = hh * acc
            while gi < grid.size and grid[gi] <= t_new:
                x = (grid[gi] - t) / hh
                for i in range(n):
                    acc = 0.0
                    for r in range(dense.shape[0] - 1, -1, -1):
                        acc += dense[r, i]
                        # Counting from the last row: even positions take x, odd ones 1 - x.
                        acc *= x if (dense.shape[0] - 1 - r) % 2 == 0 else 1.0 - x
                    out[gi, i] = y[i] + acc
                gi += 1
        # Hermite interpolation onto every grid time in (t, t_new].
        while gi < grid.size and grid[gi] <= t_new:
            h00, h10, h01, h11 = hermite((grid[gi] - t) / hh)
            for i in range(n):
                out[gi, i] = h00 * y[i] + h10 * hh * fy[i] + h01 * y_new[i] + h11 * hh * f_new[i]
            gi += 1
        t = t_new
        steps += 1
        bad = False
        for i in range(n):
            y[i] = y_new[i]
            fy[i] = f_new[i]
            if not (abs(y_new[i]) <= max_abs):
                bad = True
        if bad:
            status = classify_failure(DIVERGED, t, y, fy, mon)
            break
    st[ST_T] = t
    st[ST_H] = h
    st[ST_GRID] = gi
    st[ST_STATUS] = status
    st[ST_STEPS] = steps
    st[ST_REJECTED] = rejected
    st[ST_ERR_PREVIOUS] = err_previous
