"""Test helpers: the compiled right-hand side of a (problem, controller) pair."""

import numpy as np

from mascot.simulation._engine import kernels_for, pack, signal_names


def evaluate(problem, controller, t, y):
    """(dy, signals dict) of the compiled closed loop at one (t, y)."""
    rhs = kernels_for(problem, controller).rhs
    p = pack(problem, controller)
    names = signal_names(controller)
    dy = np.empty_like(y)
    sig = np.zeros((len(names), problem.n))
    rhs(float(t), np.ascontiguousarray(y, dtype=float), p, dy, sig, np.zeros(1 + len(controller.counter_names)))
    return dy, {name: sig[k].copy() for k, name in enumerate(names)}
