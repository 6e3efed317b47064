"""Benchmark: the first compile of a plant's loops, from empty caches, against a base commit.

Run by hand: ``python bench/compile.py [--base COMMIT] [--repeat N]``. For this tree and, with
``--base``, a worktree of COMMIT (kept in the temporary folder, as ``bench/golden.py`` does), runs
``simulate(case1(), paper_controller(), t1=1)`` in a fresh process with empty mascot and numba
caches, then again in a second process on the caches the first one left. Prints per tree the
best of ``--repeat`` cold ``stats["compile_time_s"]``, the cold process's wall time (imports
included) and the warm compile time (loading from the disk cache). The last line is
``ratio: <this tree's cold compile / the base's>`` (with ``--base``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RUN = """
import json, mascot
r = mascot.simulate(mascot.case1(), mascot.paper_controller(), t1=1.0)
print(json.dumps({"status": r.status, "compile": r.stats["compile_time_s"]}))
"""


def _tree(commit: str) -> Path:
    """The worktree of ``commit`` that ``bench/golden.py --base`` uses (made when missing)."""
    repo = str(HERE.parent)
    sha = subprocess.run(["git", "-C", repo, "rev-parse", commit], check=True, capture_output=True, text=True)
    folder = Path(tempfile.gettempdir()) / f"mascot-golden-{sha.stdout.strip()[:12]}"
    if not folder.exists():
        subprocess.run(["git", "-C", repo, "worktree", "add", "--detach", str(folder), commit], check=True)
    return folder


def _once(src: Path, caches: Path) -> tuple[dict, float]:
    env = {**os.environ, "PYTHONPATH": str(src), "MASCOT_CACHE_DIR": str(caches / "mascot"),
           "NUMBA_CACHE_DIR": str(caches / "numba")}  # fmt: skip
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", RUN], env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1]), time.perf_counter() - start


def measure(src: Path, repeat: int) -> dict:
    best = {"cold": float("inf"), "wall": float("inf"), "warm": float("inf")}
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as caches:
            cold, wall = _once(src, Path(caches))
            warm, _ = _once(src, Path(caches))
        assert cold["status"] == warm["status"] == "success", (cold, warm)
        best = {"cold": min(best["cold"], cold["compile"]), "wall": min(best["wall"], wall),
                "warm": min(best["warm"], warm["compile"])}  # fmt: skip
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", metavar="COMMIT", help="also measure a worktree of COMMIT")
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    trees = {"this tree": HERE.parent / "src"}
    if args.base:
        trees[f"base {args.base}"] = _tree(args.base) / "src"
    rows = {}
    for label, src in trees.items():
        rows[label] = measure(src, args.repeat)
    print(f"{'tree':<22} {'cold compile s':>15} {'cold process s':>15} {'warm compile s':>15}")
    for label, row in rows.items():
        print(f"{label:<22} {row['cold']:>15.2f} {row['wall']:>15.2f} {row['warm']:>15.2f}")
    if args.base:
        base = rows[f"base {args.base}"]
        print(f"ratio: {rows['this tree']['cold'] / base['cold']:.3f}")


if __name__ == "__main__":
    main()
