"""Compiled plants: portable plant functions go to a disk-cached module, others stay in memory."""

import dataclasses
import math

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import mascot
from mascot.control.scheme1 import scheme1_kernel
from mascot.simulation import _plant

SCALE = 2.0


def portable(x, v):
    return np.sin(x) * math.cos(0.0) + abs(0.0)


def uses_module_global(x, v):
    return SCALE * x


def test_portable_source_accepts_numpy_math_and_builtins_only():
    text = _plant._portable_source(portable, "plant_f")
    assert text is not None and "def plant_f(x, v)" in text and "import math as math" in text
    assert _plant._portable_source(uses_module_global, "plant_f") is None
    offset = 1.0
    assert _plant._portable_source(lambda x, v: x + offset, "plant_f") is None
    assert _plant._portable_source(np.sin, "plant_f") is None


def _problem(f):
    agents = mascot.Agents(x0=[0.1, 0.2], v0=0.0, a1=1.0, a2=1.0, f=f)
    return mascot.Problem(agents, mascot.Graph.chain(2), mascot.Leader.constant(0.3))


@pytest.mark.slow
def test_disk_cache_and_in_memory_paths_give_the_same_trajectory(tmp_path, monkeypatch):
    monkeypatch.setenv("MASCOT_CACHE_DIR", str(tmp_path))

    def damped(x, v):
        return -0.5 * x

    scale = -0.5

    def damped_closure(x, v):
        return scale * x

    a = mascot.simulate(_problem(damped), mascot.paper_controller(), t1=3.0)
    b = mascot.simulate(_problem(damped_closure), mascot.paper_controller(), t1=3.0)
    assert a.stats["cached_on_disk"] and not b.stats["cached_on_disk"]
    generated = list(tmp_path.glob("mascot_plant_*.py"))
    text = generated[0].read_text()
    assert len(generated) == 1 and "def plant_f(x, v)" in text
    # On disk, the element-wise f is evaluated follower by follower; the same numbers either way.
    assert "fx[i] = plant_f_at(x[i], v[i], i)" in text
    assert np.array_equal(a.states, b.states)


def _at(source_func, name="plant_f"):
    text = _plant._portable_source(source_func, name)
    return None if text is None else _plant.elementwise_source(text, f"{name}_at")


def elementwise(x, v):
    """A docstring is allowed."""
    return 0.3 * np.sin(x) * np.cos(v) - abs(x) ** 2 + np.maximum(x, 0.1) / 2


def reduces(x, v):
    return x - np.mean(x)


def indexes(x, v):
    return x[0] + v


def two_statements(x, v):
    y = 2 * x
    return y


def keywords(x, v):
    return np.clip(x, a_min=0.0, a_max=1.0)


def test_only_element_wise_plant_functions_are_evaluated_per_follower():
    found = _at(elementwise)
    assert found is not None and found[1] == () and "def plant_f_at(x, v, _agent)" in found[0]
    zero = _at(mascot.problem.agents.zero_drift, "plant_g")
    assert zero is not None and "return 0.0" in zero[0]
    for func in (reduces, indexes, two_statements, keywords):
        assert _at(func) is None, func.__name__
    drag = mascot.problem.compile_expression("-v/21 - k*v**3/21", ("x", "v"), {"k": [0.3, 0.25, 0.35]}, n=3)
    text, lengths = _at(drag)
    assert lengths == (3,) and "(0.3, 0.25, 0.35)[_agent]" in text


@settings(max_examples=25, deadline=None)
@given(
    x=arrays(np.float64, 3, elements=st.floats(-5, 5)),
    v=arrays(np.float64, 3, elements=st.floats(-5, 5)),
)
def test_the_per_follower_function_equals_the_array_function(x, v):
    drag = mascot.problem.compile_expression("-v/21 - k*v**3/21 + exp(-x)", ("x", "v"), {"k": [0.3, 0.25, 0.35]}, n=3)
    namespace = {"njit": lambda **kw: lambda f: f, "CACHE": False}
    exec(_at(drag)[0], namespace)
    per_follower = np.array([namespace["plant_f_at"](x[i], v[i], i) for i in range(3)])
    expected = drag.py_func(x, v) if hasattr(drag, "py_func") else drag(x, v)
    # In NumPy a scalar and an array exp may differ in the last bit (SIMD loops); compiled, they agree.
    np.testing.assert_allclose(per_follower, expected, rtol=1e-15, atol=1e-300)


# Inlined as the generated module inlines a kernel (a call passing env.nussbaum would not cache).
scheme1_inline = numba.njit(inline="always")(scheme1_kernel.py_func)


@numba.njit
def allocating_kernel(t, yc, plant, env, q, dyc, u, sig, counters):
    held = np.empty(1)  # an array allocated per call: only the reference-counted rhs can compile it
    held[0] = t
    scheme1_inline(held[0], yc, plant, env, q, dyc, u, sig, counters)


class AllocatingScheme1(mascot.Scheme1):
    kernel = allocating_kernel


def _build(problem, controller):
    before = set(_plant._LOADED)
    result = mascot.simulate(problem, controller, t1=2.0)
    (new,) = [_plant._LOADED[key] for key in set(_plant._LOADED) - before]
    return result, new


@pytest.mark.slow
def test_rhs_is_lean_where_it_can_be_and_counted_where_it_allocates(tmp_path, monkeypatch):
    monkeypatch.setenv("MASCOT_CACHE_DIR", str(tmp_path))

    def damped(x, v):
        return -0.5 * x

    def damped_mean(x, v):
        return -0.5 * x + 0.0 * np.mean(x)  # not element-wise: the array function returns a new array

    lean, lean_kernels = _build(_problem(damped), mascot.paper_controller())
    paper = mascot.paper_controller()
    fields = {field.name: getattr(paper, field.name) for field in dataclasses.fields(paper)}
    counted, counted_kernels = _build(_problem(damped), AllocatingScheme1(**fields))
    array_f, array_kernels = _build(_problem(damped_mean), mascot.paper_controller())
    assert lean_kernels.lean and not counted_kernels.lean and not array_kernels.lean
    assert lean.stats["lean_rhs"] and not counted.stats["lean_rhs"]
    # The same arithmetic with and without reference counting: the same numbers.
    assert np.array_equal(lean.states, counted.states) and np.array_equal(lean.states, array_f.states)


def test_the_paper_cases_and_shipped_scenarios_run_the_lean_right_hand_side():
    from mascot.scenario import builtin_scenario

    runs = [
        (mascot.case1(), mascot.paper_controller("exact"), None),
        (mascot.case2(), mascot.Scheme2.published(), None),
    ]
    for name in ("case1-per-agent-faults", "case1-digital"):
        scenario = builtin_scenario(name)
        runs.append((scenario.problem, scenario.controller, scenario.implementation))
    for problem, controller, implementation in runs:
        result = mascot.simulate(problem, controller, t1=0.05, implementation=implementation)
        assert result.stats["lean_rhs"], problem.name


def test_a_generated_module_is_written_once_so_its_compile_cache_stays_valid(tmp_path):
    """numba stamps its cache entries with the source file's mtime: a second process writing the
    same module again must leave the file (and so what the first one compiled) alone."""
    import os

    path = tmp_path / "mascot_plant_x.py"
    _plant._write_once(path, "A = 1\n")
    os.utime(path, ns=(1_000_000_000, 1_000_000_000))
    _plant._write_once(path, "A = 1\n")  # what a concurrent process does with the same text
    assert path.stat().st_mtime_ns == 1_000_000_000 and path.read_text() == "A = 1\n"
    _plant._write_once(path, "A = 2\n")  # a different text replaces the file
    assert path.read_text() == "A = 2\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mascot_plant_x.py"]  # no temporary left
