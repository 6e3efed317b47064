"""Tuning: the file reader's errors, pruning bounds, determinism, resume after SIGKILL, outputs."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mascot.cli import main
from mascot.problem.faults import Chain, DeadZone, NoFault, Saturation
from mascot.scenario import load_scenario
from mascot.studies import loads_sweep
from mascot.tuning import BUILTIN_TUNINGS, TuningError, builtin_tuning, loads_tuning, read_trials, tune
from mascot.tuning.evaluate import _cannot_beat, saturated
from mascot.tuning.report import write_tuning_report
from mascot.tuning.run import JOURNAL, _hardness_order, _summary, pareto_mask

# Three sign patterns of a_i2, 2 s each: a trial costs a few hundredths of a second.
SMALL = """
name = "small"
base = "case1"
trials = 8
seed = 3
batch = 2
startup_trials = 2
t1 = 2.0
rtol = 1e-5
atol = 1e-8
max_steps = 20000
[evaluate]
directions = "a2"
patterns = 3
patterns_seed = 1
[search]
"controller.rho1" = { low = 5.0, high = 80.0, log = true }
"controller.rho2" = { low = 2.0, high = 30.0 }
[[objective]]
metric = "iae"
over = "worst"
[constraints]
peak_abs_u = 3000.0
[validate]
enabled = false
"""

# Long enough (40 trials of 6 runs) that a SIGKILL lands mid-tuning.
LONGER = (
    SMALL.replace("trials = 8", "trials = 40").replace("patterns = 3", "patterns = 6").replace("t1 = 2.0", "t1 = 3.0")
)

VOLATILE = ["wall_s"]


def _write(tmp_path: Path, text: str, name: str = "tune.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _stable(frame: pd.DataFrame) -> pd.DataFrame:
    return frame.drop(columns=VOLATILE).reset_index(drop=True)


# ------------------------------------------------------------------------------ the file
@pytest.mark.parametrize(
    "change, message",
    [
        (("trials = 8", "trials = 8\nbogus = 1"), "small: bogus: unknown key"),
        (("low = 5.0, high = 80.0", "low = 80.0, high = 5.0"), 'search."controller.rho1": expected low < high'),
        (('metric = "iae"', 'metric = "peak_u"'), "objective[0].metric: unknown option 'peak_u'; did you mean"),
        (('over = "worst"', 'over = "median"'), "objective[0].over: unknown option 'median'"),
        (('"controller.rho1"', '"controller.rho9"'), "the controller has no numeric setting 'rho9'"),
        (('"controller.rho1"', '"agents.x0"'), 'search."agents.x0": expected controller.<field>'),
        (('directions = "a2"', 'directions = "some"'), "evaluate.directions: unknown option 'some'"),
        (("patterns = 3", "patterns = 30"), "evaluate.patterns: a sample of 30 from 16 sign patterns"),
        (("peak_abs_u = 3000.0", "peak_abs_u = -1.0"), "constraints.peak_abs_u: must be > 0"),
        (("peak_abs_u = 3000.0", "peak = 1.0"), "constraints.peak: unknown key"),
        (("batch = 2", 'batch = 2\nsampler = "cmaes"'), "sampler: cmaes takes no constraints"),
        (("low = 2.0, high = 30.0", "low = -2.0, high = 30.0"), 'search."controller.rho2".low: not a valid rho2'),
        (("low = 5.0, high = 80.0, log = true", "low = 0.0, high = 80.0, log = true"), "needs low > 0"),
        (('metric = "iae"\nover = "worst"', 'metric = "tracking_rate"\nover = "worst"'), "over applies to run"),
        (('metric = "iae"', 'metric = "max_abs_dx_after_10s"'), "needs a horizon past 10 s; t1 is 2"),
    ],
)
def test_a_bad_tuning_file_gets_one_line_naming_the_key(change, message):
    old, new = change
    assert old in SMALL
    with pytest.raises(TuningError) as info:
        loads_tuning(SMALL.replace(old, new, 1), source="small")
    text = str(info.value)
    assert message in text, text
    assert "\n" not in text


def test_every_shipped_tuning_file_reads_and_names_what_it_searches():
    for name in BUILTIN_TUNINGS:
        tuning = builtin_tuning(name)
        assert tuning.name == name
        assert tuning.search and tuning.objectives
        assert all(p.key.startswith("controller.") for p in tuning.search)
    directions = builtin_tuning("tune-case1-directions")
    assert directions.evaluation.runs == 16
    assert directions.validation_sweep("case1", "v").runs == 256  # validated on every pattern


def test_a_sample_of_sign_patterns_is_seeded_and_kept_in_order():
    text = 'base = "case1"\ndirections = "all"\npatterns = 10\npatterns_seed = 4\nt1 = 1.0\n'
    first, again = loads_sweep(text), loads_sweep(text)
    labels = [c["pattern"] for c in first.columns]
    assert labels == [c["pattern"] for c in again.columns] and len(set(labels)) == 10
    every = [c["pattern"] for c in loads_sweep(text.replace("patterns = 10\npatterns_seed = 4\n", "")).columns]
    assert [every.index(p) for p in labels] == sorted(every.index(p) for p in labels)
    assert labels != [c["pattern"] for c in loads_sweep(text.replace("seed = 4", "seed = 5")).columns]
    with pytest.raises(ValueError, match='patterns: samples the sign patterns of directions = "all"'):
        loads_sweep('base = "case1"\npatterns = 3\n')


# ------------------------------------------------------------------------------ pieces
def test_pruning_bounds_never_prune_a_trial_that_could_still_beat_the_best():
    runs = [{"outcome": "tracked", "status": "success", "iae": 2.0}, {"outcome": "bounded", "status": "success",
            "iae": 5.0}]  # fmt: skip
    rate = {"metric": "tracking_rate", "over": None}
    # 1 of 2 done tracks, 2 runs left of 4: at most 3/4 can track.
    assert not _cannot_beat(rate, runs, 4, 0.75)
    assert _cannot_beat(rate, runs, 4, 0.76)
    worst = {"metric": "iae", "over": "worst"}
    assert not _cannot_beat(worst, runs, 4, 5.0) and _cannot_beat(worst, runs, 4, 4.99)
    mean = {"metric": "iae", "over": "mean"}  # (2 + 5) / 4 = 1.75 at least
    assert not _cannot_beat(mean, runs, 4, 1.75) and _cannot_beat(mean, runs, 4, 1.7)
    assert not _cannot_beat(mean, runs, 4, None)


def test_constraint_violations_are_zero_only_when_every_run_meets_them_and_graded_otherwise():
    tuning = loads_tuning(SMALL)
    n = tuning.evaluation.runs
    ok = {"status": "success", "outcome": "bounded", "error": 0.2, "peak_abs_u": 10.0, "iae": 1.0, "t_final": 2.0}
    assert _summary(tuning, [dict(ok, run=k) for k in range(n)], None)["violations"] == [0.0, 0.0]
    high = dict(ok, peak_abs_u=30_000.0)  # one decade over the bound
    summary = _summary(tuning, [high] + [ok] * (n - 1), None)
    assert summary["violations"][1] == pytest.approx(1.0 / n) and not summary["feasible"]
    failed = dict(ok, status="escaped", outcome="escaped", t_final=1.0)  # half the horizon of 2 s
    worse = _summary(tuning, [failed] + [ok] * (n - 1), None)["violations"]
    assert worse[0] == pytest.approx(0.5 / n) and worse[1] == pytest.approx(3.5 / n)
    sooner = _summary(tuning, [dict(failed, t_final=0.5)] + [ok] * (n - 1), None)["violations"]
    assert sooner[0] > worse[0] and sooner[1] > worse[1] > summary["violations"][1]
    pruned = _summary(tuning, [ok], "peak_abs_u fails in run 0")
    assert pruned["violations"][0] == pytest.approx((n - 1) / n) and not pruned["feasible"]


def test_hardness_order_puts_failures_first_then_untracked_runs_by_error():
    frame = pd.DataFrame(
        {"run": [0, 1, 2, 3], "status": ["success", "escaped", "success", "success"],
         "outcome": ["tracked", "escaped", "bounded", "bounded"], "error": [0.01, math.nan, 0.2, 0.9]}
    )  # fmt: skip
    assert _hardness_order(frame) == [1, 3, 2, 0]


def test_pareto_mask_keeps_exactly_the_non_dominated_rows():
    values = np.array([[1.0, 5.0], [2.0, 2.0], [3.0, 3.0], [5.0, 1.0], [2.0, 2.0]])
    np.testing.assert_array_equal(pareto_mask(values), [True, True, False, True, True])


def test_saturation_is_chained_after_the_fault():
    dz = DeadZone(1.5, 0.3, 0.1)
    chained = saturated(dz, 100.0)
    assert isinstance(chained, Chain) and chained.stages == (dz, Saturation(100.0))
    assert saturated(NoFault(), 5.0) == Saturation(5.0)
    u = np.array([-1000.0, 0.0, 0.2, 10.0, 1000.0])
    np.testing.assert_allclose(chained(u), np.clip(dz(u), -100, 100))


# ------------------------------------------------------------------------------ running
@pytest.fixture(scope="module")
def small_tuned(tmp_path_factory):
    out = tmp_path_factory.mktemp("small") / "tune"
    tuning = loads_tuning(SMALL)
    outcome = tune(tuning, out, workers=2, progress=False)
    return tuning, out, outcome


def test_a_tuning_writes_its_trials_best_scenario_and_report(small_tuned):
    tuning, out, outcome = small_tuned
    assert outcome.complete and outcome.computed == 8 and outcome.interrupted is None
    frame = read_trials(out)
    assert frame["trial"].tolist() == list(range(8))
    assert set(frame["state"]) <= {"complete", "pruned"}
    assert {"controller.rho1", "controller.rho2", "worst_iae", "violation_finishes", "violation_peak_abs_u"} <= set(
        frame.columns
    )
    # The base (the paper's gains) is evaluated on every run; each trial on as many as it needed.
    baseline = pd.read_parquet(out / "baseline.parquet")
    assert len(baseline) == tuning.evaluation.runs == 3
    assert (frame["runs_evaluated"] <= 3).all()
    assert (frame.loc[frame["state"] == "complete", "runs_evaluated"] == 3).all()
    for row in frame[frame["state"] == "pruned"].to_dict("records"):
        assert row["runs_evaluated"] < 3 and row["pruned_reason"]
    # The chosen trial is the best feasible one, and best.toml runs it as it is.
    feasible = frame[(frame["state"] == "complete") & frame["feasible"]]
    assert outcome.best is not None and outcome.best["worst_iae"] == feasible["worst_iae"].min()
    scenario = load_scenario(out / "best.toml")
    assert float(np.asarray(scenario.controller.rho1).flat[0]) == pytest.approx(outcome.best["controller.rho1"])
    assert scenario.t1 == 30.0  # the base's own horizon: mascot run reproduces the base with new gains
    report = write_tuning_report(tuning, out)
    text = report.read_text()
    assert f"## Chosen: trial {int(outcome.best['trial'])}" in text and "| controller.rho1 | 50 |" in text
    for name in ("history.png", "front.png"):
        assert (report.parent / name).stat().st_size > 10_000


def test_same_seed_and_batch_give_the_same_trials_table_whatever_the_workers(tmp_path, small_tuned):
    tuning, out, _ = small_tuned
    again = tune(loads_tuning(SMALL), tmp_path / "again", workers=1, progress=False)
    assert again.complete
    pd.testing.assert_frame_equal(_stable(read_trials(tmp_path / "again")), _stable(read_trials(out)))
    other = tune(loads_tuning(SMALL.replace("seed = 3", "seed = 4")), tmp_path / "other", workers=2, progress=False)
    assert other.complete
    assert not read_trials(tmp_path / "other")["controller.rho1"].equals(read_trials(out)["controller.rho1"])


def test_a_finished_tuning_is_not_computed_again_and_a_longer_one_goes_on(small_tuned, tmp_path):
    tuning, out, _ = small_tuned
    assert tune(tuning, out, workers=2, progress=False).computed == 0
    with pytest.raises(TuningError, match="holds another tuning"):
        tune(loads_tuning(SMALL.replace("seed = 3", "seed = 9")), out, workers=1, progress=False)


@pytest.fixture(scope="module")
def longer_reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("longer")
    spec = _write(folder, LONGER)
    outcome = tune(loads_tuning(LONGER), folder / "tune", workers=2, progress=False)
    assert outcome.complete
    return spec, read_trials(folder / "tune")


def _start_and_wait(spec: Path, out: Path, told: int, **popen):
    """Start ``mascot tune`` on 2 workers and return once ``told`` trials are in its journal."""
    command = [sys.executable, "-m", "mascot.cli", "tune", str(spec), "--out", str(out), "--no-progress"]
    command += ["--workers", "2"]
    process = subprocess.Popen(command, **popen)
    journal = out / JOURNAL
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and not (journal.exists() and journal.read_text().count('"op_code":6') >= told):
        time.sleep(0.02)
    return command, process


@pytest.mark.slow
def test_a_sigkilled_tuning_resumes_with_no_trial_lost_or_repeated(tmp_path, longer_reference):
    psutil = pytest.importorskip("psutil")
    spec, reference = longer_reference
    out = tmp_path / "tune"
    # Kill once some trials are told and others are still being evaluated.
    command, process = _start_and_wait(spec, out, told=6, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    family = psutil.Process(process.pid).children(recursive=True)
    process.kill()
    process.wait(timeout=10)
    time.sleep(3.0)
    assert not [p for p in family if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    told = read_trials(out) if (out / "trials.parquet").exists() else pd.DataFrame({"trial": []})
    assert len(told) < 40, "the kill should land before the end"
    cut = _asked_without_all_parameters(out)
    resumed = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    frame = read_trials(out)
    assert frame["trial"].tolist() == list(range(40))  # none lost, none repeated
    if not cut:
        pd.testing.assert_frame_equal(_stable(frame), _stable(reference))
    else:  # killed inside Optuna's ask: the cut trial's parameters are drawn again on resume
        before = min(cut)
        pd.testing.assert_frame_equal(
            _stable(frame[frame["trial"] < before]), _stable(reference[reference["trial"] < before])
        )
        assert frame[["controller.rho1", "controller.rho2"]].notna().all().all()


def _asked_without_all_parameters(out: Path) -> list[int]:
    """Trials of the journal in ``out`` created but not given every parameter (a kill inside an ask)."""
    import optuna

    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(out / JOURNAL)))
    study = optuna.load_study(study_name="small", storage=storage)
    return [t.number for t in study.get_trials(deepcopy=False) if len(t.params) < 2]


@pytest.mark.slow
def test_a_tuning_stopped_by_sigterm_exits_143_and_resumes_to_the_same_table(tmp_path, longer_reference):
    spec, reference = longer_reference
    out = tmp_path / "tune"
    command, process = _start_and_wait(spec, out, told=4, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 143, err
    assert "interrupted by SIGTERM" in err and "run the same command to resume" in err
    resumed = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    pd.testing.assert_frame_equal(_stable(read_trials(out)), _stable(reference))


def test_the_cli_tunes_and_reports(tmp_path, capsys):
    spec = _write(tmp_path, SMALL.replace("trials = 8", "trials = 4"))
    assert main(["tune", str(spec), "--out", str(tmp_path / "out"), "--workers", "1", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "# Tuning: small" in text and "Trials: 4" in text
    assert (tmp_path / "out" / "report" / "summary.md").exists()
    bad = _write(tmp_path, SMALL.replace('metric = "iae"', 'metric = "nope"'), "bad.toml")
    assert main(["tune", str(bad), "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err
    assert "objective[0].metric: unknown option 'nope'" in err and err.count("\n") == 1


@pytest.mark.slow
def test_dask_workers_give_the_same_trials(tmp_path, small_tuned):
    pytest.importorskip("distributed")
    _, out, _ = small_tuned
    tuning = loads_tuning(SMALL.replace("trials = 8", "trials = 4"))
    outcome = tune(tuning, tmp_path / "dask", workers=2, dask="local", progress=False)
    assert outcome.complete
    # The first two batches do not depend on how many trials follow them.
    pd.testing.assert_frame_equal(_stable(read_trials(tmp_path / "dask")), _stable(read_trials(out)).iloc[:4])


def test_several_objectives_give_a_pareto_set_with_runnable_scenarios(tmp_path):
    text = (
        SMALL.replace("trials = 8", "trials = 6")
        .replace("startup_trials = 2", 'sampler = "nsga2"\npopulation = 2')
        .replace('over = "worst"\n', 'over = "worst"\n[[objective]]\nmetric = "peak_abs_u"\nover = "worst"\n')
        .replace("peak_abs_u = 3000.0", "saturated_tracks = 1e6\nband = 1.0")
    )
    tuning = loads_tuning(text)
    assert [o.name for o in tuning.objectives] == ["worst_iae", "worst_peak_abs_u"]
    outcome = tune(tuning, tmp_path / "t", workers=1, progress=False)
    runs = pd.read_parquet(tmp_path / "t" / "trial-runs" / "trial-00000.parquet")
    assert "saturated_outcome" in runs  # every run was repeated with |uF| <= 1e6 chained after the dead-zone
    pareto = pd.read_parquet(tmp_path / "t" / "pareto.parquet")
    values = pareto[["worst_iae", "worst_peak_abs_u"]].to_numpy()
    assert pareto_mask(values).all() and outcome.best["trial"] in set(pareto["trial"])
    for number in pareto["trial"]:
        assert load_scenario(tmp_path / "t" / "pareto" / f"trial-{int(number):05d}.toml").controller is not None


def test_the_saturated_scenario_chains_a_saturation_after_the_fault(tmp_path):
    from mascot.tuning.run import saturated_toml

    path = tmp_path / "s.toml"
    path.write_text(saturated_toml(builtin_tuning("tune-case1-saturated").scenario.to_toml(), 100.0, "s"))
    actuator = load_scenario(path).problem.shared_actuator
    assert isinstance(actuator, Chain) and actuator.stages == (DeadZone(1.5, 0.3, 0.1), Saturation(100.0))


def test_random_draws_in_the_evaluation_set_multiply_its_runs():
    draws = "[evaluate.random]\ndraws = 2\nseed = 5\n[evaluate.random.vary]\n"
    draws += '"agents.x0" = { uniform = [0.0, 0.4], per_agent = true }\n'
    text = SMALL.replace("patterns_seed = 1\n", "patterns_seed = 1\n" + draws)
    tuning = loads_tuning(text)
    assert tuning.evaluation.runs == 6 and tuning.evaluation.random_keys == ("agents.x0",)
    with pytest.raises(TuningError, match="is also varied by"):
        loads_tuning(text.replace('"agents.x0" = { uniform = [0.0, 0.4], per_agent = true }',
                                  '"controller.rho1" = { uniform = [10.0, 20.0] }'))  # fmt: skip


def test_cmaes_runs_a_single_unconstrained_objective(tmp_path):
    text = SMALL.replace("trials = 8", "trials = 4").replace("startup_trials = 2", 'sampler = "cmaes"')
    tuning = loads_tuning(text.replace("[constraints]\npeak_abs_u = 3000.0\n", ""))
    outcome = tune(tuning, tmp_path / "c", workers=1, progress=False)
    frame = read_trials(tmp_path / "c")
    assert outcome.complete and len(frame) == 4 and frame["controller.rho1"].nunique() == 4


def test_a_trial_asked_without_its_parameters_gets_them_on_resume(tmp_path, small_tuned):
    """A kill between Optuna's creation of a trial and its parameters: resume suggests them."""
    import optuna

    _, reference_out, _ = small_tuned
    out = tmp_path / "tune"
    assert tune(loads_tuning(SMALL.replace("trials = 8", "trials = 2")), out, workers=1, progress=False).complete
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(out / "study.journal")))
    study = optuna.load_study(study_name="small", storage=storage)
    study._storage.create_new_trial(study._study_id)  # trial 2, RUNNING, no parameters
    outcome = tune(loads_tuning(SMALL.replace("trials = 8", "trials = 4")), out, workers=1, progress=False)
    assert outcome.complete
    trials = read_trials(out)
    assert list(trials["trial"]) == [0, 1, 2, 3]
    names = ["controller.rho1", "controller.rho2"]
    assert trials[names].notna().all().all()
    assert trials["controller.rho1"].between(5.0, 80.0).all() and trials["controller.rho2"].between(2.0, 30.0).all()
    # The trials told before the cut are those of an uninterrupted run; the cut one is drawn afresh.
    expected = read_trials(reference_out).set_index("trial").loc[[0, 1], names].to_numpy()
    np.testing.assert_array_equal(trials[names].to_numpy()[:2], expected)
