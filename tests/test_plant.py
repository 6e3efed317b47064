"""Compiled plants: portable plant functions go to a disk-cached module, others stay in memory."""

import math

import numpy as np

import mascot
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
    assert len(generated) == 1 and "def plant_f(x, v)" in generated[0].read_text()
    np.testing.assert_allclose(a.states, b.states, rtol=1e-12, atol=1e-12)
