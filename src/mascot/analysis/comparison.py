"""Tables that compare schemes run on the same problem (one row per scheme and agent)."""

from __future__ import annotations

import math

from ..simulation.result import SimulationResult
from .metrics import describe_metric, tracking_metrics

__all__ = ["comparison_rows", "comparison_markdown"]

# Columns of the markdown table (all metrics stay in the JSON rows).
TABLE_COLUMNS = (
    "iae",
    "ise",
    "max_abs_dx_after_10s",
    "rms_dx_last_third",
    "settling_time_band_0.05",
    "peak_abs_u",
    "control_energy",
)


def comparison_rows(results: dict[str, SimulationResult], *, t_settle: float = 10.0, band: float = 0.05) -> list:
    """One dict per scheme and agent: scheme, agent, status, t_final and every tracking metric.

    Parameters
    ----------
    results : dict of str to SimulationResult
        The runs, by scheme name, all on the same problem.
    t_settle, band : float
        Passed to ``tracking_metrics``.
    """
    rows = []
    for scheme, result in results.items():
        if not isinstance(result, SimulationResult):
            raise TypeError(f"results[{scheme!r}]: expected a SimulationResult, got {type(result).__name__}")
        metrics = tracking_metrics(result, t_settle=t_settle, band=band)
        for i, agent in enumerate(metrics["agents"]):
            rows.append(
                {"scheme": scheme, "agent": i + 1, "status": result.status, "t_final": metrics["t_final"], **agent}
            )
    return rows


def _fmt(value) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "–"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def comparison_markdown(rows: list, *, title: str = "Comparison") -> str:
    """A markdown table of ``comparison_rows`` (NaN shown as a dash: e.g. never settled).

    Parameters
    ----------
    rows : list of dict
        From ``comparison_rows``.
    title : str
        The heading.
    """
    columns = [c for c in TABLE_COLUMNS if any(c in r for r in rows)]
    head = ["scheme", "agent", "status", "t_final", *columns]
    lines = [f"# {title}", "", "| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for row in rows:
        lines.append("| " + " | ".join(_fmt(row.get(c, float("nan"))) for c in head) + " |")
    lines += [
        "",
        "`t_final`: where the solve stopped (s); " + "; ".join(f"`{c}`: {describe_metric(c)}" for c in columns),
    ]
    return "\n".join(lines) + "\n"
