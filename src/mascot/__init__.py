"""mascot: multi-agent systems control toolkit.

Simulate, check and compare distributed adaptive controllers of uncertain nonlinear
leader-follower multi-agent systems with unknown control directions and actuator faults.
"""

from ._cache import ensure_writable_numba_cache
from ._version import __version__ as __version__

ensure_writable_numba_cache()  # before numba is imported: it reads NUMBA_CACHE_DIR once

from .cases import case1, case2, paper_controller
from .control import (
    Controller,
    ExpSquaredCos,
    FixedGain,
    GaussianFuzzyBasis,
    KappaCosSqrt,
    KappaSquaredCos,
    KappaSquaredSin,
    Nussbaum,
    Scheme1,
    Scheme2,
    nussbaum,
)
from .pipeline import simulate, simulate_batch, simulate_by_follower
from .problem import Agents, DeadZone, Graph, Leader, NoFault, Problem
from .simulation import Implementation, Link, SimulationError, SimulationResult, SolverOptions

# The application layer (mascot.app) imports matplotlib and xarray: loaded on first use.
_APP = ("run_scenario", "compare", "reproduce", "with_overrides")


def __getattr__(name: str):
    if name in _APP:
        from . import app

        return getattr(app, name)
    if name in ("load_scenario", "loads_scenario"):
        from . import scenario

        return getattr(scenario, name)
    raise AttributeError(f"module 'mascot' has no attribute {name!r}")


__all__ = [
    "Agents",
    "Controller",
    "DeadZone",
    "ExpSquaredCos",
    "FixedGain",
    "GaussianFuzzyBasis",
    "Graph",
    "KappaCosSqrt",
    "KappaSquaredCos",
    "KappaSquaredSin",
    "Leader",
    "NoFault",
    "Nussbaum",
    "Problem",
    "Scheme1",
    "Scheme2",
    "SimulationError",
    "SimulationResult",
    "SolverOptions",
    "Implementation",
    "Link",
    "case1",
    "case2",
    "compare",
    "load_scenario",
    "loads_scenario",
    "nussbaum",
    "paper_controller",
    "reproduce",
    "run_scenario",
    "simulate",
    "simulate_batch",
    "simulate_by_follower",
    "with_overrides",
]
