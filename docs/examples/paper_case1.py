"""The paper's Case 1 (Figures 3-9).

Four nonlinear second-order followers of eq. (1) with x' = 1.5 v + x exp(-1.5 x) + 0.01 sin t,
v' = 2 uF + 0.3 sin x cos v + 0.01 cos t, the dead-zone of eq. (2), the graph of Figure 2 and
Scheme 1 with the paper's parameters, at rtol 1e-8, atol 1e-11 as `mascot reproduce` runs it.
"""

import numpy as np

import mascot
from mascot.analysis import tracking_metrics
from mascot.plotting import paper_figures

result = mascot.simulate(
    mascot.case1(), mascot.paper_controller(), t1=30.0, solver=mascot.SolverOptions(rtol=1e-8, atol=1e-11)
)
metrics = tracking_metrics(result)
print(result.status, result.stats["steps"], "steps")
for i, agent in enumerate(metrics["agents"], start=1):
    print(
        f"follower {i}: max |x_i - x_d| after 10 s = {agent['max_abs_dx_after_10s']:.4g}, "
        f"settling (|dx| <= 0.05) at {agent['settling_time_band_0.05']:.3g} s"
    )
peak = result.extrema.peak["u"]
print(f"peak |u| = {peak.max():.4g} (follower {int(np.argmax(peak)) + 1}), over every accepted step")
paper_figures(result, ".", first_number=3, label="Case 1")
