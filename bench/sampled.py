"""Benchmark: a sampled-data Scheme 1 (filtered alpha-dot) against the continuous run, same process.

Run by hand: ``python bench/sampled.py [--repeat N] [--batch N]``. Rows:

1. the issue's configuration: Case 1 over 30 s at T = 1 ms (30,000 samples) against the
   continuous filtered run over 30 s. With the paper's gains the sampled run escapes at about
   0.25 s, so this row says what a user pays, not what a sample costs;
2. the cost of the sample loop on a run that survives: Case 1 over 0.2 s at T = 1e-5 s (20,000
   samples, the plant restarted at every one) against the continuous filtered run over 0.2 s;
3. a run of 30,000 samples that reaches t1: Case 1 over 30 s at T = 1 ms with the margins
   study's reduced gains (``mascot.studies.margins.GAINS["reduced"]``), against the continuous
   run of the same controller.

Each time is the best of ``--repeat`` warm runs (solve time only, compilation excluded), the
two alternated. ``--batch N`` also runs N digital runs of row 3 (each with its own noise seed, noise_x = 1e-4)
through ``simulate_batch``, on every numba thread against one thread (the baseline), the two
alternated, best of ``--repeat``. The last line is ``ratio: <sampled / continuous of row 3>``.
"""

from __future__ import annotations

import argparse
import platform


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--batch", type=int, default=0, help="digital runs of row 3 in simulate_batch")
    args = parser.parse_args()

    import mascot
    from mascot.simulation.implementation import Implementation
    from mascot.studies.margins import GAINS

    problem = mascot.case1()
    paper = mascot.Scheme1(alpha_dot="filtered")
    reduced = mascot.Scheme1(alpha_dot="filtered", **GAINS["reduced"])
    solver = mascot.SolverOptions(rtol=1e-6, atol=1e-9)
    rows = []
    for label, controller, t1, period in (
        ("Case 1, 30 s, T = 1 ms", paper, 30.0, 1e-3),
        ("Case 1, 0.2 s, T = 1e-5 s", paper, 0.2, 1e-5),
        ("reduced gains, 30 s, 1 ms", reduced, 30.0, 1e-3),
    ):
        sampled = Implementation(sample_period=period)
        best = {"continuous": float("inf"), "sampled": float("inf")}
        runs = {}
        for _ in range(args.repeat + 1):  # the first round compiles
            for kind, impl in (("continuous", None), ("sampled", sampled)):
                result = mascot.simulate(problem, controller, t1=t1, solver=solver, implementation=impl)
                best[kind] = min(best[kind], result.stats["solve_time_s"])
                runs[kind] = result
        rows.append((label, best, runs))

    print(f"# mascot {mascot.__version__}, Python {platform.python_version()}, {platform.machine()}")
    print(f"{'run':<28} {'kind':<11} {'status':<9} {'t_final':>8} {'steps':>9} {'samples':>8} {'nfev':>10} "
          f"{'solve s':>9} {'us/nfev':>8} {'us/sample':>9}")  # fmt: skip
    for label, best, runs in rows:
        for kind in ("continuous", "sampled"):
            r = runs[kind]
            nfev = r.stats["nfev"]
            print(
                f"{label:<28} {kind:<11} {r.status:<9} {r.stats['t_final']:>8.4g} {r.stats['steps']:>9,} "
                f"{r.stats.get('samples', 0):>8,} {nfev:>10,} {best[kind]:>9.4f} {1e6 * best[kind] / nfev:>8.2f} "
                + (f"{1e6 * best[kind] / r.stats['samples']:>9.2f}" if r.stats.get("samples") else f"{'':>9}")
            )
        print(f"{label:<28} sampled / continuous: {best['sampled'] / best['continuous']:.3f}")
    if args.batch:
        batch_rows(problem, reduced, solver, args.batch, args.repeat)
    last = rows[2][1]
    print(f"ratio: {last['sampled'] / last['continuous']:.4f}")


def batch_rows(problem, controller, solver, count: int, repeat: int) -> None:
    """``simulate_batch`` of ``count`` digital runs on every numba thread against one thread."""
    import time

    import numba

    import mascot
    from mascot.simulation.implementation import Implementation

    impl = Implementation(sample_period=1e-3, noise_x=1e-4, seed=0)
    variations = [{"implementation.seed": seed} for seed in range(count)]
    threads = numba.get_num_threads()
    best = {}
    for _ in range(repeat + 1):  # the first round compiles
        for used in (threads, 1):
            numba.set_num_threads(used)
            start = time.perf_counter()
            batch = mascot.simulate_batch(problem, controller, variations, t1=30.0, solver=solver,
                                          implementation=impl)  # fmt: skip
            best[used] = min(best.get(used, float("inf")), time.perf_counter() - start)
            statuses = sorted({row["status"] for row in batch.rows})
    numba.set_num_threads(threads)
    print(
        f"simulate_batch, {count} digital runs of row 3 ({', '.join(statuses)}): "
        f"{threads} threads {best[threads]:.3f} s, 1 thread {best[1]:.3f} s, speedup {best[1] / best[threads]:.2f}"
    )


if __name__ == "__main__":
    main()
