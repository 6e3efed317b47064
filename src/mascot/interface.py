"""What compiled code passes between the plant and a controller kernel, read by attribute.

``Plant`` holds what is fixed during a solve (the graph in CSR form, the true input gains, each
follower's actuator pieces, the packed leader); ``Env`` what the simulator computes at each time
before calling the kernel. Both are ``typing.NamedTuple``: numba compiles attribute access on them
to a field offset, so a new field never shifts the others, and the kernels stay cacheable on disk.
``Signal`` rows and ``StateLayout`` blocks describe a controller's outputs and states once, and
everything else (row numbers, units, offsets, labels in messages) is derived from them.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Any, NamedTuple

import numpy as np

__all__ = ["Plant", "Env", "Signal", "StateLayout", "signal_rows", "PLANT_SIGNALS"]

# The plant's signal rows, before a controller's own (``Signal`` rows).
PLANT_SIGNALS = ("x", "v", "x_d", "dx", "u", "uF")


class Plant(NamedTuple):
    """What a kernel may read of the plant (constant during a solve, except time-varying actuator pieces).

    ``indptr, indices, weights``: the graph in CSR form (row i lists whom i receives from, with
    weights a_ij); ``pinning``: b_i; ``a1, a2``: the true input gains (for idealised designs such
    as exact alpha-dot only); ``act_breaks, act_slopes, act_offsets``: follower i's piecewise-
    linear actuator uF = slope u + offset on the pieces separated by ``act_breaks[i]`` (padded
    with +inf where followers have fewer pieces); ``leader``: the packed leader; ``act_code``:
    -1 for a piecewise-linear actuator, else the code of follower i's nonlinear actuator, whose
    constant parameters are ``act_params[i]``; ``followers``: 0, 1, ..., n-1 (``Env.agents`` of an
    evaluation of every follower).
    """

    n: Any
    indptr: np.ndarray
    indices: np.ndarray
    weights: np.ndarray
    pinning: np.ndarray
    a1: np.ndarray
    a2: np.ndarray
    act_breaks: np.ndarray
    act_slopes: np.ndarray
    act_offsets: np.ndarray
    leader: np.ndarray
    act_code: np.ndarray
    act_params: np.ndarray
    followers: np.ndarray


class Env(NamedTuple):
    """What each follower knows at time t when the kernel is called.

    ``x, v``: each follower's own position and velocity (as measured, in a sampled-data run);
    ``xdot``: x' (known without u); ``gd``: g + delta2 (both zero in a sampled-data run, where no
    sensor gives them); ``lead``: shape (3, n), column i is [x_d, x_d', x_d''] as follower i has
    it; ``nussbaum``: the compiled ``nussbaum(code, parameter, kappa) -> (N, N')`` of the Nussbaum
    functions the controller holds (``Nussbaum.code`` and ``Nussbaum.parameter`` in the packed
    parameters select one); ``x_nb, v_nb``: per graph edge e (CSR order: follower i receives from
    ``plant.indices[e]``), the neighbour's position and velocity as follower i has received it;
    ``agents``: the followers whose derivatives and signals are wanted (every follower, except in
    a multirate solve, which evaluates the followers it steps: there the other followers' entries
    of ``x``, ``v`` and ``xdot`` are only valid where they are someone's neighbour).

    A kernel reads its neighbours through ``x_nb``/``v_nb`` and the leader through ``lead``, so
    that a network (delay, loss, event-triggered messages) can sit between the agents; in a
    continuous run they are exact copies. It loops over ``agents`` (``for k in range(agents.size):
    i = agents[k]``); one that loops over every follower gives the same results, but a multirate
    solve then pays for every follower at every evaluation.
    """

    x: np.ndarray
    v: np.ndarray
    xdot: np.ndarray
    gd: np.ndarray
    lead: np.ndarray
    nussbaum: Any
    x_nb: np.ndarray
    v_nb: np.ndarray
    agents: np.ndarray


class Signal(NamedTuple):
    """One signal row of a controller: name, unit, label (for axes) and a one-line description."""

    name: str
    unit: str = ""
    label: str = ""
    description: str = ""


def signal_rows(name: str, signals: tuple[Signal, ...]) -> type[IntEnum]:
    """An ``IntEnum`` of the rows of ``signals`` (numba reads its members as constants in kernels)."""
    return IntEnum(name, [(s.name, k) for k, s in enumerate(signals)])  # type: ignore[return-value]


class StateLayout:
    """A controller's state vector as named blocks of ``width`` entries per agent, agent-major per block.

    ``StateLayout(("kappa1", 1), ("W1", 7))`` holds kappa1 of every agent, then W1 of agent 1
    (7 entries), of agent 2, and so on.
    """

    def __init__(self, *blocks: tuple[str, int]):
        names = [b[0] for b in blocks]
        if len(set(names)) != len(names):
            raise ValueError(f"blocks: names must be distinct, got {names}")
        self.blocks = tuple((str(name), int(width)) for name, width in blocks)

    def size(self, n: int) -> int:
        """Number of states for n agents."""
        return n * sum(width for _, width in self.blocks)

    def offset(self, name: str, n: int) -> int:
        """Where block ``name`` starts."""
        start = 0
        for block, width in self.blocks:
            if block == name:
                return start
            start += n * width
        raise KeyError(f"state block {name!r}; the layout has {', '.join(b for b, _ in self.blocks)}")

    def offsets(self, n: int) -> np.ndarray:
        """Start of every block, in order (for the kernel)."""
        return np.array([self.offset(name, n) for name, _ in self.blocks], dtype=np.int64)

    def label(self, offset: int, n: int) -> tuple[int, str] | None:
        """(agent from 0, name) of state ``offset``: ``kappa1``, or ``W1[3]`` for a wider block."""
        start = 0
        for name, width in self.blocks:
            if offset < start + n * width:
                agent, entry = divmod(offset - start, width)
                return agent, name if width == 1 else f"{name}[{entry}]"
            start += n * width
        return None
