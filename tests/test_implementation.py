"""Digital, networked controllers: sample-and-hold, sensors, quantisers, links, event triggers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import mascot
from mascot.cases import paper
from mascot.scenario import ScenarioError, builtin_scenario, loads_scenario
from mascot.simulation._sampled import normal01, quantise, uniform01
from mascot.simulation.implementation import Implementation, Link
from mascot.studies import load_sweep, read_table, run_sweep

FILTERED = mascot.Scheme1(alpha_dot="filtered")
# Short horizons: Case 1's transient is well resolved and every run below succeeds.
T1 = 0.2
TIGHT = mascot.SolverOptions(rtol=1e-10, atol=1e-12)


@pytest.fixture(scope="module")
def case1():
    return paper.case1()


@pytest.fixture(scope="module")
def plain(case1):
    """The plain sampled run everything else is compared with."""
    return mascot.simulate(case1, FILTERED, t1=T1, implementation=Implementation(sample_period=1e-4))


@pytest.mark.slow
def test_hold_converges_to_the_continuous_run_at_least_linearly(case1):
    reference = mascot.simulate(case1, FILTERED, t1=T1, solver=TIGHT)
    errors = []
    for period in (2e-4, 1e-4, 5e-5):
        run = mascot.simulate(
            case1, FILTERED, t1=T1, solver=TIGHT, implementation=Implementation(period, discretisation="hold")
        )
        assert run.status == "success"
        errors.append(np.abs(run.states - reference.states).max())
    # Halving T at least halves the error (first order), up to 10 %.
    assert errors[1] <= 0.55 * errors[0]
    assert errors[2] <= 0.55 * errors[1]
    assert errors[2] < 0.02


def test_ideal_settings_give_exactly_the_plain_sampled_run(case1, plain):
    impl = Implementation(
        sample_period=1e-4, noise_x=0.0, noise_v=0.0, delay=0.0, loss=0.0, trigger="event", trigger_c0=0.0, seed=5
    )
    run = mascot.simulate(case1, FILTERED, t1=T1, implementation=impl)
    for name in plain.signals:
        np.testing.assert_array_equal(run.signals[name], plain.signals[name], err_msg=name)
    np.testing.assert_array_equal(run.states, plain.states)
    # A zero threshold broadcasts at every sample.
    assert run.sampled.sent.all()
    assert np.all(run.sampled.transmissions == run.stats["samples"])
    assert run.stats["samples"] == round(T1 / 1e-4)


def test_u_is_held_between_samples(plain):
    # Output step 0.01 s is 100 samples: every saved u equals the command issued at its last sample.
    assert plain.sampled.period == 1e-4
    assert np.all(np.isfinite(plain.u))
    k = np.floor(plain.t / 1e-4 + 1e-9).astype(int)
    assert np.all(plain.sampled.sample_times[np.minimum(k, plain.stats["samples"] - 1)] <= plain.t + 1e-12)
    # No noise: measured = true where an output time is a sample instant (every 0.01 s here, but
    # not t1: the last sample is at t1 - T).
    np.testing.assert_allclose(plain.x_measured[:-1], plain.x[:-1], rtol=0, atol=1e-12)
    assert not np.allclose(plain.x_measured[-1], plain.x[-1], rtol=0, atol=1e-12)


def test_delayed_leader_is_the_analytic_delayed_signal(case1):
    period, samples = 1e-3, 7
    impl = Implementation(sample_period=period, delay=samples * period)
    run = mascot.simulate(case1, FILTERED, t1=T1, saveat=period, implementation=impl)
    xd_received = run.sampled.received["x_d"]
    t_k = run.t
    expected = np.asarray(case1.leader(np.maximum(t_k - samples * period, 0.0))[0])
    # Every output time but t1 is a sample instant (the last sample is at t1 - T).
    np.testing.assert_allclose(xd_received[:-1, 0], expected[:-1], rtol=0, atol=1e-12)


def test_measured_loss_rate_is_within_a_binomial_interval(case1):
    p = 0.3
    run = mascot.simulate(case1, FILTERED, t1=T1, implementation=Implementation(sample_period=1e-4, loss=p, seed=11))
    assert run.status == "success"
    s = run.sampled
    # 3 edges and 4 leader links, every message due (no delay, periodic): 7 x 2,000 messages.
    assert int(s.messages_due.sum()) == 7 * run.stats["samples"]
    sigma = math.sqrt(p * (1 - p) / s.messages_due.sum())
    assert abs(s.loss_rate() - p) < 2.576 * sigma  # the binomial 99 % interval
    assert s.messages_arrived.min() > 0 and np.all(s.messages_arrived < s.messages_due)


def test_noise_is_seeded(case1):
    def run(seed):
        impl = Implementation(sample_period=1e-4, noise_x=1e-3, noise_v=1e-3, seed=seed)
        return mascot.simulate(case1, FILTERED, t1=0.05, implementation=impl)

    a, b, c = run(1), run(1), run(2)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.x_measured, b.x_measured)
    assert not np.array_equal(a.x_measured, c.x_measured)
    noise = a.x_measured - a.x
    assert 0.5e-3 < noise[1:].std() < 2e-3


def test_event_trigger_saves_transmissions(case1, plain):
    impl = Implementation(sample_period=1e-4, trigger="event", trigger_c0=1e-3)
    run = mascot.simulate(case1, FILTERED, t1=T1, implementation=impl)
    assert run.status == "success"
    assert run.sampled.transmissions.sum() < plain.sampled.transmissions.sum()
    gaps = run.sampled.inter_event_times(0)
    assert gaps.size == run.sampled.transmissions[0] - 1 and np.all(gaps >= 1e-4 - 1e-15)


def test_rate_limit_and_control_quantiser(case1):
    impl = Implementation(sample_period=1e-4, rate_limit=1000.0, quantise_u=0.5)
    run = mascot.simulate(case1, FILTERED, t1=0.05, saveat=1e-4, implementation=impl)
    steps = np.abs(np.diff(run.u, axis=0))
    # One output step per sample: the held u moves by at most r T plus one quantisation step.
    assert steps.max() <= 1000.0 * 1e-4 + 0.5 + 1e-9
    np.testing.assert_allclose(run.u / 0.5, np.round(run.u / 0.5), atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"sample_period": -1e-3}, r"^sample_period: must be >= 0"),
        ({"sample_period": 1e-3, "loss": 1.0}, r"^loss: a probability in \[0, 1\)"),
        ({"sample_period": 1e-3, "noise_x": -0.1}, r"^noise_x: every entry must be >= 0"),
        ({"sample_period": 1e-3, "quantise_u": 2.0, "control_quantiser": "log"}, r"^quantise_u: .* density"),
        ({"sample_period": 1e-3, "trigger": "sometimes"}, r"^trigger: unknown option 'sometimes'"),
    ],
)
def test_bad_settings_get_one_line_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Implementation(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "controller", "message"),
    [
        ({"sample_period": 1.0}, FILTERED, r"^implementation.sample_period: 1 s is longer than the horizon"),
        ({"sample_period": 1e-3, "delay": 2.5e-3}, FILTERED, r"nearest allowed are 0.002 s and 0.003 s$"),
        ({"noise_x": 0.1}, FILTERED, r"^implementation.sample_period: noise_x act at the sample instants"),
        ({"sample_period": 1e-3}, mascot.Scheme1(), r"^controller.alpha_dot: 'exact' .* 'filtered' or 'difference'$"),
        ({}, mascot.Scheme1(alpha_dot="difference"), r"^controller.alpha_dot: 'difference' is"),
        ({"sample_period": 1e-3, "links": (Link(0, 3),)}, FILTERED, r"does not receive from follower 3"),
    ],
)
def test_bad_combinations_are_refused_before_solving(case1, kwargs, controller, message):
    with pytest.raises(ValueError, match=message):
        mascot.simulate(case1, controller, t1=0.5, implementation=Implementation(**kwargs))


def test_difference_is_the_backward_difference(case1):
    impl = Implementation(sample_period=1e-4)
    run = mascot.simulate(case1, mascot.Scheme1(alpha_dot="difference"), t1=0.02, saveat=1e-4, implementation=impl)
    assert run.status == "success"
    # alpha_dot at sample k = (alpha_k - alpha_(k-1)) / T, up to the rounding of alpha_f + T (alpha - alpha_f)/T.
    # (The last output time, t1, holds the last sample's values.)
    diff = (run.alpha[2:-1] - run.alpha[1:-2]) / 1e-4
    np.testing.assert_allclose(run.alpha_dot[2:-1], diff, rtol=1e-6, atol=1e-6 * np.abs(diff).max())


def test_per_link_settings_and_netcdf(case1, tmp_path):
    impl = Implementation(sample_period=1e-3, links=(Link(1, 0, delay=5e-3), Link(0, "leader", loss=0.5)))
    run = mascot.simulate(case1, FILTERED, t1=0.1, saveat=1e-3, implementation=impl)
    edges = [tuple(e) for e in run.sampled.edges]
    e = edges.index((1, 0))
    np.testing.assert_array_equal(run.sampled.received["x"][10:-1, e], run.x_measured[5:-6, 0])
    ds = run.to_xarray()
    assert ds["received_x"].dims == ("time", "edge") and int(ds["transmissions"].sum()) == 4 * 100
    path = run.to_netcdf(tmp_path / "run.nc")
    assert path.stat().st_size > 0


def test_scenario_section_and_sweep_keys(tmp_path):
    text = builtin_scenario("case1").to_toml()
    text = text.replace('alpha_dot = "exact"', 'alpha_dot = "filtered"')
    text += "\n[implementation]\nsample_period = 1e-4\ndelay = 2e-4\n"
    text += '\n[[implementation.link]]\nreceiver = 0\nsender = "leader"\nloss = 0.2\n'
    scenario = loads_scenario(text)
    assert scenario.implementation.delay == 2e-4 and scenario.implementation.links[0].sender == "leader"
    again = loads_scenario(scenario.to_toml())
    assert again.implementation == scenario.implementation
    bad = text.replace("delay = 2e-4", "delay = 2.5e-4")
    with pytest.raises(ScenarioError, match=r"implementation.delay: 0.00025 s is not a whole number"):
        loads_scenario(bad)
    (tmp_path / "base.toml").write_text(text.replace("t1 = 30.0", "t1 = 0.05"))
    (tmp_path / "sweep.toml").write_text(
        'name = "t"\nbase = "base.toml"\n[grid]\n"implementation.sample_period" = [1e-4, 5e-5]\n'
    )
    outcome = run_sweep(load_sweep(tmp_path / "sweep.toml"), tmp_path / "out", workers=1, progress=False)
    assert outcome.complete
    frame = read_table(tmp_path / "out")
    assert list(frame["samples"]) == [500, 1000]
    assert list(frame["implementation.sample_period"]) == [1e-4, 5e-5]


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e6, 1e6, allow_nan=False, allow_subnormal=False), st.floats(0.05, 0.95))
def test_log_quantiser_sector_bound(value, density):
    if 0 < abs(value) < 1e-300:
        assert quantise(value, 1, density) == 0.0  # below every normal level
        return
    q = quantise(value, 1, density)
    delta = (1 - density) / (1 + density)
    assert abs(q - value) <= delta * abs(value) * (1 + 1e-12)
    if value != 0:
        level = math.log(abs(q)) / math.log(density)
        assert abs(level - round(level)) < 1e-6


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e3, 1e3, allow_nan=False), st.floats(1e-3, 10.0))
def test_uniform_quantiser_error(value, step):
    assert abs(quantise(value, 0, step) - value) <= step / 2 * (1 + 1e-12)


def test_generator_is_uniform_and_normal():
    u = np.array([uniform01(3, 1, k, 0) for k in range(20000)])
    assert abs(u.mean() - 0.5) < 0.01 and u.min() >= 0 and u.max() < 1
    z = np.array([normal01(3, 1, k, 0) for k in range(20000)])
    assert abs(z.mean()) < 0.03 and abs(z.std() - 1) < 0.03


def test_margins_study_writes_its_table_and_figure(tmp_path):
    from mascot.studies.margins import MarginSettings, run_margins

    settings = MarginSettings(
        cases=("case1",), gains=("reduced",), t1=4.0, settle=3.0, periods=(1e-3, 0.1), noises=(1e-4,), delays=(2,),
        losses=(0.1,), thresholds=(1e-3,),
    )  # fmt: skip
    out = run_margins(tmp_path / "m", settings, progress=None)
    text = (out / "margins.md").read_text()
    assert (out / "margins.png").stat().st_size > 10_000
    lines = [line for line in text.splitlines() if line.startswith("| case1")]
    # continuous, two periods, one noise, one delay, one loss, periodic and one threshold.
    assert len(lines) == 8
    assert "| case1 | reduced | sample_period | 0.001 | bounded |" in text
    # At T = 0.1 s the held input lets follower 2 run away before t = 4 s.
    row = next(line for line in lines if "| sample_period | 0.1 |" in line)
    assert row.split("|")[5].strip() in ("escaped", "step_too_small", "diverged")


def test_margins_command_rejects_an_unknown_case(capsys):
    from mascot.cli import main

    with pytest.raises(SystemExit):
        main(["margins", "--out", "x", "--cases", "case9"])
    assert "unknown case 'case9'" in capsys.readouterr().err


@settings(max_examples=300, deadline=None)
@given(
    st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False),
    st.floats(1e-300, 1e300, allow_nan=False, allow_infinity=False),
)
@example(1e7, 1e-12)  # |value| / step past 2**63: the int64 floor used to wrap (u flipped sign)
@example(0.3, 1e-20)
@example(1e10, 1e-300)  # value / step overflows to inf
def test_uniform_quantiser_keeps_the_sign_and_the_bound_at_any_scale(value, step):
    q = quantise(value, 0, step)
    assert math.isfinite(q)
    assert q == 0.0 or (q > 0) == (value > 0)
    assert abs(q - value) <= step / 2 * (1 + 1e-12) + 4e-16 * abs(value)


def test_a_sample_record_or_delay_buffer_too_large_is_refused_before_it_is_built(case1):
    impl = Implementation(sample_period=1e-12)
    with pytest.raises(ValueError, match=r"^implementation\.sample_period: .* samples of 4 followers .* GiB; the"):
        impl.check(case1, 0.0, 30.0)
    impl = Implementation(sample_period=1e-9, delay=1e4)
    with pytest.raises(ValueError, match=r"^implementation\.delay: delay buffers .* samples deep would hold .* GiB"):
        impl.check(case1, 0.0, 1e-6)
