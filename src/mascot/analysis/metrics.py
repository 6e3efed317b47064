"""Tracking and control-effort metrics of a simulation result.

Every function accepts either a ``SimulationResult`` or raw arrays ``(t, dx)`` with
``dx`` of shape (T,) or (T, n); per-agent values come back as arrays of shape (n,).
"""

from __future__ import annotations

import numpy as np

from ..simulation.result import SimulationResult

__all__ = [
    "iae",
    "ise",
    "itae",
    "max_error_after",
    "rms_last_third",
    "settling_time",
    "peak_abs",
    "control_energy",
    "tracking_metrics",
]


def _signal(result_or_t, values=None, name: str = "dx") -> tuple[np.ndarray, np.ndarray]:
    if isinstance(result_or_t, SimulationResult):
        return result_or_t.t, result_or_t[name]
    if values is None:
        raise TypeError(f"{name}: pass a SimulationResult, or both t and the signal values")
    t = np.asarray(result_or_t, dtype=float)
    y = np.asarray(values, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if t.ndim != 1 or y.shape[0] != t.size:
        raise ValueError(f"{name}: expected shape (T,) or (T, n) with T = len(t) = {t.size}, got {y.shape}")
    return t, y


def _integral(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    if t.size < 2:
        return np.zeros(y.shape[1])
    return np.trapezoid(y, t, axis=0)


def iae(result_or_t, dx=None) -> np.ndarray:
    """Integral of |dx| dt.

    Parameters
    ----------
    result_or_t : SimulationResult or array_like, shape (T,)
        A result, or the time grid.
    dx : array_like, shape (T,) or (T, n), optional
        The tracking error (only with a time grid).
    """
    t, e = _signal(result_or_t, dx)
    return _integral(t, np.abs(e))


def ise(result_or_t, dx=None) -> np.ndarray:
    """Integral of dx^2 dt.

    Parameters
    ----------
    result_or_t : SimulationResult or array_like, shape (T,)
        A result, or the time grid.
    dx : array_like, shape (T,) or (T, n), optional
        The tracking error (only with a time grid).
    """
    t, e = _signal(result_or_t, dx)
    return _integral(t, e * e)


def itae(result_or_t, dx=None) -> np.ndarray:
    """Integral of t |dx| dt.

    Parameters
    ----------
    result_or_t : SimulationResult or array_like, shape (T,)
        A result, or the time grid.
    dx : array_like, shape (T,) or (T, n), optional
        The tracking error (only with a time grid).
    """
    t, e = _signal(result_or_t, dx)
    return _integral(t, t[:, None] * np.abs(e))


def max_error_after(result_or_t, dx=None, *, t_start: float = 10.0) -> np.ndarray:
    """max |dx| over t >= t_start (NaN when the result stops before t_start).

    Parameters
    ----------
    result_or_t : SimulationResult or array_like, shape (T,)
        A result, or the time grid.
    dx : array_like, shape (T,) or (T, n), optional
        The tracking error (only with a time grid).
    t_start : float
        Start of the window (s).
    """
    t, e = _signal(result_or_t, dx)
    mask = t >= t_start
    if not mask.any():
        return np.full(e.shape[1], np.nan)
    return np.abs(e[mask]).max(axis=0)


def rms_last_third(result_or_t, dx=None) -> np.ndarray:
    """Root mean square of dx over the last third of the saved horizon.

    Parameters
    ----------
    result_or_t : SimulationResult or array_like, shape (T,)
        A result, or the time grid.
    dx : array_like, shape (T,) or (T, n), optional
        The tracking error (only with a time grid).
    """
    t, e = _signal(result_or_t, dx)
    mask = t >= t[0] + 2.0 * (t[-1] - t[0]) / 3.0
    return np.sqrt(np.mean(e[mask] ** 2, axis=0))


def settling_time(result_or_t, dx=None, *, band: float = 0.05) -> np.ndarray:
    """First time after which |dx| <= band for the rest of the saved horizon (NaN if never).

    Parameters
    ----------
    result_or_t : SimulationResult or array_like, shape (T,)
        A result, or the time grid.
    dx : array_like, shape (T,) or (T, n), optional
        The tracking error (only with a time grid).
    band : float
        Half-width of the band.
    """
    t, e = _signal(result_or_t, dx)
    out = np.full(e.shape[1], np.nan)
    for i in range(e.shape[1]):
        outside = np.flatnonzero(np.abs(e[:, i]) > band)
        if outside.size == 0:
            out[i] = t[0]
        elif outside[-1] < t.size - 1:
            out[i] = t[outside[-1] + 1]
    return out


def peak_abs(result_or_t, values=None, *, name: str = "u") -> np.ndarray:
    """max |signal| over the saved horizon.

    Parameters
    ----------
    result_or_t : SimulationResult or array_like, shape (T,)
        A result, or the time grid.
    values : array_like, shape (T,) or (T, n), optional
        The signal (only with a time grid).
    name : str
        Signal of the result to use (default ``u``).
    """
    _, y = _signal(result_or_t, values, name)
    return np.abs(y).max(axis=0)


def control_energy(result_or_t, u=None) -> np.ndarray:
    """Integral of u^2 dt.

    Parameters
    ----------
    result_or_t : SimulationResult or array_like, shape (T,)
        A result, or the time grid.
    u : array_like, shape (T,) or (T, n), optional
        The control input (only with a time grid).
    """
    t, y = _signal(result_or_t, u, "u")
    return _integral(t, y * y)


def tracking_metrics(result: SimulationResult, *, t_settle: float = 10.0, band: float = 0.05) -> dict:
    """Every metric per agent and overall (the worst agent), as plain floats for JSON.

    Parameters
    ----------
    result : SimulationResult
        The run to measure.
    t_settle : float
        Start (s) of the window of ``max |dx|``.
    band : float
        Band of the settling time.

    Returns ``{"agents": [{metric: value} per agent], "overall": {metric: value}, "status": ...}``.
    """
    if not isinstance(result, SimulationResult):
        raise TypeError(f"result: expected a SimulationResult, got {type(result).__name__}")
    per_agent = {
        "iae": iae(result),
        "ise": ise(result),
        "itae": itae(result),
        f"max_abs_dx_after_{t_settle:g}s": max_error_after(result, t_start=t_settle),
        "rms_dx_last_third": rms_last_third(result),
        f"settling_time_band_{band:g}": settling_time(result, band=band),
        "peak_abs_u": peak_abs(result, name="u"),
        "control_energy": control_energy(result),
    }
    # The Nussbaum arguments, under whichever name the controller gives them.
    for name in ("kappa1", "kappa2", "zeta1", "zeta2"):
        if name in result.signals:
            per_agent[f"peak_abs_{name}"] = peak_abs(result, name=name)
    agents = [{k: float(v[i]) for k, v in per_agent.items()} for i in range(result.n_agents)]
    overall = {k: float(np.nanmax(v)) if np.any(np.isfinite(v)) else float("nan") for k, v in per_agent.items()}
    return {"status": result.status, "t_final": float(result.t[-1]), "agents": agents, "overall": overall}
