"""bench/golden.py: bit-identity of a fixed set of runs against the hashes kept in the repository."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _golden():
    spec = importlib.util.spec_from_file_location("mascot_golden", ROOT / "bench" / "golden.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["mascot_golden"] = module
    spec.loader.exec_module(module)
    return module


def test_compare_names_every_differing_missing_and_new_array():
    golden = _golden()
    old = {"a": {"x": "1", "y": "2"}, "b": {"x": "3"}, "gone": {"x": "4"}}
    new = {"a": {"x": "1", "y": "9", "z": "5"}, "b": {"x": "3"}, "fresh": {"x": "6"}}
    lines = golden.compare(old, new)
    assert "a: 1 of 2 arrays differ: y" in lines
    assert any(line.startswith("a: 1 of 2 arrays new: z") for line in lines)
    assert "fresh: new run (1 arrays)" in lines and "gone: not computed now" in lines
    assert not any(line.startswith("b:") for line in lines)
    assert golden.compare(old, old) == []


def test_digest_sees_one_bit_dtype_and_shape():
    import numpy as np

    golden = _golden()
    a = np.linspace(0.0, 1.0, 7)
    b = a.copy()
    b[3] = np.nextafter(b[3], 2.0)
    assert golden._digest(a) == golden._digest(a.copy())
    assert golden._digest(a) != golden._digest(b)
    assert golden._digest(a) != golden._digest(a.astype(np.float32))
    assert golden._digest(a[:6]) != golden._digest(a[:6].reshape(2, 3))


@pytest.mark.slow
def test_the_fixed_runs_are_bit_identical_to_the_recorded_hashes():
    golden = _golden()
    recorded = golden.load_store()["machines"].get(golden.machine_signature())
    if recorded is None:
        pytest.skip(f"no hashes recorded for {golden.machine_signature()} (python bench/golden.py --update)")
    now = golden.compute(verbose=False)
    assert set(now) == set(recorded), "the runs of bench/golden.py changed: record them with --update"
    assert golden.compare(recorded, now) == []
