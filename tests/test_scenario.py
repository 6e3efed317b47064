"""Scenario files: the shipped cases, round trips, and malformed files with one-line errors."""

import copy
import json
import re

import numpy as np
import pytest
import tomli_w
from hypothesis import example, given, settings
from hypothesis import strategies as st

import mascot
from mascot.cli import main
from mascot.scenario import ScenarioError, builtin_scenario, load_scenario, loads_scenario

BASE = {
    "name": "t",
    "agents": {"x0": [0.1, 0.2], "a1": 1.0, "a2": 2.0, "f": "-x", "delta1": "0.01*sin(t)"},
    "graph": {"builder": "chain"},
    "leader": {"type": "constant", "value": 0.3},
    "fault": {"type": "dead_zone", "omega": 1.5, "b_right": 0.3, "b_left": 0.1},
    "controller": {"scheme": "scheme1"},
    "simulation": {"t1": 2.0},
}


def variant(path: str, value):
    """BASE with the key at dotted ``path`` set to ``value`` (or removed when value is DELETE)."""
    data = copy.deepcopy(BASE)
    *parents, last = path.split(".")
    node = data
    for key in parents:
        node = node.setdefault(key, {})
    if value is DELETE:
        del node[last]
    else:
        node[last] = value
    return data


DELETE = object()

MALFORMED = [
    # missing and unknown keys
    (variant("agents", DELETE), r"agents: missing required key"),
    (variant("agents.a1", DELETE), r"agents\.a1: missing required key"),
    (variant("agents.x0", DELETE), r"agents\.x0: missing required key"),
    (variant("leader.value", DELETE), r"leader\.value: missing required key"),
    (variant("fault.omega", DELETE), r"fault\.omega: missing required key"),
    (variant("agents.a11", 1.0), r"agents\.a11: unknown key; did you mean 'a1'\?"),
    (variant("controller.rho", 1.0), r"controller\.rho: unknown key; did you mean 'rho[12]'\?"),
    (variant("solvr", {}), r"solvr: unknown key; did you mean 'solver'\?"),
    (variant("fault.omgea", 1.0), r"fault\.omgea: unknown key; did you mean 'omega'\?"),
    (variant("controller.fuzzy.centers", [1.0]), r"controller\.fuzzy\.centers: unknown key; did you mean 'centres'\?"),
    # wrong types
    (variant("agents.a1", "one"), r"agents\.a1: expected a number, got a string"),
    (variant("agents.x0", "0.1"), r"agents\.x0: expected a number, got a string"),
    (variant("agents.v0", [0.0, True]), r"agents\.v0\[1\]: expected a number, got a boolean"),
    (variant("graph", [1, 2]), r"graph: expected a table, got a list"),
    (variant("simulation.t1", "30"), r"simulation\.t1: expected a number, got a string"),
    (variant("solver.max_steps", 1.5), r"solver\.max_steps: expected an integer, got float"),
    (variant("agents.f", 3), r"agents\.f: expected an expression string \(or one per agent\), got int"),
    (variant("controller.alpha_dot", 1), r"controller\.alpha_dot: expected a string, got int"),
    # ranges and shapes
    (variant("agents.a2", [2.0, 0.0]), r"agents\.a2\[1\]: input gains must be nonzero"),
    (variant("agents.a1", 0), r"agents\.a1: input gains must be nonzero"),
    (variant("agents.v0", [0.0, 0.0, 0.0]), r"agents\.v0: expected one value per agent \(2\), got 3"),
    (variant("agents.count", 3), r"agents\.count: is 3 but agents\.x0 has 2 entries"),
    (variant("fault.b_left", -0.1), r"fault\.b_left: must be > 0, got -0\.1"),
    (variant("fault.b_right", 0.0), r"fault\.b_right: must be > 0, got 0"),
    (variant("fault.omega", -1.5), r"fault\.omega: must be > 0, got -1\.5"),
    (variant("fault.onset", -1.0), r"fault\.onset: must be >= 0"),
    (variant("controller.rho1", [1.0, -1.0]), r"controller\.rho1\[1\]: must be > 0"),
    (variant("controller.fuzzy", {"widths": -1.0}), r"controller\.fuzzy\.widths: must be > 0"),
    (variant("controller.theta", 0.0), r"controller\.theta: must be > 0"),
    (variant("leader", {"type": "sinusoid", "frequency": 0.0}), r"leader\.frequency: must be > 0"),
    (variant("solver.rtol", -1e-6), r"solver\.rtol: must be > 0"),
    (variant("simulation.t1", -1.0), r"simulation\.t1: must be greater than simulation\.t0"),
    (variant("agents.x0", [0.1, float("nan")]), r"agents\.x0\[1\]: must be finite"),
    # unknown options
    (variant("fault.type", "deadzone"), r"fault\.type: unknown option 'deadzone'; did you mean 'dead_zone'\?"),
    (variant("controller.scheme", "scheme3"), r"controller\.scheme: unknown option 'scheme3'"),
    (variant("controller.alpha_dot", "implicit"), r"controller\.alpha_dot: unknown option 'implicit'"),
    (variant("solver.method", "Euler"), r"solver\.method: unknown option 'Euler'"),
    (variant("solver.step_control", "PID"), r"solver\.step_control: unknown option 'PID'"),
    (variant("graph.builder", "ring"), r"graph\.builder: unknown option 'ring'"),
    (variant("controller.nussbaum", "kappa3cos"), r"controller\.nussbaum\.type: unknown option 'kappa3cos'"),
    # graphs
    (variant("graph", {"edges": [[0, 1]], "leader": [1]}), r"graph: no spanning tree rooted at the leader .*1"),
    (variant("graph", {"laplacian": [[0, 0], [0, 0]], "pinning": [0, 0]}), r"graph: no spanning tree rooted"),
    (variant("graph", {"edges": [[0, 5]]}), r"graph: edges\[0\]: follower index out of range"),
    (variant("graph", {"builder": "chain", "edges": [[0, 1]]}), r"graph: give exactly one of"),
    (variant("graph", {"laplacian": [[0, 0], [-1, 1]]}), r"graph\.pinning: missing required key"),
    (variant("graph", {"edges": [[0, 1, -2.0]]}), r"graph\.edges\[0\]\[2\]: must be > 0"),
    # unsafe or broken expressions
    (
        variant("agents.f", "__import__('os').system('touch /tmp/mascot-pwned')"),
        r"agents\.f: function .*__import__.* is not allowed",
    ),
    (variant("agents.g", "x.__class__"), r"agents\.g: attribute access is not allowed"),
    (variant("agents.g", "(lambda: 1)()"), r"agents\.g: function .* is not allowed"),
    (variant("agents.f", "lambda x: x"), r"agents\.f: lambdas are not allowed"),
    (variant("agents.f", "x[0]"), r"agents\.f: subscripts are not allowed"),
    (variant("agents.f", "open('x')"), r"agents\.f: function 'open' is not allowed"),
    (variant("agents.f", "y*x"), r"agents\.f: unknown name 'y'"),
    (variant("agents.f", "sin(t)"), r"agents\.f: unknown name 't'.*delta1/delta2"),
    (variant("agents.delta1", "x"), r"agents\.delta1: unknown name 'x'"),
    (variant("agents.f", "x +* 2"), r"agents\.f: syntax error"),
    (variant("agents.f", "'a' + x"), r"agents\.f: only numbers are allowed as constants"),
    (variant("agents.f", "[c for c in x]"), r"agents\.f: ListComp is not allowed"),
    (variant("agents.f", "x" + "+x" * 400), r"agents\.f: longer than 500 characters"),
    (variant("agents.f", ["x"]), r"agents\.f: expected one expression per agent \(2\), got 1"),
    (variant("fault.omega", "0.5 + sin(t)"), r"fault: omega: must be finite and > 0 for all t; .* at t = "),
    (variant("fault.k", 1.0), r"fault\.k: unknown key"),
    # Python reads identifiers in NFKC form: "𝐱" would silently be the variable x.
    ({**variant("agents.parameters", {"𝐱": 1.0}), "name": "t"}, r"parameter name '𝐱' is read by Python as 'x'"),
    # Sizes and shapes are checked where the file is read, not deep inside a solve.
    (variant("agents.x0", 10**400), r"agents\.x0: does not fit a float64 \(an integer of 401 digits\)"),
    (variant("solver", {"max_steps": 2**70}), r"solver\.max_steps: must be at most 9,223,372,036,854,775,807"),
    (variant("simulation", {"t1": 1e308}), r"simulation\.saveat: .* would save .* the limit is 10,000,000"),
    (variant("simulation", {"t1": 1e9}), r"simulation\.saveat: .* would save 1e\+11 output times"),
    (variant("controller.w1_0", [0.1, 0.2]), r"controller\.w1_0: expected a scalar, shape \(7,\) or \(2, 7\)"),
    (
        variant("graph", {"edges": [[0, 1], [0, 1, 2.0]], "leader": [0]}),
        r"graph: edges\[1\]: duplicate edge 0 -> 1",
    ),
    # Python hooks are refused without --allow-python
    (
        variant("agents.g", {"python": "os:system"}),
        r"agents\.g: a Python hook \('os:system'\) runs code.*--allow-python",
    ),
]


@pytest.mark.parametrize("data, pattern", MALFORMED, ids=[f"m{i:02d}" for i in range(len(MALFORMED))])
def test_malformed_scenarios_get_one_line_errors(data, pattern, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    assert re.search(pattern, message), message


def test_at_least_forty_malformed_files_and_nothing_ran(tmp_path):
    assert len(MALFORMED) >= 40
    import os

    assert not os.path.exists("/tmp/mascot-pwned")


@pytest.mark.parametrize(
    "text, pattern",
    [
        ("agents = {", r"invalid TOML"),
        ("[agents]\nx0 = [0.1, 0.2\n", r"invalid TOML"),
        ("name = 3\n" + tomli_w.dumps({k: v for k, v in BASE.items() if k != "name"}), r"name: expected a non-empty"),
        ("x" * 1_000_001, r"file: larger than"),
        ("x = " + "[" * 5000 + "]" * 5000, r"invalid TOML: arrays or tables nested too deeply"),
    ],
)
def test_unreadable_text_gets_one_line_errors(text, pattern):
    with pytest.raises(ScenarioError, match=pattern) as info:
        loads_scenario(text, source="s.toml")
    assert "\n" not in str(info.value)


def test_a_scalar_x0_with_a_count_gives_count_agents():
    data = variant("agents.x0", 0.1)
    data["agents"]["count"] = 12
    scenario = loads_scenario(tomli_w.dumps(data), source="s.toml")
    assert scenario.problem.n == 12 and scenario.settings["agents"]["count"] == 12
    np.testing.assert_array_equal(scenario.problem.agents.x0, np.full(12, 0.1))
    again = loads_scenario(scenario.to_toml(), source="again.toml")
    assert again.problem.n == 12


@pytest.mark.slow
def test_a_scenario_without_fault_and_with_scheme2_runs(tmp_path):
    data = variant("fault", DELETE)
    data["controller"] = {"scheme": "scheme2", "c1": 2.0, "c2": 4.0, "l2": 50.0, "kappa": 1.0}
    path = tmp_path / "s2.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    sc = load_scenario(path)
    assert isinstance(sc.problem.actuator, mascot.NoFault) and sc.settings["fault"] == {"type": "none"}
    assert isinstance(sc.controller, mascot.Scheme2)


VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 3),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.floats(-2, 2), max_size=5),
    st.dictionaries(st.text(max_size=6), st.integers(), max_size=2),
)


def _paths(data, prefix=""):
    for key, value in data.items():
        path = f"{prefix}{key}"
        yield path
        if isinstance(value, dict):
            yield from _paths(value, path + ".")


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(sorted(_paths(BASE))), VALUES)
@example(path="agents", value={"\n": 0})  # a key with a newline: named quoted, on one line
def test_any_single_bad_value_gives_a_scenario_error_or_a_valid_scenario(path, value):
    data = variant(path, DELETE if value is None else value)
    try:
        text = tomli_w.dumps(data)
    except (TypeError, ValueError):
        return  # not representable in TOML
    try:
        loads_scenario(text, source="fuzz.toml")
    except ScenarioError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("fuzz.toml: ")


def test_base_scenario_is_valid_and_fills_defaults():
    sc = loads_scenario(tomli_w.dumps(BASE))
    assert sc.problem.n == 2 and sc.t1 == 2.0 and sc.saveat == 0.01
    assert sc.settings["controller"]["rho1"] == 50.0 and sc.settings["solver"]["method"] == "RK45"
    assert sc.solver.step_control == "I"
    assert loads_scenario(tomli_w.dumps(variant("solver.step_control", "PI"))).solver.step_control == "PI"
    # The resolved settings load to the same settings.
    assert loads_scenario(sc.to_toml()).settings == sc.settings


@pytest.mark.slow
@pytest.mark.parametrize("name, case", [("case1", mascot.case1), ("case2", mascot.case2)])
def test_shipped_case_files_reproduce_the_builtin_cases_exactly(name, case):
    sc = builtin_scenario(name)
    a = mascot.simulate(sc.problem, sc.controller, t1=sc.t1, saveat=sc.saveat, solver=sc.solver)
    b = mascot.simulate(case(), mascot.paper_controller(), t1=30.0)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.stats["cached_on_disk"]


def test_run_file_then_from_result_gives_identical_signals(tmp_path):
    import xarray as xr

    data = variant("agents.parameters", {"k": [1.0, 2.0]})
    data["agents"]["f"] = "-k*x"
    data["fault"] = {"type": "loss_of_effectiveness", "k": "1 - 0.5*exp(-t)", "onset": 0.5}
    data["graph"] = {"builder": "random_tree", "seed": 3}
    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["run", str(path), "--out", str(tmp_path / "a"), "--no-progress"]) == 0
    assert main(["run", "--from-result", str(tmp_path / "a" / "results.nc"), "--out", str(tmp_path / "b")]) == 0
    with xr.open_dataset(tmp_path / "a" / "results.nc") as a, xr.open_dataset(tmp_path / "b" / "results.nc") as b:
        for name in a.data_vars:
            np.testing.assert_array_equal(a[name].values, b[name].values)
        assert a.attrs["scenario_toml"] == b.attrs["scenario_toml"]
        assert a.attrs["mascot_version"] == mascot.__version__
    assert json.loads((tmp_path / "a" / "metrics.json").read_text())["status"] == "success"
    # A recorded scenario edited after the run would not repeat it: refused, not run silently.
    with xr.open_dataset(tmp_path / "a" / "results.nc") as a:
        edited = a.load()
    edited.attrs["scenario_toml"] = edited.attrs["scenario_toml"].replace("t1 = 2.0", "t1 = 1.0")
    edited.to_netcdf(tmp_path / "edited.nc")
    assert main(["run", "--from-result", str(tmp_path / "edited.nc"), "--out", str(tmp_path / "c")]) == 2
    assert not (tmp_path / "c").exists()


def test_a_fault_parameter_is_checked_over_the_scenario_horizon():
    data = variant("fault.omega", "1.5 - t/200")
    data["simulation"] = {"t1": 400.0, "saveat": 1.0}
    with pytest.raises(ScenarioError, match=r"s\.toml: fault: omega: .* is 0 at t = 300 \(checked every 1 ms"):
        loads_scenario(tomli_w.dumps(data), source="s.toml")
    data["simulation"] = {"t1": 200.0, "saveat": 1.0}
    assert loads_scenario(tomli_w.dumps(data), source="s.toml").t1 == 200.0


def test_a_hook_that_is_not_a_python_function_is_refused():
    data = variant("agents.g", {"python": "numpy:sin"})
    with pytest.raises(ScenarioError, match=r"agents\.g\.python: 'numpy:sin' is a ufunc, not a Python function"):
        loads_scenario(tomli_w.dumps(data), source="s.toml", allow_python=True)


def test_a_user_scenario_named_like_a_paper_case_gets_no_paper_figure_numbers(tmp_path):
    data = {**BASE, "name": "case2"}
    path = tmp_path / "case2.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress", "--t1", "1"]) == 0
    names = {p.name for p in (tmp_path / "o").iterdir()}
    assert "fig01_x.png" in names and not any(n.startswith("fig10") for n in names)
    assert (tmp_path / "o" / "summary.md").read_text().startswith("# case2")


def _hook_scenario(tmp_path):
    path = tmp_path / "hook.toml"
    path.write_text(tomli_w.dumps(variant("agents.g", {"python": "mascot.cases.paper:case1_g"})))
    return path


def test_python_hook_needs_allow_python(tmp_path, capsys):
    path = _hook_scenario(tmp_path)
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "--allow-python" in capsys.readouterr().err


@pytest.mark.slow
def test_python_hook_runs_with_allow_python(tmp_path):
    # A plant module of its own (the hook's g with BASE's f): compiled in the slow tier.
    path = _hook_scenario(tmp_path)
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress", "--allow-python"]) == 0


def test_init_writes_a_runnable_commented_example(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["init", "mine"]) == 0
    text = (tmp_path / "mine.toml").read_text()
    assert text.count("#") > 20
    sc = load_scenario(tmp_path / "mine.toml")
    ref = builtin_scenario("case1")
    assert sc.settings["agents"] == ref.settings["agents"] and sc.settings["fault"] == ref.settings["fault"]
    assert main(["init", "mine"]) == 2  # no silent overwrite


def test_cli_reports_scenario_errors_in_one_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(variant("fault.b_left", -1.0)))
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"mascot: error: {path}: fault.b_left: must be > 0, got -1"
