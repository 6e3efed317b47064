"""Running a tuning: Optuna trials in batches, each trial evaluated on one worker, resumable from DIR.

Output folder::

    DIR/tuning.toml, DIR/base.toml   the resolved settings and base scenario
    DIR/manifest.json                the fingerprint (checked when resuming)
    DIR/study.journal                Optuna's journal storage: every trial asked and told
    DIR/baseline.parquet             the base parameters on every run of the set (the hardness order)
    DIR/trial-runs/trial-NNNNN.parquet   the runs each trial evaluated
    DIR/trials.parquet               every trial: parameters, objectives, constraints, state, time
    DIR/best.toml                    the chosen parameters as a scenario ``mascot run`` runs as is
    DIR/pareto.parquet, DIR/pareto/  with several objectives: the feasible Pareto set and its scenarios
    DIR/validation/trial-NNNNN, base/   the chosen and the base parameters on the full set (sweeps)
    DIR/report/                      summary.md and figures

Trials are asked ``batch`` at a time, in trial-number order, each from a sampler seeded by (seed,
trial number), and told in the same order once the batch is evaluated, so the table depends on the
seed and the batch size only, not on the workers or on interruptions. A trial asked but not told
(the process was stopped by Ctrl-C, SIGTERM or SIGKILL) keeps its parameters in the journal and is
evaluated when the tuning is resumed: none is lost or asked twice.
"""

from __future__ import annotations

import json
import math
import signal
import time
import warnings
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..analysis.studies import pareto_mask
from ..registry import plugin_modules
from ..studies.execute import (
    _DaskExecutor,
    _Interrupted,
    _ProcessExecutor,
    claim_folder,
    folder_fingerprint,
    resolve_workers,
    write_atomically,
)
from .evaluate import UNMET, evaluate_trial, shortfall
from .spec import Tuning, TuningError

__all__ = ["tune", "TuneOutcome", "read_trials", "scenario_toml"]

JOURNAL = "study.journal"
TRIALS = "trials.parquet"


@dataclass(frozen=True)
class TuneOutcome:
    """What a call of ``tune`` did.

    Attributes
    ----------
    out : Path
    trials, trials_done : int
        Trials asked for, and trials told (complete or pruned).
    computed : int
        Trials evaluated by this call.
    interrupted : str or None
        ``"SIGINT"`` or ``"SIGTERM"`` when a signal stopped it.
    wall_time_s : float
    best : dict or None
        The chosen trial's row of the trials table (None when no trial is feasible).
    validation : dict or None
        Outcome counts of the chosen and the base parameters on the full set.
    """

    out: Path
    trials: int
    trials_done: int
    computed: int
    interrupted: str | None
    wall_time_s: float
    best: dict | None
    validation: dict | None

    @property
    def complete(self) -> bool:
        return self.trials_done >= self.trials


# ------------------------------------------------------------------------------ optuna
def _optuna():
    try:
        import optuna
    except ImportError:  # pragma: no cover - optuna is a dependency
        raise TuningError("tuning needs the 'optuna' package (pip install optuna)") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    return optuna


def _sampler(tuning: Tuning, number: int):
    """The sampler that asks trial ``number``: seeded by (seed, number), so a resumed run asks the same."""
    optuna = _optuna()
    seed = int(np.random.SeedSequence([tuning.settings["seed"], number]).generate_state(1)[0])
    kind = tuning.sampler
    # Constraints reach the samplers through Trial.set_constraint (see _record).
    if kind == "tpe":
        return optuna.samplers.TPESampler(
            seed=seed, multivariate=True, n_startup_trials=tuning.settings.get("startup_trials", 10)
        )
    if kind == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=tuning.settings.get("population", 16))
    if kind == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed)
    return optuna.samplers.RandomSampler(seed=seed)


def _distributions(tuning: Tuning) -> dict:
    optuna = _optuna()
    n = tuning.scenario.problem.n
    out = {}
    for p in tuning.search:
        for name in p.names(n):
            out[name] = optuna.distributions.FloatDistribution(p.low, p.high, log=p.log)
    return out


# ------------------------------------------------------------------------------ files
def _prepare(tuning: Tuning, out: Path) -> None:
    manifest = {"fingerprint": tuning.fingerprint, "name": tuning.name, "mascot_version": __version__}
    files = {"tuning.toml": tuning.to_toml(), "base.toml": tuning.scenario.to_toml()}
    claim_folder(out, manifest, files, "tuning", TuningError)
    (out / "trial-runs").mkdir(exist_ok=True)


def _write_frame(frame, path: Path) -> None:
    write_atomically(path, lambda tmp: frame.to_parquet(tmp, index=False))


def scenario_toml(tuning: Tuning, params: dict, name: str) -> str:
    """The base scenario with the searched parameters set to ``params`` (optimiser names), as TOML."""
    import copy

    import tomli_w

    from ..scenario import loads_scenario

    settings = copy.deepcopy(tuning.scenario.settings)
    settings["name"] = name
    for key, value in tuning.variation(params).items():
        settings["controller"][key.partition(".")[2]] = value
    text = tomli_w.dumps(settings)
    loads_scenario(text, source=f"{name}.toml", allow_python=tuning.allow_python)  # it must run as is
    return text


# ------------------------------------------------------------------------------ trials
def _task(tuning: Tuning, index: int, runs: list, params: dict, prune: dict | None, common: dict) -> dict:
    return {**common, "index": index, "runs": runs, "params": params, "prune": prune, "total": tuning.evaluation.runs}


def _common(tuning: Tuning) -> dict:
    scenario = tuning.scenario
    return {
        "base_toml": scenario.to_toml(),
        "allow_python": tuning.allow_python,
        "plugins": plugin_modules(scenario.problem, scenario.controller),
        "t1": tuning.evaluation.t1,
        "saveat": tuning.evaluation.settings.get("saveat", scenario.saveat),
        "solver": tuning.evaluation.solver,
        "constraints": tuning.constraints,
    }


def _hardness_order(baseline) -> list[int]:
    """Runs the base parameters fail first, then the ones they do not track, then by falling error."""
    rank = {"tracked": 2}
    keys = []
    for row in baseline.itertuples():
        finished = row.status == "success"
        cls = rank.get(row.outcome, 1) if finished else 0
        error = row.error if math.isfinite(row.error) else math.inf
        keys.append((cls, -error, row.run))
    return [k[2] for k in sorted(keys)]


def _summary(tuning: Tuning, runs: list[dict], pruned: str | None) -> dict:
    """A trial's objectives, constraint violations and statistics from the runs it evaluated."""
    total = tuning.evaluation.runs
    finished = [v for v in runs if v["status"] == "success"]
    t0, horizon = tuning.scenario.t0, tuning.evaluation.t1 - tuning.scenario.t0

    # Each constraint's violation: the mean shortfall over the whole set, a run not evaluated (the
    # trial was pruned before it) counting as unmet; 0 means every run meets it.
    unmet = {"finishes": 1.0}
    violations = [
        (
            sum(shortfall(v, name, tuning.constraints, t0, horizon) for v in runs)
            + (total - len(runs)) * unmet.get(name, UNMET)
        )
        / total  # fmt: skip
        for name in tuning.constraint_names
    ]
    values = []
    for o in tuning.objectives:
        if o.over is None:
            key = "tracked" if o.metric == "tracking_rate" else "finished"
            count = sum(v["outcome"] == "tracked" for v in runs) if key == "tracked" else len(finished)
            values.append(count / total)
            continue
        data = np.array([v[o.metric] for v in finished], dtype=float)
        data = data[np.isfinite(data)]
        if data.size == 0:
            values.append(math.inf)
        else:
            values.append(float(data.max() if o.over == "worst" else data.mean()))
    errors = [v["error"] for v in finished if math.isfinite(v["error"])]
    peaks = [v["peak_abs_u"] for v in finished if math.isfinite(v["peak_abs_u"])]
    return {
        "values": values,
        "violations": violations,
        "feasible": pruned is None and all(x == 0 for x in violations),
        "runs_evaluated": len(runs),
        "tracked": sum(v["outcome"] == "tracked" for v in runs),
        "finished": len(finished),
        "evaluated_worst_error": max(errors) if errors else math.nan,
        "evaluated_worst_peak_abs_u": max(peaks) if peaks else math.nan,
    }


def _best_value(tuning: Tuning, trials: list, before: int, baseline: dict | None) -> float | None:
    """Best objective among feasible complete trials numbered below ``before`` (and the base)."""
    optuna = _optuna()
    if len(tuning.objectives) != 1:
        return None
    maximise = tuning.objectives[0].direction == "maximize"
    pool = [t.values[0] for t in trials if t.number < before and t.state == optuna.trial.TrialState.COMPLETE
            and t.user_attrs.get("feasible")]  # fmt: skip
    if baseline is not None and baseline["feasible"]:
        pool.append(baseline["values"][0])
    pool = [v for v in pool if math.isfinite(v)]
    if not pool:
        return None
    return max(pool) if maximise else min(pool)


def _prune_settings(tuning: Tuning, best: float | None) -> dict:
    objective = None
    if len(tuning.objectives) == 1:
        o = tuning.objectives[0]
        objective = {"metric": o.metric, "over": o.over}
    return {"enabled": tuning.settings["pruning"], "objective": objective, "best": best}


def _baseline(tuning: Tuning, out: Path, executor, common: dict, workers: int):
    """The base parameters on every run, without pruning (computed once, kept in baseline.parquet)."""
    import pandas as pd

    path = out / "baseline.parquet"
    if path.exists():
        return pd.read_parquet(path)
    runs = list(enumerate(tuning.evaluation.variations))
    parts = max(1, min(workers, len(runs)))
    tasks = [_task(tuning, k, runs[k::parts], {}, None, common) for k in range(parts)]
    rows: list[dict] = []
    for result in executor.map(tasks, evaluate_trial):
        rows.extend(result["runs"])
    frame = pd.DataFrame(sorted(rows, key=lambda v: v["run"]))
    columns = pd.DataFrame(tuning.evaluation.columns)
    frame = columns.merge(frame, on="run")
    _write_frame(frame, path)
    return frame


def _record(tuning: Tuning, study, number: int, result: dict, out: Path) -> None:
    """Tell the optimiser one evaluated trial and keep its runs."""
    import pandas as pd

    optuna = _optuna()
    summary = _summary(tuning, result["runs"], result["pruned"])
    if tuning.sampler == "cmaes" and result["pruned"] is None and not summary["feasible"]:
        # CMA-ES takes no constraints: a trial with a run that did not reach t1 is left out of its update.
        result = {**result, "pruned": "a run did not reach t1 (CMA-ES takes no constraints: told as pruned)"}
    trial = _trial(study, number)
    for key in ("violations", "feasible", "runs_evaluated", "tracked", "finished", "evaluated_worst_error",
                "evaluated_worst_peak_abs_u"):  # fmt: skip
        value = summary[key]
        trial.set_user_attr(key, None if isinstance(value, float) and not math.isfinite(value) else value)
    if tuning.sampler != "cmaes":  # CMA-ES would warn that it ignores them
        for name, value in zip(tuning.constraint_names, summary["violations"], strict=True):
            trial.set_constraint(name, value)
    trial.set_user_attr("pruned_reason", result["pruned"])
    trial.set_user_attr("wall_s", result["wall_s"])
    runs = pd.DataFrame(result["runs"])
    _write_frame(runs, out / "trial-runs" / f"trial-{number:05d}.parquet")
    if result["pruned"] is not None:
        study.tell(number, state=optuna.trial.TrialState.PRUNED)
    else:
        study.tell(number, summary["values"])


def _trial(study, number: int):
    """The Trial numbered ``number``: one asked by an earlier process (resumed) has no Trial object
    here, so it is rebuilt from its number (Optuna's storage has no public lookup by number)."""
    return _optuna().trial.Trial(study, study._storage.get_trial_id_from_study_id_trial_number(study._study_id, number))


def _complete_parameters(tuning: Tuning, study, pending, distributions: dict, stop) -> bool:
    """Suggest the parameters a trial lacks; True if any did.

    A kill between Optuna's creation of a trial and the writing of its parameters leaves a trial
    asked with some or none of them. They are suggested on resume by the trial's own seeded
    sampler, so no trial is lost; but the draw (and those of the trials after it) need not be
    the one an uninterrupted run makes, since the history the sampler sees then differs.
    """
    completed = False
    for t in pending:
        missing = [name for name in distributions if name not in t.params]
        if not missing:
            continue
        study.sampler = _sampler(tuning, t.number)
        trial = _trial(study, t.number)
        with stop.critical():
            for name in missing:
                d = distributions[name]
                trial.suggest_float(name, d.low, d.high, log=d.log)
        completed = True
    return completed


def trials_frame(tuning: Tuning, study):
    """Every told trial as a DataFrame (one row per trial, in number order)."""
    import pandas as pd

    optuna = _optuna()
    rows = []
    for t in study.get_trials(deepcopy=False):
        if t.state == optuna.trial.TrialState.RUNNING:
            continue
        row: dict[str, Any] = {"trial": t.number, "state": t.state.name.lower()}
        row.update({name: t.params.get(name, math.nan) for name in tuning.parameter_names()})
        values = t.values if t.state == optuna.trial.TrialState.COMPLETE else None
        for k, o in enumerate(tuning.objectives):
            row[o.name] = values[k] if values else math.nan
        violations = t.user_attrs.get("violations", [])
        for name, v in zip(tuning.constraint_names, violations, strict=False):
            row[f"violation_{name}"] = v
        a = t.user_attrs
        row.update(
            feasible=bool(a.get("feasible", False)),
            runs_evaluated=int(a.get("runs_evaluated", 0)),
            runs_total=tuning.evaluation.runs,
            tracked=int(a.get("tracked", 0)),
            finished=int(a.get("finished", 0)),
            evaluated_worst_error=_nan(a.get("evaluated_worst_error")),
            evaluated_worst_peak_abs_u=_nan(a.get("evaluated_worst_peak_abs_u")),
            pruned_reason=a.get("pruned_reason"),
            wall_s=float(a.get("wall_s", math.nan)),
        )
        rows.append(row)
    return pd.DataFrame(rows)


def _nan(value) -> float:
    return math.nan if value is None else float(value)


def read_trials(path: str | Path):
    """The trials table of a tuning (its folder or its ``trials.parquet``) as a DataFrame."""
    import pandas as pd

    path = Path(path)
    if path.is_dir():
        path = path / TRIALS
    if not path.exists():
        raise FileNotFoundError(f"{path}: no trials table (run the tuning first)")
    return pd.read_parquet(path)


# ------------------------------------------------------------------------------ choice and validation
def choose(tuning: Tuning, frame):
    """(the chosen row or None, the Pareto rows): the best feasible trial, or with several objectives the
    feasible Pareto set and its member with the best first objective."""
    feasible = frame[(frame["state"] == "complete") & frame["feasible"]] if len(frame) else frame
    if not len(feasible):
        return None, feasible
    signs = np.array([-1.0 if o.direction == "maximize" else 1.0 for o in tuning.objectives])
    values = feasible[[o.name for o in tuning.objectives]].to_numpy(float) * signs
    mask = pareto_mask(values)
    pareto = feasible[mask]
    order = np.lexsort(tuple(values[mask][:, k] for k in reversed(range(values.shape[1]))))
    best = pareto.iloc[order[0]].to_dict()
    return best, pareto


def saturated_toml(text: str, u_max: float, name: str) -> str:
    """A scenario's TOML with |uF| <= u_max added after every follower's fault (a ``[[fault]]`` chain)."""
    import tomllib

    import tomli_w

    settings = tomllib.loads(text)
    fault = settings.get("fault", {"type": "none"})
    stages = [fault] if isinstance(fault, dict) else list(fault)
    stages = [stage for stage in stages if stage.get("type") != "none"]
    settings["fault"] = [*stages, {"type": "saturation", "u_max": float(u_max)}]
    settings["name"] = name
    return tomli_w.dumps(settings)


def _validate(tuning: Tuning, out: Path, number: int, workers: int, dask: str | None, progress: bool) -> dict:
    """The chosen (trial ``number``) and the base parameters on the full set, by the sweep engine (and, with
    ``saturated_tracks``, both again with the saturation chained after the fault)."""
    import shutil

    from ..analysis.studies import outcomes
    from ..studies import read_table, run_sweep, write_report

    result: dict[str, Any] = {"trial": number}
    runs = [("tuned", str((out / "best.toml").resolve()), f"trial-{number:05d}"),
            ("base", tuning.settings["base"], "base")]  # fmt: skip
    u_max = tuning.constraints["saturated_tracks"]
    if u_max:
        for label, _, name in list(runs):
            text = (out / "best.toml").read_text() if label == "tuned" else tuning.scenario.to_toml()
            path = out / f"{'best' if label == 'tuned' else 'base'}-saturated.toml"
            path.write_text(saturated_toml(text, u_max, f"{tuning.name}-{name}-saturated"))
            runs.append((f"{label}_saturated", str(path.resolve()), f"{name}-saturated"))
    for label, base, name in runs:
        sweep = tuning.validation_sweep(base, f"{tuning.name}-validate-{label}")
        folder = out / "validation" / name
        if (folder / "manifest.json").exists() and folder_fingerprint(folder) != sweep.fingerprint:
            shutil.rmtree(folder)  # validated under other [validate] settings: derived data, computed again
        done = run_sweep(sweep, folder, workers=workers, dask=dask, progress=progress)
        if done.interrupted:
            return {"interrupted": done.interrupted}
        write_report(folder, folder / "report")
        table = read_table(folder)
        classes = outcomes(table, tuning.constraints["band"])
        finished = table[table["status"] == "success"]
        result[label] = {
            "runs": len(table),
            "outcomes": {k: int(v) for k, v in classes.value_counts().items()},
            "tracked": int((classes == "tracked").sum()),
            "worst_error_finished": float(finished["max_abs_dx_after_10s"].max()) if len(finished) else math.nan,
            "worst_peak_abs_u_finished": float(finished["peak_abs_u"].max()) if len(finished) else math.nan,
            "rtol": sweep.solver.rtol,
            "verified": bool(sweep.settings.get("verify", False)),
            "not_tracked": sorted(table.loc[classes != "tracked", "pattern"].tolist()) if "pattern" in table else [],
        }
    (out / "validation" / "summary.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


# ------------------------------------------------------------------------------ entry point
class _Stop:
    """SIGINT and SIGTERM as ``_Interrupted``, but never in the middle of a write to the journal: a
    signal that arrives there is raised when the write is done (an exception inside the storage's
    file lock would leave the journal locked or half written)."""

    def __init__(self) -> None:
        self.depth = 0
        self.pending: str | None = None

    def handler(self, signum, frame) -> None:
        name = signal.Signals(signum).name
        if self.depth:
            self.pending = name
            return
        raise _Interrupted(name)

    @contextmanager
    def critical(self):
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1
        if not self.depth and self.pending:
            raise _Interrupted(self.pending)


def tune(
    tuning: Tuning,
    out: str | Path,
    *,
    workers: int | None = None,
    dask: str | None = None,
    progress: bool = True,
    validate: bool = True,
) -> TuneOutcome:
    """Run (or resume) a tuning into ``out``; see the module docstring for the files.

    Parameters
    ----------
    tuning : Tuning
        From ``load_tuning`` / ``loads_tuning`` / ``builtin_tuning``.
    out : path
        The tuning's folder; a folder holding part of the same tuning is resumed.
    workers : int, optional
        Worker processes (default: one per core), or Dask workers with ``dask="local"``.
    dask : str, optional
        Address of a Dask distributed scheduler, or ``"local"``.
    progress : bool
        Show a progress bar of trials.
    validate : bool
        Run the final validation (when the file's ``[validate]`` enables it).

    Returns
    -------
    TuneOutcome
    """
    from tqdm.auto import tqdm

    optuna = _optuna()
    start = time.perf_counter()
    out = Path(out)
    workers = resolve_workers(workers, TuningError)
    _prepare(tuning, out)
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(out / JOURNAL)))
    study = optuna.create_study(
        study_name=tuning.name,
        storage=storage,
        load_if_exists=True,
        directions=[o.direction for o in tuning.objectives],
    )
    distributions = _distributions(tuning)
    common = _common(tuning)
    batch = tuning.batch
    computed, interrupted = 0, None
    running = optuna.trial.TrialState.RUNNING
    told = sum(t.state != running for t in study.get_trials(deepcopy=False))
    bar = tqdm(total=tuning.trials, initial=min(told, tuning.trials), unit="trial", desc=tuning.name,
               disable=not progress)  # fmt: skip
    executor = _DaskExecutor(dask, workers) if dask else _ProcessExecutor(workers)

    stop = _Stop()
    previous = {s: signal.signal(s, stop.handler) for s in (signal.SIGINT, signal.SIGTERM)}
    baseline_summary = None
    try:
        with executor:
            baseline = _baseline(tuning, out, executor, common, workers)
            order = _hardness_order(baseline)
            baseline_summary = _summary(tuning, baseline.to_dict("records"), None)
            runs = [(k, tuning.evaluation.variations[k]) for k in order]
            while True:
                trials = study.get_trials(deepcopy=False)
                open_ = [t.number for t in trials if t.state == running]
                if len(trials) >= tuning.trials and not open_:
                    break
                first = (min(open_) if open_ else len(trials)) // batch * batch
                end = max(min(first + batch, tuning.trials), max(open_, default=-1) + 1)
                for number in range(len(trials), end):
                    study.sampler = _sampler(tuning, number)
                    with stop.critical():
                        asked = study.ask(distributions)
                    if asked.number != number:
                        raise TuningError(f"{out / JOURNAL}: expected to ask trial {number}, got {asked.number}")
                trials = study.get_trials(deepcopy=False)
                pending = [t for t in trials if first <= t.number < end and t.state == running]
                if _complete_parameters(tuning, study, pending, distributions, stop):
                    trials = study.get_trials(deepcopy=False)
                    pending = [t for t in trials if first <= t.number < end and t.state == running]
                best = _best_value(tuning, trials, first, baseline_summary)
                tasks = [
                    _task(tuning, t.number, runs, tuning.variation(t.params), _prune_settings(tuning, best), common)
                    for t in pending
                ]
                results = {r["index"]: r for r in executor.map(tasks, evaluate_trial)}
                for number in sorted(results):  # told in number order, whichever worker finished first
                    study.sampler = _sampler(tuning, number)
                    with stop.critical():
                        _record(tuning, study, number, results[number], out)
                    computed += 1
                    bar.update(1)
                with stop.critical():
                    _write_frame(trials_frame(tuning, study), out / TRIALS)
    except _Interrupted as exc:
        interrupted = exc.name
    except KeyboardInterrupt:
        interrupted = "SIGINT"
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        bar.close()
    frame = trials_frame(tuning, study)
    if len(frame):
        _write_frame(frame, out / TRIALS)
    done = int(len(frame))
    best, validation = None, None
    if interrupted is None:
        best, pareto = choose(tuning, frame)
        if len(tuning.objectives) > 1 and len(pareto):
            _write_frame(pareto, out / "pareto.parquet")
            (out / "pareto").mkdir(exist_ok=True)
            for row in pareto.to_dict("records"):
                number = int(row["trial"])
                name = f"{tuning.name}-trial-{number}"
                text = scenario_toml(tuning, row, name)
                (out / "pareto" / f"trial-{number:05d}.toml").write_text(text)
        if best is not None:
            number = int(best["trial"])
            (out / "best.toml").write_text(
                f"# Trial {number} of tuning {tuning.name}: run it with mascot run {out / 'best.toml'}\n"
                + scenario_toml(tuning, best, f"{tuning.name}-best")
            )
            if validate and tuning.settings["validate"]["enabled"]:
                validation = _validate(tuning, out, number, workers, dask, progress)
                if "interrupted" in validation:
                    interrupted, validation = validation["interrupted"], None
        (out / "baseline.json").write_text(json.dumps(_plain(baseline_summary), indent=2) + "\n")
    return TuneOutcome(out, tuning.trials, done, computed, interrupted, time.perf_counter() - start, best, validation)


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return value.item()
    return value
