"""Large networks: the parallel Scheme 1 kernel, and the fast paths of the kernel's arithmetic."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mascot
from mascot._compiled import fast_tanh
from mascot.cases.paper import case1_delta1, case1_delta2, case1_f, case1_g
from mascot.simulation._engine import initial_state, kernels_for, pack


def tree_problem(n: int, seed: int = 0) -> mascot.Problem:
    rng = np.random.default_rng(seed)
    agents = mascot.Agents(
        x0=rng.uniform(0.0, 0.4, n), v0=0.0, a1=1.5, a2=2.0,
        f=case1_f, g=case1_g, delta1=case1_delta1, delta2=case1_delta2,
    )  # fmt: skip
    return replace(mascot.case1(), agents=agents, graph=mascot.Graph.random_digraph(n, seed=seed), name=f"net{n}")


@pytest.mark.slow
def test_parallel_kernel_gives_the_states_of_the_serial_one():
    problem, controller = tree_problem(160), mascot.paper_controller()
    parallel = mascot.simulate(problem, controller, t1=0.03)
    serial = mascot.simulate(problem, controller, t1=0.03, solver=mascot.SolverOptions(parallel_agents=0))
    assert parallel.success and parallel.stats["steps"] == serial.stats["steps"]
    np.testing.assert_array_equal(parallel.states, serial.states)
    np.testing.assert_array_equal(parallel.u, serial.u)


@settings(max_examples=200, deadline=None)
@given(st.floats(-50.0, 50.0, allow_nan=False))
def test_fast_tanh_matches_libm(x):
    assert abs(fast_tanh(x) - math.tanh(x)) <= 4e-16 * max(1.0, abs(math.tanh(x)))
    assert fast_tanh(-x) == -fast_tanh(x)


def test_geometric_softmax_matches_the_plain_one():
    """Evenly spaced centres take two exp calls per agent; the plain softmax gives the same rhs."""
    problem, controller = mascot.case1(), mascot.paper_controller()
    kernels = kernels_for(problem, controller)
    plant, q, work = pack(problem, controller)
    assert np.all(q[-2] > 0)  # the paper's basis: equal widths, centres 1 apart
    rng = np.random.default_rng(3)
    for _ in range(20):
        y = initial_state(problem, controller) + rng.normal(0.0, 0.5, size=initial_state(problem, controller).size)
        fast, plain = np.empty_like(y), np.empty_like(y)
        kernels.rhs(0.7, y, (plant, q, work), fast, np.empty((0, 0)), np.zeros(3))
        q_plain = (*q[:-2], np.zeros_like(q[-2]), q[-1])
        kernels.rhs(0.7, y, (plant, q_plain, work), plain, np.empty((0, 0)), np.zeros(3))
        np.testing.assert_allclose(fast, plain, rtol=1e-11, atol=1e-12)


def test_uneven_bases_take_the_plain_softmax():
    problem = mascot.case1()
    uneven = replace(mascot.paper_controller(), basis=mascot.GaussianFuzzyBasis([2.0, 0.5, -0.1], widths=1.0))
    assert np.all(uneven.pack(problem)[-2] == 0)
    widths = replace(mascot.paper_controller(), basis=mascot.GaussianFuzzyBasis([1.0, 0.0, -1.0], [1.0, 2.0, 1.0]))
    assert np.all(widths.pack(problem)[-2] == 0)
