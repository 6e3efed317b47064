"""Packing of a (problem, controller) pair for the compiled kernel, and its initial state."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..control.scheme1 import Scheme1
from ..problem.problem import Problem
from ._kernels import GAIN_ROWS, MODE_EXACT, MODE_FILTERED, N_SIGNALS, SIGNALS, WORK_ROWS


def pack(problem: Problem, controller: Scheme1) -> tuple:
    """The tuple of arrays and scalars that ``closed_loop`` unpacks."""
    n = problem.n
    basis = controller.basis
    gains = controller.gains(n)
    gain_matrix = np.ascontiguousarray(np.stack([gains[name] for name in GAIN_ROWS]))
    breaks, slopes, offsets = problem.actuator.pieces()
    indptr, indices, weights = problem.graph.csr
    mode = MODE_EXACT if controller.alpha_dot == "exact" else MODE_FILTERED
    return (
        np.int64(n),
        np.int64(basis.n_rules),
        indptr,
        indices,
        weights,
        np.ascontiguousarray(problem.graph.pinning, dtype=np.float64),
        np.ascontiguousarray(problem.agents.a1, dtype=np.float64),
        np.ascontiguousarray(problem.agents.a2, dtype=np.float64),
        gain_matrix,
        np.ascontiguousarray(basis.centres, dtype=np.float64),
        np.ascontiguousarray(1.0 / basis.widths**2, dtype=np.float64),
        problem.leader.packed(),
        np.ascontiguousarray(np.tile(breaks, (n, 1)), dtype=np.float64).reshape(n, breaks.size),
        np.ascontiguousarray(np.tile(slopes, (n, 1)), dtype=np.float64),
        np.ascontiguousarray(np.tile(offsets, (n, 1)), dtype=np.float64),
        float(controller.theta),
        float(controller.tau),
        np.int64(mode),
        np.int64(controller.nussbaum.code),
        np.zeros((WORK_ROWS, max(n, basis.n_rules))),
    )


def initial_state(problem: Problem, controller: Scheme1) -> np.ndarray:
    """y(0) = [x, v, kappa1, kappa2, W1, W2 (, alpha_f)]; alpha_f is set by ``start_filter``."""
    k1, k2, w1, w2 = controller.initial_adaptive_state(problem.n)
    parts = [problem.agents.x0, problem.agents.v0, k1, k2, w1.ravel(), w2.ravel()]
    if controller.alpha_dot == "filtered":
        parts.append(np.zeros(problem.n))
    return np.ascontiguousarray(np.concatenate(parts), dtype=np.float64)


def start_filter(t0: float, y0: np.ndarray, n: int, rhs: Callable, p: tuple) -> None:
    """Set alpha_f(t0) = alpha(t0) in place, so that the filtered alpha' starts without a jump."""
    sig = np.zeros((N_SIGNALS, n))
    # alpha does not depend on alpha_f, so one evaluation gives it.
    rhs(t0, y0, p, np.empty_like(y0), sig, np.zeros(3))
    y0[-n:] = sig[SIGNALS.index("alpha")]


def state_size(n: int, m: int, filtered: bool) -> int:
    """Length of the state vector."""
    return 4 * n + 2 * n * (m + 1) + (n if filtered else 0)
