"""Scheme 2: a reconstruction of the distributed adaptive neural dynamic-surface controller with
Nussbaum gains of Shahvali and Shojaei (Nonlinear Dynamics 83 (2015) 2213-2228), the scheme the
paper compares with in Figures 17-18.

The 2015 paper's equations are not available here: only its abstract and the parameter list
that the 2022 paper publishes. This is the standard design of that family (RBF networks,
dynamic surface control, one adaptive scalar per agent in the minimal-learning-parameter style,
Nussbaum gains), with the parameters the paper publishes for it mapped as documented below. Choices not
fixed by the source: N(zeta) = zeta^2 cos(zeta); zeta_i1(0) = zeta_i2(0) = 0.01; theta_i(0) = 0;
RBF inputs Z_i1 = [x_i, x_j (j in N_i), x_d, x_d'] and Z_i2 = [x_i, v_i, varpi_i, varpi_i'];
six centres per input at (2.5, 1.5, 0.5, -0.5, -1.5, -2.5) used rule-wise, width 1, not
normalised; the filter starts at varpi_i(0) = alpha_i(0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from .._validation import as_float_array, per_agent, positive
from ..interface import Signal, StateLayout, signal_rows
from ..params import param
from .base import Controller
from .nussbaum import KappaSquaredCos, Nussbaum

__all__ = ["Scheme2", "scheme2_kernel", "RECONSTRUCTION_NOTE"]

RECONSTRUCTION_NOTE = (
    "Scheme 2 is a reconstruction (mascot/control/scheme2.py) from the published parameter list and the "
    "abstract of Shahvali & Shojaei (2015), not their exact equations."
)
GAIN_ROWS = ("c1", "c2", "l2", "kappa", "r1", "r2", "gamma", "sigma")


SIGNALS = (
    Signal("z1", "", "consensus error z_i1", ""),
    Signal("z2", "1/s", "virtual error z_i2", "v_i - varpi_i"),
    Signal("alpha", "1/s", "virtual control alpha_i", ""),
    Signal("varpi", "1/s", "filtered virtual control varpi_i", "dynamic surface filter"),
    Signal("zeta1", "", "Nussbaum argument zeta_i1", ""),
    Signal("zeta2", "", "Nussbaum argument zeta_i2", ""),
    Signal("N1", "", "N(zeta_i1)", ""),
    Signal("N2", "", "N(zeta_i2)", ""),
    Signal("theta_hat", "", "adaptive scalar theta_i", ""),
)
S = signal_rows("Scheme2Signal", SIGNALS)


@dataclass(frozen=True, eq=False)
class Scheme2(Controller, key="scheme2", label="Scheme 2 (reconstruction, published parameters)"):
    """Reconstructed Scheme 2 (dynamic surface control, one adaptive scalar per agent).

    Per follower i, with Gaussian RBF vectors S_i1(Z_i1), S_i2(Z_i2)::

        z1 = sum_j a_ij (x_i - x_j) + b_i (x_i - x_d)
        abar1 = -c1 z1 - z1 theta ||S1||^2 / (2 r1^2),    alpha = N(zeta1) abar1,  zeta1' = kappa z1 abar1
        varpi' = l2 (alpha - varpi)                        (first-order filter, time constant 1/l2)
        z2 = v_i - varpi
        abar2 = -c2 z2 - z2 theta ||S2||^2 / (2 r2^2),    u = N(zeta2) abar2,      zeta2' = kappa z2 abar2
        theta' = gamma sum_k z_k^2 ||S_k||^2 / (2 r_k^2) - sigma theta

    Parameters
    ----------
    c1, c2, l2, kappa, r1, r2, gamma, sigma : float or array_like, > 0
        Design gains (scalars or one per agent); see ``published`` for the paper's values.
    centres : array_like
        RBF centres, used rule-wise on every input.
    width : float, > 0
        RBF width.
    nussbaum : Nussbaum
        N(zeta).
    zeta1_0, zeta2_0, theta_0 : float or array_like
        Initial states.
    name : str
        Label used in results and figures.
    """

    c1: ArrayLike = param(25.0, "first-layer gain", kind="per_agent", positive=True)
    c2: ArrayLike = param(15.0, "second-layer gain", kind="per_agent", positive=True)
    l2: ArrayLike = param(10.0, "dynamic surface filter gain (1/time constant)", kind="per_agent", positive=True)
    kappa: ArrayLike = param(30.0, "Nussbaum adaptation gain", kind="per_agent", positive=True)
    r1: ArrayLike = param(1.5, "first-layer robustness constant", kind="per_agent", positive=True)
    r2: ArrayLike = param(1.5, "second-layer robustness constant", kind="per_agent", positive=True)
    gamma: ArrayLike = param(1.8, "adaptation rate of theta", kind="per_agent", positive=True)
    sigma: ArrayLike = param(0.5, "leakage of theta", kind="per_agent", positive=True)
    centres: ArrayLike = param((2.5, 1.5, 0.5, -0.5, -1.5, -2.5), "RBF centres, used rule-wise", kind="numbers")
    width: float = param(1.0, "RBF width", positive=True)
    nussbaum: Nussbaum = param(kind="nussbaum", doc="N(zeta)", default_factory=KappaSquaredCos)
    zeta1_0: ArrayLike = param(0.01, "initial zeta_i1", kind="per_agent")
    zeta2_0: ArrayLike = param(0.01, "initial zeta_i2", kind="per_agent")
    theta_0: ArrayLike = param(0.0, "initial theta_i", kind="per_agent")
    name: str = "scheme2"

    signals = SIGNALS
    extrema_signals: ClassVar[tuple[str, ...]] = ("zeta1", "zeta2")

    def __post_init__(self) -> None:
        for name in GAIN_ROWS:
            positive(name, as_float_array(name, getattr(self, name)))
        c = as_float_array("centres", self.centres).reshape(-1)
        if c.size == 0:
            raise ValueError("centres: at least one RBF centre is needed")
        object.__setattr__(self, "centres", c)
        positive("width", as_float_array("width", self.width, shape=()))
        if not isinstance(self.nussbaum, Nussbaum):
            raise TypeError(f"nussbaum: expected a Nussbaum function, got {type(self.nussbaum).__name__}")
        for name in ("zeta1_0", "zeta2_0", "theta_0"):
            as_float_array(name, getattr(self, name))

    @classmethod
    def published(cls) -> Scheme2:
        """The parameters the 2022 paper lists for the four followers of its comparison."""
        return cls(
            c1=[25.0, 12.0, 11.0, 10.0],
            c2=[15.0, 8.0, 5.5, 7.5],
            l2=[10.0, 7.5, 6.5, 8.5],
            kappa=30.0,
            r1=[1.5, 3.5, 2.0, 4.0],
            r2=[1.5, 3.5, 2.0, 4.0],
            gamma=1.8,
            sigma=0.5,
        )

    # ------------------------------------------------------------------ simulator interface
    def layout(self, n: int) -> StateLayout:
        """[zeta1, zeta2, varpi, theta_hat], n each."""
        return StateLayout(("zeta1", 1), ("zeta2", 1), ("varpi", 1), ("theta_hat", 1))

    def initial_state(self, n: int) -> np.ndarray:
        """zeta1_0, zeta2_0, varpi (set from alpha by ``initial_copies``), theta_0."""
        return np.concatenate(
            [
                per_agent("zeta1_0", self.zeta1_0, n),
                per_agent("zeta2_0", self.zeta2_0, n),
                np.zeros(n),
                per_agent("theta_0", self.theta_0, n),
            ]
        )

    def initial_copies(self, n: int) -> dict[int, str]:
        """varpi(0) = alpha(0)."""
        return {self.layout(n).offset("varpi", n): "alpha"}

    def pack(self, problem) -> tuple:
        """(gains (8 x n), centres, 1/width^2, Nussbaum code and parameter)."""
        n = problem.n
        gains = np.stack([per_agent(name, getattr(self, name), n) for name in GAIN_ROWS])
        return (
            np.ascontiguousarray(gains),
            np.ascontiguousarray(self.centres, dtype=np.float64),
            1.0 / float(self.width) ** 2,
            np.int64(self.nussbaum.code),
            float(self.nussbaum.parameter),
        )

    def describe(self) -> dict:
        """Name, Nussbaum function and the reconstruction caveat."""
        return {"controller": self.name, "nussbaum": type(self.nussbaum).__name__, "note": RECONSTRUCTION_NOTE}


@njit(cache=True)
def _rbf_norm2(s_sum, s_sq, count, centres, inv_var):
    """||S||^2 = sum_l prod_k exp(-(Z_k - c_l)^2 / w^2), from the count, sum and sum of squares of Z."""
    total = 0.0
    for l in range(centres.size):
        c = centres[l]
        total += math.exp(-inv_var * (s_sq - 2.0 * c * s_sum + count * c * c))
    return total


@njit(cache=True)
def scheme2_kernel(t, yc, plant, env, q, dyc, u_out, sig, counters):
    """Reconstructed Scheme 2 for the agents ``env.agents`` (see ``control/base.py`` for the signature)."""
    n = plant.n
    indptr = plant.indptr
    weights = plant.weights
    pin = plant.pinning
    x = env.x
    v = env.v
    lead = env.lead
    nussbaum = env.nussbaum
    gains, centres, inv_var, nuss_code, nuss_c = q
    x_nb = env.x_nb
    agents = env.agents
    write_sig = sig.shape[0] > 0
    for slot in range(agents.size):
        i = agents[slot]
        c1 = gains[0, i]
        c2 = gains[1, i]
        l2 = gains[2, i]
        kappa = gains[3, i]
        r1 = gains[4, i]
        r2 = gains[5, i]
        gamma = gains[6, i]
        sigma = gains[7, i]
        zeta1 = yc[i]
        zeta2 = yc[n + i]
        varpi = yc[2 * n + i]
        theta = yc[3 * n + i]
        xi = x[i]
        xd = lead[0, i]
        xd1 = lead[1, i]
        z1 = pin[i] * (xi - xd)
        s_sum = xi + xd + xd1
        s_sq = xi * xi + xd * xd + xd1 * xd1
        count = 3.0
        for e in range(indptr[i], indptr[i + 1]):
            xj = x_nb[e]
            z1 += weights[e] * (xi - xj)
            s_sum += xj
            s_sq += xj * xj
            count += 1.0
        s1 = _rbf_norm2(s_sum, s_sq, count, centres, inv_var)
        g1 = s1 / (2.0 * r1 * r1)
        abar1 = -c1 * z1 - z1 * theta * g1
        n1, _ = nussbaum(nuss_code, nuss_c, zeta1)
        alpha = n1 * abar1
        varpi_dot = l2 * (alpha - varpi)
        z2 = v[i] - varpi
        s_sum2 = xi + v[i] + varpi + varpi_dot
        s_sq2 = xi * xi + v[i] * v[i] + varpi * varpi + varpi_dot * varpi_dot
        s2 = _rbf_norm2(s_sum2, s_sq2, 4.0, centres, inv_var)
        g2 = s2 / (2.0 * r2 * r2)
        abar2 = -c2 * z2 - z2 * theta * g2
        n2, _ = nussbaum(nuss_code, nuss_c, zeta2)
        u_out[i] = n2 * abar2
        dyc[i] = kappa * z1 * abar1
        dyc[n + i] = kappa * z2 * abar2
        dyc[2 * n + i] = varpi_dot
        dyc[3 * n + i] = gamma * (z1 * z1 * g1 + z2 * z2 * g2) - sigma * theta
        if write_sig:
            sig[S.z1, i] = z1
            sig[S.z2, i] = z2
            sig[S.alpha, i] = alpha
            sig[S.varpi, i] = varpi
            sig[S.zeta1, i] = zeta1
            sig[S.zeta2, i] = zeta2
            sig[S.N1, i] = n1
            sig[S.N2, i] = n2
            sig[S.theta_hat, i] = theta


Scheme2.kernel = scheme2_kernel
