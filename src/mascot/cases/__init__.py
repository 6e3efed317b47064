"""Built-in problems: the paper's Case 1 and Case 2 (and variants with negative directions)."""

from .paper import (
    CASES,
    SCHEME_LABELS,
    SCHEMES,
    case1,
    case1_mixed,
    case2,
    case2_mixed,
    fixed_gain_controller,
    paper_controller,
    paper_dead_zone,
    paper_graph,
)

__all__ = [
    "CASES",
    "SCHEMES",
    "SCHEME_LABELS",
    "case1",
    "case1_mixed",
    "case2",
    "case2_mixed",
    "fixed_gain_controller",
    "paper_controller",
    "paper_dead_zone",
    "paper_graph",
]
