"""Compile the shared plant module's solver loops into the disk cache before the test workers start.

Every test worker would otherwise compile the same loops of the paper's Case 1 module (the
single-rate, batch, multirate, by-follower and sampled loops: about a minute and a half in each
worker from an empty cache). ``conftest.pytest_configure`` runs this script twice at once, each
half of the loops, and the workers then load them from the cache. Each call below is a run the
tests make too (same argument types, so the same compiled signatures).
"""

from __future__ import annotations

import sys


def part_a() -> None:
    import mascot

    problem, controller = mascot.case1(), mascot.paper_controller()
    mascot.simulate(problem, controller, t1=0.01)
    mascot.simulate_batch(problem, controller, [{}, {"agents.a2": [2.0, 2.0, -2.0, 2.0]}], t1=0.01)
    mascot.simulate(problem, controller, t1=0.01, solver=mascot.SolverOptions(multirate=True))


def part_b() -> None:
    import mascot

    problem, controller = mascot.case1(), mascot.paper_controller()
    mascot.simulate(problem, mascot.Scheme1(alpha_dot="filtered"), t1=0.01,
                    implementation=mascot.Implementation(sample_period=1e-3))  # fmt: skip
    mascot.simulate_by_follower(problem, controller, [{}], t1=0.01)
    mascot.simulate(mascot.case2(), mascot.paper_controller(), t1=0.01)


if __name__ == "__main__":
    {"a": part_a, "b": part_b}[sys.argv[1]]()
