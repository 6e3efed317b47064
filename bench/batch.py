"""Benchmark: the 256 sign patterns of Case 1's (a_i1, a_i2), follower by follower against the whole network.

Run by hand: ``python bench/batch.py [--one-worker] [--proxy] [--threads] [--study]``. Runs the
runs of the built-in direction study (``mascot sweep directions-case1``: 30 s each, DOP853 at
rtol 1e-8, atol 1e-11) without its verification, in one worker process per core, twice in the
same process: as shipped (``solve = "by_follower"``) and with ``solve = "network"`` (every run one
solve of all four followers, the baseline), and prints a table with wall times, total follower
evaluations, outcome classes and whether every run falls in the same class both ways (the shipped
study verifies its classes at rtol 1e-10; ``--study`` runs it). ``--one-worker`` also times the
shipped runs on one worker; ``--proxy`` the older throughput measure (RK45 rtol 1e-6, whole
network, unverified), ``--threads`` that proxy on numba threads in one process
(``simulate_batch``); ``--study`` also runs the shipped study itself and the same with
``solve = "network"``, verification included. The last line is ``speedup: <network time /
by-follower time>`` of the unverified runs.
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

CLASSES = ("tracked", "bounded", "escaped", "singular", "inconclusive")


def variant(solve: str, verify: bool = False, **solver):
    """The shipped direction study with ``solve`` (and the verification on or off, solver settings)."""
    sweep = builtin_sweep("directions-case1")
    settings = {**sweep.settings, "solve": solve, **solver}
    if not verify:
        settings["verify"] = False
    return dataclasses.replace(sweep, settings=settings)


def sweep_time(workers: int, sweep) -> tuple[float, object]:
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        outcome = run_sweep(sweep, folder, workers=workers, progress=False)
        seconds = time.perf_counter() - start
        assert outcome.complete
        return seconds, read_table(folder)


def classes(table) -> str:
    counts = collections.Counter(table["outcome"])
    return " / ".join(str(counts.get(k, 0)) for k in CLASSES)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--one-worker", action="store_true", help="also time the shipped runs on one worker")
    parser.add_argument("--proxy", action="store_true", help="also time the older RK45 rtol 1e-6 measure")
    parser.add_argument("--threads", action="store_true", help="also time the proxy on numba threads")
    parser.add_argument("--study", action="store_true", help="also time the verified study both ways")
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    # Fill the compile caches first (both solvers), so that no timing pays for compilation.
    problem, controller = mascot.case1(), mascot.paper_controller()
    mascot.simulate_batch(problem, controller, [{}], t1=0.1)
    warm = variant("by_follower")
    sweep_time(1, dataclasses.replace(warm, variations=warm.variations[:1], columns=warm.columns[:1]))
    rows = []
    split, table = sweep_time(cores, variant("by_follower"))
    rows.append((f"by follower (shipped), {cores} workers", split, table))
    whole, table_whole = sweep_time(cores, variant("network"))
    rows.append((f"whole network (baseline), {cores} workers", whole, table_whole))
    if args.one_worker:
        seconds, table_1 = sweep_time(1, variant("by_follower"))
        rows.append(("by follower, 1 worker", seconds, table_1))
    if args.proxy:
        proxy = variant("network", method="RK45", rtol=1e-6, atol=1e-9)
        seconds, table_p = sweep_time(cores, proxy)
        rows.append((f"RK45 rtol 1e-6, whole network (the older proxy), {cores} workers", seconds, table_p))
    print("Case 1, 256 sign patterns of (a_i1, a_i2), 30 s each, DOP853 rtol 1e-8 atol 1e-11, unverified")
    print()
    print("| execution | wall time (s) | follower evaluations | tracked / bounded / escaped / singular / "
          "inconclusive |")  # fmt: skip
    print("|---|---|---|---|")
    for label, seconds, tab in rows:
        # A whole-network evaluation computes every follower; a by-follower row counts its solves'.
        evaluations = int(np.sum(tab["nfev"])) * (1 if "by follower" in label else problem.n)
        print(f"| {label} | {seconds:.1f} | {evaluations:,} | {classes(tab)} |")
    same = bool((table["outcome"].to_numpy() == table_whole["outcome"].to_numpy()).all())
    print()
    print(f"every run in the same class both ways: {same}")
    print("(by follower, the follower evaluations count a solve shared by several runs in each of them)")
    if args.threads:
        proxy = variant("network", method="RK45", rtol=1e-6, atol=1e-9)
        for count in (numba.config.NUMBA_NUM_THREADS, 1):
            numba.set_num_threads(count)
            start = time.perf_counter()
            mascot.simulate_batch(problem, controller, proxy.variations, t1=30.0, solver=proxy.solver)
            print(f"simulate_batch of the proxy, {count} numba thread(s): {time.perf_counter() - start:.1f} s")
    if args.study:
        print()
        print("The shipped study: every run verified at rtol 1e-10 (up to 2 rounds)")
        print()
        print("| solve | wall time (s) | tracked / bounded / escaped / singular / inconclusive | "
              "runs confirmed in round 1 |")  # fmt: skip
        print("|---|---|---|---|")
        tables = []
        for solve in ("by_follower", "network"):
            seconds, verified = sweep_time(cores, variant(solve, verify=True))
            tables.append(verified)
            first = int((verified["converged"].fillna(False).astype(bool) & (verified["verify_rounds"] == 1)).sum())
            print(f"| {solve} | {seconds:.1f} | {classes(verified)} | {first} |")
        agree = bool((tables[0]["outcome"].to_numpy() == tables[1]["outcome"].to_numpy()).all())
        unverified = bool((table["outcome"].to_numpy() == tables[0]["outcome"].to_numpy()).all())
        print()
        print(f"verified tables agree run for run: {agree}; the unverified by-follower runs have their classes: "
              f"{unverified}")  # fmt: skip
    print(f"speedup: {whole / split:.2f}")


if __name__ == "__main__":
    main()
