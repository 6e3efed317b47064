"""The study report of a finished sweep: figures and a markdown summary, from its table only."""

from __future__ import annotations

from pathlib import Path

from ..analysis.studies import TRACK_BAND, study_markdown
from ..plotting.studies import study_figures
from .execute import read_table

__all__ = ["write_report"]


def write_report(table, out_dir, *, formats=("png",), band: float = TRACK_BAND) -> Path:
    """Write ``study.md`` and the figures that fit the table into ``out_dir``; returns study.md.

    ``table`` is a sweep folder, its ``runs.parquet``, or a DataFrame from ``read_table``.
    """
    frame = table if hasattr(table, "columns") else read_table(table)
    meta = frame.attrs.get("sweep", {})
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = study_figures(frame, meta, out_dir, formats=formats, band=band)
    path = out_dir / "study.md"
    path.write_text(study_markdown(frame, meta, [p.name for p in figures], band=band))
    return path
