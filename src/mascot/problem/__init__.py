"""The plant: follower agents, communication graph, leader trajectory, actuator faults."""

from .agents import Agents, zero_disturbance, zero_drift
from .faults import Actuator, DeadZone, NoFault
from .graph import Graph
from .leader import Leader
from .problem import Problem

__all__ = ["Actuator", "Agents", "DeadZone", "Graph", "Leader", "NoFault", "Problem", "zero_disturbance", "zero_drift"]
