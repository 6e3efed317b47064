"""The compiled loops of a controller that numba used to refuse to cache are cached on disk: a
kernel that calls a shipped kernel (handing it ``env``), and Scheme 1's parallel kernel. Each is
compiled in one process with empty caches and loaded in a second one."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

WRAPPED = """
from dataclasses import dataclass

from numba import njit

import mascot
from mascot.control.scheme1 import scheme1_kernel


@njit(cache=True)
def scaled_kernel(t, yc, plant, env, q, dyc, u_out, sig, counters):
    scheme1_kernel(t, yc, plant, env, q, dyc, u_out, sig, counters)
    for i in env.agents:
        u_out[i] = 0.9 * u_out[i]


@dataclass(frozen=True)
class Scaled(mascot.Scheme1):
    pass


Scaled.kernel = scaled_kernel
Scaled.parallel_kernel = None
"""

RUN = """
import json, sys, warnings
warnings.simplefilter("always")
sys.path.insert(0, {folder!r})
sys.path.insert(0, {tests!r})
import mascot
{setup}
result = mascot.simulate(problem, controller, t1={t1})
print(json.dumps({{"status": result.status, "compile": result.stats["compile_time_s"],
                   "cached": result.stats["cached_on_disk"], "u": float(result.u[-1, 0])}}))
"""


def _twice(tmp_path: Path, setup: str, t1: float) -> tuple[dict, dict, str]:
    (tmp_path / "scaled.py").write_text(WRAPPED)
    script = tmp_path / "run.py"
    tests = str(Path(__file__).resolve().parent)
    script.write_text(RUN.format(folder=str(tmp_path), tests=tests, setup=textwrap.dedent(setup), t1=t1))
    env = {**os.environ, "MASCOT_CACHE_DIR": str(tmp_path / "mascot"), "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    runs = [subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env) for _ in range(2)]
    for run in runs:
        assert run.returncode == 0, run.stderr[-2000:]
    first, second = (json.loads(run.stdout.strip().splitlines()[-1]) for run in runs)
    return first, second, runs[0].stderr


@pytest.mark.slow
def test_a_kernel_that_calls_a_shipped_kernel_is_cached_on_disk(tmp_path):
    setup = "from scaled import Scaled\nproblem, controller = mascot.case1(), Scaled()"
    first, second, warnings = _twice(tmp_path, setup, 0.5)
    assert "Cannot cache" not in warnings
    assert first["status"] == second["status"] == "success" and first["u"] == second["u"]
    assert first["cached"] and second["cached"]
    assert second["compile"] < 0.25 * first["compile"], (first, second)


@pytest.mark.slow
def test_the_parallel_scheme1_kernel_is_cached_on_disk(tmp_path):
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("the parallel kernel is chosen on two threads or more")
    setup = "from test_large_networks import tree_problem\nproblem, controller = tree_problem(160), mascot.Scheme1()"
    first, second, warnings = _twice(tmp_path, setup, 0.01)
    assert "Cannot cache" not in warnings
    assert first["status"] == second["status"] == "success" and first["u"] == second["u"]
    assert second["compile"] < 0.25 * first["compile"], (first, second)


HELPER = """
from numba import njit


@njit(cache=True)
def gain():
    return {gain}
"""

CALLER = """
from dataclasses import dataclass

from numba import njit

import mascot
from mascot.control.scheme1 import scheme1_kernel
from helper import gain


@njit(cache=True)
def scaled_kernel(t, yc, plant, env, q, dyc, u_out, sig, counters):
    scheme1_kernel(t, yc, plant, env, q, dyc, u_out, sig, counters)
    for i in env.agents:
        u_out[i] = gain() * u_out[i]


@dataclass(frozen=True)
class Scaled(mascot.Scheme1):
    pass


Scaled.kernel = scaled_kernel
Scaled.parallel_kernel = None
"""


@pytest.mark.slow
def test_an_edit_of_a_helper_the_kernel_calls_is_seen_by_the_next_process(tmp_path):
    """The helper lives in another module than the kernel: its source is in the cache key."""
    (tmp_path / "scaled.py").write_text(CALLER)
    script = tmp_path / "run.py"
    setup = "from scaled import Scaled\nproblem, controller = mascot.case1(), Scaled()"
    tests = str(Path(__file__).resolve().parent)
    script.write_text(RUN.format(folder=str(tmp_path), tests=tests, setup=setup, t1=0.5))
    env = {**os.environ, "MASCOT_CACHE_DIR": str(tmp_path / "mascot"), "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    u = []
    for value in (1.0, 0.5):
        (tmp_path / "helper.py").write_text(HELPER.format(gain=value))
        run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env)
        assert run.returncode == 0, run.stderr[-2000:]
        u.append(json.loads(run.stdout.strip().splitlines()[-1])["u"])
    assert u[0] != u[1]
