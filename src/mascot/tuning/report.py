"""The report of a tuning: summary.md and figures, from the folder ``tune`` wrote."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np

from .run import JOURNAL, _optuna, choose, read_trials
from .spec import Tuning

__all__ = ["write_tuning_report", "tuning_markdown"]


def _fmt(value) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    if isinstance(value, list):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, float | np.floating):
        return f"{value:.4g}"
    return str(value)


def _importances(tuning: Tuning, out: Path) -> tuple[dict, str]:
    """PED-ANOVA importances of the first objective over the complete trials, or ({}, why not)."""
    optuna = _optuna()
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(out / JOURNAL)))
    study = optuna.load_study(study_name=tuning.name, storage=storage)
    complete = [t for t in study.get_trials(deepcopy=False) if t.state == optuna.trial.TrialState.COMPLETE]
    if len(tuning.parameter_names()) < 2:
        return {}, "one parameter is searched, so there is nothing to rank"
    if len(complete) < 4:
        return {}, f"{len(complete)} complete trials are too few to rank the parameters"
    # PED-ANOVA ranks the parameters by what makes the target low: a maximised objective is negated.
    sign = -1.0 if tuning.objectives[0].direction == "maximize" else 1.0
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            values = optuna.importance.get_param_importances(
                study, target=lambda t: sign * t.values[0], evaluator=optuna.importance.PedAnovaImportanceEvaluator()
            )
    except (RuntimeError, ValueError) as exc:
        return {}, f"not computed ({exc})"
    return dict(values), ""


def tuning_markdown(tuning: Tuning, frame, baseline: dict, validation: dict | None, importances: dict,
                    importance_note: str, figures: list[str]) -> str:  # fmt: skip
    """The tuning's summary: what was searched, how the trials went, the choice, its validation."""
    best, pareto = choose(tuning, frame)
    ev = tuning.evaluation
    runs = ev.runs
    n_complete = int((frame["state"] == "complete").sum()) if len(frame) else 0
    n_pruned = int((frame["state"] == "pruned").sum()) if len(frame) else 0
    n_feasible = int(frame["feasible"].sum()) if len(frame) else 0
    evaluated = int(frame["runs_evaluated"].sum()) if len(frame) else 0
    objectives = ", ".join(f"{o.name} ({o.direction})" for o in tuning.objectives)
    constraints = (
        ", ".join(
            f"{k} <= {tuning.constraints[k]:g}" if isinstance(tuning.constraints[k], float) else k
            for k in tuning.constraint_names
        )
        or "none"
    )
    set_words = f"{runs} run" + ("s" if runs != 1 else "")
    if ev.settings["directions"] != "none":
        set_words += f" (sign patterns: {ev.settings['directions']}"
        if "patterns" in ev.settings:
            set_words += f", a sample of {ev.settings['patterns']} with seed {ev.settings['patterns_seed']}"
        set_words += ")"
    lines = [
        f"# Tuning: {tuning.name}",
        "",
        f"Base `{tuning.settings['base']}`; every trial is judged on {set_words} of {ev.t1:g} s at rtol "
        f"{ev.solver.rtol:g}, atol {ev.solver.atol:g}. Sampler {tuning.sampler}, seed {tuning.settings['seed']}, "
        f"batch {tuning.batch}. Objectives: {objectives}. Constraints (in every run): {constraints}; a run tracks "
        f"when it reaches t1 with max |x_i - x_d| after 10 s <= {tuning.constraints['band']:g}.",
        "",
        f"Trials: {len(frame)} ({n_complete} complete, {n_pruned} pruned; {n_feasible} feasible). Runs simulated: "
        f"{evaluated} of {len(frame) * runs}"
        + (f" ({1 - evaluated / (len(frame) * runs):.0%} saved by pruning)." if len(frame) and runs else "."),
        "",
    ]
    if best is None:
        lines += ["No trial met every constraint: nothing was chosen.", ""]
    else:
        number = int(best["trial"])
        base_values = tuning.base_values()
        lines += [
            f"## Chosen: trial {number}" + _chosen_note(tuning, pareto),
            "",
            "Written as `best.toml`, a scenario that `mascot run` runs as is.",
            "",
            "| parameter | base | chosen | searched in |",
            "|---|---|---|---|",
        ]
        n = tuning.scenario.problem.n
        for p in tuning.search:
            for name in p.names(n):
                scale = ", log" if p.log else ""
                lines.append(f"| {name} | {_fmt(base_values[name])} | {_fmt(best[name])} | [{p.low:g}, {p.high:g}]"
                             f"{scale} |")  # fmt: skip
        lines += ["", "| on the tuning set | base | chosen |", "|---|---|---|"]
        for k, o in enumerate(tuning.objectives):
            lines.append(f"| {o.name} | {_fmt(baseline['values'][k])} | {_fmt(best[o.name])} |")
        lines.append(f"| runs tracked | {baseline['tracked']} of {runs} | {int(best['tracked'])} of {runs} |")
        lines.append(f"| worst error of the finished runs | {_fmt(baseline.get('evaluated_worst_error'))} | "
                     f"{_fmt(best['evaluated_worst_error'])} |")  # fmt: skip
        peak = baseline.get("evaluated_worst_peak_abs_u")
        lines.append(f"| worst peak \\|u\\| of the finished runs | {_fmt(peak)} | "
                     f"{_fmt(best['evaluated_worst_peak_abs_u'])} |")  # fmt: skip
        lines.append(f"| feasible | {'yes' if baseline['feasible'] else 'no'} | yes |")
        lines.append("")
    if validation:
        tuned, base = validation["tuned"], validation["base"]
        verified = " (every run verified at tolerances / 100)" if tuned["verified"] else ""
        lines += [
            f"## Validation on the full set: {tuned['runs']} runs by the sweep engine at rtol {tuned['rtol']:g}"
            f"{verified}",
            "",
        ]
        lines += _outcome_table(base, tuned, peaks=True)
        if "tuned_saturated" in validation:
            u_max = tuning.constraints["saturated_tracks"]
            lines += [f"With |uF| <= {u_max:g} chained after the fault (`best-saturated.toml`, `base-saturated.toml`):",
                      ""]  # fmt: skip
            lines += _outcome_table(validation["base_saturated"], validation["tuned_saturated"], peaks=False)
        if tuned["not_tracked"]:
            shown = ", ".join(f"`{p}`" for p in tuned["not_tracked"][:40])
            more = f" and {len(tuned['not_tracked']) - 40} more" if len(tuned["not_tracked"]) > 40 else ""
            lines += [f"Sign patterns the chosen parameters do not track: {shown}{more} (see "
                      f"`validation/trial-{validation['trial']:05d}/report/study.md`).", ""]  # fmt: skip
    if len(tuning.objectives) > 1 and len(pareto):
        cols = [o.name for o in tuning.objectives]
        lines += [f"## Pareto set of the feasible trials ({len(pareto)})", "",
                  "| trial | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]  # fmt: skip
        for row in pareto.sort_values(cols[0]).to_dict("records"):
            lines.append(f"| {int(row['trial'])} | " + " | ".join(_fmt(row[c]) for c in cols) + " |")
        lines += ["", "Each as a scenario: `pareto/trial-NNNNN.toml`.", ""]
    lines += ["## Parameter importances", ""]
    if importances:
        lines += ["| parameter | importance |", "|---|---|"]
        lines += [f"| {k} | {v:.3f} |" for k, v in importances.items()]
    else:
        lines.append(f"Not ranked: {importance_note}.")
    lines.append("")
    if figures:
        lines += ["## Figures", ""] + [f"- [{name}]({name})" for name in figures] + [""]
    return "\n".join(lines)


def _outcome_table(base: dict, tuned: dict, peaks: bool) -> list[str]:
    """Outcome counts and worst values of the base and the chosen parameters' validation sweeps."""
    lines = ["| outcome | base parameters | chosen parameters |", "|---|---|---|"]
    names = sorted(set(tuned["outcomes"]) | set(base["outcomes"]), key=_outcome_order)
    lines += [f"| {name} | {base['outcomes'].get(name, 0)} | {tuned['outcomes'].get(name, 0)} |" for name in names]
    rows = [("worst error of the finished runs", "worst_error_finished")]
    if peaks:
        rows.append(("worst peak \\|u\\| of the finished runs", "worst_peak_abs_u_finished"))
    lines += [f"| {label} | {_fmt(base[key])} | {_fmt(tuned[key])} |" for label, key in rows]
    return [*lines, ""]


def _chosen_note(tuning: Tuning, pareto) -> str:
    if len(pareto) <= 1:
        return ""
    if len(tuning.objectives) > 1:
        return f" (of the {len(pareto)} trials of the Pareto set, the best by the first objective)"
    return f" (the first of the {len(pareto)} trials with this value)"


def _outcome_order(name: str) -> int:
    from ..analysis.studies import OUTCOMES

    return OUTCOMES.index(name) if name in OUTCOMES else len(OUTCOMES)


def write_tuning_report(tuning: Tuning, out, report_dir=None, *, formats=("png",)) -> Path:
    """Write ``summary.md`` and the figures of the tuning in ``out`` into ``report_dir`` (default out/report)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plotting.tuning import front_figure, history_figure, importance_figure

    out = Path(out)
    report_dir = out / "report" if report_dir is None else Path(report_dir)
    report_dir.mkdir(parents=True, exist_ok=True)
    frame = read_trials(out)
    baseline = json.loads((out / "baseline.json").read_text())
    validation_path = out / "validation" / "summary.json"
    validation = json.loads(validation_path.read_text()) if validation_path.exists() else None
    importances, note = _importances(tuning, out)
    best, _ = choose(tuning, frame)
    if validation is not None and (best is None or validation.get("trial") != int(best["trial"])):
        validation = None  # the validation of an earlier choice
    base_columns = {o.name: baseline["values"][k] for k, o in enumerate(tuning.objectives)}
    base_columns.update({k: baseline.get(k) for k in ("evaluated_worst_error", "evaluated_worst_peak_abs_u")})

    base = tuning.settings["base"]
    label = f"base parameters ({base}: the paper's)" if base in ("case1", "case2") else f"base parameters ({base})"
    figures = []
    drawn = [
        ("history", history_figure(frame, [(o.name, o.direction) for o in tuning.objectives], base_columns)),
        ("front", front_figure(frame, base_columns, None if best is None else int(best["trial"]), label)),
    ]
    if importances:
        drawn.append(("importances", importance_figure(importances, tuning.objectives[0].name)))
    for name, fig in drawn:
        for fmt in formats:
            path = report_dir / f"{name}.{fmt}"
            fig.savefig(path, dpi=130)
            figures.append(path.name)
        plt.close(fig)
    path = report_dir / "summary.md"
    path.write_text(tuning_markdown(tuning, frame, baseline, validation, importances, note, figures))
    return path
