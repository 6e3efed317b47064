"""Careless and hostile input, generated: a result that passes its checks, or one line, never a traceback."""

from __future__ import annotations

import copy
import json

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mascot.cli import main
from mascot.studies import SweepError, loads_sweep

BASE = {
    "name": "fuzz",
    "agents": {"x0": [0.1, 0.2], "a1": 1.0, "a2": 2.0, "f": "-x"},
    "graph": {"builder": "chain"},
    "leader": {"type": "constant", "value": 0.3},
    "fault": {"type": "dead_zone", "omega": 1.5, "b_right": 0.3, "b_left": 0.1},
    "controller": {"scheme": "scheme1"},
    "solver": {"max_steps": 20000},  # every run ends quickly, whatever the fuzzer makes of it
    "simulation": {"t1": 0.2, "saveat": 0.05},
}

# Keys whose values the fuzzer replaces (expressions stay fixed so the compiled code is reused).
PATHS = [
    "agents.x0", "agents.v0", "agents.a1", "agents.a2", "agents.count", "graph.builder", "graph.seed",
    "leader.type", "leader.value", "fault.type", "fault.omega", "fault.b_right", "fault.onset",
    "controller.scheme", "controller.rho1", "controller.kappa1_0", "controller.w1_0", "controller.alpha_dot",
    "controller.tau", "controller.nussbaum", "solver.method", "solver.rtol", "solver.atol", "solver.max_abs_state",
    "simulation.t0", "simulation.t1", "simulation.saveat", "name", "graph.edges",
]  # fmt: skip

hostile = st.one_of(
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([0, 1, -1, 2**63, 10**400, 1e308, -1e308, 1e-308, 5e-324, 1e160, 1e-300]),
    st.floats(allow_nan=False, allow_infinity=False),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from(["none", "exact", "filtered", "RK45", "DOP853", "chain", "star", "constant", "sinusoid"]),
    st.lists(st.floats(-5, 5, allow_nan=False), max_size=4),
    st.lists(st.lists(st.integers(-2, 3), max_size=3), max_size=3),
    st.dictionaries(st.sampled_from(["a", "value", "python"]), st.integers(), max_size=2),
)


def _set(data: dict, path: str, value) -> dict:
    data = copy.deepcopy(data)
    *parents, last = path.split(".")
    node = data
    for key in parents:
        node = node.setdefault(key, {})
    node[last] = value
    return data


def _one_line_error(err: str) -> bool:
    return err.startswith("mascot: error: ") and err.count("\n") == 1


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(changes=st.lists(st.tuples(st.sampled_from(PATHS), hostile), min_size=1, max_size=3))
def test_hostile_scenario_files_run_or_get_one_line(changes, tmp_path_factory, capsys):
    data = BASE
    for path, value in changes:
        data = _set(data, path, value)
    folder = tmp_path_factory.mktemp("fuzz")
    scenario = folder / "s.toml"
    scenario.write_text(tomli_w.dumps(data))
    capsys.readouterr()
    code = main(["run", str(scenario), "--out", str(folder / "out"), "--no-progress", "--formats", "svg"])
    out, err = capsys.readouterr()
    if code == 2 and err:
        assert _one_line_error(err), err
        return
    # It ran: what was written is complete and consistent, whatever the status.
    report = json.loads((folder / "out" / "metrics.json").read_text())
    assert code == (0 if report["status"] == "success" else 2)
    assert report["status"] in {"success", "escaped", "singular", "diverged", "step_too_small", "max_steps",
                                "non_finite"}  # fmt: skip
    assert (folder / "out" / "results.nc").exists() and (folder / "out" / "summary.md").exists()
    assert report["message"] and len(report["metrics"]["agents"]) >= 1


SWEEP_PATHS = ["directions", "chunk_size", "t1", "saveat", "max_steps", "rtol", "verify", "verify_seed",
               "verify_factor", "verify_rounds", "grid", "random", "name"]  # fmt: skip


@settings(max_examples=120, deadline=None)
@given(changes=st.lists(st.tuples(st.sampled_from(SWEEP_PATHS), hostile), min_size=1, max_size=3))
def test_hostile_sweep_files_load_or_get_one_line(changes):
    data = {"base": "case1", "directions": "a2", "t1": 1.0}
    for key, value in changes:
        data[key] = value
    try:
        text = tomli_w.dumps(data)
    except (TypeError, ValueError):
        return  # not expressible as TOML
    try:
        sweep = loads_sweep(text, source="s.toml")
    except SweepError as exc:
        message = str(exc)
        assert message.startswith("s.toml: ") and "\n" not in message, message
        return
    assert sweep.runs == len(sweep.variations) == len(sweep.columns) >= 1
    assert all(cols["run"] == k for k, cols in enumerate(sweep.columns))


TOKENS = ["run", "init", "report", "case1", "case2", "case9", "--t1", "0.1", "-1", "nan", "1e308", "--out",
          "--rtol", "1e-300", "0", "--atol", "--alpha-dot", "exact", "filtered", "implicit", "--formats", "png",
          "gif", "--method", "DOP853", "--verify", "--from-result", "--allow-python", "--no-progress", "--force",
          "x.toml", "OUT"]  # fmt: skip


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(argv=st.lists(st.sampled_from(TOKENS), min_size=1, max_size=7))
def test_hostile_command_lines_end_with_a_status_never_a_traceback(argv, tmp_path_factory, capsys, monkeypatch):
    folder = tmp_path_factory.mktemp("argv")
    monkeypatch.chdir(folder)
    argv = [str(folder / "out") if t == "OUT" else t for t in argv]
    if "run" in argv and "--t1" not in argv:
        argv += ["--t1", "0.1"]  # keep any run that starts short
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse: usage and a one-line reason, exit 2 (or 0 for --help)
        assert exc.code in (0, 2)
        return
    _, err = capsys.readouterr()
    assert code in (0, 2)
    if code == 2 and err:
        assert err.strip().splitlines()[-1].startswith("mascot: error: ") or "|" in err, err
