"""``solve_batch``: many variants of one problem (the runs ``mascot.simulate_batch`` makes its
rows of), as parallel compiled loops over runs, on threads (digital runs) or follower by
follower (``solve="by_follower"``).

Each run integrates with its own adaptive step size (not in lockstep), on all cores through
numba's ``prange``, in chunks that bound the memory held at once.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

from .._validation import choice
from ..control.base import Controller
from ..interface import Plant
from ..problem.problem import Problem
from ._engine import kernels_for
from ._monitor import NON_FINITE, run_of, stacked
from .byfollower import solve_by_follower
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
    solve,
    start_run,
)
from .variations import apply_implementation, apply_variation, check_same_structure

__all__ = ["solve_batch", "apply_variation", "SOLVES"]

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


def solve_batch(
    problem: Problem,
    controller: Controller,
    variations: Sequence[dict],
    *,
    t1: float,
    t0: float = 0.0,
    saveat=None,
    solver: SolverOptions | None = None,
    chunk_size: int | None = None,
    implementation: Implementation | None = None,
    solve: str = "network",
) -> Iterator[tuple[int, dict, SimulationResult, Controller]]:
    """(index, variation, result, its controller) of every run, in the order of ``variations``:
    what ``mascot.simulate_batch`` makes its rows of. The call is checked at once; the runs are
    solved as they are read.

    Parameters
    ----------
    problem : Problem
        The base run's problem.
    controller : Controller
        The base run's controller.
    variations : sequence of dict
        Per run, the settings that differ (``agents.<field>``, ``fault.<field>``,
        ``controller.<field>``, ``implementation.<field>``).
    t1 : float
        End of the horizon (s).
    t0 : float
        Start of the horizon (s).
    saveat : float or array_like, optional
        Output step or times, as in ``solve``.
    solver : SolverOptions, optional
        As in ``solve`` (single-rate).
    chunk_size : int, optional
        Continuous runs held in memory at once (default 256; ``solve="network"`` only).
    implementation : Implementation, optional
        A digital, networked controller for every run; such runs go on threads.
    solve : {"network", "by_follower"}
        Every run as one solve of the whole network, or follower by follower.
    """
    choice("solve", solve, SOLVES)
    if solve == "by_follower":
        if chunk_size is not None:
            raise ValueError("chunk_size: follower-by-follower solves hold one follower's solves at a time, not chunks")
        return solve_by_follower(problem, controller, variations, t0, t1, saveat, solver, implementation)
    chunk_size = 256 if chunk_size is None else chunk_size
    solver, t0, t1 = check_call(problem, controller, solver, t0, t1)
    if solver.multirate:
        raise ValueError(
            "solver.multirate: simulate_batch runs every run single-rate (one run per thread); the multirate scheme "
            "is for single runs of large networks in simulate"
        )
    if int(chunk_size) != chunk_size or chunk_size < 1:
        raise ValueError(f"chunk_size: expected a positive integer, got {chunk_size!r}")
    grid = _grid(float(t0), float(t1), saveat)
    implementation = checked_implementation(implementation)
    if implementation.sampled or any(k.startswith("implementation.") for v in variations for k in v):
        return _sampled_runs(problem, controller, variations, implementation, t0, t1, saveat, solver)
    return _parallel_runs(problem, controller, variations, grid, t0, t1, solver, chunk_size)


def _parallel_runs(problem, controller, variations, grid, t0, t1, solver, chunk_size) -> Iterator:
    """The continuous runs, a chunk at a time in the parallel compiled loop (``run_batch``)."""
    opts = solver.step_options()
    kernels = None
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
            yield first + r, chunk[r], result, pairs[r][1]


def _sampled_runs(problem, controller, variations, implementation, t0, t1, saveat, solver) -> Iterator:
    """The digital runs, on ``numba.get_num_threads()`` threads.

    The sample loop releases the GIL, so the threads run the compiled loops side by side; the
    first run goes alone, compiling the code that every later one shares.
    """

    def one(index: int):
        variation = variations[index]
        prob, ctrl = apply_variation(problem, controller, variation)
        check_same_structure(problem, prob, variation)
        impl = apply_implementation(implementation, variation)
        result = solve(prob, ctrl, t0=t0, t1=t1, saveat=saveat, solver=solver, implementation=impl)
        return index, variation, result, ctrl

    if not variations:
        return
    yield one(0)
    with ThreadPoolExecutor(max_workers=numba.get_num_threads()) as pool:
        yield from pool.map(one, range(1, len(variations)))
