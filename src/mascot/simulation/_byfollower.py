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
(``advance_coupled``, and ``initial_step_coupled``) per plant, with ``rhs_subset`` bound. The
multirate loop steps its refined followers through the same ``evaluate_coupled``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._generated import rhs_subset
from ._monitor import record_agents
from .numerics.dense import Feed, feed_value


class Coupled(NamedTuple):
    """Followers ``agents`` stepped together, apart from the rest of the network: ``needed`` is
    them and the followers they hear, ``block`` their state indices (the loop's block, in its
    order), ``fed`` the followers they hear that are not stepped with them, whose x and v come from
    ``feed`` (source ``source[r]`` for ``fed[r]``); ``n`` the number of followers; ``stage`` and
    ``deriv``: full-length scratch that the right-hand side reads and writes."""

    p: tuple
    counters: np.ndarray
    agents: np.ndarray
    needed: np.ndarray
    block: np.ndarray
    fed: np.ndarray
    source: np.ndarray
    n: int
    feed: Feed
    stage: np.ndarray
    deriv: np.ndarray


def evaluate_coupled(ctx, t, y, dy, sig):
    stage = ctx.stage
    block = ctx.block
    for q in range(block.size):
        stage[block[q]] = y[q]
    for r in range(ctx.fed.size):
        j = ctx.fed[r]
        stage[j] = feed_value(ctx.feed, ctx.source[r], t, 0)
        stage[ctx.n + j] = feed_value(ctx.feed, ctx.source[r], t, 1)
    rhs_subset(t, stage, ctx.p, ctx.deriv, sig, ctx.counters, ctx.agents, ctx.needed)
    for q in range(block.size):
        dy[q] = ctx.deriv[block[q]]


def record_coupled(ctx, t_new, y_new, slot, mon):
    # ``stage`` holds the accepted state: the followers' states and their neighbours' at t_new.
    return record_agents(t_new, ctx.stage, slot, mon, ctx.agents, ctx.agents.size, False)


def finish_coupled(ctx, y):
    # The neighbours' x and v as the solve last read them, into the full-length state.
    for r in range(ctx.fed.size):
        j = ctx.fed[r]
        y[j] = ctx.stage[j]
        y[ctx.n + j] = ctx.stage[ctx.n + j]
