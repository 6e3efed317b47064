"""Benchmark: a sampled-data Scheme 1 (filtered alpha-dot) against the continuous run, same process.

Run by hand: ``python bench/sampled.py [--repeat N]``. Rows:

1. the issue's configuration: Case 1 over 30 s at T = 1 ms (30,000 samples) against the
   continuous filtered run over 30 s. With the paper's gains the sampled run escapes at about
   0.25 s, so this row says what a user pays, not what a sample costs;
2. the cost of the sample loop on a run that survives: Case 1 over 0.2 s at T = 1e-5 s (20,000
   samples, the plant restarted at every one) against the continuous filtered run over 0.2 s.

Each time is the best of ``--repeat`` warm runs (solve time only, compilation excluded), the
two alternated. Then the cost of 30,000 samples at row 2's cost per sample, against row 1's
continuous run; the last line is ``ratio: <sampled / continuous of row 1>``.
"""

from __future__ import annotations

import argparse
import platform


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()

    import mascot
    from mascot.simulation.implementation import Implementation

    problem = mascot.case1()
    controller = mascot.Scheme1(alpha_dot="filtered")
    solver = mascot.SolverOptions(rtol=1e-6, atol=1e-9)
    rows = []
    for label, t1, period in (("Case 1, 30 s, T = 1 ms", 30.0, 1e-3), ("Case 1, 0.2 s, T = 1e-5 s", 0.2, 1e-5)):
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
    # What 30,000 samples cost at the measured cost per sample of row 2, against row 1's continuous run.
    per_sample = rows[1][1]["sampled"] / rows[1][2]["sampled"].stats["samples"]
    print(f"30,000 samples at {1e6 * per_sample:.2f} us each: {30_000 * per_sample:.3f} s, "
          f"{30_000 * per_sample / rows[0][1]['continuous']:.3f} x the continuous 30 s run")  # fmt: skip
    first = rows[0][1]
    print(f"ratio: {first['sampled'] / first['continuous']:.4f}")


if __name__ == "__main__":
    main()
