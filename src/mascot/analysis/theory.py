"""Quantities of the paper's stability result, eq. (48) and (53)."""

from __future__ import annotations

import numpy as np

from ..control.scheme1 import Scheme1
from ..problem.graph import Graph

__all__ = ["h_spectrum", "lambda_min_h", "lambda_max_h_inv", "sigma", "ultimate_bound", "theory_summary"]


def h_spectrum(graph: Graph) -> np.ndarray:
    """Eigenvalues of H = L + B, sorted by real part.

    Parameters
    ----------
    graph : Graph
        The communication graph.
    """
    eig = np.linalg.eigvals(graph.H)
    return eig[np.argsort(eig.real)]


def lambda_min_h(graph: Graph) -> float:
    """lambda_min(H): the smallest real part of H's eigenvalues (H is not symmetric for a digraph).

    Parameters
    ----------
    graph : Graph
        The communication graph.
    """
    return float(h_spectrum(graph).real.min())


def lambda_max_h_inv(graph: Graph) -> float:
    """lambda_max(H^-1): the largest real part of the eigenvalues of H^-1.

    Parameters
    ----------
    graph : Graph
        The communication graph.
    """
    return float(np.linalg.eigvals(np.linalg.inv(graph.H)).real.max())


def sigma(graph: Graph, controller: Scheme1) -> float:
    """Eq. (48): min_i {2 rho_i1 / lambda_max(H^-1), 2 rho_i2, gamma_i1 eta_i1, gamma_i2 eta_i2}.

    Parameters
    ----------
    graph : Graph
        The communication graph.
    controller : Scheme1
        Supplies the design gains.
    """
    g = controller.gains(graph.n)
    lam = lambda_max_h_inv(graph)
    candidates = np.concatenate([2 * g["rho1"] / lam, 2 * g["rho2"], g["gamma1"] * g["eta1"], g["gamma2"] * g["eta2"]])
    return float(candidates.min())


def ultimate_bound(graph: Graph, controller: Scheme1, d0: float) -> float:
    """Eq. (53): lim |x_i - x_d| <= sqrt(2 d0 / (lambda_min(H) sigma)) for the constant d0 of (47).

    Parameters
    ----------
    graph : Graph
        The communication graph.
    controller : Scheme1
        Supplies the design gains.
    d0 : float
        The constant of eq. (47), >= 0.
    """
    if not np.isfinite(d0) or d0 < 0:
        raise ValueError(f"d0: must be finite and >= 0, got {d0}")
    return float(np.sqrt(2 * d0 / (lambda_min_h(graph) * sigma(graph, controller))))


def theory_summary(graph: Graph, controller: Scheme1) -> dict:
    """H's spectrum, lambda_min(H), lambda_max(H^-1) and sigma, as plain values for JSON.

    Parameters
    ----------
    graph : Graph
        The communication graph.
    controller : Scheme1
        Supplies the design gains.
    """
    spec = h_spectrum(graph)
    return {
        "H_eigenvalues_real": spec.real.tolist(),
        "H_eigenvalues_imag": spec.imag.tolist(),
        "lambda_min_H": lambda_min_h(graph),
        "lambda_max_H_inv": lambda_max_h_inv(graph),
        "sigma": sigma(graph, controller),
    }
