"""``simulate_batch``: many variants of one problem, as parallel compiled loops over runs or
follower by follower (``solve="by_follower"``, ``simulate_by_follower``).

Each run integrates with its own adaptive step size (not in lockstep), on all cores through
numba's ``prange``, in chunks that bound the memory held at once.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

from .._validation import choice
from ..control.base import Controller
from ..interface import Plant
from ..problem.problem import Problem
from ._engine import kernels_for
from ._monitor import NON_FINITE, run_of, stacked
from .byfollower import run_by_follower
from .implementation import Implementation
from .numerics.step import ST_STATUS, ST_T
from .result import SimulationResult
from .simulate import (
    SolverOptions,
    _grid,
    _Run,
    check_call,
    checked_implementation,
    finish_run,
    run_attrs,
    simulate,
    start_run,
)
from .variations import BatchResult, apply_implementation, apply_variation, batch_row, check_same_structure

__all__ = ["simulate_batch", "simulate_by_follower", "BatchResult", "apply_variation"]

SOLVES = ("network", "by_follower")


def _stack(packed: list, path: str) -> tuple:
    """Stack each entry of equally shaped packed tuples along a new leading run axis."""
    out = []
    for k in range(len(packed[0])):
        items = [np.asarray(p[k]) for p in packed]
        shapes = {item.shape for item in items}
        if len(shapes) != 1:
            raise ValueError(f"variations: {path}[{k}] changes shape between runs ({sorted(shapes)})")
        out.append(np.ascontiguousarray(np.stack(items)))
    return tuple(out)


def simulate_batch(
    problem: Problem,
    controller: Controller,
    variations: Sequence[dict],
    *,
    t1: float,
    t0: float = 0.0,
    saveat=None,
    solver: SolverOptions | None = None,
    chunk_size: int | None = None,
    keep_results: bool = False,
    implementation: Implementation | None = None,
    solve: str = "network",
) -> BatchResult:
    """Run every variation of one problem structure in parallel compiled loops.

    Parameters
    ----------
    problem, controller : Problem, Controller
        The base run.
    variations : sequence of dict
        Per run, the settings that differ, e.g. ``{"agents.a2": [2, -2, 2, 2]}``; keys are
        ``agents.<field>``, ``fault.<field>``, ``controller.<field>`` or
        ``implementation.<field>``. The plant functions, the graph and the shapes must stay the same.
    t1, t0, saveat, solver
        As in ``simulate``.
    chunk_size : int, optional
        Runs held in memory at once (default 256; ``solve="network"`` only).
    keep_results : bool
        Also return each run's ``SimulationResult``.
    implementation : Implementation, optional
        A digital, networked controller for every run (variations may set
        ``implementation.<field>``); solving the whole network, such runs are solved by
        ``simulate`` on ``numba.get_num_threads()`` threads (the sample loop releases the GIL).
    solve : {"network", "by_follower"}
        Every run as one solve of the whole network, or follower by follower on a graph without
        cycles, a follower's solve shared by the runs that agree on it and everything upstream
        (``simulate_by_follower``).

    Returns
    -------
    BatchResult
        One row per run (status and worst-agent metrics), in the order of ``variations``.
    """
    choice("solve", solve, SOLVES)
    if solve == "by_follower":
        if chunk_size is not None:
            raise ValueError("chunk_size: follower-by-follower solves hold one follower's solves at a time, not chunks")
        return run_by_follower(problem, controller, variations, t0, t1, saveat, solver, keep_results, implementation)
    chunk_size = 256 if chunk_size is None else chunk_size
    start = time.perf_counter()
    solver, t0, t1 = check_call(problem, controller, solver, t0, t1)
    if solver.multirate:
        raise ValueError(
            "solver.multirate: simulate_batch runs every run single-rate (one run per thread); the multirate scheme "
            "is for single runs of large networks in simulate"
        )
    if int(chunk_size) != chunk_size or chunk_size < 1:
        raise ValueError(f"chunk_size: expected a positive integer, got {chunk_size!r}")
    grid = _grid(float(t0), float(t1), saveat)
    opts = solver.step_options()
    rows: list[dict] = []
    results: list[SimulationResult] | None = [] if keep_results else None
    kernels = None
    implementation = checked_implementation(implementation)
    if implementation.sampled or any(k.startswith("implementation.") for v in variations for k in v):
        ran = _sampled_runs(problem, controller, variations, implementation, t0, t1, saveat, solver, keep_results)
        return BatchResult([row for row, _ in ran], [r for _, r in ran] if keep_results else None,
                           time.perf_counter() - start)  # fmt: skip
    for first in range(0, len(variations), chunk_size):
        chunk = variations[first : first + chunk_size]
        pairs = [apply_variation(problem, controller, v) for v in chunk]
        for variation, (prob, _) in zip(chunk, pairs, strict=True):
            check_same_structure(problem, prob, variation)
        if kernels is None:
            # The compiled Nussbaum dispatch covers every function any run of the batch holds.
            held = {cls for v in variations for cls in apply_variation(problem, controller, v)[1].nussbaum_functions()}
            kernels = kernels_for(problem, controller, nussbaums=tuple(held))
        runs = [start_run(prob, ctrl, kernels, grid, t0, t1) for prob, ctrl in pairs]
        plant = Plant(*_stack([r.p[0] for r in runs], "plant"))
        q = _stack([r.p[1] for r in runs], "controller")
        work = np.ascontiguousarray(np.stack([r.p[2] for r in runs]))
        y = np.ascontiguousarray(np.stack([r.y for r in runs]))
        fy = np.empty_like(y)
        st = np.ascontiguousarray(np.stack([r.st for r in runs]))
        out = np.ascontiguousarray(np.stack([r.out for r in runs]))
        counters = np.ascontiguousarray(np.stack([r.counters for r in runs]))
        finite = np.array([r.finite for r in runs])
        # A run that starts non-finite takes no step (its horizon is empty).
        st[~finite, ST_T] = t1
        mon = stacked([r.mon for r in runs])
        # Runs differ in cost by orders of magnitude: hand them out one at a time, not in blocks.
        with numba.parallel_chunksize(1):
            kernels.run_batch(plant, q, work, y, fy, st, grid, out, *opts, counters, float(t0), float(t1), mon)
        for r, run in enumerate(runs):
            if not run.finite:
                st[r, ST_T] = t0
                st[r, ST_STATUS] = NON_FINITE
            done = finish_run(
                kernels,
                pairs[r][1],
                problem,
                grid,
                _Run(
                    (Plant(*(a[r] for a in plant)), tuple(a[r] for a in q), work[r]),
                    y[r], fy[r], counters[r],
                    run_of(mon, r),
                    st[r], out[r], run.finite,
                ),
                solver,
            )  # fmt: skip
            attrs = run_attrs(problem, pairs[r][1], float(t0), float(t1), solver)
            result = SimulationResult(done.t, done.signals, done.states, done.status, done.message, done.stats, attrs,
                                      done.extrema)  # fmt: skip
            rows.append(batch_row(first + r, chunk[r], result, pairs[r][1]))
            if results is not None:
                results.append(result)
    return BatchResult(rows, results, time.perf_counter() - start)


def _sampled_runs(problem, controller, variations, implementation, t0, t1, saveat, solver, keep) -> list:
    """(row, result when ``keep``) of each digital run, on ``numba.get_num_threads()`` threads.

    The sample loop releases the GIL, so the threads run the compiled loops side by side; the
    first run goes alone, compiling the code that every later one shares.
    """

    def one(index: int):
        variation = variations[index]
        prob, ctrl = apply_variation(problem, controller, variation)
        check_same_structure(problem, prob, variation)
        impl = apply_implementation(implementation, variation)
        result = simulate(prob, ctrl, t0=t0, t1=t1, saveat=saveat, solver=solver, implementation=impl)
        return batch_row(index, variation, result, ctrl), result if keep else None

    if not variations:
        return []
    first = one(0)
    with ThreadPoolExecutor(max_workers=numba.get_num_threads()) as pool:
        return [first, *pool.map(one, range(1, len(variations)))]


def simulate_by_follower(
    problem: Problem, controller: Controller, variations: Sequence[dict], **options
) -> BatchResult:
    """``simulate_batch(..., solve="by_follower")``: every run solved follower by follower.

    On a graph without cycles through the followers, each follower is solved on its own with its
    own adaptive steps, everyone it hears first, reading their x and v from the dense output of
    their solves (with a digital controller: their states at the sample instants). Solves are
    shared between runs whose settings agree on a follower and everything upstream of it
    (per-follower settings ``agents.<field>``; any other setting changes every follower). For
    sweeps of small networks: every follower's solve holds the whole state's output grid while
    it runs, so a single run of a large network belongs to ``SolverOptions(multirate=True)``.

    Parameters
    ----------
    problem, controller, variations
        As in ``simulate_batch``; the graph must have no cycle through the followers.
    **options
        ``t1``, ``t0``, ``saveat``, ``solver`` (RK45 or DOP853, not ``multirate``),
        ``keep_results`` and ``implementation``, as in ``simulate_batch``.

    Returns
    -------
    BatchResult
        Rows as ``simulate_batch``'s; ``steps`` is the most accepted steps of one follower's
        solve in the run, ``nfev`` the follower evaluations of the solves the run is made of (a
        shared solve counted in every run that uses it).
    """
    return simulate_batch(problem, controller, variations, solve="by_follower", **options)
