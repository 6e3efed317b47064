"""Step-size control: the starting step, the smallest step, and the factor after a trial step.

SciPy's control (``scipy.integrate.RK45`` / ``DOP853``): safety factor 0.9, factors in [0.2, 10],
the exponent -1/(q+1) of the error estimate of order q. With ``beta`` > 0 (``step_control="PI"``)
Hairer's stabilised (Lund) PI control of DOPRI5 and DOP853 instead,
``0.9 err^-(1/(q+1) - 0.75 beta) err_prev^beta`` (``err_prev``: the error of the last accepted
step, at least 1e-4; Hairer & Wanner, Solving ODE II, 2nd ed., section IV.2); it damps the
alternation of accepted and rejected steps where stability, not accuracy, limits the step.

``initial_step`` reads the derivative through the loop's ``evaluate``: it is one of the functions
``_plant.py`` copies into every generated module once per kind of loop (see ``numerics``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._generated import evaluate


@njit(cache=True)
def smallest_step(t, t_end):
    """The step below which a solve stops: ten spacings of t, but never of a t below 1e-3 t_end
    (near t = 0 the spacing is 5e-324, and a run whose derivatives are enormous from the start
    would crawl on 1e-21 s steps for ever)."""
    t_scale = max(abs(t), 1e-3 * abs(t_end))
    return 10.0 * abs(np.nextafter(t_scale, np.inf) - t_scale)


@njit(cache=True)
def exponent(tab):
    """The exponent of the error in the step factor: SciPy's -1/(q+1) when beta = 0."""
    return -1.0 / (tab.error_order + 1.0) + 0.75 * tab.beta


@njit(cache=True, inline="always")
def accepted_factor(err, err_previous, expo, beta, rejected_here):
    """The factor of the next step after an accepted one (err < 1); at most 1 right after a
    rejection. The lower bound 0.2 only binds under PI control (SciPy's factor is >= 0.9 here)."""
    factor = 10.0 if err == 0.0 else min(10.0, max(0.2, 0.9 * err**expo * err_previous**beta))
    if rejected_here:
        factor = min(factor, 1.0)
    return factor


@njit(cache=True, inline="always")
def rejected_factor(err, expo):
    """The factor of the retry after a rejected step; 0.2 when err is NaN (a non-finite stage)."""
    if err == err:
        return max(0.2, 0.9 * err**expo)
    return 0.2


def initial_step(ctx, t0, y0, f0, rtol, atol, order, t_span):
    """Hairer, Norsett & Wanner's starting step, as ``scipy.integrate._ivp.common.select_initial_step``,
    over the loop's states ``y0`` (derivative ``f0``); 0 for a start that is not finite."""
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
        return 0.0  # a non-finite or vanishing start: the loop stops at once and names why
    y1 = y0 + h0 * f0
    f1 = np.empty(n)
    evaluate(ctx, t0 + h0, y1, f1, np.empty((0, 0)))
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
