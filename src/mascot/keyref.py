"""The reference of every scenario-file key, written from what the reader itself reads.

``scenario_reference()`` returns Markdown: the sections and keys that ``mascot.scenario`` reads
by hand (its documented key tables), and for the components, the keys that the registries and
the field metadata (``mascot.params.param``) give: every leader type, graph builder, fault type
and scheme, with each field's kind, default and one-line doc. A component registered by a
plugin appears when its module is imported first. The docs build writes it; a test checks that
every key the reader accepts is in it.
"""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import MISSING

import numpy as np

from . import control  # noqa: F401  (defines and registers the shipped schemes)
from .params import default_of, params_of
from .registry import CONTROLLERS, FAULTS, GRAPH_BUILDERS, LEADERS, NUSSBAUM

__all__ = ["scenario_reference"]

KIND_TEXT = {
    "number": "number",
    "integer": "integer",
    "per_agent": "number or one per follower",
    "weights": "number, M+1 numbers, or one such list per follower",
    "choice": "one of",
    "numbers": "list of numbers",
    "nussbaum": "Nussbaum function",
    "fuzzy": "table",
    "bool": "true or false",
}


def _cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _value(value: object) -> str:
    if value is MISSING or value is inspect.Parameter.empty:
        return "required"
    if value is None:
        return "none"
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, bool):
        return "`true`" if value else "`false`"
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, float):
        return f"`{value:g}`"
    return f"`{value}`"


def _table(rows: list[tuple[str, str, str, str]]) -> list[str]:
    lines = ["| key | value | default | meaning |", "|---|---|---|---|"]
    lines += [f"| `{key}` | {_cell(kind)} | {_cell(default)} | {_cell(doc)} |" for key, kind, default, doc in rows]
    return lines + [""]


def _kind(meta) -> str:
    text = KIND_TEXT.get(meta.kind, meta.kind)
    if meta.kind == "choice":
        text += " " + ", ".join(f'`"{o}"`' for o in meta.options)
    if meta.positive:
        text += ", > 0"
    elif meta.nonnegative:
        text += ", >= 0"
    return text


def _field_rows(cls, path: str) -> list[tuple[str, str, str, str]]:
    rows = []
    for f, meta in params_of(cls):
        key = meta.key or f.name
        default = default_of(f)
        if meta.kind == "fuzzy":
            rows.append((f"{path}.{key}", "table", "", meta.doc + " (the membership functions of eq. (5))"))
            rows.append((f"{path}.{key}.centres", "list of numbers", "the paper's six", "centres c_l of eq. (5)"))
            rows.append((f"{path}.{key}.widths", "number or one per centre, > 0", "`1`", "widths of eq. (5)"))
            continue
        if meta.kind == "nussbaum":
            names = ", ".join(f'`"{k}"`' for k in NUSSBAUM)
            rows.append(
                (
                    f"{path}.{key}",
                    f'a type name, or a table {{ type = "...", <its fields> }}: {names}',
                    _value(getattr(default, "key", default)),
                    f"{meta.doc}: the Nussbaum function",
                )
            )
            for name, nussbaum in NUSSBAUM.items():
                formula = getattr(nussbaum, "formula", "")
                if not isinstance(formula, str):  # a formula that depends on the fields
                    formula = (nussbaum.__doc__ or "").strip().splitlines()[0]
                formula = f"N(κ) = {formula}" if formula and "=" not in formula else formula
                rows.append((f'{path}.{key}.type = "{name}"', "", "", formula.replace("``", "`")))
                for nf in dataclasses.fields(nussbaum) if dataclasses.is_dataclass(nussbaum) else ():
                    rows.append((f"{path}.{key}.{nf.name}", "number", _value(nf.default), f"with {name}"))
            continue
        rows.append((f"{path}.{key}", _kind(meta), _value(default), meta.doc))
    return rows


def _form_rows(registry, path: str, kind_key: str) -> list[tuple[str, str, str, str]]:
    """Each registered constructor (``mascot.registry.form``) by key, then its keyword arguments."""
    rows = []
    for key, spec in registry.items():
        rows.append((f'{path}.{kind_key} = "{key}"', "", "", spec.doc))
        for name, (param, default) in spec.params.items():
            rows.append((f"{path}.{name}", KIND_TEXT.get(param.kind, param.kind), _value(default), f"with {key}"))
    return rows


def scenario_reference() -> str:
    """Markdown: every key of a scenario file, section by section."""
    from .scenario import AGENT_KEYS, GRAPH_KEYS, LINK_KEYS, SIMULATION_KEYS, TOP_KEYS
    from .simulation import SolverOptions
    from .simulation.implementation import Implementation

    out = ["# Scenario file reference", ""]
    out += [
        "Every key that `mascot run FILE`, `mascot.load_scenario` and sweep and tuning bases read, written from "
        "the reader's own key tables and the components' field metadata when these docs were built, so it cannot "
        "drift from the code. Followers are numbered from 0 in files (`graph.edges`, `fault.agents`, "
        "`implementation.link`) and from 1 in messages and figures. A number must fit a float64; 'one per "
        "follower' means a list of n numbers. An unknown key is refused with the closest known one.",
        "",
        "## Sections",
        "",
        "| key | meaning |",
        "|---|---|",
    ]
    out += [f"| `{key}` | {_cell(doc)} |" for key, doc in TOP_KEYS.items()]
    out += ["", "## `[agents]`", ""]
    kinds = {
        "count": "integer, >= 1",
        "x0": "number or one per follower",
        "v0": "number or one per follower",
        "a1": "nonzero number or one per follower",
        "a2": "nonzero number or one per follower",
        "parameters": "table",
    }
    defaults = {"x0": "required", "a1": "required", "a2": "required", "v0": "`0`"}
    defaults.update({k: '`"0"`' for k in ("f", "g", "delta1", "delta2")})
    rows = [(f"agents.{k}", kinds.get(k, "expression"), defaults.get(k, ""), doc) for k, doc in AGENT_KEYS.items()]
    out += _table(rows)
    out += [
        "Expressions use numbers, `x`, `v` (in `f` and `g`), `t` (in `delta1` and `delta2`), the named "
        "parameters, `+ - * / ** %` and the functions `sin cos tan arcsin arccos arctan sinh cosh tanh exp log "
        "sqrt abs sign minimum maximum`; they are parsed, never run as Python.",
        "",
        "## `[graph]`",
        "",
        "Exactly one of `laplacian` (with `pinning`), `edges` (with `leader`) or `builder`.",
        "",
    ]
    out += _table([(f"graph.{k}", "", "", doc) for k, doc in GRAPH_KEYS.items()])
    out += ["Builders (`graph.builder`), each with its own keys:", ""]
    out += _table(_form_rows(GRAPH_BUILDERS, "graph", "builder"))
    out += ["## `[leader]`", "", "The leader's trajectory: `type` (default `\"sinusoid\"`) and that type's keys.", ""]
    out += _table(_form_rows(LEADERS, "leader", "type"))
    out += [
        "## `[fault]` and `[[fault]]`",
        "",
        "One `[fault]` table applies to every follower; `[[fault]]` tables each apply to `agents` (every "
        "follower when absent), and tables that name the same follower apply in file order (a chain). Each "
        "parameter is a number or an expression of `t`; before `onset` the actuator passes u unchanged.",
        "",
    ]
    rows = [
        ("fault.type", "one of " + ", ".join(f'`"{k}"`' for k in FAULTS if k != "chain"), '`"none"`', "the fault"),
        ("fault.onset", "number, >= 0", "`0`", "time (s) at which the fault starts"),
        ("fault.agents", "list of followers (from 0)", "every follower", "in `[[fault]]` tables only"),
    ]
    for key, cls in FAULTS.items():
        if key == "chain":
            continue
        doc = (cls.__doc__ or "").strip().splitlines()[0].replace("``", "`")
        rows.append((f'fault.type = "{key}"', "", "", doc))
        for name in cls.parameter_names():
            kind = "number or expression of t" + (", > 0" if name in cls._positive else "")
            rows.append((f"fault.{name}", kind, "required", f"with {key}"))
    out += _table(rows)
    out += [
        "## `[controller]`",
        "",
        '`scheme` picks the controller (default `"scheme1"`; one of '
        + ", ".join(f'`"{k}"`' for k in CONTROLLERS)
        + "), `name` labels it in tables and figures, and the scheme's own fields follow.",
        "",
    ]
    for key, cls in CONTROLLERS.items():
        doc = (cls.__doc__ or "").strip().splitlines()[0].replace("``", "`")
        out += [f'### `scheme = "{key}"`', "", doc, ""]
        common = [
            ("controller.scheme", "one of the schemes", '`"scheme1"`', "the controller"),
            ("controller.name", "string", _value(key), "its label in tables and figures"),
        ]
        out += _table(common + _field_rows(cls, "controller"))
    out += ["## `[solver]`", ""]
    out += _table(_field_rows(SolverOptions, "solver"))
    out += [
        "## `[implementation]`",
        "",
        "Leave it out for the paper's ideal continuous loop. With `sample_period` > 0 the controller runs at "
        "the samples on measured, possibly noisy and quantised states, over a network with delay and loss.",
        "",
    ]
    out += _table(_field_rows(Implementation, "implementation"))
    out += ["One link's own delay and loss, `[[implementation.link]]` tables:", ""]
    out += _table([(f"implementation.link.{k}", "", "", doc) for k, doc in LINK_KEYS.items()])
    out += ["## `[simulation]`", ""]
    out += _table([(f"simulation.{k}", "number", "", doc) for k, doc in SIMULATION_KEYS.items()])
    return "\n".join(out)
