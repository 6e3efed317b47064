"""The whole plant: agents, graph, leader and actuator, checked for consistency."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from .agents import Agents
from .faults import Actuator, NoFault
from .graph import Graph
from .leader import Leader

__all__ = ["Problem"]


@dataclass(frozen=True, eq=False)
class Problem:
    """A leader-follower tracking problem.

    Parameters
    ----------
    agents : Agents
        Follower dynamics and initial states.
    graph : Graph
        Communication graph over the same followers.
    leader : Leader
        The trajectory to track.
    actuator : Actuator or sequence of Actuator
        Fault model applied to every follower's input (``NoFault()`` by default), or one per
        follower (``actuators`` is always the per-follower tuple).
    name : str
        Label used in results and figures.
    """

    agents: Agents
    graph: Graph
    leader: Leader
    actuator: Actuator | Sequence[Actuator] = field(default_factory=NoFault)
    name: str = "problem"

    def __post_init__(self) -> None:
        for fname, cls in (("agents", Agents), ("graph", Graph), ("leader", Leader)):
            if not isinstance(getattr(self, fname), cls):
                raise TypeError(f"{fname}: expected a {cls.__name__}, got {type(getattr(self, fname)).__name__}")
        if self.graph.n != self.agents.n:
            raise ValueError(f"graph: has {self.graph.n} followers but agents has {self.agents.n}")
        if not isinstance(self.actuator, Actuator):
            if isinstance(self.actuator, str) or not isinstance(self.actuator, Sequence):
                raise TypeError(
                    f"actuator: expected an Actuator or one per follower, got {type(self.actuator).__name__}"
                )
            items = tuple(self.actuator)
            if len(items) != self.agents.n:
                raise ValueError(f"actuator: expected one actuator per follower ({self.agents.n}), got {len(items)}")
            for i, a in enumerate(items):
                if not isinstance(a, Actuator):
                    raise TypeError(f"actuator[{i}]: expected an Actuator, got {type(a).__name__}")
            object.__setattr__(self, "actuator", items)

    @property
    def actuators(self) -> tuple[Actuator, ...]:
        """Every follower's actuator."""
        if isinstance(self.actuator, Actuator):
            return (self.actuator,) * self.n
        return tuple(self.actuator)

    @property
    def shared_actuator(self) -> Actuator | None:
        """The one actuator of every follower, or None when they have their own."""
        return self.actuator if isinstance(self.actuator, Actuator) else None

    def check_horizon(self, t0: float, t1: float) -> None:
        """Every time-varying actuator parameter is valid every 1 ms on [t0, t1] (ValueError if not)."""
        seen: list[Actuator] = []
        for a in self.actuators:
            if not any(a is b for b in seen):
                seen.append(a)
                a.check_horizon(t0, t1)

    @property
    def n(self) -> int:
        """Number of followers."""
        return self.agents.n
