"""A first simulation.

The paper's Case 1 with follower 2's first-layer gain and follower 3's input gain negative
(control directions the controller does not know), simulated, checked and plotted.
"""

import numpy as np

import mascot
from mascot.analysis import tracking_metrics

problem = mascot.case1(a1=1.5 * np.array([1, -1, 1, 1]), a2=2.0 * np.array([1, 1, -1, 1]))
controller = mascot.paper_controller(alpha_dot="exact")
result = mascot.simulate(problem, controller, t1=30.0, saveat=0.01)
print(result.status, result.stats["steps"], "steps")

metrics = tracking_metrics(result)  # extrema and integrals over every accepted solver step
print("max |x_i - x_d| after 10 s:", np.round([a["max_abs_dx_after_10s"] for a in metrics["agents"]], 4))
print("peak |u| of each follower:", np.round(result.extrema.peak["u"], 1))

checked = mascot.simulate(problem, controller, t1=30.0, verify=True)  # again at rtol and atol / 100
print(checked.verification.summary())

frame = result.to_pandas()  # one row per time and follower
print(frame.head(3).to_string())
fig = result.plot(signals=["x", "dx", "u"])
fig.savefig("mixed-directions.png", dpi=110)
