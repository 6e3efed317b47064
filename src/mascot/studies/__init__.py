"""Studies at scale: sweep specifications, their execution, and reports of the tables they produce."""

from .execute import SweepOutcome, read_table, run_chunk, run_sweep
from .report import write_report
from .spec import BUILTIN_SWEEPS, Sweep, SweepError, builtin_sweep, load_sweep, loads_sweep

__all__ = [
    "BUILTIN_SWEEPS",
    "Sweep",
    "SweepError",
    "SweepOutcome",
    "builtin_sweep",
    "load_sweep",
    "loads_sweep",
    "read_table",
    "run_chunk",
    "run_sweep",
    "write_report",
]
