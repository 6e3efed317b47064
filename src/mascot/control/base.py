"""What every controller provides to ``simulate``.

A controller is a small immutable object plus one compiled kernel. The simulator owns the plant
(x, v), the leader and the actuator; the controller owns its own states (adaptive estimates,
Nussbaum arguments, filters) and computes the commanded input u. A new scheme is one file: a
frozen dataclass subclassing ``Controller`` and a module-level ``@numba.njit(cache=True)``
kernel with the signature below. Nothing in the simulator changes.

Kernel signature::

    kernel(t, yc, plant, env, q, dyc, u, sig, counters)

- ``t``: time; ``yc``: the controller's states (length ``state_size(n)``); ``dyc``: write their
  derivatives here.
- ``plant``: (n, indptr, indices, weights, pinning, a1, a2, act_breaks, act_slopes, act_offsets,
  leader): the graph in CSR form (row i lists whom i receives from), the true input gains and
  actuator pieces (for idealised designs such as exact alpha-dot only) and the packed leader.
- ``env``: (x, v, xdot, gd, lead): positions, velocities, x' (known without u), g + delta2, and
  lead = [x_d, x_d', x_d''].
- ``q``: the tuple returned by ``pack``.
- ``u``: write the commanded input of every agent here.
- ``sig``: shape (len(signal_names), n) or (0, 0); when it has rows, write every signal.
- ``counters``: float array; entries from 1 on are the controller's ``counter_names``.

Two optional class attributes feed the solver's watch: ``extrema_signals`` (signals whose true
extrema over every accepted step are kept, as for dx, u and uF) and ``singular_signal`` (a
signal, such as Scheme 1's alpha-dot denominator, whose approach to zero is a singularity).

A controller may also set ``parallel_kernel``: the same computation with the agents shared among
threads (``numba.prange``); ``simulate`` uses it for single runs of large networks
(``SolverOptions.parallel_agents``), never inside ``simulate_batch``'s parallel loop over runs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import numpy as np

__all__ = ["Controller"]


class Controller:
    """Base class of the controllers ``simulate`` accepts; see the module docstring."""

    kernel: ClassVar[Callable]
    parallel_kernel: ClassVar[Callable | None] = None
    signal_names: ClassVar[tuple[str, ...]] = ()
    # Signals whose extrema over every accepted step the solver keeps (besides dx, u and uF).
    extrema_signals: ClassVar[tuple[str, ...]] = ()
    # A signal whose approach to zero makes the closed loop singular (the solve stops as
    # ``singular`` when it changes sign or is near zero where the step size collapses).
    singular_signal: ClassVar[str | None] = None
    counter_names: ClassVar[tuple[str, ...]] = ()
    name: str = "controller"

    def state_size(self, n: int) -> int:
        """Number of controller states for n agents."""
        raise NotImplementedError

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
        return None

    def pack(self, problem) -> tuple:
        """The parameters the kernel reads, as a tuple of arrays and scalars."""
        raise NotImplementedError

    def describe(self) -> dict:
        """Metadata recorded in results."""
        return {"controller": self.name}
