"""Names that only a generated plant module defines (``_plant.py``), for the loops written elsewhere
whose source is copied into it (``_solver.advance`` and the numerics it calls, the multirate,
by-follower and sample loops).

Imported by those loops so that they read, lint and type-check as ordinary code. In the generated
module the real functions shadow these; a placeholder called from Python says where they live.
"""

from __future__ import annotations

from collections.abc import Callable


def _placeholder(name: str) -> Callable:
    def placeholder(*args, **kwargs):
        raise RuntimeError(f"{name} exists only inside a generated plant module (mascot.simulation._plant)")

    placeholder.__name__ = placeholder.__qualname__ = name
    return placeholder


# The controller's kernel, inlined into the generated module's right-hand sides.
controller_kernel = _placeholder("controller_kernel")
# ``env.nussbaum``: the Nussbaum functions the controllers hold, dispatched by registry code.
nussbaum = _placeholder("nussbaum")
# What ``env.nussbaum`` holds: ``nussbaum``, or 0 for a kernel that calls it as a global.
env_nussbaum = _placeholder("env_nussbaum")
# The right-hand sides: the whole network's, with the input held, of a set of followers.
rhs = _placeholder("rhs")
rhs_held = _placeholder("rhs_held")
rhs_subset = _placeholder("rhs_subset")
# ``_solver.advance`` over ``rhs_held``.
advance_held = _placeholder("advance_held")
# What a loop reads of the closed loop, bound per kind of loop (``_solver``, ``_byfollower``):
# the derivative of its block of states, the extrema of an accepted step, and what goes back into
# the full state when it returns.
evaluate = _placeholder("evaluate")
record = _placeholder("record")
finish = _placeholder("finish")
