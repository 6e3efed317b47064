"""The plant: follower agents, communication graph, leader trajectory, actuator faults."""

from .agents import Agents, zero_disturbance, zero_drift
from .expressions import Expression, ExpressionError, compile_expression
from .faults import Actuator, Bias, DeadZone, LossOfEffectiveness, NoFault, Saturation
from .graph import Graph
from .leader import Leader
from .problem import Problem

__all__ = [
    "Actuator",
    "Agents",
    "Bias",
    "DeadZone",
    "Expression",
    "ExpressionError",
    "Graph",
    "Leader",
    "LossOfEffectiveness",
    "NoFault",
    "Problem",
    "Saturation",
    "compile_expression",
    "zero_disturbance",
    "zero_drift",
]
