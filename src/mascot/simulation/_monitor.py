"""What the compiled solver watches at every accepted step: extrema, the alpha-dot denominator, growth.

The solver evaluates the right-hand side at the end of every trial step anyway (the first stage
of the next step); there it also writes every signal into a scratch array, and ``record_step``
folds the accepted ones into

- ``envelope[k, r, i]``: max |signal r| of agent i over the accepted step ends in
  (grid[k-1], grid[k]] (slot G: past the last grid time), so an extremum over any window of
  grid intervals is the extremum over every accepted step, whatever the output grid;
- ``peak[r, i]``, ``peak_t[r, i]``: max |signal r| over the whole solve and when it occurred;
- ``diag``: per agent, the smallest |denominator| of the exact alpha-dot equation seen and when,
  its last value, the size max(|x_i|, |v_i|) at two checkpoints and their times (for escape
  detection), and the time of its last accepted step (per agent, because a multirate solve
  steps the agents at different times);
- ``integrals``: per agent, the trapezoidal sums over the accepted steps of |dx|, dx^2, t |dx|
  and u^2 (IAE, ISE, ITAE, control energy), from the signals ``integrand_rows`` = (dx, u), with
  the previous step's values in ``previous``.

``classify_failure`` names a stop for what happened. Layout of ``info``: checkpoint spacing,
failing agent, the evidence value.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Any, NamedTuple

import numpy as np
from numba import njit


class Status(IntEnum):
    """How a solve stands or ended: the one enumeration of every loop (single-rate, multirate, by
    follower, sampled) and of the Python side; ``result.status`` is the member's ``label``."""

    RUNNING = 0
    SUCCESS = 1
    DIVERGED = 2
    STEP_TOO_SMALL = 3
    MAX_STEPS = 4
    ESCAPED = 5
    SINGULAR = 6
    NON_FINITE = 7  # set from Python: the initial state or its derivative is not finite

    @property
    def label(self) -> str:
        """The name of ``result.status``: ``"success"``, ``"escaped"``, ..."""
        return self.name.lower()


# The codes as plain integers, which the compiled loops freeze as constants.
RUNNING = int(Status.RUNNING)
SUCCESS = int(Status.SUCCESS)
DIVERGED = int(Status.DIVERGED)
STEP_TOO_SMALL = int(Status.STEP_TOO_SMALL)
MAX_STEPS = int(Status.MAX_STEPS)
ESCAPED = int(Status.ESCAPED)
SINGULAR = int(Status.SINGULAR)
NON_FINITE = int(Status.NON_FINITE)


class Monitor(NamedTuple):
    """What ``record_step`` watches and folds every accepted step into (see the module docstring).

    A ``typing.NamedTuple``: the compiled loops read it by attribute, which numba compiles to a
    field offset. In a batch every per-run field gains a leading run axis (``PER_RUN``).
    """

    signals: np.ndarray  # (signal rows, n): the signals of the last trial step (scratch)
    track: np.ndarray  # int64: the signal rows whose extrema are kept
    envelope: np.ndarray  # (grid slots + 1, tracked, n)
    peak: np.ndarray  # (tracked, n)
    peak_t: np.ndarray  # (tracked, n)
    singular_row: np.int64  # the alpha-dot denominator's signal row (-1: none)
    diag: np.ndarray  # (DIAG_ROWS, n)
    info: np.ndarray  # (INFO_SIZE,)
    integrand_rows: np.ndarray  # int64: the rows of dx and u
    integrals: np.ndarray  # (INTEGRAL_ROWS, n)
    previous: np.ndarray  # (2, n): dx and u at the previous accepted step


# Fields of ``Monitor`` that every run of a batch shares; the others are per run (and per agent).
SHARED = ("track", "singular_row", "integrand_rows")
PER_RUN = tuple(name for name in Monitor._fields if name not in SHARED)


def stacked(monitors: list[Monitor]) -> Monitor:
    """The monitor of a batch: every per-run field of ``monitors`` stacked along a leading run axis."""
    fields: dict[str, Any] = {
        name: np.ascontiguousarray(np.stack([getattr(m, name) for m in monitors])) for name in PER_RUN
    }
    return monitors[0]._replace(**fields)


def run_of(batch: Monitor, r: int) -> Monitor:
    """Run ``r``'s monitor in a batch's (views of its per-run fields)."""
    fields: dict[str, Any] = {name: getattr(batch, name)[r] for name in PER_RUN}
    return batch._replace(**fields)


# diag rows
D_MIN = 0  # smallest |denominator| over accepted steps
D_MIN_T = 1  # when
D_LAST = 2  # denominator at the last accepted step
CP_OLD = 3  # max(|x_i|, |v_i|) at the older checkpoint
CP_NEW = 4  # ... at the newer checkpoint
CP_OLD_T = 5  # time of the older checkpoint
CP_NEW_T = 6  # ... of the newer one
T_LAST = 7  # time of the agent's last accepted step
DIAG_ROWS = 8
# info entries
I_CP_SPACING = 0
I_AGENT = 1
I_EVIDENCE = 2
INFO_SIZE = 3
# integrals rows
IAE, ISE, ITAE, ENERGY = range(4)
INTEGRAL_ROWS = 4

# A denominator of the exact alpha-dot equation below this (in absolute value) at a stop means
# alpha' ~ 1/denominator was running away: the stop is the singularity, not stiffness.
SINGULAR_DENOMINATOR = 1e-3
# Escape: the state grew by at least this factor since a checkpoint ...
ESCAPE_GROWTH = 2.0
# ... and its current logarithmic growth rate is this many times the average rate since then
# (an exponential divergence has a ratio near 1; a finite-time escape 1/(T - t)^p a large one).
ESCAPE_ACCELERATION = 10.0


@njit(cache=True)
def size_of(y, n, i):
    """max(|x_i|, |v_i|) of agent i."""
    return max(abs(y[i]), abs(y[n + i]))


# Without reference counting (it holds no array past the call): the 11 arrays of ``mon`` would
# otherwise cost an atomic increment and decrement each at every accepted step.
@njit(cache=True, _nrt=False)  # type: ignore[call-overload]  # numba's stubs omit _nrt
def record_step(t_new, y_new, slot, mon):
    """Fold the signals of a trial step that passed the error test (in ``mon``'s scratch) into
    the extrema and return RUNNING; or return SINGULAR, folding nothing, when an agent's
    alpha-dot denominator changed sign on a sloped actuator piece since the previous accepted
    step (the step crossed alpha' = infinity and must not be accepted).
    """
    # ``agents`` is not read when ``every``: any int64 array will do (none is allocated here).
    return record_agents(t_new, y_new, slot, mon, mon.track, mon.signals.shape[1], True)


@njit(cache=True, _nrt=False)  # type: ignore[call-overload]
def record_agents(t_new, y_new, slot, mon, agents, count, every):
    """``record_step`` for the agents ``agents[:count]`` alone (every agent when ``every``), whose
    step ended at ``t_new`` (a multirate solve accepts a step for some agents at a time)."""
    sig = mon.signals
    track = mon.track
    envelope = mon.envelope
    peak = mon.peak
    peak_t = mon.peak_t
    sing_row = mon.singular_row
    diag = mon.diag
    info = mon.info
    integrand_rows = mon.integrand_rows
    integrals = mon.integrals
    previous = mon.previous
    n = sig.shape[1]
    if sing_row >= 0:
        crossed = False
        for k in range(count):
            i = k if every else agents[k]
            d = sig[sing_row, i]
            prev = diag[D_LAST, i]
            # A denominator of exactly 1 is a flat actuator piece (no loop through the actuator).
            if d != 1.0 and prev != 1.0 and ((prev > 0.0 and d < 0.0) or (prev < 0.0 and d > 0.0)):
                if not crossed or abs(prev) < abs(info[I_EVIDENCE]):
                    info[I_AGENT] = i
                    info[I_EVIDENCE] = prev
                crossed = True
        if crossed:
            return SINGULAR
        for k in range(count):
            i = k if every else agents[k]
            d = sig[sing_row, i]
            if abs(d) < diag[D_MIN, i]:
                diag[D_MIN, i] = abs(d)
                diag[D_MIN_T, i] = t_new
            diag[D_LAST, i] = d
    for r in range(track.size):
        row = track[r]
        for k in range(count):
            i = k if every else agents[k]
            a = abs(sig[row, i])
            if a > envelope[slot, r, i]:
                envelope[slot, r, i] = a
            if a > peak[r, i]:
                peak[r, i] = a
                peak_t[r, i] = t_new
    for k in range(count):
        i = k if every else agents[k]
        t_old = diag[T_LAST, i]
        half = 0.5 * (t_new - t_old)
        e_old = abs(previous[0, i])
        e_new = abs(sig[integrand_rows[0], i])
        u_old = previous[1, i]
        u_new = sig[integrand_rows[1], i]
        integrals[IAE, i] += half * (e_old + e_new)
        integrals[ISE, i] += half * (e_old * e_old + e_new * e_new)
        integrals[ITAE, i] += half * (t_old * e_old + t_new * e_new)
        integrals[ENERGY, i] += half * (u_old * u_old + u_new * u_new)
        previous[0, i] = e_new
        previous[1, i] = u_new
        diag[T_LAST, i] = t_new
        if t_new - diag[CP_NEW_T, i] >= info[I_CP_SPACING]:
            diag[CP_OLD_T, i] = diag[CP_NEW_T, i]
            diag[CP_NEW_T, i] = t_new
            diag[CP_OLD, i] = diag[CP_NEW, i]
            diag[CP_NEW, i] = size_of(y_new, n, i)
    return RUNNING


@njit(cache=True)
def classify_failure(candidate, t, y, fy, mon):
    """The status of a solve that stopped as ``candidate`` (DIVERGED or STEP_TOO_SMALL) at t.

    ``y``, ``fy``: the last accepted state and its derivative (of each agent at the time of its
    last accepted step, ``diag[T_LAST]``, which is t unless the solve is multirate); the scratch
    signals hold the last trial step. SINGULAR when an agent's alpha-dot denominator is near zero there; ESCAPED when
    an agent's size grew by ESCAPE_GROWTH since the older checkpoint and grows faster than
    exponentially; otherwise the candidate. Sets info[I_AGENT] and info[I_EVIDENCE].
    """
    sig = mon.signals
    sing_row = mon.singular_row
    diag = mon.diag
    info = mon.info
    n = sig.shape[1]
    if sing_row >= 0:
        best = np.inf
        agent = -1
        value = 0.0
        for i in range(n):
            for d in (sig[sing_row, i], diag[D_LAST, i]):
                if abs(d) < best:
                    best = abs(d)
                    agent = i
                    value = d
        if best < SINGULAR_DENOMINATOR:
            info[I_AGENT] = agent
            info[I_EVIDENCE] = value
            return SINGULAR
    best = 0.0
    agent = -1
    for i in range(n):
        now = size_of(y, n, i)
        ref = max(diag[CP_OLD, i], 1e-300)
        t_ref = diag[CP_OLD_T, i]
        t_agent = diag[T_LAST, i]
        if not (now >= ESCAPE_GROWTH * ref) or t_agent <= t_ref:
            continue
        norm2 = y[i] * y[i] + y[n + i] * y[n + i]
        rate = abs(y[i] * fy[i] + y[n + i] * fy[n + i]) / norm2
        ratio = rate * (t_agent - t_ref) / math.log(now / ref)
        if ratio >= ESCAPE_ACCELERATION and ratio > best:
            best = ratio
            agent = i
    if agent >= 0:
        info[I_AGENT] = agent
        info[I_EVIDENCE] = best
        return ESCAPED
    return candidate
