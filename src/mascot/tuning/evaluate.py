"""One trial's evaluation on one core: its runs in order of hardness, stopped early when it cannot pass.

A trial stops (is pruned, skipping the runs left) at the first run that breaks a constraint, or,
with one objective, as soon as the runs done so far prove that it cannot beat the best trial known
when it was asked (the base parameters included): the worst of a run metric can only grow, its
mean is at least the sum so far over the set's size, and a rate can only reach (runs left + runs
that pass) over the set's size. So a pruned trial is never one that would have been better than
that best.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import time

import numpy as np

from ..analysis.studies import row_error, row_outcome
from ..problem.faults import Chain, NoFault, Saturation
from .spec import CONSTRAINTS, RUN_METRICS

__all__ = ["evaluate_trial", "saturated", "run_values", "shortfall", "UNMET"]

# A constraint's shortfall in a run that did not finish (or, for the saturated run, did not reach t1):
# larger than any near miss, in the same decades as the graded ones.
UNMET = 5.0

_SCENARIOS: dict = {}


def saturated(actuator, u_max: float):
    """``actuator`` followed by |uF| <= u_max (a chain of piecewise-linear faults)."""
    limit = Saturation(u_max)
    if isinstance(actuator, NoFault):
        return limit
    if isinstance(actuator, Chain):
        return Chain((*actuator.stages, limit))
    if not actuator.piecewise_linear:
        raise ValueError(
            f"constraints.saturated_tracks: the base's fault {type(actuator).__name__} is not piecewise linear, so a "
            "saturation cannot be chained after it"
        )
    return Chain((actuator, limit))


def saturated_problem(problem, u_max: float):
    """The problem with a saturation |uF| <= u_max added after every follower's fault."""
    if problem.shared_actuator is not None:
        return dataclasses.replace(problem, actuator=saturated(problem.shared_actuator, u_max))
    return dataclasses.replace(problem, actuator=tuple(saturated(a, u_max) for a in problem.actuators))


def _scenario(task: dict):
    from ..scenario import loads_scenario

    key = (task["base_toml"], task["allow_python"])
    if key not in _SCENARIOS:
        _SCENARIOS[key] = loads_scenario(task["base_toml"], source="base.toml", allow_python=task["allow_python"])
    return _SCENARIOS[key]


def run_values(row: dict, band: float, horizon: float) -> dict:
    """What a trial keeps of one run: status, outcome, error, and every run metric."""
    out = {
        "status": row["status"],
        "outcome": row_outcome(row, band),
        "error": row_error(row),
        "t_final": float(row["t_final"]),
        "steps": int(row["steps"]),
        "failing_agent": int(row.get("failing_agent", 0)),
    }
    for name in RUN_METRICS:
        value = float(row.get(name, float("nan")))
        if name.startswith("settling_time") and row["status"] == "success" and not math.isfinite(value):
            value = horizon  # never settles within the band: counted as the whole horizon
        out[name] = value
    return out


def shortfall(v: dict, name: str, constraints: dict, t0: float, horizon: float) -> float:
    """How far one run ``v`` (``run_values``) is from meeting constraint ``name``: 0 when it meets it,
    else graded so that an optimiser can tell a near miss from a wild one: decades above the bound (at
    most 2) for a run that reached t1, and 2 to UNMET by how much of the horizon it missed for one
    that stopped ("finishes": the share of the horizon missed)."""

    def reached(t_final: float) -> float:
        return min(max((t_final - t0) / horizon, 0.0), 1.0) if math.isfinite(t_final) else 0.0

    def unfinished(t_final: float) -> float:
        return 2.0 + (UNMET - 2.0) * (1.0 - reached(t_final))

    if name == "finishes":
        return 0.0 if v["status"] == "success" else 1.0 - reached(v["t_final"])
    if v["status"] != "success":
        return unfinished(v["t_final"])
    if name == "peak_abs_u":
        peak, bound = v["peak_abs_u"], constraints["peak_abs_u"]
        if peak <= bound:
            return 0.0
        return min(math.log10(peak / bound), 2.0) if math.isfinite(peak) else 2.0
    if name == "tracks":
        outcome, error, t_final = v["outcome"], v["error"], v["t_final"]
    else:
        outcome = v.get("saturated_outcome")
        error, t_final = v.get("saturated_error", math.nan), v.get("saturated_t_final", t0)
    if outcome == "tracked":
        return 0.0
    if outcome != "bounded" or not math.isfinite(error):
        return unfinished(t_final)
    return min(max(math.log10(error / constraints["band"]), 1e-3), 2.0)


def _violated(values: dict, constraints: dict, t0: float, horizon: float, saturated_too: bool = True) -> str | None:
    """The first constraint one run breaks (None when it meets them all; ``saturated_too=False``: all
    but the saturated run's, which is not run yet)."""
    for name in CONSTRAINTS:
        if not constraints.get(name) or (name == "saturated_tracks" and not saturated_too):
            continue
        if shortfall(values, name, constraints, t0, horizon) > 0:
            return name
    return None


def _cannot_beat(objective: dict, done: list[dict], total: int, best: float | None) -> bool:
    """The runs done prove the trial's objective worse than ``best`` (see the module docstring)."""
    if best is None or not done:
        return False
    metric, over = objective["metric"], objective.get("over")
    if over is None:
        key = {"tracking_rate": "tracked", "finished_rate": "finished"}[metric]
        passed = sum(1 for v in done if (v["outcome"] == "tracked" if key == "tracked" else v["status"] == "success"))
        return (passed + total - len(done)) / total < best
    values = np.array([v[metric] for v in done], dtype=float)
    if not np.isfinite(values).all():
        return False
    bound = values.max() if over == "worst" else values.sum() / total
    return bool(bound > best)


def evaluate_trial(task: dict) -> dict:
    """Evaluate one trial's parameters on its runs (in the order given); see the module docstring.

    Returns ``{"index", "runs": [per-run values, with "run"], "pruned": reason or None, "wall_s"}``.
    """
    import numba

    from ..pipeline import simulate_batch

    start = time.perf_counter()
    numba.set_num_threads(1)
    for module in task.get("plugins", ()):
        importlib.import_module(module)
    scenario = _scenario(task)
    constraints = task["constraints"]
    horizon = task["t1"] - scenario.t0
    sat_problem = None
    if constraints.get("saturated_tracks"):
        sat_problem = saturated_problem(scenario.problem, constraints["saturated_tracks"])
    prune = task.get("prune") or {}
    done: list[dict] = []
    reason = None
    for run, variation in task["runs"]:
        variation = {**variation, **task["params"]}
        kwargs = dict(
            t0=scenario.t0,
            t1=task["t1"],
            saveat=task["saveat"],
            solver=task["solver"],
            chunk_size=1,
            implementation=scenario.implementation,
        )
        row = simulate_batch(scenario.problem, scenario.controller, [variation], **kwargs).rows[0]
        values = {"run": run, **run_values(row, constraints["band"], horizon)}
        others_met = _violated(values, constraints, scenario.t0, horizon, saturated_too=False) is None
        if sat_problem is not None and (not prune.get("enabled") or others_met):
            sat_row = simulate_batch(sat_problem, scenario.controller, [variation], **kwargs).rows[0]
            values["saturated_outcome"] = row_outcome(sat_row, constraints["band"])
            values["saturated_error"] = row_error(sat_row)
            values["saturated_t_final"] = float(sat_row["t_final"])
        done.append(values)
        if not prune.get("enabled") or len(done) == len(task["runs"]):
            continue  # after the last run there is nothing left to save: the trial is complete
        broken = _violated(values, constraints, scenario.t0, horizon)
        if broken is not None:
            reason = f"{broken} fails in run {run}"
            break
        if prune.get("objective") and _cannot_beat(prune["objective"], done, task["total"], prune.get("best")):
            reason = f"cannot beat the best trial ({prune['best']:.6g}) after run {run}"
            break
    return {"index": task["index"], "runs": done, "pruned": reason, "wall_s": time.perf_counter() - start}
