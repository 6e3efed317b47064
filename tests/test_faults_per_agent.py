"""Each follower its own actuator, and chains of faults (still piecewise linear)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mascot
from mascot._compiled import compose_pieces
from mascot.problem import Bias, DeadZone, LossOfEffectiveness, NoFault, Saturation
from mascot.problem.faults import Chain, pieces_per_agent, schedule_for
from mascot.scenario import ScenarioError, builtin_scenario, loads_scenario
from mascot.simulation._engine import pack_plant

CASE1 = builtin_scenario("case1").to_toml().split("[fault]")[0]
AFTER = builtin_scenario("case1").to_toml().split("[controller]", 1)[1]


def _with_faults(faults: str) -> str:
    return CASE1 + faults + "\n[controller]" + AFTER


def test_the_shipped_per_agent_scenario_gives_each_follower_its_fault():
    scenario = builtin_scenario("case1-per-agent-faults")
    kinds = [type(a) for a in scenario.problem.actuators]
    assert kinds == [DeadZone, DeadZone, Saturation, NoFault]
    # Follower 3 first asks for |u| > 100 at t = 0.622 s.
    result = mascot.simulate(scenario.problem, scenario.controller, t1=0.65, saveat=0.001)
    u, uf = result.u, result.uF
    dz = scenario.problem.actuators[0]
    np.testing.assert_allclose(uf[:, :2], dz(u[:, :2]), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(uf[:, 2], np.clip(u[:, 2], -100.0, 100.0), rtol=1e-13)
    np.testing.assert_array_equal(uf[:, 3], u[:, 3])
    assert np.abs(u[:, 2]).max() > 100.0  # the saturation is active


def test_tables_that_share_a_follower_chain_in_file_order():
    text = _with_faults(
        '[[fault]]\ntype = "dead_zone"\nomega = 1.5\nb_right = 0.3\nb_left = 0.1\n'
        '[[fault]]\ntype = "saturation"\nagents = [2]\nu_max = 2.0\n'
    )
    scenario = loads_scenario(text, source="chain.toml")
    actuators = scenario.problem.actuators
    assert actuators[0] is actuators[1] is actuators[3] and isinstance(actuators[0], DeadZone)
    chain = actuators[2]
    assert isinstance(chain, Chain)
    u = np.linspace(-10, 10, 2001)
    np.testing.assert_allclose(chain(u), np.clip(actuators[0](u), -2.0, 2.0), atol=1e-12)
    assert scenario.settings["fault"][1] == {"type": "saturation", "onset": 0.0, "u_max": 2.0, "agents": [2]}
    # The exact alpha-dot solve runs through the composed pieces.
    result = mascot.simulate(scenario.problem, scenario.controller, t1=0.2, saveat=0.001)
    assert result.t[-1] == pytest.approx(0.2)
    np.testing.assert_allclose(result.uF[:, 2], chain(result.u[:, 2]), atol=1e-12)


def test_a_time_varying_chain_is_composed_in_the_compiled_schedule():
    late = Saturation(u_max=1.0, onset=0.1)
    chain = Chain((DeadZone(1.5, 0.3, 0.1), late))
    agents = mascot.Agents(x0=[0.2, 0.1], v0=0.0, a1=1.0, a2=1.0)
    problem = mascot.Problem(agents, mascot.Graph.chain(2), mascot.Leader.constant(0.0), [chain, NoFault()])
    func = schedule_for(problem.actuators)
    assert func is not None and "compose_pieces" in func.__mascot_source__
    plant = pack_plant(problem)
    for t in (0.05, 0.5):
        breaks, slopes, offsets = (np.array(a) for a in (plant.act_breaks, plant.act_slopes, plant.act_offsets))
        from numba import njit

        njit(func)(t, breaks, slopes, offsets)
        b, s, o = chain.pieces(t)
        np.testing.assert_array_equal(breaks[0, : b.size], b)
        np.testing.assert_array_equal(slopes[0, : s.size], s)
        np.testing.assert_array_equal(offsets[0, : o.size], o)
        np.testing.assert_array_equal(slopes[1], 1.0)  # the constant follower keeps its pieces


@settings(max_examples=60, deadline=None)
@given(
    omega=st.floats(0.2, 3.0),
    right=st.floats(0.01, 2.0),
    left=st.floats(0.01, 2.0),
    u_max=st.floats(0.1, 5.0),
    k=st.floats(0.1, 2.0),
    b=st.floats(-1.0, 1.0),
)
def test_a_composition_of_pieces_is_the_composition_of_maps(omega, right, left, u_max, k, b):
    stages = (DeadZone(omega, right, left), LossOfEffectiveness(k), Bias(b), Saturation(u_max))
    chain = Chain(stages)
    u = np.linspace(-20, 20, 4001)
    expected = u
    for stage in stages:
        expected = stage(expected)
    np.testing.assert_allclose(chain(u), expected, atol=1e-9)
    breaks, _, _ = chain.pieces()
    finite = breaks[np.isfinite(breaks)]
    assert np.all(np.diff(finite) > 0)  # strictly increasing, no repeated break


def test_padding_keeps_every_follower_map():
    actuators = [NoFault(), DeadZone(1.5, 0.3, 0.1), Saturation(2.0)]
    breaks, slopes, offsets = pieces_per_agent(actuators)
    assert breaks.shape == (3, 2) and slopes.shape == (3, 3)
    assert np.all(np.isinf(breaks[0]))
    u = np.linspace(-5, 5, 101)
    for i, a in enumerate(actuators):
        piece = np.searchsorted(breaks[i], u, side="right")
        np.testing.assert_allclose(slopes[i, piece] * u + offsets[i, piece], a(u), atol=1e-13)


def test_compose_pieces_drops_a_break_hidden_by_a_flat_piece():
    # Saturation after a dead-zone: inside the dead band uF = 0 never reaches +-u_max.
    dz, sat = DeadZone(1.0, 1.0, 1.0), Saturation(0.5)
    b1, s1, o1 = dz.pieces()
    b2, s2, o2 = sat.pieces()
    size = b1.size + (b1.size + 1) * b2.size
    out = np.empty(size), np.empty(size + 1), np.empty(size + 1)
    compose_pieces(b1, s1, o1, b2, s2, o2, *out)
    np.testing.assert_allclose(out[0][np.isfinite(out[0])], [-1.5, -1.0, 1.0, 1.5])


@pytest.mark.parametrize(
    ("faults", "message"),
    [
        (
            '[[fault]]\ntype = "saturation"\nagents = [4]\nu_max = 1.0\n',
            r"fault\[0\]\.agents\[0\]: follower 4 does not",
        ),
        ('[[fault]]\ntype = "saturation"\nagents = []\nu_max = 1.0\n', r"fault\[0\]\.agents: expected a non-empty"),
        ('[[fault]]\ntype = "saturation"\nagents = [1, 1]\nu_max = 1.0\n', r"fault\[0\]\.agents: lists a follower"),
        ('[[fault]]\ntype = "saturaton"\nu_max = 1.0\n', r"fault\[0\]\.type: unknown option 'saturaton'; did you"),
        ('[fault]\ntype = "saturation"\nagents = [1]\nu_max = 1.0\n', r"fault\.agents: unknown key"),
        ("fault = []\n", r"fault: expected a table or a non-empty array of tables"),
    ],
)
def test_bad_per_agent_faults_are_named(faults, message):
    text = _with_faults(faults) if not faults.startswith("fault =") else faults + _with_faults("")
    with pytest.raises(ScenarioError, match=message):
        loads_scenario(text, source="faults.toml")


def test_problem_checks_its_actuator_list():
    agents = mascot.Agents(x0=[0.2, 0.1], v0=0.0, a1=1.0, a2=1.0)
    graph, leader = mascot.Graph.chain(2), mascot.Leader.constant(0.0)
    with pytest.raises(ValueError, match=r"^actuator: expected one actuator per follower \(2\), got 1$"):
        mascot.Problem(agents, graph, leader, [NoFault()])
    with pytest.raises(TypeError, match=r"^actuator\[1\]: expected an Actuator, got str$"):
        mascot.Problem(agents, graph, leader, [NoFault(), "dead zone"])


def test_a_fault_sweep_key_needs_one_shared_fault():
    problem = builtin_scenario("case1-per-agent-faults").problem
    with pytest.raises(ValueError, match=r"need one fault for every follower"):
        mascot.simulate_batch(problem, mascot.paper_controller(), [{"fault.omega": 1.0}], t1=0.1)


def test_a_fault_that_is_not_piecewise_linear_needs_the_filtered_alpha_dot():
    faults = '[[fault]]\ntype = "smooth_saturation"\nagents = [2]\nu_max = 50.0\n'
    text = _with_faults(faults)
    with pytest.raises(ScenarioError, match=r"^smooth.toml: controller.alpha_dot: the exact alpha' of eq. \(39\) is "
                       r"solved through piecewise-linear faults; follower 3's SmoothSaturation is not one; use "
                       r"alpha_dot = 'filtered'$"):  # fmt: skip
        loads_scenario(text, source="smooth.toml")
    scenario = loads_scenario(text.replace('alpha_dot = "exact"', 'alpha_dot = "filtered"'), source="smooth.toml")
    kinds = [type(a).__name__ for a in scenario.problem.actuators]
    assert kinds == ["NoFault", "NoFault", "SmoothSaturation", "NoFault"]
    result = mascot.simulate(scenario.problem, scenario.controller, t1=1.0, saveat=0.001)
    assert result.success
    np.testing.assert_allclose(result.uF[:, 2], 50.0 * np.tanh(result.u[:, 2] / 50.0), rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(result.uF[:, [0, 1, 3]], result.u[:, [0, 1, 3]])


def test_a_nonlinear_fault_is_constant_and_stays_out_of_chains():
    from mascot.problem.faults import SmoothSaturation

    with pytest.raises(ValueError, match=r"^stages\[1\]: a chain composes piecewise-linear faults"):
        Chain((DeadZone(1.5, 0.3, 0.1), SmoothSaturation(2.0)))
    with pytest.raises(ValueError, match=r"^u_max: must be > 0"):
        SmoothSaturation(0.0)
    with pytest.raises(ValueError, match=r"^onset: a SmoothSaturation has no onset"):
        SmoothSaturation(2.0, onset=1.0)
    np.testing.assert_allclose(SmoothSaturation(2.0)([-100.0, 0.0, 1.0]), [-2.0, 0.0, 2.0 * np.tanh(0.5)])
