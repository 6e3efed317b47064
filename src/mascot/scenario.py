"""Scenario files: a whole run (agents, graph, leader, fault, controller, solver, horizon) in TOML.

``load_scenario(path)`` reads a file, checks every key before anything is built or compiled, and
returns a ``Scenario`` with the problem, the controller, the solver options, the horizon and the
fully resolved settings (every default filled in), which ``Scenario.to_toml()`` writes back and
results record. Every error is one line, ``FILE: key.path: reason``; unknown keys get a "did you
mean" hint. Dynamics are safe expressions (``mascot.problem.expressions``); a Python hook
(``f = {python = "package.module:function"}``) is refused unless ``allow_python=True``.
"""

from __future__ import annotations

import difflib
import importlib
import tomllib
import types
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ._validation import MAX_OUTPUT_TIMES
from .control import FixedGain, GaussianFuzzyBasis, Scheme1, Scheme2, nussbaum
from .control.base import Controller
from .problem import (
    Agents,
    Bias,
    DeadZone,
    ExpressionError,
    Graph,
    Leader,
    LossOfEffectiveness,
    NoFault,
    Problem,
    Saturation,
    compile_expression,
)
from .simulation import SolverOptions

__all__ = ["Scenario", "ScenarioError", "load_scenario", "loads_scenario", "builtin_scenario", "BUILTIN"]

BUILTIN = ("case1", "case2")
MAX_TEXT = 1_000_000


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message is ``FILE: key.path: reason``."""


@dataclass(frozen=True, eq=False)
class Scenario:
    """A resolved scenario: the objects to simulate and the settings they came from.

    Attributes
    ----------
    name : str
        The scenario's name.
    problem : Problem
        Agents, graph, leader and actuator.
    controller : Controller
        The scheme with its parameters.
    solver : SolverOptions
        Integrator settings.
    t0, t1 : float
        Horizon (s).
    saveat : float
        Output step (s).
    settings : dict
        Every setting, defaults filled in (plain TOML values).
    """

    name: str
    problem: Problem
    controller: Controller
    solver: SolverOptions
    t0: float
    t1: float
    saveat: float
    settings: dict

    def to_toml(self) -> str:
        """The resolved settings as TOML text (loading it gives the same scenario)."""
        import tomli_w

        return tomli_w.dumps(self.settings)


# ---------------------------------------------------------------------------- validation
class _Reader:
    """Checks raw TOML values and raises ScenarioError with the file and key path."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, path: str, reason: str):
        raise ScenarioError(f"{self.source}: {path}: {reason}")

    def table(self, raw, path: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> dict:
        if not isinstance(raw, dict):
            self.fail(path, f"expected a table, got {_kind(raw)}")
        for key in raw:
            if key not in allowed:
                close = difflib.get_close_matches(key, allowed, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else f"; allowed keys: {', '.join(allowed)}"
                self.fail(_join(path, key), f"unknown key{hint}")
        for key in required:
            if key not in raw:
                self.fail(_join(path, key), "missing required key")
        return raw

    def number(self, value, path: str, *, positive: bool = False, nonnegative: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(path, f"expected a number, got {_kind(value)}")
        try:
            value = float(value)
        except OverflowError:
            self.fail(path, f"does not fit a float64 (an integer of {len(str(abs(value)))} digits)")
        if not np.isfinite(value):
            self.fail(path, f"must be finite, got {value}")
        if positive and value <= 0:
            self.fail(path, f"must be > 0, got {value:g}")
        if nonnegative and value < 0:
            self.fail(path, f"must be >= 0, got {value:g}")
        return value

    def integer(self, value, path: str, *, minimum: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(path, f"expected an integer, got {_kind(value)}")
        if minimum is not None and value < minimum:
            self.fail(path, f"must be >= {minimum}, got {value}")
        if value > INT64_MAX:
            self.fail(path, f"must be at most {INT64_MAX:,} (int64), got an integer of {len(str(value))} digits")
        return value

    def per_agent(self, value, path: str, n: int, **checks):
        """A number, or a list of n numbers; returns a float or a list."""
        if isinstance(value, list):
            if len(value) != n:
                self.fail(path, f"expected one value per agent ({n}), got {len(value)}")
            return [self.number(v, f"{path}[{i}]", **checks) for i, v in enumerate(value)]
        return self.number(value, path, **checks)

    def nonzero(self, value, path: str, n: int):
        out = self.per_agent(value, path, n)
        for i, v in enumerate(out if isinstance(out, list) else [out]):
            if v == 0:
                self.fail(f"{path}[{i}]" if isinstance(out, list) else path, "input gains must be nonzero")
        return out

    def choice(self, value, path: str, options) -> str:
        if not isinstance(value, str):
            self.fail(path, f"expected a string, got {_kind(value)}")
        if value not in options:
            close = difflib.get_close_matches(value, list(options), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            self.fail(path, f"unknown option {value!r}{hint}; choose one of {', '.join(options)}")
        return value

    def number_list(self, value, path: str, *, length: int | None = None, **checks) -> list[float]:
        if not isinstance(value, list):
            self.fail(path, f"expected a list of numbers, got {_kind(value)}")
        if length is not None and len(value) != length:
            self.fail(path, f"expected {length} numbers, got {len(value)}")
        return [self.number(v, f"{path}[{i}]", **checks) for i, v in enumerate(value)]


def _kind(value) -> str:
    return {dict: "a table", list: "a list", str: "a string", bool: "a boolean"}.get(type(value), type(value).__name__)


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


# ------------------------------------------------------------------------------ sections
AGENT_KEYS = ("count", "x0", "v0", "a1", "a2", "f", "g", "delta1", "delta2", "parameters")
INT64_MAX = 2**63 - 1
SCHEME1_KEYS = (
    "rho1", "rho2", "gamma1", "gamma2", "eta1", "eta2", "eps1", "eps2",
    "theta", "tau", "alpha_dot", "kappa1_0", "kappa2_0", "w1_0", "w2_0",
)  # fmt: skip
SCHEME2_KEYS = ("c1", "c2", "l2", "kappa", "r1", "r2", "gamma", "sigma", "width", "zeta1_0", "zeta2_0", "theta_0")
FAULTS = {
    "none": ((), NoFault),
    "dead_zone": (("omega", "b_right", "b_left"), DeadZone),
    "saturation": (("u_max",), Saturation),
    "loss_of_effectiveness": (("k",), LossOfEffectiveness),
    "bias": (("b",), Bias),
}
POSITIVE_FAULT_PARAMS = ("omega", "b_right", "b_left", "u_max", "k")
LEADERS = {
    "sinusoid": ("offset", "amplitude", "frequency", "phase"),
    "constant": ("value",),
    "polynomial": ("coefficients",),
    "sum_of_sinusoids": ("offset", "amplitudes", "frequencies", "phases"),
}
NUSSBAUM_TYPES = ("kappa2cos", "kappa2sin", "expcos", "kappacossqrt", "fixed")


def _agents(r: _Reader, raw, allow_python: bool) -> tuple[dict, Agents]:
    raw = r.table(raw, "agents", AGENT_KEYS, required=("x0", "a1", "a2"))
    if isinstance(raw["x0"], list):
        n = len(raw["x0"])
    elif r.number(raw["x0"], "agents.x0") is not None and "count" in raw:
        n = r.integer(raw["count"], "agents.count", minimum=1)
    else:
        r.fail("agents.x0", "give one initial position per agent, or a number and agents.count")
    if "count" in raw and r.integer(raw["count"], "agents.count", minimum=1) != n:
        r.fail("agents.count", f"is {raw['count']} but agents.x0 has {n} entries")
    if n < 1:
        r.fail("agents.x0", "at least one agent is needed")
    out = {"count": n}
    out["x0"] = r.per_agent(raw["x0"], "agents.x0", n)
    out["v0"] = r.per_agent(raw.get("v0", 0.0), "agents.v0", n)
    out["a1"] = r.nonzero(raw["a1"], "agents.a1", n)
    out["a2"] = r.nonzero(raw["a2"], "agents.a2", n)
    params = r.table(raw.get("parameters", {}), "agents.parameters", tuple(raw.get("parameters", {}) or ()))
    out["parameters"] = {k: r.per_agent(v, f"agents.parameters.{k}", n) for k, v in params.items()}
    funcs = {}
    for name, variables in (("f", ("x", "v")), ("g", ("x", "v")), ("delta1", ("t",)), ("delta2", ("t",))):
        value = raw.get(name, "0")
        path = f"agents.{name}"
        if isinstance(value, dict):
            r.table(value, path, ("python",), required=("python",))
            funcs[name] = _python_hook(r, value["python"], path, allow_python)
            out[name] = {"python": value["python"]}
            continue
        if not isinstance(value, str | list) or (
            isinstance(value, list) and not all(isinstance(v, str) for v in value)
        ):
            r.fail(path, f"expected an expression string (or one per agent), got {_kind(value)}")
        try:
            funcs[name] = compile_expression(value, variables, out["parameters"], n=n)
        except ExpressionError as exc:
            if "unknown name 't'" in str(exc) and variables == ("x", "v"):
                r.fail(path, f"{exc}; f and g depend on x and v only, time-varying terms go in delta1/delta2")
            r.fail(path, str(exc))
        out[name] = value
    try:
        # A scalar x0 with agents.count means count agents that start alike.
        x0 = np.full(n, out["x0"]) if not isinstance(out["x0"], list) else out["x0"]
        agents = Agents(x0, out["v0"], out["a1"], out["a2"], **funcs)
    except (ValueError, TypeError) as exc:
        r.fail("agents", str(exc))
    return out, agents


def _python_hook(r: _Reader, target, path: str, allow_python: bool):
    if not isinstance(target, str) or ":" not in target:
        r.fail(f"{path}.python", "expected 'package.module:function'")
    if not allow_python:
        r.fail(path, f"a Python hook ({target!r}) runs code from outside the file; pass --allow-python to allow it")
    module_name, _, attr = target.partition(":")
    try:
        func = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as exc:
        r.fail(f"{path}.python", f"cannot load {target!r}: {exc}")
    if not callable(func):
        r.fail(f"{path}.python", f"{target!r} is not callable")
    if not isinstance(getattr(func, "py_func", func), types.FunctionType):
        # A NumPy ufunc, a class or a builtin: numba cannot compile it as a plant function, and
        # np.sin(x, v) would even write into v (its second argument is ``out``).
        r.fail(f"{path}.python", f"{target!r} is a {type(func).__name__}, not a Python function (def ...)")
    return func


def _graph(r: _Reader, raw, n: int) -> tuple[dict, Graph]:
    raw = r.table(raw, "graph", ("laplacian", "pinning", "edges", "leader", "builder", "seed", "extra_edges"))
    forms = [k for k in ("laplacian", "edges", "builder") if k in raw]
    if len(forms) != 1:
        r.fail("graph", "give exactly one of laplacian (with pinning), edges (with leader) or builder")
    try:
        if forms[0] == "laplacian":
            if "pinning" not in raw:
                r.fail("graph.pinning", "missing required key (the diagonal of B)")
            for extra in ("edges", "leader", "builder", "seed", "extra_edges"):
                if extra in raw:
                    r.fail(f"graph.{extra}", "not used with graph.laplacian")
            lap = raw["laplacian"]
            if not isinstance(lap, list) or len(lap) != n:
                r.fail("graph.laplacian", f"expected {n} rows (one per agent)")
            rows = [r.number_list(row, f"graph.laplacian[{i}]", length=n) for i, row in enumerate(lap)]
            pin = r.number_list(raw["pinning"], "graph.pinning", length=n, nonnegative=True)
            return {"laplacian": rows, "pinning": pin}, Graph.from_laplacian(rows, pin)
        if forms[0] == "edges":
            for extra in ("pinning", "builder", "seed", "extra_edges"):
                if extra in raw:
                    r.fail(f"graph.{extra}", "not used with graph.edges")
            if not isinstance(raw["edges"], list):
                r.fail(
                    "graph.edges",
                    f"expected a list of [source, target] or [source, target, weight], got {_kind(raw['edges'])}",
                )
            edges = []
            for k, e in enumerate(raw["edges"]):
                if not isinstance(e, list) or len(e) not in (2, 3):
                    r.fail(f"graph.edges[{k}]", "expected [source, target] or [source, target, weight]")
                j = r.integer(e[0], f"graph.edges[{k}][0]", minimum=0)
                i = r.integer(e[1], f"graph.edges[{k}][1]", minimum=0)
                w = r.number(e[2], f"graph.edges[{k}][2]", positive=True) if len(e) == 3 else 1.0
                edges.append([j, i, w])
            leader = raw.get("leader", [0])
            if not isinstance(leader, list) or not leader:
                r.fail("graph.leader", "expected a non-empty list of the followers that hear the leader")
            leader = [r.integer(v, f"graph.leader[{k}]", minimum=0) for k, v in enumerate(leader)]
            return {"edges": edges, "leader": leader}, Graph.from_edges(n, edges, leader=leader)
        for extra in ("pinning", "leader"):
            if extra in raw:
                r.fail(f"graph.{extra}", "not used with graph.builder")
        builder = r.choice(raw["builder"], "graph.builder", ("chain", "star", "random_tree", "random_digraph"))
        seed = r.integer(raw.get("seed", 0), "graph.seed", minimum=0)
        if "extra_edges" in raw and builder != "random_digraph":
            r.fail("graph.extra_edges", "only used with builder = 'random_digraph'")
        if builder == "random_digraph":
            extra = r.integer(raw.get("extra_edges", n), "graph.extra_edges", minimum=0)
            out = {"builder": builder, "seed": seed, "extra_edges": extra}
            return out, Graph.random_digraph(n, extra_edges=extra, seed=seed)
        if builder == "random_tree":
            return {"builder": builder, "seed": seed}, Graph.random_tree(n, seed=seed)
        return {"builder": builder}, getattr(Graph, builder)(n)
    except ValueError as exc:
        if isinstance(exc, ScenarioError):
            raise
        r.fail("graph", str(exc))


def _leader(r: _Reader, raw) -> tuple[dict, Leader]:
    kind = raw.get("type", "sinusoid") if isinstance(raw, dict) else None
    if kind is None:
        r.fail("leader", f"expected a table, got {_kind(raw)}")
    kind = r.choice(kind, "leader.type", tuple(LEADERS))
    raw = r.table(raw, "leader", ("type", *LEADERS[kind]))
    if kind == "sinusoid":
        out = {
            "type": kind,
            "offset": r.number(raw.get("offset", 0.0), "leader.offset"),
            "amplitude": r.number(raw.get("amplitude", 1.0), "leader.amplitude"),
            "frequency": r.number(raw.get("frequency", 1.0), "leader.frequency", positive=True),
            "phase": r.number(raw.get("phase", 0.0), "leader.phase"),
        }
        return out, Leader.sinusoid(out["offset"], out["amplitude"], out["frequency"], out["phase"])
    if kind == "constant":
        if "value" not in raw:
            r.fail("leader.value", "missing required key")
        out = {"type": kind, "value": r.number(raw["value"], "leader.value")}
        return out, Leader.constant(out["value"])
    if kind == "polynomial":
        if "coefficients" not in raw:
            r.fail("leader.coefficients", "missing required key")
        out = {"type": kind, "coefficients": r.number_list(raw["coefficients"], "leader.coefficients")}
        return out, Leader.polynomial(out["coefficients"])
    for key in ("amplitudes", "frequencies"):
        if key not in raw:
            r.fail(f"leader.{key}", "missing required key")
    amps = r.number_list(raw["amplitudes"], "leader.amplitudes")
    freqs = r.number_list(raw["frequencies"], "leader.frequencies", length=len(amps), positive=True)
    phases = r.number_list(raw.get("phases", [0.0] * len(amps)), "leader.phases", length=len(amps))
    out = {
        "type": kind,
        "offset": r.number(raw.get("offset", 0.0), "leader.offset"),
        "amplitudes": amps,
        "frequencies": freqs,
        "phases": phases,
    }
    return out, Leader.sum_of_sinusoids(amps, freqs, phases, offset=out["offset"])


def _fault(r: _Reader, raw) -> tuple[dict, object]:
    if not isinstance(raw, dict):
        r.fail("fault", f"expected a table, got {_kind(raw)}")
    kind = r.choice(raw.get("type", "none"), "fault.type", tuple(FAULTS))
    names, cls = FAULTS[kind]
    raw = r.table(raw, "fault", ("type", "onset", *names), required=names)
    out = {"type": kind, "onset": r.number(raw.get("onset", 0.0), "fault.onset", nonnegative=True)}
    values = {}
    for name in names:
        value = raw[name]
        path = f"fault.{name}"
        if isinstance(value, str):
            try:
                values[name] = compile_expression(value, ("t",))
            except ExpressionError as exc:
                r.fail(path, str(exc))
            out[name] = value
        else:
            values[name] = r.number(value, path, positive=name in POSITIVE_FAULT_PARAMS)
            out[name] = values[name]
    if kind == "none":
        if "onset" in raw:
            r.fail("fault.onset", "not used with type = 'none'")
        return {"type": kind}, NoFault()
    try:
        return out, cls(**values, onset=out["onset"])
    except (ValueError, TypeError) as exc:
        r.fail("fault", str(exc))


def _nussbaum(r: _Reader, raw, path: str) -> tuple[dict, object]:
    if isinstance(raw, str):
        raw = {"type": raw}
    raw = r.table(raw, path, ("type", "direction"))
    kind = r.choice(raw.get("type", "kappa2cos"), f"{path}.type", NUSSBAUM_TYPES)
    if kind == "fixed":
        direction = r.integer(raw.get("direction", 1), f"{path}.direction")
        if direction not in (1, -1):
            r.fail(f"{path}.direction", f"must be 1 or -1, got {direction}")
        return {"type": kind, "direction": direction}, FixedGain(direction)
    if "direction" in raw:
        r.fail(f"{path}.direction", "only used with type = 'fixed'")
    return {"type": kind}, nussbaum(kind)


SCHEME1_DEFAULTS = dict(
    rho1=50.0, rho2=10.0, gamma1=10.0, gamma2=10.0, eta1=20.0, eta2=20.0, eps1=0.1, eps2=0.1,
    theta=0.01, tau=0.01, alpha_dot="exact", kappa1_0=0.01, kappa2_0=0.01, w1_0=0.01, w2_0=0.01,
)  # fmt: skip
SCHEME2_DEFAULTS = dict(
    c1=25.0, c2=15.0, l2=10.0, kappa=30.0, r1=1.5, r2=1.5, gamma=1.8, sigma=0.5, width=1.0,
    zeta1_0=0.01, zeta2_0=0.01, theta_0=0.0,
)  # fmt: skip


def _controller(r: _Reader, raw, n: int) -> tuple[dict, Controller]:
    if not isinstance(raw, dict):
        r.fail("controller", f"expected a table, got {_kind(raw)}")
    scheme = r.choice(raw.get("scheme", "scheme1"), "controller.scheme", ("scheme1", "scheme2"))
    keys = SCHEME1_KEYS + ("fuzzy",) if scheme == "scheme1" else SCHEME2_KEYS + ("centres",)
    raw = r.table(raw, "controller", ("scheme", "name", "nussbaum", *keys))
    name = raw.get("name", scheme)
    if not isinstance(name, str):
        r.fail("controller.name", f"expected a string, got {_kind(name)}")
    nuss_out, nuss = _nussbaum(r, raw.get("nussbaum", "kappa2cos"), "controller.nussbaum")
    out = {"scheme": scheme, "name": name, "nussbaum": nuss_out}
    if scheme == "scheme1":
        for key, default in SCHEME1_DEFAULTS.items():
            value = raw.get(key, default)
            path = f"controller.{key}"
            if key == "alpha_dot":
                out[key] = r.choice(value, path, ("exact", "filtered"))
            elif key in ("theta", "tau"):
                out[key] = r.number(value, path, positive=True)
            elif key in ("w1_0", "w2_0", "kappa1_0", "kappa2_0"):
                out[key] = r.per_agent(value, path, n) if key.startswith("kappa") else _weights(r, value, path)
            else:
                out[key] = r.per_agent(value, path, n, positive=True)
        fuzzy = r.table(raw.get("fuzzy", {}), "controller.fuzzy", ("centres", "widths"))
        centres = r.number_list(fuzzy.get("centres", [2.5, 1.5, 0.5, -0.5, -1.5, -2.5]), "controller.fuzzy.centres")
        if not centres:
            r.fail("controller.fuzzy.centres", "at least one rule is needed")
        widths = fuzzy.get("widths", 1.0)
        if isinstance(widths, list):
            widths = r.number_list(widths, "controller.fuzzy.widths", length=len(centres), positive=True)
        else:
            widths = r.number(widths, "controller.fuzzy.widths", positive=True)
        out["fuzzy"] = {"centres": centres, "widths": widths}
        params = {k: out[k] for k in SCHEME1_DEFAULTS}
        try:
            return out, Scheme1(basis=GaussianFuzzyBasis(centres, widths), nussbaum=nuss, name=name, **params)
        except (ValueError, TypeError) as exc:
            r.fail("controller", str(exc))
    for key, default in SCHEME2_DEFAULTS.items():
        path = f"controller.{key}"
        if key == "width":
            out[key] = r.number(raw.get(key, default), path, positive=True)
        elif key.endswith("_0"):
            out[key] = r.per_agent(raw.get(key, default), path, n)
        else:
            out[key] = r.per_agent(raw.get(key, default), path, n, positive=True)
    out["centres"] = r.number_list(raw.get("centres", [2.5, 1.5, 0.5, -0.5, -1.5, -2.5]), "controller.centres")
    params = {k: out[k] for k in SCHEME2_DEFAULTS}
    try:
        return out, Scheme2(centres=out["centres"], nussbaum=nuss, name=name, **params)
    except (ValueError, TypeError) as exc:
        r.fail("controller", str(exc))


def _weights(r: _Reader, value, path: str):
    if isinstance(value, list):
        if value and isinstance(value[0], list):
            return [r.number_list(row, f"{path}[{i}]") for i, row in enumerate(value)]
        return r.number_list(value, path)
    return r.number(value, path)


def _solver(r: _Reader, raw) -> tuple[dict, SolverOptions]:
    raw = r.table(raw, "solver", ("method", "rtol", "atol", "max_steps", "max_abs_state", "parallel_agents"))
    out = {
        "method": r.choice(raw.get("method", "RK45"), "solver.method", ("RK45", "DOP853")),
        "rtol": r.number(raw.get("rtol", 1e-6), "solver.rtol", positive=True),
        "atol": r.number(raw.get("atol", 1e-9), "solver.atol", positive=True),
        "max_steps": r.integer(raw.get("max_steps", 5_000_000), "solver.max_steps", minimum=0),
        "max_abs_state": r.number(raw.get("max_abs_state", 1e10), "solver.max_abs_state", positive=True),
        "parallel_agents": r.integer(raw.get("parallel_agents", 128), "solver.parallel_agents", minimum=0),
    }
    return out, SolverOptions(**out)


def _simulation(r: _Reader, raw) -> dict:
    raw = r.table(raw, "simulation", ("t0", "t1", "saveat"))
    t0 = r.number(raw.get("t0", 0.0), "simulation.t0")
    t1 = r.number(raw.get("t1", 30.0), "simulation.t1")
    if t1 <= t0:
        r.fail("simulation.t1", f"must be greater than simulation.t0 = {t0:g}, got {t1:g}")
    saveat = r.number(raw.get("saveat", 0.01), "simulation.saveat", positive=True)
    if saveat > t1 - t0:
        r.fail("simulation.saveat", f"must not exceed the horizon t1 - t0 = {t1 - t0:g}")
    _check_output_times(r, "simulation.saveat", t1 - t0, saveat)
    return {"t0": t0, "t1": t1, "saveat": saveat}


def _check_output_times(r: _Reader, path: str, horizon: float, saveat: float) -> None:
    points = horizon / saveat
    if not points <= MAX_OUTPUT_TIMES:
        r.fail(path, f"{saveat:g} s over {horizon:g} s would save {points:.3g} output times; the limit is "
               f"{MAX_OUTPUT_TIMES:,}")  # fmt: skip


TOP_KEYS = ("name", "agents", "graph", "leader", "fault", "controller", "solver", "simulation")


def loads_scenario(text: str, *, source: str = "<string>", allow_python: bool = False) -> Scenario:
    """Read a scenario from TOML text; ``source`` names it in error messages."""
    r = _Reader(source)
    if len(text) > MAX_TEXT:
        r.fail("file", f"larger than {MAX_TEXT} characters")
    raw = parse_toml(text, source, ScenarioError)
    raw = r.table(raw, "", TOP_KEYS, required=("agents", "graph", "leader", "controller"))
    name = raw.get("name", Path(source).stem if source != "<string>" else "scenario")
    if not isinstance(name, str) or not name:
        r.fail("name", f"expected a non-empty string, got {_kind(name)}")
    agents_out, agents = _agents(r, raw["agents"], allow_python)
    n = agents.n
    graph_out, graph = _graph(r, raw["graph"], n)
    leader_out, leader = _leader(r, raw["leader"])
    fault_out, fault = _fault(r, raw.get("fault", {"type": "none"}))
    ctrl_out, controller = _controller(r, raw["controller"], n)
    solver_out, solver = _solver(r, raw.get("solver", {}))
    sim = _simulation(r, raw.get("simulation", {}))
    try:
        problem = Problem(agents, graph, leader, fault, name=name)
    except (ValueError, TypeError) as exc:
        r.fail("graph", str(exc))
    _check_controller_fits(r, controller, problem)
    try:
        fault.check_horizon(sim["t0"], sim["t1"])
    except ValueError as exc:
        r.fail("fault", f"{exc} (checked every 1 ms of the horizon)")
    settings = {
        "name": name,
        "agents": agents_out,
        "graph": graph_out,
        "leader": leader_out,
        "fault": fault_out,
        "controller": ctrl_out,
        "solver": solver_out,
        "simulation": sim,
    }
    return Scenario(name, problem, controller, solver, sim["t0"], sim["t1"], sim["saveat"], settings)


def parse_toml(text: str, source: str, error: type[ScenarioError] = ScenarioError) -> dict:
    """TOML text as a dict, or ``error`` with one line (bad syntax, nesting too deep)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: invalid TOML: {exc}") from None
    except RecursionError:
        raise error(f"{source}: invalid TOML: arrays or tables nested too deeply") from None


def _check_controller_fits(r: _Reader, controller, problem: Problem) -> None:
    """The controller's states and parameters have the shapes this problem needs (before any solve)."""
    from .simulation._engine import initial_state

    try:
        initial_state(problem, controller)
        controller.pack(problem)
    except (ValueError, TypeError) as exc:
        text = str(exc)
        key, _, reason = text.partition(": ")
        path = f"controller.{key}" if reason and key.isidentifier() else "controller"
        r.fail(path, reason if reason and key.isidentifier() else text)


def read_text(path: str | Path, error: type[ScenarioError] = ScenarioError) -> str:
    """The text of a file, or ``error`` with one line naming the file and the reason."""
    path = Path(path)
    try:
        return path.read_text()
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not a text file") from None


def shipped_text(name: str, choices: tuple[str, ...], what: str) -> str:
    """The text of a file shipped in ``mascot/scenarios`` (a built-in scenario or sweep)."""
    if name not in choices:
        raise ValueError(f"name: unknown built-in {what} {name!r}; choose one of {', '.join(choices)}")
    return resources.files("mascot.scenarios").joinpath(f"{name}.toml").read_text()


def load_scenario(path: str | Path, *, allow_python: bool = False) -> Scenario:
    """Read a scenario file (see the module docstring); errors name the file and the key."""
    return loads_scenario(read_text(path), source=str(path), allow_python=allow_python)


def builtin_scenario(name: str) -> Scenario:
    """The shipped scenario files ``case1`` and ``case2`` (the paper's cases)."""
    return loads_scenario(shipped_text(name, BUILTIN, "scenario"), source=f"{name}.toml")
