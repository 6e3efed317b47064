"""The multirate solver (``SolverOptions(multirate=True)``): accuracy, work, monitor, failures, errors."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mascot
from mascot.cases.paper import case1_delta1, case1_delta2, case1_f, case1_g
from mascot.scenario import BUILTIN, ScenarioError, loads_scenario, shipped_text
from mascot.simulation._engine import initial_state, kernels_for, pack, signal_names
from mascot.simulation.simulate import multirate_arrays

from .test_trust import _linear, _open_loop, _singular_problem, _square

MULTIRATE = mascot.SolverOptions(multirate=True)


def network(n: int, graph: mascot.Graph) -> mascot.Problem:
    rng = np.random.default_rng(n)
    agents = mascot.Agents(
        x0=rng.uniform(0.0, 0.4, n), v0=0.0, a1=1.5, a2=2.0,
        f=case1_f, g=case1_g, delta1=case1_delta1, delta2=case1_delta2,
    )  # fmt: skip
    return replace(mascot.case1(), agents=agents, graph=graph, name=f"net{n}")


def _errors(result, reference):
    """Largest error of the followers' positions at t1."""
    return np.abs(result.x[-1] - reference.x[-1]).max()


@pytest.fixture(scope="module")
def tree():
    """40 followers on a random tree over 2 s: multirate and single-rate at rtol 1e-6, and a reference."""
    problem, controller = network(40, mascot.Graph.random_tree(40, seed=0)), mascot.paper_controller()
    run = {"t1": 2.0, "saveat": 0.05}
    single = mascot.simulate(problem, controller, solver=mascot.SolverOptions(parallel_agents=0), **run)
    multi = mascot.simulate(problem, controller, solver=MULTIRATE, **run)
    tight = mascot.SolverOptions(rtol=1e-10, atol=1e-13, parallel_agents=0)
    reference = mascot.simulate(problem, controller, solver=tight, **run)
    return single, multi, reference


@pytest.mark.slow
def test_multirate_is_as_accurate_as_single_rate_with_fewer_evaluations(tree):
    single, multi, reference = tree
    assert single.success and multi.success and reference.success
    # Each follower's own error is controlled (the single-rate norm averages over 40 followers).
    assert _errors(multi, reference) <= _errors(single, reference)
    assert _errors(multi, reference) < 1e-4
    single_evaluations = single.stats["nfev"] * 40
    assert multi.stats["follower_evaluations"] < 0.6 * single_evaluations
    assert multi.stats["steps"] < 0.3 * single.stats["steps"]  # macro steps
    assert multi.stats["deepest_level"] >= 3 and multi.stats["refined_follower_steps"] > 0
    assert multi.stats["rejected_steps"] == 0


@pytest.mark.slow
def test_multirate_output_grid_is_complete_and_as_close_to_the_reference(tree):
    single, multi, reference = tree
    np.testing.assert_array_equal(multi.t, reference.t)
    assert np.all(np.isfinite(multi.states))
    # Over the grid (the fast start included): 5.4e-3 against single-rate's 2.3e-2 when written.
    assert np.abs(multi.x - reference.x).max() <= np.abs(single.x - reference.x).max()


def _relative(values, reference_values):
    return np.max(np.abs(values / reference_values - 1.0))


@pytest.mark.slow
def test_multirate_extrema_are_taken_over_every_follower_step(tree):
    single, multi, reference = tree
    for name in ("u", "dx"):
        peak = multi.extrema.peak[name]
        assert np.all(peak >= np.abs(getattr(multi, name)).max(axis=0) - 1e-12)  # bounds the grid
        assert np.all(multi.extrema.envelope[name] >= np.abs(getattr(multi, name)))
        # Within a few per cent of the reference's peak over its (much shorter) steps.
        assert _relative(peak, reference.extrema.peak[name]) < 0.05
    for key in ("iae", "ise", "control_energy"):
        exact = reference.extrema.integrals[key]
        error = _relative(multi.extrema.integrals[key], exact)
        assert error < 1e-2 and error <= _relative(single.extrema.integrals[key], exact), key


def test_multirate_takes_the_pi_step_control():
    """The macro step follows the tableau's step control: PI (beta 0.04) on a graph with cycles is
    as accurate as single-rate PI at the same tolerance (measured: 2.1e-4 against 7.8e-3)."""
    problem = network(24, mascot.Graph.random_digraph(24, seed=2))
    controller = mascot.paper_controller()
    pi = mascot.SolverOptions(step_control="PI")
    multi = mascot.simulate(problem, controller, t1=0.5, solver=replace(pi, multirate=True))
    single = mascot.simulate(problem, controller, t1=0.5, solver=pi)
    reference = mascot.simulate(problem, controller, t1=0.5, solver=mascot.SolverOptions(rtol=1e-10, atol=1e-13))
    assert multi.success and _errors(multi, reference) <= _errors(single, reference)
    assert multi.stats["refined_follower_steps"] > 0


@pytest.mark.parametrize("n, seed", [pytest.param(24, 2, marks=pytest.mark.slow), (12, 1)])  # 24 followers: 25 s
def test_multirate_dop853_on_graphs_with_cycles_converges_to_the_reference(n, seed):
    """With DOP853 every follower downstream of a refined one is refined (not only those that hear
    it): before, it refined to the deepest level at the first macro step and stopped as singular
    (24 followers, seed 2, at t = 0.0034 s). Measured: 8.3e-3 at rtol 1e-6, 3.3e-5 at 1e-9 (24,
    2); 1.4e-3 and 1.3e-5 (12, 1); single-rate DOP853 2.5e-2 / 1.2e-4 and 7.7e-4 / 1.9e-5."""
    problem, controller = network(n, mascot.Graph.random_digraph(n, seed=seed)), mascot.paper_controller()
    dop = {"method": "DOP853", "multirate": True}
    loose = mascot.simulate(problem, controller, t1=0.5, solver=mascot.SolverOptions(**dop))
    tight = mascot.simulate(problem, controller, t1=0.5, solver=mascot.SolverOptions(**dop, rtol=1e-9, atol=1e-12))
    reference = mascot.simulate(problem, controller, t1=0.5, solver=mascot.SolverOptions(method="DOP853", rtol=1e-12,
                                                                                         atol=1e-15))  # fmt: skip
    assert loose.success and tight.success and loose.stats["deepest_level"] < 20
    error = {name: np.abs(r.x - reference.x).max() for name, r in (("loose", loose), ("tight", tight))}
    assert error["loose"] < 2e-2 and error["tight"] < 0.05 * error["loose"], error


def test_multirate_on_a_graph_with_cycles_and_several_neighbours():
    problem = network(24, mascot.Graph.random_digraph(24, seed=2))
    controller = mascot.paper_controller()
    multi = mascot.simulate(problem, controller, t1=0.5, solver=MULTIRATE)
    single = mascot.simulate(problem, controller, t1=0.5)
    reference = mascot.simulate(problem, controller, t1=0.5, solver=mascot.SolverOptions(rtol=1e-10, atol=1e-13))
    # t1 = 0.5 s is in the fast start, where the errors at rtol 1e-6 are larger (2.1e-3 here).
    assert multi.success and _errors(multi, reference) <= _errors(single, reference)


@pytest.mark.slow
def test_multirate_case1_and_scheme2_agree_with_single_rate():
    problem = mascot.case1()
    for controller, t1 in ((mascot.paper_controller(), 30.0), (mascot.paper_controller("filtered"), 30.0),
                           (mascot.Scheme2.published(), 0.05)):  # fmt: skip
        single = mascot.simulate(problem, controller, t1=t1, solver=mascot.SolverOptions(rtol=1e-9, atol=1e-12))
        multi = mascot.simulate(problem, controller, t1=t1, solver=MULTIRATE)
        assert multi.success, multi.message
        assert np.abs(multi.x[-1] - single.x[-1]).max() < 1e-4, controller.name


def test_multirate_pauses_for_a_progress_bar_without_changing_the_steps():
    problem, controller = network(12, mascot.Graph.random_tree(12, seed=1)), mascot.paper_controller()
    plain = mascot.simulate(problem, controller, t1=1.0, solver=MULTIRATE)
    paused = mascot.simulate(problem, controller, t1=1.0, solver=MULTIRATE, progress=True)
    np.testing.assert_array_equal(plain.states, paused.states)
    assert plain.stats["follower_evaluations"] == paused.stats["follower_evaluations"]


def test_a_kernel_that_loops_over_every_follower_gives_the_same_multirate_run():
    """The open-loop test controller ignores env.agents; only the followers stepped are read."""
    r = _open_loop([1.0, 0.5], _square, multirate=True)
    assert r.status == "escaped", r.message
    assert r.stats["failing_agent"] == 1 and "follower 1 escaped in finite time" in r.message
    assert abs(r.stats["t_final"] - 1.0) < 1e-3


@pytest.mark.slow
def test_multirate_names_divergence_escape_and_singularity():
    r = _open_loop([1.0, 0.5], _linear, t1=20.0, max_abs_state=1e6, multirate=True)
    assert r.status == "diverged" and r.stats["failing_agent"] == 1, r.message
    problem = mascot.case1(a1=1.5 * np.array([1.0, 1.0, -1.0, 1.0]))
    r = mascot.simulate(problem, mascot.paper_controller(), t1=30.0, solver=MULTIRATE)
    assert r.status == "escaped" and r.stats["failing_agent"] == 3, r.message
    assert 1.75 < r.stats["t_final"] < 1.85
    assert np.all(np.isfinite(r.states))
    problem, controller = _singular_problem()
    r = mascot.simulate(problem, controller, t1=5.0, solver=MULTIRATE)
    assert r.status == "singular" and r.stats["failing_agent"] == 1, r.message
    assert abs(r.stats["t_final"] - 0.01063) < 2e-3


def test_multirate_refuses_what_it_does_not_do():
    with pytest.raises(TypeError, match="multirate: expected True or False"):
        mascot.SolverOptions(multirate=1)
    digital = mascot.Implementation(sample_period=1e-3)
    with pytest.raises(ValueError, match="solver.multirate: a digital controller"):
        mascot.simulate(mascot.case1(), mascot.paper_controller("filtered"), t1=1.0, solver=MULTIRATE,
                        implementation=digital)  # fmt: skip
    with pytest.raises(ValueError, match="solver.multirate: simulate_batch runs every run single-rate"):
        mascot.simulate_batch(mascot.case1(), mascot.paper_controller(), [{}], t1=1.0, solver=MULTIRATE)


def test_scenario_files_read_multirate():
    text = shipped_text("case1", BUILTIN, "scenario").replace("[solver]\n", "[solver]\nmultirate = {value}\n")
    assert loads_scenario(text.format(value="true")).solver.multirate is True
    with pytest.raises(ScenarioError, match=r"solver.multirate: expected true or false, got"):
        loads_scenario(text.format(value="1"))


@pytest.mark.parametrize(
    "controller", [mascot.paper_controller(), mascot.paper_controller("filtered"), mascot.Scheme2()],
    ids=["scheme1-exact", "scheme1-filtered", "scheme2"],
)  # fmt: skip
def test_the_subset_right_hand_side_is_the_full_one_on_its_followers(controller):
    problem = network(30, mascot.Graph.random_digraph(30, seed=4))
    kernels = kernels_for(problem, controller)
    p = pack(problem, controller)
    rng = np.random.default_rng(0)
    y0 = initial_state(problem, controller)
    names = signal_names(controller)
    own_ptr, own_idx = multirate_arrays(problem, controller, y0.size)[:2]
    indptr, indices = problem.graph.csr[0], problem.graph.csr[1]
    for _ in range(5):
        y = y0 + rng.normal(0.0, 0.3, y0.size)
        full, full_sig = np.zeros_like(y), np.zeros((len(names), 30))
        kernels.rhs(0.4, y, p, full, full_sig, np.zeros(3))
        agents = np.sort(rng.choice(30, size=7, replace=False)).astype(np.int64)
        heard = np.unique(np.concatenate([agents, *(indices[indptr[i] : indptr[i + 1]] for i in agents)]))
        needed = np.concatenate([agents, np.setdiff1d(heard, agents)]).astype(np.int64)
        part, part_sig = np.full_like(y, np.nan), np.full((len(names), 30), np.nan)
        garbled = y.copy()  # states of followers that are neither stepped nor heard must not matter
        others = np.setdiff1d(np.arange(30), heard)
        for i in others:
            garbled[own_idx[own_ptr[i] : own_ptr[i + 1]]] = 1e3
        kernels.rhs_subset(0.4, garbled, p, part, part_sig, np.zeros(3), agents, needed)
        mine = np.concatenate([own_idx[own_ptr[i] : own_ptr[i + 1]] for i in agents])
        np.testing.assert_array_equal(part[mine], full[mine])
        np.testing.assert_array_equal(part_sig[:, agents], full_sig[:, agents])


@pytest.mark.slow
@settings(max_examples=12, deadline=None)
@given(st.integers(2, 12), st.integers(0, 10_000), st.integers(0, 12))
def test_multirate_converges_on_random_graphs(n, seed, extra):
    """Any digraph with a spanning tree, over its fast first second: the multirate run converges
    to a tight reference as the tolerance shrinks, and at rtol 1e-6 its error over the grid is
    within a factor 10 of the single-rate run's.

    The start is sensitive: the error over the grid at rtol 1e-6 is often above 1e-3 with
    either solver, and which is the smaller depends on the step sequence (n = 8, seed 63, 9
    extra edges: 0.25 multirate against 0.077 single-rate at rtol 1e-6, 0.0041 against 0.0072 at
    1e-8; n = 5, seed 4392, 2 extra edges: 6.0e-4 against 8.8e-4).
    """
    extra = min(extra, n * (n - 1) - (n - 1))
    problem = network(n, mascot.Graph.random_digraph(n, extra_edges=extra, seed=seed))
    controller = mascot.paper_controller()
    runs = {
        name: mascot.simulate(problem, controller, t1=1.0, solver=mascot.SolverOptions(**options))
        for name, options in {
            "multirate": {"multirate": True},
            "multirate tight": {"multirate": True, "rtol": 1e-9, "atol": 1e-12},
            "single-rate": {},
            "reference": {"rtol": 1e-11, "atol": 1e-14},
        }.items()
    }
    assert len({r.status for r in runs.values()}) == 1
    if runs["reference"].success:
        error = {name: np.abs(r.x - runs["reference"].x).max() for name, r in runs.items()}
        assert error["multirate tight"] <= 0.2 * error["multirate"] + 1e-7, error  # n 5, seed 1: 7.6e-4 -> 8.5e-5
        assert error["multirate"] <= 10.0 * error["single-rate"] + 1e-7, error


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.one_of(st.floats(0.0, 1e6), st.just(np.inf), st.sampled_from([0.5, 1.0, 2.0])), min_size=1,
             max_size=60),
    st.integers(0, 59),
)  # fmt: skip
def test_the_error_quantile_is_the_sorted_errors_entry(values, k):
    """The macro step's quantile of the followers' errors (in-place selection) is the k-th entry of
    the sorted errors, ties and infinite errors (a non-finite stage) included."""
    from mascot.simulation._multirate import _kth_smallest

    errors = np.array(values)
    k = min(k, errors.size - 1)
    work = np.empty(errors.size)
    assert _kth_smallest(errors, work, errors.size, k) == np.sort(errors)[k]
    assert np.array_equal(errors, np.array(values))  # the errors themselves are left alone
