"""Built-in problems: the paper's Case 1 and Case 2."""

from .paper import CASES, case1, case2, paper_controller, paper_dead_zone, paper_graph

__all__ = ["CASES", "case1", "case2", "paper_controller", "paper_dead_zone", "paper_graph"]
