"""Sweeps: specification, execution in worker processes and on Dask, resume after a signal, reports."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mascot.cli import main
from mascot.studies import SweepError, builtin_sweep, loads_sweep, read_table, run_sweep, write_report
from mascot.studies.execute import TABLE

SMALL = """
name = "small"
base = "case1"
directions = "a2"
chunk_size = 3
t1 = 1.0
[grid]
"controller.rho1" = [50.0]
"""

# Long enough (16 chunks of mixed-sign runs) that a signal lands while chunks are still running.
INTERRUPTED = """
name = "interrupted"
base = "case1"
directions = "a2"
chunk_size = 2
t1 = 6.0
[grid]
"controller.rho1" = [50.0, 30.0]
"""


def _write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# ------------------------------------------------------------------------------ specification
def test_directions_all_gives_every_sign_pattern_of_the_paper_agents():
    sweep = builtin_sweep("directions-case1")
    assert sweep.runs == 256
    patterns = {c["pattern"] for c in sweep.columns}
    assert len(patterns) == 256 and sweep.columns[0]["pattern"] == "++++/++++"
    first = sweep.variations[0]
    np.testing.assert_array_equal(first["agents.a1"], [1.5] * 4)
    last = sweep.variations[-1]
    np.testing.assert_array_equal(last["agents.a2"], [-2.0] * 4)
    assert sweep.columns[-1]["n_negative"] == 8


def test_grid_times_draws_and_the_seed_decides_the_draws():
    text = """
base = "case1"
[grid]
"controller.rho1" = [10.0, 50.0]
"controller.gamma1" = [1.0, 5.0, 10.0]
[random]
draws = 4
seed = 7
[random.vary]
"agents.x0" = { uniform = [0.0, 0.5], per_agent = true }
"fault.omega" = { loguniform = [1.0, 2.0] }
"""
    a, b = loads_sweep(text), loads_sweep(text)
    assert a.runs == 2 * 3 * 4
    assert a.columns == b.columns and a.fingerprint == b.fingerprint
    other = loads_sweep(text.replace("seed = 7", "seed = 8"))
    assert other.columns != a.columns and other.fingerprint != a.fingerprint
    omegas = [c["fault.omega"] for c in a.columns]
    assert all(1.0 <= w <= 2.0 for w in omegas)
    assert {"agents.x0[0]", "agents.x0[3]", "controller.rho1", "controller.gamma1", "draw"} <= set(a.columns[0])
    # The same draws repeat at every grid point (common random numbers across the grid).
    assert a.columns[0]["fault.omega"] == a.columns[4]["fault.omega"]


@pytest.mark.parametrize(
    "text, message",
    [
        ('base = "case3"', "base: no built-in scenario or file named 'case3'"),
        ('base = "case1"\nchunk = 3', "chunk: unknown key; did you mean 'chunk_size'?"),
        ('base = "case1"\ndirections = "some"', "directions: unknown option 'some'"),
        ('base = "case1"\n[grid]\n"plant.rho1" = [1.0]', "controller.<field> or implementation.<field>"),
        ('base = "case1"\n[grid]\n"controller.basis" = [1.0]', "controller has no numeric setting 'basis'"),
        ('base = "case1"\n[grid]\n"controller.rho1" = []', "expected a non-empty list of values"),
        ('base = "case1"\n[grid]\n"agents.x0" = [[1.0, 2.0]]', 'grid."agents.x0"[0]: expected 4 numbers, got 2'),
        ('base = "case1"\ndirections = "all"\n[grid]\n"agents.a2" = [1.0]', "the signs of agents.a2 are set by"),
        (
            'base = "case1"\n[random]\ndraws = 2\n[random.vary]\n"fault.omega" = { uniform = [2.0, 1.0] }',
            "expected [low, high] with low < high",
        ),
        (
            'base = "case1"\n[random]\ndraws = 2\n[random.vary]\n"fault.omega" = { gamma = [2.0, 1.0] }',
            "unknown key",
        ),
        (
            'base = "case1"\n[random]\ndraws = 50\nseed = 1\n[random.vary]\n"fault.omega" = { normal = [0.1, 1.0] }',
            "omega",
        ),
        ('base = "case1"\n[grid]\n"controller.rho1" = [-1.0]', "run 0: rho1"),
        ('base = "case1"\nt1 = "long"', "t1: expected a number"),
        ('base = "case1"\nmethod = "RK4"', "method: unknown option 'RK4'"),
        ('base = "case1"\nstep_control = "PID"', "step_control: unknown option 'PID'"),
        ("base = [", "invalid TOML"),
    ],
)
def test_bad_sweep_files_get_one_line_naming_the_key(text, message):
    with pytest.raises(SweepError) as info:
        loads_sweep(text, source="s.toml")
    text = str(info.value)
    assert text.startswith("s.toml: ") and message in text and "\n" not in text


@pytest.mark.parametrize(
    "text, message",
    [
        ('base = "case1"\nverify = "some"', 'verify: expected false, "all" or a number'),
        ('base = "case1"\nverify = 0', "verify: must be >= 1"),
        ('base = "case1"\nverify = 2\nverify_factor = 0.5', "verify_factor: must be > 1"),
    ],
)
def test_bad_verify_settings_are_refused(text, message):
    with pytest.raises(SweepError, match=message):
        loads_sweep(text, source="s.toml")


def test_the_sweep_sets_the_integrator_of_every_run_over_the_base():
    base = loads_sweep(SMALL)
    sweep = loads_sweep(SMALL.replace("t1 = 1.0", 't1 = 1.0\nmethod = "DOP853"\nstep_control = "PI"\nrtol = 1e-7'))
    assert (base.solver.method, base.solver.step_control) == ("RK45", "I")
    assert (sweep.solver.method, sweep.solver.step_control, sweep.solver.rtol) == ("DOP853", "PI", 1e-7)
    assert sweep.solver.atol == base.solver.atol and sweep.fingerprint != base.fingerprint


def test_ambiguous_or_inconsistent_sweep_files_are_refused():
    both = 'base = "case1"\n[grid]\n"fault.omega" = [1.0, 2.0]\n[random]\ndraws = 2\n[random.vary]\n'
    both += '"fault.omega" = { uniform = [1.0, 2.0] }\n'
    with pytest.raises(SweepError, match='random.vary."fault.omega": is also on the grid'):
        loads_sweep(both, source="s.toml")
    with pytest.raises(SweepError, match="saveat: the output step 20 s exceeds the horizon 10 s"):
        loads_sweep('base = "case1"\nt1 = 10.0\nsaveat = 20.0', source="s.toml")
    # 256 patterns x 4000 grid points: counted and refused before a single run is built.
    values = ", ".join(str(10.0 + k) for k in range(4000))
    with pytest.raises(SweepError, match="1,024,000 runs is more than 1,000,000"):
        loads_sweep(f'base = "case1"\ndirections = "all"\n[grid]\n"controller.rho1" = [{values}]', source="s.toml")


def test_one_layer_of_directions_keeps_the_base_signs_of_the_other(tmp_path):
    from mascot.scenario import builtin_scenario

    text = builtin_scenario("case1").to_toml().replace("a2 = 2.0", "a2 = [2.0, -2.0, 2.0, 2.0]")
    assert "a2 = [2.0, -2.0, 2.0, 2.0]" in text
    base = _write(tmp_path, text, "mixed.toml")
    sweep = loads_sweep(f'base = "{base.name}"\ndirections = "a1"\n', source=str(tmp_path / "s.toml"))
    assert sweep.runs == 16
    for variation, cols in zip(sweep.variations, sweep.columns, strict=True):
        np.testing.assert_array_equal(variation["agents.a2"], [2.0, -2.0, 2.0, 2.0])
        assert cols["pattern"].endswith("/+-++")


def test_verify_picks_all_runs_or_a_seeded_sample():
    assert builtin_sweep("directions-case1").verified_runs == frozenset(range(256))
    sample = loads_sweep(SMALL.replace("t1 = 1.0", "t1 = 1.0\nverify = 5\nverify_seed = 3"))
    again = loads_sweep(SMALL.replace("t1 = 1.0", "t1 = 1.0\nverify = 5\nverify_seed = 3"))
    other = loads_sweep(SMALL.replace("t1 = 1.0", "t1 = 1.0\nverify = 5\nverify_seed = 4"))
    assert len(sample.verified_runs) == 5 and sample.verified_runs == again.verified_runs
    assert sample.verified_runs != other.verified_runs
    assert loads_sweep(SMALL).verified_runs == frozenset()


def test_outcome_classes():
    from mascot.analysis.studies import outcome_of, verification_columns

    assert outcome_of("success", 0.01) == "tracked"
    assert outcome_of("success", 0.2) == "bounded"
    assert outcome_of("success", float("nan")) == "bounded"
    assert outcome_of("escaped", float("nan")) == "escaped"
    assert outcome_of("singular", float("nan")) == "singular"
    assert outcome_of("max_steps", 0.01) == "inconclusive"
    row = {"status": "success", "max_abs_dx_after_10s": 0.04}
    same = verification_columns(row, {"status": "success", "max_abs_dx_after_10s": 0.041})
    assert same["converged"] and same["outcome"] == "tracked"
    moved = verification_columns(row, {"status": "success", "max_abs_dx_after_10s": 0.06})
    assert not moved["converged"] and moved["outcome"] == "inconclusive" and moved["reference_outcome"] == "bounded"


@pytest.mark.slow
def test_a_verified_sweep_has_converged_and_outcome_columns(tmp_path):
    text = SMALL.replace("t1 = 1.0", "t1 = 1.0\nverify = 6\nverify_seed = 1")
    out = tmp_path / "verified"
    outcome = run_sweep(loads_sweep(text), out, workers=2, progress=False)
    assert outcome.complete
    frame = read_table(out)
    assert int(frame["verified"].sum()) == 6
    checked = frame[frame["verified"]]
    assert checked["converged"].notna().all() and checked["reference_status"].notna().all()
    assert frame.loc[~frame["verified"], "converged"].isna().all()
    # A run whose class the reference does not confirm is inconclusive, whatever its own class.
    assert (checked.loc[~checked["converged"].astype(bool), "outcome"] == "inconclusive").all()
    text = write_report(out, out / "report").read_text()
    assert "Verified: 6 runs re-run with rtol and atol divided by 100" in text


def test_a_relative_base_is_read_next_to_the_sweep_file(tmp_path):
    scenario = tmp_path / "mine.toml"
    from mascot.scenario import builtin_scenario

    scenario.write_text(builtin_scenario("case1").to_toml().replace('name = "case1"', 'name = "mine"'))
    spec = _write(tmp_path, 'base = "mine.toml"\ndirections = "a1"\n')
    from mascot.studies import load_sweep

    sweep = load_sweep(spec)
    assert sweep.scenario.name == "mine" and sweep.runs == 16


# ------------------------------------------------------------------------------ execution
@pytest.fixture(scope="module")
def small_reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("small") / "ref"
    outcome = run_sweep(loads_sweep(SMALL), out, workers=2, progress=False)
    assert outcome.complete and outcome.computed == 16
    return read_table(out)


def test_table_has_one_row_per_run_in_order_with_every_metric(small_reference):
    frame = small_reference
    assert list(frame["run"]) == list(range(16))
    assert frame["pattern"].iloc[0] == "++++/++++" and frame["n_negative"].max() == 4
    for column in ("status", "t_final", "steps", "iae", "peak_abs_u", "controller.rho1"):
        assert column in frame
    assert set(frame["status"]) <= {"success", "escaped", "singular", "step_too_small", "max_steps", "diverged"}
    assert set(frame["outcome"]) <= {"tracked", "bounded", "escaped", "singular", "inconclusive"}
    assert not frame["verified"].any() and frame["converged"].isna().all()
    assert set(frame["failing_agent"]) <= {0, 1, 2, 3, 4}
    assert frame.attrs["sweep"]["n_agents"] == 4 and frame.attrs["sweep"]["runs"] == 16


def test_resume_computes_only_missing_chunks_and_gives_the_same_table(tmp_path, small_reference):
    out = tmp_path / "sweep"
    sweep = loads_sweep(SMALL)
    first = run_sweep(sweep, out, workers=2, progress=False)
    assert first.computed == 16
    again = run_sweep(sweep, out, workers=2, progress=False)
    assert again.computed == 0 and again.complete
    (out / "parts" / "part-00002.parquet").unlink()
    (out / TABLE).unlink()
    third = run_sweep(sweep, out, workers=1, progress=False)
    assert third.computed == 3
    pd.testing.assert_frame_equal(read_table(out), small_reference)


def test_a_folder_of_another_sweep_is_refused(tmp_path):
    out = tmp_path / "sweep"
    run_sweep(loads_sweep(SMALL), out, workers=1, progress=False)
    with pytest.raises(SweepError, match="holds another sweep"):
        run_sweep(loads_sweep(SMALL.replace("t1 = 1.0", "t1 = 0.5")), out, workers=1, progress=False)


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_table(tmp_path, small_reference):
    pytest.importorskip("distributed")
    out = tmp_path / "dask"
    outcome = run_sweep(loads_sweep(SMALL), out, workers=2, dask="local", progress=False)
    assert outcome.complete and outcome.computed == 16
    pd.testing.assert_frame_equal(read_table(out), small_reference)


def test_dask_with_an_unreachable_scheduler_says_so(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr("mascot.studies.execute.DASK_CONNECT_TIMEOUT_S", 2)
    with pytest.raises(SweepError, match="--dask: cannot reach a scheduler"):
        run_sweep(loads_sweep(SMALL), tmp_path / "x", dask="tcp://127.0.0.1:9", progress=False)


@pytest.fixture(scope="module")
def interrupted_reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("interrupted")
    spec = _write(folder, INTERRUPTED)
    code = main(["sweep", str(spec), "--out", str(folder / "ref"), "--no-progress", "--workers", "2"])
    assert code == 0
    return spec, read_table(folder / "ref")


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_sweep_stopped_by_a_signal_resumes_to_the_uninterrupted_table(tmp_path, interrupted_reference, signum):
    spec, reference = interrupted_reference
    out = tmp_path / "sweep"
    command = [sys.executable, "-m", "mascot.cli", "sweep", str(spec), "--out", str(out), "--no-progress"]
    command += ["--workers", "2"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    parts = out / "parts"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (parts.exists() and any(parts.glob("part-*.parquet"))):
        time.sleep(0.05)
    process.send_signal(signum)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 128 + signum, err
    assert f"interrupted by {signal.Signals(signum).name}" in err
    done = sorted(parts.glob("part-*.parquet"))
    assert 0 < len(done) < 16, "the signal should land mid-way"
    assert not (out / TABLE).exists()
    assert not list(parts.glob(".*tmp")), "no half-written part may remain"
    resumed = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert f"({len(done) * 2} were on disk)" in resumed.stdout
    pd.testing.assert_frame_equal(read_table(out), reference)


@pytest.mark.slow
def test_a_sigkilled_sweep_leaves_no_process_and_resumes_to_the_uninterrupted_table(tmp_path, interrupted_reference):
    psutil = pytest.importorskip("psutil")
    spec, reference = interrupted_reference
    out = tmp_path / "sweep"
    command = [sys.executable, "-m", "mascot.cli", "sweep", str(spec), "--out", str(out), "--no-progress"]
    command += ["--workers", "2"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    parts = out / "parts"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (parts.exists() and any(parts.glob("part-*.parquet"))):
        time.sleep(0.05)
    family = psutil.Process(process.pid).children(recursive=True)
    assert len(family) >= 2, "the workers (and the resource tracker) should be running"
    process.kill()
    process.wait(timeout=10)
    time.sleep(5.0)
    alive = [p for p in family if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    assert not alive, [p.cmdline()[:3] for p in alive]
    resumed = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    pd.testing.assert_frame_equal(read_table(out), reference)


def test_a_part_copied_over_another_is_detected_and_computed_again(tmp_path, small_reference):
    out = tmp_path / "sweep"
    sweep = loads_sweep(SMALL)
    run_sweep(sweep, out, workers=2, progress=False)
    parts = out / "parts"
    (parts / "part-00002.parquet").write_bytes((parts / "part-00001.parquet").read_bytes())
    (out / TABLE).unlink()
    again = run_sweep(sweep, out, workers=1, progress=False)
    assert again.computed == 3
    pd.testing.assert_frame_equal(read_table(out), small_reference)
    # A part of another sweep (the manifest removed, the folder reused) is computed again too.
    other = loads_sweep(SMALL.replace("t1 = 1.0", "t1 = 0.5"))
    (out / "manifest.json").unlink()
    (out / TABLE).unlink()
    outcome = run_sweep(other, out, workers=2, progress=False)
    assert outcome.computed == 16
    assert read_table(out).attrs["sweep"]["fingerprint"] == other.fingerprint


# ------------------------------------------------------------------------------ reports, CLI
def test_report_of_a_direction_study_has_the_heat_map_and_the_summary(tmp_path, small_reference):
    study = write_report(small_reference, tmp_path / "report")
    text = study.read_text()
    assert "## By number of negative control directions" in text
    assert "Outcomes: tracked" in text and "(sum 16)" in text and "sign_patterns.png" in text
    assert "Integrator: RK45 (I step control) rtol 1e-06, atol 1e-09, at most 3,000,000 steps." in text
    assert (tmp_path / "report" / "sign_patterns.png").stat().st_size > 10_000
    assert (tmp_path / "report" / "metric_distributions.png").exists()


def test_report_of_a_two_dimensional_grid_has_a_parameter_map(tmp_path):
    text = """
base = "case1"
chunk_size = 4
t1 = 1.0
[grid]
"controller.rho1" = [20.0, 50.0]
"controller.gamma1" = [5.0, 10.0]
"""
    out = tmp_path / "grid"
    run_sweep(loads_sweep(text), out, workers=2, progress=False)
    study = write_report(out, out / "report")
    assert (out / "report" / "parameter_map.png").exists()
    assert "| controller.rho1, controller.gamma1 |" in study.read_text()


def test_cli_sweep_and_report(tmp_path, capsys):
    spec = _write(tmp_path, SMALL)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "s"), "--no-progress", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "sweep small: 16 runs in chunks of 3" in out and "16 runs computed (0 were on disk)" in out
    page = (tmp_path / "s" / "index.html").read_text()  # one page: the study's tables and figures embedded
    figures = list((tmp_path / "s").rglob("*.png"))
    assert figures and page.count("data:image/png;base64,") == len(figures) and "https://" not in page
    assert main(["report", str(tmp_path / "s"), "--out", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "study.md").exists()
    assert main(["report", str(tmp_path / "missing")]) == 2
    assert "no sweep table" in capsys.readouterr().err
    bad = _write(tmp_path, 'base = "case1"\ngrid = 3\n', "bad.toml")
    assert main(["sweep", str(bad), "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mascot: error: {bad}: grid: expected a table") and err.count("\n") == 1
    assert main(["sweep", str(spec), "--out", str(tmp_path / "w"), "--workers", "0"]) == 2


def test_workers_must_import_the_calling_script_safely(tmp_path):
    # Worker processes import the caller's script: a script without a main guard gets a clear error.
    script = tmp_path / "unguarded.py"
    script.write_text(
        "from mascot.studies import loads_sweep, run_sweep\n"
        f"run_sweep(loads_sweep({SMALL!r}), {str(tmp_path / 'o')!r}, workers=1, progress=False)\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode != 0
    assert "if __name__ == '__main__'" in done.stderr


def test_a_run_whose_class_changes_is_compared_again_one_round_tighter(monkeypatch):
    """run_chunk's rounds, with the simulator replaced by a table of outcomes per tolerance."""
    import mascot.pipeline as batch_module
    from mascot.pipeline import BatchResult
    from mascot.studies.execute import run_chunk

    def row(status, error):
        return {"run": 0, "status": status, "t_final": 30.0, "steps": 1, "max_abs_dx_after_10s": error}

    outcomes = {  # per run: its rows at rtol 1e-6, 1e-8, 1e-10
        0: [row("success", 0.01), row("success", 0.011), row("success", 0.011)],  # confirmed at once
        1: [row("escaped", float("nan")), row("success", 0.2), row("success", 0.21)],  # confirmed one round later
        2: [row("success", 0.01), row("escaped", float("nan")), row("success", 0.5)],  # never: inconclusive
    }
    level = {1e-6: 0, 1e-8: 1, 1e-10: 2}

    def fake(problem, controller, variations, *, solver, **kw):
        k = level[min(level, key=lambda r: abs(np.log(r / solver.rtol)))]
        return BatchResult([outcomes[int(v["controller.rho1"]) - 10][k] for v in variations], None, 0.0)

    monkeypatch.setattr(batch_module, "simulate_batch", fake)
    sweep = loads_sweep(SMALL)
    from mascot.analysis.verification import tightened

    solvers = [tightened(sweep.solver, 100.0), tightened(tightened(sweep.solver, 100.0), 100.0)]
    variations = [{"controller.rho1": 10.0 + k} for k in range(3)]
    task = {
        "index": 0, "base_toml": sweep.scenario.to_toml(), "allow_python": False, "t1": 30.0, "saveat": 0.01,
        "solver": sweep.solver, "variations": variations, "columns": [{"run": k} for k in range(3)],
        "verify": [0, 1, 2], "verify_solvers": solvers,
    }  # fmt: skip
    _, rows = run_chunk(task)
    first, second, third = rows
    assert first["outcome"] == "tracked" and first["converged"] and first["verify_rounds"] == 1
    assert first["rtol"] == pytest.approx(1e-6)
    assert second["outcome"] == "bounded" and second["converged"] and second["verify_rounds"] == 2
    assert second["rtol"] == pytest.approx(1e-8) and second["status"] == "success"  # the confirmed values
    assert third["outcome"] == "inconclusive" and not third["converged"] and third["status"] == "success"
    assert third["rtol"] == pytest.approx(1e-6)  # never confirmed: the run as asked
