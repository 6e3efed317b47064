"""How the controller is built: a sample period, sensors, an actuator interface and a network.

``Implementation()`` (sample_period 0) is the paper's ideal loop: continuous in time, exact
measurements, instant lossless communication. With ``sample_period = T > 0`` every controller
runs at t_k = t0 + kT on sampled, possibly noisy and quantised measurements, hears its
neighbours and the leader over links with delay and loss (only when they broadcast, with an
event trigger), and issues u_k, held until t_{k+1} (zero-order hold); the plant is integrated
continuously between the samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import as_float_array, choice, finite_scalar, per_agent, positive
from ..params import param

__all__ = ["Implementation", "Link", "SampledData", "DISCRETISATIONS", "TRIGGERS"]

DISCRETISATIONS = ("euler", "hold")
NOISES = ("normal", "uniform")
QUANTISERS = ("uniform", "log")
TRIGGERS = ("periodic", "event")
# Codes read by the compiled sample loop (``_sampled.py``).
NOISE_CODES = {"normal": 0, "uniform": 1}
QUANTISER_CODES = {"uniform": 0, "log": 1}
# A delay within this fraction of a sample of a whole number of samples counts as that number.
WHOLE_SAMPLES = 1e-9


@dataclass(frozen=True)
class Link:
    """One link's own delay and loss: what ``receiver`` hears of ``sender`` (followers from 0, or "leader").

    Parameters
    ----------
    receiver : int
        The follower that receives (from 0).
    sender : int or "leader"
        The neighbour it hears (an edge of the graph), or the leader.
    delay, loss : float or None
        This link's delay (s, whole samples) and loss probability; None takes the
        ``Implementation``'s value.
    """

    receiver: int
    sender: int | str
    delay: float | None = None
    loss: float | None = None

    def __post_init__(self) -> None:
        if isinstance(self.receiver, bool) or not isinstance(self.receiver, (int, np.integer)) or self.receiver < 0:
            raise ValueError(f"link.receiver: expected a follower index >= 0 (from 0), got {self.receiver!r}")
        if self.sender != "leader" and (
            isinstance(self.sender, bool) or not isinstance(self.sender, (int, np.integer)) or self.sender < 0
        ):
            raise ValueError(f"link.sender: expected a follower index >= 0 (from 0) or 'leader', got {self.sender!r}")
        if self.delay is not None:
            _nonnegative("link.delay", self.delay)
        if self.loss is not None:
            _probability("link.loss", self.loss)


def _nonnegative(name: str, value) -> float:
    value = finite_scalar(name, value)
    if value < 0:
        raise ValueError(f"{name}: must be >= 0, got {value:g}")
    return value


def _probability(name: str, value) -> float:
    value = finite_scalar(name, value)
    if not 0.0 <= value < 1.0:
        raise ValueError(f"{name}: a probability in [0, 1) is needed, got {value:g}")
    return value


@dataclass(frozen=True)
class Implementation:
    """A digital, networked implementation of the controller (``sample_period = 0``: the ideal loop).

    Quantisers: ``uniform`` with step q gives q round(v / q); ``log`` with density rho in (0, 1)
    gives the nearest level +-rho^j in the sense of the sector |Q(v) - v| <= delta |v|, delta =
    (1 - rho) / (1 + rho). A quantiser parameter of 0 switches it off. Event trigger: follower j
    broadcasts at t_k when |x_j - x^_j| >= trigger_c0 + trigger_c1 exp(-trigger_decay (t_k - t0))
    + trigger_sigma |x_j| (x^_j: its last broadcast value), so a zero threshold broadcasts at
    every sample; the leader broadcasts at every sample. Before a link's first message arrives
    the receiver holds the sender's value at t0.

    Parameters
    ----------
    sample_period : float
        T (s); 0 is the continuous, ideal loop (and then every other setting must be off).
    discretisation : {"euler", "hold"}
        ``euler``: the controller's states advance by forward Euler at T (what a microcontroller
        runs); ``hold``: its ODEs are integrated with the sampled inputs held.
    noise, noise_x, noise_v : str, float or array_like
        ``normal`` (noise_x, noise_v are the std) or ``uniform`` (they are the bounds) noise on
        each follower's measured x_i and v_i.
    seed : int
        Seed of the noise and of the message losses (a run is reproducible).
    measurement_quantiser, quantise_x, quantise_v, quantise_network : str, float
        Quantiser kind (``uniform`` or ``log``) and its step or density for the measured x, v
        and for every message (0: none).
    control_quantiser, quantise_u : str, float
        The same for u.
    rate_limit : float or array_like
        r with |u_k - u_(k-1)| <= r T, from u = 0 before the first sample (0: none).
    delay, loss : float
        Delay (s, a whole number of samples) and loss probability of every link.
    trigger, trigger_c0, trigger_c1, trigger_decay, trigger_sigma : str, float
        ``periodic`` or ``event`` broadcasting, and the event threshold's parts.
    links : tuple of Link
        Links with their own delay or loss.
    """

    sample_period: float = param(0.0, "controller sample period T (s); 0: the continuous, ideal loop", nonnegative=True)
    discretisation: str = param(
        "euler", "euler: forward Euler of the adaptive laws at T; hold: their ODEs integrated with the samples "
        "held", kind="choice", options=DISCRETISATIONS,
    )  # fmt: skip
    noise: str = param("normal", "measurement noise: normal (noise_* are std) or uniform (bounds)", kind="choice",
                       options=NOISES)  # fmt: skip
    noise_x: ArrayLike = param(0.0, "noise on each follower's measured x_i", kind="per_agent", nonnegative=True)
    noise_v: ArrayLike = param(0.0, "noise on each follower's measured v_i", kind="per_agent", nonnegative=True)
    seed: int = param(0, "seed of the noise and of the message losses", kind="integer", nonnegative=True)
    measurement_quantiser: str = param("uniform", "quantiser of x, v and messages: uniform or log", kind="choice",
                                       options=QUANTISERS)  # fmt: skip
    quantise_x: float = param(0.0, "measured x: uniform step or log density (0: none)", nonnegative=True)
    quantise_v: float = param(0.0, "measured v: uniform step or log density (0: none)", nonnegative=True)
    quantise_network: float = param(0.0, "every message: uniform step or log density (0: none)", nonnegative=True)
    control_quantiser: str = param("uniform", "quantiser of u: uniform or log", kind="choice", options=QUANTISERS)
    quantise_u: float = param(0.0, "u: uniform step or log density (0: none)", nonnegative=True)
    rate_limit: ArrayLike = param(0.0, "|u_k - u_(k-1)| <= rate_limit T, from u = 0 (0: none)", kind="per_agent",
                                  nonnegative=True)  # fmt: skip
    delay: float = param(0.0, "delay of every link (s), a whole number of samples", nonnegative=True)
    loss: float = param(0.0, "probability that a message is lost, in [0, 1)", nonnegative=True)
    trigger: str = param("periodic", "periodic: broadcast every sample; event: when the threshold is passed",
                         kind="choice", options=TRIGGERS)  # fmt: skip
    trigger_c0: float = param(0.0, "constant part of the event threshold", nonnegative=True)
    trigger_c1: float = param(0.0, "decaying part of the event threshold", nonnegative=True)
    trigger_decay: float = param(0.0, "decay rate lambda of the threshold (1/s)", nonnegative=True)
    trigger_sigma: float = param(0.0, "relative part of the threshold (times |x_j|)", nonnegative=True)
    links: tuple[Link, ...] = field(default=())

    def __post_init__(self) -> None:
        for name in ("sample_period", "quantise_x", "quantise_v", "quantise_network", "quantise_u", "delay"):
            _nonnegative(name, getattr(self, name))
        for name in ("trigger_c0", "trigger_c1", "trigger_decay", "trigger_sigma"):
            _nonnegative(name, getattr(self, name))
        _probability("loss", self.loss)
        for name, options in (
            ("discretisation", DISCRETISATIONS),
            ("noise", NOISES),
            ("measurement_quantiser", QUANTISERS),
            ("control_quantiser", QUANTISERS),
            ("trigger", TRIGGERS),
        ):
            choice(name, getattr(self, name), options)
        for name, kind in (
            ("quantise_x", self.measurement_quantiser),
            ("quantise_v", self.measurement_quantiser),
            ("quantise_network", self.measurement_quantiser),
            ("quantise_u", self.control_quantiser),
        ):
            if kind == "log" and not getattr(self, name) < 1.0:
                value = getattr(self, name)
                raise ValueError(f"{name}: a logarithmic quantiser's density must be in (0, 1), got {value}")
        if isinstance(self.seed, bool) or int(self.seed) != self.seed or self.seed < 0 or self.seed >= 2**63:
            raise ValueError(f"seed: expected an integer in [0, 2^63), got {self.seed!r}")
        for name in ("noise_x", "noise_v", "rate_limit"):
            positive(name, as_float_array(name, getattr(self, name)), allow_zero=True)
        object.__setattr__(self, "links", tuple(self.links))
        for link in self.links:
            if not isinstance(link, Link):
                raise TypeError(f"links: expected Link objects, got {type(link).__name__}")

    @property
    def sampled(self) -> bool:
        """True for a digital controller (sample_period > 0)."""
        return self.sample_period > 0

    def _needs_sampling(self) -> list[str]:
        """The settings that act at sample instants and are set."""
        names = []
        for name in ("noise_x", "noise_v", "rate_limit"):
            if np.any(np.asarray(getattr(self, name)) > 0):
                names.append(name)
        for name in ("quantise_x", "quantise_v", "quantise_network", "quantise_u", "delay", "loss"):
            if getattr(self, name) > 0:
                names.append(name)
        if self.trigger != "periodic":
            names.append("trigger")
        if self.links:
            names.append("links")
        return names

    def check(self, problem, t0: float, t1: float) -> None:
        """Refuse settings that do not fit ``problem`` or the horizon, naming the field."""
        if not self.sampled:
            needed = self._needs_sampling()
            if needed:
                raise ValueError(
                    f"implementation.sample_period: {', '.join(needed)} act at the sample instants of a digital "
                    "controller; give a sample_period > 0"
                )
            return
        period = self.sample_period
        if period > t1 - t0:
            raise ValueError(
                f"implementation.sample_period: {period:g} s is longer than the horizon t1 - t0 = {t1 - t0:g} s"
            )
        n = problem.n
        for name in ("noise_x", "noise_v", "rate_limit"):
            try:
                per_agent(name, getattr(self, name), n)
            except ValueError as exc:
                raise ValueError(f"implementation.{exc}") from None
        deepest = self.delay_samples("implementation.delay", self.delay)
        indptr, indices, _ = problem.graph.csr
        for k, link in enumerate(self.links):
            where = f"implementation.links[{k}]"
            if link.receiver >= n:
                raise ValueError(f"{where}.receiver: follower {link.receiver} does not exist (followers 0 to {n - 1})")
            if link.sender != "leader":
                if link.sender >= n:
                    raise ValueError(f"{where}.sender: follower {link.sender} does not exist (followers 0 to {n - 1})")
                if link.sender not in indices[indptr[link.receiver] : indptr[link.receiver + 1]]:
                    raise ValueError(
                        f"{where}: follower {link.receiver} does not receive from follower {link.sender} in the graph"
                    )
            if link.delay is not None:
                deepest = max(deepest, self.delay_samples(f"{where}.delay", link.delay))
        _check_sampler_memory(n_samples(period, t0, t1), deepest + 1, n)

    def delay_samples(self, name: str, delay: float) -> int:
        """A delay (s) as a whole number of samples; refused, with the nearest allowed values, if it is not one."""
        period = self.sample_period
        ratio = delay / period
        whole = round(ratio)
        if abs(ratio - whole) > WHOLE_SAMPLES * max(1.0, ratio):
            below, above = math.floor(ratio) * period, math.ceil(ratio) * period
            raise ValueError(
                f"{name}: {delay:g} s is not a whole number of samples of T = {period:g} s; the nearest allowed are "
                f"{below:g} s and {above:g} s"
            )
        return int(whole)

    def link_settings(self, problem) -> tuple[np.ndarray, np.ndarray]:
        """(delay in samples, loss probability) of every link: the graph's edges in CSR order, then follower
        i's link to the leader at position E + i."""
        indptr, indices, _ = problem.graph.csr
        n, n_edges = problem.n, indices.size
        delay = np.full(n_edges + n, self.delay_samples("implementation.delay", self.delay), dtype=np.int64)
        loss = np.full(n_edges + n, float(self.loss))
        for link in self.links:
            if link.sender == "leader":
                slots = [n_edges + link.receiver]
            else:
                row = np.arange(indptr[link.receiver], indptr[link.receiver + 1])
                slots = list(row[indices[row] == link.sender])
            for slot in slots:
                if link.delay is not None:
                    delay[slot] = self.delay_samples("link.delay", link.delay)
                if link.loss is not None:
                    loss[slot] = link.loss
        return delay, loss

    def describe(self) -> dict[str, Any]:
        """Metadata recorded in results (empty for the ideal loop)."""
        if not self.sampled:
            return {}
        out: dict[str, Any] = {"implementation_sample_period": self.sample_period}
        out["implementation_discretisation"] = self.discretisation
        for name in self._needs_sampling():
            value = getattr(self, name)
            out[f"implementation_{name}"] = value if np.ndim(value) == 0 else str(np.asarray(value).tolist())
        if self.trigger == "event":
            for name in ("trigger_c0", "trigger_c1", "trigger_decay", "trigger_sigma"):
                out[f"implementation_{name}"] = getattr(self, name)
        return out


class Sampler(NamedTuple):
    """What the compiled sample loop reads and writes (``_sampled.run_sampled``); built by ``pack_sampler``."""

    t0: float
    period: float
    n_samples: int
    euler: bool
    seed: int
    noise_kind: int
    std_x: np.ndarray
    std_v: np.ndarray
    qm_kind: int
    q_x: float
    q_v: float
    q_net: float
    qu_kind: int
    q_u: float
    rate: np.ndarray
    delay: np.ndarray
    loss: np.ndarray
    depth: int
    event: bool
    c0: float
    c1: float
    decay: float
    sigma: float
    discrete: np.ndarray
    # Held between samples (what the controller has and what it issued).
    clock: np.ndarray
    xm: np.ndarray
    vm: np.ndarray
    u: np.ndarray
    u_raw: np.ndarray
    u_scratch: np.ndarray
    zeros: np.ndarray
    x_nb: np.ndarray
    v_nb: np.ndarray
    lead: np.ndarray
    dyc: np.ndarray
    sigc: np.ndarray
    # Broadcast history (ring buffers of depth samples).
    buf_x: np.ndarray
    buf_v: np.ndarray
    buf_sent: np.ndarray
    buf_lead: np.ndarray
    last_x: np.ndarray
    last_v: np.ndarray
    # Records: per sample, and per output time (the values held at that time).
    sent: np.ndarray
    transmissions: np.ndarray
    due: np.ndarray
    arrived: np.ndarray
    rec_tk: np.ndarray
    rec_u: np.ndarray
    rec_xm: np.ndarray
    rec_vm: np.ndarray
    rec_x_nb: np.ndarray
    rec_v_nb: np.ndarray
    rec_lead: np.ndarray
    progress: np.ndarray


# The most bytes a digital run's per-sample record or its delay buffers may hold (as saveat's
# ``max_output_bytes`` default): a setting that needs more is refused before anything is built.
SAMPLER_MEMORY = 4 * 2**30


def _check_sampler_memory(count: int, depth: int, n: int) -> None:
    """Refuse, naming the key, a sample count or delay depth whose arrays would not fit ``SAMPLER_MEMORY``."""
    needs = (
        ("implementation.sample_period", count * n, f"{count:,} samples of {n} followers (a broadcast flag each)"),
        ("implementation.delay", depth * (17 * n + 24), f"delay buffers {depth:,} samples deep"),
    )
    for key, needed, what in needs:
        if needed > SAMPLER_MEMORY:
            raise ValueError(
                f"{key}: {what} would hold {needed / 2**30:.3g} GiB; the limit is {SAMPLER_MEMORY / 2**30:.3g} GiB "
                "(a longer sample period, a shorter delay or horizon)"
            )


def n_samples(period: float, t0: float, t1: float) -> int:
    """Number of sample instants t0 + kT in [t0, t1) (the last interval ends at t1)."""
    return max(1, math.ceil((t1 - t0) / period - WHOLE_SAMPLES))


def pack_sampler(impl: Implementation, problem, controller, grid: np.ndarray, t0: float, t1: float) -> Sampler:
    """The ``Sampler`` of one run (receivers start holding every sender's value at t0)."""
    n = problem.n
    indptr, indices, _ = problem.graph.csr
    n_edges = indices.size
    period = float(impl.sample_period)
    count = n_samples(period, t0, t1)
    delay, loss = impl.link_settings(problem)
    depth = int(delay.max()) + 1
    layout = controller.layout(n)
    nc = layout.size(n)
    discrete = np.zeros(nc, dtype=np.bool_)
    for name in controller.sample_update_blocks():
        start = layout.offset(name, n)
        width = dict(layout.blocks)[name]
        discrete[start : start + n * width] = True
    x0 = np.asarray(problem.agents.x0, dtype=float)
    v0 = np.asarray(problem.agents.v0, dtype=float)
    lead0 = np.array([float(np.asarray(part).reshape(-1)[0]) for part in problem.leader(np.array([t0]))])
    g = grid.size
    n_sig = len(controller.signal_names)
    return Sampler(
        float(t0),
        period,
        int(count),
        impl.discretisation == "euler",
        int(impl.seed),
        NOISE_CODES[impl.noise],
        np.array(per_agent("noise_x", impl.noise_x, n)),
        np.array(per_agent("noise_v", impl.noise_v, n)),
        QUANTISER_CODES[impl.measurement_quantiser],
        float(impl.quantise_x),
        float(impl.quantise_v),
        float(impl.quantise_network),
        QUANTISER_CODES[impl.control_quantiser],
        float(impl.quantise_u),
        np.array(per_agent("rate_limit", impl.rate_limit, n)),
        delay,
        loss,
        depth,
        impl.trigger == "event",
        float(impl.trigger_c0),
        float(impl.trigger_c1),
        float(impl.trigger_decay),
        float(impl.trigger_sigma),
        discrete,
        np.array([t0]),
        x0.copy(),
        v0.copy(),
        np.zeros(n),
        np.zeros(n),
        np.zeros(n),
        np.zeros(n),
        np.ascontiguousarray(x0[indices]),
        np.ascontiguousarray(v0[indices]),
        np.ascontiguousarray(np.repeat(lead0[:, None], n, axis=1)),
        np.zeros(nc),
        np.zeros((n_sig, n)),
        np.zeros((depth, n)),
        np.zeros((depth, n)),
        np.zeros((depth, n), dtype=np.bool_),
        np.zeros((depth, 3)),
        x0.copy(),
        v0.copy(),
        np.zeros((count, n), dtype=np.uint8),
        np.zeros(n, dtype=np.int64),
        np.zeros(n_edges + n, dtype=np.int64),
        np.zeros(n_edges + n, dtype=np.int64),
        np.full(g, np.nan),
        np.full((g, n), np.nan),
        np.full((g, n), np.nan),
        np.full((g, n), np.nan),
        np.full((g, n_edges), np.nan),
        np.full((g, n_edges), np.nan),
        np.full((g, 3, n), np.nan),
        np.zeros(2, dtype=np.int64),
    )


@dataclass(frozen=True, eq=False)
class SampledData:
    """What a digital, networked run records besides the signals (``SimulationResult.sampled``).

    Attributes
    ----------
    period : float
        The sample period T (s).
    sample_times : ndarray, shape (K,)
        t_k = t0 + kT of every sample taken (up to where the run stopped).
    sent : ndarray of bool, shape (K, n)
        ``sent[k, j]``: follower j broadcast at t_k.
    transmissions : ndarray of int, shape (n,)
        Broadcasts per follower.
    edges : ndarray of int, shape (E, 2)
        (receiver, sender) of every graph edge, followers from 0, in the order of ``received``.
    received : dict of str to ndarray
        ``x``, ``v``: shape (T, E), the neighbour's value each receiver held at each output time;
        ``x_d``: shape (T, n), the leader's x_d each follower held.
    messages_due, messages_arrived : ndarray of int, shape (E + n,)
        Per link (the graph's edges in the order of ``edges``, then follower i's link to the
        leader at E + i): messages that were sent and due to arrive (their delay had passed),
        and those of them not lost.
    """

    period: float
    sample_times: np.ndarray
    sent: np.ndarray
    transmissions: np.ndarray
    edges: np.ndarray
    received: dict
    messages_due: np.ndarray
    messages_arrived: np.ndarray

    def loss_rate(self) -> float:
        """The fraction of due messages lost, over every link (NaN when none was due)."""
        due = int(self.messages_due.sum())
        return float("nan") if due == 0 else 1.0 - int(self.messages_arrived.sum()) / due

    def inter_event_times(self, agent: int) -> np.ndarray:
        """Times between consecutive broadcasts of follower ``agent`` (from 0), s."""
        times = self.sample_times[self.sent[:, agent]]
        return np.diff(times)
