"""Follower-by-follower solves (``simulate_by_follower``, sweeps with ``solve = "by_follower"``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import mascot
from mascot.analysis.studies import row_outcome
from mascot.cases import fixed_gain_controller
from mascot.pipeline import simulate_batch, simulate_by_follower
from mascot.simulation.byfollower import follower_order, sharing_groups
from mascot.studies import SweepError, builtin_sweep, loads_sweep, read_table, run_sweep

from .test_multirate import network

TIGHT = mascot.SolverOptions(method="DOP853", rtol=1e-8, atol=1e-11)
STUDY = builtin_sweep("directions-case1")
# Patterns of the direction study: ++++/++++ (tracks), ++++/---+ (tracks after a large transient),
# -+++/+--- (bounded), +++-/++++ (follower 4 escapes) and ++-+/++++ (follower 3 escapes).
PATTERNS = (0, 14, 135, 16, 32)


def test_follower_order_puts_everyone_heard_first_and_names_a_cycle():
    assert follower_order(mascot.case1()) == [0, 1, 2, 3]
    tree = replace(mascot.case1(), graph=mascot.Graph.from_edges(4, [(0, 3), (3, 1), (1, 2)], leader=(0,)))
    order = follower_order(tree)
    assert order.index(0) < order.index(3) < order.index(1) < order.index(2)
    ring = replace(mascot.case1(), graph=mascot.Graph.from_edges(4, [(0, 1), (1, 2), (2, 1), (2, 3)], leader=(0,)))
    with pytest.raises(ValueError, match=r"solver.by_follower: the followers' graph has a cycle through followers"):
        follower_order(ring)


def test_runs_share_the_solves_upstream_of_what_they_change():
    # L -> 1 -> 2 -> {3, 4}: the runs with the same signs of followers 1 and 2 form one group.
    groups = sharing_groups(mascot.case1(), STUDY.variations)
    assert len(groups) == 16 and sorted(len(g) for g in groups) == [16] * 16
    assert groups[0] == [0, 1, 2, 3, 16, 17, 18, 19, 32, 33, 34, 35, 48, 49, 50, 51]
    chunks = STUDY.chunks()
    assert sorted(r for chunk in chunks for r in chunk) == list(range(256)) and len(chunks) == 16


@pytest.fixture(scope="module")
def both():
    problem, controller = mascot.case1(), mascot.paper_controller()
    variations = [STUDY.variations[k] for k in PATTERNS]
    run = {"t1": 12.0, "solver": TIGHT}
    split = simulate_by_follower(problem, controller, variations, keep_results=True, **run)
    whole = simulate_batch(problem, controller, variations, keep_results=True, **run)
    return split, whole


def test_by_follower_runs_agree_with_the_whole_network_solve(both):
    split, whole = both
    for a, b in zip(split.rows, whole.rows, strict=True):
        assert a["status"] == b["status"] and a["failing_agent"] == b["failing_agent"]
        assert row_outcome(a) == row_outcome(b)
        assert a["t_final"] == pytest.approx(b["t_final"], rel=1e-4)
        assert a["iae"] == pytest.approx(b["iae"], rel=1e-4)
        assert a["ise"] == pytest.approx(b["ise"], rel=1e-4)
        if a["status"] == "success":
            assert a["max_abs_dx_after_10s"] == pytest.approx(b["max_abs_dx_after_10s"], rel=1e-4)
            # Maxima over each solve's own step ends: |u| peaks sharply in the fast start, where
            # the two step sequences sample it 0.3 % apart (run 0: 37,489 against 37,394).
            assert a["peak_abs_u"] == pytest.approx(b["peak_abs_u"], rel=1e-2)
            # Trapezoidal sums over each solve's own steps (fewer by follower): u^2 peaks at 1e9-1e10.
            assert a["control_energy"] == pytest.approx(b["control_energy"], rel=1e-2)
    # The escapes are named for the same follower; 4 and 3 escape at about 1.8 s.
    assert [r["failing_agent"] for r in split.rows] == [0, 0, 0, 4, 3]


def test_by_follower_saved_states_match_the_whole_network_solve(both):
    split, whole = both
    for a, b in zip(split.results, whole.results, strict=True):
        assert a.t.size == b.t.size
        # Every follower is saved up to the run's stop (the others solved again to that time).
        assert np.all(np.isfinite(a.x)) and np.all(np.isfinite(a.v))
        if a.success:
            # Other steps. Run 14's passage near a singular alpha-dot at 2 s amplifies local errors:
            # both solves are 7e-4 from an rtol 1e-10 one at t = 2.03 s, 2e-4 from each other.
            np.testing.assert_allclose(a.x, b.x, atol=1e-3)
    # Runs 0 and 14 differ in the signs of followers 1-3's a_i2, 16 from 0 in follower 4's a_41:
    # followers 1-3 of runs 0 and 16 come from the same solves (bit for bit, up to 16's stop).
    first, escaping = split.results[0], split.results[3]
    stop = escaping.t.size
    np.testing.assert_array_equal(first.x[:stop, :3], escaping.x[:, :3])


def test_by_follower_needs_fewer_follower_evaluations_in_a_group():
    problem, controller = mascot.case1(), mascot.paper_controller()
    group = [STUDY.variations[k] for k in sharing_groups(problem, STUDY.variations)[5]]
    solver = mascot.SolverOptions(rtol=1e-6, atol=1e-9)
    split = simulate_by_follower(problem, controller, group, t1=5.0, solver=solver)
    whole = simulate_batch(problem, controller, group, t1=5.0, solver=solver)
    assert [r["status"] for r in split.rows] == [r["status"] for r in whole.rows]
    # nfev of a by-follower row counts the follower evaluations of its solves, shared ones in
    # every run; a whole-network evaluation is four follower evaluations.
    assert sum(r["nfev"] for r in split.rows) < 4 * sum(r["nfev"] for r in whole.rows)


def test_by_follower_on_a_random_tree_agrees_with_the_whole_network():
    problem, controller = network(10, mascot.Graph.random_tree(10, seed=3)), mascot.paper_controller()
    variations = [{}, {"agents.a2": [2.0] * 9 + [-2.0]}]
    solver = mascot.SolverOptions(rtol=1e-8, atol=1e-11)
    split = simulate_by_follower(problem, controller, variations, t1=3.0, solver=solver, keep_results=True)
    whole = simulate_batch(problem, controller, variations, t1=3.0, solver=solver, keep_results=True)
    for a, b in zip(split.results, whole.results, strict=True):
        assert a.status == b.status == "success"
        np.testing.assert_allclose(a.x[-1], b.x[-1], atol=1e-5)


def test_by_follower_refuses_what_it_does_not_do():
    problem, controller = mascot.case1(), mascot.paper_controller()
    with pytest.raises(ValueError, match="solver.multirate"):
        simulate_by_follower(problem, controller, [{}], t1=1.0, solver=mascot.SolverOptions(multirate=True))
    with pytest.raises(ValueError, match="controller.alpha_dot: 'exact'"):
        digital = mascot.Implementation(sample_period=0.01)
        simulate_by_follower(problem, controller, [{}], t1=1.0, implementation=digital)
    with pytest.raises(TypeError, match="implementation: expected an Implementation"):
        simulate_by_follower(problem, controller, [{}], t1=1.0, implementation={"sample_period": 0.01})


def _digital_pair(implementation, variations, t1, solver=None):
    """The same digital runs solved whole and follower by follower (Case 1, known-direction
    baseline with the filtered alpha-dot: it tracks under sampling at 1 ms)."""
    problem = mascot.case1()
    controller = replace(fixed_gain_controller(), alpha_dot="filtered")
    options = dict(t1=t1, implementation=implementation, keep_results=True, solver=solver)
    whole = simulate_batch(problem, controller, variations, **options)
    split = simulate_by_follower(problem, controller, variations, **options)
    return whole.results, split.results


def test_by_follower_digital_runs_agree_with_the_whole_network_sample_for_sample():
    # Noise, event-triggered broadcasts, a link delay of two samples and 10 % losses: each follower
    # solved alone takes the same samples, measures the same values and sends at the same samples.
    impl = mascot.Implementation(sample_period=1e-3, noise_x=1e-4, trigger="event", trigger_c0=1e-4, delay=2e-3,
                                 loss=0.1, seed=3)  # fmt: skip
    solver = mascot.SolverOptions(method="DOP853", rtol=1e-10, atol=1e-12)
    whole, split = _digital_pair(impl, [{}, {"controller.rho1": 40.0}], 1.0, solver)
    for a, b in zip(whole, split, strict=True):
        assert a.status == b.status == "success"
        assert b.attrs["solve"] == "by_follower" and b.attrs["implementation_sample_period"] == 1e-3
        np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-10)
        np.testing.assert_allclose(b["u"], a["u"], rtol=0, atol=1e-8)
        np.testing.assert_allclose(b["x_measured"], a["x_measured"], rtol=0, atol=1e-10)
        np.testing.assert_array_equal(b.sampled.sent, a.sampled.sent)
        np.testing.assert_array_equal(b.sampled.messages_arrived, a.sampled.messages_arrived)
        np.testing.assert_allclose(b.sampled.received["x"], a.sampled.received["x"], rtol=0, atol=1e-10)
        assert b.stats["samples"] == a.stats["samples"] == 1000
        assert b.stats["transmissions"] == a.stats["transmissions"] < 4000  # events: not every sample
        np.testing.assert_allclose(b.extrema.peak["u"], a.extrema.peak["u"], rtol=1e-8)


def test_a_digital_run_that_escapes_stops_by_follower_where_the_whole_network_does():
    # Scheme 1 with the filtered alpha-dot, sampled at 0.1 ms: follower 4 escapes at about 0.254 s.
    problem, controller = mascot.case1(), mascot.Scheme1(alpha_dot="filtered")
    impl = mascot.Implementation(sample_period=1e-4)
    whole = simulate_batch(problem, controller, [{}], t1=3.0, implementation=impl, keep_results=True).results[0]
    split = simulate_by_follower(problem, controller, [{}], t1=3.0, implementation=impl, keep_results=True)
    alone = split.results[0]
    assert whole.status == alone.status == "escaped"
    assert alone.stats["failing_agent"] == whole.stats["failing_agent"] == 4
    assert abs(alone.stats["t_final"] - whole.stats["t_final"]) < 1e-3
    assert alone.t.size == whole.t.size and alone.stats["samples"] == whole.stats["samples"]
    np.testing.assert_allclose(alone.x, whole.x, rtol=1e-6, atol=1e-9)
    assert split.rows[0]["failing_agent"] == 4


SMALL = """
name = "small"
base = "case1"
directions = "a2"
chunk_size = 3
t1 = 2.0
method = "DOP853"
rtol = 1e-8
atol = 1e-11
verify = "all"
"""


@pytest.mark.slow
def test_a_sweep_solved_by_follower_gives_the_classes_of_the_whole_network_solve(tmp_path):
    split = loads_sweep(SMALL + 'solve = "by_follower"\n')
    whole = loads_sweep(SMALL)
    assert split.fingerprint != whole.fingerprint and "by_follower" in split.solver_line
    # Groups of 4 runs (followers 1 and 2's signs), packed into chunks of at least 3.
    assert [len(c) for c in split.chunks()] == [4, 4, 4, 4]
    assert run_sweep(split, tmp_path / "a", workers=1, progress=False).complete
    assert run_sweep(whole, tmp_path / "b", workers=1, progress=False).complete
    a, b = read_table(tmp_path / "a"), read_table(tmp_path / "b")
    assert list(a["run"]) == list(range(16))
    assert list(a["outcome"]) == list(b["outcome"]) and a["converged"].all()
    np.testing.assert_allclose(a["iae"], b["iae"], rtol=1e-4)


def test_sweep_files_check_the_solve_setting():
    with pytest.raises(SweepError, match=r"solve: unknown option 'follower'"):
        loads_sweep(SMALL + 'solve = "follower"\n')
    assert loads_sweep('base = "case1-digital"\nsolve = "by_follower"\n').by_follower


def test_a_run_is_the_same_alone_or_in_a_group_whatever_its_checkpoints(monkeypatch):
    # A solve depends only on what its follower hears (its first step too), and a follower solved
    # again to an earlier stop resumes a checkpoint of its full solve: the same steps, bit for bit.
    import mascot.simulation.byfollower as byfollower

    problem, controller = mascot.case1(), mascot.paper_controller()
    runs = [STUDY.variations[k] for k in (0, 16, 32, 48)]  # 16 and 32 escape at about 1.8 s
    solver = mascot.SolverOptions(rtol=1e-6, atol=1e-9)
    group = simulate_by_follower(problem, controller, runs, t1=3.0, solver=solver, keep_results=True).results
    monkeypatch.setattr(byfollower, "_CHECKPOINTS", 1)  # no checkpoints: solved again from t0
    monkeypatch.setattr(byfollower, "_FIRST_RECORD", 50)  # records grown (the solve resumed) many times
    for variation, in_group in zip(runs, group, strict=True):
        alone = simulate_by_follower(problem, controller, [variation], t1=3.0, solver=solver, keep_results=True)
        np.testing.assert_array_equal(alone.results[0].states, in_group.states)
        assert alone.results[0].extrema.integrals["iae"].tolist() == in_group.extrema.integrals["iae"].tolist()


@pytest.mark.slow
def test_a_follower_that_escapes_stops_everyone_who_hears_it():
    # x' = x^2 on a chain L -> 1 -> 2 -> 3 without control: follower 1 (x0 = 1) escapes at
    # t = 1, before 2 and 3 would (at 2 and 5 s); 2 ends with it and still feeds 3.
    from .test_trust import NoControl, _square

    agents = mascot.Agents(x0=[1.0, 0.5, 0.2], v0=0.0, a1=1.0, a2=1.0, f=_square)
    problem = mascot.Problem(agents, mascot.Graph.chain(3), mascot.Leader.constant(0.0), mascot.NoFault(), name="sq")
    split = simulate_by_follower(problem, NoControl(), [{}], t1=3.0, keep_results=True)
    whole = simulate_batch(problem, NoControl(), [{}], t1=3.0, keep_results=True)
    a, b = split.rows[0], whole.rows[0]
    assert a["status"] == b["status"] == "escaped" and a["failing_agent"] == b["failing_agent"] == 1
    assert a["t_final"] == pytest.approx(1.0, abs=1e-3) and a["t_final"] == pytest.approx(b["t_final"], abs=1e-4)
    saved = split.results[0]
    assert saved.t.size == whole.results[0].t.size and np.all(np.isfinite(saved.x))


def test_the_command_line_runs_a_sweep_by_follower_and_resumes_it(tmp_path, capsys):
    from mascot.cli import main

    spec = tmp_path / "small.toml"
    spec.write_text(SMALL.replace('verify = "all"', 'verify = "none"').replace("t1 = 2.0", "t1 = 1.0")
                    + 'solve = "by_follower"\n')  # fmt: skip
    args = ["sweep", str(spec), "--out", str(tmp_path / "s"), "--no-progress", "--workers", "1"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "sweep small: 16 runs in 4 chunks of runs that share solves" in out
    assert "16 runs computed (0 were on disk)" in out
    assert "each follower solved on its own (by_follower)" in (tmp_path / "s" / "report" / "study.md").read_text()
    # A finished part of grouped runs is recognised: nothing is computed again.
    assert main(args) == 0 and "0 runs computed (16 were on disk)" in capsys.readouterr().out
