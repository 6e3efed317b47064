"""New components in one file: a scheme, a fault and a Nussbaum function, each registered by its
definition, used by key from a scenario file, ``mascot compare --schemes``, a sweep with one of
the scheme's gains on a grid, metrics and figures, with no edit anywhere else in mascot."""

import math
from dataclasses import dataclass

import numpy as np
import pytest
from numba import njit

import mascot
from mascot import cli
from mascot.analysis import max_error_after, tracking_metrics
from mascot.control.nussbaum import Nussbaum
from mascot.interface import Signal, StateLayout, signal_rows
from mascot.params import param
from mascot.problem.faults import Actuator
from mascot.registry import LEADERS, form
from mascot.scenario import loads_scenario


# --- a Nussbaum function: N(k) = k^4 cos k --------------------------------------------------
@njit(cache=True)
def kappa4cos(k, c):
    co = math.cos(k)
    s = math.sin(k)
    k3 = k * k * k
    return k3 * k * co, 4.0 * k3 * co - k3 * k * s


@dataclass(frozen=True)
class KappaFourthCos(Nussbaum, key="kappa4cos"):
    """N(k) = k^4 cos k: (1/s) int_0^s N grows like s^3 sin s, unbounded both ways."""

    compiled = kappa4cos
    formula = "κ⁴ cos κ"

    def value_and_derivative(self, kappa):
        k = np.asarray(kappa, dtype=float)
        return k**4 * np.cos(k), 4 * k**3 * np.cos(k) - k**4 * np.sin(k)


# --- a piecewise-linear fault: a different gain for each sign of u ----------------------------
@dataclass(frozen=True)
class AsymmetricGain(Actuator, key="asymmetric_gain"):
    """uF = k_pos u for u >= 0, k_neg u for u < 0."""

    k_pos: float
    k_neg: float
    onset: float = 0.0

    _positive = ("k_pos", "k_neg")
    _formulas = (("0.0",), ("k_neg", "k_pos"), ("0.0", "0.0"))

    def __post_init__(self) -> None:
        self._check()


# --- a scheme: a Nussbaum-gain sliding-surface controller ------------------------------------
SIGNALS = (
    Signal("z1", "", "consensus error z_i1", "sum_j a_ij (x_i - x_j) + b_i (x_i - x_d)"),
    Signal("surface", "1/s", "sliding variable s_i", "z1' + lam z1"),
    Signal("kappa", "", "Nussbaum argument kappa_i", "kappa' = c s^2"),
)
S = signal_rows("SurfaceSignal", SIGNALS)


@njit(cache=True)
def surface_kernel(t, yc, plant, env, q, dyc, u, sig, counters):
    lam, c, code, parameter = q
    lead = env.lead
    for i in range(plant.n):
        z1 = plant.pinning[i] * (env.x[i] - lead[0, i])
        z1dot = plant.pinning[i] * (env.xdot[i] - lead[1, i])
        for e in range(plant.indptr[i], plant.indptr[i + 1]):
            j = plant.indices[e]
            z1 += plant.weights[e] * (env.x[i] - env.x_nb[e])
            z1dot += plant.weights[e] * (env.xdot[i] - env.xdot[j])
        s = z1dot + lam[i] * z1
        n_k, _ = env.nussbaum(code, parameter, yc[i])
        u[i] = n_k * c[i] * s
        dyc[i] = c[i] * s * s
        if sig.shape[0] > 0:
            sig[S.z1, i] = z1
            sig[S.surface, i] = s
            sig[S.kappa, i] = yc[i]


@dataclass(frozen=True, eq=False)
class SurfaceNussbaum(mascot.Controller, key="surface-nussbaum", label="sliding surface with a Nussbaum gain"):
    """u_i = N(kappa_i) c s_i, kappa_i' = c s_i^2, s_i = z_i1' + lam z_i1."""

    lam: np.ndarray = param(2.0, "slope of the sliding surface", kind="per_agent", positive=True)
    c: np.ndarray = param(1.0, "gain", kind="per_agent", positive=True)
    nussbaum: Nussbaum = param(kind="nussbaum", doc="N(kappa)", default_factory=KappaFourthCos)
    kappa_0: np.ndarray = param(0.5, "initial kappa_i", kind="per_agent")
    name: str = "surface-nussbaum"

    signals = SIGNALS
    extrema_signals = ("kappa",)

    def layout(self, n):
        return StateLayout(("kappa", 1))

    def initial_state(self, n):
        return np.broadcast_to(np.asarray(self.kappa_0, dtype=float), (n,)).copy()

    def pack(self, problem):
        n = problem.n
        per_agent = [np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy() for v in (self.lam, self.c)]
        return (*per_agent, np.int64(self.nussbaum.code), float(self.nussbaum.parameter))


SurfaceNussbaum.kernel = surface_kernel


# --- a leader: a ramp, registered as a constructor of a Leader subclass ---------------------
class RampLeader(mascot.Leader):
    @classmethod
    @form(LEADERS, "ramp")
    def ramp(cls, slope: float = 0.1, start: float = 0.0) -> mascot.Leader:
        """x_d = start + slope t."""
        return mascot.Leader([start, slope])


SCENARIO = """
name = "surface"
[agents]
x0 = [0.25, 0.15, 0.1, 0.35]
a1 = 1.5
a2 = [2.0, -2.0, 2.0, 2.0]
f = "x*exp(-1.5*x)"
[graph]
laplacian = [[0, 0, 0, 0], [-1, 1, 0, 0], [0, -1, 1, 0], [0, -1, 0, 1]]
pinning = [1, 0, 0, 0]
[leader]
type = "sinusoid"
offset = 0.2
amplitude = 0.5
[fault]
type = "asymmetric_gain"
k_pos = 1.0
k_neg = 0.6
[controller]
scheme = "surface-nussbaum"
lam = 2.0
c = 1.0
nussbaum = "kappa4cos"
[simulation]
t1 = 10.0
saveat = 0.01
"""


def test_the_components_are_registered_by_their_definition():
    from mascot.registry import CONTROLLERS, FAULTS, NUSSBAUM

    assert CONTROLLERS.get("surface-nussbaum") is SurfaceNussbaum
    assert FAULTS.get("asymmetric_gain") is AsymmetricGain
    assert NUSSBAUM.get("kappa4cos") is KappaFourthCos
    assert KappaFourthCos.code == NUSSBAUM.code("kappa4cos")  # assigned by the registry, never typed
    assert mascot.nussbaum("kappa4cos") == KappaFourthCos()
    compiled = np.array([kappa4cos(k, 0.0) for k in (0.3, -1.7)])
    np.testing.assert_allclose(compiled[:, 0], KappaFourthCos()([0.3, -1.7]), rtol=1e-14)


def test_a_new_scheme_fault_and_nussbaum_run_from_a_scenario_file(tmp_path):
    scenario = loads_scenario(SCENARIO, source="surface.toml")
    assert isinstance(scenario.controller, SurfaceNussbaum)
    assert isinstance(scenario.controller.nussbaum, KappaFourthCos)
    assert isinstance(scenario.problem.actuator, AsymmetricGain)
    assert scenario.settings["controller"]["kappa_0"] == 0.5  # the default from the class, written back
    result = mascot.simulate(scenario.problem, scenario.controller, t1=scenario.t1, saveat=scenario.saveat)
    assert result.success, result.message
    # The fault acts: uF = 0.6 u wherever u < 0.
    negative = result.u < 0
    assert negative.any()
    np.testing.assert_allclose(result.uF[negative], 0.6 * result.u[negative], rtol=1e-12)
    # The Nussbaum gain found follower 2's negative direction and every follower tracks.
    assert np.all(max_error_after(result, t_start=8.0) < 0.05)
    assert tracking_metrics(result)["overall"]["peak_abs_u"] > 0
    assert result.extrema.peak["kappa"].shape == (4,)
    assert result.to_xarray()["surface"].attrs["units"] == "1/s"
    # The command line runs the same file and draws its figures.
    path = tmp_path / "surface.toml"
    path.write_text(SCENARIO)
    assert cli.main(["run", str(path), "--out", str(tmp_path / "run"), "--no-progress"]) == 0
    assert (tmp_path / "run" / "metrics.json").exists()
    assert list((tmp_path / "run").glob("*.png"))


def test_a_bad_value_of_a_new_component_is_named_in_one_line():
    from mascot.scenario import ScenarioError

    with pytest.raises(ScenarioError, match=r"^surface.toml: controller.lam: must be > 0, got -1$"):
        loads_scenario(SCENARIO.replace("lam = 2.0", "lam = -1.0"), source="surface.toml")
    with pytest.raises(ScenarioError, match=r"^surface.toml: fault.k_neg: must be > 0, got 0$"):
        loads_scenario(SCENARIO.replace("k_neg = 0.6", "k_neg = 0"), source="surface.toml")
    with pytest.raises(ScenarioError, match=r"controller.nussbaum.type: unknown option 'kappa5cos'; did you mean"):
        loads_scenario(SCENARIO.replace('"kappa4cos"', '"kappa5cos"'), source="surface.toml")


def test_a_new_leader_form_is_read_by_its_own_signature():
    from mascot.scenario import ScenarioError

    text = SCENARIO.replace('type = "sinusoid"\noffset = 0.2\namplitude = 0.5', 'type = "ramp"\nslope = 0.05')
    scenario = loads_scenario(text, source="ramp.toml")
    assert scenario.settings["leader"] == {"type": "ramp", "slope": 0.05, "start": 0.0}
    np.testing.assert_allclose(scenario.problem.leader(np.array([2.0]))[0], [0.1])
    with pytest.raises(ScenarioError, match=r"^ramp.toml: leader.slope: expected a number, got a string$"):
        loads_scenario(text.replace("slope = 0.05", 'slope = "steep"'), source="ramp.toml")


@pytest.mark.slow
def test_compare_takes_a_new_scheme_by_its_key(tmp_path):
    out = tmp_path / "cmp"
    code = cli.main(
        ["compare", "--case", "case1", "--schemes", "scheme1,surface-nussbaum", "--t1", "3", "--out", str(out)]
    )
    assert code == 0
    text = (out / "comparison.md").read_text()
    assert "surface-nussbaum" in text and "scheme1" in text
    assert list(out.glob("*.png"))


@pytest.mark.slow
def test_a_sweep_puts_a_gain_of_the_new_scheme_on_a_grid(tmp_path):
    import pandas as pd

    from mascot.studies import loads_sweep, run_sweep

    (tmp_path / "surface.toml").write_text(SCENARIO)
    sweep = loads_sweep(
        'base = "surface.toml"\nt1 = 4.0\n[grid]\n"controller.c" = [0.5, 1.0, 2.0]\n',
        source=str(tmp_path / "sweep.toml"),
    )
    outcome = run_sweep(sweep, tmp_path / "study", workers=2, progress=False)  # worker processes
    assert outcome.complete
    table = pd.read_parquet(tmp_path / "study" / "runs.parquet")
    assert sorted(table["controller.c"]) == [0.5, 1.0, 2.0]
    assert set(table["status"]) == {"success"}
