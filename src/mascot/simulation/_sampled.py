"""The compiled sample loop of a digital, networked controller (``Implementation`` with T > 0).

``run_sampled``, ``derive_held`` and ``measure_and_communicate`` are written here but compiled in
each generated plant module (``_plant.py``), where ``controller_kernel``, ``rhs_held`` (the plant
with the held input), ``advance_held`` (the solver over ``rhs_held``), ``leader_eval``,
``nussbaum`` and ``Env`` are globals. Between two samples the solver integrates the plant (and,
with ``discretisation = "hold"``, the controller's ODEs on the held inputs); it restarts at
every sample and never steps across one.

Random draws come from a counter-based generator (splitmix64 of seed, stream, sample and
index), so a run is reproducible, independent of the order of evaluation, and needs no stored
noise: stream 1 and 2 the noise on x and v (normal draws use streams 11, 12 and 21, 22), stream
3 the losses (indexed by the sample a message was sent and its link).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._compiled import leader_eval
from ..interface import Env
from ._byfollower import Coupled
from ._generated import advance_held, controller_kernel, env_nussbaum, rhs_held
from ._monitor import DIVERGED, RUNNING, SUCCESS, classify_failure
from ._solver import Block, whole
from .numerics.dense import no_feed
from .numerics.step import ST_STATUS

STREAM_X, STREAM_V, STREAM_LOSS = 1, 2, 3
# The logarithmic quantiser maps |v| below this to 0 (its levels there are not normal float64s).
LOG_FLOOR = 1e-300
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@njit(cache=True)
def _mix(z):
    z = z + _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def uniform01(seed, stream, k, i):
    """A uniform draw in [0, 1) determined by (seed, stream, k, i)."""
    z = _mix(np.uint64(seed))
    z = _mix(z ^ np.uint64(stream))
    z = _mix(z ^ np.uint64(k))
    z = _mix(z ^ np.uint64(i))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def normal01(seed, stream, k, i):
    """A standard normal draw determined by (seed, stream, k, i) (Box-Muller)."""
    u1 = uniform01(seed, 10 * stream + 1, k, i)
    u2 = uniform01(seed, 10 * stream + 2, k, i)
    return math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)


@njit(cache=True)
def quantise(value, kind, q):
    """Uniform (kind 0: q round(v / q)) or logarithmic (kind 1: level +-q^j, 0 below ``LOG_FLOOR``)
    quantiser; q = 0: none."""
    if q <= 0.0 or not math.isfinite(value):
        return value
    if kind == 0:
        ratio = value / q
        if abs(ratio) >= 2.0**52:
            # A whole number of steps at float precision already (math.floor's int64 would wrap
            # past 2**63 and flip the sign; value / q may even overflow to inf).
            return value
        return q * math.floor(ratio + 0.5)
    if abs(value) < LOG_FLOOR:
        return 0.0  # below every representable level
    # Levels q^j; v maps to q^j when q^j / (1 + delta) < |v| <= q^j / (1 - delta).
    delta = (1.0 - q) / (1.0 + q)
    j = math.floor(math.log(abs(value) * (1.0 - delta)) / math.log(q))
    level = math.pow(q, float(j))
    return level if value > 0.0 else -level


class SampleGroup(NamedTuple):
    """The followers a sample loop solves: every one (``simulate``), or one solved alone with the
    followers it hears read from their own solves (``simulate_by_follower``). Between samples the
    held input decouples the followers, so a group is stepped on its own as the block ``block``
    (its states within the integrated span) through ``ctx`` (a ``Coupled`` with nobody fed).

    ``controller``: the offsets (from 2n) of the group's controller states; ``heard``: the
    followers whose x and v at sample k are ``xs[k]``, ``vs[k]`` (read before the sample is
    taken); the group's own are written there when ``xs`` has rows."""

    ctx: Coupled
    block: Block
    controller: np.ndarray
    heard: np.ndarray
    xs: np.ndarray
    vs: np.ndarray


def sample_group(p, counters, y, span, n, agents, own, controller, heard, xs, vs) -> SampleGroup:
    """The ``SampleGroup`` of followers ``agents`` (of n) with states ``own`` (indices below ``span``)."""
    agents = np.ascontiguousarray(agents, dtype=np.int64)
    own = np.ascontiguousarray(own, dtype=np.int64)
    nobody = np.zeros(0, dtype=np.int64)
    ctx = Coupled(p, counters, agents, agents, own, nobody, nobody, n, no_feed(False), y[:span].copy(), np.zeros(span))
    return SampleGroup(ctx, whole(span)._replace(own=own), np.ascontiguousarray(controller, dtype=np.int64),
                       np.ascontiguousarray(heard, dtype=np.int64), xs, vs)  # fmt: skip


def network_group(p, counters, y, span, n) -> SampleGroup:
    """Every follower, every state of the span (the whole network's sample loop)."""
    empty = np.zeros((0, n))
    return sample_group(p, counters, y, span, n, np.arange(n), np.arange(span), np.arange(y.size - 2 * n),
                        np.zeros(0, np.int64), empty, empty)  # fmt: skip


def evaluate_held(ctx, t, y, dy, sig):
    """The held closed loop of the block's followers (``Coupled``: the block into the full
    state, its derivative back)."""
    stage = ctx.stage
    block = ctx.block
    for q in range(block.size):
        stage[block[q]] = y[q]
    rhs_held(t, stage, ctx.p, ctx.deriv, sig, ctx.counters, ctx.agents)
    for q in range(block.size):
        dy[q] = ctx.deriv[block[q]]


def measure_and_communicate(k, tk, y, plant, S):
    """Sample k: measure, broadcast (when triggered) and receive what has arrived, into ``S``."""
    n = plant.n
    indices = plant.indices
    n_edges = indices.size
    for i in range(n):
        x = y[i]
        v = y[n + i]
        if S.std_x[i] > 0.0:
            if S.noise_kind == 0:
                x += S.std_x[i] * normal01(S.seed, STREAM_X, k, i)
            else:
                x += S.std_x[i] * (2.0 * uniform01(S.seed, STREAM_X, k, i) - 1.0)
        if S.std_v[i] > 0.0:
            if S.noise_kind == 0:
                v += S.std_v[i] * normal01(S.seed, STREAM_V, k, i)
            else:
                v += S.std_v[i] * (2.0 * uniform01(S.seed, STREAM_V, k, i) - 1.0)
        S.xm[i] = quantise(x, S.qm_kind, S.q_x)
        S.vm[i] = quantise(v, S.qm_kind, S.q_v)
    slot = k % S.depth
    xd, xd1, xd2 = leader_eval(tk, plant.leader)
    S.buf_lead[slot, 0] = quantise(xd, S.qm_kind, S.q_net)
    S.buf_lead[slot, 1] = quantise(xd1, S.qm_kind, S.q_net)
    S.buf_lead[slot, 2] = quantise(xd2, S.qm_kind, S.q_net)
    for j in range(n):
        send = True
        if S.event and k > 0:
            threshold = S.c0 + S.c1 * math.exp(-S.decay * (tk - S.t0)) + S.sigma * abs(S.xm[j])
            send = abs(S.xm[j] - S.last_x[j]) >= threshold
        S.buf_sent[slot, j] = send
        if send:
            S.last_x[j] = S.xm[j]
            S.last_v[j] = S.vm[j]
            S.buf_x[slot, j] = quantise(S.xm[j], S.qm_kind, S.q_net)
            S.buf_v[slot, j] = quantise(S.vm[j], S.qm_kind, S.q_net)
            S.transmissions[j] += 1
            S.sent[k, j] = 1
    for e in range(n_edges + n):
        m = k - S.delay[e]
        if m < 0:
            continue  # nothing has arrived yet: the receiver holds the value at t0
        ms = m % S.depth
        if e < n_edges:
            j = indices[e]
            arrived = S.buf_sent[ms, j]
        else:
            arrived = True
        if arrived:
            S.due[e] += 1
        if arrived and S.loss[e] > 0.0:
            arrived = uniform01(S.seed, STREAM_LOSS, m, e) >= S.loss[e]
        if arrived:
            S.arrived[e] += 1
            if e < n_edges:
                S.x_nb[e] = S.buf_x[ms, j]
                S.v_nb[e] = S.buf_v[ms, j]
            else:
                for r in range(3):
                    S.lead[r, e - n_edges] = S.buf_lead[ms, r]


def run_sampled(y, fy, st, t1, k_stop, grid, out, p, opts, counters, mon, group):
    """Samples S.progress[0] to k_stop - 1: measure, communicate, run the controller, hold u, integrate.

    ``opts``: the ``StepOptions`` of the solves between samples; ``group``: the ``SampleGroup``
    solved. Returns RUNNING when it paused at k_stop (call again to resume), else the final status.
    """
    plant, q, work, S = p
    n = plant.n
    size = y.size
    ps = 2 * n
    span = ps if S.euler else size
    sig = mon.signals
    integrand_rows = mon.integrand_rows
    previous = mon.previous
    period = S.period
    agents = group.ctx.agents
    recording = group.xs.shape[0] > 0
    status = RUNNING
    finished = False
    gr = S.progress[1]
    for k in range(S.progress[0], min(S.n_samples, k_stop)):
        tk = S.t0 + k * period
        t_next = S.t0 + (k + 1) * period
        last = k == S.n_samples - 1 or t_next >= t1
        if last:
            t_next = t1
        for j in group.heard:
            y[j] = group.xs[k, j]
            y[n + j] = group.vs[k, j]
        if recording:
            for i in agents:
                group.xs[k, i] = y[i]
                group.vs[k, i] = y[n + i]
        measure_and_communicate(k, tk, y, plant, S)
        env = Env(S.xm, S.vm, S.zeros, S.zeros, S.lead, env_nussbaum, S.x_nb, S.v_nb, agents)
        controller_kernel(tk, y[ps:], plant, env, q, S.dyc, S.u_raw, S.sigc, counters)
        for i in agents:
            u = S.u_raw[i]
            if S.rate[i] > 0.0:
                step = S.rate[i] * period
                u = min(max(u, S.u[i] - step), S.u[i] + step)
            S.u[i] = quantise(u, S.qu_kind, S.q_u)
        S.clock[0] = tk
        # What is held over [t_k, t_k+1), for the output times there (an output time within
        # 1e-9 T of t_k+1, such as 0.03 against 300 x 1e-4 = 0.030000000000000002, is at t_k+1).
        while gr < grid.size and (grid[gr] < t_next - 1e-9 * period or last):
            S.rec_tk[gr] = tk
            for i in range(n):
                S.rec_u[gr, i] = S.u[i]
                S.rec_xm[gr, i] = S.xm[i]
                S.rec_vm[gr, i] = S.vm[i]
                for r in range(3):
                    S.rec_lead[gr, r, i] = S.lead[r, i]
            for e in range(S.x_nb.size):
                S.rec_x_nb[gr, e] = S.x_nb[e]
                S.rec_v_nb[gr, e] = S.v_nb[e]
            if S.euler:
                for j in range(ps, size):
                    out[gr, j] = y[j]
            gr += 1
        # Restart at t_k with the new u: its derivative, and the integrands' values after the jump.
        rhs_held(tk, y[:span], p, fy[:span], sig, counters, agents)
        for i in agents:
            previous[0, i] = abs(sig[integrand_rows[0], i])
            previous[1, i] = sig[integrand_rows[1], i]
        st[ST_STATUS] = RUNNING
        advance_held(group.ctx, y[:span], fy[:span], st, t_next, t_next, grid, out, opts, mon, group.block)
        status = int(st[ST_STATUS])
        S.progress[0] = k + 1
        S.progress[1] = gr
        if status != SUCCESS:
            break
        # The controller's update from t_k to t_k+1 (Euler; with "hold", only its sampled blocks).
        bad = False
        for j in group.controller:
            if S.euler or S.discrete[j]:
                y[ps + j] += period * S.dyc[j]
            if not (abs(y[ps + j]) <= opts.max_abs):
                bad = True
        if bad:
            rhs_held(t_next, y[:span], p, fy[:span], sig, counters, agents)
            status = classify_failure(DIVERGED, t_next, y, fy, mon)
            st[ST_STATUS] = status
            break
        if last:
            finished = True
            break
    if status == SUCCESS and not finished:
        status = RUNNING  # paused at k_stop, not at t1
        st[ST_STATUS] = RUNNING
    return status


def derive_held(times, states, p, signals, derivatives, counters):
    """Every signal at the output times, from the values held there (``S.rec_*``)."""
    plant, q, work, S = p
    n = plant.n
    for g in range(times.size):
        S.clock[0] = S.rec_tk[g]
        for i in range(n):
            S.u[i] = S.rec_u[g, i]
            S.xm[i] = S.rec_xm[g, i]
            S.vm[i] = S.rec_vm[g, i]
            for r in range(3):
                S.lead[r, i] = S.rec_lead[g, r, i]
        for e in range(S.x_nb.size):
            S.x_nb[e] = S.rec_x_nb[g, e]
            S.v_nb[e] = S.rec_v_nb[g, e]
        rhs_held(times[g], states[g], p, derivatives[g], signals[g], counters, plant.followers)
