"""The simulator: one entry point, ``simulate``, its batched form, and the result they return."""

from .batch import BatchResult, simulate_batch, simulate_by_follower
from .implementation import Implementation, Link, SampledData
from .result import SIGNAL_UNITS, Extrema, SimulationError, SimulationResult, Verification
from .simulate import SolverOptions, simulate

__all__ = [
    "SIGNAL_UNITS",
    "BatchResult",
    "Extrema",
    "Implementation",
    "Link",
    "SampledData",
    "SimulationError",
    "SimulationResult",
    "SolverOptions",
    "Verification",
    "simulate",
    "simulate_batch",
    "simulate_by_follower",
]
