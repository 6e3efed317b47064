"""A digital, networked controller.

Scheme 1 with the filtered alpha-dot and reduced gains, sampled every 1 ms with noisy sensors,
a 2 ms network delay, 5 % message loss and event-triggered broadcasting, on Case 1.
"""

import numpy as np

import mascot
from mascot.analysis import tracking_metrics
from mascot.studies.margins import GAINS

problem = mascot.case1()
controller = mascot.Scheme1(alpha_dot="filtered", **GAINS["reduced"])  # rho1 3, rho2 10, gamma 1, eta 20
digital = mascot.Implementation(
    sample_period=1e-3, noise_x=1e-4, noise_v=1e-4, delay=2e-3, loss=0.05, trigger="event", trigger_c0=1e-3
)
result = mascot.simulate(problem, controller, t1=30.0, implementation=digital)
print(result.status, result.stats["samples"], "samples;", result.sampled.transmissions, "broadcasts per follower")
print(f"follower 1's mean time between broadcasts: {result.sampled.inter_event_times(0).mean() * 1e3:.2f} ms")
errors = [a["max_abs_dx_after_10s"] for a in tracking_metrics(result)["agents"]]
print("max |x_i - x_d| after 10 s:", np.round(errors, 3))
result.plot(signals=["x", "dx", "u"]).savefig("digital.png", dpi=110)
