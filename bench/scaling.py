"""Benchmark: wall time of one run against the number of followers on a random tree.

Run by hand: ``python bench/scaling.py [--sizes 64,128,256,512,1024] [--t1 30]``. Case 1's
dynamics and Scheme 1 (exact alpha-dot) on ``Graph.random_tree(n, seed=0)``; prints a table and
the fitted exponent of wall time against n, and the peak memory of the process.
"""

from __future__ import annotations

import argparse
import resource
import time
from dataclasses import replace

import numpy as np

import mascot
from mascot.cases.paper import case1_delta1, case1_delta2, case1_f, case1_g


def problem_of(n: int) -> mascot.Problem:
    rng = np.random.default_rng(n)
    agents = mascot.Agents(
        x0=rng.uniform(0.0, 0.4, n),
        v0=0.0,
        a1=1.5,
        a2=2.0,
        f=case1_f,
        g=case1_g,
        delta1=case1_delta1,
        delta2=case1_delta2,
    )
    base = mascot.case1()
    return replace(base, agents=agents, graph=mascot.Graph.random_tree(n, seed=0), name=f"tree{n}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="64,128,256,512,1024")
    parser.add_argument("--t1", type=float, default=30.0)
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    controller = mascot.paper_controller()
    mascot.simulate(problem_of(8), controller, t1=0.1)  # compile
    rows = []
    print(f"Case 1 dynamics on random trees, {args.t1:g} s, RK45 rtol 1e-6, exact alpha-dot")
    print()
    print("| followers | status | steps | wall time (s) | max abs dx after 10 s |")
    print("|---|---|---|---|---|")
    for n in sizes:
        start = time.perf_counter()
        r = mascot.simulate(problem_of(n), controller, t1=args.t1, saveat=0.1)
        wall = time.perf_counter() - start
        late = r.t >= min(10.0, args.t1)
        err = float(np.abs(r.dx[late]).max()) if late.any() else float("nan")
        rows.append((n, wall))
        print(f"| {n} | {r.status} | {r.stats['steps']} | {wall:.2f} | {err:.3g} |", flush=True)
    if len(rows) > 1:
        ns, walls = np.array(rows).T
        slope = np.polyfit(np.log(ns), np.log(walls), 1)[0]
        print()
        print(f"fitted exponent of wall time against n: {slope:.2f}")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory: {peak:.0f} MiB")


if __name__ == "__main__":
    main()
