"""Scheme 2, the known-direction baseline, the controller interface and the comparison."""

import json
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np
import pytest
from numba import njit

import mascot
from mascot.analysis import comparison_markdown, comparison_rows, max_error_after
from mascot.cases import SCHEMES, case1_mixed, fixed_gain_controller
from mascot.cli import main
from mascot.control.scheme2 import _rbf_norm2

from .helpers import evaluate


def test_published_parameters_map_per_agent():
    s2 = mascot.Scheme2.published()
    problem = mascot.case2()
    gains, centres, inv_var, code, parameter = s2.pack(problem)
    np.testing.assert_array_equal(gains[0], [25, 12, 11, 10])  # c_i1
    np.testing.assert_array_equal(gains[1], [15, 8, 5.5, 7.5])  # c_i2
    np.testing.assert_array_equal(gains[2], [10, 7.5, 6.5, 8.5])  # l_i2
    np.testing.assert_array_equal(gains[4], [1.5, 3.5, 2.0, 4.0])  # r_i1
    np.testing.assert_array_equal(gains[6:], [[1.8] * 4, [0.5] * 4])  # gamma, sigma
    assert inv_var == 1.0 and code == 0
    assert "reconstruction" in s2.describe()["note"]


def test_rbf_norm_matches_numpy():
    z = np.array([0.3, -0.2, 0.5, 1.1])
    c = np.array([2.5, 1.5, 0.5, -0.5, -1.5, -2.5])
    s = np.exp(-0.5 * (z[None, :] - c[:, None]) ** 2).prod(axis=1)
    np.testing.assert_allclose(_rbf_norm2(z.sum(), (z * z).sum(), 4.0, c, 1.0), (s * s).sum(), rtol=1e-13)


def test_scheme2_kernel_laws_at_one_state():
    problem, s2 = mascot.case2(), mascot.Scheme2.published()
    n = problem.n
    y = np.concatenate([problem.agents.x0, [0.1, 0.0, -0.2, 0.3], [0.2] * n, [-0.1] * n, [0.05] * n, [0.7] * n])
    dy, sig = evaluate(problem, s2, 0.4, y)
    gains = s2.pack(problem)[0]
    abar1 = sig["alpha"] / sig["N1"]
    np.testing.assert_allclose(dy[2 * n : 3 * n], gains[3] * sig["z1"] * abar1)  # zeta1' = kappa z1 abar1
    np.testing.assert_allclose(dy[4 * n : 5 * n], gains[2] * (sig["alpha"] - sig["varpi"]))  # filter
    np.testing.assert_allclose(sig["z2"], y[n : 2 * n] - sig["varpi"])
    np.testing.assert_allclose(sig["N1"], 0.2**2 * np.cos(0.2))
    np.testing.assert_allclose(sig["N2"], 0.1**2 * np.cos(0.1))
    # Agent 1 hears only the leader: z1 = x1 - x_d.
    np.testing.assert_allclose(sig["z1"][0], y[0] - (0.2 + 0.5 * np.sin(0.4)))


def test_scheme2_tracks_on_a_problem_it_suits():
    # Both input gains negative: the Nussbaum gains must find the direction.
    agents = mascot.Agents(x0=[0.1, 0.3], v0=0.0, a1=1.0, a2=-1.0)
    problem = mascot.Problem(agents, mascot.Graph.chain(2), mascot.Leader.sinusoid(0.2, 0.5), mascot.NoFault())
    s2 = mascot.Scheme2(c1=2.0, c2=4.0, l2=50.0, kappa=1.0, r1=1.0, r2=1.0, gamma=1.0, sigma=0.5)
    r = mascot.simulate(problem, s2, t1=30.0, solver=mascot.SolverOptions(max_steps=200_000))
    assert r.success
    assert np.all(max_error_after(r, t_start=20.0) < 0.05)
    np.testing.assert_allclose(r.varpi[0], r.alpha[0])  # the filter starts at alpha(0)


def test_scheme2_with_published_parameters_stops_with_a_status_on_case2():
    r = mascot.simulate(
        mascot.case2(), mascot.Scheme2.published(), t1=30.0, solver=mascot.SolverOptions(max_steps=50_000)
    )
    assert r.status == "max_steps" and r.t[-1] < 2.0
    assert np.all(np.isfinite(r.x)) and r.attrs["note"].startswith("Scheme 2 is a reconstruction")


@pytest.mark.slow
def test_wrong_sign_baseline_fails_where_scheme1_succeeds():
    problem = case1_mixed()
    good = mascot.simulate(problem, mascot.paper_controller(), t1=30.0, saveat=0.05)
    assert good.success and np.all(max_error_after(good, t_start=10.0) < 0.02)
    for direction in (1, -1):
        bad = mascot.simulate(problem, fixed_gain_controller(direction), t1=30.0, saveat=0.05)
        assert not bad.success and bad.t[-1] < 1.0


def test_right_sign_baseline_tracks_case1():
    r = mascot.simulate(mascot.case1(), fixed_gain_controller(1), t1=30.0, saveat=0.05)
    assert r.success and np.all(max_error_after(r, t_start=10.0) < 0.05)
    assert np.all(r.N1 == -1.0) and np.all(r.N2 == -1.0)


def test_fixed_gain_rejects_other_directions():
    with pytest.raises(ValueError, match=r"^direction: must be \+1 or -1"):
        mascot.FixedGain(2)


# A fourth scheme in a few lines: proportional-derivative tracking with known directions.
@njit(cache=False)
def _pd_kernel(t, yc, plant, env, q, dyc, u, sig, counters):
    n, indptr, weights, pin, a1, a2 = (
        plant.n, plant.indptr, plant.weights, plant.pinning, plant.a1, plant.a2
    )  # fmt: skip
    x, v, lead = env.x, env.v, env.lead
    kp, kd = q
    for i in range(n):
        z = pin[i] * (x[i] - lead[0, i])
        for e in range(indptr[i], indptr[i + 1]):
            z += weights[e] * (x[i] - env.x_nb[e])
        u[i] = -(kp * z + kd * (v[i] - lead[1, i] / a1[i])) / a2[i]
        if sig.shape[0] > 0:
            sig[0, i] = z


@dataclass(frozen=True)
class KnownDirectionPD(mascot.Controller):
    kp: float = 4.0
    kd: float = 4.0
    name: str = "pd"
    kernel: ClassVar = _pd_kernel
    signal_names: ClassVar = ("z1",)

    def state_size(self, n):
        return 0

    def initial_state(self, n):
        return np.zeros(0)

    def pack(self, problem):
        return (self.kp, self.kd)


def test_a_user_scheme_runs_through_the_same_simulator_metrics_and_figures(tmp_path):
    from mascot.plotting import comparison_figures

    agents = mascot.Agents(x0=[0.25, 0.15, 0.1, 0.35], v0=0.0, a1=1.5, a2=2.0)
    problem = mascot.Problem(agents, mascot.cases.paper_graph(), mascot.Leader.sinusoid(0.2, 0.5), mascot.NoFault())
    results = {
        "pd": mascot.simulate(problem, KnownDirectionPD(), t1=10.0),
        "scheme1": mascot.simulate(problem, mascot.paper_controller(), t1=10.0),
    }
    assert results["pd"].success and np.all(max_error_after(results["pd"], t_start=8.0) < 0.2)
    rows = comparison_rows(results)
    assert [r["scheme"] for r in rows] == ["pd"] * 4 + ["scheme1"] * 4
    assert "| pd | 1 | success |" in comparison_markdown(rows)
    assert len(comparison_figures(results, tmp_path)) == 4


def test_controller_without_kernel_is_rejected():
    class Broken(mascot.Controller):
        pass

    with pytest.raises(TypeError, match="^controller: expected a Controller with a compiled kernel"):
        mascot.simulate(mascot.case1(), Broken(), t1=1.0)


def test_compare_command_writes_figures_and_tables(tmp_path, capsys):
    code = main(
        ["compare", "--case", "case1-mixed", "--schemes", "scheme1,fixed+", "--t1", "5", "--out", str(tmp_path)]
        + ["--no-progress"]
    )
    assert code == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert {"fig17_x.png", "fig18_v.png", "comparison_dx.png", "comparison_u.png"} <= names
    assert {"comparison.json", "comparison.md", "results_scheme1.nc", "results_fixed+.nc"} <= names
    report = json.loads((tmp_path / "comparison.json").read_text())
    assert report["runs"]["scheme1"]["status"] == "success"
    assert report["runs"]["fixed+"]["status"] != "success"
    assert len(report["rows"]) == 8
    assert "| fixed+ | 1 |" in capsys.readouterr().out


def test_comparison_figures_when_no_scheme_succeeds(tmp_path):
    from mascot.plotting import comparison_figures

    r = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=5.0, solver=mascot.SolverOptions(max_steps=20))
    assert not r.success
    assert len(comparison_figures({"scheme1": r}, tmp_path)) == 4


def test_compare_rejects_unknown_schemes(capsys):
    with pytest.raises(SystemExit):
        main(["compare", "--schemes", "scheme1,scheme9", "--out", "x"])
    assert "unknown scheme 'scheme9'" in capsys.readouterr().err


def test_every_registered_scheme_builds():
    for name, factory in SCHEMES.items():
        controller = factory()
        assert isinstance(controller, mascot.Controller), name
        assert replace(controller) is not controller
