"""``solve``: integrate one closed loop (what ``mascot.simulate`` runs, before it verifies).

The pipeline of a run: validate the call (``check_call``), plan it (pack the problem and the
controller, pick the compiled kernels, attach a digital controller's sampler), drive the solver
loop (single-rate, multirate or sampled), and name the result (``finish_run``). ``simulate_batch``
and the follower-by-follower solve use the same pieces.
"""

from __future__ import annotations

import re
import time
from dataclasses import asdict, dataclass
from typing import Any

import numba
import numpy as np

from .._validation import MAX_OUTPUT_TIMES, choice, finite_scalar
from ..control.base import Controller
from ..params import param
from ..problem.problem import Problem
from . import _multirate, _sampled, _solver
from ._engine import initial_state, kernels_for, pack, signal_names, start_filters
from ._monitor import (
    CP_NEW,
    CP_NEW_T,
    CP_OLD,
    CP_OLD_T,
    D_LAST,
    D_MIN,
    D_MIN_T,
    DIAG_ROWS,
    I_AGENT,
    I_CP_SPACING,
    I_EVIDENCE,
    INFO_SIZE,
    INTEGRAL_ROWS,
    NON_FINITE,
    RUNNING,
    T_LAST,
    Monitor,
    Status,
)
from .implementation import Implementation, SampledData, pack_sampler
from .numerics.step import ST_GRID, ST_H, ST_REJECTED, ST_STATUS, ST_STEPS, ST_T, StepOptions
from .numerics.tableaux import METHODS, STEP_CONTROLS, tableau
from .result import Extrema, SimulationResult

__all__ = ["SolverOptions", "solve"]

# Plant signals whose extrema over every accepted step the solver keeps.
EXTREMA_SIGNALS = ("dx", "u", "uF")
# The output step of ``simulate`` and of scenario files when none is given (s).
DEFAULT_SAVEAT = 0.01
# A run whose smallest alpha-dot denominator fell below this passed near a singular point.
NEAR_SINGULAR_DENOMINATOR = 0.1


@dataclass(frozen=True)
class SolverOptions:
    """Adaptive-step integrator settings.

    Parameters
    ----------
    method : {"RK45", "DOP853"}
        Dormand-Prince 5(4) (as ``scipy.integrate.RK45``) or 8(5,3).
    rtol, atol : float
        Relative and absolute tolerances of the local error.
    max_steps : int
        Stop with status ``max_steps`` after this many accepted steps (0: no limit).
    max_abs_state : float
        Stop when any state exceeds this in absolute value: status ``escaped`` when a
        follower's growth is faster than exponential (a finite-time escape), else ``diverged``.
    parallel_agents : int
        A single run of at least this many agents shares the agents among numba's threads,
        when the controller has a ``parallel_kernel`` (0: never). The states are the same
        either way; ``simulate_batch`` always runs each run on one thread.
    step_control : {"I", "PI"}
        The step-size control: SciPy's (``I``) or Hairer's stabilised PI control (``PI``, beta
        0.04, as DOPRI5), which rejects fewer steps where stability limits the step size.
    multirate : bool
        Step every follower with its own step size (RK45, continuous runs of ``simulate``): a
        macro step for all, refined by halving for the followers whose own
        error norm exceeds 1 and for those that hear them, neighbours coupled through their
        dense output; the step control sets the macro step from the errors' 70 % quantile. For
        large networks where a few followers at a time need short steps. ``steps`` then counts
        macro steps; ``stats`` adds ``follower_evaluations``, ``refined_follower_steps`` and
        ``deepest_level``.
    """

    method: str = param("RK45", "RK45 (Dormand-Prince 5(4)) or DOP853 (8(5,3))", kind="choice", options=METHODS)
    rtol: float = param(1e-6, "relative tolerance", positive=True)
    atol: float = param(1e-9, "absolute tolerance", positive=True)
    max_steps: int = param(5_000_000, "stop with status max_steps after this many steps (0: never)", kind="integer",
                           nonnegative=True)  # fmt: skip
    max_abs_state: float = param(1e10, 'a larger state stops the run ("escaped" or "diverged")', positive=True)
    parallel_agents: int = param(
        128, "from this many agents on, a run shares the agents among threads (0: never)", kind="integer",
        nonnegative=True,
    )  # fmt: skip
    step_control: str = param("I", "step-size control: I (SciPy's) or PI (Hairer's stabilised)", kind="choice",
                              options=STEP_CONTROLS)  # fmt: skip
    multirate: bool = param(False, "every follower with its own step size (large networks)", kind="bool")

    def __post_init__(self) -> None:
        choice("method", self.method, METHODS)
        choice("step_control", self.step_control, STEP_CONTROLS)
        finite_scalar("rtol", self.rtol, positive_only=True)
        finite_scalar("atol", self.atol, positive_only=True)
        finite_scalar("max_abs_state", self.max_abs_state, positive_only=True)
        if int(self.max_steps) != self.max_steps or not 0 <= self.max_steps <= 2**63 - 1:
            raise ValueError(f"max_steps: expected an integer in [0, 2^63 - 1], got {self.max_steps!r}")
        if int(self.parallel_agents) != self.parallel_agents or self.parallel_agents < 0:
            raise ValueError(f"parallel_agents: expected an integer >= 0, got {self.parallel_agents!r}")
        if not isinstance(self.multirate, bool | np.bool_):
            raise TypeError(f"multirate: expected True or False, got {self.multirate!r}")

    def step_options(self) -> StepOptions:
        """What the compiled loops read of these settings."""
        tab = tableau(self.method, self.step_control)
        return StepOptions(tab, float(self.rtol), float(self.atol), int(self.max_steps), float(self.max_abs_state))


def _grid(t0: float, t1: float, saveat, max_output_times: int = MAX_OUTPUT_TIMES) -> np.ndarray:
    if saveat is None:
        saveat = DEFAULT_SAVEAT
    if not np.isfinite(t1 - t0):
        raise ValueError(f"t1: the horizon t1 - t0 = {t1 - t0} is not finite")
    if np.ndim(saveat) == 0:
        dt = finite_scalar("saveat", saveat, positive_only=True)
        points = (t1 - t0) / dt
        if not points <= max_output_times:
            raise ValueError(
                f"saveat: {saveat:g} s over a horizon of {t1 - t0:g} s would save {points:.3g} output times; the "
                f"limit is {max_output_times:,} (pass max_output_times to simulate to allow more)"
            )
        count = int(np.floor(points + 1e-9)) + 1
        grid = t0 + dt * np.arange(count)
        if grid[-1] < t1 - 1e-12 * max(1.0, abs(t1)):
            grid = np.append(grid, t1)
        return grid
    grid = np.asarray(saveat, dtype=np.float64).reshape(-1)
    if grid.size == 0 or not np.all(np.isfinite(grid)):
        raise ValueError("saveat: expected a non-empty array of finite times")
    if np.any(np.diff(grid) <= 0) or grid[0] < t0 or grid[-1] > t1:
        raise ValueError(f"saveat: times must increase strictly and lie in [t0, t1] = [{t0}, {t1}]")
    return grid


def solve(
    problem: Problem,
    controller: Controller,
    *,
    t1: float,
    t0: float = 0.0,
    saveat=None,
    solver: SolverOptions | None = None,
    progress: bool = False,
    metadata: dict | None = None,
    max_output_times: int = MAX_OUTPUT_TIMES,
    max_output_bytes: float = 4 * 2**30,
    implementation: Implementation | None = None,
) -> SimulationResult:
    """Integrate the closed loop of ``problem`` under ``controller`` from t0 to t1 (``mascot.simulate``
    without its verification and ``throw``).

    Parameters
    ----------
    problem : Problem
        Agents, graph, leader and actuator.
    controller : Controller
        The controller and its parameters (``Scheme1``, ``Scheme2`` or your own).
    t1, t0 : float
        Horizon (s).
    saveat : float or array_like, optional
        Output step (s, default 0.01) or explicit increasing output times in [t0, t1].
    solver : SolverOptions, optional
        Integrator settings (RK45, rtol 1e-6, atol 1e-9 by default).
    progress : bool
        Show a progress bar (the integration pauses and resumes without changing its steps).
    metadata : dict, optional
        Extra entries for ``result.attrs`` (for example the scenario the run came from).
    max_output_times, max_output_bytes : int, float
        Refuse a ``saveat`` that would save more output times, or hold more bytes of saved
        trajectories, than this (4 GiB by default).
    implementation : Implementation, optional
        A digital, networked controller: sample period, sensors, quantisers, rate limit, link
        delays and losses, event-triggered broadcasting (default: the ideal continuous loop).
        The result then also holds ``x_measured``, ``v_measured`` and ``result.sampled``.

    Returns
    -------
    SimulationResult
        Signals on the output grid up to where the solve stopped, statistics and status.
    """
    solver, t0, t1 = check_call(problem, controller, solver, t0, t1)
    implementation = checked_implementation(implementation)
    implementation.check(problem, t0, t1)
    if solver.multirate and implementation.sampled:
        raise ValueError(
            "solver.multirate: a digital controller (implementation.sample_period > 0) restarts every follower at "
            "each sample; use the single-rate solver (multirate=False)"
        )
    controller = controller.for_sample_period(implementation.sample_period)
    grid = _grid(t0, t1, saveat, max_output_times)
    _check_output_memory(grid.size, problem, controller, max_output_bytes)
    plan = _plan(problem, controller, solver, implementation, grid, t0, t1)
    solve_time = _drive(plan, progress)
    return _named(plan, solve_time, metadata)


@dataclass
class _Plan:
    """A solve made ready: the packed run, its compiled kernels, and how to drive its loop.

    ``advance(pause)`` runs the loop to ``pause`` (a time, or a sample count of a digital run)
    and says whether it is still running; ``end`` is the last pause, ``pauses`` those of a
    progress bar (every 2 %; the same steps and samples either way).
    """

    problem: Problem
    controller: Controller
    solver: SolverOptions
    implementation: Implementation
    grid: np.ndarray
    t0: float
    t1: float
    kernels: Any
    run: _Run
    advance: Any
    end: float
    pauses: np.ndarray
    block: Any
    sampler: Any
    compile_time: float


def _plan(problem, controller, solver, implementation, grid, t0, t1) -> _Plan:
    """Pack, compile (timed apart: a zero-length call of the loop compiles it) and set the first step."""
    start = time.perf_counter()
    p = pack(problem, controller)
    kernels = kernels_for(problem, controller, kernel=_kernel_for(controller, problem.n, solver), n_q=len(p[1]))
    try:
        run = start_run(problem, controller, kernels, grid, t0, t1, p)
    except numba.core.errors.NumbaError as exc:
        # numba's report is long; its first line that is not pipeline context says what is wrong.
        # numba colours its messages when colorama is installed (mkdocs-material brings it).
        text = re.sub(r"\x1b\[[0-9;]*m", "", str(exc))
        lines = [line for line in text.splitlines() if line.strip()]
        reason = next((line for line in lines if not line.startswith(("Failed in", "During", "File", " "))), lines[0])
        raise TypeError(
            f"agents: the plant functions or the controller kernel could not be compiled by numba: {reason}"
        ) from exc
    opts = solver.step_options()
    net = _solver.Network(run.p, run.counters)
    run.st[ST_H] = kernels.initial_step(net, t0, run.y, run.fy, opts.rtol, opts.atol, opts.tab.error_order, t1 - t0)
    block = None
    if implementation.sampled:
        sampler = attach_sampler(run, implementation, problem, controller, grid, t0, t1)
        span = 2 * problem.n if sampler.euler else run.y.size
        group = _sampled.network_group(run.p, run.counters, run.y, span, problem.n)
        held = (run.y, run.fy, run.st, t1, 0, grid, run.out, run.p, opts, run.counters, run.mon, group)
        kernels.run_sampled(*held)  # no samples: compiles the sample loop, so that its time is apart

        def advance(pause) -> bool:
            return kernels.run_sampled(*held[:4], int(pause), *held[5:]) == RUNNING

        end, pauses = sampler.n_samples, np.unique(np.linspace(0, sampler.n_samples, 51).astype(np.int64)[1:])
    else:
        sampler = None
        block = multirate_arrays(problem, controller, run.y.size) if solver.multirate else _solver.whole(run.y.size)
        step = kernels.advance_multirate if solver.multirate else kernels.advance
        step(net, run.y, run.fy, run.st, t0, t0, grid, run.out, opts, run.mon, block)  # zero length: compiles

        def advance(pause) -> bool:
            step(net, run.y, run.fy, run.st, t1, pause, grid, run.out, opts, run.mon, block)
            return run.st[ST_STATUS] == RUNNING

        end, pauses = t1, np.linspace(t0, t1, 51)[1:]
    run.st[ST_STATUS] = RUNNING
    return _Plan(problem, controller, solver, implementation, grid, t0, t1, kernels, run, advance, end, pauses,
                 block, sampler, time.perf_counter() - start)  # fmt: skip


def _drive(plan: _Plan, progress: bool) -> float:
    """Run the planned loop to the end of the horizon (pausing for a progress bar); its time (s)."""
    start = time.perf_counter()
    run, t0, t1 = plan.run, plan.t0, plan.t1
    if not run.finite:
        run.st[ST_STATUS] = NON_FINITE
        return time.perf_counter() - start
    bar = _progress_bar(t1 - t0, plan.problem, plan.controller) if progress else None
    for pause in plan.pauses if progress else np.array([plan.end]):
        running = plan.advance(pause)
        if bar is not None:
            bar.update(min(run.st[ST_T], t1) - t0 - bar.n)
        if not running:
            break
    if bar is not None:
        bar.close()
    return time.perf_counter() - start


def _named(plan: _Plan, solve_time: float, metadata: dict | None) -> SimulationResult:
    """The result of a driven plan: signals, extrema, the named status and every statistic."""
    problem, controller, solver, sampler = plan.problem, plan.controller, plan.solver, plan.sampler
    done = finish_run(plan.kernels, controller, problem, plan.grid, plan.run, solver)
    if solver.multirate:
        done.stats["refined_follower_steps"] = done.stats["rejected_steps"]
        done.stats["rejected_steps"] = 0  # macro steps are never rejected; follower steps are refined
        done.stats["follower_evaluations"] = int(plan.block.stats[_multirate.MR_EVALUATIONS])
        done.stats["deepest_level"] = int(plan.block.stats[_multirate.MR_DEEPEST])
    record = None
    if sampler is not None:
        record = sampled_record(sampler, problem, done)
        done.stats["samples"] = int(sampler.progress[0])
        done.stats["transmissions"] = int(sampler.transmissions.sum())
    stats = {
        **done.stats,
        "compile_time_s": plan.compile_time,
        "cached_on_disk": plan.kernels.cached_on_disk,
        "lean_rhs": plan.kernels.lean,
        "solve_time_s": solve_time,
    }
    attrs = run_attrs(problem, controller, plan.t0, plan.t1, solver, plan.implementation, metadata)
    return SimulationResult(
        done.t, done.signals, done.states, done.status, done.message, stats, attrs, done.extrema, sampled=record
    )


def checked_implementation(implementation) -> Implementation:
    """The implementation of a run: the ideal continuous loop when None; a TypeError naming the
    field for anything but an ``Implementation``."""
    implementation = Implementation() if implementation is None else implementation
    if not isinstance(implementation, Implementation):
        raise TypeError(f"implementation: expected an Implementation, got {type(implementation).__name__}")
    return implementation


def check_call(problem, controller, solver, t0, t1) -> tuple[SolverOptions, float, float]:
    """The checks ``simulate`` and ``simulate_batch`` share: types, horizon, fault parameters over it."""
    if not isinstance(problem, Problem):
        raise TypeError(f"problem: expected a Problem, got {type(problem).__name__}")
    if not isinstance(controller, Controller) or getattr(type(controller), "kernel", None) is None:
        kind = type(controller).__name__
        raise TypeError(f"controller: expected a Controller with a compiled kernel, got {kind}")
    solver = SolverOptions() if solver is None else solver
    if not isinstance(solver, SolverOptions):
        raise TypeError(f"solver: expected SolverOptions, got {type(solver).__name__}")
    t0 = finite_scalar("t0", t0)
    t1 = finite_scalar("t1", t1)
    if t1 <= t0:
        raise ValueError(f"t1: must be greater than t0 = {t0}, got {t1}")
    try:
        problem.check_horizon(t0, t1)
    except ValueError as exc:
        raise ValueError(f"fault: {exc} (checked every 1 ms of the horizon)") from None
    return solver, t0, t1


def _check_output_memory(points: int, problem: Problem, controller: Controller, limit: float) -> None:
    """The saved states, signals and envelopes of ``points`` output times must fit ``limit`` bytes."""
    n = problem.n
    per_point = 2 * (2 * n + controller.state_size(n)) + (len(signal_names(controller)) + 8) * n
    needed = 8.0 * points * per_point
    if needed > limit:
        raise ValueError(
            f"saveat: {points:,} output times of {n} agents would hold about {needed / 2**30:.3g} GiB of "
            f"trajectories; the limit is {limit / 2**30:.3g} GiB (a coarser saveat, or max_output_bytes)"
        )


def multirate_arrays(problem: Problem, controller: Controller, size: int) -> _multirate.Layout:
    """``advance_multirate``'s ``Layout``: each follower's state indices (x, v and its controller
    states) and the followers that hear it, in CSR form."""
    n = problem.n
    labels = [controller.layout(n).label(j, n) for j in range(size - 2 * n)] if size > 2 * n else []
    owner = np.concatenate([np.arange(n), np.arange(n), [label[0] for label in labels if label is not None]])
    if owner.size != size:
        raise ValueError(f"controller: {controller.name}'s layout does not cover its {size - 2 * n} states")
    own_idx = np.argsort(owner, kind="stable").astype(np.int64)
    own_ptr = np.concatenate([[0], np.cumsum(np.bincount(owner.astype(np.int64), minlength=n))]).astype(np.int64)
    indptr, indices = problem.graph.csr[0], problem.graph.csr[1]
    hearer = np.repeat(np.arange(n), np.diff(indptr))
    order = np.argsort(indices, kind="stable")
    child = hearer[order].astype(np.int64)
    child_ptr = np.concatenate([[0], np.cumsum(np.bincount(indices, minlength=n))]).astype(np.int64)
    return _multirate.Layout(own_ptr, own_idx, child_ptr, child, np.zeros(_multirate.MR_STATS))


def _kernel_for(controller: Controller, n: int, solver: SolverOptions):
    """The controller's parallel kernel for a large network on several threads, else its kernel."""
    parallel = getattr(type(controller), "parallel_kernel", None)
    if solver.multirate:
        return type(controller).kernel  # the followers stepped at a time are few
    if parallel is not None and 0 < solver.parallel_agents <= n and numba.get_num_threads() > 1:
        return parallel
    return type(controller).kernel


@dataclass
class _Run:
    """What one solve holds: the packed parameters, the state, the solver's and the watch's arrays."""

    p: tuple
    y: np.ndarray
    fy: np.ndarray
    counters: np.ndarray
    mon: Monitor
    st: np.ndarray
    out: np.ndarray
    finite: bool
    sampler: Any = None  # a digital run's packed sampler (also the last entry of ``p``)


def attach_sampler(run: _Run, implementation: Implementation, problem: Problem, controller: Controller, grid, t0,
                   t1):  # fmt: skip
    """Make ``run`` a digital one: its packed sampler (also the last entry of ``run.p``)."""
    sampler = pack_sampler(implementation, problem, controller, grid, t0, t1)
    run.p = (*run.p, sampler)
    run.sampler = sampler
    # The extrema are those of the held input from the first sample on, not of u(t0) unsampled.
    run.mon.envelope[0] = 0.0
    run.mon.peak[:] = 0.0
    return sampler


def start_run(
    problem: Problem, controller: Controller, kernels, grid: np.ndarray, t0: float, t1: float, p: tuple | None = None
) -> _Run:
    """Pack (unless ``p`` is given), set the initial state (filters included) and the solver's watch of one run."""
    n = problem.n
    names = signal_names(controller)
    p = pack(problem, controller) if p is None else p
    y = initial_state(problem, controller)
    counters = np.zeros(1 + len(controller.counter_names))
    start_filters(t0, y, problem, controller, kernels.rhs, p)
    fy = np.empty_like(y)
    sig = np.zeros((len(names), n))
    kernels.rhs(t0, y, p, fy, sig, counters)
    tracked = [k for k in (*EXTREMA_SIGNALS, *controller.extrema_signals) if k in names]
    track = np.array([names.index(k) for k in tracked], dtype=np.int64)
    peak = np.abs(sig[track])
    envelope = np.zeros((grid.size + 1, track.size, n))
    envelope[0] = peak
    sing_name = controller.singular_signal
    sing_row = names.index(sing_name) if sing_name in names else -1
    diag = np.zeros((DIAG_ROWS, n))
    diag[D_MIN] = np.abs(sig[sing_row]) if sing_row >= 0 else np.inf
    diag[D_MIN_T] = t0
    diag[D_LAST] = sig[sing_row] if sing_row >= 0 else 1.0
    size = np.maximum(np.abs(y[:n]), np.abs(y[n : 2 * n]))
    diag[CP_OLD] = size
    diag[CP_NEW] = size
    diag[[CP_OLD_T, CP_NEW_T, T_LAST]] = t0
    info = np.zeros(INFO_SIZE)
    info[I_CP_SPACING] = (t1 - t0) / 1000.0
    info[I_AGENT] = -1
    integrand_rows = np.array([names.index("dx"), names.index("u")], dtype=np.int64)
    previous = np.ascontiguousarray(sig[integrand_rows])
    integrals = np.zeros((INTEGRAL_ROWS, n))
    mon = Monitor(sig, track, envelope, peak, np.full_like(peak, t0), np.int64(sing_row), diag, info,
                  integrand_rows, integrals, previous)  # fmt: skip
    st = np.array([t0, 0.0, 0.0, 0.0, 0.0, 0.0, 1e-4])
    out = np.full((grid.size, y.size), np.nan)
    if grid[0] == t0:
        out[0] = y
        st[ST_GRID] = 1
    finite = bool(np.all(np.isfinite(y)) and np.all(np.isfinite(fy)))
    if not finite:
        bad = ~(np.isfinite(y[:n]) & np.isfinite(y[n : 2 * n]) & np.isfinite(fy[:n]) & np.isfinite(fy[n : 2 * n]))
        info[I_AGENT] = int(np.argmax(bad)) if bad.any() else -1
    return _Run(p, y, fy, counters, mon, st, out, finite)


@dataclass
class _Done:
    t: np.ndarray
    states: np.ndarray
    signals: dict
    extrema: Extrema
    status: str
    message: str
    stats: dict


def finish_run(kernels, controller: Controller, problem: Problem, grid, run: _Run, solver: SolverOptions) -> _Done:
    """Signals on the saved grid, the extrema over every accepted step, the named status."""
    n = problem.n
    t_out, states, signals = derived_signals(kernels, controller, n, grid, run.out, run.st, run.p, run.sampler)
    sig, track, envelope, peak, peak_t, sing_row, diag, info, _, integrals, _ = run.mon
    names = signal_names(controller)
    n_saved = t_out.size
    env, tail, peaks, times = {}, {}, {}, {}
    for r, row in enumerate(track):
        name = names[row]
        sampled = np.abs(signals[name])
        env[name] = np.fmax(envelope[:n_saved, r], sampled)
        tail[name] = envelope[n_saved:, r].max(axis=0) if n_saved < envelope.shape[0] else np.zeros(n)
        peaks[name] = peak[r].copy()
        times[name] = peak_t[r].copy()
        if n_saved:
            # A grid value is a point of the solution too (the interpolant between two steps).
            k = np.argmax(np.where(np.isnan(sampled), -np.inf, sampled), axis=0)
            higher = sampled[k, np.arange(n)] > peaks[name]
            peaks[name] = np.where(higher, sampled[k, np.arange(n)], peaks[name])
            times[name] = np.where(higher, t_out[k], times[name])
    has_denominator = int(sing_row) >= 0
    extrema = Extrema(
        env,
        tail,
        peaks,
        times,
        diag[D_MIN].copy() if has_denominator else None,
        diag[D_MIN_T].copy() if has_denominator else None,
        dict(zip(("iae", "ise", "itae", "control_energy"), integrals.copy(), strict=True)),
    )
    counter_names = ("nfev", *controller.counter_names)
    stats: dict[str, object] = {
        "steps": int(run.st[ST_STEPS]),
        "rejected_steps": int(run.st[ST_REJECTED]),
        "t_final": float(run.st[ST_T]),
        **{name: int(run.counters[k]) for k, name in enumerate(counter_names)},
    }
    status, message, agent = status_message(run.st, info, run.y, run.fy, n, solver, controller)
    stats["failing_agent"] = agent
    if has_denominator:
        i = int(np.argmin(diag[D_MIN]))
        name = controller.singular_signal  # Scheme 1's: min_alpha_dot_denominator and so on
        stats[f"min_{name}"] = float(diag[D_MIN, i])
        stats[f"min_{name}_agent"] = i + 1
        stats[f"t_min_{name}"] = float(diag[D_MIN_T, i])
        stats["near_singular"] = bool(diag[D_MIN, i] < NEAR_SINGULAR_DENOMINATOR) and status != "singular"
        if stats["near_singular"]:
            message += "; warning: " + controller.near_singular_message(
                i, float(diag[D_MIN, i]), float(diag[D_MIN_T, i])
            )
    message += controller.counters_message(stats)
    return _Done(t_out, states, signals, extrema, status, message, stats)


def derived_signals(kernels, controller: Controller, n: int, grid, out, st, p, sampler=None) -> tuple:
    """(times, states, signals) of one solve: the saved states up to where it stopped, and every
    named signal computed from them by the same compiled function as the right-hand side (in a
    sampled run, from the values held at each output time, plus ``x_measured`` and ``v_measured``);
    ``sampler``: a digital run's packed sampler, None for the continuous loop."""
    n_saved = int(st[ST_GRID])
    t_out, states = grid[:n_saved], out[:n_saved]
    names = signal_names(controller)
    signals_arr = np.zeros((n_saved, len(names), n))
    counters = np.zeros(1 + len(controller.counter_names))
    if sampler is not None:
        # The held values are recorded up to the last sample taken; the grid ends no later.
        n_saved = min(n_saved, int(sampler.progress[1]))
        t_out, states, signals_arr = t_out[:n_saved], states[:n_saved], signals_arr[:n_saved]
        kernels.derive_held(t_out, states, p, signals_arr, np.zeros_like(states), counters)
    else:
        kernels.derive(t_out, states, p, signals_arr, np.zeros_like(states), counters)
    signals = {name: np.ascontiguousarray(signals_arr[:, k, :]) for k, name in enumerate(names)}
    if sampler is not None:
        signals["x_measured"] = sampler.rec_xm[:n_saved].copy()
        signals["v_measured"] = sampler.rec_vm[:n_saved].copy()
    return t_out, states, signals


def sampled_record(sampler, problem: Problem, done) -> SampledData:
    """The ``SampledData`` of a finished sampled run."""
    taken = int(sampler.progress[0])
    indptr, indices, _ = problem.graph.csr
    receivers = np.repeat(np.arange(problem.n), np.diff(indptr))
    n_saved = done.t.size
    received = {
        "x": sampler.rec_x_nb[:n_saved].copy(),
        "v": sampler.rec_v_nb[:n_saved].copy(),
        "x_d": sampler.rec_lead[:n_saved, 0, :].copy(),
    }
    return SampledData(
        float(sampler.period),
        sampler.t0 + sampler.period * np.arange(taken),
        sampler.sent[:taken].astype(bool),
        sampler.transmissions.copy(),
        np.stack([receivers, indices]).T.astype(np.int64),
        received,
        sampler.due.copy(),
        sampler.arrived.copy(),
    )


def run_attrs(
    problem: Problem,
    controller: Controller,
    t0: float,
    t1: float,
    solver: SolverOptions,
    implementation: Implementation | None = None,
    metadata: dict | None = None,
) -> dict:
    """``result.attrs`` of every entry point: problem and controller, horizon, solver options,
    the implementation's settings (none for the ideal loop) and the caller's metadata."""
    return {
        "problem": problem.name,
        **controller.describe(),
        "t0": t0,
        "t1": t1,
        **{f"solver_{k}": v for k, v in asdict(solver).items()},
        **(implementation.describe() if implementation is not None else {}),
        **(metadata or {}),
    }


def status_message(
    st, info, y, fy, n: int, solver: SolverOptions, controller: Controller
) -> tuple[str, str, int | None]:
    """(status, message, failing follower numbered from 1 or None) of a finished solve."""
    code = int(st[ST_STATUS])
    t = st[ST_T]
    agent = int(info[I_AGENT])
    x, v = y[:n], y[n : 2 * n]
    if code == Status.SUCCESS:
        return Status.SUCCESS.label, "reached the end of the horizon", None
    if code == Status.NON_FINITE:
        who = f" (follower {agent + 1})" if agent >= 0 else ""
        failing = agent + 1 if agent >= 0 else None
        return Status.NON_FINITE.label, f"the initial state or its derivative is not finite{who}", failing
    if code == Status.MAX_STEPS:
        message = (
            f"the number of steps reached max_steps = {solver.max_steps:,} at t = {t:.6g} s: inconclusive "
            "(the run may finish with a larger SolverOptions.max_steps)"
        )
        return Status.MAX_STEPS.label, message, None
    if code == Status.ESCAPED:
        i = agent
        message = (
            f"follower {i + 1} escaped in finite time at t = {t:.6g} s (x_{i + 1} = {x[i]:.3g}, v_{i + 1} = "
            f"{v[i]:.3g} and growing {info[I_EVIDENCE]:.3g} times faster than its average exponential rate)"
        )
        return Status.ESCAPED.label, message, i + 1
    if code == Status.SINGULAR:
        i = agent
        return Status.SINGULAR.label, controller.singular_message(i, float(t), float(info[I_EVIDENCE])), i + 1
    if code == Status.DIVERGED:
        k = int(np.argmax(np.where(np.isfinite(y), np.abs(y), np.inf)))
        label = None
        if k >= 2 * n:
            label = controller.state_label(k - 2 * n, n)
        if k < 2 * n:
            i, what = k % n, f"x_{k % n + 1}" if k < n else f"v_{k % n + 1}"
        elif label is not None:
            i, what = label[0], f"its controller state {label[1]}"
        else:
            i, what = -1, f"controller state {k - 2 * n}"
        who = f"follower {i + 1}" if i >= 0 else "the closed loop"
        where = f" (x = {x[i]:.3g}, v = {v[i]:.3g})" if i >= 0 else ""
        message = (
            f"{who} diverged: {what} = {y[k]:.3g} exceeded max_abs_state = {solver.max_abs_state:.3g} at "
            f"t = {t:.6g} s{where}, growing no faster than exponentially"
        )
        return Status.DIVERGED.label, message, (i + 1 if i >= 0 else None)
    # STEP_TOO_SMALL: neither an escape nor a singular alpha-dot. Name the fastest follower.
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = solver.atol + solver.rtol * np.abs(y)
        rate = np.abs(fy) / scale
    per_agent = np.fmax(rate[:n], rate[n : 2 * n])
    i = int(np.argmax(np.where(np.isfinite(per_agent), per_agent, np.inf)))
    message = (
        f"the step size collapsed (below 10 floating-point spacings of t, or of t1/1000 near t = 0) at "
        f"t = {t:.6g} s with every state "
        f"bounded and no singular alpha-dot: stiff dynamics, a discontinuity or a non-finite right-hand side; "
        f"fastest follower {i + 1} (x' = {fy[i]:.3g}, v' = {fy[n + i]:.3g})"
    )
    if solver.rtol < 100 * np.finfo(float).eps:
        message += f"; rtol = {solver.rtol:g} is below 100 x machine epsilon, which no float64 step can meet"
    return Status.STEP_TOO_SMALL.label, message, i + 1


def _progress_bar(total: float, problem: Problem, controller: Controller):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=f"{problem.name}/{controller.name}", unit="s", leave=False)
