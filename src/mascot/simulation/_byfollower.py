"""One follower's solve, with the followers it hears read from the dense output of their solves.

When no cycle runs through the followers' graph, the closed loop is block lower-triangular:
follower i's equations read its own states and the x, v of the followers it hears, nothing else.
The followers can then be solved one at a time, everyone heard before whoever hears them, each
with its own adaptive steps and its own error norm (RMS over its states, SciPy's scale), and a
neighbour's x and v at any stage time come from the interpolant of the neighbour's accepted
steps: SciPy's for either method (RK45's 4th-order, DOP853's 7th-order one).
``mascot.simulation.byfollower`` orders the solves and shares them between the runs of a sweep.

A follower's solve is ``_solver.advance`` over the ``Block`` of its states, with the three
functions here as its ``evaluate``, ``record`` and ``finish``; ``_plant.py`` compiles that copy
(``advance_follower``, and ``initial_step_follower``) per plant, with ``rhs_subset`` bound.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._generated import rhs_subset
from ._monitor import record_agents
from .numerics.dense import Feed, feed_value


class Follower(NamedTuple):
    """Follower ``agent[0]`` solved alone: ``needed`` is it and the followers it hears, ``nb``
    those it hears (x and v from ``feed``, one source each, in ``nb``'s order), ``own`` its state
    indices, ``n`` the number of followers; ``stage`` and ``deriv``: full-length scratch that
    the right-hand side reads and writes (``stage`` starts as the full state)."""

    p: tuple
    counters: np.ndarray
    agent: np.ndarray
    needed: np.ndarray
    own: np.ndarray
    nb: np.ndarray
    n: int
    feed: Feed
    stage: np.ndarray
    deriv: np.ndarray


def evaluate_follower(ctx, t, y, dy, sig):
    stage = ctx.stage
    own = ctx.own
    for q in range(own.size):
        stage[own[q]] = y[q]
    for r in range(ctx.nb.size):
        j = ctx.nb[r]
        stage[j] = feed_value(ctx.feed, r, t, 0)
        stage[ctx.n + j] = feed_value(ctx.feed, r, t, 1)
    rhs_subset(t, stage, ctx.p, ctx.deriv, sig, ctx.counters, ctx.agent, ctx.needed)
    for q in range(own.size):
        dy[q] = ctx.deriv[own[q]]


def record_follower(ctx, t_new, y_new, slot, mon):
    # ``stage`` holds the accepted state: the follower's states and its neighbours' at t_new.
    return record_agents(t_new, ctx.stage, slot, mon, ctx.agent, 1, False)


def finish_follower(ctx, y):
    # The neighbours' x and v as the solve last read them, into the full-length state.
    for r in range(ctx.nb.size):
        j = ctx.nb[r]
        y[j] = ctx.stage[j]
        y[ctx.n + j] = ctx.stage[ctx.n + j]
