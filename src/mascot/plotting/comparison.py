"""Figures that compare schemes on one problem: the paper's Figures 17-18 and more."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import SymmetricalLogLocator

from ..simulation.result import SimulationResult

__all__ = ["comparison_figures", "COMPARISON_FIGURES"]

# (file stem, signal, y label, title); the first two are the paper's Figures 17 and 18.
COMPARISON_FIGURES = (
    ("fig17_x", "x", "output $x_{i1}$", "Fig. 17: outputs $x_{i1}$ of each scheme"),
    ("fig18_v", "v", "$x_{i2}$", "Fig. 18: second states $x_{i2}$ of each scheme"),
    ("comparison_dx", "dx", "tracking error $x_{i1} - x_d$", "Tracking errors of each scheme"),
    ("comparison_u", "u", "control input $u_i$ (symlog)", "Control inputs of each scheme"),
)


def comparison_figures(
    results: dict[str, SimulationResult],
    out_dir: str | Path,
    *,
    labels: Mapping[str, str] | None = None,
    case_label: str = "",
    formats: Sequence[str] = ("png",),
    note: str = "",
) -> list[Path]:
    """Write one figure per compared signal: a panel per agent, a line per scheme.

    Parameters
    ----------
    results : dict of str to SimulationResult
        The runs by scheme name, on the same problem.
    out_dir : str or Path
        Folder to write into.
    labels : dict, optional
        Legend label of each scheme name.
    case_label : str
        Names the problem in the titles.
    formats : sequence of str
        Any of ``png``, ``pdf``, ``svg``.
    note : str
        A caption line under each figure (for example that a scheme is a reconstruction).

    Returns
    -------
    list of Path
        The written files.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    labels = labels or {}
    n = next(iter(results.values())).n_agents
    cols = 2 if n > 1 else 1
    rows = int(np.ceil(n / cols))
    paths = []
    for stem, name, ylabel, title in COMPARISON_FIGURES:
        fig = Figure(figsize=(11.0, 3.0 * rows + 1.2), layout="constrained")
        axes = fig.subplots(rows, cols, sharex=True, squeeze=False)
        for i in range(n):
            ax = axes.flat[i]
            if name == "x":
                first = next(iter(results.values()))
                ax.plot(first.t, first["x_d"][:, 0], "k--", lw=1.3, label="leader $x_d$")
            for scheme, result in results.items():
                label = labels.get(scheme, scheme)
                if not result.success:
                    label += f" [{result.status} at t = {result.t[-1]:.3g} s]"
                ax.plot(result.t, result[name][:, i], lw=1.1, label=label)
            if name == "u":
                ax.set_yscale("symlog", linthresh=1.0)
                # Every other decade: the inputs span up to 20 of them.
                ax.yaxis.set_major_locator(SymmetricalLogLocator(base=100.0, linthresh=1.0))
            elif name in ("x", "dx", "v"):
                # Diverging schemes would hide the others: limit the view to the finite, tracking part.
                parts = [np.abs(r[name][:, i][r.t >= 3.0]) for r in results.values() if r.success]
                finite = np.concatenate(parts) if parts else np.empty(0)
                if finite.size:
                    span = max(float(np.percentile(finite, 99.5)) * 1.5, 0.05)
                    ax.set_ylim(-span if name != "x" else min(-span, -0.5), span if name != "x" else max(span, 1.0))
            ax.set_title(f"follower {i + 1}", fontsize=10)
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
        for ax in axes.flat[n:]:
            ax.set_visible(False)
        for ax in axes[-1]:
            ax.set_xlabel("time $t$ (s)")
        handles, legend_labels = axes.flat[0].get_legend_handles_labels()
        fig.legend(
            handles,
            legend_labels,
            loc="outside lower center",
            ncols=min(len(handles), 3),
            fontsize=8,
            title=note or None,
            title_fontsize=7.5,
        )
        clipped = " (y range from t ≥ 3 s; transients clipped)" if name in ("x", "dx", "v") else ""
        fig.suptitle(f"{title}" + (f" — {case_label}" if case_label else "") + clipped)
        for fmt in formats:
            path = out_dir / f"{stem}.{fmt}"
            fig.savefig(path, dpi=120)
            paths.append(path)
    return paths
