"""simulate_batch: parallel runs give exactly what one-by-one runs give."""

import numpy as np
import pytest

import mascot
from mascot.simulation.batch import apply_variation, simulate_batch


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


def test_batch_stops_each_run_on_its_own():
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
