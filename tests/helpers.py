"""Test helpers: the compiled right-hand side of a (problem, controller) pair."""

import numpy as np

from mascot.simulation._engine import pack
from mascot.simulation._kernels import N_SIGNALS, SIGNALS
from mascot.simulation._plant import plant_kernels


def evaluate(problem, controller, t, y):
    """(dy, signals dict) of the compiled kernel at one (t, y)."""
    rhs = plant_kernels(problem.agents).rhs
    p = pack(problem, controller)
    dy = np.empty_like(y)
    sig = np.zeros((N_SIGNALS, problem.n))
    rhs(float(t), np.ascontiguousarray(y, dtype=float), p, dy, sig, np.zeros(3))
    return dy, {name: sig[k].copy() for k, name in enumerate(SIGNALS)}
