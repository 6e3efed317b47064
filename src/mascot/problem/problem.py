"""The whole plant: agents, graph, leader and actuator, checked for consistency."""

from __future__ import annotations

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
    actuator : Actuator
        Fault model applied to every follower's input (``NoFault()`` by default).
    name : str
        Label used in results and figures.
    """

    agents: Agents
    graph: Graph
    leader: Leader
    actuator: Actuator = field(default_factory=NoFault)
    name: str = "problem"

    def __post_init__(self) -> None:
        for fname, cls in (("agents", Agents), ("graph", Graph), ("leader", Leader), ("actuator", Actuator)):
            if not isinstance(getattr(self, fname), cls):
                raise TypeError(f"{fname}: expected a {cls.__name__}, got {type(getattr(self, fname)).__name__}")
        if self.graph.n != self.agents.n:
            raise ValueError(f"graph: has {self.graph.n} followers but agents has {self.agents.n}")

    @property
    def n(self) -> int:
        """Number of followers."""
        return self.agents.n
