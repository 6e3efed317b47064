"""Gaussian fuzzy logic system of eq. (5)-(6)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_float_array, positive

__all__ = ["GaussianFuzzyBasis"]


@dataclass(frozen=True, eq=False)
class GaussianFuzzyBasis:
    """Singleton fuzzifier, product inference, centre-average defuzzifier, M rules.

    Rule l uses the l-th membership function mu_l(s) = exp(-0.5 ((s - c_l) / w_l)^2) on every
    input, so the normalised firing strength of rule l is

        phi_l(X) = prod_k mu_l(X_k) / sum_m prod_k mu_m(X_k),

    computed as a softmax of summed log-memberships, which stays finite far from every centre
    (where the naive ratio is 0/0).

    Parameters
    ----------
    centres : array_like, shape (M,)
        c_l.
    widths : float or array_like, shape (M,)
        w_l > 0.
    """

    centres: np.ndarray
    widths: np.ndarray = 1.0

    def __post_init__(self) -> None:
        c = as_float_array("centres", self.centres).reshape(-1)
        if c.size == 0:
            raise ValueError("centres: at least one rule is needed")
        w = as_float_array("widths", self.widths)
        if w.ndim == 0:
            w = np.full(c.size, float(w))
        if w.shape != c.shape:
            raise ValueError(f"widths: expected a scalar or shape {c.shape}, got {w.shape}")
        positive("widths", w)
        c.setflags(write=False)
        w.setflags(write=False)
        object.__setattr__(self, "centres", c)
        object.__setattr__(self, "widths", w)

    @property
    def n_rules(self) -> int:
        """M, the number of rules."""
        return self.centres.size

    def log_firing(self, inputs) -> np.ndarray:
        """Summed log-memberships sum_k log mu_l(X_k); shape (..., M) for inputs (..., K)."""
        x = np.asarray(inputs, dtype=np.float64)[..., None, :]
        d = (x - self.centres[:, None]) / self.widths[:, None]
        return -0.5 * np.sum(d * d, axis=-1)

    def firing_strengths(self, inputs) -> np.ndarray:
        """Unnormalised rule strengths prod_k mu_l(X_k) (they underflow far from the centres)."""
        return np.exp(self.log_firing(inputs))

    def __call__(self, inputs) -> np.ndarray:
        """Normalised basis phi(X), shape (..., M); it sums to one over the rules."""
        logits = self.log_firing(inputs)
        logits = logits - logits.max(axis=-1, keepdims=True)
        e = np.exp(logits)
        return e / e.sum(axis=-1, keepdims=True)
