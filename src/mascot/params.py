"""Field metadata that lets scenario and sweep files read a component's own dataclass.

``param(default, doc, ...)`` is ``dataclasses.field`` plus what a file reader needs: the kind
of value, whether it may be given per agent, its bounds, a one-line doc and the key in files
when it differs from the field's name. The default lives here, in the class, and nowhere else.
"""

from __future__ import annotations

import dataclasses
from dataclasses import MISSING
from typing import Any, NamedTuple

__all__ = ["Param", "param", "params_of"]

KINDS = ("number", "per_agent", "weights", "choice", "numbers", "nussbaum", "fuzzy", "integer", "bool")


class Param(NamedTuple):
    """How a field is read from a file."""

    kind: str
    doc: str = ""
    positive: bool = False
    nonnegative: bool = False
    options: tuple[str, ...] = ()
    key: str | None = None


def param(
    default: Any = MISSING,
    doc: str = "",
    *,
    kind: str = "number",
    positive: bool = False,
    nonnegative: bool = False,
    options: tuple[str, ...] = (),
    key: str | None = None,
    default_factory: Any = MISSING,
) -> Any:
    """A dataclass field that scenario files read: ``kind`` is one of ``KINDS``."""
    if kind not in KINDS:
        raise ValueError(f"kind: unknown {kind!r}; choose one of {', '.join(KINDS)}")
    meta = {"mascot": Param(kind, doc, positive, nonnegative, tuple(options), key)}
    if default_factory is not MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def params_of(cls) -> list[tuple[dataclasses.Field, Param]]:
    """The fields of ``cls`` that files may set, in definition order."""
    return [(f, f.metadata["mascot"]) for f in dataclasses.fields(cls) if "mascot" in f.metadata]


def default_of(f: dataclasses.Field) -> Any:
    """The default value of a field (calling its factory)."""
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:
        return f.default_factory()
    return MISSING
