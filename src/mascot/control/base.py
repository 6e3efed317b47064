"""What every controller provides to ``simulate``.

A controller is a small immutable object plus one compiled kernel. The simulator owns the plant
(x, v), the leader and the actuators; the controller owns its own states (adaptive estimates,
Nussbaum arguments, filters) and computes the commanded input u. A new scheme is one file: a
frozen dataclass subclassing ``Controller`` with a ``key`` (which registers it: scenario files
``scheme = "key"``, ``mascot compare --schemes``, sweeps, labels and units find it), its
``signals`` (one table of ``Signal(name, unit, label, description)``), its ``layout`` (a
``StateLayout`` of named blocks), its ``pack`` and a module-level ``@numba.njit(cache=True)``
kernel::

    kernel(t, yc, plant, env, q, dyc, u, sig, counters)

- ``t``: time; ``yc``: the controller's states (``layout``); ``dyc``: write their derivatives.
- ``plant``: a ``mascot.interface.Plant`` (graph in CSR form, true gains, each follower's
  actuator pieces, leader), read by attribute: ``plant.indptr``, ``plant.pinning``.
- ``env``: a ``mascot.interface.Env``: each follower's own ``env.x``, ``env.v``, ``env.xdot``
  (x' known without u) and ``env.gd`` (g + delta2); ``env.lead[:, i]`` ([x_d, x_d', x_d''] as
  follower i has it); ``env.x_nb[e]``, ``env.v_nb[e]`` (neighbour ``plant.indices[e]`` as
  follower i has received it, for e in ``plant.indptr[i] : plant.indptr[i + 1]``) and
  ``env.nussbaum(code, c, k)``. Reading neighbours and the leader only through these lets
  ``simulate(..., implementation=...)`` put a sampled network between the agents.
  ``env.agents``: the followers to compute (``for k in range(env.agents.size): i =
  env.agents[k]``); every follower except in a multirate solve, which evaluates those it steps.
  Follower i's derivatives may depend only on its own states and what ``env`` gives of whom it
  hears.
- ``q``: the tuple returned by ``pack``; ``u``: write every agent's commanded input here.
- ``sig``: shape (len(signals), n) or (0, 0); when it has rows, write every signal (row numbers
  from ``signal_rows``, never typed by hand).
- ``counters``: float array; entries from 1 on are the controller's ``counter_names``.

Fields are read from scenario and sweep files through their metadata (``mascot.params.param``):
type, per-agent or scalar, bounds, default and a one-line doc, so a default lives in one place.
``extrema_signals`` are signals whose true extrema over every accepted step are kept;
``singular_signal`` a signal (Scheme 1's alpha-dot denominator) whose approach to zero is a
singularity; ``parallel_kernel`` the same computation over ``numba.prange`` for single runs of
large networks (``SolverOptions.parallel_agents``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import fields, is_dataclass
from typing import ClassVar

import numpy as np

from ..interface import Signal, StateLayout
from ..registry import CONTROLLERS

__all__ = ["Controller", "Signal", "StateLayout"]


class Controller:
    """Base class of the controllers ``simulate`` accepts; see the module docstring."""

    key: ClassVar[str] = ""
    label: ClassVar[str] = ""
    kernel: ClassVar[Callable]
    parallel_kernel: ClassVar[Callable | None] = None
    signals: ClassVar[tuple[Signal, ...]] = ()
    signal_names: ClassVar[tuple[str, ...]] = ()
    # Signals whose extrema over every accepted step the solver keeps (besides dx, u and uF).
    extrema_signals: ClassVar[tuple[str, ...]] = ()
    # A signal whose approach to zero makes the closed loop singular (the solve stops as
    # ``singular`` when it changes sign or is near zero where the step size collapses).
    singular_signal: ClassVar[str | None] = None
    counter_names: ClassVar[tuple[str, ...]] = ()
    name: str = "controller"

    def __init_subclass__(cls, key: str | None = None, label: str | None = None, **kwargs):
        super().__init_subclass__(**kwargs)
        if "signals" in cls.__dict__:
            cls.signal_names = tuple(s.name for s in cls.signals)
        if key is not None:
            cls.key = key
            cls.label = label or key
            CONTROLLERS.add(key, cls)

    def layout(self, n: int) -> StateLayout:
        """The controller's states as named blocks (see ``StateLayout``)."""
        raise NotImplementedError

    def state_size(self, n: int) -> int:
        """Number of controller states for n agents."""
        return self.layout(n).size(n)

    def initial_state(self, n: int) -> np.ndarray:
        """Controller states at t0 (filters set by ``initial_copies`` are overwritten)."""
        raise NotImplementedError

    def initial_copies(self, n: int) -> dict[int, str]:
        """{offset in the controller states: signal name}: states that start equal to a signal.

        The simulator evaluates the kernel once at t0 and copies each named signal (one value
        per agent) into ``yc[offset : offset + n]``, so a filter starts without a jump. The
        signal must not depend on the state it initialises.
        """
        return {}

    def state_label(self, offset: int, n: int) -> tuple[int, str] | None:
        """(agent from 0, name) of controller state ``offset``, for messages (None: unknown)."""
        try:
            return self.layout(n).label(offset, n)
        except NotImplementedError:
            return None

    def pack(self, problem) -> tuple:
        """The parameters the kernel reads, as a tuple of arrays and scalars."""
        raise NotImplementedError

    def for_sample_period(self, period: float) -> Controller:
        """This controller as it runs at sample period ``period`` (0: the continuous loop).

        Raise ``ValueError`` naming the field when a setting needs what no sampled controller
        has (Scheme 1's exact alpha-dot); return a configured copy when a setting depends on
        the period. The default: the controller itself.
        """
        return self

    def sample_update_blocks(self) -> tuple[str, ...]:
        """State blocks a sampled controller updates only at the samples, by forward Euler,
        whatever the discretisation (Scheme 1's alpha_{k-1} of alpha_dot = "difference")."""
        return ()

    def nussbaum_functions(self) -> tuple[type, ...]:
        """The Nussbaum classes this controller evaluates (its fields that are Nussbaum functions)."""
        from .nussbaum import Nussbaum

        if not is_dataclass(self):
            return ()
        found = {type(getattr(self, f.name)) for f in fields(self) if isinstance(getattr(self, f.name), Nussbaum)}
        return tuple(sorted(found, key=lambda cls: cls.code))

    def describe(self) -> dict:
        """Metadata recorded in results."""
        return {"controller": self.name}

    # Messages of the simulator's watch, in the controller's own terms.
    def singular_message(self, agent: int, t: float, value: float) -> str:
        """Why the solve stopped as ``singular`` (``singular_signal`` of ``agent`` reached ``value``)."""
        return (
            f"follower {agent + 1}'s {self.singular_signal} reached {value:.3g} at t = {t:.6g} s: the closed loop "
            "is singular there"
        )

    def near_singular_message(self, agent: int, value: float, t: float) -> str:
        """A warning: ``singular_signal`` of ``agent`` came down to ``value`` at ``t`` (but not to zero)."""
        return f"follower {agent + 1}'s {self.singular_signal} fell to {value:.3g} at t = {t:.6g} s"

    def counters_message(self, stats: dict) -> str:
        """What the controller's counters say, appended to the run's message ("" when nothing)."""
        return ""
