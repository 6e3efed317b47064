"""Scenario files: a whole run (agents, graph, leader, fault, controller, solver, horizon) in TOML.

``load_scenario(path)`` reads a file, checks every key before anything is built or compiled, and
returns a ``Scenario`` with the problem, the controller, the solver options, the horizon and the
fully resolved settings (every default filled in), which ``Scenario.to_toml()`` writes back and
results record. Every error is one line, ``FILE: key.path: reason``; unknown keys get a "did you
mean" hint. Dynamics are safe expressions (``mascot.problem.expressions``); a Python hook
(``f = {python = "package.module:function"}``) is refused unless ``allow_python=True``.
"""

from __future__ import annotations

import importlib
import types
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import control  # noqa: F401  (defines and registers the shipped schemes)
from ._validation import MAX_OUTPUT_TIMES
from .control.base import Controller
from .problem import Agents, ExpressionError, Graph, Leader, NoFault, Problem, compile_expression
from .problem.faults import Actuator, Chain
from .reader import Reader, allowed_keys, kind_of, parse_toml, read_fields, read_form, read_text, shipped_text
from .registry import CONTROLLERS, FAULTS, GRAPH_BUILDERS, LEADERS
from .simulation import SolverOptions
from .simulation.implementation import Implementation, Link
from .simulation.simulate import DEFAULT_SAVEAT

__all__ = [
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "loads_scenario",
    "builtin_scenario",
    "BUILTIN",
    "parse_toml",
    "read_text",
    "shipped_text",
]

BUILTIN = ("case1", "case2", "case1-per-agent-faults", "case1-digital")
# The built-in scenarios that are the paper's own cases (its figure numbers and titles apply).
PAPER_CASES = ("case1", "case2")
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
    implementation : Implementation
        How the controller is built (``Implementation()``: the ideal continuous loop).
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
    implementation: Implementation = field(default_factory=Implementation)

    def to_toml(self) -> str:
        """The resolved settings as TOML text (loading it gives the same scenario)."""
        import tomli_w

        return tomli_w.dumps(self.settings)

    def _repr_html_(self) -> str:
        """A compact table for notebooks: agents, graph, leader, fault, controller, solver, horizon."""
        from .htmlreport import _settings_line, html_table

        s = self.settings
        controller = {k: v for k, v in s.get("controller", {}).items() if not isinstance(v, dict) and k != "name"}
        rows = [
            (
                "followers",
                f"{self.problem.n}, {int((self.problem.graph.adjacency != 0).sum())} graph edges, "
                f"{int((self.problem.graph.pinning != 0).sum())} hearing the leader",
            ),  # fmt: skip
            ("leader", _settings_line(s.get("leader", {}))),
            ("fault", _settings_line(s.get("fault", {"type": "none"}))),
            ("controller", _settings_line({"type": controller.pop("scheme", "?"), **controller})),
            ("solver", _settings_line(s.get("solver", {}))),
            ("horizon", f"{self.t0:g} to {self.t1:g} s, output every {self.saveat:g} s"),
        ]
        if self.implementation.sampled:
            rows.append(("implementation", f"sampled every {self.implementation.sample_period:g} s"))
        return html_table(f"Scenario {self.name}", rows)


class _Reader(Reader):
    error = ScenarioError


# ------------------------------------------------------------------------------ sections
# The keys of the hand-read sections with what each means: the reader accepts exactly these, and
# the scenario-file reference of the docs is written from them (mascot.keyref).
AGENT_KEYS = {
    "count": "number of followers, when x0 is one number that every follower starts at",
    "x0": "initial positions x_i(0): one per follower (their count is n), or one number with count",
    "v0": "initial velocities v_i(0): a number or one per follower (default 0)",
    "a1": "first-layer input gains a_i1 of eq. (1), sign included (the unknown control direction): "
    "a nonzero number or one per follower",
    "a2": "second-layer input gains a_i2 of eq. (1), sign included: a nonzero number or one per follower",
    "f": "f_i(x, v) of eq. (1): an expression of x, v and the named parameters (or one per follower); "
    "{python = 'module:function'} with --allow-python; default 0",
    "g": "g_i(x, v) of eq. (1), as f",
    "delta1": "the disturbance Delta_i1(t) of eq. (1): an expression of t (or one per follower); default 0",
    "delta2": "the disturbance Delta_i2(t) of eq. (1), as delta1",
    "parameters": "a table of named numbers (each a number or one per follower) that the expressions use",
}


def _agents(r: _Reader, raw, allow_python: bool) -> tuple[dict, Agents]:
    raw = r.table(raw, "agents", tuple(AGENT_KEYS), required=("x0", "a1", "a2"))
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
    out: dict[str, Any] = {"count": n}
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
            r.fail(path, f"expected an expression string (or one per agent), got {kind_of(value)}")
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
        agents = Agents(x0, out["v0"], out["a1"], out["a2"], **funcs)  # type: ignore[arg-type]  # array_like in, float array stored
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


GRAPH_KEYS = {
    "laplacian": "the Laplacian L = D - A of the followers, one row per follower (with pinning)",
    "pinning": "the diagonal of B: b_i > 0 when follower i receives the leader (with laplacian)",
    "edges": "[[source, target], [source, target, weight], ...]: target receives from source "
    "(followers numbered from 0; weight 1 when left out)",
    "leader": "with edges: the followers that receive the leader (default [0])",
    "builder": "a graph builder by name, with its own keys (below)",
}


def graph_keys() -> tuple[str, ...]:
    """Every key of [graph]: the three forms and the keys of every registered builder."""
    extra = [name for _, spec in GRAPH_BUILDERS.items() for name in spec.params]
    return tuple(dict.fromkeys([*GRAPH_KEYS, *extra]))


def _graph(r: _Reader, raw, n: int) -> tuple[dict, Graph]:
    raw = r.table(raw, "graph", graph_keys())
    forms = [k for k in ("laplacian", "edges", "builder") if k in raw]
    if len(forms) != 1:
        r.fail("graph", "give exactly one of laplacian (with pinning), edges (with leader) or builder")
    try:
        if forms[0] == "laplacian":
            if "pinning" not in raw:
                r.fail("graph.pinning", "missing required key (the diagonal of B)")
            for extra in graph_keys():
                if extra not in ("laplacian", "pinning") and extra in raw:
                    r.fail(f"graph.{extra}", "not used with graph.laplacian")
            lap = raw["laplacian"]
            if not isinstance(lap, list) or len(lap) != n:
                r.fail("graph.laplacian", f"expected {n} rows (one per agent)")
            rows = [r.number_list(row, f"graph.laplacian[{i}]", length=n) for i, row in enumerate(lap)]
            pin = r.number_list(raw["pinning"], "graph.pinning", length=n, nonnegative=True)
            return {"laplacian": rows, "pinning": pin}, Graph.from_laplacian(rows, pin)
        if forms[0] == "edges":
            for extra in graph_keys():
                if extra not in ("edges", "leader") and extra in raw:
                    r.fail(f"graph.{extra}", "not used with graph.edges")
            if not isinstance(raw["edges"], list):
                r.fail(
                    "graph.edges",
                    f"expected a list of [source, target] or [source, target, weight], got {kind_of(raw['edges'])}",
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
        return read_form(r, GRAPH_BUILDERS, raw, "graph", "builder", None, n=n)
    except ValueError as exc:
        if isinstance(exc, ScenarioError):
            raise
        r.fail("graph", str(exc))


def _leader(r: _Reader, raw) -> tuple[dict, Leader]:
    return read_form(r, LEADERS, raw, "leader", "type", "sinusoid")


def _fault_table(r: _Reader, raw, path: str, n: int, listed: bool) -> tuple[dict, Actuator, list[int] | None]:
    """One fault: (settings, actuator, agents it applies to or None for all)."""
    if not isinstance(raw, dict):
        r.fail(path, f"expected a table, got {kind_of(raw)}")
    kind = r.choice(raw.get("type", "none"), f"{path}.type", tuple(k for k in FAULTS if k != "chain"))
    cls = FAULTS.get(kind)
    names = cls.parameter_names()
    extra = ("agents",) if listed else ()
    raw = r.table(raw, path, ("type", "onset", *extra, *names), required=names)
    agents = None
    if "agents" in raw:
        if not isinstance(raw["agents"], list) or not raw["agents"]:
            r.fail(f"{path}.agents", "expected a non-empty list of followers (numbered from 0)")
        agents = [r.integer(a, f"{path}.agents[{k}]", minimum=0) for k, a in enumerate(raw["agents"])]
        for k, a in enumerate(agents):
            if a >= n:
                r.fail(f"{path}.agents[{k}]", f"follower {a} does not exist (there are {n}, numbered from 0)")
        if len(set(agents)) != len(agents):
            r.fail(f"{path}.agents", "lists a follower twice")
    out: dict[str, Any] = {"type": kind, "onset": r.number(raw.get("onset", 0.0), f"{path}.onset", nonnegative=True)}
    values: dict[str, Any] = {}
    for name in names:
        value = raw[name]
        where = f"{path}.{name}"
        if isinstance(value, str):
            try:
                values[name] = compile_expression(value, ("t",))
            except ExpressionError as exc:
                r.fail(where, str(exc))
            out[name] = value
        else:
            values[name] = r.number(value, where, positive=name in cls._positive)
            out[name] = values[name]
    if agents is not None:
        out["agents"] = agents
    if kind == "none":
        if "onset" in raw:
            r.fail(f"{path}.onset", "not used with type = 'none'")
        out = {"type": kind, **({"agents": agents} if agents is not None else {})}
        return out, NoFault(), agents
    try:
        return out, cls(**values, onset=out["onset"]), agents
    except (ValueError, TypeError) as exc:
        r.fail(path, str(exc))


def _fault(r: _Reader, raw, n: int) -> tuple[dict | list, Actuator | list[Actuator]]:
    """``[fault]`` (every follower) or ``[[fault]]`` tables, each for ``agents`` (all if absent);
    tables that share a follower are applied in file order (a chain)."""
    if isinstance(raw, dict):
        out, actuator, _ = _fault_table(r, raw, "fault", n, listed=False)
        return out, actuator
    if not isinstance(raw, list) or not raw:
        r.fail("fault", f"expected a table or a non-empty array of tables, got {kind_of(raw)}")
    stages: list[list] = [[] for _ in range(n)]
    settings = []
    for k, table in enumerate(raw):
        out, actuator, agents = _fault_table(r, table, f"fault[{k}]", n, listed=True)
        settings.append(out)
        if isinstance(actuator, NoFault):
            continue
        for i in agents if agents is not None else range(n):
            stages[i].append(actuator)
    # Followers with the same stages share one actuator object (one compiled schedule block).
    built: dict[tuple, Actuator] = {}
    per_agent = []
    for chain in stages:
        key = tuple(id(a) for a in chain)
        if key not in built:
            built[key] = NoFault() if not chain else chain[0] if len(chain) == 1 else Chain(tuple(chain))
        per_agent.append(built[key])
    return settings, per_agent[0] if len(built) == 1 else per_agent


def _controller(r: _Reader, raw, n: int) -> tuple[dict, Controller]:
    if not isinstance(raw, dict):
        r.fail("controller", f"expected a table, got {kind_of(raw)}")
    scheme = r.choice(raw.get("scheme", "scheme1"), "controller.scheme", CONTROLLERS.keys())
    cls = CONTROLLERS.get(scheme)
    raw = r.table(raw, "controller", ("scheme", "name", *allowed_keys(cls)))
    name = raw.get("name", scheme)
    if not isinstance(name, str):
        r.fail("controller.name", f"expected a string, got {kind_of(name)}")
    out, kwargs = read_fields(r, cls, raw, "controller", n)
    try:
        return {"scheme": scheme, "name": name, **out}, cls(name=name, **kwargs)
    except (ValueError, TypeError) as exc:
        text = str(exc)
        key, _, reason = text.partition(": ")
        path = f"controller.{key}" if reason and key.isidentifier() else "controller"
        r.fail(path, reason if reason and key.isidentifier() else text)


def _solver(r: _Reader, raw) -> tuple[dict, SolverOptions]:
    raw = r.table(raw, "solver", allowed_keys(SolverOptions))
    out, kwargs = read_fields(r, SolverOptions, raw, "solver", 0)
    return out, SolverOptions(**kwargs)


LINK_KEYS = {
    "receiver": "the follower that receives (numbered from 0)",
    "sender": 'the follower it receives from (numbered from 0), or "leader"',
    "delay": "this link's delay (s, a whole number of samples), instead of implementation.delay",
    "loss": "this link's probability of losing a message, instead of implementation.loss",
}


def _implementation(r: _Reader, raw, n: int) -> tuple[dict, Implementation]:
    raw = r.table(raw, "implementation", (*allowed_keys(Implementation), "link"))
    out, kwargs = read_fields(r, Implementation, raw, "implementation", n)
    links_raw = raw.get("link", [])
    if not isinstance(links_raw, list):
        r.fail("implementation.link", f"expected an array of tables [[implementation.link]], got {kind_of(links_raw)}")
    links, links_out = [], []
    for k, item in enumerate(links_raw):
        where = f"implementation.link[{k}]"
        item = r.table(item, where, tuple(LINK_KEYS), required=("receiver", "sender"))
        receiver = r.integer(item["receiver"], f"{where}.receiver", minimum=0)
        sender = item["sender"]
        if sender != "leader":
            sender = r.integer(sender, f"{where}.sender", minimum=0)
        delay = r.number(item["delay"], f"{where}.delay", nonnegative=True) if "delay" in item else None
        loss = r.number(item["loss"], f"{where}.loss", nonnegative=True) if "loss" in item else None
        try:
            links.append(Link(receiver, sender, delay, loss))
        except ValueError as exc:
            key, _, reason = str(exc).partition(": ")
            r.fail(f"{where}.{key.removeprefix('link.')}", reason)
        links_out.append({key: value for key, value in item.items()})
    try:
        implementation = Implementation(**kwargs, links=tuple(links))
    except (ValueError, TypeError) as exc:
        key, _, reason = str(exc).partition(": ")
        r.fail(f"implementation.{key}", reason)
    return {**out, **({"link": links_out} if links_out else {})}, implementation


SIMULATION_KEYS = {
    "t0": "start time (s), default 0",
    "t1": "end time (s), default 30 (the paper's horizon)",
    "saveat": f"output step of the saved trajectories (s), default {DEFAULT_SAVEAT:g}; extrema and integrals "
    "are taken over every accepted solver step whatever it is",
}


def _simulation(r: _Reader, raw) -> dict:
    raw = r.table(raw, "simulation", tuple(SIMULATION_KEYS))
    t0 = r.number(raw.get("t0", 0.0), "simulation.t0")
    t1 = r.number(raw.get("t1", 30.0), "simulation.t1")
    if t1 <= t0:
        r.fail("simulation.t1", f"must be greater than simulation.t0 = {t0:g}, got {t1:g}")
    saveat = r.number(raw.get("saveat", DEFAULT_SAVEAT), "simulation.saveat", positive=True)
    if saveat > t1 - t0:
        r.fail("simulation.saveat", f"must not exceed the horizon t1 - t0 = {t1 - t0:g}")
    check_output_times(r, "simulation.saveat", t1 - t0, saveat)
    return {"t0": t0, "t1": t1, "saveat": saveat}


def check_output_times(r: Reader, path: str, horizon: float, saveat: float) -> None:
    points = horizon / saveat
    if not points <= MAX_OUTPUT_TIMES:
        r.fail(path, f"{saveat:g} s over {horizon:g} s would save {points:.3g} output times; the limit is "
               f"{MAX_OUTPUT_TIMES:,}")  # fmt: skip


TOP_KEYS = {
    "name": "the scenario's name (default: the file's name)",
    "agents": "the followers of eq. (1): initial states, input gains, dynamics (required)",
    "graph": "who receives from whom: the graph of the followers and who hears the leader (required)",
    "leader": "the leader's trajectory x_d(t) (required)",
    "fault": "the actuator between u_i and uF_i: one [fault] table for every follower, or [[fault]] tables "
    "with agents = [...] (default: none)",
    "controller": "the scheme and its parameters (required)",
    "solver": "the integrator's settings",
    "implementation": "a digital, networked build of the controller (default: the ideal continuous loop)",
    "simulation": "the horizon and the output step",
}


def loads_scenario(text: str, *, source: str = "<string>", allow_python: bool = False) -> Scenario:
    """Read a scenario from TOML ``text``; ``source`` names it in error messages and
    ``allow_python`` allows Python hooks (``f = {python = "module:function"}``)."""
    r = _Reader(source)
    if len(text) > MAX_TEXT:
        r.fail("file", f"larger than {MAX_TEXT} characters")
    raw = parse_toml(text, source, ScenarioError)
    raw = r.table(raw, "", tuple(TOP_KEYS), required=("agents", "graph", "leader", "controller"))
    name = raw.get("name", Path(source).stem if source != "<string>" else "scenario")
    if not isinstance(name, str) or not name:
        r.fail("name", f"expected a non-empty string, got {kind_of(name)}")
    agents_out, agents = _agents(r, raw["agents"], allow_python)
    n = agents.n
    graph_out, graph = _graph(r, raw["graph"], n)
    leader_out, leader = _leader(r, raw["leader"])
    fault_out, fault = _fault(r, raw.get("fault", {"type": "none"}), n)
    ctrl_out, controller = _controller(r, raw["controller"], n)
    solver_out, solver = _solver(r, raw.get("solver", {}))
    impl_out, implementation = _implementation(r, raw.get("implementation", {}), n)
    sim = _simulation(r, raw.get("simulation", {}))
    try:
        problem = Problem(agents, graph, leader, fault, name=name)
    except (ValueError, TypeError) as exc:
        r.fail("graph", str(exc))
    _check_controller_fits(r, controller, problem)
    try:
        problem.check_horizon(sim["t0"], sim["t1"])
    except ValueError as exc:
        r.fail("fault", f"{exc} (checked every 1 ms of the horizon)")
    try:
        implementation.check(problem, sim["t0"], sim["t1"])
        controller.for_sample_period(implementation.sample_period)
    except ValueError as exc:
        key, _, reason = str(exc).partition(": ")
        r.fail(key.replace("implementation.links[", "implementation.link["), reason)
    settings: dict[str, Any] = {
        "name": name,
        "agents": agents_out,
        "graph": graph_out,
        "leader": leader_out,
        "fault": fault_out,
        "controller": ctrl_out,
        "solver": solver_out,
        **({"implementation": impl_out} if "implementation" in raw else {}),
        "simulation": sim,
    }
    return Scenario(name, problem, controller, solver, sim["t0"], sim["t1"], sim["saveat"], settings, implementation)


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


def load_scenario(path: str | Path, *, allow_python: bool = False) -> Scenario:
    """Read the scenario file at ``path`` (see the module docstring); errors name the file and the
    key; ``allow_python`` allows Python hooks."""
    return loads_scenario(read_text(path, ScenarioError), source=str(path), allow_python=allow_python)


def builtin_scenario(name: str) -> Scenario:
    """A shipped scenario: ``case1``, ``case2`` (the paper's cases) or ``case1-per-agent-faults``."""
    return loads_scenario(shipped_text(name, BUILTIN, "scenario"), source=f"{name}.toml")


def template_text() -> str:
    """``mascot init``'s example: the shipped template with the fault types and the controller
    section written from the registries and Scheme 1's own field metadata (defaults and docs)."""
    import tomli_w

    from .params import default_of, params_of
    from .registry import NUSSBAUM

    text = shipped_text("template", ("template",), "template")
    kinds = [k for k in FAULTS if k != "chain"]
    lines = ["# type = one of:"]
    for key in kinds:
        cls = FAULTS.get(key)
        names = ", ".join(cls.parameter_names())
        doc = (cls.__doc__ or "").strip().splitlines()[0].replace("``", "")
        lines.append(f"#   {key!r}{f' ({names})' if names else ''}: {doc}")
    lines += [
        "# Each parameter is a number or an expression of t (a time-varying fault, e.g.",
        '# omega = "1.5 + 0.2*sin(t)"); before `onset` (s) the actuator passes u unchanged.',
    ]
    others = [k for k in CONTROLLERS if k != "scheme1"]
    section = ["[controller]", _commented('scheme = "scheme1"', f"or {', '.join(others)}: each reads its own keys")]
    for key in others:
        cls = CONTROLLERS.get(key)
        section.append(f"# {key}: {', '.join(allowed_keys(cls))}")
    tables = []
    for f, meta in params_of(CONTROLLERS.get("scheme1")):
        key = meta.key or f.name
        value = default_of(f)
        if meta.kind == "fuzzy":
            tables += [f"[controller.{key}]", f"# {meta.doc}"]
            centres = ", ".join(repr(float(c)) for c in value.centres)
            tables += [f"centres = [{centres}]", f"widths = {float(value.widths[0])!r}"]
            continue
        if meta.kind == "nussbaum":
            names = ", ".join(repr(k) for k in NUSSBAUM if k != "fixed")
            section.append(
                _commented(f'{key} = "{value.key}"', f'{meta.doc}: {names}, or {{ type = "fixed", direction = 1 }}')
            )
            continue
        value = np.asarray(value).tolist() if not isinstance(value, str) else value
        note = meta.doc + ("; a number or one per agent" if meta.kind == "per_agent" else "")
        note += "; > 0" if meta.positive else ""
        note += f"; {', '.join(meta.options)}" if meta.options else ""
        section.append(_commented(tomli_w.dumps({key: value}).strip(), note))
    solver = ["[solver]"]
    for f, meta in params_of(SolverOptions):
        value = default_of(f)
        solver.append(_commented(tomli_w.dumps({f.name: value}).strip(), meta.doc))
    text = text.replace("{fault_doc}", "\n".join(lines)).replace("{controller}", "\n".join(section + [""] + tables))
    text = text.replace("{solver}", "\n".join(solver))
    impl = [
        "# A digital, networked controller (leave out for the ideal continuous loop, as in the paper).",
        "# Settings per agent take a number or one per agent; alpha_dot must not be 'exact' with T > 0.",
        "# [implementation]",
    ]
    for f, meta in params_of(Implementation):
        value = default_of(f)
        value = np.asarray(value).tolist() if not isinstance(value, str) else value
        impl.append("# " + _commented(tomli_w.dumps({f.name: value}).strip(), meta.doc))
    impl += [
        '# One link\'s own delay and loss (followers from 0; sender may be "leader"):',
        "# [[implementation.link]]",
        "# receiver = 1",
        "# sender = 0",
        "# delay = 0.002",
        "# loss = 0.1",
    ]
    text = text.replace("{implementation}", "\n".join(impl))
    for slot, registry in (("{builder_doc}", GRAPH_BUILDERS), ("{leader_doc}", LEADERS)):
        rows = []
        for key, spec in registry.items():
            names = ", ".join(spec.params)
            rows.append(f"#   {key!r}{f' ({names})' if names else ''}: {spec.doc}")
        text = text.replace(slot, "\n".join(rows))
    return text


def _commented(line: str, comment: str) -> str:
    return f"{line:<25} # {comment}"
