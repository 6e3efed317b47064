"""Writing your own controller.

A sliding-surface controller with a Nussbaum gain, u_i = N(kappa_i) c s_i with
s_i = z_i1' + lam z_i1 and kappa_i' = c s_i^2, in one file: a frozen dataclass with its fields,
signals and state layout, and a numba kernel that reads the plant and the neighbours through
`plant` and `env`. Defining it registers it (`scheme = "surface-nussbaum"` in scenario files,
`mascot compare --schemes`); here it runs beside Scheme 1 on Case 1 with mixed directions.
"""

from dataclasses import dataclass

import numpy as np
from numba import njit

import mascot
from mascot.analysis import tracking_metrics
from mascot.interface import Signal, StateLayout, signal_rows
from mascot.params import param

SIGNALS = (
    Signal("z1", "", "consensus error z_i1", "sum_j a_ij (x_i - x_j) + b_i (x_i - x_d), eq. (12)"),
    Signal("surface", "1/s", "sliding variable s_i", "z1' + lam z1"),
    Signal("kappa", "", "Nussbaum argument kappa_i", "kappa' = c s^2"),
)
ROW = signal_rows("SurfaceSignal", SIGNALS)  # row numbers of the signals, never typed by hand


@njit
def surface_kernel(t, yc, plant, env, q, dyc, u, sig, counters):
    lam, c, code, parameter = q
    for i in range(plant.n):
        z1 = plant.pinning[i] * (env.x[i] - env.lead[0, i])
        z1dot = plant.pinning[i] * (env.xdot[i] - env.lead[1, i])
        for e in range(plant.indptr[i], plant.indptr[i + 1]):  # the neighbours follower i receives
            z1 += plant.weights[e] * (env.x[i] - env.x_nb[e])
            z1dot += plant.weights[e] * (env.xdot[i] - env.xdot[plant.indices[e]])
        s = z1dot + lam[i] * z1
        n_k, _ = env.nussbaum(code, parameter, yc[i])
        u[i] = n_k * c[i] * s
        dyc[i] = c[i] * s * s
        if sig.shape[0] > 0:  # signals are asked for at output times only
            sig[ROW.z1, i] = z1
            sig[ROW.surface, i] = s
            sig[ROW.kappa, i] = yc[i]


@dataclass(frozen=True, eq=False)
class SurfaceNussbaum(mascot.Controller, key="surface-nussbaum", label="sliding surface, Nussbaum gain"):
    """u_i = N(kappa_i) c s_i, kappa_i' = c s_i^2, s_i = z_i1' + lam z_i1."""

    lam: np.ndarray = param(2.0, "slope of the sliding surface", kind="per_agent", positive=True)
    c: np.ndarray = param(1.0, "gain", kind="per_agent", positive=True)
    nussbaum: mascot.Nussbaum = param(kind="nussbaum", doc="N(kappa)", default_factory=mascot.KappaSquaredCos)
    kappa_0: np.ndarray = param(0.5, "initial kappa_i", kind="per_agent")
    name: str = "surface-nussbaum"

    signals = SIGNALS
    extrema_signals = ("kappa",)

    def layout(self, n):
        return StateLayout(("kappa", 1))

    def initial_state(self, n):
        return np.broadcast_to(np.asarray(self.kappa_0, dtype=float), (n,)).copy()

    def pack(self, problem):
        n = problem.n
        lam, c = (np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy() for v in (self.lam, self.c))
        return lam, c, np.int64(self.nussbaum.code), float(self.nussbaum.parameter)


SurfaceNussbaum.kernel = surface_kernel

problem = mascot.case1(a1=1.5 * np.array([1, -1, 1, 1]), a2=2.0 * np.array([1, 1, -1, 1]))
for controller in (SurfaceNussbaum(lam=2.0, c=5.0), mascot.paper_controller()):
    result = mascot.simulate(problem, controller, t1=30.0)
    errors = [a["max_abs_dx_after_10s"] for a in tracking_metrics(result)["agents"]]
    print(f"{controller.name:>17}: {result.status}, max |x_i - x_d| after 10 s = {np.round(errors, 4)}, "
          f"peak |u| = {result.extrema.peak['u'].max():.3g}")  # fmt: skip
    if controller.name == "surface-nussbaum":
        result.plot(signals=["x", "dx", "kappa"]).savefig("surface-nussbaum.png", dpi=110)
