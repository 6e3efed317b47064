"""Shared fixtures: the paper's cases are simulated once per session."""

import numpy as np
import pytest

import mascot


@pytest.fixture(scope="session")
def case1_exact():
    return mascot.simulate(mascot.case1(), mascot.paper_controller("exact"), t1=30.0)


@pytest.fixture(scope="session")
def case2_exact():
    return mascot.simulate(mascot.case2(), mascot.paper_controller("exact"), t1=30.0)


@pytest.fixture(scope="session")
def case1_fine():
    """Case 1 over its transient (3 s) at tight tolerance on a 50 us grid (for derivative checks).

    alpha moves by up to 15 per millisecond in the dead-zone transient, so the grid must be fine.
    """
    solver = mascot.SolverOptions(rtol=1e-10, atol=1e-12)
    return mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=3.0, saveat=5e-5, solver=solver)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
