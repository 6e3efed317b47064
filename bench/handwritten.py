"""Benchmark: mascot's compiled solver against a plain hand-written numba Dormand-Prince 5(4) of Case 1.

Run by hand: ``python bench/handwritten.py [--repeat N] [--t1 T]``. The baseline below is written
for this one problem and shares no code with mascot: Case 1's four followers, the graph of
Figure 2, the dead-zone of eq. (2), Scheme 1 with the paper's gains and exact alpha-dot, eq.
(12)-(42), N(k) = k^2 cos k, the six-rule fuzzy basis (each rule's exp computed, log-space
normalisation), in one numba function; and SciPy's RK45 step control (the same tableau, error
norm, safety factor and step bounds as mascot) in a loop around it. Both integrate 30 s at rtol
1e-6, atol 1e-9 from the same initial state; the table gives their steps, right-hand-side
evaluations and the time per evaluation (best of ``--repeat``, same process, compile excluded),
and the last line ``ratio: mascot / baseline``. A third row runs Scheme 1 with a kernel that
allocates an array per call (``bench/_allocating.py``), which mascot compiles with numba's
reference counting (same numbers, checked).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np
from _allocating import AllocatingScheme1
from numba import njit

N = 4
M = 6
CENTRES = np.array([2.5, 1.5, 0.5, -0.5, -1.5, -2.5])
# Figure 2: follower 1 hears the leader, 2 hears 1, 3 and 4 hear 2 (followers from 0 here).
NEIGHBOUR = np.array([-1, 0, 1, 1])
PIN = np.array([1.0, 0.0, 0.0, 0.0])
A1, A2 = 1.5, 2.0
OMEGA, B_RIGHT, B_LEFT = 1.5, 0.3, 0.1
RHO1, RHO2, GAMMA1, GAMMA2, ETA1, ETA2, EPS1, EPS2, THETA = 50.0, 10.0, 10.0, 10.0, 20.0, 20.0, 0.1, 0.1, 0.01
M1 = M + 1
# State: x (4), v (4), kappa1 (4), kappa2 (4), W1 (4 x 7), W2 (4 x 7) = 72.
OX, OV, OK1, OK2, OW1, OW2 = 0, N, 2 * N, 3 * N, 4 * N, 4 * N + N * M1
SIZE = 4 * N + 2 * N * M1


@njit(cache=True)
def case1_rhs(t, y, dy):
    xd = 0.2 + 0.5 * math.sin(t)
    xd1 = 0.5 * math.cos(t)
    xd2 = -0.5 * math.sin(t)
    xdot = np.empty(N)
    for i in range(N):
        xi = y[OX + i]
        xdot[i] = A1 * y[OV + i] + xi * math.exp(-1.5 * xi) + 0.01 * math.sin(t)
        dy[OX + i] = xdot[i]
    logit = np.empty(M)
    phi = np.empty(M)
    for i in range(N):
        xi = y[OX + i]
        vi = y[OV + i]
        j = NEIGHBOUR[i]
        if j < 0:
            z1 = PIN[i] * (xi - xd)
            z1dot = PIN[i] * (xdot[i] - xd1)
        else:
            z1 = xi - y[OX + j]
            z1dot = xdot[i] - xdot[j]
        # Fuzzy inputs X = [x_i, v_i, (x_j), x_d]; phi = softmax of the summed log-memberships.
        top = -1e300
        for l in range(M):
            c = CENTRES[l]
            s = (xi - c) ** 2 + (vi - c) ** 2 + (xd - c) ** 2
            if j >= 0:
                s += (y[OX + j] - c) ** 2
            logit[l] = -0.5 * s
            top = max(top, logit[l])
        total = 0.0
        for l in range(M):
            phi[l] = math.exp(logit[l] - top)
            total += phi[l]
        # d log mu / dt along everything but v_i', and d log mu / d v_i.
        mean_d = 0.0
        mean_v = 0.0
        dlog = np.empty(M)
        vlog = np.empty(M)
        for l in range(M):
            phi[l] /= total
            c = CENTRES[l]
            d = -(xi - c) * xdot[i] - (xd - c) * xd1
            if j >= 0:
                d -= (y[OX + j] - c) * xdot[j]
            dlog[l] = d
            vlog[l] = -(vi - c)
            mean_d += phi[l] * d
            mean_v += phi[l] * vlog[l]
        w1 = OW1 + i * M1
        w2 = OW2 + i * M1
        th1 = math.tanh(EPS1 * z1 / THETA)
        last1 = EPS1 * th1 - xd1
        s1 = y[w1 + M] * last1 + RHO1 * z1
        for l in range(M):
            s1 += y[w1 + l] * phi[l]
        k1 = y[OK1 + i]
        n1 = k1 * k1 * math.cos(k1)
        dn1 = 2.0 * k1 * math.cos(k1) - k1 * k1 * math.sin(k1)
        alpha = n1 * s1
        k1dot = z1 * s1
        z2 = vi - alpha
        w1dot_phi = 0.0
        for l in range(M):
            wd = GAMMA1 * (phi[l] * z1 - ETA1 * y[w1 + l])
            dy[w1 + l] = wd
            w1dot_phi += wd * phi[l]
        wd = GAMMA1 * (last1 * z1 - ETA1 * y[w1 + M])
        dy[w1 + M] = wd
        w1dot_phi += wd * last1
        dy[OK1 + i] = k1dot
        th2 = math.tanh(EPS2 * z2 / THETA)
        last2 = EPS2 * th2
        r = y[w2 + M] * last2 + (0.5 + RHO2) * z2
        for l in range(M):
            r += y[w2 + l] * phi[l]
        k2 = y[OK2 + i]
        n2 = k2 * k2 * math.cos(k2)
        # Exact alpha' = p + q v_i' with v_i' = a2 DZ(n2 (r - alpha')) + g_i + delta_2.
        ds1 = w1dot_phi + RHO1 * z1dot + y[w1 + M] * (EPS1 * EPS1 / THETA * (1.0 - th1 * th1) * z1dot - xd2)
        dphi_v = 0.0
        for l in range(M):
            ds1 += y[w1 + l] * phi[l] * (dlog[l] - mean_d)
            dphi_v += y[w1 + l] * phi[l] * (vlog[l] - mean_v)
        p = dn1 * k1dot * s1 + n1 * ds1
        q = n1 * dphi_v
        gd = 0.3 * math.sin(xi) * math.cos(vi) + 0.01 * math.cos(t)
        c0 = p + q * gd
        k = q * A2
        # The root of y = c0 + k DZ(n2 (r - y)) piece by piece, the nearest to c0 when several.
        best = math.inf
        alpha_dot = c0
        u_try = n2 * (r - c0)
        if -B_LEFT < u_try < B_RIGHT:
            best = 0.0
        den = 1.0 + k * OMEGA * n2
        if den != 0.0:
            yr = (c0 + k * OMEGA * (n2 * r - B_RIGHT)) / den
            if n2 * (r - yr) >= B_RIGHT and abs(yr - c0) < best:
                best = abs(yr - c0)
                alpha_dot = yr
            yl = (c0 + k * OMEGA * (n2 * r + B_LEFT)) / den
            if n2 * (r - yl) <= -B_LEFT and abs(yl - c0) < best:
                alpha_dot = yl
        s2 = r - alpha_dot
        u = n2 * s2
        if u >= B_RIGHT:
            uf = OMEGA * (u - B_RIGHT)
        elif u <= -B_LEFT:
            uf = OMEGA * (u + B_LEFT)
        else:
            uf = 0.0
        dy[OV + i] = A2 * uf + gd
        dy[OK2 + i] = z2 * s2
        for l in range(M):
            dy[w2 + l] = GAMMA2 * (phi[l] * z2 - ETA2 * y[w2 + l])
        dy[w2 + M] = GAMMA2 * (last2 * z2 - ETA2 * y[w2 + M])


@njit(cache=True)
def dp5(y0, t1, rtol, atol):
    """SciPy's RK45 (Dormand-Prince 5(4)) with its step control; returns (y(t1), steps, evaluations)."""
    a21 = 1 / 5
    a31, a32 = 3 / 40, 9 / 40
    a41, a42, a43 = 44 / 45, -56 / 15, 32 / 9
    a51, a52, a53, a54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
    a61, a62, a63, a64, a65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
    b1, b3, b4, b5, b6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
    e1, e3, e4, e5, e6, e7 = -71 / 57600, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40
    n = y0.size
    y = y0.copy()
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    k5 = np.empty(n)
    k6 = np.empty(n)
    k7 = np.empty(n)
    stage = np.empty(n)
    y_new = np.empty(n)
    case1_rhs(0.0, y, k1)
    nfev = 1
    # Hairer, Norsett & Wanner's starting step, as scipy's select_initial_step.
    d0 = 0.0
    d1 = 0.0
    for i in range(n):
        sc = atol + abs(y[i]) * rtol
        d0 += (y[i] / sc) ** 2
        d1 += (k1[i] / sc) ** 2
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    for i in range(n):
        stage[i] = y[i] + h0 * k1[i]
    case1_rhs(h0, stage, k2)
    nfev += 1
    d2 = 0.0
    for i in range(n):
        sc = atol + abs(y[i]) * rtol
        d2 += ((k2[i] - k1[i]) / sc) ** 2
    d2 = math.sqrt(d2 / n) / h0
    h1 = max(1e-6, h0 * 1e-3) if (d1 <= 1e-15 and d2 <= 1e-15) else (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    h = min(100 * h0, h1, t1)
    t = 0.0
    steps = 0
    while t < t1:
        rejected = False
        while True:
            t_new = min(t + h, t1)
            hh = t_new - t
            for i in range(n):
                stage[i] = y[i] + hh * a21 * k1[i]
            case1_rhs(t + hh / 5, stage, k2)
            for i in range(n):
                stage[i] = y[i] + hh * (a31 * k1[i] + a32 * k2[i])
            case1_rhs(t + 3 * hh / 10, stage, k3)
            for i in range(n):
                stage[i] = y[i] + hh * (a41 * k1[i] + a42 * k2[i] + a43 * k3[i])
            case1_rhs(t + 4 * hh / 5, stage, k4)
            for i in range(n):
                stage[i] = y[i] + hh * (a51 * k1[i] + a52 * k2[i] + a53 * k3[i] + a54 * k4[i])
            case1_rhs(t + 8 * hh / 9, stage, k5)
            for i in range(n):
                stage[i] = y[i] + hh * (a61 * k1[i] + a62 * k2[i] + a63 * k3[i] + a64 * k4[i] + a65 * k5[i])
            case1_rhs(t + hh, stage, k6)
            for i in range(n):
                y_new[i] = y[i] + hh * (b1 * k1[i] + b3 * k3[i] + b4 * k4[i] + b5 * k5[i] + b6 * k6[i])
            case1_rhs(t_new, y_new, k7)
            nfev += 6
            err = 0.0
            for i in range(n):
                sc = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                ei = e1 * k1[i] + e3 * k3[i] + e4 * k4[i] + e5 * k5[i] + e6 * k6[i] + e7 * k7[i]
                err += (hh * ei / sc) ** 2
            err = math.sqrt(err / n)
            if err < 1.0:
                factor = 10.0 if err == 0.0 else min(10.0, 0.9 * err**-0.2)
                if rejected:
                    factor = min(factor, 1.0)
                h = hh * factor
                break
            h = hh * max(0.2, 0.9 * err**-0.2)
            rejected = True
        t = t_new
        steps += 1
        for i in range(n):
            y[i] = y_new[i]
            k1[i] = k7[i]
    return y, steps, nfev


def initial_state() -> np.ndarray:
    y = np.full(SIZE, 0.01)  # kappa(0) = 0.01, every W entry 0.01
    y[OX : OX + N] = [0.25, 0.15, 0.1, 0.35]
    y[OV : OV + N] = 0.0
    return y


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--t1", type=float, default=30.0)
    args = parser.parse_args()

    import mascot
    from mascot.simulation._engine import initial_state as mascot_initial_state

    problem, controller = mascot.case1(), mascot.paper_controller("exact")
    solver = mascot.SolverOptions(method="RK45", rtol=1e-6, atol=1e-9)
    y0 = initial_state()
    assert np.array_equal(np.sort(y0), np.sort(mascot_initial_state(problem, controller))), "initial states differ"

    fields = {field.name: getattr(controller, field.name) for field in dataclasses.fields(controller)}
    allocating = AllocatingScheme1(**fields)
    dp5(y0, args.t1, 1e-6, 1e-9)  # compile
    mascot.simulate(problem, controller, t1=args.t1, solver=solver)
    mascot.simulate(problem, allocating, t1=args.t1, solver=solver)
    base, ours, counted = [], [], []
    for _ in range(args.repeat):
        start = time.perf_counter()
        y_end, steps, nfev = dp5(y0, args.t1, 1e-6, 1e-9)
        base.append(time.perf_counter() - start)
        result = mascot.simulate(problem, controller, t1=args.t1, solver=solver)
        ours.append(result.stats["solve_time_s"])
        other = mascot.simulate(problem, allocating, t1=args.t1, solver=solver)
        counted.append(other.stats["solve_time_s"])
    assert np.array_equal(other.states, result.states), "the counted build computed other numbers"
    b, o, c = min(base), min(ours), min(counted)
    m_steps, m_nfev = result.stats["steps"], result.stats["nfev"]
    print(f"Case 1, {args.t1:g} s, RK45 rtol 1e-6 atol 1e-9, exact alpha-dot; best of {args.repeat}, same process")
    print()
    print("| implementation | solve time (s) | steps | RHS evaluations | µs per evaluation |")
    print("|---|---|---|---|---|")
    print(f"| hand-written numba DP5 (baseline) | {b:.4f} | {steps} | {nfev} | {1e6 * b / nfev:.3f} |")
    print(f"| mascot `simulate`, solver loop | {o:.4f} | {m_steps} | {m_nfev} | {1e6 * o / m_nfev:.3f} |")
    print(f"| mascot, a kernel that allocates (counted build) | {c:.4f} | {other.stats['steps']} | "
          f"{other.stats['nfev']} | {1e6 * c / other.stats['nfev']:.3f} |")  # fmt: skip
    print()
    print(f"max |x_baseline(t1) - x_mascot(t1)|: {np.abs(y_end[:N] - result.x[-1]).max():.2e}")
    print(f"ratio: {o / b:.2f}")


if __name__ == "__main__":
    main()
