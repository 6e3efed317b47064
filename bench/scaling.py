"""Benchmark: wall time of one run against the number of followers on a random tree.

Run by hand: ``python bench/scaling.py [--sizes 64,128,256,512,1024] [--t1 30] [--serial N]``.
Case 1's dynamics and Scheme 1 (exact alpha-dot) on ``Graph.random_tree(n, seed=0)``, agents shared
among numba's threads from 128 followers on (``SolverOptions.parallel_agents``); prints a table
with the time per agent and right-hand-side evaluation, the fitted exponent of wall time against n,
and the peak memory of the process. ``--serial N`` also runs N followers on one thread (the
baseline of the parallel kernel, in the same process). ``--multirate`` also runs every size with
``SolverOptions(multirate=True)`` (one thread) and prints its rows, its speed-up over the
single-rate row of the same size, and the largest difference in x between the two runs.
"""

from __future__ import annotations

import argparse
import resource
import time
from dataclasses import replace

import numba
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
    parser.add_argument("--serial", type=int, default=0, help="also run this many followers on one thread")
    parser.add_argument("--multirate", action="store_true", help="also run every size multirate")
    parser.add_argument("--only-multirate", action="store_true", help="run every size multirate alone")
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    controller = mascot.paper_controller()
    serial = mascot.SolverOptions(parallel_agents=0)
    multirate = mascot.SolverOptions(multirate=True)
    mascot.simulate(problem_of(8), controller, t1=0.1)  # compile
    mascot.simulate(problem_of(8), controller, t1=0.1, solver=multirate)
    if not args.only_multirate:
        mascot.simulate(problem_of(200), controller, t1=0.001)  # compile the parallel kernel
    print(f"Case 1 dynamics on random trees, {args.t1:g} s, RK45 rtol 1e-6, exact alpha-dot, ", end="")
    print(f"{numba.get_num_threads()} threads")
    print()
    print("| followers | solver | status | steps | wall time (s) | us per agent and evaluation ", end="")
    print("| max abs dx after 10 s, on the 0.1 s output grid |")
    print("|---|---|---|---|---|---|---|")
    runs = [] if args.only_multirate else [(n, None) for n in sizes]
    runs += [(args.serial, serial)] if args.serial and not args.only_multirate else []
    runs += [(n, multirate) for n in sizes] if args.multirate or args.only_multirate else []
    rows, multirate_rows, walls, finals, notes = [], [], {}, {}, []
    for n, options in runs:
        start = time.perf_counter()
        r = mascot.simulate(problem_of(n), controller, t1=args.t1, saveat=0.1, solver=options)
        wall = time.perf_counter() - start
        late = r.t >= min(10.0, args.t1)
        err = float(np.abs(r.dx[late]).max()) if late.any() else float("nan")
        if options is multirate:
            kind = "multirate"
            per = r.stats["solve_time_s"] / r.stats["follower_evaluations"] * 1e6
            steps = f"{r.stats['steps']} macro, deepest level {r.stats['deepest_level']}"
            multirate_rows.append((n, wall))
            if n in walls:
                dx = np.abs(r.x[-1] - finals[n]).max()
                notes.append(f"{n} followers: multirate {walls[n] / wall:.2f} x faster; max |x_multirate - x| {dx:.1e}")
        else:
            kind = "single-rate, " + ("serial" if options is not None or n < 128 else "parallel")
            per = r.stats["solve_time_s"] / r.stats["nfev"] / n * 1e6
            steps = str(r.stats["steps"])
            if options is None:
                rows.append((n, wall))
                walls[n], finals[n] = wall, r.x[-1]
        print(f"| {n} | {kind} | {r.status} | {steps} | {wall:.2f} | {per:.3f} | {err:.3g} |", flush=True)
    print()
    for label, fitted in (("single-rate", rows), ("multirate", multirate_rows)):
        if len(fitted) > 1:
            ns, times = np.array(fitted).T
            slope = np.polyfit(np.log(ns), np.log(times), 1)[0]
            print(f"fitted exponent of wall time against n ({label}): {slope:.2f}")
    for line in notes:
        print(line)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory: {peak:.0f} MiB")


if __name__ == "__main__":
    main()
