"""Meta-tests of the public API: every argument documented, unknown keywords rejected."""

import inspect
import re

import pytest

import mascot
from mascot import analysis, plotting, simulation

PUBLIC = (
    [getattr(mascot, name) for name in mascot.__all__]
    + [getattr(analysis, name) for name in analysis.__all__]
    + [getattr(plotting, name) for name in ("paper_figures", "plot_signal")]
    + [getattr(simulation, name) for name in ("solve", "solve_batch")]
)


def _documented(obj) -> str:
    doc = inspect.getdoc(obj) or ""
    if inspect.isclass(obj):
        doc += inspect.getdoc(obj.__init__) or ""
    return doc


@pytest.mark.parametrize("obj", [o for o in PUBLIC if callable(o)], ids=lambda o: getattr(o, "__name__", str(o)))
def test_every_public_argument_is_documented(obj):
    doc = _documented(obj)
    assert doc, f"{obj} has no docstring"
    try:
        params = inspect.signature(obj).parameters
    except (TypeError, ValueError):
        return
    for name in params:
        if name in ("self", "args", "kwargs") or name.startswith("_"):
            continue
        assert re.search(rf"\b{name}\b", doc), f"{obj.__name__}: argument {name!r} is not documented"


def test_unknown_keywords_are_rejected():
    with pytest.raises(TypeError, match="unexpected keyword argument 'rtol'"):
        mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=1.0, rtol=1e-3)
    with pytest.raises(TypeError, match="unexpected keyword argument 'rho'"):
        mascot.Scheme1(basis=mascot.GaussianFuzzyBasis([0.0]), rho=1.0)


def test_signal_units_is_a_read_only_table_that_prints_iterates_and_serialises():
    import json

    from mascot.simulation import SIGNAL_UNITS

    assert SIGNAL_UNITS["u"] == ("control input u_i", "") and "kappa1" in SIGNAL_UNITS  # a scheme's signal
    assert len(list(SIGNAL_UNITS.values())) == len(SIGNAL_UNITS) > 6
    assert repr(SIGNAL_UNITS).startswith("{'x': ('position x_i', '')")
    assert json.loads(json.dumps(SIGNAL_UNITS))["u"] == ["control input u_i", ""]
    assert json.loads(json.dumps(SIGNAL_UNITS, indent=1)) == json.loads(json.dumps(dict(SIGNAL_UNITS)))
    with pytest.raises(TypeError, match="SIGNAL_UNITS is read-only"):
        SIGNAL_UNITS["u"] = ("input", "N")
    with pytest.raises(TypeError, match="SIGNAL_UNITS is read-only"):
        SIGNAL_UNITS.update(u=("input", "N"))


def test_public_helpers_that_no_other_default_test_calls(tmp_path):
    """Each public function of the package is called in the default tier; these here, briefly."""
    from pathlib import Path

    import numpy as np

    from mascot import cases, problem
    from mascot.analysis import describe_metric, h_spectrum
    from mascot.scenario import builtin_scenario
    from mascot.testing.reference import reference_alpha
    from mascot.tuning import load_tuning

    mixed = cases.case2_mixed()
    assert mixed.agents.a2[0] < 0 and mixed.agents.a1[2] < 0  # a_12 < 0, a_31 < 0
    dz = cases.paper_dead_zone()
    assert (dz.omega, dz.b_right, dz.b_left) == (1.5, 0.3, 0.1)
    assert np.all(problem.zero_disturbance(np.linspace(0.0, 1.0, 3)) == 0.0)
    assert describe_metric("max_abs_dx_after_10s").startswith("max |x_i - x_d| for t >= 10 s")
    assert describe_metric("no such") == "no such"
    # Case 1's H = L + B is lower triangular: its eigenvalues are its diagonal.
    case1 = mascot.case1()
    spectrum = h_spectrum(case1.graph)
    assert np.allclose(np.sort(spectrum.real), np.sort(np.diag(case1.graph.H)))
    shipped = Path(mascot.__file__).parent / "scenarios" / "tune-case1-bounded.toml"
    assert load_tuning(shipped).evaluation.runs >= 1
    controller = mascot.paper_controller()
    y0 = mascot.simulation._engine.initial_state(case1, controller)
    assert reference_alpha(case1, controller, 0.0, y0).shape == (4,)
    scenario = mascot.with_overrides(builtin_scenario("case1"), simulation__t1=0.2)
    report = mascot.run_scenario(scenario, tmp_path, progress=False)
    assert report["status"] == "success" and (tmp_path / "metrics.json").exists()
