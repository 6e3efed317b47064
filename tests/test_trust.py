"""Numbers that mean what they say: extrema over the solution, named failures, verification."""

import subprocess
import sys
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np
import pytest
from numba import njit

import mascot
from mascot.analysis import max_error_after, peak_abs, tracking_metrics
from mascot.control.scheme1 import PAPER_CENTRES


@njit(cache=True)
def _zero_kernel(t, yc, plant, env, q, dyc, u, sig, counters):
    for i in range(plant.n):
        u[i] = 0.0


@dataclass(frozen=True)
class NoControl(mascot.Controller):
    """u = 0: the open loop, for plants whose escape time is known in closed form."""

    name: str = "none"
    kernel: ClassVar = _zero_kernel

    def state_size(self, n):
        return 0

    def initial_state(self, n):
        return np.zeros(0)

    def pack(self, problem):
        return (0.0,)


def _open_loop(x0, f, t1=3.0, **solver):
    agents = mascot.Agents(x0=x0, v0=0.0, a1=1.0, a2=1.0, f=f)
    graph = mascot.Graph.chain(len(x0))
    problem = mascot.Problem(agents, graph, mascot.Leader.constant(0.0), mascot.NoFault(), name="open loop")
    return mascot.simulate(problem, NoControl(), t1=t1, solver=mascot.SolverOptions(**solver))


def _square(x, v):
    return x * x


def _linear(x, v):
    return x


def _singular_problem():
    """One follower whose exact alpha-dot denominator 1 + q a2 omega N(kappa2) is driven through 0.

    W1(0) proportional to the centres makes q = d alpha / d v large, and a_2 < 0 with
    kappa1(0) = 0.5, kappa2(0) = 1 sends q a_2 omega N(kappa2) to -1 within 11 ms.
    """
    agents = mascot.Agents(x0=[0.3], v0=0.0, a1=1.0, a2=-2.0)
    graph = mascot.Graph.from_laplacian([[0]], [1])
    problem = mascot.Problem(agents, graph, mascot.Leader.constant(0.0), mascot.DeadZone(1.5, 0.3, 0.1), name="one")
    controller = replace(mascot.paper_controller(), w1_0=np.append(PAPER_CENTRES, 0.0), kappa1_0=0.5, kappa2_0=1.0)
    return problem, controller


@pytest.fixture(scope="module")
def case1_tight():
    solver = mascot.SolverOptions(rtol=1e-10, atol=1e-13)
    return mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=30.0, solver=solver)


@pytest.mark.parametrize("saveat", [0.1, 0.001])
def test_case1_peak_u_is_the_peak_over_the_solution_whatever_the_grid(case1_tight, saveat):
    r = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=30.0, saveat=saveat)
    true_peak = case1_tight.extrema.peak["u"]  # over every accepted step of the rtol 1e-10 run
    reported = np.array([a["peak_abs_u"] for a in tracking_metrics(r)["agents"]])
    assert np.all(np.abs(reported / true_peak - 1.0) < 0.02), (reported, true_peak)
    # The grid's own maximum is kept under a name that says so, and it is not the peak.
    on_grid = peak_abs(r, name="u", on_grid=True)
    assert np.all(on_grid <= reported)
    if saveat == 0.1:
        assert np.all(on_grid < 0.5 * reported)


def test_window_extrema_do_not_depend_on_the_grid():
    coarse = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=15.0, saveat=0.5)
    fine = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=15.0, saveat=0.005)
    a, b = max_error_after(coarse, t_start=10.0), max_error_after(fine, t_start=10.0)
    assert np.allclose(a, b, rtol=1e-4), (a, b)
    # Every envelope value bounds the sampled signal at its output time.
    assert np.all(fine.extrema.envelope["u"] >= np.abs(fine.u))


def test_open_loop_finite_time_escape_is_named_and_timed():
    """x' = x^2 escapes at T = 1/x0: follower 1 (x0 = 1) at t = 1, before follower 2 (t = 2)."""
    r = _open_loop([1.0, 0.5], _square)
    assert r.status == "escaped", r.message
    assert r.stats["failing_agent"] == 1 and "follower 1 escaped in finite time" in r.message
    assert abs(r.stats["t_final"] - 1.0) < 1e-3
    assert np.all(np.isfinite(r.x))


def test_exponential_growth_is_diverged_not_escaped():
    r = _open_loop([1.0, 0.5], _linear, t1=20.0, max_abs_state=1e6)
    assert r.status == "diverged", r.message
    assert r.stats["failing_agent"] == 1
    assert np.log(1e6) <= r.stats["t_final"] < np.log(1e6) + 0.5  # checked at step ends


def test_case1_with_a31_negative_escapes_at_follower_3():
    problem = mascot.case1(a1=1.5 * np.array([1.0, 1.0, -1.0, 1.0]))
    times = []
    for rtol in (1e-6, 1e-9):
        solver = mascot.SolverOptions(rtol=rtol, atol=rtol * 1e-3)
        r = mascot.simulate(problem, mascot.paper_controller(), t1=30.0, solver=solver)
        assert r.status == "escaped", r.message
        assert r.stats["failing_agent"] == 3 and "follower 3 escaped" in r.message
        times.append(r.stats["t_final"])
    assert abs(times[0] - times[1]) < 1e-3
    assert 1.8 < times[0] < 1.85


@pytest.mark.parametrize("rtol", [1e-6, 1e-9])
def test_a_singular_alpha_dot_is_reported_at_any_tolerance(rtol):
    problem, controller = _singular_problem()
    r = mascot.simulate(problem, controller, t1=5.0, solver=mascot.SolverOptions(rtol=rtol, atol=rtol * 1e-3))
    assert r.status == "singular", r.message
    assert r.stats["failing_agent"] == 1 and "became singular" in r.message
    assert abs(r.stats["t_final"] - 0.01063) < 1e-4
    assert r.stats["min_alpha_dot_denominator"] < 1e-4


def test_healthy_runs_keep_their_alpha_dot_denominator_away_from_zero(case1_tight):
    # Case 1: |q a2 omega N(kappa2)| stays below about 0.03.
    assert case1_tight.stats["min_alpha_dot_denominator"] > 0.9
    assert not case1_tight.stats["near_singular"]
    assert case1_tight.extrema.min_denominator.shape == (4,)


@pytest.mark.slow
def test_batch_rows_name_the_failing_agent_and_the_denominator():
    problem, controller = _singular_problem()
    batch = mascot.simulate_batch(problem, controller, [{}, {"agents.a2": [2.0]}], t1=1.0)
    first, second = batch.rows
    assert first["status"] == "singular" and first["failing_agent"] == 1
    assert first["min_alpha_dot_denominator"] < 1e-4
    assert second["status"] != "singular" or second["failing_agent"] == 1


def test_non_finite_start_is_named_not_a_hang():
    # N(kappa_12(0)) = kappa^2 cos(kappa) overflows: alpha_1 and u_1 are not finite at t = 0.
    controller = replace(mascot.paper_controller(), kappa1_0=[1e300, 0.01, 0.01, 0.01])
    r = mascot.simulate(mascot.case1(), controller, t1=1.0)
    assert r.status == "non_finite" and "follower 1" in r.message
    assert r.stats["steps"] == 0 and r.t.size == 1


def test_a_non_finite_step_size_stops_instead_of_looping():
    """rtol = atol = 1e-300 makes the starting step NaN; the solver used to spin forever."""
    code = (
        "import mascot\n"
        "r = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=1.0,"
        " solver=mascot.SolverOptions(rtol=1e-300, atol=1e-300))\n"
        "print(r.status)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "step_too_small"


def test_verify_compares_with_a_tighter_run():
    r = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=10.0, verify=True)
    v = r.verification
    assert v is not None and v.rtol == pytest.approx(1e-8) and v.atol == pytest.approx(1e-11)
    assert v.status == v.reference_status == "success"
    value, ref, change = v.changes["max_abs_dx_after_10s"] if "max_abs_dx_after_10s" in v.changes else (0, 0, 0)
    assert change == 0 or change == pytest.approx(abs(value - ref) / abs(ref))
    assert r.converged == v.converged
    assert v.digits("peak_abs_u") >= 1
    with pytest.raises(ValueError, match="verify_factor"):
        mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=1.0, verify=True, verify_factor=0.5)


def _printed_unit(text: str) -> float:
    """One unit in the last significant digit of a printed number."""
    from decimal import Decimal

    return float(Decimal(1).scaleb(Decimal(text).as_tuple().exponent))


@pytest.mark.slow
def test_reproduce_prints_case2_numbers_that_a_tighter_run_confirms(tmp_path):
    from mascot.cli import REPRODUCE_ATOL, REPRODUCE_RTOL, run_scenario, with_overrides
    from mascot.scenario import builtin_scenario

    scenario = with_overrides(builtin_scenario("case2"), solver__rtol=REPRODUCE_RTOL, solver__atol=REPRODUCE_ATOL)
    report = run_scenario(scenario, tmp_path, progress=False, verify=True)
    assert report["verification"]["converged"], report["verification"]
    lines = (tmp_path / "summary.md").read_text().splitlines()
    header = next(line for line in lines if line.startswith("| agent |"))
    worst = next(line for line in lines if line.startswith("| worst |"))
    names = [c.strip() for c in header.strip("|").split("|")][1:]
    printed = dict(zip(names, [c.strip() for c in worst.strip("|").split("|")][1:], strict=True))
    tight = mascot.SolverOptions(rtol=REPRODUCE_RTOL / 100, atol=REPRODUCE_ATOL / 100)
    reference = tracking_metrics(
        mascot.simulate(scenario.problem, scenario.controller, t1=30.0, saveat=scenario.saveat, solver=tight)
    )["overall"]
    checked = 0
    for name, text in printed.items():
        if name.endswith("_on_grid"):
            continue
        assert not text.startswith("~"), (name, text)
        assert abs(float(text) - reference[name]) <= _printed_unit(text), (name, text, reference[name])
        checked += 1
    assert checked >= 10
    assert "Verified by a run at rtol 1e-10" in "\n".join(lines)
