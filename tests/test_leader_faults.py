import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mascot import DeadZone, Leader, NoFault
from mascot._compiled import actuator_eval, leader_eval

finite = st.floats(-5, 5, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(
    coeffs=st.lists(finite, max_size=4),
    amps=st.lists(finite, max_size=3),
    t=st.floats(0, 20),
)
def test_leader_derivatives_and_compiled_evaluator(coeffs, amps, t):
    freqs = np.linspace(0.5, 2.0, len(amps))
    phases = np.linspace(0.0, 1.0, len(amps))
    lead = Leader(coeffs, amps, freqs, phases)
    pos, vel, acc = lead(t)
    h = 1e-5
    np.testing.assert_allclose(vel, (lead(t + h)[0] - lead(t - h)[0]) / (2 * h), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(acc, (lead(t + h)[1] - lead(t - h)[1]) / (2 * h), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(leader_eval(t, lead.packed()), (pos, vel, acc), rtol=1e-12, atol=1e-12)


def test_leader_builders():
    np.testing.assert_allclose(Leader.sinusoid(0.2, 0.5)(np.pi / 2)[0], 0.7)
    assert Leader.constant(3.0)(10.0)[0] == 3.0
    np.testing.assert_allclose(Leader.polynomial([1, 2, 3])(2.0), (17.0, 14.0, 6.0))
    with pytest.raises(ValueError, match="frequencies: expected one per amplitude"):
        Leader([0], [1, 2], [1], [0])
    with pytest.raises(ValueError, match="amplitudes: every entry must be finite"):
        Leader.sinusoid(0.0, np.inf)


def test_dead_zone_pieces():
    dz = DeadZone(omega=1.5, b_right=0.3, b_left=0.1)
    np.testing.assert_allclose(dz([1.0, 0.3, 0.2, 0.0, -0.05, -0.1, -1.0]), [1.05, 0, 0, 0, 0, 0, -1.35])


@settings(max_examples=100, deadline=None)
@given(
    u=st.floats(-100, 100),
    omega=st.floats(0.1, 5),
    br=st.floats(0.01, 2),
    bl=st.floats(0.01, 2),
)
def test_dead_zone_decomposition_and_compiled_form(u, omega, br, bl):
    dz = DeadZone(omega, br, bl)
    linear, phi = dz.decomposition(u)
    np.testing.assert_allclose(linear + phi, dz(u))
    # Eq. (4): |phi| <= omega max(b_r, b_l).
    assert abs(phi) <= omega * max(br, bl) + 1e-12
    expected = omega * (u - br) if u >= br else (omega * (u + bl) if u <= -bl else 0.0)
    np.testing.assert_allclose(dz(u), expected, atol=1e-12)
    np.testing.assert_allclose(actuator_eval(u, *dz.pieces()), expected, atol=1e-12)


def test_no_fault_is_identity():
    np.testing.assert_array_equal(NoFault()([-2.0, 0.0, 3.0]), [-2.0, 0.0, 3.0])


@pytest.mark.parametrize(
    "kwargs, field", [({"b_left": -0.1}, "b_left"), ({"b_right": 0.0}, "b_right"), ({"omega": np.nan}, "omega")]
)
def test_dead_zone_rejects_bad_parameters(kwargs, field):
    params = dict(omega=1.5, b_right=0.3, b_left=0.1) | kwargs
    with pytest.raises(ValueError, match=f"^{field}: must"):
        DeadZone(**params)
