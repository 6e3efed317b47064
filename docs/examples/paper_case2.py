"""The paper's Case 2: ship steering (Figures 10-16).

Four ships x_i1' = x_i2, x_i2' = (0.23/21) uF - x_i2/21 - 0.3 x_i2^3/21 behind the dead-zone of
eq. (2), with the graph, leader and parameters of Case 1, at rtol 1e-8, atol 1e-11.
"""

import numpy as np

import mascot
from mascot.analysis import tracking_metrics
from mascot.plotting import paper_figures

result = mascot.simulate(
    mascot.case2(), mascot.paper_controller(), t1=30.0, solver=mascot.SolverOptions(rtol=1e-8, atol=1e-11)
)
metrics = tracking_metrics(result)
print(result.status, result.stats["steps"], "steps")
errors = [a["max_abs_dx_after_10s"] for a in metrics["agents"]]
print("max |x_i - x_d| after 10 s:", np.round(errors, 4))
print(f"worst settling time (|dx| <= 0.05): {metrics['overall']['settling_time_band_0.05']:.3g} s")
print(f"peak |u| = {result.extrema.peak['u'].max():.4g}, peak kappa_i2 = {result.extrema.peak['kappa2'].max():.4g}")
paper_figures(result, ".", first_number=10, label="Case 2")
