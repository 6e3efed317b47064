"""Tracking and control-effort metrics of a simulation result.

Every function accepts either a ``SimulationResult`` or raw arrays ``(t, dx)`` with
``dx`` of shape (T,) or (T, n); per-agent values come back as arrays of shape (n,).

Of a result, extrema (peaks, max |dx| after a time, the settling time) are taken over every
accepted solver step (``result.extrema``) and integrals (IAE, ISE, ITAE, control energy) are
trapezoidal sums over the accepted steps, so neither depends on the output grid; of raw arrays,
both are taken over the samples given.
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
    "METRIC_DESCRIPTIONS",
    "describe_metric",
]

# What each metric of ``tracking_metrics`` is; table headers and reports quote these.
METRIC_DESCRIPTIONS = {
    "iae": "integral of |x_i - x_d| dt over every accepted solver step",
    "ise": "integral of (x_i - x_d)^2 dt over every accepted solver step",
    "itae": "integral of t |x_i - x_d| dt over every accepted solver step",
    "max_abs_dx_after": "max |x_i - x_d| for t >= {t} s, over every accepted solver step",
    "rms_dx_last_third": "RMS of x_i - x_d over the last third of the output grid",
    "settling_time_band": "time after which |x_i - x_d| <= {band} to the end, over every accepted step "
    "(resolved to the output grid)",
    "peak_abs_u": "max |u_i| over every accepted solver step",
    "peak_abs_u_on_grid": "max |u_i| over the output grid only (depends on saveat)",
    "peak_abs_uF": "max |uF_i| (actuator output) over every accepted solver step",
    "control_energy": "integral of u_i^2 dt over every accepted solver step",
    "peak_abs_kappa1": "max |kappa_i1| over every accepted solver step",
    "peak_abs_kappa2": "max |kappa_i2| over every accepted solver step",
    "peak_abs_zeta1": "max |zeta_i1| over every accepted solver step",
    "peak_abs_zeta2": "max |zeta_i2| over every accepted solver step",
}


def describe_metric(name: str) -> str:
    """What a metric column means, in words (the name itself when unknown)."""
    if name.startswith("max_abs_dx_after_"):
        return METRIC_DESCRIPTIONS["max_abs_dx_after"].format(t=name.removeprefix("max_abs_dx_after_").rstrip("s"))
    if name.startswith("settling_time_band_"):
        return METRIC_DESCRIPTIONS["settling_time_band"].format(band=name.removeprefix("settling_time_band_"))
    return METRIC_DESCRIPTIONS.get(name, name)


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
    integral = _solver_integral(result_or_t, "iae")
    if integral is not None:
        return integral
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
    integral = _solver_integral(result_or_t, "ise")
    if integral is not None:
        return integral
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
    integral = _solver_integral(result_or_t, "itae")
    if integral is not None:
        return integral
    t, e = _signal(result_or_t, dx)
    return _integral(t, t[:, None] * np.abs(e))


def max_error_after(result_or_t, dx=None, *, t_start: float = 10.0) -> np.ndarray:
    """max |dx| over t >= t_start (NaN when the result stops before t_start).

    Of a result, over every accepted solver step in the window (exact when t_start is an
    output time).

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
    extrema = _extrema(result_or_t, "dx")
    if extrema is not None:
        return extrema.window_max("dx", t, e, t_start)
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

    Of a result, |dx| is checked at every accepted solver step, and the time is the output time
    that ends the last interval where it leaves the band.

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
    extrema = _extrema(result_or_t, "dx")
    magnitude = np.abs(e) if extrema is None else extrema.envelope["dx"]
    out = np.full(e.shape[1], np.nan)
    for i in range(e.shape[1]):
        if extrema is not None and extrema.tail["dx"][i] > band:
            continue  # outside the band after the last output time
        outside = np.flatnonzero(magnitude[:, i] > band)
        if outside.size == 0:
            out[i] = t[0]
        elif outside[-1] < t.size - 1:
            out[i] = t[outside[-1] + 1]
    return out


def peak_abs(result_or_t, values=None, *, name: str = "u", on_grid: bool = False) -> np.ndarray:
    """max |signal| over the solve.

    Of a result, over every accepted solver step and output time when the solver kept the
    signal's extrema (``dx, u, uF`` and the controller's ``extrema_signals``), else over the
    output grid; of raw arrays, over the samples.

    Parameters
    ----------
    result_or_t : SimulationResult or array_like, shape (T,)
        A result, or the time grid.
    values : array_like, shape (T,) or (T, n), optional
        The signal (only with a time grid).
    name : str
        Signal of the result to use (default ``u``).
    on_grid : bool
        Take the max over the output grid only (what a plot of the saved signal shows).
    """
    _, y = _signal(result_or_t, values, name)
    extrema = None if on_grid else _extrema(result_or_t, name)
    if extrema is not None:
        return np.fmax(extrema.peak[name], np.abs(y).max(axis=0) if y.size else 0.0)
    return np.abs(y).max(axis=0)


def _solver_integral(result_or_t, name: str):
    """The result's integral over every accepted step, when the solver kept it."""
    if not isinstance(result_or_t, SimulationResult) or result_or_t.extrema is None:
        return None
    value = result_or_t.extrema.integrals.get(name)
    return None if value is None else value.copy()


def _extrema(result_or_t, name: str):
    """The result's extrema over every accepted step, when it kept them for ``name``."""
    extrema = getattr(result_or_t, "extrema", None) if isinstance(result_or_t, SimulationResult) else None
    return extrema if extrema is not None and name in extrema.peak else None


def control_energy(result_or_t, u=None) -> np.ndarray:
    """Integral of u^2 dt.

    Parameters
    ----------
    result_or_t : SimulationResult or array_like, shape (T,)
        A result, or the time grid.
    u : array_like, shape (T,) or (T, n), optional
        The control input (only with a time grid).
    """
    integral = _solver_integral(result_or_t, "control_energy")
    if integral is not None:
        return integral
    t, y = _signal(result_or_t, u, "u")
    return _integral(t, y * y)


def tracking_metrics(result: SimulationResult, *, t_settle: float = 10.0, band: float = 0.05) -> dict:
    """Every metric per agent and overall (the worst agent), as plain floats for JSON.

    ``describe_metric(name)`` says what each metric is (extrema and integrals over every accepted
    solver step; ``peak_abs_u_on_grid`` and ``rms_dx_last_third`` over the output grid).

    Parameters
    ----------
    result : SimulationResult
        The run to measure.
    t_settle : float
        Start (s) of the window of ``max |dx|``.
    band : float
        Band of the settling time.

    Returns
    -------
    dict
        ``{"agents": [{metric: value} per agent], "overall": {metric: value}, "status": ...}``.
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
        "peak_abs_u_on_grid": peak_abs(result, name="u", on_grid=True),
        "peak_abs_uF": peak_abs(result, name="uF"),
        "control_energy": control_energy(result),
    }
    # The Nussbaum arguments, under whichever name the controller gives them.
    for name in ("kappa1", "kappa2", "zeta1", "zeta2"):
        if name in result.signals:
            per_agent[f"peak_abs_{name}"] = peak_abs(result, name=name)
    agents = [{k: float(v[i]) for k, v in per_agent.items()} for i in range(result.n_agents)]
    overall = {k: float(np.nanmax(v)) if np.any(np.isfinite(v)) else float("nan") for k, v in per_agent.items()}
    t_final = float(result.stats.get("t_final", result.t[-1] if result.t.size else float("nan")))
    return {"status": result.status, "t_final": t_final, "agents": agents, "overall": overall}
