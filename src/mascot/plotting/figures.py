"""Figures of the paper, computed from simulation results only."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

if TYPE_CHECKING:
    # Only for annotations: SimulationResult.plot imports this module, so plotting reads results
    # by their attributes and the import graph has no cycle.
    from ..simulation.result import SimulationResult

__all__ = ["plot_signal", "paper_figures", "PAPER_FIGURES"]

# (signal, y label, title) in the order of the paper's figures 3-9 (Case 1) and 10-16 (Case 2).
PAPER_FIGURES = (
    ("x", "output $x_i$", "Outputs $x_i$ and leader $x_d$"),
    ("dx", "tracking error $x_i - x_d$", "Tracking errors"),
    ("v", "velocity $v_i$", "Velocities $v_i$"),
    ("alpha", r"virtual control $\alpha_i$", r"Virtual controls $\alpha_i$"),
    ("u", "control input $u_i$", "Control inputs $u_i$"),
    ("W1_norm", r"$\|\hat W_{i1}\|$", r"Norms of the first-layer weights $\hat W_{i1}$"),
    ("W2_norm", r"$\|\hat W_{i2}\|$", r"Norms of the second-layer weights $\hat W_{i2}$"),
)
_LABELS = {name: (ylabel, title) for name, ylabel, title in PAPER_FIGURES}
# Units when positions are dimensionless (Case 1); Case 2 passes radians (heading, yaw rate).
DEFAULT_UNITS = {"v": "1/s", "alpha": "1/s"}


def _is_result(obj) -> bool:
    """Whether ``obj`` reads as a ``SimulationResult`` (output times, named signals, extrema)."""
    return isinstance(getattr(obj, "signals", None), dict) and hasattr(obj, "t") and hasattr(obj, "extrema")


def plot_signal(
    result: SimulationResult,
    name: str,
    ax=None,
    *,
    title: str | None = None,
    units: dict | None = None,
    agents: Sequence[int] | None = None,
):
    """Plot one signal of every agent against time; ``x`` also gets the leader, dashed.

    Parameters
    ----------
    result : SimulationResult
        The run to plot.
    name : str
        Signal name (see ``SimulationResult.signals``).
    ax : matplotlib Axes, optional
        Where to draw; a new figure when omitted.
    title : str, optional
        Axes title.
    units : dict, optional
        Signal name to the unit shown on the y axis (``DEFAULT_UNITS`` if omitted).
    agents : sequence of int, optional
        The followers to draw, numbered from 1 as in the legends and the xarray export (default all).

    Notes
    -----
    A signal whose peak exceeds 1000 times its median magnitude (for example u through the
    dead-zone transient) is drawn on a symmetric-log axis, and the label says so.
    """
    if not _is_result(result):
        raise TypeError(f"result: expected a SimulationResult, got {type(result).__name__}")
    values = result[name]
    chosen = _agents(agents, values.shape[1])
    if ax is None:
        ax = Figure(figsize=(7.0, 4.0), layout="constrained").subplots()
    for i in chosen:
        ax.plot(result.t, values[:, i], lw=1.2, label=f"follower {i + 1}")
    values = values[:, chosen]
    if name == "x":
        ax.plot(result.t, result["x_d"][:, 0], "k--", lw=1.4, label="leader $x_d$")
    ylabel, default_title = _LABELS.get(name, (name, name))
    unit = (DEFAULT_UNITS if units is None else units).get(name)
    if unit:
        ylabel += f" ({unit})"
    finite = np.abs(values[np.isfinite(values)])
    if finite.size and finite.max() > 1e3 * max(np.median(finite), 1e-12):
        # Linear up to the decade of the typical magnitude, logarithmic beyond it.
        typical = max(float(np.percentile(finite, 90)), 1e-6)
        ax.set_yscale("symlog", linthresh=10.0 ** np.ceil(np.log10(typical)))
        ylabel += " (symlog)"
    ax.set_xlabel("time $t$ (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title or default_title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8, ncols=2)
    if result.t.size > 1:
        ax.set_xlim(result.t[0], result.t[-1])
    _note_true_peak(result, name, values, ax, chosen)
    return ax


def _agents(agents: Sequence[int] | None, n: int) -> list[int]:
    """0-based columns of the followers numbered ``agents`` (1..n), or all."""
    if agents is None:
        return list(range(n))
    chosen = list(np.atleast_1d(agents))
    bad = [a for a in chosen if isinstance(a, bool | np.bool_) or int(a) != a or not 1 <= a <= n]
    if not chosen or bad:
        raise ValueError(f"agents: expected follower numbers from 1 to {n}, got {list(agents)!r}")
    return [int(a) - 1 for a in chosen]


def _note_true_peak(result: SimulationResult, name: str, values: np.ndarray, ax, chosen: list[int]) -> None:
    """Say so on the figure when the solution of the drawn followers peaks higher between the plotted
    output times."""
    extrema = result.extrema
    if extrema is None or name not in extrema.peak or not np.isfinite(values).any():
        return
    peak = np.asarray(extrema.peak[name])[chosen]
    k = int(np.argmax(peak))
    i = chosen[k]
    shown = float(np.nanmax(np.abs(values)))
    if not peak[k] > 1.05 * shown:
        return
    text = (
        f"peak |{name}| over every solver step: {peak[k]:.3g} (follower {i + 1}, t = "
        f"{extrema.peak_time[name][i]:.4g} s); the plotted output grid reaches {shown:.3g}"
    )
    ax.text(0.99, 0.02, text, transform=ax.transAxes, ha="right", va="bottom", fontsize=7, color="0.25")


def paper_figures(
    result: SimulationResult,
    out_dir: str | Path,
    *,
    first_number: int,
    label: str,
    formats: Sequence[str] = ("png",),
    units: dict | None = None,
) -> list[Path]:
    """Write the paper's seven figures for one case, numbered from ``first_number``.

    Parameters
    ----------
    result : SimulationResult
        The run to plot.
    out_dir : str or Path
        Folder to write into (created if missing).
    first_number : int
        The paper's number of the first figure (3 for Case 1, 10 for Case 2).
    label : str
        Names the case in the titles.
    formats : sequence of str
        Any of ``png``, ``pdf``, ``svg``.
    units : dict, optional
        Passed to ``plot_signal``.

    Returns
    -------
    list of Path
        The written files, named ``fig<NN>_<signal>.<format>``; signals the controller does not
        have are skipped.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for fmt in formats:
        if fmt not in ("png", "pdf", "svg"):
            raise ValueError(f"formats: unknown figure format {fmt!r}; choose png, pdf or svg")
    paths = []
    status = "" if result.success else f"\n[stopped: {result.status} at t = {result.t[-1]:.3g} s]"
    for k, (name, _, title) in enumerate(PAPER_FIGURES):
        if name not in result.signals:
            continue  # a controller without this signal (Scheme 2 has no weight vectors)
        number = first_number + k
        fig = Figure(figsize=(7.0, 4.0), layout="constrained")
        ax = fig.subplots()
        plot_signal(result, name, ax, title=f"Fig. {number} ({label}): {title}{status}", units=units)
        for fmt in formats:
            path = out_dir / f"fig{number:02d}_{name}.{fmt}"
            fig.savefig(path, dpi=130)
            paths.append(path)
    return paths
