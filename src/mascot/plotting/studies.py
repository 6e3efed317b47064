"""Figures of a sweep table: sign-pattern heat maps, metric distributions, 2-D parameter maps."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..analysis.studies import TRACK_BAND, error_column, group_summary, pattern_grid

__all__ = ["sign_pattern_heatmap", "metric_distributions", "parameter_map", "study_figures", "margins_figure"]


def _save(fig, out_dir: Path, stem: str, formats) -> list[Path]:
    paths = []
    for fmt in formats:
        path = out_dir / f"{stem}.{fmt}"
        fig.savefig(path, dpi=130, bbox_inches="tight")
        paths.append(path)
    return paths


def _heat(ax, matrix, rows, cols, *, cmap, vmin, vmax, label, row_title, col_title):
    masked = np.ma.masked_invalid(matrix)
    colormap = matplotlib.colormaps[cmap].with_extremes(bad="0.75")
    image = ax.imshow(masked, cmap=colormap, vmin=vmin, vmax=vmax, aspect="auto", interpolation="nearest")
    ax.set_xticks(range(len(cols)), cols, rotation=90, fontfamily="monospace", fontsize=7)
    ax.set_yticks(range(len(rows)), rows, fontfamily="monospace", fontsize=7)
    ax.set_xlabel(col_title)
    ax.set_ylabel(row_title)
    ax.figure.colorbar(image, ax=ax, label=label, shrink=0.85)


def sign_pattern_heatmap(frame: pd.DataFrame, out_dir, *, formats=("png",), band=TRACK_BAND):
    """Tracking rate and median error for every (signs of a_i1) x (signs of a_i2) pattern."""
    out_dir = Path(out_dir)
    rows, cols, grids = pattern_grid(frame, ("tracking_rate", "median_error"), band)
    rate, error = grids["tracking_rate"], grids["median_error"]
    with np.errstate(divide="ignore", invalid="ignore"):
        log_error = np.log10(error)
    size = max(4.0, 0.32 * len(cols) + 2.5)
    fig = Figure(figsize=(2 * size + 1.5, max(3.0, 0.32 * len(rows) + 2.0)), layout="constrained")
    axes = fig.subplots(1, 2)
    titles = "signs of $a_{i1}$ (agents 1..n)", "signs of $a_{i2}$ (agents 1..n)"
    _heat(axes[0], rate, rows, cols, cmap="RdYlGn", vmin=0, vmax=1, label=f"fraction tracking (|dx| <= {band:g})",
          row_title=titles[0], col_title=titles[1])  # fmt: skip
    finite = log_error[np.isfinite(log_error)]
    _heat(axes[1], log_error, rows, cols, cmap="viridis_r",
          vmin=finite.min() if finite.size else -3, vmax=finite.max() if finite.size else 0,
          label=f"log10 median {error_column(frame)} (grey: none finished)",
          row_title=titles[0], col_title=titles[1])  # fmt: skip
    axes[0].set_title("Runs that track, per sign pattern")
    axes[1].set_title("Tracking error of the finished runs")
    return _save(fig, out_dir, "sign_patterns", formats)


def metric_distributions(frame: pd.DataFrame, out_dir, *, by: str | None = None, formats=("png",)):
    """Box plots of log10 of the main metrics over the finished runs, grouped by ``by`` if given."""
    out_dir = Path(out_dir)
    finished = frame[frame["status"] == "success"]
    metrics = [m for m in (error_column(frame), "iae", "peak_abs_u", "control_energy") if m in frame]
    fig = Figure(figsize=(4.2 * len(metrics), 3.8), layout="constrained")
    axes = fig.subplots(1, len(metrics))
    axes = np.atleast_1d(axes)
    groups = sorted(finished[by].unique()) if by else [None]
    for ax, metric in zip(axes, metrics, strict=True):
        data, labels = [], []
        for g in groups:
            values = (finished if g is None else finished[finished[by] == g])[metric].to_numpy(float)
            values = values[np.isfinite(values) & (values > 0)]
            data.append(np.log10(values) if values.size else np.array([np.nan]))
            labels.append("all" if g is None else str(g))
        ax.boxplot(data, tick_labels=labels, showfliers=True)
        ax.set_title(f"log10 {metric}", fontsize=10)
        if by:
            ax.set_xlabel(by.replace("_", " "))
        ax.grid(alpha=0.3)
    fig.suptitle(f"Metrics of the {len(finished)} finished runs (of {len(frame)})")
    return _save(fig, out_dir, "metric_distributions", formats)


def parameter_map(frame: pd.DataFrame, keys: tuple[str, str], out_dir, *, formats=("png",), band=TRACK_BAND):
    """Tracking rate and median error over a 2-D grid of two varied settings."""
    out_dir = Path(out_dir)
    summary = group_summary(frame, list(keys), band)
    xs = sorted(frame[keys[0]].unique())
    ys = sorted(frame[keys[1]].unique())
    rate = np.full((len(ys), len(xs)), np.nan)
    error = np.full_like(rate, np.nan)
    for (x, y), row in summary.iterrows():
        rate[ys.index(y), xs.index(x)] = row["tracking_rate"]
        error[ys.index(y), xs.index(x)] = row["median_error"]
    with np.errstate(divide="ignore", invalid="ignore"):
        log_error = np.log10(error)
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    axes = fig.subplots(1, 2)
    labels = [f"{v:g}" for v in xs], [f"{v:g}" for v in ys]
    finite = log_error[np.isfinite(log_error)]
    for ax, matrix, cmap, lims, label in (
        (axes[0], rate, "RdYlGn", (0, 1), "fraction tracking"),
        (axes[1], log_error, "viridis_r",
         (finite.min(), finite.max()) if finite.size else (-3, 0), f"log10 median {error_column(frame)}"),
    ):  # fmt: skip
        _heat(ax, matrix, labels[1], labels[0], cmap=cmap, vmin=lims[0], vmax=lims[1], label=label,
              row_title=keys[1], col_title=keys[0])  # fmt: skip
        for (i, j), value in np.ndenumerate(matrix):
            if np.isfinite(value):
                ax.text(j, i, f"{value:.2g}", ha="center", va="center", fontsize=7)
    axes[0].set_title("Runs that track")
    axes[1].set_title("Tracking error of the finished runs")
    return _save(fig, out_dir, "parameter_map", formats)


def study_figures(frame: pd.DataFrame, meta: dict, out_dir, *, formats=("png",), band=TRACK_BAND) -> list[Path]:
    """Every figure that fits the table: patterns (if directions vary), distributions, a 2-D map."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    if "pattern" in frame and frame["pattern"].nunique() > 1 and frame["pattern"].nunique() <= 4096:
        paths += sign_pattern_heatmap(frame, out_dir, formats=formats, band=band)
    if (frame["status"] == "success").any():
        by = "n_negative" if "n_negative" in frame and frame["n_negative"].nunique() > 1 else None
        paths += metric_distributions(frame, out_dir, by=by, formats=formats)
    grid_keys = [k for k in meta.get("grid_keys", []) if k in frame]
    if len(grid_keys) >= 2:
        paths += parameter_map(frame, (grid_keys[0], grid_keys[1]), out_dir, formats=formats, band=band)
    return paths


MARGIN_PANELS = (
    ("sample_period", "sample period T (s)", True),
    ("noise_std", "noise std on x and v", True),
    ("delay_samples", "link delay (samples)", False),
    ("loss", "message loss probability", False),
    ("event_threshold", "event threshold c0 (0: periodic)", False),
)
_CLASS_MARKERS = {"tracks": ("o", "tab:green"), "bounded": ("s", "tab:orange")}


def margins_figure(rows: list[dict], settings) -> Figure:
    """One panel per margin: how long each run lasted (top) and its error after the settling time (bottom)."""
    fig = Figure(figsize=(17, 6.5), layout="constrained")
    axes = fig.subplots(2, len(MARGIN_PANELS), squeeze=False, sharex="col")
    cases = list(dict.fromkeys((r["case"], r["gains"]) for r in rows))
    styles = ("-", "--", ":", "-.")
    for col, (margin, label, log) in enumerate(MARGIN_PANELS):
        top, bottom = axes[0, col], axes[1, col]
        for c, (case, gains) in enumerate(cases):
            mine = [r for r in rows if r["case"] == case and r["gains"] == gains]
            name = f"{case}, {gains} gains"
            picked = sorted((r for r in mine if r["margin"] == margin), key=lambda r: r["value"])
            if not picked:
                continue
            values = np.array([r["value"] for r in picked])
            top.plot(values, [r["t_final"] for r in picked], styles[c % 4], color=f"C{c}", label=name)
            for r in picked:
                marker, colour = _CLASS_MARKERS.get(r["class"], ("x", "tab:red"))
                top.plot(r["value"], r["t_final"], marker, color=colour, markersize=7)
            err = np.array([r["max_dx_after_settle"] for r in picked], dtype=float)
            if np.isfinite(err).any():
                bottom.plot(values, err, styles[c % 4] + "o", color=f"C{c}", label=name)
            continuous = [r for r in mine if r["margin"] == "continuous"]
            if continuous and np.isfinite(continuous[0]["max_dx_after_settle"]):
                bottom.axhline(continuous[0]["max_dx_after_settle"], color=f"C{c}", ls=":", lw=0.8,
                               label=f"{name}, continuous")  # fmt: skip
        if log:
            top.set_xscale("log")
            bottom.set_xscale("log")
        top.set_yscale("log")
        top.set_title(label)
        top.set_ylabel("t reached (s)" if col == 0 else "")
        bottom.set_ylabel(f"max |x_i - x_d| after {settings.settle:g} s" if col == 0 else "")
        bottom.set_xlabel(label)
        if bottom.has_data():
            bottom.set_yscale("log")
        top.axhline(settings.t1, color="0.7", lw=0.8)
        top.legend(fontsize=7, loc="lower left")
        if bottom.has_data():
            bottom.legend(fontsize=7)
        else:
            bottom.text(0.5, 0.5, "no run reached t1", ha="center", va="center", transform=bottom.transAxes)
    fig.suptitle(
        f"Scheme 1 (filtered alpha-dot) built digitally: base T = {settings.period:g} s. "
        "Markers: green tracks, orange bounded, red x stopped (escaped, diverged or step cap)"
    )
    return fig
