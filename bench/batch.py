"""Benchmark: the 256 sign patterns of Case 1's (a_i1, a_i2), on all cores against one.

Run by hand: ``python bench/batch.py [--threads] [--study]``. Runs the runs of the built-in
direction study (``mascot sweep directions-case1``: 30 s each) at RK45 rtol 1e-6, atol 1e-9,
without its verification (a throughput measure, not the study itself), in worker processes, first
with one per core and then with one, each into a fresh folder, and prints a table and, as its last
line, ``speedup: <1-worker time / all-workers time>``. ``--threads`` also times ``simulate_batch``
(numba threads in one process) both ways. ``--study`` also runs the shipped study itself (DOP853
at rtol 1e-8, every run verified at 1e-10) on one worker per core, and beside it the same study
with RK45 (its method before 2026-12-14), and prints their times and outcome counts.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import os
import tempfile
import time

import numba
import numpy as np

import mascot
from mascot.studies import builtin_sweep, read_table, run_sweep


def bench_sweep():
    """The direction study's runs at RK45 rtol 1e-6, unverified."""
    sweep = builtin_sweep("directions-case1")
    settings = {**sweep.settings, "verify": False, "method": "RK45", "rtol": 1e-6, "atol": 1e-9}
    return dataclasses.replace(sweep, settings=settings)


def study(method: str):
    """The shipped direction study (verified), with its method replaced by ``method``."""
    sweep = builtin_sweep("directions-case1")
    return dataclasses.replace(sweep, settings={**sweep.settings, "method": method})


def sweep_time(workers: int, sweep=None) -> tuple[float, object]:
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        outcome = run_sweep(sweep or bench_sweep(), folder, workers=workers, progress=False)
        seconds = time.perf_counter() - start
        assert outcome.complete
        return seconds, read_table(folder)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", action="store_true", help="also time simulate_batch on numba threads")
    parser.add_argument("--study", action="store_true", help="also time the shipped, verified study and RK45's")
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    # Fill the compile caches first, so that neither timing pays for compilation.
    problem, controller = mascot.case1(), mascot.paper_controller()
    mascot.simulate_batch(problem, controller, [{}], t1=0.1)
    rows = []
    all_cores, table = sweep_time(cores)
    one_core, table_1 = sweep_time(1)
    same = table.equals(table_1)
    rows.append((f"mascot sweep, {cores} worker processes", all_cores))
    rows.append(("mascot sweep, 1 worker process", one_core))
    if args.threads:
        sweep = bench_sweep()
        for count in (numba.config.NUMBA_NUM_THREADS, 1):
            numba.set_num_threads(count)
            start = time.perf_counter()
            mascot.simulate_batch(problem, controller, sweep.variations, t1=30.0, solver=sweep.solver)
            rows.append((f"simulate_batch, {count} numba thread(s)", time.perf_counter() - start))
    statuses = collections.Counter(table["status"])
    steps = int(np.sum(table["steps"]))
    print("Case 1, 256 sign patterns of (a_i1, a_i2), 30 s each, RK45 rtol 1e-6, max_steps 3,000,000, unverified")
    print()
    print("| execution | wall time (s) |")
    print("|---|---|")
    for label, seconds in rows:
        print(f"| {label} | {seconds:.1f} |")
    print()
    print(f"total steps {steps:,}; statuses {dict(statuses)}; tables identical: {same}")
    if args.study:
        print()
        print("The shipped study: rtol 1e-8, atol 1e-11, every run verified at rtol 1e-10 (up to 2 rounds)")
        print()
        print("| method | wall time (s) | total steps | tracked / bounded / escaped / singular / inconclusive | "
              "runs confirmed in round 1 |")  # fmt: skip
        print("|---|---|---|---|---|")
        for method in (builtin_sweep("directions-case1").solver.method, "RK45"):
            seconds, verified = sweep_time(cores, study(method))
            counts = collections.Counter(verified["outcome"])
            classes = " / ".join(str(counts.get(k, 0)) for k in ("tracked", "bounded", "escaped", "singular",
                                                                 "inconclusive"))  # fmt: skip
            first = int((verified["converged"].fillna(False).astype(bool) & (verified["verify_rounds"] == 1)).sum())
            print(f"| {method} | {seconds:.1f} | {int(verified['steps'].sum()):,} | {classes} | {first} |")
    print(f"speedup: {one_core / all_cores:.2f}")


if __name__ == "__main__":
    main()
