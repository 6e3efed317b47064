"""The grid that chose the margins study's reduced gains (``mascot.studies.margins.GAINS["reduced"]``).

Scheme 1 with filtered alpha-dot on the paper's Case 1, built as a 1 kHz digital controller
(nothing else), over rho1, rho2 in {1, 3, 10}, gamma1 = gamma2 in {0.1, 1}, eta1 = eta2 in
{1, 20} and tau in {0.01, 0.05} (72 runs, about 2 minutes on one core). Prints one line per run
(max |x_i - x_d| after 10 s over every accepted step, for runs that reach 30 s) and the best.

Run: ``python examples/gain_grid.py``.
"""

import itertools

import numpy as np

import mascot


def main() -> None:
    problem = mascot.case1()
    digital = mascot.Implementation(sample_period=1e-3)
    solver = mascot.SolverOptions(max_steps=200_000)
    best = None
    reached = 0
    for rho1, rho2, gamma, eta, tau in itertools.product((1.0, 3.0, 10.0), (1.0, 3.0, 10.0), (0.1, 1.0), (1.0, 20.0),
                                                         (0.01, 0.05)):  # fmt: skip
        gains = dict(rho1=rho1, rho2=rho2, gamma1=gamma, gamma2=gamma, eta1=eta, eta2=eta, tau=tau)
        controller = mascot.Scheme1(alpha_dot="filtered", **gains)
        result = mascot.simulate(problem, controller, t1=30.0, solver=solver, implementation=digital)
        error = float("nan")
        if result.status == "success":
            reached += 1
            error = float(np.max(result.extrema.window_max("dx", result.t, result.dx, 10.0)))
            if best is None or error < best[0]:
                best = (error, gains)
        print(f"{gains} {result.status} t = {result.stats['t_final']:.4g} s, max |dx| after 10 s = {error:.4g}")
    print(f"{reached} of 72 reached 30 s; best: {best}")


if __name__ == "__main__":
    main()
