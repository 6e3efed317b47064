"""The paper's two simulation cases (Section 4: Figures 3-9 and 10-18), built from the public objects."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import replace

import numpy as np

from ..control import FixedGain, Scheme1, Scheme2
from ..control.base import Controller
from ..problem import Agents, DeadZone, Graph, Leader, Problem, zero_disturbance, zero_drift
from ..problem.expressions import compile_expression
from ..registry import CONTROLLERS

__all__ = [
    "case1",
    "case2",
    "case1_mixed",
    "case2_mixed",
    "paper_controller",
    "paper_graph",
    "fixed_gain_controller",
    "CASES",
    "SCHEMES",
    "SCHEME_LABELS",
]

# Figure 2: F1 hears the leader; F2 hears F1; F3 and F4 hear F2.
PAPER_LAPLACIAN = [[0, 0, 0, 0], [-1, 1, 0, 0], [0, -1, 1, 0], [0, -1, 0, 1]]
PAPER_PINNING = [1, 0, 0, 0]


def paper_graph() -> Graph:
    """The communication graph of the paper's Figure 2."""
    return Graph.from_laplacian(PAPER_LAPLACIAN, PAPER_PINNING)


def paper_controller(alpha_dot: str = "exact", tau: float = 0.01) -> Scheme1:
    """Scheme 1 with the design parameters of Sections 4 and 5 of the paper.

    Parameters
    ----------
    alpha_dot : {"exact", "filtered"}
        How alpha' is obtained (see ``Scheme1``).
    tau : float
        Filter time constant of ``alpha_dot="filtered"``.
    """
    return Scheme1(alpha_dot=alpha_dot, tau=tau)  # the class defaults are the paper's


def paper_dead_zone() -> DeadZone:
    """omega = 1.5, b_r = 0.3, b_l = 0.1."""
    return DeadZone(omega=1.5, b_right=0.3, b_left=0.1)


def case1_f(x, v):
    """f_i = x_i exp(-1.5 x_i)."""
    return x * np.exp(-1.5 * x)


def case1_g(x, v):
    """g_i = 0.3 sin(x_i) cos(v_i)."""
    return 0.3 * np.sin(x) * np.cos(v)


def case1_delta1(t):
    """Delta_i1 = 0.01 sin t."""
    return 0.01 * np.sin(t)


def case1_delta2(t):
    """Delta_i2 = 0.01 cos t."""
    return 0.01 * np.cos(t)


# The shipped case1.toml writes these four as expressions. Compiled from the expressions' source
# (the same arithmetic, so the same numbers), the paper's Case 1 in Python and its scenario file
# make one compiled plant module, not two.
for _func, _text, _args in (
    (case1_f, "x*exp(-1.5*x)", ("x", "v")),
    (case1_g, "0.3*sin(x)*cos(v)", ("x", "v")),
    (case1_delta1, "0.01*sin(t)", ("t",)),
    (case1_delta2, "0.01*cos(t)", ("t",)),
):
    _func.__mascot_source__ = compile_expression(_text, _args).__mascot_source__  # type: ignore[union-attr]


def ship_g(x, v):
    """f_i2 = -x_i2/21 - 0.3 x_i2^3 / 21 (Case 2, the ship's yaw-rate dynamics)."""
    return -v / 21.0 - 0.3 * v**3 / 21.0


def case1(a1=1.5, a2=2.0) -> Problem:
    """Case 1: four second-order nonlinear followers (Section 4, Figures 3-9).

    ``a1`` and ``a2`` (scalars or one per agent) let the same case be run with other control
    directions; the paper's are 1.5 and 2.
    """
    agents = Agents(
        x0=[0.25, 0.15, 0.1, 0.35],
        v0=[0.0, 0.0, 0.0, 0.0],
        a1=a1,
        a2=a2,
        f=case1_f,
        g=case1_g,
        delta1=case1_delta1,
        delta2=case1_delta2,
    )
    return Problem(agents, paper_graph(), Leader.sinusoid(0.2, 0.5, 1.0), paper_dead_zone(), name="case1")


def case2(a1=1.0, a2=0.23 / 21.0) -> Problem:
    """Case 2: four ships' steering dynamics (Figures 10-16): x' = x2, x2' = B uF + f(x2).

    ``a1`` and ``a2`` (scalars or one per agent) default to the paper's 1 and B = 0.23/21.
    """
    agents = Agents(
        x0=[0.3, 0.2, 0.1, 0.05],
        v0=[0.0, 0.0, 0.0, 0.0],
        a1=a1,
        a2=a2,
        f=zero_drift,
        g=ship_g,
        delta1=zero_disturbance,
        delta2=zero_disturbance,
    )
    return Problem(agents, paper_graph(), Leader.sinusoid(0.2, 0.5, 1.0), paper_dead_zone(), name="case2")


# The mixed variants flip follower 1's input gain a_12 and follower 3's first-layer gain a_31.
MIXED_A1 = np.array([1.0, 1.0, -1.0, 1.0])
MIXED_A2 = np.array([-1.0, 1.0, 1.0, 1.0])


def case1_mixed() -> Problem:
    """Case 1 with a_12 < 0 and a_31 < 0 (two unknown control directions negative)."""
    return replace(case1(a1=1.5 * MIXED_A1, a2=2.0 * MIXED_A2), name="case1-mixed")


def case2_mixed() -> Problem:
    """Case 2 with a_12 < 0 and a_31 < 0 (two unknown control directions negative)."""
    return replace(case2(a1=MIXED_A1, a2=0.23 / 21.0 * MIXED_A2), name="case2-mixed")


def fixed_gain_controller(direction: int = 1) -> Scheme1:
    """The known-direction baseline: Scheme 1 with N replaced by the fixed gain of ``direction``."""
    sign = "+" if direction == 1 else "-"
    return replace(paper_controller(), nussbaum=FixedGain(direction), name=f"fixed{sign}")


CASES = {"case1": case1, "case2": case2, "case1-mixed": case1_mixed, "case2-mixed": case2_mixed}

# Named variants of the comparison; every registered scheme key is a name too (its default object).
_VARIANTS: dict[str, tuple[Callable[[], Controller], str]] = {
    "scheme1": (lambda: paper_controller("exact"), "Scheme 1 (this paper)"),
    "scheme1-filtered": (
        lambda: replace(paper_controller("filtered"), name="scheme1-filtered"),
        "Scheme 1, filtered alpha-dot",
    ),
    "scheme2": (Scheme2.published, "Scheme 2 (reconstruction, published parameters)"),
    "fixed+": (lambda: fixed_gain_controller(1), "fixed gain, assumed direction +1"),
    "fixed-": (lambda: fixed_gain_controller(-1), "fixed gain, assumed direction -1"),
}


class _Schemes(Mapping):
    """Scheme factories by the names the command line takes: the variants, then every registered key."""

    def __getitem__(self, name: str) -> Callable[[], Controller]:
        if name in _VARIANTS:
            return _VARIANTS[name][0]
        if name in CONTROLLERS:
            return CONTROLLERS.get(name)
        raise KeyError(name)

    def __iter__(self) -> Iterator[str]:
        yield from _VARIANTS
        yield from (key for key in CONTROLLERS if key not in _VARIANTS)

    def __len__(self) -> int:
        return sum(1 for _ in self)


class _Labels(Mapping):
    """Labels of the names in ``SCHEMES`` (a registered class's ``label``)."""

    def __getitem__(self, name: str) -> str:
        if name in _VARIANTS:
            return _VARIANTS[name][1]
        if name in CONTROLLERS:
            return CONTROLLERS.get(name).label
        raise KeyError(name)

    def __iter__(self) -> Iterator[str]:
        return iter(SCHEMES)

    def __len__(self) -> int:
        return len(SCHEMES)


SCHEMES = _Schemes()
SCHEME_LABELS = _Labels()
