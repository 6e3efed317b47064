"""The command line, and the README's and the docs' examples (so they cannot rot)."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from mascot.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_readme_python_example_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the example saves a figure
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README has no python example"
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})
    assert (tmp_path / "case1-mixed.png").stat().st_size > 10_000


def test_docs_sweep_example_expands_to_the_stated_runs():
    from mascot.studies import loads_sweep

    text = (ROOT / "docs" / "guide" / "sweeps.md").read_text()
    (block,) = [b for b in re.findall(r"```toml\n(.*?)```", text, flags=re.S) if "[random.vary]" in b]
    sweep = loads_sweep(block, source="my-sweep.toml")
    assert sweep.runs == 16 * 3 * 2 * 10
    assert sweep.grid_keys == ("controller.rho1", "controller.gamma1")
    # One short run of the expanded sweep goes through the batch simulator as written.
    import mascot

    batch = mascot.simulate_batch(
        sweep.scenario.problem, sweep.scenario.controller, sweep.variations[-2:], t1=0.5, solver=sweep.solver
    )
    assert [row["status"] for row in batch.rows] == ["success", "success"]


def test_docs_tuning_example_reads_as_stated():
    from mascot.tuning import loads_tuning

    text = (ROOT / "docs" / "guide" / "tuning.md").read_text()
    (block,) = [b for b in re.findall(r"```toml\n(.*?)```", text, flags=re.S) if "[search]" in b]
    tuning = loads_tuning(block, source="my-tuning.toml")
    assert tuning.evaluation.runs == 16 and tuning.validation_sweep("case1", "v").runs == 256
    assert tuning.parameter_names() == ["controller.rho1"] + [f"controller.gamma1[{i}]" for i in range(4)]
    assert tuning.constraint_names == ("finishes", "tracks", "peak_abs_u", "saturated_tracks")
    assert [o.name for o in tuning.objectives] == ["tracking_rate"] and tuning.sampler == "tpe"


@pytest.mark.slow
def test_docs_scenario_example_loads_and_runs():
    import mascot
    from mascot.scenario import loads_scenario

    text = (ROOT / "docs" / "guide" / "scenario-files.md").read_text()
    block = next(b for b in re.findall(r"```toml\n(.*?)```", text, flags=re.S) if "[agents]" in b)
    sc = loads_scenario(block, source="three-ships.toml")
    assert sc.problem.n == 3 and sc.problem.actuator.time_varying
    r = mascot.simulate(sc.problem, sc.controller, t1=2.0, solver=sc.solver)
    assert r.success


def test_readme_quick_start_commands_match_ci():
    text = (ROOT / "README.md").read_text()
    quick = text.split("## Quick start", 1)[1].split("```", 2)[1]
    assert "mascot reproduce --out out" in quick
    assert "python -m pytest" in quick
    ci = (ROOT / ".ci" / "run").read_text()
    assert "python -m pytest " in ci and "python -m pytest -m slow" in ci  # CI runs both tiers
    import tomllib

    pytest_options = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert "-m 'not slow'" in pytest_options["addopts"]  # the README's command is the default tier
    assert any(marker.startswith("slow:") for marker in pytest_options["markers"])


def test_run_writes_every_artefact(tmp_path, capsys):
    code = main(["run", "case1", "--t1", "3", "--out", str(tmp_path), "--no-progress", "--formats", "png,pdf"])
    assert code == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert {"metrics.json", "results.nc", "summary.md", "fig03_x.png", "fig09_W2_norm.pdf"} <= names
    report = json.loads((tmp_path / "metrics.json").read_text())
    assert report["status"] == "success" and len(report["metrics"]["agents"]) == 4
    assert "| worst |" in (tmp_path / "summary.md").read_text()
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["run", "case1", "--alpha-dot", "implicit", "--out", "x"], "invalid choice: 'implicit'"),
        (["run", "case1", "--t1", "-1", "--out", "x"], "expected a finite number > 0"),
        (["run", "case1", "--formats", "gif", "--out", "x"], "unknown figure format 'gif'"),
        (["reproduce"], "the following arguments are required: --out"),
        (["reproduce", "--out", "x", "--multirate"], "--multirate: mascot reproduce runs the paper's solver"),
        (["reproduce", "--out", "x", "--step-control", "PI"], "--step-control: mascot reproduce runs the paper's"),
    ],
)
def test_cli_rejects_bad_arguments(argv, message, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert message in capsys.readouterr().err


def test_run_of_a_missing_scenario_file_says_so(capsys):
    assert main(["run", "case3", "--out", "x"]) == 2
    assert "mascot: error: case3: cannot read" in capsys.readouterr().err


def test_help_is_available_from_the_entry_point():
    out = subprocess.run([sys.executable, "-m", "mascot.cli", "--help"], capture_output=True, text=True, check=True)
    assert "reproduce" in out.stdout and "run" in out.stdout


def test_output_folders_are_checked_before_anything_is_computed(tmp_path, capsys):
    a_file = tmp_path / "file.txt"
    a_file.write_text("not a folder")
    for argv in (
        ["run", "case1", "--t1", "1", "--out", str(a_file)],
        ["run", "case1", "--t1", "1", "--out", str(a_file / "below")],
        ["compare", "--case", "case1", "--t1", "1", "--out", str(a_file)],
        ["reproduce", "--out", str(a_file)],
        ["sweep", "directions-case1", "--out", str(a_file)],
    ):
        assert main([*argv, "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("mascot: error: --out: ") and "is a file" in err and err.count("\n") == 1, err
    assert main(["init", str(tmp_path / "missing" / "mine")]) == 2
    assert "not an existing folder" in capsys.readouterr().err


def test_a_reused_output_folder_keeps_no_figure_of_the_earlier_run(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "fig99_old.png").write_bytes(b"old")
    (out / "notes.txt").write_text("mine")
    assert main(["run", "case1", "--t1", "1", "--out", str(out), "--no-progress"]) == 0
    names = {p.name for p in out.iterdir()}
    assert "fig99_old.png" not in names and "notes.txt" in names and "fig03_x.png" in names


def test_report_of_a_file_that_is_not_a_sweep_table_says_so(tmp_path, capsys):
    garbage = tmp_path / "runs.parquet"
    garbage.write_bytes(b"PAR1 garbage")
    assert main(["report", str(garbage)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mascot: error: {garbage}: not a readable Parquet table") and err.count("\n") == 1
