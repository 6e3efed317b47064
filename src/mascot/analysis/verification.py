"""Whether a run's numbers are converged: the same run at tighter tolerances, compared metric by
metric (``simulate(..., verify=True)``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .._validation import finite_scalar
from ..simulation.result import SimulationResult, Verification
from ..simulation.simulate import SolverOptions, solve
from .metrics import tracking_metrics

__all__ = ["tightened", "compare_runs", "verify"]


def tightened(solver: SolverOptions, factor: float) -> SolverOptions:
    """The ``solver`` with rtol and atol divided by ``factor`` (and room for the extra steps).

    Parameters
    ----------
    solver : SolverOptions
        The settings of the run to verify.
    factor : float
        How much tighter the reference run is.
    """
    steps = 0 if solver.max_steps == 0 else int(solver.max_steps * max(1.0, factor ** (1.0 / 5.0)) * 2)
    return replace(solver, rtol=solver.rtol / factor, atol=solver.atol / factor, max_steps=steps)


def _change(value, ref) -> float:
    if np.isnan(value) and np.isnan(ref):
        return 0.0
    if np.isnan(value) or np.isnan(ref):
        return float("inf")
    return abs(value - ref) / max(abs(ref), 1e-300) if value != ref else 0.0


def compare_runs(
    result: SimulationResult, reference: SimulationResult, solver: SolverOptions, tolerance: float
) -> Verification:
    """The ``Verification`` of ``result`` by ``reference``, the same run at tighter tolerances.

    Parameters
    ----------
    result : SimulationResult
        The run to verify.
    reference : SimulationResult
        The same run solved at tighter tolerances.
    solver : SolverOptions
        The settings ``reference`` was solved with (recorded in the verification).
    tolerance : float
        The largest relative change of t_final and of every worst-agent and per-agent metric of
        ``tracking_metrics`` for the run to be converged (the status must be the same too).
    """
    mine, theirs = tracking_metrics(result), tracking_metrics(reference)
    ours = {"t_final": result.stats["t_final"], **mine["overall"]}
    refs = {"t_final": reference.stats["t_final"], **theirs["overall"]}
    changes, per_agent = {}, {}
    for name, value in ours.items():
        if name.endswith("_on_grid"):
            continue  # a sample of the output grid, not a property of the solution
        ref = refs.get(name, float("nan"))
        changes[name] = (float(value), float(ref), float(_change(value, ref)))
        if name in mine["agents"][0] and len(theirs["agents"]) == len(mine["agents"]):
            per_agent[name] = [_change(a[name], b[name]) for a, b in zip(mine["agents"], theirs["agents"], strict=True)]
    converged = result.status == reference.status and all(c[2] <= tolerance for c in changes.values())
    converged = converged and all(max(c) <= tolerance for c in per_agent.values())
    return Verification(
        solver.rtol, solver.atol, result.status, reference.status, changes, float(tolerance), bool(converged), per_agent
    )


def verify(
    result: SimulationResult, problem, controller, *, t0: float, t1: float, saveat, solver: SolverOptions,
    factor: float = 100.0, rtol: float = 1e-2, metadata: dict | None = None, implementation=None,
) -> SimulationResult:  # fmt: skip
    """``result`` with its ``Verification`` attached (``simulate(..., verify=True)``).

    Parameters
    ----------
    result : SimulationResult
        The run to verify, solved from ``problem``, ``controller`` and the settings below.
    problem : Problem
        Its problem.
    controller : Controller
        Its controller.
    t0 : float
        Start of its horizon (s).
    t1 : float
        End of its horizon (s).
    saveat : float or array_like, optional
        Its output times.
    solver : SolverOptions
        Its solver settings; the reference run divides rtol and atol by ``factor``.
    factor : float
        How much tighter the reference run is (> 1).
    rtol : float
        The largest relative change of a metric that counts as converged.
    metadata : dict, optional
        Extra entries for the reference result's ``attrs``.
    implementation : Implementation, optional
        Its digital, networked controller.
    """
    finite_scalar("verify_factor", factor, positive_only=True)
    finite_scalar("verify_rtol", rtol, positive_only=True)
    if factor <= 1.0:
        raise ValueError(f"verify_factor: must be > 1 (the reference run must be tighter), got {factor}")
    tight = tightened(solver, factor)
    reference = solve(
        problem, controller, t0=t0, t1=t1, saveat=saveat, solver=tight, metadata=metadata, implementation=implementation
    )
    verification = compare_runs(result, reference, tight, rtol)
    message = result.message + ("" if verification.converged else f"; {verification.summary()}")
    return replace(result, verification=verification, message=message)
