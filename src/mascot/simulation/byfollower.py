"""Runs of a network without cycles, solved follower by follower (``simulate_by_follower``).

When no cycle runs through the followers' graph (a tree such as the paper's Figure 2, or any
directed acyclic graph below the leader), the closed loop of eqs. (1)-(3) under a distributed
controller is block lower-triangular: follower i's equations read its own states and the x, v of
the followers it hears. So each follower can be solved on its own, everyone heard first, with its
own adaptive steps and error control, reading its neighbours' x and v from the interpolant of
their solves (SciPy's dense output of either method). That changes two things for a batch:

- a follower's steps are its own, not the stiffest follower's;
- runs that differ only downstream of a follower share its solve: the 256 sign patterns of the
  paper's Case 1 (L -> 1 -> 2 -> {3, 4}) need 4 + 16 + 64 + 64 = 148 follower solves, not 1,024.

A run is assembled from its followers' solves: it stops where its first follower stops (the
escape, singularity or step collapse is that follower's, and so is the status), and the
followers not downstream of it are solved again to that time, so that every extremum, integral
and saved state is over the same horizon as in a solve of the whole network. The results agree
with ``simulate_batch`` to the solver tolerance, not to the last bit (other steps).
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control.base import Controller
from ..problem.problem import Problem
from . import _byfollower, _sampled
from ._engine import initial_state, kernels_for
from ._monitor import D_LAST, NON_FINITE, PER_RUN, RUNNING, SUCCESS
from ._solver import Block
from .implementation import Implementation, pack_sampler
from .numerics.dense import FEED_ROWS, Feed, no_feed
from .numerics.step import ST_GRID, ST_H, ST_REJECTED, ST_STATUS, ST_STEPS, ST_T
from .numerics.tableaux import DENSE_DOP853
from .result import SimulationResult
from .simulate import (
    SolverOptions,
    _grid,
    _Run,
    attach_sampler,
    check_call,
    checked_implementation,
    finish_run,
    multirate_arrays,
    run_attrs,
    sampled_record,
    start_run,
)
from .variations import apply_implementation, apply_variation, check_same_structure

__all__ = ["solve_by_follower", "follower_order", "sharing_groups"]

_PER_AGENT = "agents."
_FIRST_RECORD = 4096
# A run that stops early (a follower escapes) needs the others over the same horizon: they resume
# from the last of these checkpoints of their full solve (the same steps), not from t0.
_CHECKPOINTS = 60


def follower_order(problem: Problem) -> list[int]:
    """The followers in an order where everyone a follower hears comes before it.

    Raises ``ValueError`` naming the followers on a cycle when there is none such order.
    """
    indptr, indices, _ = problem.graph.csr
    n = problem.n
    heard = [set(int(j) for j in indices[indptr[i] : indptr[i + 1]]) for i in range(n)]
    order: list[int] = []
    placed: set[int] = set()
    while len(order) < n:
        ready = [i for i in range(n) if i not in placed and heard[i] <= placed]
        if not ready:
            left = sorted(i + 1 for i in range(n) if i not in placed)
            raise ValueError(
                f"solver.by_follower: the followers' graph has a cycle through followers {left} (or followers that "
                "hear one); follower-by-follower solves need a graph without cycles"
            )
        order.extend(ready)
        placed.update(ready)
    return order


def _upstream(problem: Problem) -> list[list[int]]:
    """Per follower, itself and every follower whose state reaches it, sorted."""
    indptr, indices, _ = problem.graph.csr
    up: list[set[int]] = []
    for i in follower_order(problem):
        while len(up) <= i:
            up.append(set())
        up[i] = {i}
        for j in indices[indptr[i] : indptr[i + 1]]:
            up[i] |= up[int(j)]
    return [sorted(s) for s in up]


def _key(variation: dict, upstream: list[int], n: int) -> str:
    """What a follower's solve depends on: per-follower settings of itself and its upstream, and
    every setting that is not per follower."""
    parts: dict[str, object] = {}
    for name, value in sorted(variation.items()):
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            parts[name] = repr(value)  # not a number: compared as it is written
            continue
        if name.startswith(_PER_AGENT) and arr.ndim <= 1:
            arr = np.broadcast_to(arr, (n,))[upstream]
        parts[name] = arr.tolist()
    return json.dumps(parts, sort_keys=True)


def sharing_groups(problem: Problem, variations: Sequence[dict]) -> list[list[int]]:
    """The runs grouped so that runs sharing the solves of every follower someone hears are together
    (each group in order of its first run; runs in order within it)."""
    n = problem.n
    upstream = _upstream(problem)
    indptr, indices, _ = problem.graph.csr
    heard = sorted(set(int(j) for j in indices))
    groups: dict[tuple, list[int]] = {}
    for r, variation in enumerate(variations):
        groups.setdefault(tuple(_key(variation, upstream[i], n) for i in heard), []).append(r)
    return list(groups.values())


@dataclass
class _Solve:
    """One follower's solve: its run, its record for listeners, checkpoints, its saved states."""

    run: _Run
    own: np.ndarray
    record: tuple  # (t, h, coefficients) of its accepted steps (empty when nobody hears it)
    checkpoints: list  # (t, arrays) every (t1 - t0) / _CHECKPOINTS of a full solve
    saved: np.ndarray  # its columns of the output grid

    @property
    def t(self) -> float:
        return float(self.run.st[ST_T])

    @property
    def code(self) -> int:
        return int(self.run.st[ST_STATUS])


def solve_by_follower(problem: Problem, controller: Controller, variations: Sequence[dict], t0, t1, saveat,
                      solver: SolverOptions | None,
                      implementation: Implementation | None) -> Iterator[tuple]:  # fmt: skip
    """(index, variation, result, its controller) of every run, solved follower by follower
    (``mascot.simulate_by_follower``); the call is checked at once, the runs solved as they are read."""
    solver, t0, t1 = check_call(problem, controller, solver, t0, t1)
    if solver.multirate:
        raise ValueError("solver.multirate: follower-by-follower solves give every follower its own steps already")
    implementation = checked_implementation(implementation)
    solves = _Solves(problem, controller, variations, solver, implementation, _grid(float(t0), float(t1), saveat),
                     float(t0), float(t1))  # fmt: skip
    return _runs(solves, variations, float(t1))


def _runs(solves: _Solves, variations: Sequence[dict], t1: float) -> Iterator:
    order = solves.order
    for r, variation in enumerate(variations):
        parts = {i: solves.solve(r, i, t1) for i in order}
        stops = [(parts[i].t, order.index(i)) for i in order if parts[i].code != SUCCESS]
        t_stop = min(stops)[0] if stops else t1
        failing = order[min(stops)[1]] if stops else None
        for i in order:
            if i != failing and parts[i].t > t_stop:
                parts[i] = solves.solve(r, i, t_stop)
        yield r, variation, _assemble(solves, r, parts, failing), solves.pairs[r][1]


class _Solves:
    """The follower solves of a batch, each done once and shared by the runs that agree on it."""

    def __init__(self, problem, controller, variations, solver, implementation, grid, t0, t1):
        n = problem.n
        self.problem, self.solver, self.grid, self.t0, self.t1 = problem, solver, grid, t0, t1
        self.upstream = _upstream(problem)
        self.order = follower_order(problem)
        self.opts = solver.step_options()
        self.impls = [apply_implementation(implementation, v) for v in variations]
        pairs = []
        for variation, impl in zip(variations, self.impls, strict=True):
            prob, ctrl = apply_variation(problem, controller, variation)
            check_same_structure(problem, prob, variation)
            impl.check(prob, t0, t1)
            pairs.append((prob, ctrl.for_sample_period(impl.sample_period)))
        self.pairs = pairs
        held = {cls for _, ctrl in pairs for cls in ctrl.nussbaum_functions()}
        self.kernels = kernels_for(problem, controller, nussbaums=tuple(held))
        size = initial_state(problem, controller).size
        self.own_ptr, self.own_idx, child_ptr, _, _ = multirate_arrays(problem, controller, size)
        indptr, indices, _ = problem.graph.csr
        self.heard = [np.unique(indices[indptr[i] : indptr[i + 1]]).astype(np.int64) for i in range(n)]
        self.listened = [child_ptr[i + 1] > child_ptr[i] for i in range(n)]
        self.keys = [[_key(v, self.upstream[i], n) for i in range(n)] for v in variations]
        self.done: dict[tuple, _Solve] = {}

    def solve(self, r: int, i: int, t_end: float) -> _Solve:
        """Follower i of run r from t0 to t_end (or its own stop), its neighbours' solves done."""
        memo = (i, self.keys[r][i], t_end)
        if memo not in self.done:
            # A full solve records its steps for listeners and keeps checkpoints for earlier stops,
            # also when it ends early because a follower it hears stopped.
            whole = t_end == self.t1
            feeds = [self.done[(int(j), self.keys[r][int(j)], self.t1)] for j in self.heard[i]]
            t_end = min([t_end, *(heard_solve.t for heard_solve in feeds)])
            own = self.own_idx[self.own_ptr[i] : self.own_ptr[i + 1]]
            sampled = self.impls[r].sampled
            self.done[memo] = (self._sampled if sampled else self._continuous)(r, i, t_end, feeds, own, whole)
        return self.done[memo]

    def _continuous(self, r: int, i: int, t_end: float, feeds: list, own: np.ndarray, whole: bool) -> _Solve:
        """The continuous loop: neighbours read from the interpolants of their solves; a solve to
        an earlier t_end resumes the full one's last checkpoint before it."""
        kernels, grid, opts, t0, t1, n = self.kernels, self.grid, self.opts, self.t0, self.t1, self.problem.n
        full = self.done.get((i, self.keys[r][i], t1))
        resumed = full is not None and bool(full.checkpoints) and full.checkpoints[0][0] <= t_end
        feed = _feed(feeds, opts.tab.dense_kind == DENSE_DOP853)
        if full is not None and resumed:
            run, cursor = _resume(full, t_end, grid)
            feed = feed._replace(cursor=cursor)
        else:
            prob, ctrl = self.pairs[r]
            run = start_run(prob, ctrl, kernels, grid, t0, t1)
            run.counters[:] = 0.0
            _watch_only(run, i, n)
        follower = _coupled(run, i, self.heard[i], own, n, feed)
        if not resumed and run.finite:
            run.st[ST_H] = kernels.initial_step_follower(
                follower(), t0, run.y[own], run.fy[own], opts.rtol, opts.atol, opts.tab.error_order, t1 - t0
            )
        capacity = _FIRST_RECORD if self.listened[i] and whole else 0
        rec: tuple[np.ndarray, ...] = (np.empty(capacity), np.empty(capacity), np.zeros((capacity, 2, FEED_ROWS)))
        rec_n = np.zeros(1, dtype=np.int64)
        pauses = list(t0 + (t1 - t0) * np.arange(1, _CHECKPOINTS) / _CHECKPOINTS) if whole else []
        checkpoints: list[tuple] = []
        if not run.finite:
            run.st[ST_STATUS] = NON_FINITE
        else:
            while True:
                block = Block(own, rec[0], rec[1], rec[2], rec_n, 0, 1)  # x and v: the first two of its states
                t_pause = pauses[0] if pauses else np.inf
                kernels.advance_follower(follower(), run.y, run.fy, run.st, t_end, t_pause, grid, run.out, opts,
                                         run.mon, block)  # fmt: skip
                if run.st[ST_STATUS] != RUNNING:
                    break
                if pauses and run.st[ST_T] > pauses[0]:
                    checkpoints.append(_checkpoint(run, grid, feed.cursor))
                    pauses.pop(0)
                if capacity and rec_n[0] >= rec[0].size:
                    # The record is full: resume with one twice as long (same steps).
                    rec = tuple(np.concatenate([a, np.zeros_like(a)]) for a in rec)
        m = int(rec_n[0])
        record = (rec[0][:m].copy(), rec[1][:m].copy(), rec[2][:m].copy())
        return _done(run, own, record, checkpoints)

    def _sampled(self, r: int, i: int, t_end: float, feeds: list, own: np.ndarray, whole: bool) -> _Solve:
        """A digital controller's loop: every sample, follower i's measurement and controller, and
        the x and v of those it hears at that sample from their solves; its states in between.
        A solve to an earlier t_end runs again from t0 (the samples are the same)."""
        kernels, grid, t0, n = self.kernels, self.grid, self.t0, self.problem.n
        prob, ctrl = self.pairs[r]
        run = start_run(prob, ctrl, kernels, grid, t0, self.t1)
        run.counters[:] = 0.0
        _watch_only(run, i, n)
        sampler = attach_sampler(run, self.impls[r], prob, ctrl, grid, t0, self.t1)
        xs = np.full((sampler.n_samples, n), np.nan)
        vs = np.full((sampler.n_samples, n), np.nan)
        for j, heard_solve in zip(self.heard[i], feeds, strict=True):
            xs[:, j] = heard_solve.record[0][:, j]
            vs[:, j] = heard_solve.record[1][:, j]
        span = 2 * n if sampler.euler else run.y.size
        group = _sampled.sample_group(run.p, run.counters, run.y, span, n, [i], own[own < span],
                                      own[own >= 2 * n] - 2 * n, self.heard[i], xs, vs)  # fmt: skip
        run.st[ST_H] = min(sampler.period, self.t1 - t0)
        if not run.finite:
            run.st[ST_STATUS] = NON_FINITE
        else:
            kernels.run_sampled(run.y, run.fy, run.st, t_end, sampler.n_samples, grid, run.out, run.p, self.opts,
                                run.counters, run.mon, group)  # fmt: skip
        return _done(run, own, (xs, vs), [])


def _coupled(run: _Run, i: int, heard: np.ndarray, own: np.ndarray, n: int, feed: Feed):
    """A maker of follower i's ``Coupled`` (fresh scratch each call)."""
    agent = np.array([i], dtype=np.int64)
    needed = np.concatenate([[i], heard]).astype(np.int64)
    sources = np.arange(heard.size)  # heard[r] is source r of the feed

    def follower() -> _byfollower.Coupled:
        return _byfollower.Coupled(run.p, run.counters, agent, needed, own, heard, sources, n, feed, run.y.copy(),
                                   np.empty_like(run.y))  # fmt: skip

    return follower


def _done(run: _Run, own: np.ndarray, record: tuple, checkpoints: list) -> _Solve:
    """The finished solve (its own columns of the output grid kept, the rest let go)."""
    done = _Solve(run, own, record, checkpoints, np.ascontiguousarray(run.out[:, own]))
    run.out = np.empty((0, 0))
    return done


def _feed(feeds: list, dense7: bool) -> Feed:
    """The recorded steps of the solves a follower hears, one source each, in ``heard`` order."""
    ptr = np.zeros(len(feeds) + 1, dtype=np.int64)
    for q, done in enumerate(feeds):
        ptr[q + 1] = ptr[q] + done.record[0].size
    if not feeds:
        return no_feed(dense7)
    t, h, c = (np.concatenate([done.record[k] for done in feeds]) for k in range(3))
    return Feed(ptr, t, h, c, ptr[:-1].copy(), dense7)


def _watch_only(run: _Run, i: int, n: int) -> None:
    """Only follower i is watched for a singular passage: the others' entries hold their values
    at t0, never updated."""
    if int(run.mon.singular_row) >= 0:
        others = np.arange(n) != i
        run.mon.signals[int(run.mon.singular_row), others] = 1.0
        run.mon.diag[D_LAST, others] = 1.0


def _checkpoint(run: _Run, grid: np.ndarray, cursor: np.ndarray) -> tuple:
    """What resuming a solve at its current time needs (the envelope's settled slots excepted),
    ``cursor`` included: where each neighbour's interpolant was last read decides which of two
    pieces gives a value on a step boundary (equal to rounding), so it decides the last bits."""
    t = float(run.st[ST_T])
    slot = int(np.searchsorted(grid, t, side="left"))
    # The envelope's settled slots are not copied: ``_resume`` takes them from the finished solve.
    copies: dict[str, Any] = {name: getattr(run.mon, name).copy() for name in PER_RUN if name != "envelope"}
    mon = run.mon._replace(**copies)
    envelope_row = run.mon.envelope[min(slot, run.mon.envelope.shape[0] - 1)].copy()
    return t, slot, run.y.copy(), run.fy.copy(), run.st.copy(), run.counters.copy(), mon, envelope_row, cursor.copy()


def _resume(full: _Solve, t_end: float, grid: np.ndarray) -> tuple[_Run, np.ndarray]:
    """A run at the last checkpoint of ``full`` at or before t_end, to be continued to t_end, and
    its neighbours' read positions."""
    t, slot, y, fy, st, counters, mon, envelope_row, cursor = [c for c in full.checkpoints if c[0] <= t_end][-1]
    final = full.run.mon.envelope
    envelope = np.zeros_like(final)
    envelope[:slot] = final[:slot]  # slots of grid intervals passed before t are settled
    envelope[min(slot, final.shape[0] - 1)] = envelope_row
    out = np.full((grid.size, y.size), np.nan)
    filled = int(st[ST_GRID])
    out[:filled, full.own] = full.saved[:filled]
    copies: dict[str, Any] = {name: getattr(mon, name).copy() for name in PER_RUN if name != "envelope"}
    mon = mon._replace(envelope=envelope, **copies)
    return _Run(full.run.p, y.copy(), fy.copy(), counters.copy(), mon, st.copy(), out, True), cursor.copy()


def _assemble(solves: _Solves, r: int, parts: dict, failing: int | None) -> SimulationResult:
    """Run r's result from its followers' solves (each over the run's horizon)."""
    (prob, ctrl), kernels, grid, problem = solves.pairs[r], solves.kernels, solves.grid, solves.problem
    t0, t1, impl = solves.t0, solves.t1, solves.impls[r]
    run = start_run(prob, ctrl, kernels, grid, t0, t1)
    run.counters[:] = 0.0
    mon = run.mon
    per_agent = ("signals", "envelope", "peak", "peak_t", "diag", "integrals", "previous")
    filled = grid.size
    for i, part in parts.items():
        run.out[:, part.own] = part.saved
        run.y[part.own] = part.run.y[part.own]
        run.fy[part.own] = part.run.fy[part.own]
        for name in per_agent:
            getattr(mon, name)[..., i] = getattr(part.run.mon, name)[..., i]
        run.counters += part.run.counters
        filled = min(filled, int(part.run.st[ST_GRID]))
    steps = [int(part.run.st[ST_STEPS]) for part in parts.values()]
    last = parts[failing] if failing is not None else next(iter(parts.values()))
    run.st[:] = last.run.st
    run.st[ST_GRID] = filled
    run.st[ST_STEPS] = max(steps)
    run.st[ST_REJECTED] = sum(int(part.run.st[ST_REJECTED]) for part in parts.values())
    if failing is not None:
        mon.info[:] = parts[failing].run.mon.info  # the failing follower (I_AGENT) and the evidence
    else:
        run.st[ST_T] = t1
        run.st[ST_STATUS] = SUCCESS
    if impl.sampled:
        run.sampler = _assembled_sampler(pack_sampler(impl, prob, ctrl, grid, t0, t1), problem, parts)
        run.p = (*run.p, run.sampler)
    done = finish_run(kernels, ctrl, problem, grid, run, solves.solver)
    done.stats["follower_steps"] = [int(parts[i].run.st[ST_STEPS]) for i in sorted(parts)]
    record = None
    if impl.sampled:
        record = sampled_record(run.sampler, problem, done)
        done.stats["samples"] = int(run.sampler.progress[0])
        done.stats["transmissions"] = int(run.sampler.transmissions.sum())
    attrs = run_attrs(problem, ctrl, float(t0), float(t1), solves.solver, impl if impl.sampled else None,
                      metadata={"solve": "by_follower"})  # fmt: skip
    return SimulationResult(done.t, done.signals, done.states, done.status, done.message, done.stats, attrs,
                            done.extrema, sampled=record)  # fmt: skip


def _assembled_sampler(sampler, problem: Problem, parts: dict):
    """``sampler`` (fresh) holding each follower's own records from its solve: what it measured,
    held and sent, what it received on its links, and the samples every solve took."""
    indptr, _, _ = problem.graph.csr
    n_edges = int(indptr[-1])
    taken = min(int(part.run.sampler.progress[0]) for part in parts.values())
    rows = min(int(part.run.sampler.progress[1]) for part in parts.values())
    first = next(iter(parts.values())).run.sampler
    sampler.rec_tk[:rows] = first.rec_tk[:rows]
    for i, part in parts.items():
        own = part.run.sampler
        links = [*range(int(indptr[i]), int(indptr[i + 1])), n_edges + i]
        for name in ("rec_u", "rec_xm", "rec_vm"):
            getattr(sampler, name)[:rows, i] = getattr(own, name)[:rows, i]
        sampler.rec_lead[:rows, :, i] = own.rec_lead[:rows, :, i]
        sampler.rec_x_nb[:rows, links[:-1]] = own.rec_x_nb[:rows, links[:-1]]
        sampler.rec_v_nb[:rows, links[:-1]] = own.rec_v_nb[:rows, links[:-1]]
        sampler.sent[:taken, i] = own.sent[:taken, i]
        sampler.transmissions[i] = own.transmissions[i]
        sampler.due[links] = own.due[links]
        sampler.arrived[links] = own.arrived[links]
    sampler.progress[:] = (taken, rows)
    return sampler
