"""Benchmark: which followers set the step size of a large network (is a multirate scheme worth it?).

Run by hand: ``python bench/step_distribution.py [--sizes 64,256,1024] [--t1 30]``. Case 1's
dynamics and Scheme 1 on ``Graph.random_tree(n, seed=0)`` (the problems of ``bench/scaling.py``),
integrated by a copy of mascot's RK45 loop (SciPy's step control, rtol 1e-6, atol 1e-9) around
mascot's compiled right-hand side, which at every accepted step also splits the error estimate by
follower (its x, v and controller states). The follower whose part of the error norm is largest
is the one that set the step. ``e_a`` is follower a's own RMS error over its states; a follower
integrated alone, with the same tolerance, would take a step ``(e / e_a)^(1/5)`` times the shared
one (``e``: the shared norm; taken as 10 where e_a is exactly 0). Printed per size: the steps and
that they equal ``mascot.simulate``'s; how many followers set 50 % and 90 % of the steps; the
median over steps of the median and of the 10 % quantile of that step ratio over followers; and
the bound on what per-follower steps could save, the ratio of evaluations of the shared step (n
per step) to the sum over followers of their own, ``n / sum_a (e_a / e)^(1/5)``, averaged over
the steps (no coupling cost counted: an upper bound for a multirate scheme).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from numba import njit
from scaling import problem_of

import mascot
from mascot.simulation._engine import initial_state, kernels_for, pack, start_filters
from mascot.simulation._solver import Network
from mascot.simulation.numerics.tableaux import tableau

A = tableau("RK45").a
B = tableau("RK45").b
C = tableau("RK45").c
E = tableau("RK45").e


@njit
def watched_rk45(rhs, y, fy, p, t0, t1, h, rtol, atol, agent_of, n_agents, counters, limiter, ratios):
    """mascot's RK45 step sequence; per accepted step, the follower of the largest error part
    (``limiter[a]`` counts them) and, in ``ratios[step]``, (median, 10 % quantile, saving bound)."""
    n = y.size
    k = np.empty((7, n))
    stage = np.empty(n)
    y_new = np.empty(n)
    f_new = np.empty(n)
    part = np.zeros(n_agents)
    states_of = np.zeros(n_agents)
    for i in range(n):
        states_of[agent_of[i]] += 1.0
    empty = np.empty((0, 0))
    t = t0
    steps = 0
    while t < t1:
        rejected = False
        while True:
            t_new = min(t + h, t1)
            hh = t_new - t
            k[0] = fy
            for s in range(1, 6):
                for i in range(n):
                    acc = 0.0
                    for j in range(s):
                        acc += A[s, j] * k[j, i]
                    stage[i] = y[i] + hh * acc
                rhs(t + C[s] * hh, stage, p, k[s], empty, counters)
            for i in range(n):
                acc = 0.0
                for j in range(6):
                    acc += B[j] * k[j, i]
                y_new[i] = y[i] + hh * acc
            rhs(t_new, y_new, p, f_new, empty, counters)
            k[6] = f_new
            part[:] = 0.0
            total = 0.0
            for i in range(n):
                acc = 0.0
                for j in range(7):
                    acc += E[j] * k[j, i]
                scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                q = (hh * acc / scale) ** 2
                total += q
                part[agent_of[i]] += q
            err = math.sqrt(total / n)
            if err < 1.0:
                factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err**-0.2)
                if rejected:
                    factor = min(factor, 1.0)
                h = hh * factor
                break
            h = hh * (max(0.2, 0.9 * err**-0.2) if err == err else 0.2)
            rejected = True
        worst = 0
        own = np.empty(n_agents)
        for a in range(n_agents):
            if part[a] > part[worst]:
                worst = a
            e_a = math.sqrt(part[a] / states_of[a])
            own[a] = (err / e_a) ** 0.2 if e_a > 0.0 else 10.0
        limiter[worst] += 1
        own.sort()
        if steps < ratios.shape[0]:
            ratios[steps, 0] = own[n_agents // 2]
            ratios[steps, 1] = own[n_agents // 10]
            ratios[steps, 2] = n_agents / np.sum(1.0 / own)
        steps += 1
        t = t_new
        y[:] = y_new
        fy[:] = f_new
    return steps


def measure(n: int, t1: float) -> dict:
    problem, controller = problem_of(n), mascot.paper_controller()
    solver = mascot.SolverOptions(method="RK45", rtol=1e-6, atol=1e-9, parallel_agents=0)
    reference = mascot.simulate(problem, controller, t1=t1, solver=solver, saveat=np.array([0.0, t1]))
    kernels = kernels_for(problem, controller)
    p = pack(problem, controller)
    y = initial_state(problem, controller)
    start_filters(0.0, y, problem, controller, kernels.rhs, p)
    fy = np.empty_like(y)
    counters = np.zeros(1 + len(controller.counter_names))
    kernels.rhs(0.0, y, p, fy, np.empty((0, 0)), counters)
    h = kernels.initial_step(Network(p, counters), 0.0, y, fy, 1e-6, 1e-9, 4, t1)
    layout = controller.layout(n)
    agent_of = np.array([i % n for i in range(2 * n)] + [layout.label(j, n)[0] for j in range(y.size - 2 * n)])
    limiter = np.zeros(n, dtype=np.int64)
    ratios = np.zeros((reference.stats["steps"] + 10, 3))
    start = time.perf_counter()
    steps = watched_rk45(kernels.rhs, y, fy, p, 0.0, t1, h, 1e-6, 1e-9, agent_of, n, counters, limiter, ratios)
    seconds = time.perf_counter() - start
    ratios = ratios[:steps]
    shares = np.sort(limiter)[::-1].cumsum() / steps
    return {
        "n": n,
        "steps": steps,
        "same": steps == reference.stats["steps"] and np.array_equal(y[:n], reference.x[-1]),
        "half": int(np.searchsorted(shares, 0.5) + 1),
        "ninety": int(np.searchsorted(shares, 0.9) + 1),
        "median": float(np.median(ratios[:, 0])),
        "low": float(np.median(ratios[:, 1])),
        "bound": float(np.mean(ratios[:, 2])),
        "seconds": seconds,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="64,256,1024")
    parser.add_argument("--t1", type=float, default=30.0)
    args = parser.parse_args()
    print(f"Case 1 dynamics on random trees, {args.t1:g} s, RK45 rtol 1e-6, atol 1e-9, exact alpha-dot, one thread")
    print()
    print("| followers | steps | same as simulate | followers setting 50 % / 90 % of the steps "
          "| own step / shared step: median, 10 % quantile | saving bound | time (s) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for n in (int(s) for s in args.sizes.split(",")):
        m = measure(n, args.t1)
        print(f"| {m['n']} | {m['steps']} | {m['same']} | {m['half']} / {m['ninety']} | "
              f"{m['median']:.2f}, {m['low']:.2f} | {m['bound']:.2f} | {m['seconds']:.1f} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
