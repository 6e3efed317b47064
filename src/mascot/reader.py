"""Reading checked values from parsed TOML: one-line errors ``FILE: key.path: reason``.

``Reader`` checks raw values (tables, numbers, per-agent lists, choices); ``read_fields`` reads
a component's dataclass fields through their ``mascot.params.param`` metadata, so scenario and
sweep files, their defaults and their messages come from the component's own definition.
"""

from __future__ import annotations

import difflib
import inspect
import json
import tomllib
from dataclasses import MISSING
from importlib import resources
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from .params import default_of, params_of

__all__ = ["Reader", "ReadError", "kind_of", "join", "parse_toml", "read_text", "shipped_text", "read_fields"]

INT64_MAX = 2**63 - 1


class ReadError(ValueError):
    """A file that cannot be used; the message is ``FILE: key.path: reason``."""


def kind_of(value) -> str:
    """'a table', 'a list', 'a string', ... for messages."""
    return {dict: "a table", list: "a list", str: "a string", bool: "a boolean"}.get(type(value), type(value).__name__)


def join(path: str, key: str) -> str:
    """``path.key``; a key with a space or an unprintable character written quoted (as TOML
    would), so that an error message stays on one line."""
    if not key.isprintable() or any(c.isspace() for c in key):
        key = json.dumps(key)
    return f"{path}.{key}" if path else key


class Reader:
    """Checks raw TOML values and raises ``error`` with the file and key path."""

    error: type[ValueError] = ReadError

    def __init__(self, source: str, error: type[ValueError] | None = None):
        self.source = source
        if error is not None:
            self.error = error

    def fail(self, path: str, reason: str) -> NoReturn:
        raise self.error(f"{self.source}: {path}: {reason}")

    def table(self, raw, path: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> dict:
        if not isinstance(raw, dict):
            self.fail(path, f"expected a table, got {kind_of(raw)}")
        for key in raw:
            if key not in allowed:
                close = difflib.get_close_matches(key, allowed, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else f"; allowed keys: {', '.join(allowed)}"
                self.fail(join(path, key), f"unknown key{hint}")
        for key in required:
            if key not in raw:
                self.fail(join(path, key), "missing required key")
        return raw

    def number(self, value, path: str, *, positive: bool = False, nonnegative: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(path, f"expected a number, got {kind_of(value)}")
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
            self.fail(path, f"expected an integer, got {kind_of(value)}")
        if minimum is not None and value < minimum:
            self.fail(path, f"must be >= {minimum}, got {value}")
        if value > INT64_MAX:
            self.fail(path, f"must be at most {INT64_MAX:,} (int64), got an integer of {len(str(value))} digits")
        return value

    def boolean(self, value, path: str) -> bool:
        if not isinstance(value, bool):
            self.fail(path, f"expected true or false, got {kind_of(value)}")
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
            self.fail(path, f"expected a string, got {kind_of(value)}")
        if value not in options:
            close = difflib.get_close_matches(value, list(options), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            self.fail(path, f"unknown option {value!r}{hint}; choose one of {', '.join(options)}")
        return value

    def number_list(self, value, path: str, *, length: int | None = None, **checks) -> list[float]:
        if not isinstance(value, list):
            self.fail(path, f"expected a list of numbers, got {kind_of(value)}")
        if length is not None and len(value) != length:
            self.fail(path, f"expected {length} numbers, got {len(value)}")
        return [self.number(v, f"{path}[{i}]", **checks) for i, v in enumerate(value)]

    def weights(self, value, path: str):
        """A number, a list of numbers, or a list of rows of numbers."""
        if isinstance(value, list):
            if value and isinstance(value[0], list):
                return [self.number_list(row, f"{path}[{i}]") for i, row in enumerate(value)]
            return self.number_list(value, path)
        return self.number(value, path)

    def fuzzy(self, value, path: str) -> tuple[dict, object]:
        from .control.fuzzy import GaussianFuzzyBasis

        raw = self.table(value, path, ("centres", "widths"))
        centres = self.number_list(raw.get("centres", list(_paper_centres())), f"{path}.centres")
        if not centres:
            self.fail(f"{path}.centres", "at least one rule is needed")
        widths = raw.get("widths", 1.0)
        if isinstance(widths, list):
            widths = self.number_list(widths, f"{path}.widths", length=len(centres), positive=True)
        else:
            widths = self.number(widths, f"{path}.widths", positive=True)
        try:
            basis = GaussianFuzzyBasis(centres, widths)  # type: ignore[arg-type]  # array_like in, float array stored
            return {"centres": centres, "widths": widths}, basis
        except (ValueError, TypeError) as exc:
            self.fail(path, str(exc))

    def nussbaum(self, value, path: str) -> tuple[dict, object]:
        """A registered Nussbaum function: ``"key"`` or ``{ type = "key", <its fields> }``."""
        from dataclasses import fields, is_dataclass

        from .registry import NUSSBAUM

        if isinstance(value, str):
            value = {"type": value}
        if not isinstance(value, dict):
            self.fail(path, f"expected a table, got {kind_of(value)}")
        kind = self.choice(value.get("type", "kappa2cos"), f"{path}.type", NUSSBAUM.keys())
        cls = NUSSBAUM.get(kind)
        names = tuple(f.name for f in fields(cls)) if is_dataclass(cls) else ()
        for key in value:
            if key != "type" and key not in names:
                users = [k for k, c in NUSSBAUM.items() if is_dataclass(c) and key in {f.name for f in fields(c)}]
                only = f"only used with type = {users[0]!r}" if users else f"unknown key for type = {kind!r}"
                self.fail(f"{path}.{key}", only)
        out: dict[str, Any] = {"type": kind}
        kwargs: dict[str, Any] = {}
        for f in fields(cls) if is_dataclass(cls) else ():
            raw = value.get(f.name, f.default)
            if isinstance(f.default, int) and not isinstance(f.default, bool):
                kwargs[f.name] = self.integer(raw, f"{path}.{f.name}")
            else:
                kwargs[f.name] = self.number(raw, f"{path}.{f.name}")
            out[f.name] = kwargs[f.name]
        try:
            return out, cls(**kwargs)
        except (ValueError, TypeError) as exc:
            text = str(exc)
            key, _, reason = text.partition(": ")
            self.fail(f"{path}.{key}" if reason and key.isidentifier() else path, reason or text)


def _paper_centres():
    from .control.scheme1 import PAPER_CENTRES

    return PAPER_CENTRES


def read_fields(r: Reader, cls, raw: dict, path: str, n: int) -> tuple[dict, dict]:
    """(settings, constructor kwargs) of ``cls``'s ``param`` fields from the table ``raw``.

    Unknown keys are for the caller to check; a missing key takes the field's default.
    """
    out: dict[str, Any] = {}
    kwargs: dict[str, Any] = {}
    for f, meta in params_of(cls):
        key = meta.key or f.name
        where = join(path, key)
        value = raw.get(key, MISSING)
        if meta.kind == "fuzzy":
            settings, obj = r.fuzzy(raw.get(key, {}), where)
            out[key], kwargs[f.name] = settings, obj
            continue
        if meta.kind == "nussbaum":
            settings, obj = r.nussbaum(raw.get(key, default_of(f).key), where)
            out[key], kwargs[f.name] = settings, obj
            continue
        if value is MISSING:
            value = default_of(f)
            if value is MISSING:
                r.fail(where, "missing required key")
            value = np.asarray(value).tolist() if not isinstance(value, str) else value
        checks = {"positive": meta.positive, "nonnegative": meta.nonnegative}
        if meta.kind == "per_agent":
            out[key] = r.per_agent(value, where, n, **checks)
        elif meta.kind == "number":
            out[key] = r.number(value, where, **checks)
        elif meta.kind == "integer":
            out[key] = r.integer(value, where, minimum=1 if meta.positive else (0 if meta.nonnegative else None))
        elif meta.kind == "choice":
            out[key] = r.choice(value, where, meta.options)
        elif meta.kind == "bool":
            out[key] = r.boolean(value, where)
        elif meta.kind == "numbers":
            out[key] = r.number_list(value, where, **checks)
        elif meta.kind == "weights":
            out[key] = r.weights(value, where)
        kwargs[f.name] = out[key]
    return out, kwargs


def read_form(r: Reader, registry, raw, path: str, kind_key: str, default_kind: str | None, **given):
    """(settings, object) of a registered constructor (``mascot.registry.form``) named by
    ``raw[kind_key]``: its keyword arguments read from ``raw`` as their ``Param`` says; ``given``
    are passed as they are (the number of followers)."""
    if not isinstance(raw, dict):
        r.fail(path, f"expected a table, got {kind_of(raw)}")
    if default_kind is None and kind_key not in raw:
        r.fail(join(path, kind_key), "missing required key")
    kind = r.choice(raw.get(kind_key, default_kind), join(path, kind_key), registry.keys())
    spec = registry.get(kind)
    for key in raw:
        if key != kind_key and key not in spec.params:
            users = [k for k, other in registry.items() if key in other.params]
            if users:
                r.fail(join(path, key), f"only used with {kind_key} = {users[0]!r}")
            r.table({key: None}, path, (kind_key, *spec.params))  # unknown key, with a hint
    out: dict[str, Any] = {kind_key: kind}
    kwargs: dict[str, Any] = {}
    for name, (param, default) in spec.params.items():
        where = join(path, name)
        if name not in raw:
            if default is inspect.Parameter.empty:
                r.fail(where, "missing required key")
            if default is None:
                continue
        value = raw.get(name, default)
        checks = {"positive": param.positive, "nonnegative": param.nonnegative}
        if param.kind == "numbers":
            kwargs[name] = r.number_list(value, where, **checks)
        elif param.kind == "integer":
            kwargs[name] = r.integer(value, where, minimum=1 if param.positive else 0 if param.nonnegative else None)
        else:
            kwargs[name] = r.number(value, where, **checks)
        out[name] = kwargs[name]
    try:
        return out, spec.build(**given, **kwargs)
    except ValueError as exc:
        if isinstance(exc, r.error):
            raise
        text = str(exc)
        key, _, reason = text.partition(": ")
        r.fail(
            join(path, key) if reason and key in spec.params else path,
            reason if reason and key in spec.params else text,
        )


def allowed_keys(cls) -> tuple[str, ...]:
    """The file keys of ``cls``'s ``param`` fields."""
    return tuple(meta.key or f.name for f, meta in params_of(cls))


def parse_toml(text: str, source: str, error: type[ValueError] = ReadError) -> dict:
    """TOML text as a dict, or ``error`` with one line (bad syntax, nesting too deep)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: invalid TOML: {exc}") from None
    except RecursionError:
        raise error(f"{source}: invalid TOML: arrays or tables nested too deeply") from None


def read_text(path: str | Path, error: type[ValueError] = ReadError) -> str:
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
