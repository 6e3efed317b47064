"""Figures of a tuning: optimisation history, error against peak |u| with the base marked, importances."""

from __future__ import annotations

import numpy as np

__all__ = ["history_figure", "front_figure", "importance_figure"]


def history_figure(frame, objectives: list[tuple[str, str]], base: dict):
    """Each objective per trial (feasible, infeasible, pruned), the best so far, and the base's value.

    ``objectives``: (column, direction) pairs; ``base``: the base parameters' value per column.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(objectives), 1, figsize=(7.5, 2.8 * len(objectives)), squeeze=False, sharex=True)
    complete = frame[frame["state"] == "complete"]
    pruned = frame[frame["state"] == "pruned"]
    for ax, (column, direction) in zip(axes[:, 0], objectives, strict=True):
        feasible = complete[complete["feasible"]]
        infeasible = complete[~complete["feasible"]]
        ax.plot(feasible["trial"], feasible[column], "o", ms=4, color="C0", label="feasible")
        ax.plot(infeasible["trial"], infeasible[column], "o", ms=4, mfc="none", color="C1", label="infeasible")
        if len(feasible):
            values = feasible[column].to_numpy(float)
            best = np.maximum.accumulate(values) if direction == "maximize" else np.minimum.accumulate(values)
            ax.step(feasible["trial"], best, where="post", color="C0", lw=1.2, label="best so far")
        if column in base and base[column] is not None and np.isfinite(base[column]):
            ax.axhline(base[column], color="k", ls="--", lw=1, label="base parameters")
        if len(pruned):
            ax.plot(pruned["trial"], np.zeros(len(pruned)), "|", color="0.5", ms=10, transform=ax.get_xaxis_transform(),
                    label="pruned")  # fmt: skip
        values = complete[column].to_numpy(float)
        if direction == "minimize" and np.all(values[np.isfinite(values)] > 0) and np.isfinite(values).any():
            spread = np.nanmax(values[np.isfinite(values)]) / np.nanmin(values[np.isfinite(values)])
            if spread > 100:
                ax.set_yscale("log")
        ax.set_ylabel(column)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("trial")
    axes[0, 0].set_title("Optimisation history")
    fig.tight_layout()
    return fig


def front_figure(frame, base: dict, chosen: int | None, base_label: str = "base parameters"):
    """Worst tracking error against worst peak |u| of the complete trials, the feasible front, the base."""
    import matplotlib.pyplot as plt

    from ..analysis.studies import pareto_mask

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    columns = ["evaluated_worst_error", "evaluated_worst_peak_abs_u"]
    complete = frame[frame["state"] == "complete"].dropna(subset=columns)
    for feasible, color, face, label in ((True, "C0", "C0", "feasible trials"),
                                         (False, "C1", "none", "infeasible trials")):  # fmt: skip
        part = complete[complete["feasible"] == feasible]
        ax.plot(part["evaluated_worst_peak_abs_u"], part["evaluated_worst_error"], "o", ms=4, color=color, mfc=face,
                label=label)  # fmt: skip
    feasible = complete[complete["feasible"]]
    if len(feasible):
        values = feasible[["evaluated_worst_peak_abs_u", "evaluated_worst_error"]].to_numpy(float)
        front = values[pareto_mask(values)]
        front = front[np.argsort(front[:, 0])]
        ax.step(front[:, 0], front[:, 1], where="post", color="C0", lw=1.2, label="front of the feasible trials")
    if base.get("evaluated_worst_peak_abs_u") is not None and base.get("evaluated_worst_error") is not None:
        ax.plot(base["evaluated_worst_peak_abs_u"], base["evaluated_worst_error"], "k*", ms=12,
                label=base_label)  # fmt: skip
    if chosen is not None:
        row = frame[frame["trial"] == chosen].iloc[0]
        ax.plot(row["evaluated_worst_peak_abs_u"], row["evaluated_worst_error"], "s", ms=9, mfc="none", color="C3",
                label=f"chosen (trial {chosen})")  # fmt: skip
    ax.set_xscale("log")
    if len(complete) and (complete["evaluated_worst_error"] > 0).all():
        ax.set_yscale("log")
    ax.set_xlabel("worst peak |u_i| over the runs (every accepted step)")
    ax.set_ylabel("worst tracking error of the runs")
    ax.set_title("Tracking error against control effort")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def importance_figure(importances: dict[str, float], objective: str):
    """Horizontal bars of each parameter's importance for ``objective``."""
    import matplotlib.pyplot as plt

    names = list(importances)[::-1]
    fig, ax = plt.subplots(figsize=(6.5, 0.4 * len(names) + 1.5))
    ax.barh(names, [importances[n] for n in names], color="C0")
    ax.set_xlabel(f"importance for {objective} (PED-ANOVA, complete trials)")
    ax.set_title("Parameter importances")
    ax.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    return fig
