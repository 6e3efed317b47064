"""Compiled code specialised to one set of plant functions (f, g, delta1, delta2) and controller.

The plant functions are user code, so the right-hand side that calls them and the controller's
kernel, and the solver loop that calls the right-hand side, are compiled per pair. When every
plant function is portable (plain source, no closure, only ``numpy``/``math`` and builtins as
globals) and the kernel importable, mascot writes one module for the pair into its cache folder
(``MASCOT_CACHE_DIR``, or ``$XDG_CACHE_HOME/mascot``, or ``~/.cache/mascot``), named by a hash of
its whole text and of the sources it imports, and numba caches that module's machine code on
disk: a later process loads it instead of compiling. Otherwise the same text is compiled in
memory, once per process.
"""

from __future__ import annotations

import ast
import builtins
import hashlib
import importlib.util
import inspect
import math
import os
import re
import sys
import textwrap
import threading
import types
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np

from .. import _compiled, interface
from ..interface import PLANT_SIGNALS, Plant
from . import _byfollower, _generated, _inline, _monitor, _multirate, _sampled, _solver
from .numerics import step
from .numerics.control import initial_step
from .numerics.dense import dop853_rows
from .numerics.step import attempt, rk_stages

PLANT_NAMES = ("f", "g", "delta1", "delta2", "actuator")
# The names the right-hand-side template and ``run_batch`` read from mascot; those of the loops
# copied into the module are found in the loops' own globals (``_loop_exports``).
_TEMPLATE_EXPORTS = (
    (_compiled, ("actuator_eval", "actuator_eval_row", "leader_eval")),
    (interface, ("Env", "Plant")),
    (_monitor, ("Monitor",)),
    (_solver, ("Network", "whole")),
    (step, ("ST_H", "StepOptions")),
    (_inline, ("inline_kernel",)),
)
# The loops whose source is copied into every generated module (see ``_loop_source``): the
# functions that reach the closed loop through ``evaluate`` (one copy per kind of loop, named
# with the kind's suffix), the kinds' own functions (inlined), and the loops of one kind.
_GENERIC = (initial_step, rk_stages, attempt, dop853_rows, _solver.steps_until, _solver.advance)
# The compile flags of each generic function. The step loop holds no array past its call and
# allocates none: compiled without reference counting (as rhs, see _TEMPLATE); a counted step
# loop pays an atomic increment and decrement per array of the monitor, the block and the options
# it passes on, every step (bench/handwritten.py 1.38 times the hand-written loop with it, 1.20
# without; 1.21 at 70a75a6). The trial step, its stages and DOP853's dense rows are inlined into
# the loops that call them (numba IR): numba optimises every function again with all it calls
# linked in, so each level of calls re-optimises the right-hand side (Case 1's first compile
# from empty caches: 29.6, 34.1, 31.5 s with them called, 24.9, 25.4, 28.6 s inlined, runs of
# bench/compile.py alternated). Called from Python and allocating: initial_step and advance.
_GENERIC_FLAGS = {
    _solver.steps_until: ", _nrt=False",
    attempt: ', inline="always"',
    rk_stages: ', inline="always"',
    dop853_rows: ', inline="always"',
}
_KINDS = (
    ("", ("evaluate_network", "record_network", "finish_network"), _GENERIC),
    ("_held", ("evaluate_held", "record_coupled", "finish_coupled"), _GENERIC[1:]),
    ("_coupled", ("evaluate_coupled", "record_coupled", "finish_coupled"), _GENERIC),
)
_HOOKS = (
    _solver.evaluate_network, _sampled.evaluate_held, _solver.record_network, _solver.finish_network,
    _byfollower.evaluate_coupled, _byfollower.record_coupled, _byfollower.finish_coupled,
)  # fmt: skip
# (loop, the suffix of the kind it calls, its compile flags): the multirate macro steps allocate
# nothing and are compiled without reference counting (see ``_loop_source``); the sample loop
# releases the GIL, so that a batch of digital runs goes on threads (``simulate_batch``).
_LOOPS = (
    (_multirate.multirate_steps, "_coupled", ", _nrt=False"),
    (_multirate.advance_multirate, "_coupled", ""),
    (_sampled.measure_and_communicate, "", ""),
    (_sampled.run_sampled, "", ", nogil=True"),
    (_sampled.derive_held, "", ""),
)
_TRANSPLANTED = (*_GENERIC, *_HOOKS, *(loop for loop, _, _ in _LOOPS))


def _free_names(func: Callable) -> set[str]:
    """The global names ``func`` reads (names loaded but never bound in it)."""
    return _free_names_of(ast.parse(textwrap.dedent(inspect.getsource(func))))


def _free_names_of(tree: ast.AST) -> set[str]:
    """The names read but never bound in ``tree``."""
    bound = {a.arg for node in ast.walk(tree) if isinstance(node, ast.arguments) for a in node.args}
    bound |= {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
    loads = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}
    return loads - bound


def _loop_exports() -> list[tuple[types.ModuleType, tuple[str, ...]]]:
    """(module, names) that the copied loops import from mascot: every global they read that is
    neither a builtin, nor ``np``/``math``, nor defined in the generated module itself."""
    generated = {f.__name__ for f in _TRANSPLANTED} | set(vars(_generated))
    found: dict[str, tuple[types.ModuleType, object]] = {}
    for func in _TRANSPLANTED:
        module = sys.modules[func.__module__]
        for name in sorted(_free_names(func)):
            value = func.__globals__.get(name, getattr(builtins, name, None))
            if name in generated or value is getattr(builtins, name, None) or value is np or value is math:
                continue
            if name in found and found[name][1] is not value:
                raise RuntimeError(f"generated module: {name!r} means two things in the loops it copies")
            found.setdefault(name, (module, value))
    by_module: dict[types.ModuleType, list[str]] = {}
    for name, (module, _) in sorted(found.items()):
        by_module.setdefault(module, []).append(name)
    return [(module, tuple(names)) for module, names in by_module.items()]


_EXPORTS: tuple[tuple[types.ModuleType, tuple[str, ...]], ...] = (*_TEMPLATE_EXPORTS, *_loop_exports())


def _exported_names() -> dict[str, object]:
    """{name: object} of ``_EXPORTS``, for a module compiled in memory."""
    return {name: getattr(module, name) for module, names in _EXPORTS for name in names}


def _key_modules() -> set:
    """The modules whose source a generated module's cache key includes: those it imports from,
    and those of every compiled function those reach (numba's cache does not see their changes)."""
    modules = {module for module, _ in _EXPORTS} | {sys.modules[f.__module__] for f in _TRANSPLANTED}
    return modules | _reached_modules([getattr(module, name) for module, names in _EXPORTS for name in names])


def _reached_modules(values: list) -> set:
    """The modules of the compiled functions among ``values`` and of every compiled function
    they call, through their globals."""
    modules: set = set()
    todo = list(values)
    seen: set[int] = set()
    while todo:
        value = todo.pop()
        func = getattr(value, "py_func", None)
        if func is None or id(func) in seen:
            continue
        seen.add(id(func))
        modules.add(sys.modules[func.__module__])
        todo += [func.__globals__[name] for name in func.__code__.co_names if name in func.__globals__]
    return modules


def _header(kernel_module: str, kernel_name: str, nussbaum_imports: str) -> str:
    """The imports of a generated module, from ``_EXPORTS``."""
    lines = [
        "# Generated by mascot for one plant and controller kernel; do not edit (the name is a content hash).",
        "import math",
        "import numpy as np",
        "from numba import njit, prange",
        *(f"from {module.__name__} import {', '.join(names)}" for module, names in _EXPORTS),
        f"from {kernel_module} import {kernel_name} as _kernel",
        nussbaum_imports,
    ]
    return "\n".join(lines) + "\n"


# The right-hand-side family (``rhs``, ``rhs_subset``, ``rhs_held``) from one prologue and one
# epilogue. The plant layer's scratch rows of ``work``: f, g, delta1, delta2, x', g + delta2 ...
_PROLOGUE_STATES = """\
    act_breaks = plant.act_breaks
    act_slopes = plant.act_slopes
    act_offsets = plant.act_offsets
    plant_actuator(t, act_breaks, act_slopes, act_offsets)
    n = plant.n
    a1 = plant.a1
    a2 = plant.a2
    x = y[0:n]
    v = y[n : 2 * n]
    fx = work[0, :n]
    gx = work[1, :n]
    d1x = work[2, :n]
    d2x = work[3, :n]
    xdot = work[4, :n]
    gd = work[5, :n]
"""
# ... then u, the leader (3 rows) and, per edge, the neighbours' x and v (not read by rhs_held).
_PROLOGUE_CONTROL_ROWS = """\
    u = work[6, :n]
    lead = work[7:10, :n]
    x_nb = work[10, : plant.indices.size]
    v_nb = work[11, : plant.indices.size]
"""
_PROLOGUE_PLANT = """\
    fx[:] = plant_f(x, v)
    gx[:] = plant_g(x, v)
    d1x[:] = plant_delta1(t)
    d2x[:] = plant_delta2(t)
    xd, xd1, xd2 = leader_eval(t, plant.leader)
"""
# The input through the actuator into v', and the plant's signal rows.
_EPILOGUE = """\
        uf = UF_LINE
        dy[n + i] = a2[i] * uf + gd[i]
        if write_sig:
{comment}            sig[0, i] = x[i]
            sig[1, i] = v[i]
            sig[2, i] = xd
            sig[3, i] = x[i] - xd
            sig[4, i] = u[i]
            sig[5, i] = uf
"""
_SIGNAL_ROWS_COMMENT = (
    "            # The rows of PLANT_SIGNALS, in its order; the controller's follow (sig[N_PLANT_SIGNALS:]).\n"
)


def _work_rows(text: str) -> int:
    """How many rows of ``work`` the text reads (``work[k, ...]`` and ``work[a:b, ...]``)."""
    rows = [int(b) if b else int(a) + 1 for a, b in re.findall(r"work\[(\d+)(?::(\d+))?,", text)]
    return max(rows)


# Rows of the plant layer's scratch array; ``pack`` allocates them.
WORK_ROWS = _work_rows(_PROLOGUE_STATES + _PROLOGUE_CONTROL_ROWS)

# The closed loop: plant terms, the controller kernel, the actuator, and every signal row.
# ``LEAN``: compiled without numba's reference counting (``_nrt=False``). rhs holds no array past
# its call, so counting the references of the 30-odd arrays it receives (an atomic increment and
# decrement each, per call) buys nothing; it was a third of the time of an evaluation. Code that
# allocates an array cannot compile so, and gets the counted build (``plant_kernels``).
_TEMPLATE = f"""
@njit(cache=CACHE, _nrt=not LEAN)
def rhs(t, y, p, dy, sig, counters):
    plant, q, work = p
    # Arrays read once into locals: an attribute read inside a loop is a reference count per pass.
{_PROLOGUE_STATES}{_PROLOGUE_CONTROL_ROWS}{_PROLOGUE_PLANT}\
    for i in range(n):
        lead[0, i] = xd
        lead[1, i] = xd1
        lead[2, i] = xd2
    indices = plant.indices
    for e in range(indices.size):
        x_nb[e] = x[indices[e]]
        v_nb[e] = v[indices[e]]
    for i in range(n):
        xdot[i] = a1[i] * v[i] + fx[i] + d1x[i]
        gd[i] = gx[i] + d2x[i]
        dy[i] = xdot[i]
    counters[0] += 1.0
    write_sig = sig.shape[0] > 0
    env = Env(x, v, xdot, gd, lead, env_nussbaum, x_nb, v_nb, plant.followers)
    controller_kernel(t, y[2 * n :], plant, env, q, dy[2 * n :], u, sig[N_PLANT_SIGNALS:], counters)
    for i in range(n):
{_EPILOGUE.format(comment=_SIGNAL_ROWS_COMMENT)}

# The right-hand side of the followers ``agents`` alone (a multirate solve): their derivatives
# and signals, from their own states and, for ``needed`` (agents and whom they hear), x and v.
@njit(cache=CACHE, _nrt=not LEAN)
def rhs_subset(t, y, p, dy, sig, counters, agents, needed):
    plant, q, work = p
{_PROLOGUE_STATES}{_PROLOGUE_CONTROL_ROWS}{_PROLOGUE_PLANT}\
    indptr = plant.indptr
    indices = plant.indices
    for i in agents:
        lead[0, i] = xd
        lead[1, i] = xd1
        lead[2, i] = xd2
        for e in range(indptr[i], indptr[i + 1]):
            x_nb[e] = x[indices[e]]
            v_nb[e] = v[indices[e]]
    for i in needed:
        xdot[i] = a1[i] * v[i] + fx[i] + d1x[i]
        gd[i] = gx[i] + d2x[i]
    for i in agents:
        dy[i] = xdot[i]
    counters[0] += 1.0
    write_sig = sig.shape[0] > 0
    env = Env(x, v, xdot, gd, lead, env_nussbaum, x_nb, v_nb, agents)
    controller_kernel(t, y[2 * n :], plant, env, q, dy[2 * n :], u, sig[N_PLANT_SIGNALS:], counters)
    for i in agents:
{_EPILOGUE.format(comment="")}

@njit(cache=CACHE)
def derive(times, states, p, signals, derivatives, counters):
    for k in range(times.size):
        rhs(times[k], states[k], p, derivatives[k], signals[k], counters)


# A digital controller's loop between samples: u held (p[3] is its ``Sampler``), for the followers
# ``agents`` (every one, or one solved alone: the held input decouples them). With the plant's
# states alone (Euler discretisation) the controller's signals are those of the last sample;
# with every state, the kernel runs on the held measurements (its sampled blocks frozen).
@njit(cache=CACHE, _nrt=not LEAN)
def rhs_held(t, y, p, dy, sig, counters, agents):
    plant, q, work, S = p
{_PROLOGUE_STATES}{_PROLOGUE_PLANT}\
    for i in agents:
        xdot[i] = a1[i] * v[i] + fx[i] + d1x[i]
        gd[i] = gx[i] + d2x[i]
        dy[i] = xdot[i]
    counters[0] += 1.0
    write_sig = sig.shape[0] > 0
    if y.size > 2 * n:
        env = Env(S.xm, S.vm, S.zeros, S.zeros, S.lead, env_nussbaum, S.x_nb, S.v_nb, agents)
        tc = S.clock[0] if S.euler else t
        controller_kernel(tc, y[2 * n :], plant, env, q, dy[2 * n :], S.u_scratch, sig[N_PLANT_SIGNALS:], counters)
        if not S.euler:
            for j in range(y.size - 2 * n):
                if S.discrete[j]:
                    dy[2 * n + j] = 0.0
    elif write_sig:
        for r in range(S.sigc.shape[0]):
            for i in agents:
                sig[N_PLANT_SIGNALS + r, i] = S.sigc[r, i]
    u = S.u
    for i in agents:
{_EPILOGUE.format(comment="")}"""


def _constant_actuator(t, breaks, slopes, offsets):
    return None


_constant_actuator.__mascot_source__ = "def schedule(t, breaks, slopes, offsets):\n    return None\n"  # type: ignore[attr-defined]


def _plant_functions(agents, schedule) -> dict[str, Callable]:
    funcs = {name: getattr(agents, name) for name in PLANT_NAMES if name != "actuator"}
    funcs["actuator"] = schedule if schedule is not None else _constant_actuator
    return funcs


def _identity(func) -> object:
    """Memo key of a plant function: generated ones by their source, others by identity."""
    return getattr(func, "__mascot_source__", None) or func


_PIECEWISE = "actuator_eval_row(u[i], act_breaks, act_slopes, act_offsets, i)"


def _template(nonlinear: tuple) -> str:
    """The closed loop; with nonlinear actuators, uF of a follower with ``act_code >= 0`` is theirs."""
    if not nonlinear:
        return _TEMPLATE.replace("UF_LINE", _PIECEWISE)
    line = f"{_PIECEWISE} if act_code[i] < 0 else nonlinear_actuator(act_code[i], u[i], act_params[i])"
    lines = ["@njit(cache=CACHE)", "def nonlinear_actuator(code, u, p):"]
    for k in range(len(nonlinear) - 1):
        lines += [f"    if code == {k}:", f"        return actuator_{k}(u, p)"]
    lines.append(f"    return actuator_{len(nonlinear) - 1}(u, p)")
    hoisted = "    act_code = plant.act_code\n    act_params = plant.act_params\n    plant_actuator(t, act_breaks"
    template = _TEMPLATE.replace("    plant_actuator(t, act_breaks", hoisted)
    return "\n".join(lines) + "\n" + template.replace("UF_LINE", line)


def _nussbaum_source(classes: tuple, in_env: bool = True) -> str:
    """``nussbaum(code, c, k)``: the compiled functions of ``classes``, selected by their registry
    code, and ``env_nussbaum``, what ``env.nussbaum`` holds: that dispatch, or 0 where the kernel
    is a copy that calls it as a global (``_parallel_kernel_source``)."""
    lines = ['@njit(cache=CACHE, inline="always")', "def nussbaum(code, c, k):"]
    if not classes:
        lines.append("    return 0.0, 0.0")
    for cls in classes[:-1]:
        lines.append(f"    if code == {cls.code}:")
        lines.append(f"        return nussbaum_{cls.code}(k, c)")
    if classes:
        lines.append(f"    return nussbaum_{classes[-1].code}(k, c)")
    lines.append("")
    lines.append("" if in_env else f"{_KERNEL_PREFIX}nussbaum = nussbaum")
    lines.append(f"env_nussbaum = {'nussbaum' if in_env else '0'}")
    return "\n".join(lines) + "\n"


_KERNEL_PREFIX = "_kernel_"  # the globals of a parallel kernel copied into a generated module


def _function_def(func) -> ast.FunctionDef | None:
    """The parsed definition of a plain function (no closure, no defaults) whose source is one
    ``def``, or None."""
    if not isinstance(func, types.FunctionType) or func.__closure__ or func.__defaults__ or func.__kwdefaults__:
        return None
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    except (OSError, TypeError, SyntaxError):
        return None
    if len(tree.body) != 1 or not isinstance(tree.body[0], ast.FunctionDef):
        return None
    return tree.body[0]


def _parallel_kernel_source(kernel: Callable) -> str | None:
    """``controller_kernel``: a copy of a kernel compiled for parallel threads, when its source can
    live in a generated module, compiled there (and cached) with ``parallel=True``.

    Handed ``env`` from a serial rhs, the kernel would receive the Nussbaum dispatch as a function
    value, whose address numba embeds, and then refuses to cache rhs and the loops ("dynamic
    globals"); the copy calls the module's dispatch as a global instead (``env.nussbaum``
    rewritten), importing every other global it reads from the kernel's own module.
    """
    func = getattr(kernel, "py_func", kernel)
    node = _function_def(func)
    if node is None or func.__code__.co_argcount != 9:
        return None
    node.decorator_list = []  # the copy has its own; names read only there are not imported
    env = func.__code__.co_varnames[3]
    free = _free_names_of(node)
    if any(name not in func.__globals__ and getattr(builtins, name, None) is None for name in free):
        return None
    imported = sorted(name for name in free if name in func.__globals__)

    class Rewrite(ast.NodeTransformer):
        def visit_Attribute(self, item: ast.Attribute) -> ast.AST:
            if isinstance(item.value, ast.Name) and item.value.id == env and item.attr == "nussbaum":
                return ast.copy_location(ast.Name(_KERNEL_PREFIX + "nussbaum", ast.Load()), item)
            self.generic_visit(item)
            return item

        def visit_Name(self, item: ast.Name) -> ast.AST:
            if isinstance(item.ctx, ast.Load) and item.id in imported:
                return ast.copy_location(ast.Name(_KERNEL_PREFIX + item.id, ast.Load()), item)
            return item

    node = Rewrite().visit(node)
    node.name = "controller_kernel"
    node.decorator_list = [ast.parse("njit(cache=CACHE, parallel=True)", mode="eval").body]
    lines = [f"from {func.__module__} import {name} as {_KERNEL_PREFIX}{name}" for name in imported]
    return "\n".join([*lines, "", "", ast.unparse(ast.fix_missing_locations(node))]) + "\n"


def _batch_source(n_q: int) -> str:
    """``run_batch``: every run of a batch in a parallel compiled loop, each with its own steps.

    Every field of the plant and every entry of the controller tuple comes stacked along a
    leading run axis.
    """
    plant = "Plant(" + ", ".join(f"PL.{name}[r]" for name in Plant._fields) + ")"
    q = ", ".join(f"Q[{k}][r]" for k in range(n_q)) + ("," if n_q == 1 else "")
    return f"""
@njit(parallel=True, cache=CACHE)
def run_batch(PL, Q, W, Y, FY, ST, grid, OUT, tab, rtol, atol, max_steps, max_abs, C, t0, t1, M):
    # The fields of StepOptions apart: numba's parallel loop cannot take a tuple holding the tableau.
    for r in prange(Y.shape[0]):
        opts = StepOptions(tab, rtol, atol, max_steps, max_abs)
        p = ({plant}, ({q}), W[r])
        mon = Monitor(M.signals[r], M.track, M.envelope[r], M.peak[r], M.peak_t[r], M.singular_row, M.diag[r],
                      M.info[r], M.integrand_rows, M.integrals[r], M.previous[r])
        net = Network(p, C[r])
        rhs(t0, Y[r], p, FY[r], np.empty((0, 0)), C[r])
        ST[r, ST_H] = initial_step(net, t0, Y[r], FY[r], rtol, atol, tab.error_order, t1 - t0)
        advance(net, Y[r], FY[r], ST[r], t1, t1, grid, OUT[r], opts, mon, whole(Y.shape[1]))
"""


class PlantKernels(NamedTuple):
    """The compiled functions of one plant; the solver ones take no ``rhs`` argument."""

    rhs: Callable
    derive: Callable
    initial_step: Callable
    advance: Callable
    cached_on_disk: bool
    run_batch: Callable
    run_sampled: Callable
    derive_held: Callable
    lean: bool  # rhs compiled without reference counting (see _TEMPLATE)
    advance_multirate: Callable
    rhs_subset: Callable
    advance_follower: Callable
    initial_step_follower: Callable


_LOCK = threading.Lock()
_LOADED: dict[tuple, PlantKernels] = {}


def cache_dir() -> Path:
    """Where generated plant modules and their compiled code live."""
    if os.environ.get("MASCOT_CACHE_DIR"):
        return Path(os.environ["MASCOT_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mascot"


class _Renamed(ast.NodeTransformer):
    def __init__(self, names: dict[str, str]):
        self.names = names

    def visit_Name(self, node: ast.Name) -> ast.Name:
        node.id = self.names.get(node.id, node.id)
        return node


def _copied(func: Callable, name: str, renames: dict[str, str], flags: str = "") -> str:
    """The source of ``func`` named ``name``, with the names ``renames`` maps replaced, compiled
    with cache=CACHE (and ``flags``)."""
    node = ast.parse(textwrap.dedent(inspect.getsource(func))).body[0]
    assert isinstance(node, ast.FunctionDef)
    node.name = name
    node = _Renamed(renames).visit(node)
    node.decorator_list = [ast.parse(f"njit(cache=CACHE{flags})", mode="eval").body]
    return ast.unparse(node)


def _loop_source() -> str:
    """The loops of the generated module: per kind of loop (``_KINDS``) a copy of the functions
    that reach the closed loop through ``evaluate``, ``record`` and ``finish`` with the kind's
    own bound to those names (``advance``, ``advance_held``, ``advance_coupled``, ...); the
    kinds' functions, inlined where they are called; the multirate and sample loops."""
    parts = []
    for suffix, hooks, generic in _KINDS:
        renames = {func.__name__: func.__name__ + suffix for func in _GENERIC}
        renames.update({slot: hook for slot, hook in zip(("evaluate", "record", "finish"), hooks, strict=True) if hook})
        parts += [_copied(func, func.__name__ + suffix, renames, _GENERIC_FLAGS.get(func, "")) for func in generic]
    parts += [_copied(func, func.__name__, {}, ', inline="always"') for func in _HOOKS]
    for loop, suffix, flags in _LOOPS:
        parts.append(_copied(loop, loop.__name__, {func.__name__: func.__name__ + suffix for func in _GENERIC}, flags))
    return "\n\n\n".join(parts) + "\n"


def _portable_source(func: Callable, new_name: str) -> str | None:
    """Source of ``func`` renamed ``new_name``, if it can live in another module unchanged."""
    generated = getattr(func, "__mascot_source__", None)
    if generated is not None:
        # Written by mascot itself (an expression or a fault schedule): numpy, numbers and
        # mascot's own compiled helpers.
        body = ast.parse(generated).body
        written = next(item for item in body if isinstance(item, ast.FunctionDef))
        imports = [ast.unparse(item) for item in body if isinstance(item, ast.ImportFrom)]
        written.name = new_name
        written.decorator_list = [ast.parse("njit(cache=CACHE)", mode="eval").body]
        return "\n".join(["import numpy as np", *imports, ast.unparse(written)])
    if isinstance(func, numba.core.registry.CPUDispatcher):
        func = func.py_func
    node = _function_def(func)
    if node is None or node.name != func.__name__:
        return None
    imports = []
    for name in func.__code__.co_names:
        if name in func.__globals__:
            value = func.__globals__[name]
            if value is np:
                imports.append(f"import numpy as {name}")
            elif value is math:
                imports.append(f"import math as {name}")
            elif getattr(builtins, name, None) is not value:
                return None  # a global of the user's module: keep the function where it lives
    for inner in ast.walk(node):
        if isinstance(inner, (ast.FunctionDef, ast.Lambda, ast.ClassDef)) and inner is not node:
            return None
    node.name = new_name
    node.decorator_list = [ast.parse("njit(cache=CACHE)", mode="eval").body]
    return "\n".join(sorted(set(imports)) + [ast.unparse(node)])


# NumPy/math functions that act element by element: a plant function built only from these,
# arithmetic and numbers is evaluated follower by follower, with no array allocated per evaluation.
_ELEMENTWISE = frozenset(
    "exp log log10 log1p expm1 sqrt sin cos tan arcsin arccos arctan arctan2 sinh cosh tanh abs absolute fabs "
    "sign minimum maximum hypot power floor ceil".split()
)
_AGENT = "_agent"  # the follower index of an element-by-element plant function


class _PerAgent(ast.NodeTransformer):
    """``np.array([numbers])`` (one value per follower) to ``(numbers)[_agent]``, and
    ``np.zeros_like(a)``, ``np.ones_like(a)`` of an argument to 0.0, 1.0."""

    def __init__(self, modules: set[str], args: set[str]):
        self.modules = modules
        self.args = args
        self.lengths: set[int] = set()

    def visit_Call(self, node: ast.Call) -> ast.AST:
        f = node.func
        if (
            isinstance(f, ast.Attribute)
            and isinstance(f.value, ast.Name)
            and f.value.id in self.modules
            and f.attr in ("zeros_like", "ones_like")
            and len(node.args) == 1
            and not node.keywords
            and isinstance(node.args[0], ast.Name)
            and node.args[0].id in self.args
        ):
            return ast.Constant(0.0 if f.attr == "zeros_like" else 1.0)
        if (
            isinstance(f, ast.Attribute)
            and isinstance(f.value, ast.Name)
            and f.value.id in self.modules
            and f.attr == "array"
            and len(node.args) == 1
            and not node.keywords
            and isinstance(node.args[0], ast.List)
            and all(_is_number(e) for e in node.args[0].elts)
        ):
            numbers = [float(ast.literal_eval(e)) for e in node.args[0].elts]
            if len(numbers) == 1:  # broadcasts to every follower, as the array does
                return ast.Constant(numbers[0])
            self.lengths.add(len(numbers))
            values = ast.Tuple([ast.Constant(v) for v in numbers], ast.Load())
            return ast.Subscript(values, ast.Name(_AGENT, ast.Load()), ast.Load())
        self.generic_visit(node)
        return node


def _is_number(node: ast.AST) -> bool:
    try:
        value = ast.literal_eval(node)
    except ValueError:
        return False
    return isinstance(value, int | float) and not isinstance(value, bool)


def _elementwise(node: ast.AST, args: set[str], modules: set[str]) -> bool:
    """Whether the expression is numbers, the arguments, arithmetic and element-wise functions."""
    if isinstance(node, ast.BinOp):
        return _elementwise(node.left, args, modules) and _elementwise(node.right, args, modules)
    if isinstance(node, ast.UnaryOp):
        return isinstance(node.op, ast.USub | ast.UAdd) and _elementwise(node.operand, args, modules)
    if isinstance(node, ast.Name):
        return node.id in args
    if isinstance(node, ast.Subscript):  # written by _PerAgent
        return isinstance(node.slice, ast.Name) and node.slice.id == _AGENT and isinstance(node.value, ast.Tuple)
    if isinstance(node, ast.Call):
        f = node.func
        ok = (isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id in modules
              and f.attr in _ELEMENTWISE) or (isinstance(f, ast.Name) and f.id == "abs")  # fmt: skip
        return ok and not node.keywords and all(_elementwise(a, args, modules) for a in node.args)
    return _is_number(node)


def elementwise_source(source: str, name: str) -> tuple[str, tuple[int, ...]] | None:
    """``name(<args>, _agent)``: the plant function of ``source`` (a portable source) for one
    follower, when its body is one element-wise expression; with the lengths of its per-follower
    constants (each must be n, as the array function's broadcasting requires). None otherwise
    (the array function is called as it is)."""
    tree = ast.parse(source)
    modules = {a.asname or a.name for item in tree.body if isinstance(item, ast.Import) for a in item.names
               if a.name in ("numpy", "math")}  # fmt: skip
    funcs = [item for item in tree.body if isinstance(item, ast.FunctionDef)]
    if len(funcs) != 1:
        return None
    func = funcs[0]
    body = [st for st in func.body if not (isinstance(st, ast.Expr) and isinstance(st.value, ast.Constant))]
    args = {a.arg for a in func.args.args}
    if len(body) != 1 or not isinstance(body[0], ast.Return) or body[0].value is None or _AGENT in args:
        return None
    per_agent = _PerAgent(modules, args)
    expr = per_agent.visit(body[0].value)
    if not _elementwise(expr, args, modules) or len(per_agent.lengths) > 1:
        return None
    func.name = name
    func.args.args.append(ast.arg(_AGENT))
    func.body = [ast.Return(expr)]
    func.decorator_list = [ast.parse('njit(cache=CACHE, inline="always")', mode="eval").body]
    imports = [ast.unparse(item) for item in tree.body if isinstance(item, ast.Import | ast.ImportFrom)]
    return "\n".join([*imports, ast.unparse(ast.fix_missing_locations(func))]), tuple(sorted(per_agent.lengths))


def _evaluate_elementwise(template: str, sources: Sequence[str | None]) -> tuple[str, list[str]]:
    """The closed loop with each element-wise plant function called per follower (no allocation);
    f and g always, delta1 and delta2 when they hold per-follower constants (else one call serves
    all). ``rhs_subset`` evaluates the plant of the followers it needs alone."""
    extra = []
    calls = {"f": ("fx", "x[i], v[i]"), "g": ("gx", "x[i], v[i]"), "delta1": ("d1x", "t"), "delta2": ("d2x", "t")}
    for name, source in zip(PLANT_NAMES, sources, strict=True):
        if name not in calls or source is None:
            continue
        found = elementwise_source(source, f"plant_{name}_at")
        if found is None:
            continue
        extra.append(found[0])
        out, arguments = calls[name]
        call = f"plant_{name}(x, v)" if name in ("f", "g") else f"plant_{name}(t)"
        if name.startswith("delta") and not found[1]:
            # The same value for every follower: one call, written where rhs_subset needs it
            # (rhs fills the row with the array function's one call).
            subset = f"{out}_all = plant_{name}_at(t, 0)\n    for i in needed:\n        {out}[i] = {out}_all"
            template = _in_subset(template, f"{out}[:] = {call}", subset)
            continue
        loop = f"for i in range(n):\n        {out}[i] = plant_{name}_at({arguments}, i)"
        for length in found[1]:  # what the array function's broadcasting would refuse
            loop = (f"if n != {length}:\n        raise ValueError('agents.{name}: its constants have {length} "
                    f"values, not one per follower')\n    " + loop)  # fmt: skip
        template = template.replace(f"{out}[:] = {call}", loop)
        every, some = f"for i in range(n):\n        {out}[i]", f"for i in needed:\n        {out}[i]"
        template = _in_subset(template, every, some)
    return template, extra


def _in_subset(template: str, old: str, new: str) -> str:
    """The template with ``old`` replaced by ``new`` in the text of ``rhs_subset`` alone."""
    start = template.index("def rhs_subset(")
    end = template.index("\n@njit", start)
    return template[:start] + template[start:end].replace(old, new) + template[end:]


def _kernel_location(kernel: Callable) -> tuple[str, str] | None:
    """(module, name) from which a generated module can import a compiled function, if any."""
    module_name = getattr(kernel, "__module__", None)
    name = getattr(getattr(kernel, "py_func", kernel), "__name__", None)
    module = sys.modules.get(module_name or "")
    if module is None or module_name == "__main__" or getattr(module, name or "", None) is not kernel:
        return None
    if not getattr(module, "__file__", None) or module_name is None or name is None:
        return None
    return module_name, name


def kernel_dispatcher(location: tuple[str, str]):
    """The compiled kernel at (module, name)."""
    return getattr(sys.modules[location[0]], location[1])


def _inlined(kernel: Callable) -> Callable:
    """The kernel for rhs: inlined into it unless compiled for parallel threads (see ``_on_disk``)."""
    if getattr(kernel, "targetoptions", {}).get("parallel", False):
        return kernel
    return _inline.inline_kernel(kernel)


def _in_memory(
    funcs: dict[str, Callable], kernel: Callable, n_q: int, nussbaums: tuple, nonlinear: tuple
) -> PlantKernels:
    # Always the counted build: the plant functions are called as they are (they return arrays).
    namespace = {
        "np": np,
        "math": math,
        "njit": numba.njit,
        "prange": numba.prange,
        "CACHE": False,
        "LEAN": False,
        **_exported_names(),
        "controller_kernel": _inlined(kernel),
        "N_PLANT_SIGNALS": len(PLANT_SIGNALS),
        **{f"nussbaum_{cls.code}": cls.compiled for cls in nussbaums},
        **{f"actuator_{k}": cls.compiled for k, cls in enumerate(nonlinear)},
    }
    for name in PLANT_NAMES:
        func = funcs[name]
        if not isinstance(func, numba.core.registry.CPUDispatcher):
            func = numba.njit(getattr(func, "py_func", func))
        namespace[f"plant_{name}"] = func
    text = _nussbaum_source(nussbaums) + _template(nonlinear) + "\n\n" + _loop_source() + _batch_source(n_q)
    exec(compile(text, "<mascot plant>", "exec"), namespace)
    names = ("rhs", "derive", "initial_step", "advance")
    rhs, derive, initial_step, advance = (namespace[k] for k in names)
    sampled = (namespace["run_sampled"], namespace["derive_held"])
    batch, multirate = namespace["run_batch"], (namespace["advance_multirate"], namespace["rhs_subset"])
    return PlantKernels(rhs, derive, initial_step, advance, False, batch, *sampled, False, *multirate,
                        namespace["advance_coupled"], namespace["initial_step_coupled"])  # fmt: skip


def _write_once(path: Path, text: str) -> None:
    """Write a generated module so that concurrent processes never see half a file and never
    rewrite a whole one: numba's cache entries are stamped with the source file's modification
    time, so a second writer replacing an identical file would void what the first compiled."""
    tmp = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
    tmp.write_text(text)
    try:
        os.link(tmp, path)  # atomic, and refused when another process wrote the file first
    except FileExistsError:
        if path.read_text() != text:  # not ours (a name clash of the content hash, or a stale file)
            os.replace(tmp, path)
            return
    except OSError:
        os.replace(tmp, path)  # a file system without hard links
        return
    tmp.unlink()


def _on_disk(
    sources: list[str],
    location: tuple[str, str],
    n_q: int,
    nussbaums: tuple,
    places: list,
    nonlinear: tuple,
    lean: bool | None = None,
) -> PlantKernels:
    """The module of the pair in the cache folder; ``lean`` None: lean when f and g are evaluated
    follower by follower (an array function returns a new array, which only the counted build can)."""
    template, elementwise = _evaluate_elementwise(_template(nonlinear), sources)
    # The kernel is inlined into rhs (numba IR), so env.nussbaum is a direct call and rhs stays
    # cacheable (``_inline``); a parallel kernel cannot be inlined into the serial rhs (numba's
    # parfor lowering fails), so a copy of it calls the dispatch as a global
    # (``_parallel_kernel_source``); one that cannot be copied is handed the dispatch, which
    # embeds an address, and its module is compiled in memory every process (CACHE = False).
    # The parfor lowering also fails for a parallel kernel called from a lean rhs: it is counted.
    kernel = kernel_dispatcher(location)
    inline = not getattr(kernel, "targetoptions", {}).get("parallel", False)
    copied = None if inline else _parallel_kernel_source(kernel)
    if lean is None:
        lean = inline and "fx[:] = plant_f(" not in template and "gx[:] = plant_g(" not in template
    body = "\n\n\n".join([*sources, *elementwise]) + "\n\n" + _nussbaum_source(nussbaums, copied is None)
    body += (copied or "") + template + "\n\n"
    body += _loop_source()
    body += _batch_source(n_q)
    imports = "\n".join(
        f"from {module} import {name} as nussbaum_{cls.code}"
        for cls, (module, name) in zip(nussbaums, places, strict=True)
    )
    for k, cls in enumerate(nonlinear):
        place = _kernel_location(cls.compiled)  # importable: checked by plant_kernels
        assert place is not None
        imports += f"\nfrom {place[0]} import {place[1]} as actuator_{k}"
    header = _header(location[0], location[1], imports)
    kernel_line = "controller_kernel = inline_kernel(_kernel)\n" if inline else ""
    kernel_line += "controller_kernel = _kernel\n" if not inline and copied is None else ""
    cache = inline or copied is not None
    flags = f"CACHE = {cache}\nLEAN = {lean}\nN_PLANT_SIGNALS = {len(PLANT_SIGNALS)}\n"
    text = header + flags + kernel_line + "\n\n" + body
    digest = hashlib.sha256()
    digest.update(text.encode())
    # numba's cache does not see changes in imported code, so their sources enter the name.
    # The kernel's module and those of every compiled function it calls (inlined or linked).
    modules = _key_modules() | {sys.modules[location[0]]} | _reached_modules([kernel])
    modules |= {sys.modules[m] for m, _ in places}
    modules |= {sys.modules[cls.__module__] for cls in nonlinear}
    for module in sorted(modules, key=lambda m: m.__name__):
        digest.update(Path(str(module.__file__)).read_bytes())
    name = f"mascot_plant_{digest.hexdigest()[:20]}"
    if name in sys.modules:
        module = sys.modules[name]
    else:
        folder = cache_dir()
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{name}.py"
        if not path.exists() or path.read_text() != text:
            _write_once(path, text)
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:
            raise OSError(f"cannot import the generated module {path}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    # The module of a parallel kernel that cannot be copied is written but compiled in memory.
    return PlantKernels(
        module.rhs, module.derive, module.initial_step, module.advance, cache, module.run_batch, module.run_sampled,
        module.derive_held, lean, module.advance_multirate, module.rhs_subset, module.advance_coupled,
        module.initial_step_coupled,
    )  # fmt: skip


def plant_kernels(
    agents,
    kernel: Callable,
    schedule: Callable | None = None,
    n_q: int = 1,
    nussbaums: tuple = (),
    nonlinear: tuple = (),
    rhs_types: Callable[[], tuple] | None = None,
) -> PlantKernels:
    """The compiled functions for the plant functions, fault schedule and controller kernel.

    Memoised per process; ``schedule`` is ``schedule_for(actuators)`` (None for constant ones),
    ``n_q`` the length of the controller's packed parameters (for ``run_batch``) and
    ``nussbaums`` the Nussbaum classes the controllers hold (``env.nussbaum`` dispatches over them),
    ``nonlinear`` the actuator classes that are not piecewise linear (``plant.act_code`` indexes them).
    ``rhs_types``: gives the numba types of a call of rhs; given, a lean rhs (see ``_TEMPLATE``)
    is compiled for them when the module is made, and where it cannot compile (the kernel or a
    plant function allocates an array) the counted build is used instead.
    """
    nussbaums = tuple(sorted(set(nussbaums), key=lambda cls: cls.code))
    funcs = _plant_functions(agents, schedule)
    key = (*(_identity(funcs[name]) for name in PLANT_NAMES), kernel, n_q, nussbaums, tuple(nonlinear))
    with _LOCK:
        if key in _LOADED:
            return _LOADED[key]
        sources = [_portable_source(funcs[name], f"plant_{name}") for name in PLANT_NAMES]
        location = _kernel_location(kernel)
        places = [_kernel_location(cls.compiled) for cls in nussbaums]
        kernels = None
        portable = [s for s in sources if s is not None]
        found = [place for place in places if place is not None]
        importable = all(_kernel_location(cls.compiled) is not None for cls in nonlinear)
        if location is not None and len(portable) == len(sources) and len(found) == len(places) and importable:
            try:
                kernels = _on_disk(portable, location, n_q, nussbaums, found, tuple(nonlinear))
                if kernels.lean and rhs_types is not None:
                    try:
                        kernels.rhs.compile(rhs_types())  # type: ignore[attr-defined]  # a numba dispatcher
                    except numba.core.errors.NumbaError:
                        kernels = _on_disk(portable, location, n_q, nussbaums, found, tuple(nonlinear), lean=False)
            except OSError:
                kernels = None  # an unwritable cache folder: compile in memory instead
        if kernels is None:
            kernels = _in_memory(funcs, kernel, n_q, nussbaums, tuple(nonlinear))
        _LOADED[key] = kernels
        return kernels
