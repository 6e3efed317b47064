"""The value returned by ``simulate``: named signals on a time grid plus solver statistics."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["SimulationResult", "SimulationError", "SIGNAL_UNITS"]

# Units and descriptions used by the xarray export and the figures.
SIGNAL_UNITS = {
    "x": ("position x_i", ""),
    "v": ("velocity v_i", "1/s"),
    "x_d": ("leader x_d", ""),
    "dx": ("tracking error x_i - x_d", ""),
    "z1": ("consensus error z_i1", ""),
    "z2": ("virtual error z_i2", "1/s"),
    "alpha": ("virtual control alpha_i", "1/s"),
    "alpha_dot": ("alpha_i'", "1/s^2"),
    "u": ("control input u_i", ""),
    "uF": ("actuator output uF_i", ""),
    "kappa1": ("Nussbaum argument kappa_i1", ""),
    "kappa2": ("Nussbaum argument kappa_i2", ""),
    "N1": ("N(kappa_i1)", ""),
    "N2": ("N(kappa_i2)", ""),
    "W1_norm": ("||W_i1||", ""),
    "W2_norm": ("||W_i2||", ""),
    "varpi": ("filtered virtual control varpi_i", "1/s"),
    "zeta1": ("Nussbaum argument zeta_i1", ""),
    "zeta2": ("Nussbaum argument zeta_i2", ""),
    "theta_hat": ("adaptive scalar theta_i", ""),
}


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
        ``"success"``, ``"diverged"``, ``"step_too_small"`` or ``"max_steps"``.
    message : str
        What happened, in words.
    stats : dict
        Solver statistics: steps, rejected steps, right-hand-side evaluations, alpha-dot events,
        compile and run wall times (s).
    attrs : dict
        Metadata: problem and controller names, solver options, horizon.
    """

    t: np.ndarray
    signals: dict
    states: np.ndarray
    status: str
    message: str
    stats: dict
    attrs: dict = field(default_factory=dict)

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
        return xr.Dataset(
            data_vars,
            coords={"time": ("time", self.t, {"units": "s"}), "agent": agents},
            attrs=attrs,
        )

    def to_netcdf(self, path: str | Path) -> Path:
        """Write the xarray export to a NetCDF file."""
        path = Path(path)
        self.to_xarray().to_netcdf(path)
        return path

    def to_csv(self, path: str | Path) -> Path:
        """Write a long-format CSV: one row per time and agent, one column per signal."""
        path = Path(path)
        self.to_xarray().to_dataframe().to_csv(path)
        return path


def _attr(value):
    """NetCDF attributes must be numbers, strings or arrays."""
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, (int, float, str, np.integer, np.floating)):
        return value
    return str(value)
