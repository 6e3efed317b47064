import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mascot import ExpSquaredCos, GaussianFuzzyBasis, KappaCosSqrt, KappaSquaredCos, KappaSquaredSin, nussbaum

BASIS = GaussianFuzzyBasis(centres=(2.5, 1.5, 0.5, -0.5, -1.5, -2.5), widths=1.0)


@settings(max_examples=100, deadline=None)
@given(arrays(np.float64, st.integers(1, 8), elements=st.floats(-1e4, 1e4)))
def test_basis_is_a_partition_of_unity_everywhere(x):
    phi = BASIS(x)
    assert np.all(np.isfinite(phi)) and np.all(phi >= 0)
    np.testing.assert_allclose(phi.sum(), 1.0, rtol=1e-12)


def test_basis_matches_the_naive_ratio_near_the_centres():
    x = np.array([0.3, -0.2, 0.1, 0.2])
    mu = np.exp(-0.5 * (x[None, :] - BASIS.centres[:, None]) ** 2).prod(axis=1)
    np.testing.assert_allclose(BASIS(x), mu / mu.sum(), rtol=1e-12)
    np.testing.assert_allclose(BASIS.firing_strengths(x), mu, rtol=1e-12)


def test_basis_stays_finite_where_the_naive_ratio_is_nan():
    x = np.full(5, 60.0)
    with np.errstate(invalid="ignore", under="ignore"):
        naive = BASIS.firing_strengths(x)
        assert np.isnan(naive / naive.sum()).all()
    phi = BASIS(x)
    # Far to the right the rule with the largest centre wins.
    np.testing.assert_allclose(phi, [1, 0, 0, 0, 0, 0], atol=1e-12)


def test_basis_rejects_bad_widths():
    with pytest.raises(ValueError, match="widths: every entry must be > 0"):
        GaussianFuzzyBasis([0.0, 1.0], [1.0, -1.0])
    with pytest.raises(ValueError, match="widths: expected a scalar or shape"):
        GaussianFuzzyBasis([0.0, 1.0], [1.0, 1.0, 1.0])


FUNCTIONS = [KappaSquaredCos(), KappaSquaredSin(), ExpSquaredCos(), KappaCosSqrt()]


@pytest.mark.parametrize("func", FUNCTIONS, ids=lambda f: type(f).__name__)
def test_nussbaum_property(func):
    """(1/s) int_0^s N swings to ever larger positive and negative values (Definition 1)."""
    s_max = {"ExpSquaredCos": 12.0, "KappaCosSqrt": 4.0e4}.get(type(func).__name__, 400.0)
    s = np.linspace(1e-6, s_max, 2_000_001)
    n = func(s)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (n[1:] + n[:-1]) * np.diff(s))])
    mean = integral / s
    # Running sup and inf over growing windows: both must keep growing in magnitude.
    checkpoints = np.searchsorted(s, s_max * np.array([0.25, 0.5, 1.0]))
    sups = [mean[:k].max() for k in checkpoints]
    infs = [mean[:k].min() for k in checkpoints]
    assert sups[0] > 0 and infs[0] < 0
    assert sups[0] < sups[1] < sups[2]
    assert infs[0] > infs[1] > infs[2]


@pytest.mark.parametrize("func", FUNCTIONS, ids=lambda f: type(f).__name__)
def test_nussbaum_derivative_and_compiled_form(func):
    k = np.linspace(-3, 3, 61) + 0.013
    h = 1e-6
    np.testing.assert_allclose(func.derivative(k), (func(k + h) - func(k - h)) / (2 * h), rtol=1e-5, atol=1e-5)
    compiled = np.array([type(func).compiled(kk, func.parameter) for kk in k])
    np.testing.assert_allclose(compiled[:, 0], func(k), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(compiled[:, 1], func.derivative(k), rtol=1e-13, atol=1e-13)


def test_nussbaum_by_name():
    assert isinstance(nussbaum("kappa2sin"), KappaSquaredSin)
    with pytest.raises(ValueError, match="nussbaum: unknown function 'bogus'"):
        nussbaum("bogus")
