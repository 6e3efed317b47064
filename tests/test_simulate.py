"""The simulator on the paper's cases: the issue's bars, and the solver's behaviour."""

from dataclasses import replace

import numpy as np
import pytest

import mascot
from mascot.analysis import max_error_after, settling_time
from mascot.testing import reference_simulate


def test_case1_reproduces_the_paper(case1_exact):
    r = case1_exact
    assert r.success and r.t[-1] == 30.0
    # A large error in the first 2 s (the dead-zone transient)...
    assert np.abs(r.dx[r.t <= 2.0]).max() > 0.1
    # ...then every error enters a small band by about 2 s and stays there.
    assert np.all(settling_time(r, band=0.05) < 2.5)
    assert np.all(max_error_after(r, t_start=10.0) < 0.02)
    assert r.stats["alpha_dot_failures"] == 0


@pytest.mark.slow
def test_case1_matches_the_independent_reference(case1_exact):
    ref = reference_simulate(mascot.case1(), mascot.paper_controller(), 30.0, t_eval=case1_exact.t[::10])
    assert ref.status == 0
    err = np.abs(ref.y[:4].T - case1_exact.x[::10])
    assert err.max() < 1e-3, err.max(axis=0)


def test_case2_converges_and_its_input_is_large(case2_exact):
    r = case2_exact
    assert r.success and r.t[-1] == 30.0
    assert np.all(max_error_after(r, t_start=10.0) < 0.02)
    # The ship's input gain is 0.011, so the control is large: report, do not hide.
    assert np.all(np.isfinite(r.u)) and np.abs(r.u).max() > 1e4


@pytest.mark.slow
def test_case2_matches_the_reference_over_the_transient():
    r = mascot.simulate(mascot.case2(), mascot.paper_controller(), t1=8.0, saveat=0.05)
    ref = reference_simulate(mascot.case2(), mascot.paper_controller(), 8.0, t_eval=r.t)
    assert np.abs(ref.y[:4].T - r.x).max() < 1e-3


def test_filtered_alpha_dot_also_tracks():
    r = mascot.simulate(mascot.case1(), mascot.paper_controller("filtered", tau=0.01), t1=30.0, saveat=0.05)
    assert r.success
    assert np.all(max_error_after(r, t_start=10.0) < 0.02)
    assert r.attrs["alpha_dot"] == "filtered"


def test_mixed_control_directions_track():
    problem = mascot.case1(a1=1.5 * np.array([1, -1, 1, 1]), a2=2.0 * np.array([1, 1, -1, 1]))
    r = mascot.simulate(problem, mascot.paper_controller(), t1=30.0, saveat=0.05)
    assert r.success
    assert np.all(max_error_after(r, t_start=10.0) < 0.1)


def test_divergence_stops_with_status_and_keeps_the_partial_result():
    solver = mascot.SolverOptions(max_abs_state=5.0)
    r = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=30.0, solver=solver)
    assert r.status == "diverged" and not r.success
    assert "diverged" in r.message
    assert 0 < r.t[-1] < 30.0 and r.t.size == r.x.shape[0] == r.states.shape[0]
    assert np.all(np.isfinite(r.x))
    with pytest.raises(mascot.SimulationError, match="diverged") as info:
        mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=30.0, solver=solver, throw=True)
    np.testing.assert_array_equal(info.value.result.x, r.x)


def test_max_steps_stops_with_status():
    r = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=30.0, solver=mascot.SolverOptions(max_steps=50))
    assert r.status == "max_steps" and r.stats["steps"] == 50 and r.t[-1] < 30.0


def test_progress_bar_pauses_do_not_change_the_steps():
    plain = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=5.0)
    shown = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=5.0, progress=True)
    np.testing.assert_array_equal(plain.states, shown.states)
    assert plain.stats["steps"] == shown.stats["steps"]


@pytest.mark.parametrize("method", ["RK45", "DOP853"])
def test_pi_step_control_rejects_fewer_steps_and_agrees_within_the_tolerance(method):
    """Hairer's PI control changes the step sequence, not the solution beyond the tolerance."""
    solver = mascot.SolverOptions(method=method, rtol=1e-8, atol=1e-11)
    plain = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=10.0, saveat=0.1, solver=solver)
    pi = mascot.simulate(
        mascot.case1(), mascot.paper_controller(), t1=10.0, saveat=0.1, solver=replace(solver, step_control="PI")
    )
    assert plain.success and pi.success and pi.attrs["solver_step_control"] == "PI"
    assert pi.stats["rejected_steps"] < plain.stats["rejected_steps"]
    assert np.abs(pi.x - plain.x).max() < 1e-5
    assert not np.array_equal(pi.x, plain.x)  # the option reaches the compiled loop


def test_pi_step_control_keeps_its_memory_across_progress_pauses():
    solver = mascot.SolverOptions(step_control="PI")
    plain = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=5.0, solver=solver)
    shown = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=5.0, solver=solver, progress=True)
    np.testing.assert_array_equal(plain.states, shown.states)
    assert plain.stats["steps"] == shown.stats["steps"]


def test_dop853_agrees_with_rk45():
    a = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=10.0, saveat=0.1)
    solver = mascot.SolverOptions(method="DOP853", rtol=1e-8, atol=1e-10)
    b = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=10.0, saveat=0.1, solver=solver)
    assert b.success and np.abs(a.x - b.x).max() < 1e-3


def _oscillator(**solver):
    """x' = v, v' = -x with u = 0 (a controller that does nothing): x = cos t, v = -sin t."""
    from .test_trust import NoControl

    agents = mascot.Agents(x0=[1.0], v0=0.0, a1=1.0, a2=1.0, g=_minus_x)
    problem = mascot.Problem(agents, mascot.Graph.chain(1), mascot.Leader.constant(0.0), mascot.NoFault())
    return mascot.simulate(problem, NoControl(), t1=20.0, saveat=0.01, solver=mascot.SolverOptions(**solver))


def _minus_x(x, v):
    return -x


def test_dop853_writes_the_grid_with_its_own_7th_order_interpolant():
    """Between steps of about a second, DOP853's dense output stays at the method's accuracy."""
    r = _oscillator(method="DOP853", rtol=1e-10, atol=1e-12)
    assert r.success and r.stats["steps"] < 200  # steps far longer than the 0.01 s grid
    exact = np.cos(r.t)
    error = np.abs(r.x[:, 0] - exact).max()
    assert error < 1e-8
    # A cubic Hermite interpolant between the same steps would be off by about h^4 / 384.
    hermite = _oscillator(method="RK45", rtol=1e-10, atol=1e-12)
    assert np.abs(hermite.x[:, 0] - exact).max() < 1e-7  # RK45 takes short steps: Hermite is enough there
    # The three extra stages are counted: 12 per step plus 3 on steps that pass an output time.
    assert r.stats["nfev"] > 12 * r.stats["steps"]


def test_saveat_array_and_statistics():
    times = np.array([0.0, 0.5, 1.25, 2.0])
    r = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=2.0, saveat=times)
    np.testing.assert_array_equal(r.t, times)
    np.testing.assert_array_equal(r.x[0], [0.25, 0.15, 0.1, 0.35])
    assert r.stats["nfev"] >= 6 * r.stats["steps"]
    assert r.stats["compile_time_s"] >= 0 and r.stats["solve_time_s"] > 0


@pytest.mark.slow
def test_kappa_cos_sqrt_nussbaum_tracks_case1():
    from dataclasses import replace

    controller = replace(mascot.paper_controller(), nussbaum=mascot.nussbaum("kappacossqrt"))
    r = mascot.simulate(mascot.case1(), controller, t1=30.0, saveat=0.05)
    assert r.success and r.attrs["nussbaum"] == "KappaCosSqrt"
    assert np.all(max_error_after(r, t_start=10.0) < 0.02)


@pytest.mark.slow
def test_an_escaping_run_stops_with_status_and_keeps_its_trajectory():
    """With N = k^2 sin k on Case 1 follower 4 escapes at t = 0.376 s: say so, keep the rest."""
    from dataclasses import replace

    controller = replace(mascot.paper_controller(), nussbaum=mascot.nussbaum("kappa2sin"))
    r = mascot.simulate(mascot.case1(), controller, t1=30.0)
    assert r.status == "escaped" and "follower 4 escaped in finite time" in r.message
    assert r.stats["failing_agent"] == 4
    assert 0.3 < r.stats["t_final"] < 0.45
    assert r.t[-1] <= r.stats["t_final"] and r.t.size == int(r.t[-1] / 0.01 + 1.5)
    assert np.all(np.isfinite(r.x))


def test_fault_free_actuator_tracks():
    from dataclasses import replace

    problem = replace(mascot.case1(), actuator=mascot.NoFault())
    r = mascot.simulate(problem, mascot.paper_controller(), t1=15.0, saveat=0.05)
    assert r.success and np.all(max_error_after(r, t_start=10.0) < 0.02)


def _heterogeneous_damping(x, v):
    # Module-level and plain (no closure): its compiled module is cached on disk.
    return -np.array([1.0, 2.0, 0.5]) * x


def test_user_defined_heterogeneous_problem_on_a_star():
    agents = mascot.Agents(x0=[0.1, -0.2, 0.3], v0=0.0, a1=[1.0, 1.0, -1.0], a2=2.0, f=_heterogeneous_damping)
    problem = mascot.Problem(agents, mascot.Graph.star(3), mascot.Leader.constant(0.5), name="star")
    r = mascot.simulate(problem, mascot.paper_controller(), t1=10.0)
    assert r.success and np.abs(r.dx[-1]).max() < 0.05


def test_tableaux_are_scipys():
    """mascot keeps its own copy of both tableaux and their interpolants: the same numbers as SciPy's."""
    from scipy.integrate import RK45
    from scipy.integrate._ivp import dop853_coefficients as scipy_dop853

    from mascot.simulation.numerics import tableaux as ours

    s = scipy_dop853.N_STAGES
    pairs = [
        (ours.DOP853_A, scipy_dop853.A[:s, :s]),
        (ours.DOP853_B, scipy_dop853.B),
        (ours.DOP853_C, scipy_dop853.C[:s]),
        (ours.DOP853_E3, scipy_dop853.E3),
        (ours.DOP853_E5, scipy_dop853.E5),
        (ours.DOP853_A_EXTRA, scipy_dop853.A[s + 1 :]),
        (ours.DOP853_C_EXTRA, scipy_dop853.C[s + 1 :]),
        (ours.DOP853_D, scipy_dop853.D),
        (ours.RK45_A[:, :5], RK45.A),  # SciPy leaves out the last column (zeros)
        (ours.RK45_A[:, 5], np.zeros(6)),
        (ours.RK45_B, RK45.B),
        (ours.RK45_C, RK45.C),
        (ours.RK45_E, RK45.E),
        (ours.RK45_P, RK45.P),
    ]
    for ours_, theirs in pairs:
        np.testing.assert_array_equal(ours_, theirs)
