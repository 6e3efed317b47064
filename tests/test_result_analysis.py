import json

import numpy as np
import pytest
import xarray as xr

import mascot
from mascot.analysis import (
    control_energy,
    iae,
    ise,
    itae,
    lambda_max_h_inv,
    lambda_min_h,
    max_error_after,
    rms_last_third,
    settling_time,
    sigma,
    theory_summary,
    tracking_metrics,
    ultimate_bound,
)
from mascot.cases import paper_graph


def test_signals_are_named_and_consistent(case1_exact):
    r = case1_exact
    assert r.x.shape == (r.t.size, 4)
    np.testing.assert_allclose(r.dx, r.x - r.x_d)
    np.testing.assert_allclose(r.z2, r.v - r.alpha)
    np.testing.assert_allclose(r.N1, r.kappa1**2 * np.cos(r.kappa1))
    np.testing.assert_allclose(r.uF, mascot.DeadZone(1.5, 0.3, 0.1)(r.u))
    np.testing.assert_allclose(r.x_d[:, 0], 0.2 + 0.5 * np.sin(r.t))
    assert r["u"] is r.signals["u"]
    with pytest.raises(KeyError, match="signal: unknown name 'y'"):
        r["y"]


def test_xarray_netcdf_and_csv_exports(case1_exact, tmp_path):
    ds = case1_exact.to_xarray()
    assert ds["x"].dims == ("time", "agent") and ds.sizes["agent"] == 4
    assert ds.attrs["problem"] == "case1" and ds.attrs["status"] == "success"
    assert ds["u"].attrs["long_name"].startswith("control input")
    path = case1_exact.to_netcdf(tmp_path / "r.nc")
    back = xr.open_dataset(path)
    np.testing.assert_array_equal(back["x"].values, case1_exact.x)
    assert back.attrs["stats_steps"] == case1_exact.stats["steps"]
    back.close()
    csv = case1_exact.to_csv(tmp_path / "r.csv")
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:3] == ["time", "agent", "x"]


def test_metrics_on_known_signals():
    t = np.linspace(0.0, 3.0, 3001)
    e = np.stack([np.ones_like(t), np.where(t < 1.0, 1.0, 0.0)], axis=1)
    np.testing.assert_allclose(iae(t, e), [3.0, 1.0], atol=1e-3)
    np.testing.assert_allclose(ise(t, e), [3.0, 1.0], atol=1e-3)
    np.testing.assert_allclose(itae(t, e), [4.5, 0.5], atol=1e-3)
    np.testing.assert_allclose(max_error_after(t, e, t_start=2.0), [1.0, 0.0])
    np.testing.assert_allclose(rms_last_third(t, e), [1.0, 0.0])
    st = settling_time(t, e, band=0.5)
    assert np.isnan(st[0]) and st[1] == pytest.approx(1.0, abs=1e-3)
    np.testing.assert_allclose(control_energy(t, 2 * e[:, 0]), [12.0], atol=1e-3)
    with pytest.raises(ValueError, match=r"dx: expected shape \(T,\) or \(T, n\)"):
        iae(t, e[:10])


def test_tracking_metrics_is_json_ready(case1_exact):
    m = tracking_metrics(case1_exact)
    assert len(m["agents"]) == 4 and m["status"] == "success"
    assert m["overall"]["max_abs_dx_after_10s"] == max(a["max_abs_dx_after_10s"] for a in m["agents"])
    json.dumps(m)


def test_theory_quantities_of_the_paper_graph():
    g, c = paper_graph(), mascot.paper_controller()
    assert lambda_min_h(g) == pytest.approx(1.0)
    assert lambda_max_h_inv(g) == pytest.approx(1.0)
    # min{2*50/1, 2*10, 10*20, 10*20} = 20.
    assert sigma(g, c) == pytest.approx(20.0)
    assert ultimate_bound(g, c, d0=0.1) == pytest.approx(np.sqrt(0.2 / 20.0))
    assert theory_summary(g, c)["H_eigenvalues_real"] == pytest.approx([1, 1, 1, 1])
    with pytest.raises(ValueError, match="d0: must be finite and >= 0"):
        ultimate_bound(g, c, d0=-1.0)
