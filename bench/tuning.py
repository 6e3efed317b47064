"""Benchmark: trial throughput of the Case 1 sign-pattern tuning, with and without pruning.

Run by hand: ``python bench/tuning.py [--trials 12] [--workers 2] [--sampler random]``. Runs the
shipped ``tune-case1-directions`` (a sample of 16 of Case 1's 256 sign patterns per trial, 30 s
runs at rtol 1e-6) for ``--trials`` trials, twice in the same process, into fresh folders: with
pruning (each trial runs its patterns hardest first and stops once it cannot beat the best trial)
and without (every trial runs all 16). With ``--sampler random`` (the default) both ask exactly the
same parameters, so the difference is pruning alone; with ``tpe`` the history, and so the trials,
differ. The base parameters' evaluation (once per tuning, 16 runs) is timed apart. Prints a table
and, as its last line, ``speedup: <time without pruning / time with>``.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time

from mascot.tuning import builtin_tuning, read_trials, tune


def bench_tuning(trials: int, pruning: bool, sampler: str):
    tuning = builtin_tuning("tune-case1-directions")
    validate = {**tuning.settings["validate"], "enabled": False}
    settings = {**tuning.settings, "trials": trials, "pruning": pruning, "sampler": sampler, "validate": validate}
    return dataclasses.replace(tuning, settings=settings)


def timed(trials: int, pruning: bool, sampler: str, workers: int) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        tuning = bench_tuning(1, pruning, sampler)
        tune(tuning, folder, workers=workers, progress=False)  # the baseline and one trial: compiled, cached
        base = time.perf_counter() - start
        start = time.perf_counter()
        outcome = tune(bench_tuning(trials, pruning, sampler), folder, workers=workers, progress=False)
        seconds = time.perf_counter() - start
        frame = read_trials(folder)
    assert outcome.complete and len(frame) == trials
    return {
        "seconds": seconds,
        "baseline_s": base,
        "per_minute": (trials - 1) / seconds * 60.0,
        "runs": int(frame["runs_evaluated"].iloc[1:].sum()),
        "pruned": int((frame["state"].iloc[1:] == "pruned").sum()),
        "best": float(frame["tracking_rate"].max()),
        "params": frame[[c for c in frame.columns if c.startswith("controller.")]].iloc[1:].round(12).values.tolist(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=12, help="trials per tuning (default 12)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--sampler", default="random", choices=("random", "tpe"), help="sampler (default random)")
    args = parser.parse_args()
    rows = {}
    for pruning in (True, False):
        rows[pruning] = timed(args.trials, pruning, args.sampler, args.workers)
    total = 16 * (args.trials - 1)
    print(f"tune-case1-directions, trials 2..{args.trials} (16 patterns of 30 s each), {args.workers} workers, "
          f"sampler {args.sampler}; the first trial and the base evaluation are timed apart")  # fmt: skip
    print("| pruning | time (s) | trials per minute | runs simulated | trials pruned | best tracking rate |")
    print("|---|---|---|---|---|---|")
    for pruning, r in rows.items():
        print(f"| {'on' if pruning else 'off'} | {r['seconds']:.1f} | {r['per_minute']:.1f} | {r['runs']} of {total} | "
              f"{r['pruned']} | {r['best']:.4g} |")  # fmt: skip
    print(f"base evaluation + first trial: {rows[True]['baseline_s']:.1f} s (pruning on), "
          f"{rows[False]['baseline_s']:.1f} s (off)")  # fmt: skip
    if args.sampler == "random":
        print("same parameters asked with and without pruning:", rows[True]["params"] == rows[False]["params"])
    print(f"speedup: {rows[False]['seconds'] / rows[True]['seconds']:.2f}")


if __name__ == "__main__":
    main()
