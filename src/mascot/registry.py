"""One registry per family of components, filled when a class is defined.

A subclass names its key where it is defined (``class MyScheme(Controller, key="my-scheme")``)
and from then on the scenario reader, sweep keys, ``mascot compare --schemes``, labels, units,
metrics and ``mascot init``'s template find it. Nothing else is edited.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["Registry", "Form", "form", "CONTROLLERS", "FAULTS", "NUSSBAUM", "LEADERS", "GRAPH_BUILDERS"]


class Registry:
    """Members of one family by key, in the order they were defined."""

    def __init__(self, family: str):
        self.family = family
        self._members: dict[str, Any] = {}

    def add(self, key: str, member: Any) -> int:
        """Register ``member`` under ``key``; returns its code (its position, stable per process)."""
        if not isinstance(key, str) or not key or key != key.strip():
            raise ValueError(f"key: a {self.family} key must be a non-empty string, got {key!r}")
        old = self._members.get(key)
        if old is not None and _qualname(old) != _qualname(member):
            raise ValueError(f"key: {self.family} {key!r} is already registered by {_qualname(old)}")
        self._members[key] = member  # a module reloaded re-registers its own class
        return list(self._members).index(key)

    def get(self, key: str) -> Any:
        """The member registered as ``key`` (ValueError with a hint if none)."""
        if key not in self._members:
            raise ValueError(self.unknown(key))
        return self._members[key]

    def unknown(self, key: object) -> str:
        """The message for an unknown key: what was given, the closest key and every choice."""
        close = difflib.get_close_matches(str(key), list(self._members), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        return f"unknown {self.family} {key!r}{hint}; choose one of {', '.join(self._members)}"

    def code(self, key: str) -> int:
        """The integer code of ``key`` (for compiled dispatch)."""
        return list(self._members).index(key)

    def keys(self) -> tuple[str, ...]:
        return tuple(self._members)

    def items(self) -> Iterator[tuple[str, Any]]:
        return iter(list(self._members.items()))

    def __contains__(self, key: object) -> bool:
        return key in self._members

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._members))

    def __len__(self) -> int:
        return len(self._members)


class Form:
    """A constructor registered by key: its keyword arguments (from its signature) and how a file
    gives each (``mascot.params.Param``; a number unless said otherwise)."""

    def __init__(self, func: Callable, params: dict, doc: str = ""):
        self.func = func
        self.params = params
        self.doc = doc

    def build(self, **kwargs):
        """Call the constructor on the class it is defined in (a module-level class)."""
        owner = self.func.__globals__[self.func.__qualname__.split(".")[0]]
        return self.func(owner, **kwargs)


def form(registry: Registry, key: str, **params) -> Callable:
    """Register a classmethod constructor (``@classmethod`` above this decorator) under ``key``."""

    def register(func):
        import inspect

        from .params import Param

        specs = {}
        for name, parameter in list(inspect.signature(func).parameters.items())[1:]:
            if name in ("n",):
                continue  # given by the reader (the number of followers)
            spec = params.get(name, Param("number"))
            default = parameter.default
            if not isinstance(spec, Param):
                spec, default = spec  # a file's default (a seed of 0 rather than none, for repeatable runs)
            specs[name] = (spec, default)
        doc = (func.__doc__ or "").strip().splitlines()[0] if func.__doc__ else ""
        registry.add(key, Form(func, specs, doc.replace("``", "")))
        return func

    return register


def _qualname(member: Any) -> str:
    return f"{getattr(member, '__module__', '?')}.{getattr(member, '__qualname__', repr(member))}"


CONTROLLERS = Registry("scheme")
FAULTS = Registry("fault type")
NUSSBAUM = Registry("Nussbaum function")
LEADERS = Registry("leader type")
GRAPH_BUILDERS = Registry("graph builder")


def plugin_modules(problem, controller) -> tuple[str, ...]:
    """Modules outside mascot that define the components of a run (a worker process imports them
    so that its registries know the same keys)."""
    from dataclasses import fields, is_dataclass

    classes = {type(controller)}
    if is_dataclass(controller):
        classes |= {type(getattr(controller, f.name)) for f in fields(controller)}
    for actuator in problem.actuators:
        classes.add(type(actuator))
        classes |= {type(stage) for stage in getattr(actuator, "stages", ())}
    modules = {cls.__module__ for cls in classes}
    return tuple(sorted(m for m in modules if m != "builtins" and m.split(".")[0] not in ("mascot", "numpy")))
