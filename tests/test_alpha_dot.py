"""Exact alpha-dot: the implicit solve, and the derivative against three independent checks."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import cumulative_trapezoid

import mascot
from mascot import DeadZone
from mascot._compiled import actuator_eval, solve_alpha_dot

from .helpers import evaluate

num = st.floats(-50, 50, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(
    c0=num, k=st.floats(-5, 5), beta=num, r=num, omega=st.floats(0.1, 3), br=st.floats(0.01, 1), bl=st.floats(0.01, 1)
)
def test_solve_alpha_dot_finds_a_root_and_it_is_unique_when_monotone(c0, k, beta, r, omega, br, bl):
    pieces = DeadZone(omega, br, bl).pieces()
    y, ambiguous, failed, _ = solve_alpha_dot(c0, k, beta, r, *pieces)

    def residual(yy):
        return yy - c0 - k * actuator_eval(beta * (r - yy), *pieces)

    scale = 1 + abs(c0) + abs(k * omega * beta * r) + abs(y)
    if not failed:
        assert abs(residual(y)) <= 1e-9 * scale
    if 1 + k * omega * beta > 0:
        assert not ambiguous and not failed
        # F(y) = y - c0 - k A(...) is strictly increasing: no sign change away from the root.
        grid = y + np.linspace(-1e3, 1e3, 20001) * (1 + abs(y))
        res = np.array([residual(g) for g in grid])
        crossings = np.flatnonzero(np.diff(res > 0))
        assert crossings.size <= 1


def test_ambiguous_solve_is_counted_and_takes_the_nearest_root():
    pieces = DeadZone(1.0, 0.3, 0.1).pieces()
    y, ambiguous, failed, _ = solve_alpha_dot(0.0, -2.0, 1.0, 0.0, *pieces)
    assert ambiguous and not failed
    assert y == 0.0  # the dead-band root y = c0 is the nearest to c0


def test_exact_alpha_dot_matches_numerical_derivative_of_logged_alpha(case1_fine):
    r = case1_fine
    dt = r.t[1] - r.t[0]
    fd = (r.alpha[2:] - r.alpha[:-2]) / (2 * dt)
    logged = r.alpha_dot[1:-1]
    rel = np.abs(fd - logged) / np.abs(logged).max(axis=0)
    # alpha' has kinks where u crosses a dead-zone break point; central differences are O(dt)
    # there and O(dt^2) elsewhere, so the bulk is held tight and the worst points loosely.
    assert np.all(np.median(rel, axis=0) < 1e-7), np.median(rel, axis=0)
    assert np.all(np.percentile(rel, 99, axis=0) < 1e-3), np.percentile(rel, 99, axis=0)
    assert np.all(rel.max(axis=0) < 5e-2), rel.max(axis=0)
    # And integrated: alpha(t) - alpha(0) equals the integral of the logged alpha'.
    integral = cumulative_trapezoid(r.alpha_dot, r.t, axis=0, initial=0.0)
    drift = np.abs(integral - (r.alpha - r.alpha[0])).max(axis=0) / np.abs(r.alpha).max(axis=0)
    assert np.all(drift < 1e-4), drift


def _closed_loop_states(result, times):
    idx = np.searchsorted(result.t, times)
    return result.t[idx], result.states[idx]


def test_exact_alpha_dot_matches_a_directional_finite_difference(case1_exact):
    problem, controller = mascot.case1(), mascot.paper_controller()
    for t, y in zip(*_closed_loop_states(case1_exact, [0.3, 1.0, 1.75, 5.0, 20.0]), strict=True):
        dy, sig = evaluate(problem, controller, t, y)
        h = 1e-7
        _, plus = evaluate(problem, controller, t + h, y + h * dy)
        _, minus = evaluate(problem, controller, t - h, y - h * dy)
        fd = (plus["alpha"] - minus["alpha"]) / (2 * h)
        np.testing.assert_allclose(sig["alpha_dot"], fd, rtol=1e-5, atol=1e-6 * (1 + np.abs(fd).max()))


def test_exact_alpha_dot_matches_jax_forward_mode(case1_exact):
    jax = pytest.importorskip("jax")
    jax.config.update("jax_enable_x64", True)
    jnp = jax.numpy
    problem, controller = mascot.case1(), mascot.paper_controller()
    n, m = problem.n, controller.basis.n_rules
    centres = jnp.asarray(controller.basis.centres)
    nbrs = problem.graph.neighbours
    adj, pin = problem.graph.adjacency, problem.graph.pinning
    eps1, theta, rho1 = 0.1, controller.theta, 50.0

    def alpha(t, y):
        """A plain transcription of alpha_i = N(kappa_i1) (W_i1' Phi_i1 + rho1 z_i1), eq. (25)."""
        x, v, k1 = y[:n], y[n : 2 * n], y[2 * n : 3 * n]
        w1 = y[4 * n : 4 * n + n * (m + 1)].reshape(n, m + 1)
        xd = 0.2 + 0.5 * jnp.sin(t)
        xd1 = 0.5 * jnp.cos(t)
        out = []
        for i in range(n):
            z1 = sum(adj[i, j] * (x[i] - x[j]) for j in nbrs[i]) + pin[i] * (x[i] - xd)
            X = jnp.stack([x[i], v[i], *[x[j] for j in nbrs[i]], xd])
            phi = jax.nn.softmax(-0.5 * jnp.sum((X[None, :] - centres[:, None]) ** 2, axis=1))
            Phi = jnp.concatenate([phi, jnp.array([eps1 * jnp.tanh(eps1 * z1 / theta) - xd1])])
            out.append(k1[i] ** 2 * jnp.cos(k1[i]) * (w1[i] @ Phi + rho1 * z1))
        return jnp.stack(out)

    for t, y in zip(*_closed_loop_states(case1_exact, [0.2, 0.9, 1.5, 3.0, 25.0]), strict=True):
        dy, sig = evaluate(problem, controller, t, y)
        value, tangent = jax.jvp(alpha, (jnp.float64(t), jnp.asarray(y)), (jnp.float64(1.0), jnp.asarray(dy)))
        np.testing.assert_allclose(np.asarray(value), sig["alpha"], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.asarray(tangent), sig["alpha_dot"], rtol=1e-9, atol=1e-9)
