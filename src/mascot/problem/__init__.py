"""The plant: follower agents, communication graph, leader trajectory, actuator faults."""

from .agents import Agents, zero_disturbance, zero_drift
from .expressions import Expression, ExpressionError, compile_expression
from .faults import Actuator, Bias, Chain, DeadZone, LossOfEffectiveness, NoFault, Saturation, SmoothSaturation
from .graph import Graph
from .leader import Leader
from .problem import Problem

__all__ = [
    "Actuator",
    "Agents",
    "Bias",
    "Chain",
    "DeadZone",
    "Expression",
    "ExpressionError",
    "Graph",
    "Leader",
    "LossOfEffectiveness",
    "NoFault",
    "Problem",
    "Saturation",
    "SmoothSaturation",
    "compile_expression",
    "zero_disturbance",
    "zero_drift",
]
