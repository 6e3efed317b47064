"""What the runs of a batch share and how they differ: the variations and one structure.

``solve_batch`` runs many variants of one problem, each solved as the whole network, on a thread
or follower by follower (``solve``); every way builds its runs with ``apply_variation`` and
``apply_implementation`` and checks them with ``check_same_structure``.
"""

from __future__ import annotations

from dataclasses import replace

from ..control.base import Controller
from ..problem.problem import Problem
from ._engine import schedule
from .implementation import Implementation

__all__ = ["apply_variation", "apply_implementation", "check_same_structure"]

_SECTIONS = ("agents", "fault", "controller", "implementation")


def apply_variation(problem: Problem, controller: Controller, variation: dict) -> tuple[Problem, Controller]:
    """Problem and controller with ``{"agents.a1": ..., "fault.omega": ..., "controller.rho1": ...}`` set."""
    agents_kw: dict[str, object] = {}
    fault_kw: dict[str, object] = {}
    ctrl_kw: dict[str, object] = {}
    for key, value in variation.items():
        section, _, name = key.partition(".")
        if section not in _SECTIONS or not name:
            raise ValueError(
                f"variations: unknown key {key!r}; use agents.<field>, fault.<field>, controller.<field> or "
                "implementation.<field>"
            )
        if section == "implementation":
            continue  # read by ``apply_implementation``
        {"agents": agents_kw, "fault": fault_kw, "controller": ctrl_kw}[section][name] = value
    try:
        agents = replace(problem.agents, **agents_kw) if agents_kw else problem.agents  # type: ignore[arg-type]
        if fault_kw and problem.shared_actuator is None:
            raise ValueError(
                f"variations: {sorted(fault_kw)} need one fault for every follower; this problem gives each its own"
            )
        actuator = replace(problem.actuator, **fault_kw) if fault_kw else problem.actuator  # type: ignore[type-var]
        controller = replace(controller, **ctrl_kw) if ctrl_kw else controller  # type: ignore[type-var]
    except TypeError as exc:
        raise ValueError(f"variations: {exc}") from None
    return replace(problem, agents=agents, actuator=actuator), controller


def apply_implementation(implementation: Implementation, variation: dict) -> Implementation:
    """``implementation`` with the ``implementation.<field>`` entries of ``variation`` set."""
    changes = {k.partition(".")[2]: v for k, v in variation.items() if k.startswith("implementation.")}
    if not changes:
        return implementation
    try:
        return replace(implementation, **changes)
    except TypeError as exc:
        raise ValueError(f"variations: {exc}") from None


def _schedule_key(problem: Problem):
    func = schedule(problem)
    return None if func is None else func.__mascot_source__


def check_same_structure(base: Problem, varied: Problem, variation: dict) -> None:
    """Every run shares the compiled code: same plant functions, graph and fault schedule."""
    for name in ("f", "g", "delta1", "delta2"):
        if getattr(varied.agents, name) is not getattr(base.agents, name):
            raise ValueError(f"variations: agents.{name} must be the same in every run (it is compiled once)")
    if varied.graph is not base.graph:
        raise ValueError("variations: the graph must be the same in every run")
    if _schedule_key(varied) != _schedule_key(base):
        raise ValueError(
            f"variations: {sorted(k for k in variation if k.startswith('fault.'))} change the compiled schedule of "
            "a time-varying fault; run such variants in separate batches"
        )
