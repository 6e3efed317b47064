"""The value returned by ``simulate``: named signals on a time grid plus solver statistics."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .implementation import SampledData

__all__ = ["SimulationResult", "SimulationError", "SIGNAL_UNITS", "Extrema", "Verification"]

# The plant's signals; a controller's come from its ``signals`` table (see ``signal_units``).
PLANT_SIGNAL_UNITS = {
    "x": ("position x_i", ""),
    "v": ("velocity v_i", "1/s"),
    "x_d": ("leader x_d", ""),
    "dx": ("tracking error x_i - x_d", ""),
    "u": ("control input u_i", ""),
    "uF": ("actuator output uF_i", ""),
}
# Signals of a sampled-data run (the values held since the last sample).
SAMPLED_SIGNAL_UNITS = {
    "x_measured": ("measured position of follower i", ""),
    "v_measured": ("measured velocity of follower i", "1/s"),
}


def signal_units() -> dict[str, tuple[str, str]]:
    """{signal: (label, unit)} of the plant and of every registered controller."""
    from ..registry import CONTROLLERS

    out = {**PLANT_SIGNAL_UNITS, **SAMPLED_SIGNAL_UNITS}
    for _, cls in CONTROLLERS.items():
        for sig in getattr(cls, "signals", ()):
            out.setdefault(sig.name, (sig.label or sig.name, sig.unit))
    return out


class _Units(dict):
    """``SIGNAL_UNITS``: {signal: (label, unit)}, read-only, looked up afresh on every read so that a
    scheme registered later is found. A ``dict`` whose own entries are kept current, so that it
    prints, compares and serialises (``json.dumps``) as the table it shows."""

    def __init__(self) -> None:
        super().__init__({**PLANT_SIGNAL_UNITS, **SAMPLED_SIGNAL_UNITS})

    def _current(self) -> dict:
        table = signal_units()
        if dict.__len__(self) != len(table) or any(dict.get(self, k) != v for k, v in table.items()):
            dict.clear(self)
            dict.update(self, table)
        return table

    def get(self, key, default=None):
        return self._current().get(key, default)

    def __getitem__(self, key):
        return self._current()[key]

    def __contains__(self, key):
        return key in self._current()

    def __iter__(self):
        return iter(self._current())

    def __len__(self):
        return len(self._current())

    def __eq__(self, other):
        return self._current() == other

    __hash__ = None

    def __repr__(self) -> str:
        return repr(self._current())

    def items(self):
        return self._current().items()

    def keys(self):
        return self._current().keys()

    def values(self):
        return self._current().values()

    def copy(self) -> dict:
        return dict(self._current())

    def _read_only(self, *args, **kwargs):
        raise TypeError("SIGNAL_UNITS is read-only: a controller's signals come from its `signals` table")

    __setitem__ = __delitem__ = __ior__ = _read_only
    update = pop = popitem = clear = setdefault = _read_only


SIGNAL_UNITS = _Units()


class SimulationError(RuntimeError):
    """Raised by ``simulate(..., throw=True)`` when the solve does not reach t1.

    Parameters
    ----------
    message : str
        What stopped the solve.
    result : SimulationResult
        What was computed up to that point.
    """

    def __init__(self, message: str, result: SimulationResult):
        super().__init__(message)
        self.result = result


@dataclass(frozen=True, eq=False)
class Extrema:
    """Extrema of signals over every accepted step of a solve, not over the output grid.

    The solver evaluates every signal at the end of every accepted step; these are kept for
    the plant's ``dx, u, uF`` and the controller's ``extrema_signals`` (Scheme 1: ``kappa1,
    kappa2, alpha_dot``), together with the output grid's own values.

    Attributes
    ----------
    envelope : dict of str to ndarray, shape (T, n)
        ``envelope[name][k]``: max |signal| over the accepted steps in (t[k-1], t[k]] and the
        value at t[k]; the max over a window of output intervals is the max over the solution.
    tail : dict of str to ndarray, shape (n,)
        max |signal| over the accepted steps after the last output time (a solve that stopped).
    peak, peak_time : dict of str to ndarray, shape (n,)
        max |signal| over the whole solve and when it occurred (s).
    min_denominator, min_denominator_time : ndarray, shape (n,), or None
        The smallest |denominator| of the exact alpha-dot equation of each agent and when.
    integrals : dict of str to ndarray, shape (n,)
        ``iae``, ``ise``, ``itae``, ``control_energy``: integrals of |dx|, dx^2, t |dx| and u^2
        over the solve, trapezoidal sums over the accepted steps.
    """

    envelope: dict
    tail: dict
    peak: dict
    peak_time: dict
    min_denominator: np.ndarray | None = None
    min_denominator_time: np.ndarray | None = None
    integrals: dict = field(default_factory=dict)

    def window_max(self, name: str, t: np.ndarray, values: np.ndarray, t_start: float) -> np.ndarray:
        """max |signal| over [t_start, end of the solve], per agent (NaN if the window is empty).

        ``t``, ``values``: the output grid and the signal on it. Exact when t_start is an
        output time; otherwise the output interval holding t_start counts by its end value only.
        """
        env = self.envelope[name]
        if t.size == 0 or t[-1] < t_start:
            return np.full(env.shape[1], np.nan)
        samples = np.abs(values[t >= t_start]).max(axis=0)
        # Interval k is (t[k-1], t[k]]: inside the window when t[k-1] >= t_start.
        inside = np.zeros(t.size, dtype=bool)
        inside[1:] = t[:-1] >= t_start
        value = np.fmax(env[inside].max(axis=0), samples) if inside.any() else samples
        return np.fmax(value, self.tail[name])


@dataclass(frozen=True)
class Verification:
    """The comparison of a run with the same run at tighter tolerances (``simulate(verify=True)``).

    Attributes
    ----------
    rtol, atol : float
        Tolerances of the reference run.
    status, reference_status : str
        Status of the run and of the reference.
    changes : dict of str to (float, float, float)
        Per overall metric: (value, reference value, relative change).
    tolerance : float
        Largest relative change of a converged run.
    converged : bool
        Same status and every change (overall and per agent) within ``tolerance``.
    agent_changes : dict of str to list of float
        Per metric, the relative change of each agent's value.
    """

    rtol: float
    atol: float
    status: str
    reference_status: str
    changes: dict
    tolerance: float
    converged: bool
    agent_changes: dict = field(default_factory=dict)

    def digits(self, name: str, agent: int | None = None) -> int:
        """Significant digits of a metric (overall, or of agent ``agent`` from 0) that the
        reference confirms (0 to 15): a relative change below 5e-4 confirms 3 digits."""
        change = self.changes[name][2] if agent is None else self.agent_changes[name][agent]
        if not np.isfinite(change):
            return 0
        if change == 0.0:
            return 15
        return int(max(0, min(15, np.floor(-np.log10(2.0 * change)))))

    def to_dict(self) -> dict:
        """Plain types for JSON."""
        return {
            "rtol": self.rtol,
            "atol": self.atol,
            "status": self.status,
            "reference_status": self.reference_status,
            "tolerance": self.tolerance,
            "converged": self.converged,
            "changes": {
                k: {"value": v[0], "reference": v[1], "relative_change": v[2]} for k, v in self.changes.items()
            },
            "digits": {k: self.digits(k) for k in self.changes},
            "agent_digits": {k: [self.digits(k, i) for i in range(len(v))] for k, v in self.agent_changes.items()},
        }

    def summary(self) -> str:
        """One line: converged or not, and the largest relative change."""
        finite = {k: c[2] for k, c in self.changes.items() if np.isfinite(c[2])}
        for name, values in self.agent_changes.items():
            for i, change in enumerate(values):
                if np.isfinite(change):
                    finite[f"{name} of follower {i + 1}"] = change
        worst = max(finite, key=lambda name: finite[name]) if finite else None
        verdict = "converged" if self.converged else "UNCONVERGED"
        tail = f"; largest relative change {finite[worst]:.2g} ({worst})" if worst else ""
        status = "" if self.status == self.reference_status else f"; status {self.status} -> {self.reference_status}"
        return f"{verdict} against rtol {self.rtol:g}, atol {self.atol:g}{status}{tail}"


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Closed-loop trajectories of every follower.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Output times (up to where the solve stopped, if it failed).
    signals : dict of str to ndarray, shape (T, n)
        The plant's ``x, v, x_d, dx, u, uF`` and the controller's own (Scheme 1: ``z1, z2,
        alpha, alpha_dot, kappa1, kappa2, N1, N2, W1_norm, W2_norm``); also reachable as
        attributes (``result.x``) and by key (``result["u"]``).
    states : ndarray, shape (T, state size)
        The raw saved states the signals were computed from.
    status : str
        ``"success"``; ``"escaped"`` (a follower's state ran away in finite time),
        ``"singular"`` (an exact alpha-dot denominator reached zero), ``"diverged"`` (a state
        passed ``max_abs_state`` growing no faster than exponentially), ``"step_too_small"``
        (the step size collapsed for none of these reasons), ``"max_steps"`` (inconclusive) or
        ``"non_finite"`` (the initial state or its derivative is not finite).
    message : str
        What happened, in words.
    stats : dict
        Solver statistics: steps, rejected steps, right-hand-side evaluations, alpha-dot events,
        compile and run wall times (s), whether the compiled code came from the disk cache
        (``cached_on_disk``) and whether the right-hand side is the lean build without reference
        counting (``lean_rhs``; False when the kernel or a plant function allocates arrays).
    attrs : dict
        Metadata: problem and controller names, solver options, horizon.
    extrema : Extrema or None
        Extrema over every accepted step (what the metrics use).
    verification : Verification or None
        The comparison with a run at tighter tolerances, when ``simulate(verify=True)``.
    sampled : SampledData or None
        A digital controller's samples, broadcasts and received values (``implementation``
        with a sample period); its signals then include ``x_measured`` and ``v_measured``, and
        ``u`` is the held input.
    """

    t: np.ndarray
    signals: dict
    states: np.ndarray
    status: str
    message: str
    stats: dict
    attrs: dict = field(default_factory=dict)
    extrema: Extrema | None = None
    verification: Verification | None = None
    sampled: SampledData | None = None

    @property
    def converged(self) -> bool | None:
        """Whether a run at tighter tolerances confirms this one (None when not verified)."""
        return None if self.verification is None else self.verification.converged

    @property
    def success(self) -> bool:
        """True when the solve reached the end of the horizon."""
        return self.status == "success"

    @property
    def n_agents(self) -> int:
        """Number of followers."""
        return self.signals["x"].shape[1]

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.signals:
            raise KeyError(f"signal: unknown name {name!r}; available: {', '.join(self.signals)}")
        return self.signals[name]

    def __getattr__(self, name: str):
        signals = self.__dict__.get("signals")
        if signals is not None and name in signals:
            return signals[name]
        raise AttributeError(name)

    def plot(self, signals: str | Sequence[str] = ("x", "dx", "u"), agents: Sequence[int] | None = None):
        """A matplotlib Figure with one panel per signal (stacked, shared time axis).

        Parameters
        ----------
        signals : str or sequence of str
            Signal names (``result.signals``); ``x`` also shows the leader, dashed.
        agents : sequence of int, optional
            Followers to draw, numbered from 1 as in the legends (default all).
        """
        from matplotlib.figure import Figure

        from ..plotting.figures import plot_signal

        names = [signals] if isinstance(signals, str) else list(signals)
        if not names:
            raise ValueError("signals: expected at least one signal name")
        for name in names:
            self[name]  # unknown names fail here, with the list of those available
        fig = Figure(figsize=(7.5, 2.6 * len(names) + 0.6), layout="constrained")
        axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
        for ax, name in zip(axes, names, strict=True):
            plot_signal(self, name, ax, agents=agents, title=name)
        for ax in axes[:-1]:
            ax.set_xlabel("")
        fig.suptitle(f"{self.attrs.get('problem', 'run')} / {self.attrs.get('controller', '')}: {self.status}")
        return fig

    def to_pandas(self, form: str = "long"):
        """The (time, agent) signals as a pandas DataFrame.

        ``form="long"``: one row per time and follower (columns ``time``, ``agent`` numbered from 1,
        then one per signal); ``"wide"``: indexed by time, columns a MultiIndex (signal, agent).
        """
        import pandas as pd

        if form not in ("long", "wide"):
            raise ValueError(f"form: unknown option {form!r}; choose one of long, wide")
        names = [k for k, v in self.signals.items() if np.ndim(v) == 2 and v.shape == self.signals["x"].shape]
        n, steps = self.n_agents, self.t.size
        if form == "wide":
            columns = pd.MultiIndex.from_product([names, range(1, n + 1)], names=["signal", "agent"])
            data = np.concatenate([self.signals[k] for k in names], axis=1)
            return pd.DataFrame(data, index=pd.Index(self.t, name="time"), columns=columns)
        frame = {"time": np.repeat(self.t, n), "agent": np.tile(np.arange(1, n + 1), steps)}
        frame.update({k: self.signals[k].reshape(-1) for k in names})
        return pd.DataFrame(frame)

    def _repr_html_(self) -> str:
        """A compact table for notebooks: status, steps, worst errors and peaks, the key settings."""
        from ..htmlreport import html_table

        rows = [
            ("status", f"{self.status}: {self.message}"),
            ("problem / controller", f"{self.attrs.get('problem', '?')} / {self.attrs.get('controller', '?')}"),
            (
                "horizon",
                f"{self.attrs.get('t0', 0.0):g} to {self.stats.get('t_final', float('nan')):g} s "
                f"(asked {self.attrs.get('t1', float('nan')):g} s)",
            ),  # fmt: skip
            (
                "solver",
                f"{self.attrs.get('solver_method', '')} rtol {self.attrs.get('solver_rtol', float('nan')):g}, "
                f"{self.stats.get('steps', 0):,} steps, {self.stats.get('nfev', 0):,} evaluations",
            ),  # fmt: skip
        ]
        if self.extrema is not None:
            for name in ("dx", "u"):
                if name in self.extrema.peak:
                    peak = np.asarray(self.extrema.peak[name])
                    i = int(np.argmax(peak))
                    rows.append((f"peak |{name}| (every accepted step)", f"{peak[i]:.4g} (follower {i + 1})"))
        if self.verification is not None:
            rows.append(("verification", self.verification.summary()))
        return html_table(f"SimulationResult: {self.n_agents} followers", rows)

    def to_xarray(self):
        """An ``xarray.Dataset`` with dims (time, agent), units in attrs, metadata in attrs."""
        import xarray as xr

        agents = np.arange(1, self.n_agents + 1)
        data_vars = {}
        for name in self.signals:
            long_name, units = SIGNAL_UNITS.get(name, (name, ""))
            data_vars[name] = (("time", "agent"), self.signals[name], {"long_name": long_name, "units": units})
        attrs = {k: _attr(v) for k, v in self.attrs.items()}
        attrs.update({f"stats_{k}": _attr(v) for k, v in self.stats.items()})
        attrs["status"] = self.status
        attrs["message"] = self.message
        if self.verification is not None:
            attrs["verification"] = self.verification.summary()
        coords = {"time": ("time", self.t, {"units": "s"}), "agent": agents}
        if self.sampled is not None:
            s = self.sampled
            data_vars["received_x"] = (("time", "edge"), s.received["x"], {"long_name": "neighbour's x as received"})
            data_vars["received_v"] = (("time", "edge"), s.received["v"], {"long_name": "neighbour's v as received"})
            received_xd = {"long_name": "leader's x_d as received"}
            data_vars["received_x_d"] = (("time", "agent"), s.received["x_d"], received_xd)
            data_vars["sent"] = (("sample", "agent"), s.sent.astype(np.int8), {"long_name": "broadcast at t_k"})
            data_vars["transmissions"] = (("agent",), s.transmissions, {"long_name": "broadcasts"})
            coords["sample"] = ("sample", s.sample_times, {"units": "s"})
            coords["edge_receiver"] = ("edge", s.edges[:, 0] + 1)
            coords["edge_sender"] = ("edge", s.edges[:, 1] + 1)
            attrs["sample_period"] = s.period
        return xr.Dataset(data_vars, coords=coords, attrs=attrs)

    def to_netcdf(self, path: str | Path) -> Path:
        """Write the xarray export to a NetCDF file."""
        path = Path(path)
        self.to_xarray().to_netcdf(path)
        return path

    def to_csv(self, path: str | Path) -> Path:
        """Write a long-format CSV: one row per time and agent, one column per signal (a sampled
        run's per-edge and per-sample records are in the NetCDF export only)."""
        path = Path(path)
        ds = self.to_xarray()
        names = [name for name, var in ds.data_vars.items() if var.dims == ("time", "agent")]
        ds = ds[names]
        ds.drop_vars([c for c in ds.coords if c not in ("time", "agent")]).to_dataframe().to_csv(path)
        return path


def _attr(value):
    """NetCDF attributes must be numbers, strings or arrays."""
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, (int, float, str, np.integer, np.floating)):
        return value
    return str(value)
