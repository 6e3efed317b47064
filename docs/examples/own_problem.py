"""Your own problem.

Three ships of a different make (heterogeneous drag, follower 2 steering the other way) on a
graph of your own, a leader that is a sum of sinusoids, and a dead-zone that starts at t = 1 s
and whose slope drifts, built from the same small validated objects as the paper's cases.
"""

import numpy as np

import mascot
from mascot.analysis import tracking_metrics
from mascot.problem import compile_expression

# Dynamics as safe expressions (also what scenario files use); a plain NumPy function works too.
drag = compile_expression("-v/21 - k*v**3/21", ("x", "v"), {"k": [0.3, 0.25, 0.35]}, n=3)
agents = mascot.Agents(
    x0=[0.3, -0.2, 0.1],
    v0=0.0,
    a1=1.0,
    a2=[0.011, -0.011, 0.011],  # follower 2's rudder acts the other way; the controller is not told
    g=drag,
)
graph = mascot.Graph.from_edges(3, [(0, 1), (0, 2, 0.5)], leader=[0])  # 1 and 2 hear 0, 0 hears the leader
leader = mascot.Leader.sum_of_sinusoids(amplitudes=[0.4, 0.1], frequencies=[0.5, 2.0], offset=0.2)
fault = mascot.DeadZone(omega=compile_expression("1.5 - 0.3*exp(-t)", ("t",)), b_right=0.3, b_left=0.1, onset=1.0)
problem = mascot.Problem(agents, graph, leader, fault, name="three ships")

result = mascot.simulate(problem, mascot.Scheme1(), t1=30.0, solver=mascot.SolverOptions(rtol=1e-8, atol=1e-11))
print(result.status, result.message)
errors = [a["max_abs_dx_after_10s"] for a in tracking_metrics(result)["agents"]]
print("max |x_i - x_d| after 10 s:", np.round(errors, 4))
print("eigenvalues of H = L + B:", np.round(np.linalg.eigvals(graph.H), 3))
result.plot(signals=["x", "dx", "u"]).savefig("three-ships.png", dpi=110)
