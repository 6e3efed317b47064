"""Benchmark: Case 1 over 30 s at rtol 1e-6, mascot against plain NumPy + scipy, same process.

Run by hand: ``python bench/case1.py [--repeat N] [--cold] [--cyrk] [--against SRC]``; ``--cold``
empties the compile caches first, ``--cyrk`` also times CyRK's numba ``nbsolve_ivp`` on the same
compiled right-hand side (needs ``pip install cyrk``), ``--against SRC`` also times the mascot
found in the folder SRC (e.g. a ``git worktree`` of an earlier commit's ``src``), alternating
rounds with this one in fresh processes. The baseline is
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
    parser.add_argument("--cyrk", action="store_true", help="also time CyRK's numba solver on the same RHS")
    parser.add_argument("--against", help="also time the mascot in this source folder (alternating rounds)")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds with --against")
    args = parser.parse_args()
    if args.against:
        _against(args)
        return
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
    if args.cyrk:
        cyrk_cold, cyrk_warm, cyrk_steps, cyrk_err = _cyrk(problem, controller, args.t1, result)
        print(f"| CyRK {_cyrk_version()} nbsolve_ivp + mascot's RHS, first call | {cyrk_cold:.3f} | {cyrk_steps} | |")
        print(f"| CyRK nbsolve_ivp + mascot's RHS, warm | {cyrk_warm:.3f} | {cyrk_steps} | |")
        print(f"(CyRK against mascot: max |dx| = {cyrk_err:.2e})")
    print()
    caches = "empty caches (--cold)" if args.cold else "caches as found"
    print(f"compile time (first call, {caches}, reported by simulate): {first.stats['compile_time_s']:.2f} s")
    print(f"max |x_mascot - x_baseline| over the horizon: {agree:.2e}")
    print(f"speedup: {baseline / best:.1f}")


def _cyrk_version() -> str:
    import CyRK

    return CyRK.__version__


def _cyrk(problem, controller, t1, result):
    """Time CyRK's numba RK45 (``nbsolve_ivp``) on mascot's compiled right-hand side."""
    import numba
    from CyRK import nbsolve_ivp

    from mascot.simulation._engine import initial_state, kernels_for, pack

    rhs = kernels_for(problem, controller).rhs
    p = pack(problem, controller)
    y0 = initial_state(problem, controller)

    @numba.njit
    def diffeq(t, y, p, counters):
        dy = np.empty_like(y)
        rhs(t, y, p, dy, np.empty((0, 0)), counters)
        return dy

    @numba.njit
    def solve(y0, t1, p):
        counters = np.zeros(3)
        sol = nbsolve_ivp(diffeq, (0.0, t1), y0, args=(p, counters), rtol=1e-6, atol=1e-9, warnings=False)
        return sol.t, sol.y

    start = time.perf_counter()
    solve(y0, t1, p)
    cold = time.perf_counter() - start
    start = time.perf_counter()
    t, y = solve(y0, t1, p)
    warm = time.perf_counter() - start
    # CyRK returns every step; compare positions on mascot's grid.
    x = np.stack([np.interp(result.t, t, y[i]) for i in range(problem.n)], axis=1)
    return cold, warm, t.size - 1, float(np.abs(x - result.x).max())


_TIMER = """
import json, sys, time
import mascot
problem, controller = mascot.case1(), mascot.paper_controller("exact")
solver = mascot.SolverOptions(method="RK45", rtol=1e-6, atol=1e-9)
mascot.simulate(problem, controller, t1={t1}, solver=solver)
best, loop = 1e300, 1e300
for _ in range({repeat}):
    start = time.perf_counter()
    r = mascot.simulate(problem, controller, t1={t1}, solver=solver)
    best = min(best, time.perf_counter() - start)
    loop = min(loop, r.stats["solve_time_s"])
print(json.dumps({{"best": best, "loop": loop, "steps": r.stats["steps"], "nfev": r.stats["nfev"],
                  "x_end": r.x[-1].tolist(), "file": mascot.__file__}}))
"""


def _against(args) -> None:
    """This mascot and the one in ``args.against``, in alternating fresh processes."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    here = str(Path(__file__).resolve().parents[1] / "src")
    code = _TIMER.format(t1=args.t1, repeat=args.repeat)
    times = {"this": [], "other": []}
    for _ in range(args.rounds):
        for label, src in (("other", args.against), ("this", here)):
            env = {**os.environ, "PYTHONPATH": src}
            out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            times[label].append(json.loads(out.stdout.strip().splitlines()[-1]))
    print(f"Case 1, {args.t1:g} s, RK45 rtol 1e-6; best warm run of {args.repeat} per process, {args.rounds} rounds")
    print()
    print("| mascot | source | best warm (s) | best solver loop (s) | steps | RHS evaluations |")
    print("|---|---|---|---|---|---|")
    for label in ("other", "this"):
        rows = times[label]
        best = min(r["best"] for r in rows)
        loop = min(r["loop"] for r in rows)
        print(f"| {label} | {rows[0]['file']} | {best:.4f} | {loop:.4f} | {rows[0]['steps']} | {rows[0]['nfev']} |")
    ratio = min(r["best"] for r in times["this"]) / min(r["best"] for r in times["other"])
    same = times["this"][0]["x_end"] == times["other"][0]["x_end"]
    print()
    print(f"final positions identical: {same}")
    print(f"this / other (best warm): {ratio:.3f}")


if __name__ == "__main__":
    main()
