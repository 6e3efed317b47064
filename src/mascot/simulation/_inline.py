"""The controller kernel as the generated right-hand side calls it: inlined, with the kernels it
hands ``env`` to inlined too.

``env`` carries the Nussbaum dispatch as a function value. Inlined into ``rhs`` (numba IR), a
kernel's ``env.nussbaum(...)`` is a direct call and ``rhs`` is cached on disk; handed on to a
compiled function that is not inlined (a controller whose kernel calls a shipped one, as
``Scheme1``'s), the function value is materialised as an address, and numba then refuses to cache
``rhs`` and every loop that calls it ("uses dynamic globals"), so that they compile again in every
process. So every compiled function a kernel passes ``env`` to is inlined with it, recursively.
"""

from __future__ import annotations

import ast
import inspect
import textwrap
import types
from collections.abc import Callable
from typing import Any

import numba

__all__ = ["inline_kernel"]

_ENV = 3  # the position of ``env`` in a kernel's arguments (t, yc, plant, env, ...)


def _compiled_serial(value) -> bool:
    return isinstance(value, numba.core.registry.CPUDispatcher) and not value.targetoptions.get("parallel", False)


def _env_calls(func: Any, position: int) -> dict[str, int]:
    """{global name: position of env}: the calls in ``func`` of a compiled serial function
    that pass ``func``'s argument at ``position`` on."""
    code = func.__code__
    if position >= code.co_argcount:
        return {}
    env = code.co_varnames[position]
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    except (OSError, TypeError, SyntaxError):
        return {}
    found: dict[str, int] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            for k, arg in enumerate(node.args):
                if isinstance(arg, ast.Name) and arg.id == env and _compiled_serial(func.__globals__.get(node.func.id)):
                    found[node.func.id] = k
    return found


def _inlined(func: Any, position: int, seen: tuple) -> Callable:
    calls = _env_calls(func, position)
    if calls and func not in seen:
        inner = {name: _inlined(func.__globals__[name].py_func, k, (*seen, func)) for name, k in sorted(calls.items())}
        func = types.FunctionType(func.__code__, {**func.__globals__, **inner}, func.__name__, func.__defaults__,
                                  func.__closure__)  # fmt: skip
    return numba.njit(inline="always")(func)


def inline_kernel(kernel: Callable) -> Callable:
    """``kernel`` compiled inline into its caller, as is every compiled function it passes ``env`` to."""
    return _inlined(getattr(kernel, "py_func", kernel), _ENV, ())
