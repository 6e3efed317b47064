"""Bad input gets a clear error naming the field, raised where the input enters."""

import numpy as np
import pytest

import mascot
from mascot import Agents, Graph, Leader, Problem, Scheme1, SolverOptions


def agents(**kw):
    base = dict(x0=[0.1, 0.2], v0=0.0, a1=1.0, a2=1.0)
    return Agents(**(base | kw))


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(a2=[1.0, 0.0]), r"^a2: input gains must be nonzero \(agent\(s\) 2"),
        (dict(a1=0.0), r"^a1: input gains must be nonzero"),
        (dict(a1=[1.0, np.nan]), r"^a1: every entry must be finite"),
        (dict(v0=[0.0, 0.0, 0.0]), r"^v0: expected a scalar or one value per agent \(2\)"),
        (dict(x0=[[0.1, 0.2], [0.3, 0.4]]), r"^x0: expected a scalar or one value per agent"),
        (dict(f=lambda x, v: np.zeros(3)), r"^f: must return a scalar or shape \(2,\)"),
        (dict(g=lambda x, v: x / 0.0), r"^g: returned a non-finite value"),
        (dict(delta1=lambda t: undefined_name), r"^delta1: calling it at the initial state failed"),  # noqa: F821
        (dict(f="x*exp(x)"), r"^f: expected a callable"),
    ],
)
def test_agents_errors(kw, match):
    with np.errstate(divide="ignore", invalid="ignore"):
        with pytest.raises((ValueError, TypeError), match=match):
            agents(**kw)


def test_agents_type_errors_name_the_field():
    with pytest.raises(TypeError, match=r"^a1: expected numbers"):
        agents(a1="one")


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(rho1=-1.0), r"^rho1: every entry must be > 0"),
        (dict(gamma2=[1.0, 0.0]), r"^gamma2: every entry must be > 0"),
        (dict(theta=0.0), r"^theta: must be > 0"),
        (dict(tau=np.inf), r"^tau: must be finite"),
        (dict(alpha_dot="implicit"), r"^alpha_dot: unknown option 'implicit'; choose one of 'exact', 'filtered'"),
        (dict(basis=[1, 2]), r"^basis: expected a GaussianFuzzyBasis"),
        (dict(nussbaum=np.cos), r"^nussbaum: expected a Nussbaum function"),
        (dict(w1_0=[np.nan]), r"^w1_0: every entry must be finite"),
    ],
)
def test_controller_errors(kw, match):
    base = dict(basis=mascot.GaussianFuzzyBasis([0.0, 1.0]))
    with pytest.raises((ValueError, TypeError), match=match):
        Scheme1(**(base | kw))


def test_per_agent_gain_of_the_wrong_length_is_reported_at_simulate():
    controller = Scheme1(basis=mascot.GaussianFuzzyBasis([0.0, 1.0]), rho1=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"^rho1: expected a scalar or one value per agent \(4\)"):
        mascot.simulate(mascot.case1(), controller, t1=1.0)
    controller = Scheme1(basis=mascot.GaussianFuzzyBasis([0.0, 1.0]), w1_0=[1.0, 2.0])
    with pytest.raises(ValueError, match=r"^w1_0: expected a scalar, shape \(3,\)"):
        mascot.simulate(mascot.case1(), controller, t1=1.0)


def test_problem_errors():
    with pytest.raises(ValueError, match=r"^graph: has 3 followers but agents has 2"):
        Problem(agents(), Graph.chain(3), Leader.constant(0.0))
    with pytest.raises(TypeError, match=r"^leader: expected a Leader"):
        Problem(agents(), Graph.chain(2), lambda t: 0.0)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(t1=0.0), r"^t1: must be greater than t0"),
        (dict(t1=np.nan), r"^t1: must be finite"),
        (dict(t1=1.0, saveat=[0.0, 2.0]), r"^saveat: times must increase strictly and lie in"),
        (dict(t1=1.0, saveat=-0.1), r"^saveat: must be > 0"),
        (dict(t1=1.0, solver="RK45"), r"^solver: expected SolverOptions"),
    ],
)
def test_simulate_errors(kw, match):
    with pytest.raises((ValueError, TypeError), match=match):
        mascot.simulate(mascot.case1(), mascot.paper_controller(), **kw)


def test_solver_option_errors():
    with pytest.raises(ValueError, match=r"^method: unknown option 'Euler'"):
        SolverOptions(method="Euler")
    with pytest.raises(ValueError, match=r"^step_control: unknown option 'PID'; choose one of 'I', 'PI'"):
        SolverOptions(step_control="PID")
    with pytest.raises(ValueError, match=r"^rtol: must be > 0"):
        SolverOptions(rtol=0.0)
    with pytest.raises(ValueError, match=r"^max_steps: expected an integer in \[0, 2\^63 - 1\]"):
        SolverOptions(max_steps=-1)


def test_plant_function_that_numba_cannot_compile_is_reported():
    import numba  # noqa: F401

    class Opaque:
        def __call__(self, x):
            return x

    opaque = Opaque()

    def f(x, v):
        return opaque(x)  # a Python object numba cannot type

    problem = Problem(agents(f=f), Graph.chain(2), Leader.constant(0.0))
    with pytest.raises(
        TypeError,
        match=r"^agents: the plant functions or the controller kernel could not be compiled by numba: "
        r"Untyped global name 'opaque'",
    ):
        mascot.simulate(problem, mascot.paper_controller(), t1=1.0)


def test_objects_are_immutable():
    a = agents()
    with pytest.raises(AttributeError):
        a.a1 = 2.0
    with pytest.raises(ValueError):
        a.x0[0] = 1.0


def test_numba_cache_falls_back_to_a_temporary_folder(monkeypatch, tmp_path):
    """A read-only install and an unwritable home: numba gets a cache folder of mascot's own."""
    import tempfile

    from mascot import _cache

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(tempfile, "gettempdir", lambda: str(tmp_path))
    monkeypatch.setattr(_cache, "_writable", lambda folder: str(folder).startswith(str(tmp_path)))
    _cache.ensure_writable_numba_cache()
    import os

    assert os.environ["NUMBA_CACHE_DIR"].startswith(str(tmp_path / "mascot-numba-"))
    monkeypatch.setenv("NUMBA_CACHE_DIR", "/somewhere/else")
    _cache.ensure_writable_numba_cache()
    assert os.environ["NUMBA_CACHE_DIR"] == "/somewhere/else"  # a user's choice is kept
