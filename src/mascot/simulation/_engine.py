"""Packing of a (problem, controller) pair for the compiled right-hand side, and its layout.

State vector: [x (n), v (n), controller states]. Signal rows: the plant's ``PLANT_SIGNALS``,
then the controller's ``signal_names``. Counters: ``nfev``, then the controller's
``counter_names``.
"""

from __future__ import annotations

import numba
import numpy as np

from ..control.base import Controller
from ..interface import PLANT_SIGNALS, Plant
from ..problem.faults import NonlinearActuator, nonlinear_classes, pieces_per_agent, schedule_for
from ..problem.problem import Problem
from ._plant import WORK_ROWS, plant_kernels


def pack_plant(problem: Problem) -> Plant:
    """The ``Plant`` record of ``problem`` (each follower's actuator pieces at t = 0)."""
    # A time-varying actuator's schedule rewrites the pieces at every time.
    breaks, slopes, offsets = pieces_per_agent(problem.actuators, 0.0)
    indptr, indices, weights = problem.graph.csr
    classes = nonlinear_classes(problem.actuators)
    codes = np.array([classes.index(type(a)) if type(a) in classes else -1 for a in problem.actuators])
    params = [a.parameters() if isinstance(a, NonlinearActuator) else np.zeros(0) for a in problem.actuators]
    width = max((p.size for p in params), default=0)
    act_params = np.zeros((problem.n, max(width, 1)))
    for i, p in enumerate(params):
        act_params[i, : p.size] = p
    return Plant(
        np.int64(problem.n),
        indptr,
        indices,
        weights,
        np.ascontiguousarray(problem.graph.pinning, dtype=np.float64),
        np.ascontiguousarray(problem.agents.a1, dtype=np.float64),
        np.ascontiguousarray(problem.agents.a2, dtype=np.float64),
        np.ascontiguousarray(breaks, dtype=np.float64),
        np.ascontiguousarray(slopes, dtype=np.float64),
        np.ascontiguousarray(offsets, dtype=np.float64),
        problem.leader.packed(),
        codes.astype(np.int64),
        act_params,
        np.arange(problem.n, dtype=np.int64),
    )


def schedule(problem: Problem):
    """The fault schedule of ``problem``'s actuators (None when every one is constant)."""
    return schedule_for(problem.actuators)


def kernels_for(problem: Problem, controller: Controller, *, kernel=None, n_q: int | None = None, nussbaums=None):
    """The compiled functions of a (problem, controller) pair (``_plant.plant_kernels``).

    ``kernel`` defaults to the controller's serial kernel, ``n_q`` to the length of its packed
    parameters, ``nussbaums`` to the Nussbaum classes it holds (a batch passes those of every run).
    The argument types of a call of the pair's right-hand side go along (computed only when the
    module is first made), so that the lean build is tried for them (``plant_kernels``).
    """

    def rhs_types() -> tuple:
        y = initial_state(problem, controller)
        sig = np.zeros((len(signal_names(controller)), problem.n))
        call = (0.0, y, pack(problem, controller), np.empty_like(y), sig, np.zeros(1 + len(controller.counter_names)))
        return tuple(numba.typeof(value) for value in call)

    return plant_kernels(
        problem.agents,
        type(controller).kernel if kernel is None else kernel,
        schedule_for(problem.actuators),
        len(controller.pack(problem)) if n_q is None else n_q,
        controller.nussbaum_functions() if nussbaums is None else nussbaums,
        nonlinear_classes(problem.actuators),
        rhs_types,
    )


def pack(problem: Problem, controller: Controller) -> tuple:
    """(plant, controller parameters, workspace): what the compiled ``rhs`` reads."""
    width = max(problem.n, problem.graph.csr[1].size, 1)
    return (pack_plant(problem), controller.pack(problem), np.zeros((WORK_ROWS, width)))


def initial_state(problem: Problem, controller: Controller) -> np.ndarray:
    """y(t0) = [x0, v0, controller states]; filters are set afterwards by ``start_filters``."""
    yc = np.asarray(controller.initial_state(problem.n), dtype=np.float64)
    size = controller.state_size(problem.n)
    if yc.shape != (size,):
        raise ValueError(f"controller: initial_state returned shape {yc.shape}, state_size says ({size},)")
    return np.ascontiguousarray(np.concatenate([problem.agents.x0, problem.agents.v0, yc]))


def signal_names(controller: Controller) -> tuple[str, ...]:
    """Every signal row, plant first."""
    return PLANT_SIGNALS + tuple(controller.signal_names)


def start_filters(t0: float, y0: np.ndarray, problem: Problem, controller: Controller, rhs, p: tuple) -> None:
    """Copy the signals named by ``controller.initial_copies`` into their states (in place)."""
    n = problem.n
    copies = controller.initial_copies(n)
    if not copies:
        return
    names = signal_names(controller)
    sig = np.zeros((len(names), n))
    rhs(t0, y0, p, np.empty_like(y0), sig, np.zeros(1 + len(controller.counter_names)))
    for offset, name in copies.items():
        y0[2 * n + offset : 2 * n + offset + n] = sig[names.index(name)]
