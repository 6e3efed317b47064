"""Safe expressions, and the fault family with onset times and time-varying parameters."""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mascot
from mascot.analysis import max_error_after
from mascot.problem import Bias, DeadZone, ExpressionError, LossOfEffectiveness, Saturation, compile_expression

X = np.linspace(-2.0, 2.0, 9)
V = np.linspace(1.0, -1.0, 9)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("x*exp(-1.5*x)", X * np.exp(-1.5 * X)),
        ("0.3*sin(x)*cos(v)", 0.3 * np.sin(X) * np.cos(V)),
        ("-v/21.0 - 0.3*v**3/21.0", -V / 21.0 - 0.3 * V**3 / 21.0),
        ("maximum(x, v) - minimum(x, 0)", np.maximum(X, V) - np.minimum(X, 0)),
        (
            "abs(x)**0.5 + sqrt(abs(v)) + tanh(x) % 1 + pi - e",
            np.abs(X) ** 0.5 + np.sqrt(np.abs(V)) + np.tanh(X) % 1 + np.pi - np.e,
        ),
    ],
)
def test_expressions_compute_what_they_say(text, expected):
    np.testing.assert_allclose(compile_expression(text, ("x", "v"))(X, V), expected, rtol=1e-14)


def test_parameters_and_per_agent_expressions():
    f = compile_expression("k*x + c", ("x", "v"), {"k": [1.0, 2.0], "c": 0.5})
    np.testing.assert_allclose(f(np.array([1.0, 1.0]), np.zeros(2)), [1.5, 2.5])
    g = compile_expression(["x", "k*v"], ("x", "v"), {"k": [3.0, 4.0]}, n=2)
    np.testing.assert_allclose(g(np.array([1.0, 2.0]), np.array([1.0, 1.0])), [1.0, 4.0])
    with pytest.raises(ExpressionError, match=r"parameter name 'sin' is reserved"):
        compile_expression("x", ("x", "v"), {"sin": 1.0})
    with pytest.raises(ExpressionError, match=r"^\[1\]: unknown name 'q'"):
        compile_expression(["x", "q"], ("x", "v"), n=2)


def test_huge_integer_powers_are_computed_in_floats():
    f = compile_expression("9**9**9 + x", ("x", "v"))
    assert "9.0" in f.source
    with np.errstate(over="ignore"), pytest.raises(OverflowError):
        f(X, V)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.sampled_from(["sin", "cos", "tanh", "exp", "abs", "arctan"]), min_size=1, max_size=4),
    st.floats(-3, 3),
)
def test_nested_functions_match_numpy(names, scale):
    text = "x"
    expected = X.copy()
    for name in names:
        text = f"{name}({scale!r}*{text})"
        expected = getattr(np, {"abs": "abs"}.get(name, name))(scale * expected)
    np.testing.assert_allclose(compile_expression(text, ("x", "v"))(X, V), expected, rtol=1e-13, atol=1e-300)


def test_fault_pieces():
    np.testing.assert_allclose(Saturation(2.0)([-5.0, 0.5, 5.0]), [-2.0, 0.5, 2.0])
    np.testing.assert_allclose(LossOfEffectiveness(0.4)([-1.0, 2.0]), [-0.4, 0.8])
    np.testing.assert_allclose(Bias(0.2)([-1.0, 2.0]), [-0.8, 2.2])
    late = Bias(0.2, onset=3.0)
    np.testing.assert_allclose([late(1.0, t=2.9), late(1.0, t=3.0)], [1.0, 1.2])
    tv = DeadZone(compile_expression("1.5 + 0.5*sin(t)", ("t",)), 0.3, 0.1)
    np.testing.assert_allclose(tv(1.0, t=np.pi / 2), 2.0 * 0.7)
    assert tv.time_varying and not DeadZone(1.5, 0.3, 0.1).time_varying
    assert DeadZone(1.5, 0.3, 0.1).schedule() is None
    with pytest.raises(ValueError, match=r"^u_max: must be > 0"):
        Saturation(0.0)
    with pytest.raises(ValueError, match=r"^k: must be finite and > 0 for all t"):
        LossOfEffectiveness(compile_expression("1 - t", ("t",)))


@pytest.mark.parametrize(
    "actuator",
    [
        DeadZone(
            compile_expression("1.5 + 0.5*sin(t)", ("t",)),
            0.3,
            compile_expression("0.1 + 0.05*cos(t)", ("t",)),
            onset=1.0,
        ),
        # Each schedule is a plant module of its own (about 15 s of compile): one in the default tier.
        pytest.param(
            LossOfEffectiveness(compile_expression("1 - 0.5*exp(-0.5*t)", ("t",)), onset=0.5), marks=pytest.mark.slow
        ),
        pytest.param(Bias(compile_expression("0.1*sin(2*t)", ("t",))), marks=pytest.mark.slow),
        pytest.param(Saturation(100.0, onset=0.2), marks=pytest.mark.slow),
    ],
    ids=["tv-dead-zone", "loss-of-effectiveness", "bias", "saturation"],
)
def test_compiled_fault_schedule_matches_the_python_actuator(actuator):
    problem = replace(mascot.case1(), actuator=actuator)
    r = mascot.simulate(problem, mascot.paper_controller(), t1=3.0, saveat=0.05)
    expected = np.stack([actuator(r.u[k], t=t) for k, t in enumerate(r.t)])
    np.testing.assert_allclose(r.uF, expected, rtol=1e-12, atol=1e-12)
    assert r.stats["cached_on_disk"]


@pytest.mark.slow
def test_time_varying_dead_zone_tracks():
    dz = DeadZone(compile_expression("1.5 + 0.5*sin(t)", ("t",)), 0.3, 0.1, onset=2.0)
    r = mascot.simulate(replace(mascot.case1(), actuator=dz), mascot.paper_controller(), t1=30.0, saveat=0.05)
    assert r.success and np.all(max_error_after(r, t_start=10.0) < 0.02)


def test_time_varying_fault_parameters_are_checked_every_millisecond_of_the_horizon():
    from dataclasses import replace

    from mascot.problem import compile_expression

    # Negative for 0.1 s in every 0.2 s: sampled every 0.1 s on [0, 100] s it looked positive.
    with pytest.raises(ValueError, match=r"omega: must be finite and > 0 for all t"):
        mascot.DeadZone(omega=compile_expression("1 + 2*sin(31.4159*t)", ("t",)), b_right=0.3, b_left=0.1)
    # Positive on [0, 100] s, zero at t = 300 s: refused by the solve that would reach it.
    late = mascot.DeadZone(omega=compile_expression("1.5 - t/200", ("t",)), b_right=0.3, b_left=0.1)
    problem = replace(mascot.case1(), actuator=late)
    with pytest.raises(ValueError, match=r"^fault: omega: .* is 0 at t = 300 .*every 1 ms of the horizon"):
        mascot.simulate(problem, mascot.paper_controller(), t1=400.0, saveat=1.0)
