"""``simulate``: the one entry point that integrates a closed loop."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numba
import numpy as np

from .._validation import choice, finite_scalar
from ..control.base import Controller
from ..problem.problem import Problem
from . import _solver
from ._engine import initial_state, pack, signal_names, start_filters
from ._plant import plant_kernels
from .result import SimulationError, SimulationResult

__all__ = ["SolverOptions", "simulate"]

_STATUS_NAMES = {
    _solver.SUCCESS: "success",
    _solver.DIVERGED: "diverged",
    _solver.STEP_TOO_SMALL: "step_too_small",
    _solver.MAX_STEPS: "max_steps",
}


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
        Stop with status ``diverged`` when any state exceeds this in absolute value.
    parallel_agents : int
        A single run of at least this many agents shares the agents among numba's threads,
        when the controller has a ``parallel_kernel`` (0: never). The states are the same
        either way; ``simulate_batch`` always runs each run on one thread.
    """

    method: str = "RK45"
    rtol: float = 1e-6
    atol: float = 1e-9
    max_steps: int = 5_000_000
    max_abs_state: float = 1e10
    parallel_agents: int = 128

    def __post_init__(self) -> None:
        choice("method", self.method, ("RK45", "DOP853"))
        finite_scalar("rtol", self.rtol, positive_only=True)
        finite_scalar("atol", self.atol, positive_only=True)
        finite_scalar("max_abs_state", self.max_abs_state, positive_only=True)
        if int(self.max_steps) != self.max_steps or self.max_steps < 0:
            raise ValueError(f"max_steps: expected an integer >= 0, got {self.max_steps!r}")
        if int(self.parallel_agents) != self.parallel_agents or self.parallel_agents < 0:
            raise ValueError(f"parallel_agents: expected an integer >= 0, got {self.parallel_agents!r}")


def _grid(t0: float, t1: float, saveat) -> np.ndarray:
    if saveat is None:
        saveat = 0.01
    if np.ndim(saveat) == 0:
        dt = finite_scalar("saveat", saveat, positive_only=True)
        count = int(np.floor((t1 - t0) / dt + 1e-9)) + 1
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
) -> SimulationResult:
    """Integrate the closed loop of ``problem`` under ``controller`` from t0 to t1.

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
    throw : bool
        Raise ``SimulationError`` (carrying the partial result) when the solve fails, instead of
        returning a result whose ``status`` says so.
    metadata : dict, optional
        Extra entries for ``result.attrs`` (for example the scenario the run came from).

    Returns
    -------
    SimulationResult
        Signals on the output grid up to where the solve stopped, statistics and status.
    """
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
    grid = _grid(t0, t1, saveat)

    start = time.perf_counter()
    p = pack(problem, controller)
    y = initial_state(problem, controller)
    kernel = _kernel_for(controller, problem.n, solver)
    kernels = plant_kernels(problem.agents, kernel, problem.actuator.schedule(), len(p[1]))
    rhs = kernels.rhs
    tab = _solver.tableau(solver.method)
    counter_names = ("nfev", *controller.counter_names)
    counters = np.zeros(len(counter_names))
    fy = np.empty_like(y)
    try:
        rhs(t0, y, p, fy, np.empty((0, 0)), counters)
    except numba.core.errors.NumbaError as exc:
        # numba's report is long; its first line that is not pipeline context says what is wrong.
        lines = [line for line in str(exc).splitlines() if line.strip()]
        reason = next((line for line in lines if not line.startswith(("Failed in", "During", "File", " "))), lines[0])
        raise TypeError(
            f"agents: the plant functions or the controller kernel could not be compiled by numba: {reason}"
        ) from exc
    start_filters(t0, y, problem, controller, rhs, p)
    rhs(t0, y, p, fy, np.empty((0, 0)), counters)
    h0 = kernels.initial_step(t0, y, fy, p, solver.rtol, solver.atol, tab[-1], t1 - t0, counters)
    out = np.full((grid.size, y.size), np.nan)
    st = np.array([t0, h0, 0.0, 0.0, 0.0, 0.0])
    if grid[0] == t0:
        out[0] = y
        st[_solver.ST_GRID] = 1
    args = (grid, out, p, tab, solver.rtol, solver.atol, int(solver.max_steps), solver.max_abs_state, counters)
    # A zero-length call compiles the solver for this plant, so the compile time is reported apart.
    kernels.advance(y, fy, st, t0, t0, *args)
    st[_solver.ST_STATUS] = _solver.RUNNING
    compile_time = time.perf_counter() - start

    start = time.perf_counter()
    pauses = np.linspace(t0, t1, 51)[1:] if progress else np.array([t1])
    bar = _progress_bar(t1 - t0, problem, controller) if progress else None
    for t_pause in pauses:
        kernels.advance(y, fy, st, t1, t_pause, *args)
        if bar is not None:
            bar.update(min(st[_solver.ST_T], t1) - t0 - bar.n)
        if st[_solver.ST_STATUS] != _solver.RUNNING:
            break
    if bar is not None:
        bar.close()
    solve_time = time.perf_counter() - start

    t_out, states, signals = derived_signals(kernels, controller, problem.n, grid, out, st, p)

    stats = {
        "steps": int(st[_solver.ST_STEPS]),
        "rejected_steps": int(st[_solver.ST_REJECTED]),
        "t_final": float(st[_solver.ST_T]),
        **{name: int(counters[k]) for k, name in enumerate(counter_names)},
        "compile_time_s": compile_time,
        "cached_on_disk": kernels.cached_on_disk,
        "solve_time_s": solve_time,
    }
    status, message = status_message(st)
    if stats.get("alpha_dot_ambiguous") or stats.get("alpha_dot_failures"):
        message += (
            f"; exact alpha-dot: {stats['alpha_dot_ambiguous']} evaluations without a guaranteed unique root, "
            f"{stats['alpha_dot_failures']} without any root"
        )
    attrs = {
        "problem": problem.name,
        **controller.describe(),
        "t0": t0,
        "t1": t1,
        **{f"solver_{k}": v for k, v in asdict(solver).items()},
        **(metadata or {}),
    }
    result = SimulationResult(t_out, signals, states, status, message, stats, attrs)
    if throw and not result.success:
        raise SimulationError(message, result)
    return result


def _kernel_for(controller: Controller, n: int, solver: SolverOptions):
    """The controller's parallel kernel for a large network on several threads, else its kernel."""
    parallel = getattr(type(controller), "parallel_kernel", None)
    if parallel is not None and 0 < solver.parallel_agents <= n and numba.get_num_threads() > 1:
        return parallel
    return type(controller).kernel


def derived_signals(kernels, controller: Controller, n: int, grid, out, st, p) -> tuple:
    """(times, states, signals) of one solve: the saved states up to where it stopped, and every
    named signal computed from them by the same compiled function as the right-hand side."""
    n_saved = int(st[_solver.ST_GRID])
    t_out, states = grid[:n_saved], out[:n_saved]
    names = signal_names(controller)
    signals_arr = np.zeros((n_saved, len(names), n))
    counters = np.zeros(1 + len(controller.counter_names))
    kernels.derive(t_out, states, p, signals_arr, np.zeros_like(states), counters)
    return t_out, states, {name: np.ascontiguousarray(signals_arr[:, k, :]) for k, name in enumerate(names)}


def status_message(st) -> tuple[str, str]:
    """(status, message) of a solver state array."""
    code = int(st[_solver.ST_STATUS])
    message = _solver.STATUS_MESSAGES[code]
    if code != _solver.SUCCESS:
        message = f"{message} at t = {st[_solver.ST_T]:.6g} s"
    return _STATUS_NAMES[code], message


def _progress_bar(total: float, problem: Problem, controller: Controller):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=f"{problem.name}/{controller.name}", unit="s", leave=False)
