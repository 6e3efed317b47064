"""Scheme 1: the paper's adaptive fuzzy Nussbaum controller (SPEC section 4)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validation import as_float_array, choice, finite_scalar, per_agent, positive
from .fuzzy import GaussianFuzzyBasis
from .nussbaum import KappaSquaredCos, Nussbaum

__all__ = ["Controller", "Scheme1", "ALPHA_DOT_MODES"]

ALPHA_DOT_MODES = ("exact", "filtered")


class Controller:
    """Base class of controllers that ``simulate`` accepts."""

    name: str = "controller"


@dataclass(frozen=True, eq=False)
class Scheme1(Controller):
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
    alpha_dot : {"exact", "filtered"}
        How alpha' is obtained: ``exact`` is the total time derivative along the closed loop (an
        idealisation only a simulation has; it reproduces the paper); ``filtered`` is a
        first-order filter tau alpha_f' = alpha - alpha_f with alpha' = (alpha - alpha_f) / tau.
    tau : float, > 0
        Filter time constant of ``alpha_dot="filtered"``.
    name : str
        Label used in results and figures.
    """

    basis: GaussianFuzzyBasis
    rho1: np.ndarray = 50.0
    rho2: np.ndarray = 10.0
    gamma1: np.ndarray = 10.0
    gamma2: np.ndarray = 10.0
    eta1: np.ndarray = 20.0
    eta2: np.ndarray = 20.0
    eps1: np.ndarray = 0.1
    eps2: np.ndarray = 0.1
    theta: float = 0.01
    nussbaum: Nussbaum = field(default_factory=KappaSquaredCos)
    kappa1_0: np.ndarray = 0.01
    kappa2_0: np.ndarray = 0.01
    w1_0: np.ndarray = 0.01
    w2_0: np.ndarray = 0.01
    alpha_dot: str = "exact"
    tau: float = 0.01
    name: str = "scheme1"

    _GAINS = ("rho1", "rho2", "gamma1", "gamma2", "eta1", "eta2", "eps1", "eps2")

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
