"""The engine: ``solve`` integrates one closed loop, ``solve_batch`` many variants of one, and the
result they return. ``mascot.simulate``, ``mascot.simulate_batch`` and
``mascot.simulate_by_follower`` (``mascot.pipeline``) run these and add the verification and a
batch's rows."""

from .batch import solve_batch
from .implementation import Implementation, Link, SampledData
from .result import SIGNAL_UNITS, Extrema, SimulationError, SimulationResult, Verification
from .simulate import SolverOptions, solve

__all__ = [
    "SIGNAL_UNITS",
    "Extrema",
    "Implementation",
    "Link",
    "SampledData",
    "SimulationError",
    "SimulationResult",
    "SolverOptions",
    "Verification",
    "solve",
    "solve_batch",
]
