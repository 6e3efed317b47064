"""Benchmark: the 256 sign patterns of Case 1's (a_i1, a_i2) as one batch, 2 threads against 1.

Run by hand: ``python bench/batch.py [--max-steps N]``. Prints a table and, as its last line,
``speedup: <1-thread time / all-threads time>``. Each run is capped at ``--max-steps`` steps
(runs that stiffen stop there with status max_steps).
"""

from __future__ import annotations

import argparse
import collections
import itertools
import time

import numba
import numpy as np

import mascot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-steps", type=int, default=200_000)
    args = parser.parse_args()
    problem, controller = mascot.case1(), mascot.paper_controller()
    signs = list(itertools.product([1.0, -1.0], repeat=8))
    variations = [{"agents.a1": 1.5 * np.array(s[:4]), "agents.a2": 2.0 * np.array(s[4:])} for s in signs]
    solver = mascot.SolverOptions(max_steps=args.max_steps)
    start = time.perf_counter()
    mascot.simulate_batch(problem, controller, variations[:2], t1=30.0, solver=solver)
    compile_time = time.perf_counter() - start
    threads = numba.config.NUMBA_NUM_THREADS
    times = {}
    for count in (threads, 1):
        numba.set_num_threads(count)
        start = time.perf_counter()
        batch = mascot.simulate_batch(problem, controller, variations, t1=30.0, solver=solver)
        times[count] = time.perf_counter() - start
    statuses = collections.Counter(row["status"] for row in batch.rows)
    steps = sum(row["steps"] for row in batch.rows)
    print(f"Case 1, 256 sign patterns, 30 s each, RK45 rtol 1e-6, max_steps {args.max_steps}")
    print()
    print("| threads | wall time (s) |")
    print("|---|---|")
    for count, seconds in times.items():
        print(f"| {count} | {seconds:.2f} |")
    print()
    print(f"first call (compile + 2 runs): {compile_time:.1f} s; total steps {steps:,}; statuses {dict(statuses)}")
    print(f"speedup: {times[1] / times[threads]:.2f}")


if __name__ == "__main__":
    main()
