"""The simulator: one entry point, ``simulate``, and the result it returns."""

from .result import SIGNAL_UNITS, SimulationError, SimulationResult
from .simulate import SolverOptions, simulate

__all__ = ["SIGNAL_UNITS", "SimulationError", "SimulationResult", "SolverOptions", "simulate"]
