"""Summaries of a sweep table (one row per run): success per sign pattern, per group, per grid point.

A run *tracks* when it reached the end of the horizon and its worst agent's tracking error stays
within ``band`` after ``t_settle`` (the ``max_abs_dx_after_10s`` column; for horizons of 10 s or
less, where that column is empty, the RMS error over the last third of the run).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["error_column", "tracks", "group_summary", "pattern_grid", "study_markdown", "TRACK_BAND"]

TRACK_BAND = 0.05


def error_column(frame: pd.DataFrame) -> str:
    """The error metric used to judge tracking."""
    if "max_abs_dx_after_10s" in frame and np.isfinite(frame["max_abs_dx_after_10s"].to_numpy(float)).any():
        return "max_abs_dx_after_10s"
    return "rms_dx_last_third"


def tracks(frame: pd.DataFrame, band: float = TRACK_BAND) -> pd.Series:
    """True for the runs that finished and keep the worst tracking error within ``band``."""
    error = frame[error_column(frame)].to_numpy(float)
    ok = (frame["status"].to_numpy(str) == "success") & np.isfinite(error) & (error <= band)
    return pd.Series(ok, index=frame.index, name="tracks")


def group_summary(frame: pd.DataFrame, by: str | list[str], band: float = TRACK_BAND) -> pd.DataFrame:
    """Per group: runs, finished, tracking runs and rate, median and worst error of the finished runs."""
    err = error_column(frame)
    work = frame.assign(
        tracks=tracks(frame, band),
        finished=frame["status"] == "success",
        error=frame[err].where(frame["status"] == "success"),
    )
    grouped = work.groupby(by, sort=True)
    out = pd.DataFrame(
        {
            "runs": grouped.size(),
            "finished": grouped["finished"].sum(),
            "tracking": grouped["tracks"].sum(),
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


def _table(frame: pd.DataFrame, index_name: str) -> str:
    lines = [
        f"| {index_name} | runs | finished | tracking | tracking rate | median error | worst error |",
        "|---|---|---|---|---|---|---|",
    ]
    for key, row in frame.iterrows():
        label = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in np.atleast_1d(key))
        lines.append(
            f"| {label} | {row['runs']:.0f} | {row['finished']:.0f} | {row['tracking']:.0f} | "
            f"{row['tracking_rate']:.0%} | {row['median_error']:.3g} | {row['worst_error']:.3g} |"
        )
    return "\n".join(lines)


def study_markdown(frame: pd.DataFrame, meta: dict, figures: list[str], band: float = TRACK_BAND) -> str:
    """The study's summary: status counts, tracking per group, the failing patterns, the figures."""
    err = error_column(frame)
    ok = tracks(frame, band)
    counts = frame["status"].value_counts().sort_index()
    lines = [
        f"# Study: {meta.get('name', 'sweep')}",
        "",
        f"{len(frame)} runs of {meta.get('t1', float('nan')):g} s, {meta.get('n_agents', '?')} agents. "
        f"A run tracks when it reaches the end and max over agents of `{err}` is at most {band:g}.",
        "",
        "Status: " + ", ".join(f"{k} {v}" for k, v in counts.items()) + f". Tracking: {int(ok.sum())} of {len(frame)}.",
        "",
    ]
    if "n_negative" in frame:
        lines += [
            "## By number of negative control directions",
            "",
            _table(group_summary(frame, "n_negative", band), "negative signs"),
            "",
        ]
        by_pattern = group_summary(frame, "pattern", band)
        failing = by_pattern[by_pattern["tracking_rate"] < 1.0]
        lines += [f"## Sign patterns (a_i1 signs / a_i2 signs): {len(by_pattern) - len(failing)} of "
                  f"{len(by_pattern)} track in every run", ""]  # fmt: skip
        if len(failing):
            statuses = frame.groupby("pattern")["status"].agg(lambda s: ", ".join(sorted(set(s))))
            lines += ["| pattern | runs | tracking | statuses | median error |", "|---|---|---|---|---|"]
            for pattern, row in failing.iterrows():
                lines.append(
                    f"| `{pattern}` | {row['runs']:.0f} | {row['tracking']:.0f} | {statuses[pattern]} | "
                    f"{row['median_error']:.3g} |"
                )
            lines.append("")
    grid_keys = [k for k in meta.get("grid_keys", []) if k in frame]
    if grid_keys:
        lines += ["## Grid", "", _table(group_summary(frame, grid_keys, band), ", ".join(grid_keys)), ""]
    finished = frame[frame["status"] == "success"]
    if len(finished):
        lines += ["## Metrics of the finished runs (median, 90th percentile, worst)", ""]
        lines += ["| metric | median | 90th percentile | worst |", "|---|---|---|---|"]
        for name in (err, "iae", "peak_abs_u", "control_energy", "settling_time_band_0.05"):
            if name in finished:
                values = finished[name].to_numpy(float)
                values = values[np.isfinite(values)]
                if values.size:
                    q = np.quantile(values, [0.5, 0.9])
                    lines.append(f"| {name} | {q[0]:.3g} | {q[1]:.3g} | {values.max():.3g} |")
        lines.append("")
    if figures:
        lines += ["## Figures", ""] + [f"- [{name}]({name})" for name in figures] + [""]
    return "\n".join(lines)
