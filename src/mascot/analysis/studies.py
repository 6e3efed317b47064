"""Summaries of a sweep table (one row per run): outcomes per sign pattern, per group, per grid point.

A run *tracks* when it reached the end of the horizon and its worst agent's tracking error stays
within ``band`` after ``t_settle`` (the ``max_abs_dx_after_10s`` column, over every accepted
solver step; for horizons of 10 s or less, where that column is empty, the RMS error over the
last third of the run). Every run falls in one outcome class:

- ``tracked``: reached the end and tracks;
- ``bounded``: reached the end without tracking;
- ``escaped``: a follower's state ran away in finite time;
- ``singular``: an exact alpha-dot denominator (eq. (39)) reached zero;
- ``diverged``, ``step_too_small``, ``non_finite``: the other named failures;
- ``inconclusive``: stopped at the step cap, or verified and the reference run (tolerances
  divided by ``verify_factor``) fell in another class.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = [
    "error_column",
    "pareto_mask",
    "tracks",
    "outcomes",
    "outcome_of",
    "row_error",
    "row_outcome",
    "verification_columns",
    "group_summary",
    "pattern_grid",
    "study_markdown",
    "TRACK_BAND",
    "OUTCOMES",
]

TRACK_BAND = 0.05
OUTCOMES = ("tracked", "bounded", "escaped", "singular", "diverged", "step_too_small", "non_finite", "inconclusive")
# Shown in every table even when empty; the others only when some run has them.
MAIN_OUTCOMES = ("tracked", "bounded", "escaped", "singular", "inconclusive")


def row_error(row: dict) -> float:
    """The tracking error a run is judged by: ``max_abs_dx_after_10s``, else ``rms_dx_last_third``."""
    value = row.get("max_abs_dx_after_10s", float("nan"))
    if value is None or not np.isfinite(value):
        value = row.get("rms_dx_last_third", float("nan"))
    return float("nan") if value is None else float(value)


def row_outcome(row: dict, band: float = TRACK_BAND) -> str:
    """The outcome class of one table row (``status`` and its tracking error)."""
    return outcome_of(row["status"], row_error(row), band)


def outcome_of(status: str, error: float, band: float = TRACK_BAND) -> str:
    """The outcome class of one run from its status and worst-agent tracking error."""
    if status == "success":
        return "tracked" if np.isfinite(error) and error <= band else "bounded"
    if status == "max_steps":
        return "inconclusive"
    return status if status in OUTCOMES else "inconclusive"


def verification_columns(row: dict, reference: dict | None, band: float = TRACK_BAND) -> dict:
    """The table columns of one run's verification: its class, the reference's, ``converged``."""
    outcome = outcome_of(row["status"], row_error(row), band)
    if reference is None:
        return {"outcome": outcome, "verified": False, "reference_status": None, "reference_outcome": None,
                "reference_error": float("nan"), "converged": None, "reference_rtol": float("nan"),
                "verify_rounds": 0}  # fmt: skip
    ref_outcome = outcome_of(reference["status"], row_error(reference), band)
    converged = ref_outcome == outcome
    return {
        "outcome": outcome if converged else "inconclusive",
        "verified": True,
        "reference_status": reference["status"],
        "reference_outcome": ref_outcome,
        "reference_error": row_error(reference),
        "converged": converged,
    }


def outcomes(frame: pd.DataFrame, band: float = TRACK_BAND) -> pd.Series:
    """The outcome class of every run (the ``outcome`` column when the table has one)."""
    if "outcome" in frame:
        return frame["outcome"].astype(str)
    err = frame[error_column(frame)].to_numpy(float)
    values = [outcome_of(s, e, band) for s, e in zip(frame["status"].to_numpy(str), err, strict=True)]
    return pd.Series(values, index=frame.index, name="outcome")


def error_column(frame: pd.DataFrame) -> str:
    """The error metric used to judge tracking."""
    if "max_abs_dx_after_10s" in frame and np.isfinite(frame["max_abs_dx_after_10s"].to_numpy(float)).any():
        return "max_abs_dx_after_10s"
    return "rms_dx_last_third"


def tracks(frame: pd.DataFrame, band: float = TRACK_BAND) -> pd.Series:
    """True for the runs of outcome ``tracked`` (finished, worst tracking error within ``band``)."""
    return pd.Series((outcomes(frame, band) == "tracked").to_numpy(), index=frame.index, name="tracks")


def group_summary(frame: pd.DataFrame, by: str | list[str], band: float = TRACK_BAND) -> pd.DataFrame:
    """Per group: runs, finished, tracking runs and rate, runs per outcome class, median and
    worst error of the finished runs."""
    err = error_column(frame)
    classes = outcomes(frame, band)
    work = frame.assign(
        tracks=classes == "tracked",
        finished=frame["status"] == "success",
        error=frame[err].where(frame["status"] == "success"),
        **{f"n_{name}": classes == name for name in OUTCOMES},
    )
    grouped = work.groupby(by, sort=True)
    out = pd.DataFrame(
        {
            "runs": grouped.size(),
            "finished": grouped["finished"].sum(),
            "tracking": grouped["tracks"].sum(),
            **{name: grouped[f"n_{name}"].sum() for name in OUTCOMES},
            "median_error": grouped["error"].median(),
            "worst_error": grouped["error"].max(),
        }
    )
    out["tracking_rate"] = out["tracking"] / out["runs"]
    return out


def pattern_grid(frame: pd.DataFrame, values: tuple[str, ...] = ("tracking_rate",), band: float = TRACK_BAND):
    """(rows, columns, {value: matrix}): per (signs of a_i1, signs of a_i2), from the ``pattern`` column.

    ``values`` are columns of ``group_summary`` (e.g. ``tracking_rate``, ``median_error``).
    """
    summary = group_summary(frame, "pattern", band)
    first = sorted({p.split("/")[0] for p in summary.index}, key=_sign_order)
    second = sorted({p.split("/")[1] for p in summary.index}, key=_sign_order)
    matrices = {value: np.full((len(first), len(second)), np.nan) for value in values}
    for pattern, row in summary.iterrows():
        a, b = pattern.split("/")
        for value, matrix in matrices.items():
            matrix[first.index(a), second.index(b)] = row[value]
    return first, second, matrices


def _sign_order(signs: str) -> tuple:
    return tuple(0 if s == "+" else 1 for s in signs)


def _table(frame: pd.DataFrame, index_name: str, shown: list[str]) -> str:
    lines = [
        f"| {index_name} | runs | " + " | ".join(shown) + " | tracking rate | median error | worst error |",
        "|---|---|" + "---|" * len(shown) + "---|---|---|",
    ]
    for key, row in frame.iterrows():
        label = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in np.atleast_1d(key))
        counts = " | ".join(f"{row[k]:.0f}" for k in shown)
        lines.append(
            f"| {label} | {row['runs']:.0f} | {counts} | "
            f"{row['tracking_rate']:.0%} | {row['median_error']:.3g} | {row['worst_error']:.3g} |"
        )
    return "\n".join(lines)


def study_markdown(frame: pd.DataFrame, meta: dict, figures: list[str], band: float = TRACK_BAND) -> str:
    """The study's summary: status counts, tracking per group, the failing patterns, the figures."""
    from .metrics import describe_metric

    err = error_column(frame)
    classes = outcomes(frame, band)
    class_counts = classes.value_counts()
    counts = frame["status"].value_counts().sort_index()
    shown = [k for k in OUTCOMES if k in MAIN_OUTCOMES or class_counts.get(k, 0) > 0]
    lines = [
        f"# Study: {meta.get('name', 'sweep')}",
        "",
        f"{len(frame)} runs of {meta.get('t1', float('nan')):g} s, {meta.get('n_agents', '?')} agents. "
        f"A run tracks when it reaches the end and max over agents of `{err}` ({describe_metric(err)}) "
        f"is at most {band:g}.",
        "",
        "Outcomes: " + ", ".join(f"{k} {int(class_counts.get(k, 0))}" for k in shown) + f" (sum {len(frame)}).",
        "Solver status: " + ", ".join(f"{k} {v}" for k, v in counts.items()) + ".",
        "",
    ]
    if meta.get("solver"):
        lines[-1:-1] = [f"Integrator: {meta['solver']}."]
    if "verified" in frame and frame["verified"].fillna(False).astype(bool).any():
        verified = frame[frame["verified"].fillna(False).astype(bool)]
        confirmed = verified["converged"].fillna(False).astype(bool)
        rounds = verified.get("verify_rounds", pd.Series(1, index=verified.index))
        first = int((confirmed & (rounds == 1)).sum())
        later = int((confirmed & (rounds > 1)).sum())
        factor = meta.get("verify_factor", 100)
        lines += [
            f"Verified: {len(verified)} runs re-run with rtol and atol divided by {factor:g}; {first} fall in the "
            f"same class. {int((~confirmed).sum()) + later} did not; each was compared again with rtol and atol "
            f"divided by {factor:g} once more (up to {meta.get('verify_rounds', 1)} rounds): {later} confirmed "
            f"there (their row holds the values of the tolerance in the `rtol` column), "
            f"{int((~confirmed).sum())} never (inconclusive).",
            "",
        ]
    if "near_singular" in frame and frame["near_singular"].fillna(False).astype(bool).any():
        near = frame[frame["near_singular"].fillna(False).astype(bool)]
        lines += [
            f"Warning: {len(near)} runs passed near a singular exact alpha-dot (smallest denominator "
            f"{near['min_alpha_dot_denominator'].min():.3g}).",
            "",
        ]
    if "n_negative" in frame:
        lines += [
            "## By number of negative control directions",
            "",
            _table(group_summary(frame, "n_negative", band), "negative signs", shown),
            "",
        ]
        by_pattern = group_summary(frame, "pattern", band)
        failing = by_pattern[by_pattern["tracking_rate"] < 1.0]
        lines += [f"## Sign patterns (a_i1 signs / a_i2 signs): {len(by_pattern) - len(failing)} of "
                  f"{len(by_pattern)} track in every run", ""]  # fmt: skip
        if len(failing):
            by_class = frame.assign(outcome=classes).groupby("pattern")["outcome"]
            labels = by_class.agg(lambda s: ", ".join(sorted(set(s))))
            lines += ["| pattern | runs | tracking | outcomes | median error |", "|---|---|---|---|---|"]
            for pattern, row in failing.iterrows():
                lines.append(
                    f"| `{pattern}` | {row['runs']:.0f} | {row['tracking']:.0f} | {labels[pattern]} | "
                    f"{row['median_error']:.3g} |"
                )
            lines.append("")
    grid_keys = [k for k in meta.get("grid_keys", []) if k in frame]
    if grid_keys:
        lines += ["## Grid", "", _table(group_summary(frame, grid_keys, band), ", ".join(grid_keys), shown), ""]
    finished = frame[frame["status"] == "success"]
    if len(finished):
        lines += ["## Metrics of the finished runs (median, 90th percentile, worst)", ""]
        lines += ["| metric | what it is | median | 90th percentile | worst |", "|---|---|---|---|---|"]
        for name in (err, "iae", "peak_abs_u", "control_energy", "settling_time_band_0.05"):
            if name in finished:
                values = finished[name].to_numpy(float)
                values = values[np.isfinite(values)]
                if values.size:
                    q = np.quantile(values, [0.5, 0.9])
                    lines.append(f"| {name} | {describe_metric(name)} | {q[0]:.3g} | {q[1]:.3g} | {values.max():.3g} |")
        lines.append("")
    if figures:
        lines += ["## Figures", ""] + [f"- [{name}]({name})" for name in figures] + [""]
    return "\n".join(lines)


def pareto_mask(values: np.ndarray) -> np.ndarray:
    """Rows of ``values`` (to be minimised, one column per objective) that no other row dominates."""
    keep = np.ones(len(values), dtype=bool)
    for i in range(len(values)):
        others = np.delete(values, i, axis=0)
        dominated = np.all(others <= values[i], axis=1) & np.any(others < values[i], axis=1)
        keep[i] = not dominated.any()
    return keep
