"""Benchmark: Case 1 over 30 s at rtol 1e-6, mascot against plain NumPy + scipy, same process.

Run by hand: ``python bench/case1.py [--repeat N]``. The baseline is
``mascot.testing.reference`` (the same equations, agent by agent, integrated by
``scipy.integrate.solve_ivp`` with RK45). Prints a table, the compile time and, as its last line,
``speedup: <baseline time / mascot warm time>``.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="warm mascot runs (the best is kept)")
    parser.add_argument("--t1", type=float, default=30.0)
    parser.add_argument("--cold", action="store_true", help="start from empty numba and mascot caches")
    args = parser.parse_args()
    if args.cold:
        # Must be set before numba is imported.
        folder = tempfile.mkdtemp(prefix="mascot-bench-")
        os.environ["NUMBA_CACHE_DIR"] = os.path.join(folder, "numba")
        os.environ["MASCOT_CACHE_DIR"] = os.path.join(folder, "mascot")

    import mascot
    from mascot.testing import reference_simulate

    problem, controller = mascot.case1(), mascot.paper_controller("exact")
    solver = mascot.SolverOptions(method="RK45", rtol=1e-6, atol=1e-9)

    start = time.perf_counter()
    first = mascot.simulate(problem, controller, t1=args.t1, solver=solver)
    cold = time.perf_counter() - start
    warm = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        result = mascot.simulate(problem, controller, t1=args.t1, solver=solver)
        warm.append(time.perf_counter() - start)
    best = min(warm)

    start = time.perf_counter()
    ref = reference_simulate(problem, controller, args.t1, t_eval=result.t, rtol=1e-6, atol=1e-9)
    baseline = time.perf_counter() - start
    agree = float(np.abs(ref.y[: problem.n].T - result.x).max())

    print(
        f"Case 1, {args.t1:g} s, RK45 rtol 1e-6 atol 1e-9, exact alpha-dot; "
        f"{platform.processor() or platform.machine()}"
    )
    print()
    print("| implementation | wall time (s) | steps | RHS evaluations |")
    print("|---|---|---|---|")
    print(f"| NumPy + scipy.integrate.solve_ivp (baseline) | {baseline:.3f} | - | {ref.nfev} |")
    print(f"| mascot, first call (compile + solve) | {cold:.3f} | {first.stats['steps']} | {first.stats['nfev']} |")
    print(f"| mascot, warm (best of {args.repeat}) | {best:.3f} | {result.stats['steps']} | {result.stats['nfev']} |")
    print(f"| mascot, last warm run, solver loop only | {result.stats['solve_time_s']:.3f} | | |")
    print()
    caches = "empty caches (--cold)" if args.cold else "caches as found"
    print(f"compile time (first call, {caches}, reported by simulate): {first.stats['compile_time_s']:.2f} s")
    print(f"max |x_mascot - x_baseline| over the horizon: {agree:.2e}")
    print(f"speedup: {baseline / best:.1f}")


if __name__ == "__main__":
    main()
