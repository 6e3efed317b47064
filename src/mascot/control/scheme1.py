"""Scheme 1: the paper's adaptive fuzzy Nussbaum controller, eq. (12)-(42)."""

from __future__ import annotations

import math
import types
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike

from .._compiled import fast_tanh, solve_alpha_dot_row
from .._validation import as_float_array, choice, finite_scalar, per_agent, positive
from ..interface import Signal, StateLayout, signal_rows
from ..params import param
from .base import Controller
from .fuzzy import GaussianFuzzyBasis
from .nussbaum import KappaSquaredCos, Nussbaum

__all__ = ["Scheme1", "ALPHA_DOT_MODES", "scheme1_kernel", "scheme1_kernel_parallel"]

ALPHA_DOT_MODES = ("exact", "filtered", "difference")
MODE_EXACT = 0
MODE_FILTERED = 1
GAIN_ROWS = ("rho1", "rho2", "gamma1", "gamma2", "eta1", "eta2", "eps1", "eps2")
WORK_ROWS = 4
# Rows of the kernel's scratch: log-memberships, phi, d log mu / dt (without v_i'), d log mu / d v_i.
LOGIT, PHI, DLOG, VLOG = range(WORK_ROWS)


PAPER_CENTRES = (2.5, 1.5, 0.5, -0.5, -1.5, -2.5)


def _paper_basis() -> GaussianFuzzyBasis:
    """The paper's six rules: centres 2.5, 1.5, ..., -2.5, width 1."""
    return GaussianFuzzyBasis(centres=PAPER_CENTRES, widths=1.0)  # type: ignore[arg-type]  # array_like in, float array stored


SIGNALS = (
    Signal("z1", "", "consensus error z_i1", "eq. (12)"),
    Signal("z2", "1/s", "virtual error z_i2", "eq. (13): v_i - alpha_i"),
    Signal("alpha", "1/s", "virtual control alpha_i", "eq. (25)"),
    Signal("alpha_dot", "1/s^2", "alpha_i'", "exact (along the closed loop) or filtered"),
    Signal("kappa1", "", "Nussbaum argument kappa_i1", "eq. (26)"),
    Signal("kappa2", "", "Nussbaum argument kappa_i2", "eq. (40)"),
    Signal("N1", "", "N(kappa_i1)", ""),
    Signal("N2", "", "N(kappa_i2)", ""),
    Signal("W1_norm", "", "||W_i1||", "eq. (28)"),
    Signal("W2_norm", "", "||W_i2||", "eq. (42)"),
    Signal("alpha_dot_denominator", "", "denominator of the exact alpha_i' equation", "eq. (39); 1 when filtered"),
)
S = signal_rows("Scheme1Signal", SIGNALS)


@dataclass(frozen=True, eq=False)
class Scheme1(Controller, key="scheme1", label="Scheme 1 (this paper)"):
    """Distributed adaptive fuzzy controller with Nussbaum gains, eq. (12)-(42).

    Per follower i (each gain a scalar for all agents or one value per agent)::

        z1 = sum_j a_ij (x_i - x_j) + b_i (x_i - x_d)                       (12)
        Phi1 = [phi(X); eps1 tanh(eps1 z1 / theta) - x_d']                   (23)
        alpha = N(kappa1) (W1' Phi1 + rho1 z1),  kappa1' = z1 (W1' Phi1 + rho1 z1)   (25)-(26)
        W1' = gamma1 (Phi1 z1 - eta1 W1)                                     (28)
        z2 = v_i - alpha                                                     (13)
        u = N(kappa2) (W2' Phi2 + z2/2 + rho2 z2 - alpha'),  kappa2' = z2 (...)     (39)-(40)
        W2' = gamma2 (Phi2 z2 - eta2 W2)                                     (42)

    Parameters
    ----------
    basis : GaussianFuzzyBasis
        The fuzzy basis phi; its inputs are [x_i, v_i, x_j for j in N_i, x_d].
    rho1, rho2, gamma1, gamma2, eta1, eta2 : float or array_like, > 0
        Design gains of eq. (25)-(42).
    eps1, eps2 : float or array_like, > 0
        epsilon*_i1, epsilon*_i2 of the regressors (23), (37).
    theta : float, > 0
        The smoothing constant (the paper's vartheta).
    nussbaum : Nussbaum
        N(kappa); the paper's kappa^2 cos(kappa) by default.
    kappa1_0, kappa2_0 : float or array_like
        Initial Nussbaum arguments.
    w1_0, w2_0 : float or array_like, shape (M+1,) or (n, M+1)
        Initial weight estimates (a scalar fills every entry).
    alpha_dot : {"exact", "filtered", "difference"}
        How alpha' is obtained: ``exact`` is the total time derivative along the closed loop (an
        idealisation only a simulation has; it reproduces the paper); ``filtered`` is a
        first-order filter tau alpha_f' = alpha - alpha_f with alpha' = (alpha - alpha_f) / tau;
        ``difference`` (a sampled controller only) is (alpha_k - alpha_{k-1}) / T.
    tau : float, > 0
        Filter time constant of ``alpha_dot="filtered"`` (set to T by ``difference``).
    name : str
        Label used in results and figures.
    """

    basis: GaussianFuzzyBasis = param(
        kind="fuzzy", key="fuzzy", doc="fuzzy basis: Gaussian centres and widths", default_factory=_paper_basis
    )
    rho1: ArrayLike = param(50.0, "design gain of alpha, eq. (25)", kind="per_agent", positive=True)
    rho2: ArrayLike = param(10.0, "design gain of u, eq. (39)", kind="per_agent", positive=True)
    gamma1: ArrayLike = param(10.0, "adaptation rate of W1, eq. (28)", kind="per_agent", positive=True)
    gamma2: ArrayLike = param(10.0, "adaptation rate of W2, eq. (42)", kind="per_agent", positive=True)
    eta1: ArrayLike = param(20.0, "leakage of W1, eq. (28)", kind="per_agent", positive=True)
    eta2: ArrayLike = param(20.0, "leakage of W2, eq. (42)", kind="per_agent", positive=True)
    eps1: ArrayLike = param(0.1, "epsilon*_i1 of the regressor (23)", kind="per_agent", positive=True)
    eps2: ArrayLike = param(0.1, "epsilon*_i2 of the regressor (37)", kind="per_agent", positive=True)
    theta: float = param(0.01, "smoothing constant vartheta", positive=True)
    nussbaum: Nussbaum = param(kind="nussbaum", doc="N(kappa)", default_factory=KappaSquaredCos)
    kappa1_0: ArrayLike = param(0.01, "initial kappa_i1", kind="per_agent")
    kappa2_0: ArrayLike = param(0.01, "initial kappa_i2", kind="per_agent")
    w1_0: ArrayLike = param(0.01, "initial W_i1: a number, M+1 numbers, or n rows of M+1", kind="weights")
    w2_0: ArrayLike = param(0.01, "initial W_i2: a number, M+1 numbers, or n rows of M+1", kind="weights")
    alpha_dot: str = param("exact", "how alpha' is obtained", kind="choice", options=ALPHA_DOT_MODES)
    tau: float = param(0.01, "filter time constant of alpha_dot = 'filtered'", positive=True)
    name: str = "scheme1"

    _GAINS: ClassVar[tuple[str, ...]] = GAIN_ROWS
    signals = SIGNALS
    extrema_signals: ClassVar[tuple[str, ...]] = ("kappa1", "kappa2", "alpha_dot")
    singular_signal: ClassVar[str | None] = "alpha_dot_denominator"
    counter_names: ClassVar[tuple[str, ...]] = ("alpha_dot_ambiguous", "alpha_dot_failures")

    def __post_init__(self) -> None:
        if not isinstance(self.basis, GaussianFuzzyBasis):
            raise TypeError(f"basis: expected a GaussianFuzzyBasis, got {type(self.basis).__name__}")
        if not isinstance(self.nussbaum, Nussbaum):
            raise TypeError(f"nussbaum: expected a Nussbaum function, got {type(self.nussbaum).__name__}")
        choice("alpha_dot", self.alpha_dot, ALPHA_DOT_MODES)
        object.__setattr__(self, "theta", finite_scalar("theta", self.theta, positive_only=True))
        object.__setattr__(self, "tau", finite_scalar("tau", self.tau, positive_only=True))
        for name in self._GAINS:
            positive(name, as_float_array(name, getattr(self, name)))
        for name in ("kappa1_0", "kappa2_0", "w1_0", "w2_0"):
            as_float_array(name, getattr(self, name))

    def gains(self, n: int) -> dict[str, np.ndarray]:
        """Every design gain broadcast to shape (n,)."""
        return {name: per_agent(name, getattr(self, name), n) for name in self._GAINS}

    def initial_adaptive_state(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(kappa1, kappa2, W1, W2) at t = 0, with W of shape (n, M+1)."""
        m1 = self.basis.n_rules + 1
        k1 = per_agent("kappa1_0", self.kappa1_0, n)
        k2 = per_agent("kappa2_0", self.kappa2_0, n)
        weights = []
        for name in ("w1_0", "w2_0"):
            w = np.asarray(getattr(self, name), dtype=float)
            try:
                weights.append(np.broadcast_to(w, (n, m1)).copy())
            except ValueError:
                raise ValueError(f"{name}: expected a scalar, shape ({m1},) or ({n}, {m1}); got {w.shape}") from None
        return k1, k2, weights[0], weights[1]

    # ------------------------------------------------------------------ simulator interface
    def layout(self, n: int) -> StateLayout:
        """[kappa1, kappa2, W1 (M+1 per agent), W2 (M+1 per agent) (, alpha_f)]."""
        m1 = self.basis.n_rules + 1
        blocks = [("kappa1", 1), ("kappa2", 1), ("W1", m1), ("W2", m1)]
        return StateLayout(*blocks, *([("alpha_f", 1)] if self.alpha_dot != "exact" else []))

    def initial_state(self, n: int) -> np.ndarray:
        """kappa1_0, kappa2_0, w1_0, w2_0 (and alpha_f, set from alpha by ``initial_copies``)."""
        k1, k2, w1, w2 = self.initial_adaptive_state(n)
        parts = [k1, k2, w1.ravel(), w2.ravel()]
        if self.alpha_dot != "exact":
            parts.append(np.zeros(n))
        return np.concatenate(parts)

    def initial_copies(self, n: int) -> dict[int, str]:
        """alpha_f(0) = alpha(0) (alpha_{-1} = alpha_0) when alpha' is not exact."""
        if self.alpha_dot == "exact":
            return {}
        return {self.layout(n).offset("alpha_f", n): "alpha"}

    def for_sample_period(self, period: float) -> Scheme1:
        """Refuse the exact alpha' with T > 0 (it needs v' of the agent and its neighbours, which no
        sensor gives) and ``difference`` with T = 0; ``difference`` is the filter of time constant T
        under forward Euler."""
        if period == 0:
            if self.alpha_dot == "difference":
                raise ValueError(
                    "controller.alpha_dot: 'difference' is (alpha_k - alpha_(k-1)) / T of a sampled controller; "
                    "give implementation.sample_period > 0, or choose 'exact' or 'filtered'"
                )
            return self
        if self.alpha_dot == "exact":
            raise ValueError(
                "controller.alpha_dot: 'exact' differentiates along the true closed loop, which a sampled "
                "controller cannot; choose 'filtered' or 'difference'"
            )
        if self.alpha_dot == "difference":
            return replace(self, tau=float(period))
        return self

    def sample_update_blocks(self) -> tuple[str, ...]:
        """alpha_{k-1} of ``difference``: alpha_f <- alpha_f + T (alpha_k - alpha_f) / T = alpha_k."""
        return ("alpha_f",) if self.alpha_dot == "difference" else ()

    def pack(self, problem) -> tuple:
        """(m, gains (8 x n), centres, 1/widths^2, theta, tau, mode, Nussbaum code and parameter,
        workspace, ratios, block offsets)."""
        n = problem.n
        if self.alpha_dot == "exact":
            for i, actuator in enumerate(problem.actuators):
                if not actuator.piecewise_linear:
                    raise ValueError(
                        f"alpha_dot: the exact alpha' of eq. (39) is solved through piecewise-linear faults; follower "
                        f"{i + 1}'s {type(actuator).__name__} is not one; use alpha_dot = 'filtered'"
                    )
        gains = self.gains(n)
        m = self.basis.n_rules
        offsets = self.layout(n).offsets(n)
        return (
            np.int64(m),
            np.ascontiguousarray(np.stack([gains[name] for name in GAIN_ROWS])),
            np.ascontiguousarray(self.basis.centres, dtype=np.float64),
            np.ascontiguousarray(1.0 / self.basis.widths**2, dtype=np.float64),
            float(self.theta),
            float(self.tau),
            np.int64(MODE_EXACT if self.alpha_dot == "exact" else MODE_FILTERED),
            np.int64(self.nussbaum.code),
            float(self.nussbaum.parameter),
            np.zeros((n, WORK_ROWS, m)),
            self._geometric_ratios(problem),
            np.concatenate([offsets, np.zeros(5 - offsets.size, dtype=np.int64)]),
        )

    def _geometric_ratios(self, problem) -> np.ndarray:
        """Per agent, (phi[l+1]/phi[l]) / (phi[l]/phi[l-1]) when it is the same for every l, else 0.

        With equal widths w and centres spaced by d, log phi is quadratic in l with second
        difference -K d^2 / w^2 for K fuzzy inputs (x_i, v_i, x_d and one x_j per neighbour).
        """
        c, w = self.basis.centres, self.basis.widths
        n = problem.n
        if c.size < 2 or np.any(w != w[0]):
            return np.zeros(n)
        spacing = np.diff(c)
        if np.any(np.abs(spacing - spacing[0]) > 1e-13 * np.abs(spacing[0])):
            return np.zeros(n)
        inputs = 3.0 + np.diff(problem.graph.csr[0])
        return np.exp(-inputs * spacing[0] ** 2 / w[0] ** 2)

    def singular_message(self, agent: int, t: float, value: float) -> str:
        i = agent + 1
        return (
            f"the exact alpha-dot equation of follower {i} (alpha_{i}' in u_{i}, eq. (39)) became singular at "
            f"t = {t:.6g} s: its denominator 1 + (d alpha/d v) a_{i}2 (actuator slope) N(kappa_{i}2) reached "
            f"{value:.3g}; alpha' and u grow like its inverse"
        )

    def near_singular_message(self, agent: int, value: float, t: float) -> str:
        return (
            f"follower {agent + 1} passed near a singular exact alpha-dot (eq. (39)): its denominator fell to "
            f"{value:.3g} at t = {t:.6g} s"
        )

    def counters_message(self, stats: dict) -> str:
        if not (stats.get("alpha_dot_ambiguous") or stats.get("alpha_dot_failures")):
            return ""
        return (
            f"; exact alpha-dot: {stats['alpha_dot_ambiguous']} evaluations without a guaranteed unique root, "
            f"{stats['alpha_dot_failures']} without any root"
        )

    def describe(self) -> dict:
        """Name, alpha-dot mode and Nussbaum function."""
        return {"controller": self.name, "alpha_dot": self.alpha_dot, "nussbaum": type(self.nussbaum).__name__}


@njit(cache=True)
def scheme1_kernel(t, yc, plant, env, q, dyc, u_out, sig, counters):
    """Scheme 1, eq. (12)-(42), for the agents ``env.agents`` (see ``control/base.py`` for the signature)."""
    n = plant.n
    indptr = plant.indptr
    indices = plant.indices
    weights = plant.weights
    pin = plant.pinning
    a2 = plant.a2
    act_breaks = plant.act_breaks
    act_slopes = plant.act_slopes
    act_offsets = plant.act_offsets
    x = env.x
    v = env.v
    xdot = env.xdot
    gd = env.gd
    lead = env.lead
    nussbaum = env.nussbaum
    m, gains, centres, inv_var, theta, tau, mode, nuss_code, nuss_c, work, geometric, blocks = q
    x_nb = env.x_nb
    agents = env.agents
    m1 = m + 1
    # Block offsets from the layout: kappa1, kappa2, W1, W2 (, alpha_f).
    k1 = yc[blocks[0] : blocks[0] + n]
    k2 = yc[blocks[1] : blocks[1] + n]
    w1 = yc[blocks[2] : blocks[2] + n * m1]
    w2 = yc[blocks[3] : blocks[3] + n * m1]
    off_af = blocks[4]
    write_sig = sig.shape[0] > 0
    ambiguous_count = 0.0
    failed_count = 0.0
    # prange is range unless compiled with parallel=True (scheme1_kernel_parallel): each agent
    # writes only its own entries and its own scratch rows, and the counts are reductions.
    for slot in prange(agents.size):
        i = agents[slot]
        # Scratch rows are indexed (work[i, PHI, l] is phi_l), not sliced: a view per row costs
        # reference counting in every evaluation.
        rho1 = gains[0, i]
        rho2 = gains[1, i]
        gamma1 = gains[2, i]
        gamma2 = gains[3, i]
        eta1 = gains[4, i]
        eta2 = gains[5, i]
        eps1 = gains[6, i]
        eps2 = gains[7, i]
        xi = x[i]
        vi = v[i]
        xd = lead[0, i]
        xd1 = lead[1, i]
        xd2 = lead[2, i]
        # Consensus error (12), its time derivative, and the sums of the fuzzy inputs
        # X = [x_i, v_i, x_j (j in N_i), x_d]: the basis needs only count, sum and sum of squares.
        z1 = pin[i] * (xi - xd)
        z1dot = pin[i] * (xdot[i] - xd1)
        s_sum = xi + vi + xd
        s_sq = xi * xi + vi * vi + xd * xd
        # Time derivatives of the sums along everything except v_i' (handled through dphi/dv).
        sd_sum = xdot[i] + xd1
        sd_sq = 2.0 * (xi * xdot[i] + xd * xd1)
        n_inputs = 3.0
        for e in range(indptr[i], indptr[i + 1]):
            j = indices[e]
            w = weights[e]
            xj = x_nb[e]
            z1 += w * (xi - xj)
            z1dot += w * (xdot[i] - xdot[j])
            s_sum += xj
            s_sq += xj * xj
            sd_sum += xdot[j]
            sd_sq += 2.0 * xj * xdot[j]
            n_inputs += 1.0
        # phi = softmax of log-memberships (log space: stays finite far from every centre).
        top = -np.inf
        arg = 0
        for l in range(m):
            c = centres[l]
            work[i, LOGIT, l] = -0.5 * inv_var[l] * (s_sq - 2.0 * c * s_sum + n_inputs * c * c)
            if work[i, LOGIT, l] > top:
                top = work[i, LOGIT, l]
                arg = l
        if geometric[i] > 0.0:
            # Equal widths, evenly spaced centres: logit is quadratic in l, so the ratio
            # phi[l+1]/phi[l] changes by the factor geometric[i] from rule to rule. Walking out
            # from the top rule needs two exp calls instead of m, and every factor is <= 1.
            work[i, PHI, arg] = 1.0
            total = 1.0
            if arg + 1 < m:
                step = math.exp(work[i, LOGIT, arg + 1] - top)
                for l in range(arg + 1, m):
                    work[i, PHI, l] = work[i, PHI, l - 1] * step
                    step *= geometric[i]
                    total += work[i, PHI, l]
            if arg > 0:
                step = math.exp(work[i, LOGIT, arg - 1] - top)
                for l in range(arg - 1, -1, -1):
                    work[i, PHI, l] = work[i, PHI, l + 1] * step
                    step *= geometric[i]
                    total += work[i, PHI, l]
        else:
            total = 0.0
            for l in range(m):
                work[i, PHI, l] = math.exp(work[i, LOGIT, l] - top)
                total += work[i, PHI, l]
        mean_d = 0.0
        mean_v = 0.0
        for l in range(m):
            work[i, PHI, l] /= total
            c = centres[l]
            work[i, DLOG, l] = -0.5 * inv_var[l] * (sd_sq - 2.0 * c * sd_sum)
            work[i, VLOG, l] = -inv_var[l] * (vi - c)
            mean_d += work[i, PHI, l] * work[i, DLOG, l]
            mean_v += work[i, PHI, l] * work[i, VLOG, l]

        # First layer: s1, alpha and the adaptive laws (23), (25), (26), (28).
        base1 = i * m1
        th1 = fast_tanh(eps1 * z1 / theta)
        last1 = eps1 * th1 - xd1
        s1 = w1[base1 + m] * last1 + rho1 * z1
        for l in range(m):
            s1 += w1[base1 + l] * work[i, PHI, l]
        n1, dn1 = nussbaum(nuss_code, nuss_c, k1[i])
        alpha = n1 * s1
        k1dot = z1 * s1
        z2 = vi - alpha
        ow1 = blocks[2] + base1
        w1dot_phi = 0.0
        for l in range(m):
            wd = gamma1 * (work[i, PHI, l] * z1 - eta1 * w1[base1 + l])
            dyc[ow1 + l] = wd
            w1dot_phi += wd * work[i, PHI, l]
        wd = gamma1 * (last1 * z1 - eta1 * w1[base1 + m])
        dyc[ow1 + m] = wd
        w1dot_phi += wd * last1
        dyc[blocks[0] + i] = k1dot

        # Second layer regressor (37) and the part of s2 (39) without alpha'.
        th2 = fast_tanh(eps2 * z2 / theta)
        last2 = eps2 * th2
        r = w2[base1 + m] * last2 + (0.5 + rho2) * z2
        for l in range(m):
            r += w2[base1 + l] * work[i, PHI, l]
        n2, _ = nussbaum(nuss_code, nuss_c, k2[i])

        if mode == MODE_EXACT:
            # alpha' = p + q v_i': p along everything but v_i', q = d alpha / d v_i.
            ds1 = w1dot_phi + rho1 * z1dot
            ds1 += w1[base1 + m] * (eps1 * eps1 / theta * (1.0 - th1 * th1) * z1dot - xd2)
            dphi_v = 0.0
            for l in range(m):
                ds1 += w1[base1 + l] * work[i, PHI, l] * (work[i, DLOG, l] - mean_d)
                dphi_v += w1[base1 + l] * work[i, PHI, l] * (work[i, VLOG, l] - mean_v)
            p_i = dn1 * k1dot * s1 + n1 * ds1
            q_i = n1 * dphi_v
            alpha_dot, ambiguous, failed, denominator = solve_alpha_dot_row(
                p_i + q_i * gd[i], q_i * a2[i], n2, r, act_breaks, act_slopes, act_offsets, i
            )
            if ambiguous:
                ambiguous_count += 1.0
            if failed:
                failed_count += 1.0
        else:
            alpha_dot = (alpha - yc[off_af + i]) / tau
            dyc[off_af + i] = alpha_dot
            denominator = 1.0

        s2 = r - alpha_dot
        u_out[i] = n2 * s2
        dyc[blocks[1] + i] = z2 * s2
        ow2 = blocks[3] + base1
        w1n = 0.0
        w2n = 0.0
        for l in range(m):
            dyc[ow2 + l] = gamma2 * (work[i, PHI, l] * z2 - eta2 * w2[base1 + l])
            w1n += w1[base1 + l] ** 2
            w2n += w2[base1 + l] ** 2
        dyc[ow2 + m] = gamma2 * (last2 * z2 - eta2 * w2[base1 + m])
        w1n += w1[base1 + m] ** 2
        w2n += w2[base1 + m] ** 2

        if write_sig:
            sig[S.z1, i] = z1
            sig[S.z2, i] = z2
            sig[S.alpha, i] = alpha
            sig[S.alpha_dot, i] = alpha_dot
            sig[S.kappa1, i] = k1[i]
            sig[S.kappa2, i] = k2[i]
            sig[S.N1, i] = n1
            sig[S.N2, i] = n2
            sig[S.W1_norm, i] = math.sqrt(w1n)
            sig[S.W2_norm, i] = math.sqrt(w2n)
            sig[S.alpha_dot_denominator, i] = denominator
    counters[1] += ambiguous_count
    counters[2] += failed_count


def _renamed(func, name: str):
    """A copy of a Python function under another name (numba's disk cache keys on the name)."""
    code = func.__code__.replace(co_name=name, co_qualname=name)
    copy = types.FunctionType(code, func.__globals__, name, func.__defaults__, func.__closure__)
    copy.__qualname__ = name
    copy.__module__ = func.__module__
    copy.__doc__ = "``scheme1_kernel`` with the agents shared among threads (single runs of large networks)."
    return copy


# The same source compiled with parallel=True; under its own name so that the two builds of one
# function do not overwrite each other in numba's disk cache.
scheme1_kernel_parallel = njit(cache=True, parallel=True)(_renamed(scheme1_kernel.py_func, "scheme1_kernel_parallel"))

Scheme1.kernel = scheme1_kernel
Scheme1.parallel_kernel = scheme1_kernel_parallel
