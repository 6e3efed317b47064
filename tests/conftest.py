"""Shared fixtures: the paper's cases are simulated once per session."""

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import mascot


def pytest_configure(config):
    """Before the xdist workers start: fill the compile cache with the shared module's loops.

    Only in the process that starts workers, only for a run of the whole suite (no paths given),
    and not with ``MASCOT_TEST_NO_WARM=1``. Two processes compile half the loops each
    (``tests/_warm.py``); with the cache filled this costs the few seconds of loading it.
    """
    workers = getattr(config.option, "numprocesses", None)
    paths = [Path(config.invocation_params.dir, arg).resolve() for arg in config.args]
    if hasattr(config, "workerinput") or not workers or paths != [Path(__file__).resolve().parent]:
        return
    if os.environ.get("MASCOT_TEST_NO_WARM"):
        return
    start = time.perf_counter()
    script = Path(__file__).with_name("_warm.py")
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    parts = [subprocess.Popen([sys.executable, str(script), part], **quiet) for part in ("a", "b")]
    failed = [part.args[-1] for part in parts if part.wait() != 0]
    # A failure here is left to the tests, which report it where it belongs.
    note = f" (part {', '.join(failed)} failed: the tests will say why)" if failed else ""
    sys.stderr.write(f"compile cache warmed in {time.perf_counter() - start:.0f} s{note}\n")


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
