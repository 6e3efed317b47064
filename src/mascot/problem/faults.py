"""Actuator models uF = A(u, t): the dead-zone fault of eq. (2), saturation, loss of
effectiveness, bias, and a fault-free actuator; each may start at an onset time.

Every actuator here is piecewise linear in u at each time: on piece p, uF = slope_p u + offset_p,
with the pieces separated by increasing break points. The exact alpha-dot solve of Scheme 1 uses
that form directly (one linear equation per piece). Parameters are numbers or expressions of t
(``compile_expression(text, ("t",))``), which makes the fault time-varying; before ``onset`` the
actuator passes u through unchanged. ``Chain(first, second)`` applies ``second`` to the output of
``first`` (a dead-zone, then saturation): still piecewise linear. Each follower may have its own
actuator (``Problem(actuator=[...])``). The simulator evaluates the pieces at every time from a
generated schedule function (``schedule_for``), compiled like the plant functions.

A new fault is one class, registered by its ``key``::

    @dataclass(frozen=True)
    class Backlash(Actuator, key="my_fault"):
        width: float
        onset: float = 0.0
        _positive = ("width",)
        _formulas = (breaks, slopes, offsets)   # formula strings over the parameter names

        def __post_init__(self):
            self._check()
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np
from numba import njit

from .._compiled import compose_pieces
from .._validation import finite_scalar
from ..registry import FAULTS
from .expressions import Expression

__all__ = [
    "Actuator",
    "NoFault",
    "DeadZone",
    "Saturation",
    "LossOfEffectiveness",
    "Bias",
    "Chain",
    "NonlinearActuator",
    "SmoothSaturation",
    "pieces_per_agent",
    "schedule_for",
]

# Times on which time-varying parameters are checked when the fault is built (s); ``simulate``
# checks again every CHECK_STEP over its own horizon.
CHECK_TIMES = np.linspace(0.0, 100.0, 100_001)
CHECK_STEP = 1e-3


class Actuator:
    """Base class: a piecewise-linear map from the commanded u to the applied uF at time t.

    Subclasses are dataclasses whose fields other than ``onset`` are their parameters (numbers
    or expressions of t); they give their pieces as formula strings over those names in
    ``_formulas`` and name the parameters that must be > 0 in ``_positive``.
    """

    key: ClassVar[str] = ""
    # False for a fault that is not piecewise linear (``NonlinearActuator``).
    piecewise_linear: ClassVar[bool] = True
    _formulas: ClassVar[tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]] = ((), ("1.0",), ("0.0",))
    _positive: ClassVar[tuple[str, ...]] = ()

    onset: float = 0.0

    def __init_subclass__(cls, key: str | None = None, **kwargs):
        super().__init_subclass__(**kwargs)
        if key is not None:
            cls.key = key
            FAULTS.add(key, cls)

    @classmethod
    def parameter_names(cls) -> tuple[str, ...]:
        """The parameters (every field but ``onset``)."""
        return tuple(f.name for f in fields(cls) if f.name != "onset")  # type: ignore[arg-type]

    @property
    def _params(self) -> tuple[str, ...]:
        return self.parameter_names()

    @property
    def n_pieces(self) -> int:
        """Number of linear pieces."""
        return len(self._formulas[1])

    def _check(self) -> None:
        finite_scalar("onset", self.onset)
        if self.onset < 0:
            raise ValueError(f"onset: must be >= 0, got {self.onset}")
        for name in self._params:
            value = getattr(self, name)
            if isinstance(value, Expression):
                if value.variables != ("t",):
                    raise ValueError(f"{name}: a time-varying parameter must be an expression of t")
            else:
                finite_scalar(name, value, positive_only=name in self._positive)
        self._check_times(CHECK_TIMES)

    def check_horizon(self, t0: float, t1: float) -> None:
        """Every time-varying parameter is valid every CHECK_STEP s on [t0, t1] (ValueError if not)."""
        if not any(isinstance(getattr(self, name), Expression) for name in self._params):
            return  # constant parameters were checked when the fault was built
        times = np.linspace(t0, t1, int(min(np.ceil((t1 - t0) / CHECK_STEP), 10_000_000)) + 1)
        self._check_times(times)

    def _check_times(self, times: np.ndarray) -> None:
        for name in self._params:
            value = getattr(self, name)
            if not isinstance(value, Expression):
                continue
            samples = np.broadcast_to(np.asarray(value(times), dtype=float), times.shape)
            bad = ~np.isfinite(samples) | ((samples <= 0) if name in self._positive else False)
            if np.any(bad):
                k = int(np.argmax(bad))
                need = "finite and > 0" if name in self._positive else "finite"
                raise ValueError(
                    f"{name}: must be {need} for all t; {value.text!r} is {samples[k]:g} at t = {times[k]:g}"
                )

    def _values(self, t: float) -> dict[str, float]:
        out = {}
        for name in self._params:
            value = getattr(self, name)
            out[name] = float(np.asarray(value(t))) if isinstance(value, Expression) else float(value)
        return out

    @property
    def time_varying(self) -> bool:
        """True when a parameter depends on t or the fault has an onset."""
        return self.onset > 0 or any(isinstance(getattr(self, n), Expression) for n in self._params)

    def pieces(self, t: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(breaks, slopes, offsets) at time t, with ``len(slopes) == len(breaks) + 1``."""
        breaks, slopes, offsets = self._formulas
        env = {"__builtins__": {}, **self._values(t)}
        # The formulas are this module's own strings over numbers, never user text.
        b = np.array([eval(f, env) for f in breaks], dtype=float)
        if t < self.onset:
            return b, np.ones(len(slopes)), np.zeros(len(offsets))
        return b, np.array([eval(f, env) for f in slopes], dtype=float), np.array([eval(f, env) for f in offsets])

    def __call__(self, u, t: float = 0.0) -> np.ndarray:
        """Apply the actuator to ``u`` (array_like) at time ``t``."""
        u = np.asarray(u, dtype=np.float64)
        breaks, slopes, offsets = self.pieces(t)
        piece = np.searchsorted(breaks, u, side="right")
        return slopes[piece] * u + offsets[piece]

    def schedule(self):
        """A function ``(t, breaks, slopes, offsets)`` that writes the pieces at t for every agent.

        It carries its generated source (``__mascot_source__``), so the simulator compiles and
        caches it with the plant; ``None`` for a constant actuator.
        """
        return schedule_for((self,))

    def _schedule_lines(self, rows: str) -> list[str]:
        """Source lines that write this actuator's pieces at t into ``breaks[i]`` etc. for i in ``rows``."""
        lines = []
        for name in self._params:
            value = getattr(self, name)
            code = f"({value.body})" if isinstance(value, Expression) else repr(float(value))
            lines.append(f"    {name} = {code}")
        breaks, slopes, offsets = self._formulas
        lines.append(f"    active = t >= {float(self.onset)!r}")
        lines.append(f"    for i in {rows}:")
        for k, f in enumerate(breaks):
            lines.append(f"        breaks[i, {k}] = {f}")
        for k, (fs, fo) in enumerate(zip(slopes, offsets, strict=True)):
            lines.append(f"        slopes[i, {k}] = ({fs}) if active else 1.0")
            lines.append(f"        offsets[i, {k}] = ({fo}) if active else 0.0")
        return lines

    def describe(self) -> dict:
        """Type and parameters (expressions as their text), for metadata and scenario files."""
        out = {"type": type(self).__name__}
        for f in fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            out[f.name] = value.text if isinstance(value, Expression) else value
        return out


@dataclass(frozen=True)
class NoFault(Actuator, key="none"):
    """uF = u."""

    def __post_init__(self) -> None:
        self._check()


@dataclass(frozen=True)
class DeadZone(Actuator, key="dead_zone"):
    """Dead-zone of eq. (2): slope ``omega`` > 0, break points ``b_left``, ``b_right`` > 0.

    uF = omega (u - b_right) for u >= b_right, 0 for -b_left < u < b_right,
    omega (u + b_left) for u <= -b_left. Each parameter may be an expression of t (a
    time-varying dead-zone); ``onset`` delays the fault.
    """

    omega: float
    b_right: float
    b_left: float
    onset: float = 0.0

    _positive = ("omega", "b_right", "b_left")
    _formulas = (
        ("-b_left", "b_right"),
        ("omega", "0.0", "omega"),
        ("omega * b_left", "0.0", "-omega * b_right"),
    )

    def __post_init__(self) -> None:
        self._check()

    def decomposition(self, u, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (3)-(4): return (omega u, phi) with uF = omega u + phi, |phi| bounded."""
        u = np.asarray(u, dtype=np.float64)
        linear = self._values(t)["omega"] * u
        return linear, self(u, t) - linear


@dataclass(frozen=True)
class Saturation(Actuator, key="saturation"):
    """uF = clip(u, -u_max, u_max), u_max > 0."""

    u_max: float
    onset: float = 0.0

    _positive = ("u_max",)
    _formulas = (("-u_max", "u_max"), ("0.0", "1.0", "0.0"), ("-u_max", "0.0", "u_max"))

    def __post_init__(self) -> None:
        self._check()


@dataclass(frozen=True)
class LossOfEffectiveness(Actuator, key="loss_of_effectiveness"):
    """uF = k u with effectiveness k > 0 (a number or an expression of t)."""

    k: float
    onset: float = 0.0

    _positive = ("k",)
    _formulas = ((), ("k",), ("0.0",))

    def __post_init__(self) -> None:
        self._check()


@dataclass(frozen=True)
class Bias(Actuator, key="bias"):
    """uF = u + b (b a number or an expression of t)."""

    b: float
    onset: float = 0.0

    _formulas = ((), ("1.0",), ("b",))

    def __post_init__(self) -> None:
        self._check()


@dataclass(frozen=True)
class Chain(Actuator, key="chain"):
    """``stages[-1](...(stages[0](u)))``: faults applied one after another (e.g. a dead-zone, then
    saturation). The composition of piecewise-linear maps is piecewise linear, so the exact
    alpha-dot solve applies; each stage keeps its own onset and parameters."""

    stages: tuple = ()

    def __post_init__(self) -> None:
        stages = tuple(self.stages)
        if len(stages) < 2:
            raise ValueError(f"stages: a chain needs at least two faults, got {len(stages)}")
        for k, stage in enumerate(stages):
            if not isinstance(stage, Actuator) or isinstance(stage, Chain):
                raise TypeError(f"stages[{k}]: expected a fault (not a chain), got {type(stage).__name__}")
            if not stage.piecewise_linear:
                raise ValueError(
                    f"stages[{k}]: a chain composes piecewise-linear faults; {type(stage).__name__} is not"
                )
        object.__setattr__(self, "stages", stages)

    @classmethod
    def parameter_names(cls) -> tuple[str, ...]:
        return ()

    @property
    def n_pieces(self) -> int:
        count = self.stages[0].n_pieces - 1
        for stage in self.stages[1:]:
            count = count + (count + 1) * (stage.n_pieces - 1)
        return count + 1

    @property
    def time_varying(self) -> bool:
        return any(stage.time_varying for stage in self.stages)

    def check_horizon(self, t0: float, t1: float) -> None:
        for stage in self.stages:
            stage.check_horizon(t0, t1)

    def pieces(self, t: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        b, s, o = self.stages[0].pieces(t)
        for stage in self.stages[1:]:
            b2, s2, o2 = stage.pieces(t)
            size = b.size + (b.size + 1) * b2.size
            out = np.empty(size), np.empty(size + 1), np.empty(size + 1)
            compose_pieces(b, s, o, b2, s2, o2, *out)
            b, s, o = out
        return b, s, o

    def _schedule_lines(self, rows: str) -> list[str]:
        lines = []
        for k, stage in enumerate(self.stages):
            # Each stage writes its pieces into one row of its own scratch arrays.
            inner = stage._schedule_lines("range(1)")
            lines.append(f"    sb{k} = np.empty((1, {stage.n_pieces - 1}))")
            lines.append(f"    ss{k} = np.empty((1, {stage.n_pieces}))")
            lines.append(f"    so{k} = np.empty((1, {stage.n_pieces}))")
            lines += [
                line.replace("breaks[", f"sb{k}[").replace("slopes[", f"ss{k}[").replace("offsets[", f"so{k}[")
                for line in inner
            ]
        lines.append("    cb, cs, co = sb0[0], ss0[0], so0[0]")
        for k in range(1, len(self.stages)):
            size = f"cb.size + (cb.size + 1) * sb{k}.shape[1]"
            lines.append(f"    nb = np.empty({size})")
            lines.append("    ns = np.empty(nb.size + 1)")
            lines.append("    no = np.empty(nb.size + 1)")
            lines.append(f"    compose_pieces(cb, cs, co, sb{k}[0], ss{k}[0], so{k}[0], nb, ns, no)")
            lines.append("    cb, cs, co = nb, ns, no")
        lines.append(f"    for i in {rows}:")
        lines.append("        breaks[i, : cb.size] = cb")
        lines.append("        slopes[i, : cs.size] = cs")
        lines.append("        offsets[i, : co.size] = co")
        return lines

    def describe(self) -> dict:
        return {"type": "Chain", "stages": [stage.describe() for stage in self.stages]}


def pieces_per_agent(actuators: Sequence[Actuator], t: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(breaks, slopes, offsets) of every follower at t, shape (n, P - 1), (n, P), (n, P).

    Followers with fewer pieces than the most are padded with breaks at +inf (never reached) and
    copies of their last piece, so the padding changes neither uF nor the exact alpha-dot root.
    """
    parts = [a.pieces(t) for a in actuators]
    width = max(a.n_pieces for a in actuators)
    n = len(actuators)
    breaks = np.full((n, width - 1), np.inf)
    slopes = np.empty((n, width))
    offsets = np.empty((n, width))
    for i, (b, s, o) in enumerate(parts):
        breaks[i, : b.size] = b
        slopes[i, : s.size] = s
        slopes[i, s.size :] = s[-1]
        offsets[i, : o.size] = o
        offsets[i, o.size :] = o[-1]
    return breaks, slopes, offsets


def schedule_for(actuators: Sequence[Actuator]):
    """The compiled-to-be schedule that writes every time-varying follower's pieces at t (None if none).

    One actuator shared by every follower writes all rows; otherwise each time-varying actuator
    writes the rows of the followers it belongs to (the others keep their pieces from t = 0).
    """
    distinct: list[Actuator] = []
    for a in actuators:
        if not any(a is d for d in distinct):
            distinct.append(a)
    if not any(a.time_varying for a in distinct):
        return None
    lines = ["def schedule(t, breaks, slopes, offsets):"]
    if len(distinct) == 1:
        lines += distinct[0]._schedule_lines("range(slopes.shape[0])")
    else:
        for a in distinct:
            if a.time_varying:
                rows = tuple(i for i, b in enumerate(actuators) if b is a)
                lines += a._schedule_lines(repr(rows))
    source = "\n".join(lines) + "\n"
    if "compose_pieces(" in source:
        source = "from mascot._compiled import compose_pieces\n" + source
    namespace = {"np": np, "compose_pieces": compose_pieces}
    exec(compile(source, "<mascot fault schedule>", "exec"), namespace)
    func = namespace["schedule"]
    func.__mascot_source__ = source  # type: ignore[attr-defined]
    return func


class NonlinearActuator(Actuator):
    """Base of faults that are not piecewise linear: uF = ``compiled(u, p)`` with p the constant
    parameters in field order. The exact alpha-dot of Scheme 1 needs piecewise-linear pieces and
    refuses these (use ``alpha_dot="filtered"``); a chain does not take them either. A subclass
    sets ``compiled`` (a module-level ``numba.njit(cache=True)`` function), ``key`` and
    ``value(u)`` (the same in NumPy)."""

    piecewise_linear: ClassVar[bool] = False
    compiled: ClassVar

    def _check(self) -> None:
        finite_scalar("onset", self.onset)
        if self.onset != 0.0:
            raise ValueError(f"onset: a {type(self).__name__} has no onset (got {self.onset})")
        for name in self._params:
            value = getattr(self, name)
            if isinstance(value, Expression):
                raise ValueError(f"{name}: a {type(self).__name__} takes constant parameters only")
            finite_scalar(name, value, positive_only=name in self._positive)

    @property
    def n_pieces(self) -> int:
        return 1

    @property
    def time_varying(self) -> bool:
        return False

    def pieces(self, t: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Not piecewise linear: uF = u as a placeholder (the simulator calls ``compiled``)."""
        return np.zeros(0), np.ones(1), np.zeros(1)

    def parameters(self) -> np.ndarray:
        """The constant parameters, in field order, as ``compiled`` reads them."""
        return np.array([float(getattr(self, name)) for name in self._params])

    def __call__(self, u, t: float = 0.0) -> np.ndarray:
        return self.value(np.asarray(u, dtype=np.float64))

    def value(self, u: np.ndarray) -> np.ndarray:
        raise NotImplementedError


@njit(cache=True)
def smooth_saturation(u, p):
    """u_max tanh(u / u_max) with p = [u_max]."""
    return p[0] * math.tanh(u / p[0])


@dataclass(frozen=True)
class SmoothSaturation(NonlinearActuator, key="smooth_saturation"):
    """uF = u_max tanh(u / u_max), u_max > 0: a saturation without corners (not piecewise linear)."""

    u_max: float
    onset: float = 0.0

    compiled = staticmethod(smooth_saturation)
    _positive = ("u_max",)

    def __post_init__(self) -> None:
        self._check()

    def value(self, u: np.ndarray) -> np.ndarray:
        return self.u_max * np.tanh(u / self.u_max)


def nonlinear_classes(actuators: Sequence[Actuator]) -> tuple[type, ...]:
    """The non-piecewise-linear actuator classes among ``actuators``, by name (for the compiled dispatch)."""
    found = {type(a) for a in actuators if not a.piecewise_linear}
    return tuple(sorted(found, key=lambda cls: cls.key))
