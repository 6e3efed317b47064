"""Names that only a generated plant module defines (``_plant.py``), for the loops written elsewhere
whose source is copied into it (``_sampled.run_sampled``, ``derive_held``).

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
# The plant with the held input, and the solver's ``advance`` over it.
rhs_held = _placeholder("rhs_held")
advance_held = _placeholder("advance_held")
