"""Test helpers: the compiled right-hand side of a (problem, controller) pair."""

import numpy as np

from mascot.simulation._engine import pack, plant_kernels
from mascot.simulation._kernels import N_SIGNALS, SIGNALS


def evaluate(problem, controller, t, y):
    """(dy, signals dict) of the compiled kernel at one (t, y)."""
    rhs, _ = plant_kernels(problem.agents)
    p = pack(problem, controller)
    dy = np.empty_like(y)
    sig = np.zeros((N_SIGNALS, problem.n))
    rhs(float(t), np.ascontiguousarray(y, dtype=float), p, dy, sig, np.zeros(3))
    return dy, {name: sig[k].copy() for k, name in enumerate(SIGNALS)}
