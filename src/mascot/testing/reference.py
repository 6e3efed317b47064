"""An independent, deliberately plain transcription of Scheme 1, eq. (12)-(42).

It shares no numerical code with the compiled simulator: agents are a Python loop, the fuzzy
inputs are built as explicit vectors, d phi / d X is an explicit Jacobian, the dead-zone root of
exact alpha-dot is found piece by piece, and ``scipy.integrate.solve_ivp`` integrates it. It is
slow on purpose (it is the baseline of ``bench/case1.py``) and is used by the tests to check the
compiled trajectories.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..control.scheme1 import Scheme1
from ..problem.faults import DeadZone, NoFault
from ..problem.problem import Problem

__all__ = ["reference_alpha", "reference_simulate", "ReferenceModel"]


def _nussbaum(key: str, k: float) -> tuple[float, float]:
    # Only the paper's function is transcribed here; others are checked by their own tests.
    if key != "kappa2cos":
        raise NotImplementedError("the reference transcribes only N(k) = k^2 cos k")
    return k * k * np.cos(k), 2 * k * np.cos(k) - k * k * np.sin(k)


class ReferenceModel:
    """Closed-loop right-hand side of Scheme 1 written agent by agent."""

    def __init__(self, problem: Problem, controller: Scheme1):
        self.problem = problem
        self.c = controller
        self.n = problem.n
        self.m = controller.basis.n_rules
        self.centres = np.asarray(controller.basis.centres)
        self.widths = np.asarray(controller.basis.widths)
        self.gain = controller.gains(self.n)
        self.adj = problem.graph.adjacency
        self.pin = problem.graph.pinning
        self.nbrs = [list(np.flatnonzero(self.adj[i] > 0)) for i in range(self.n)]
        act = problem.actuator
        if not isinstance(act, (DeadZone, NoFault)) or act.time_varying:
            raise NotImplementedError("the reference transcribes the constant dead-zone and the fault-free actuator")
        self.act = act

    # --- pieces -------------------------------------------------------------------------
    def fuzzy(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """phi(X) and its Jacobian d phi / d X (shape (M, K))."""
        # log mu_l(X_k) for every rule and input, then a log-sum-exp normalisation.
        logmu = -0.5 * ((X[None, :] - self.centres[:, None]) / self.widths[:, None]) ** 2
        score = logmu.sum(axis=1)
        phi = np.exp(score - score.max())
        phi /= phi.sum()
        dscore = -(X[None, :] - self.centres[:, None]) / self.widths[:, None] ** 2  # (M, K)
        jac = phi[:, None] * (dscore - phi @ dscore)
        return phi, jac

    def apply_actuator(self, u: float) -> float:
        if isinstance(self.act, NoFault):
            return u
        w, br, bl = self.act.omega, self.act.b_right, self.act.b_left
        if u >= br:
            return w * (u - br)
        if u <= -bl:
            return w * (u + bl)
        return 0.0

    def solve_alpha_dot(self, c0: float, k: float, beta: float, r: float) -> float:
        """Root of y = c0 + k A(beta (r - y)), piece by piece, nearest to c0."""
        if isinstance(self.act, NoFault):
            return (c0 + k * beta * r) / (1 + k * beta)
        w, br, bl = self.act.omega, self.act.b_right, self.act.b_left
        roots = []
        y = c0  # inside the dead band uF = 0
        if -bl < beta * (r - y) < br:
            roots.append(y)
        if 1 + k * w * beta != 0:
            y = (c0 + k * w * (beta * r - br)) / (1 + k * w * beta)  # right piece
            if beta * (r - y) >= br - 1e-12:
                roots.append(y)
            y = (c0 + k * w * (beta * r + bl)) / (1 + k * w * beta)  # left piece
            if beta * (r - y) <= -bl + 1e-12:
                roots.append(y)
        if not roots:
            raise RuntimeError("reference: no root for alpha-dot")
        return min(roots, key=lambda root: abs(root - c0))

    def unpack(self, y: np.ndarray):
        n, m1 = self.n, self.m + 1
        x, v, k1, k2 = y[:n], y[n : 2 * n], y[2 * n : 3 * n], y[3 * n : 4 * n]
        w1 = y[4 * n : 4 * n + n * m1].reshape(n, m1)
        w2 = y[4 * n + n * m1 : 4 * n + 2 * n * m1].reshape(n, m1)
        return x, v, k1, k2, w1, w2

    def __call__(self, t: float, y: np.ndarray, log: dict | None = None) -> np.ndarray:
        ag = self.problem.agents
        c = self.c
        n, m = self.n, self.m
        x, v, k1, k2, w1, w2 = self.unpack(y)
        xd, xd1, xd2 = (float(q) for q in self.problem.leader(t))
        fx = np.broadcast_to(ag.f(x, v), (n,))
        gx = np.broadcast_to(ag.g(x, v), (n,))
        d1 = np.broadcast_to(ag.delta1(t), (n,))
        d2 = np.broadcast_to(ag.delta2(t), (n,))
        xdot = ag.a1 * v + fx + d1
        dy = np.zeros_like(y)
        dy[:n] = xdot
        dw1 = np.zeros((n, m + 1))
        dw2 = np.zeros((n, m + 1))
        for i in range(n):
            g = {key: val[i] for key, val in self.gain.items()}
            nb = self.nbrs[i]
            z1 = sum(self.adj[i, j] * (x[i] - x[j]) for j in nb) + self.pin[i] * (x[i] - xd)
            z1dot = sum(self.adj[i, j] * (xdot[i] - xdot[j]) for j in nb) + self.pin[i] * (xdot[i] - xd1)
            X = np.array([x[i], v[i], *[x[j] for j in nb], xd])
            phi, jac = self.fuzzy(X)
            Phi1 = np.append(phi, g["eps1"] * np.tanh(g["eps1"] * z1 / c.theta) - xd1)
            s1 = w1[i] @ Phi1 + g["rho1"] * z1
            N1, dN1 = _nussbaum(c.nussbaum.key, k1[i])
            alpha = N1 * s1
            z2 = v[i] - alpha
            Phi2 = np.append(phi, g["eps2"] * np.tanh(g["eps2"] * z2 / c.theta))
            dw1[i] = g["gamma1"] * (Phi1 * z1 - g["eta1"] * w1[i])
            k1dot = z1 * s1
            r = w2[i] @ Phi2 + 0.5 * z2 + g["rho2"] * z2
            N2, _ = _nussbaum(c.nussbaum.key, k2[i])
            if c.alpha_dot != "exact":
                raise NotImplementedError("the reference transcribes exact alpha-dot only")
            # Input derivative without v_i' (column 1 of the Jacobian carries v_i).
            Xdot = np.array([xdot[i], 0.0, *[xdot[j] for j in nb], xd1])
            dphi = jac @ Xdot
            dlast = g["eps1"] ** 2 / c.theta / np.cosh(g["eps1"] * z1 / c.theta) ** 2 * z1dot - xd2
            ds1 = dw1[i] @ Phi1 + w1[i, :m] @ dphi + w1[i, m] * dlast + g["rho1"] * z1dot
            p = dN1 * k1dot * s1 + N1 * ds1
            q = N1 * (w1[i, :m] @ jac[:, 1])
            alpha_dot = self.solve_alpha_dot(p + q * (gx[i] + d2[i]), q * ag.a2[i], N2, r)
            s2 = r - alpha_dot
            u = N2 * s2
            uF = self.apply_actuator(u)
            dy[n + i] = ag.a2[i] * uF + gx[i] + d2[i]
            dy[2 * n + i] = k1dot
            dy[3 * n + i] = z2 * s2
            dw2[i] = g["gamma2"] * (Phi2 * z2 - g["eta2"] * w2[i])
            if log is not None:
                log.setdefault("alpha", []).append(alpha)
                log.setdefault("alpha_dot", []).append(alpha_dot)
                log.setdefault("u", []).append(u)
        m1 = m + 1
        dy[4 * n : 4 * n + n * m1] = dw1.ravel()
        dy[4 * n + n * m1 :] = dw2.ravel()
        return dy

    def initial_state(self) -> np.ndarray:
        k1, k2, w1, w2 = self.c.initial_adaptive_state(self.n)
        ag = self.problem.agents
        return np.concatenate([ag.x0, ag.v0, k1, k2, w1.ravel(), w2.ravel()])


def reference_alpha(problem: Problem, controller: Scheme1, t: float, y: np.ndarray) -> np.ndarray:
    """alpha_i of every agent at (t, y), from the reference transcription."""
    log: dict = {}
    ReferenceModel(problem, controller)(t, np.asarray(y, dtype=float), log)
    return np.array(log["alpha"])


def reference_simulate(
    problem: Problem,
    controller: Scheme1,
    t1: float,
    t_eval=None,
    method: str = "RK45",
    rtol: float = 1e-6,
    atol: float = 1e-9,
):
    """Integrate the reference transcription with ``scipy.integrate.solve_ivp``."""
    model = ReferenceModel(problem, controller)
    return solve_ivp(model, (0.0, t1), model.initial_state(), method=method, rtol=rtol, atol=atol, t_eval=t_eval)
