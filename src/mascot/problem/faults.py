"""Actuator models uF = A(u, t): the dead-zone fault of eq. (2), saturation, loss of
effectiveness, bias, and a fault-free actuator; each may start at an onset time.

Every actuator here is piecewise linear in u at each time: on piece p, uF = slope_p u + offset_p,
with the pieces separated by increasing break points. The exact alpha-dot solve of Scheme 1 uses
that form directly (one linear equation per piece). Parameters are numbers or expressions of t
(``compile_expression(text, ("t",))``), which makes the fault time-varying; before ``onset`` the
actuator passes u through unchanged. The simulator evaluates the pieces at every time from a
generated schedule function (``schedule()``), compiled like the plant functions.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .._validation import finite_scalar
from .expressions import Expression

__all__ = ["Actuator", "NoFault", "DeadZone", "Saturation", "LossOfEffectiveness", "Bias"]

# Times on which time-varying parameters are checked when the fault is built (s); ``simulate``
# checks again every CHECK_STEP over its own horizon.
CHECK_TIMES = np.linspace(0.0, 100.0, 100_001)
CHECK_STEP = 1e-3


class Actuator:
    """Base class: a piecewise-linear map from the commanded u to the applied uF at time t.

    Subclasses are dataclasses whose parameter fields are named in ``_params`` and give their
    pieces as formula strings over those names in ``_formulas``.
    """

    _params: tuple[str, ...] = ()
    _formulas: tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]] = ((), ("1.0",), ("0.0",))
    _positive: tuple[str, ...] = ()

    onset: float = 0.0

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
        if not self.time_varying:
            return None
        lines = ["def schedule(t, breaks, slopes, offsets):"]
        for name in self._params:
            value = getattr(self, name)
            code = f"({value.body})" if isinstance(value, Expression) else repr(float(value))
            lines.append(f"    {name} = {code}")
        breaks, slopes, offsets = self._formulas
        lines.append(f"    active = t >= {float(self.onset)!r}")
        lines.append("    for i in range(slopes.shape[0]):")
        for k, f in enumerate(breaks):
            lines.append(f"        breaks[i, {k}] = {f}")
        for k, (fs, fo) in enumerate(zip(slopes, offsets, strict=True)):
            lines.append(f"        slopes[i, {k}] = ({fs}) if active else 1.0")
            lines.append(f"        offsets[i, {k}] = ({fo}) if active else 0.0")
        source = "\n".join(lines) + "\n"
        namespace = {"np": np}
        exec(compile(source, "<mascot fault schedule>", "exec"), namespace)
        func = namespace["schedule"]
        func.__mascot_source__ = source
        return func

    def describe(self) -> dict:
        """Type and parameters (expressions as their text), for metadata and scenario files."""
        out = {"type": type(self).__name__}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = value.text if isinstance(value, Expression) else value
        return out


@dataclass(frozen=True)
class NoFault(Actuator):
    """uF = u."""

    def __post_init__(self) -> None:
        self._check()


@dataclass(frozen=True)
class DeadZone(Actuator):
    """Dead-zone of eq. (2): slope ``omega`` > 0, break points ``b_left``, ``b_right`` > 0.

    uF = omega (u - b_right) for u >= b_right, 0 for -b_left < u < b_right,
    omega (u + b_left) for u <= -b_left. Each parameter may be an expression of t (a
    time-varying dead-zone); ``onset`` delays the fault.
    """

    omega: float
    b_right: float
    b_left: float
    onset: float = 0.0

    _params = ("omega", "b_right", "b_left")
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
class Saturation(Actuator):
    """uF = clip(u, -u_max, u_max), u_max > 0."""

    u_max: float
    onset: float = 0.0

    _params = ("u_max",)
    _positive = ("u_max",)
    _formulas = (("-u_max", "u_max"), ("0.0", "1.0", "0.0"), ("-u_max", "0.0", "u_max"))

    def __post_init__(self) -> None:
        self._check()


@dataclass(frozen=True)
class LossOfEffectiveness(Actuator):
    """uF = k u with effectiveness k > 0 (a number or an expression of t)."""

    k: float
    onset: float = 0.0

    _params = ("k",)
    _positive = ("k",)
    _formulas = ((), ("k",), ("0.0",))

    def __post_init__(self) -> None:
        self._check()


@dataclass(frozen=True)
class Bias(Actuator):
    """uF = u + b (b a number or an expression of t)."""

    b: float
    onset: float = 0.0

    _params = ("b",)
    _formulas = ((), ("1.0",), ("b",))

    def __post_init__(self) -> None:
        self._check()
