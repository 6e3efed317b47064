"""Meta-tests of the public API: every argument documented, unknown keywords rejected."""

import inspect
import re

import pytest

import mascot
from mascot import analysis, plotting

PUBLIC = (
    [getattr(mascot, name) for name in mascot.__all__]
    + [getattr(analysis, name) for name in analysis.__all__]
    + [getattr(plotting, name) for name in ("paper_figures", "plot_signal")]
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
