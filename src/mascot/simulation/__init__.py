"""The simulator: one entry point, ``simulate``, its batched form, and the result they return."""

from .batch import BatchResult, simulate_batch
from .result import SIGNAL_UNITS, SimulationError, SimulationResult
from .simulate import SolverOptions, simulate

__all__ = [
    "SIGNAL_UNITS",
    "BatchResult",
    "SimulationError",
    "SimulationResult",
    "SolverOptions",
    "simulate",
    "simulate_batch",
]
