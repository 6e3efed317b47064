"""The entry points: ``simulate``, ``simulate_batch`` and ``simulate_by_follower``.

Each is one pipeline: the engine (``mascot.simulation``) checks the call, plans it, drives the
solver loop and returns named results; this layer adds what reads those results, the
verification of a run at tighter tolerances (``mascot.analysis.verification``) and a batch's
rows with their tracking metrics (``mascot.analysis.metrics``). The engine imports neither.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from ._validation import MAX_OUTPUT_TIMES
from .analysis.metrics import tracking_metrics
from .analysis.verification import verify as verify_run
from .control.base import Controller
from .problem.problem import Problem
from .simulation.batch import solve_batch
from .simulation.implementation import Implementation
from .simulation.result import SimulationError, SimulationResult
from .simulation.simulate import SolverOptions, solve

__all__ = ["simulate", "simulate_batch", "simulate_by_follower", "BatchResult", "batch_row"]


def simulate(
    problem: Problem,
    controller: Controller,
    *,
    t1: float,
    t0: float = 0.0,
    saveat=None,
    solver: SolverOptions | None = None,
    progress: bool = False,
    throw: bool = False,
    metadata: dict | None = None,
    verify: bool = False,
    verify_factor: float = 100.0,
    verify_rtol: float = 1e-2,
    max_output_times: int = MAX_OUTPUT_TIMES,
    max_output_bytes: float = 4 * 2**30,
    implementation: Implementation | None = None,
) -> SimulationResult:
    """Integrate the closed loop of ``problem`` under ``controller`` from t0 to t1.

    Parameters
    ----------
    problem : Problem
        Agents, graph, leader and actuator.
    controller : Controller
        The controller and its parameters (``Scheme1``, ``Scheme2`` or your own).
    t1 : float
        End of the horizon (s).
    t0 : float
        Start of the horizon (s).
    saveat : float or array_like, optional
        Output step (s, default 0.01) or explicit increasing output times in [t0, t1].
    solver : SolverOptions, optional
        Integrator settings (RK45, rtol 1e-6, atol 1e-9 by default).
    progress : bool
        Show a progress bar (the integration pauses and resumes without changing its steps).
    throw : bool
        Raise ``SimulationError`` (carrying the partial result) when the solve fails, instead of
        returning a result whose ``status`` says so.
    metadata : dict, optional
        Extra entries for ``result.attrs`` (for example the scenario the run came from).
    verify : bool
        Solve again with rtol and atol divided by ``verify_factor`` and attach the comparison
        (``result.verification``): the run is *converged* when the status is the same and every
        metric of ``tracking_metrics`` changes by at most ``verify_rtol`` (relative).
    verify_factor : float
        How much tighter the reference run's rtol and atol are (> 1).
    verify_rtol : float
        The largest relative change of a metric that counts as converged.
    max_output_times : int
        Refuse a ``saveat`` that would save more output times than this.
    max_output_bytes : float
        Refuse a ``saveat`` whose saved trajectories would hold more bytes than this (4 GiB).
    implementation : Implementation, optional
        A digital, networked controller: sample period, sensors, quantisers, rate limit, link
        delays and losses, event-triggered broadcasting (default: the ideal continuous loop).
        The result then also holds ``x_measured``, ``v_measured`` and ``result.sampled``.

    Returns
    -------
    SimulationResult
        Signals on the output grid up to where the solve stopped, statistics and status.
    """
    result = solve(
        problem, controller, t1=t1, t0=t0, saveat=saveat, solver=solver, progress=progress, metadata=metadata,
        max_output_times=max_output_times, max_output_bytes=max_output_bytes, implementation=implementation,
    )  # fmt: skip
    if verify:
        result = verify_run(
            result, problem, controller, t0=t0, t1=t1, saveat=saveat,
            solver=SolverOptions() if solver is None else solver, factor=verify_factor, rtol=verify_rtol,
            metadata=metadata, implementation=implementation,
        )  # fmt: skip
    if throw and not result.success:
        raise SimulationError(result.message, result)
    return result


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Outcome of every run of a batch.

    Attributes
    ----------
    rows : list of dict
        Per run (``batch_row``): its index, the variation, status, t_final, steps,
        right-hand-side evaluations (``nfev``) and the controller's counters, the failing
        follower (0 when none), the smallest exact alpha-dot denominator, a ``near_singular``
        warning and the overall (worst-agent) tracking metrics.
    results : list of SimulationResult or None
        The trajectories, when ``keep_results=True``.
    wall_time_s : float
        Time of the whole batch (s), compile included.
    """

    rows: list
    results: list | None
    wall_time_s: float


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
    problem : Problem
        The base run's problem.
    controller : Controller
        The base run's controller.
    variations : sequence of dict
        Per run, the settings that differ, e.g. ``{"agents.a2": [2, -2, 2, 2]}``; keys are
        ``agents.<field>``, ``fault.<field>``, ``controller.<field>`` or
        ``implementation.<field>``. The plant functions, the graph and the shapes must stay the same.
    t1 : float
        End of the horizon (s), as in ``simulate``.
    t0 : float
        Start of the horizon (s).
    saveat : float or array_like, optional
        As in ``simulate``.
    solver : SolverOptions, optional
        As in ``simulate``.
    chunk_size : int, optional
        Runs held in memory at once (default 256; ``solve="network"`` only).
    keep_results : bool
        Also return each run's ``SimulationResult``.
    implementation : Implementation, optional
        A digital, networked controller for every run (variations may set
        ``implementation.<field>``); solving the whole network, such runs are solved one per
        thread on ``numba.get_num_threads()`` threads (the sample loop releases the GIL).
    solve : {"network", "by_follower"}
        Every run as one solve of the whole network, or follower by follower on a graph without
        cycles, a follower's solve shared by the runs that agree on it and everything upstream
        (``simulate_by_follower``).

    Returns
    -------
    BatchResult
        One row per run (status and worst-agent metrics), in the order of ``variations``.
    """
    start = time.perf_counter()
    runs = solve_batch(
        problem, controller, variations, t1=t1, t0=t0, saveat=saveat, solver=solver, chunk_size=chunk_size,
        implementation=implementation, solve=solve,
    )  # fmt: skip
    return _collect(runs, keep_results, start)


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
    problem : Problem
        The base run's problem; the graph must have no cycle through the followers.
    controller : Controller
        The base run's controller.
    variations : sequence of dict
        As in ``simulate_batch``.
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


def _collect(runs: Iterator, keep_results: bool, start: float) -> BatchResult:
    rows: list[dict] = []
    results: list[SimulationResult] | None = [] if keep_results else None
    for index, variation, result, controller in runs:
        rows.append(batch_row(index, variation, result, controller))
        if results is not None:
            results.append(result)
    return BatchResult(rows, results, time.perf_counter() - start)


def batch_row(index: int, variation: dict, result: SimulationResult, controller: Controller) -> dict:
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
