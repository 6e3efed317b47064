"""simulate_batch: parallel runs give exactly what one-by-one runs give."""

import numpy as np
import pytest

import mascot
from mascot.pipeline import simulate_batch
from mascot.simulation.variations import apply_variation


def test_batch_runs_match_single_runs_and_keep_their_order():
    problem, controller = mascot.case1(), mascot.paper_controller()
    variations = [
        {},
        {"agents.a2": [2.0, 2.0, -2.0, 2.0]},
        {"fault.omega": 1.2, "controller.rho1": 40.0},
        {"agents.x0": [0.3, 0.1, 0.2, 0.0]},
    ]
    batch = simulate_batch(problem, controller, variations, t1=5.0, keep_results=True, chunk_size=3)
    assert [row["run"] for row in batch.rows] == [0, 1, 2, 3]
    for variation, row, result in zip(variations, batch.rows, batch.results, strict=True):
        prob, ctrl = apply_variation(problem, controller, variation)
        single = mascot.simulate(prob, ctrl, t1=5.0)
        np.testing.assert_array_equal(result.states, single.states)
        np.testing.assert_array_equal(result.u, single.u)
        assert row["status"] == single.status and row["steps"] == single.stats["steps"]
    assert batch.rows[2]["fault.omega"] == 1.2


def test_batch_stops_a_run_that_escapes_and_finishes_the_others():
    # a_31 < 0: follower 3 escapes at t = 1.83 s (the plant module of every other case-1 test).
    problem, controller = mascot.case1(), mascot.paper_controller()
    variations = [{"agents.a1": [1.5, 1.5, -1.5, 1.5]}, {}]
    batch = simulate_batch(problem, controller, variations, t1=2.0, keep_results=True)
    assert [row["status"] for row in batch.rows] == ["escaped", "success"]
    assert [row["failing_agent"] for row in batch.rows] == [3, 0]
    assert 1.8 < batch.rows[0]["t_final"] < 1.85 and batch.rows[1]["t_final"] == 2.0
    single = mascot.simulate(*apply_variation(problem, controller, variations[0]), t1=2.0)
    np.testing.assert_array_equal(batch.results[0].states, single.states)


@pytest.mark.slow
def test_batch_stops_each_run_on_its_own():
    """Runs that hold different Nussbaum functions share one compiled batch (their union)."""
    problem, controller = mascot.case1(), mascot.paper_controller()
    variations = [{}, {"controller.nussbaum": mascot.nussbaum("kappa2sin")}]
    batch = simulate_batch(problem, controller, variations, t1=2.0)
    assert [row["status"] for row in batch.rows] == ["success", "escaped"]
    assert [row["failing_agent"] for row in batch.rows] == [0, 4]
    assert batch.rows[1]["t_final"] < 0.5


def test_batch_rejects_bad_variations():
    problem, controller = mascot.case1(), mascot.paper_controller()
    with pytest.raises(ValueError, match=r"^variations: unknown key 'plant\.a1'"):
        simulate_batch(problem, controller, [{"plant.a1": 1.0}], t1=1.0)
    with pytest.raises(ValueError, match=r"^variations: .*unexpected keyword argument 'rho'"):
        simulate_batch(problem, controller, [{"controller.rho": 1.0}], t1=1.0)
    with pytest.raises(ValueError, match=r"^variations: agents\.g must be the same in every run"):
        simulate_batch(problem, controller, [{"agents.g": mascot.problem.zero_drift}], t1=1.0)
    with pytest.raises(ValueError, match=r"^variations: \['fault\.onset'\] change the compiled schedule"):
        simulate_batch(problem, controller, [{"fault.onset": 1.0}], t1=1.0)
    with pytest.raises(ValueError, match=r"^chunk_size: expected a positive integer"):
        simulate_batch(problem, controller, [{}], t1=1.0, chunk_size=0)


def test_every_entry_point_records_the_same_attributes():
    from mascot.pipeline import simulate_by_follower

    problem, controller = mascot.case1(), mascot.paper_controller()
    solver = mascot.SolverOptions(method="DOP853", rtol=1e-7)
    single = mascot.simulate(problem, controller, t1=0.2, solver=solver)
    (batched,) = simulate_batch(problem, controller, [{}], t1=0.2, solver=solver, keep_results=True).results
    (split,) = simulate_by_follower(problem, controller, [{}], t1=0.2, solver=solver, keep_results=True).results
    assert batched.attrs == single.attrs
    assert split.attrs == {**single.attrs, "solve": "by_follower"}
    assert single.attrs["t1"] == 0.2 and single.attrs["solver_method"] == "DOP853"


def test_digital_runs_on_threads_match_one_by_one_runs_and_keep_their_order():
    # The sample loop releases the GIL: the runs go on numba's threads, each exactly as alone.
    problem, controller = mascot.case1(), mascot.Scheme1(alpha_dot="filtered")
    impl = mascot.Implementation(sample_period=1e-3, noise_x=1e-4, seed=0)
    variations = [{"implementation.seed": seed} for seed in range(4)] + [{"agents.x0": [0.3, 0.1, 0.2, 0.0]}]
    batch = simulate_batch(problem, controller, variations, t1=0.05, implementation=impl, keep_results=True)
    assert [row["run"] for row in batch.rows] == list(range(5))
    for variation, row, result in zip(variations, batch.rows, batch.results, strict=True):
        prob, ctrl = apply_variation(problem, controller, variation)
        seed = variation.get("implementation.seed", 0)
        single = mascot.simulate(prob, ctrl, t1=0.05, implementation=mascot.Implementation(
            sample_period=1e-3, noise_x=1e-4, seed=seed))  # fmt: skip
        np.testing.assert_array_equal(result.states, single.states)
        np.testing.assert_array_equal(result.x_measured, single.x_measured)
        assert row["status"] == single.status and row["samples"] == single.stats["samples"] == 50
    assert not np.array_equal(batch.results[0].x_measured, batch.results[1].x_measured)
