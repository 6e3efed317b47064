"""``simulate_batch``: many variants of one problem as parallel compiled loops over runs.

Each run integrates with its own adaptive step size (not in lockstep), on all cores through
numba's ``prange``, in chunks that bound the memory held at once.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numba
import numpy as np

from ..analysis.metrics import tracking_metrics
from ..control.base import Controller
from ..interface import Plant
from ..problem.problem import Problem
from ._engine import kernels_for, schedule
from ._monitor import NON_FINITE, run_of, stacked
from .implementation import Implementation
from .numerics.step import ST_STATUS, ST_T
from .result import SimulationResult
from .simulate import (
    SolverOptions,
    _grid,
    _Run,
    check_call,
    finish_run,
    run_attrs,
    simulate,
    start_run,
)

__all__ = ["simulate_batch", "BatchResult", "apply_variation"]

_SECTIONS = ("agents", "fault", "controller", "implementation")


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Outcome of every run of a batch.

    Attributes
    ----------
    rows : list of dict
        Per run: its index, the variation, status, t_final, steps, right-hand-side evaluations
        (``nfev``) and the controller's counters, the failing follower (0 when none), the
        smallest exact alpha-dot denominator, a ``near_singular`` warning and the overall
        (worst-agent) tracking metrics.
    results : list of SimulationResult or None
        The trajectories, when ``keep_results=True``.
    wall_time_s : float
        Time of the whole batch (s), compile included.
    """

    rows: list
    results: list | None
    wall_time_s: float


def apply_variation(problem: Problem, controller: Controller, variation: dict) -> tuple[Problem, Controller]:
    """Problem and controller with ``{"agents.a1": ..., "fault.omega": ..., "controller.rho1": ...}`` set."""
    agents_kw: dict[str, object] = {}
    fault_kw: dict[str, object] = {}
    ctrl_kw: dict[str, object] = {}
    for key, value in variation.items():
        section, _, name = key.partition(".")
        if section not in _SECTIONS or not name:
            raise ValueError(
                f"variations: unknown key {key!r}; use agents.<field>, fault.<field>, controller.<field> or "
                "implementation.<field>"
            )
        if section == "implementation":
            continue  # read by ``apply_implementation``
        {"agents": agents_kw, "fault": fault_kw, "controller": ctrl_kw}[section][name] = value
    try:
        agents = replace(problem.agents, **agents_kw) if agents_kw else problem.agents  # type: ignore[arg-type]
        if fault_kw and problem.shared_actuator is None:
            raise ValueError(
                f"variations: {sorted(fault_kw)} need one fault for every follower; this problem gives each its own"
            )
        actuator = replace(problem.actuator, **fault_kw) if fault_kw else problem.actuator  # type: ignore[type-var]
        controller = replace(controller, **ctrl_kw) if ctrl_kw else controller  # type: ignore[type-var]
    except TypeError as exc:
        raise ValueError(f"variations: {exc}") from None
    return replace(problem, agents=agents, actuator=actuator), controller


def apply_implementation(implementation: Implementation, variation: dict) -> Implementation:
    """``implementation`` with the ``implementation.<field>`` entries of ``variation`` set."""
    changes = {k.partition(".")[2]: v for k, v in variation.items() if k.startswith("implementation.")}
    if not changes:
        return implementation
    try:
        return replace(implementation, **changes)
    except TypeError as exc:
        raise ValueError(f"variations: {exc}") from None


def _schedule_key(problem: Problem):
    func = schedule(problem)
    return None if func is None else func.__mascot_source__


def check_same_structure(base: Problem, varied: Problem, variation: dict) -> None:
    """Every run shares the compiled code: same plant functions, graph and fault schedule."""
    for name in ("f", "g", "delta1", "delta2"):
        if getattr(varied.agents, name) is not getattr(base.agents, name):
            raise ValueError(f"variations: agents.{name} must be the same in every run (it is compiled once)")
    if varied.graph is not base.graph:
        raise ValueError("variations: the graph must be the same in every run")
    if _schedule_key(varied) != _schedule_key(base):
        raise ValueError(
            f"variations: {sorted(k for k in variation if k.startswith('fault.'))} change the compiled schedule of "
            "a time-varying fault; run such variants in separate batches"
        )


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
    chunk_size: int = 256,
    keep_results: bool = False,
    implementation: Implementation | None = None,
) -> BatchResult:
    """Run every variation of one problem structure in parallel compiled loops.

    Parameters
    ----------
    problem, controller : Problem, Controller
        The base run.
    variations : sequence of dict
        Per run, the settings that differ, e.g. ``{"agents.a2": [2, -2, 2, 2]}``; keys are
        ``agents.<field>``, ``fault.<field>`` or ``controller.<field>``. The plant functions, the
        graph and the shapes must stay the same.
    t1, t0, saveat, solver
        As in ``simulate``.
    chunk_size : int
        Runs held in memory at once.
    keep_results : bool
        Also return each run's ``SimulationResult``.
    implementation : Implementation, optional
        A digital, networked controller for every run (variations may set
        ``implementation.<field>``); such runs are solved one after the other by ``simulate``
        (the sample loop has no parallel batch form).

    Returns
    -------
    BatchResult
        One row per run (status and worst-agent metrics), in the order of ``variations``.
    """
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
    implementation = Implementation() if implementation is None else implementation
    if implementation.sampled or any(k.startswith("implementation.") for v in variations for k in v):
        for index, variation in enumerate(variations):
            prob, ctrl = apply_variation(problem, controller, variation)
            check_same_structure(problem, prob, variation)
            impl = apply_implementation(implementation, variation)
            result = simulate(prob, ctrl, t0=t0, t1=t1, saveat=saveat, solver=solver, implementation=impl)
            rows.append(_row(index, variation, result, ctrl))
            if results is not None:
                results.append(result)
        return BatchResult(rows, results, time.perf_counter() - start)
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
            rows.append(_row(first + r, chunk[r], result, pairs[r][1]))
            if results is not None:
                results.append(result)
    return BatchResult(rows, results, time.perf_counter() - start)


def _row(index: int, variation: dict, result: SimulationResult, controller: Controller) -> dict:
    """One row of a batch's table: the variation, the status, the statistics and the metrics."""
    stats = result.stats
    row = {
        "run": index,
        **{k: _plain(v) for k, v in variation.items()},
        "status": result.status,
        "t_final": stats["t_final"],
        "steps": stats["steps"],
        "nfev": stats["nfev"],
        **{name: stats[name] for name in controller.counter_names},
        **_diagnostics(stats),
        **tracking_metrics(result)["overall"],
    }
    if "transmissions" in stats:
        row["samples"] = stats["samples"]
        row["transmissions"] = stats["transmissions"]
    return row


def _diagnostics(stats: dict) -> dict:
    """The failing follower (0 when none) and the alpha-dot denominator watch of one run."""
    agent = stats.get("failing_agent")
    return {
        "failing_agent": 0 if agent is None else int(agent),
        "min_alpha_dot_denominator": float(stats.get("min_alpha_dot_denominator", float("nan"))),
        "near_singular": bool(stats.get("near_singular", False)),
    }


def _plain(value):
    arr = np.asarray(value)
    return arr.item() if arr.ndim == 0 else str(arr.tolist())
