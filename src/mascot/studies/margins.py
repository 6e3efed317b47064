"""Implementation margins: what of the paper's controller survives a digital, networked build.

For each case and gain set, Scheme 1 with filtered alpha-dot (the exact one needs derivatives
no sensor gives) is run continuous (the reference) and then sampled, varying one setting at a
time from a base implementation (sample period ``period``, nothing else). Gain sets: ``paper``
(the paper's, eq. (25)-(42)) and ``reduced`` (rho1 = 3, rho2 = 10, gamma = 1, eta = 20, tau =
0.05: of the 72-point grid of ``examples/gain_grid.py`` over rho1, rho2, gamma, eta, tau, the run
with the smallest error among those that reach 30 s on Case 1 at T = 1 ms). Margins:

- the sample period T;
- the noise std on x and v (normal, seeded);
- the delay of every link (whole samples);
- the loss probability of every message (seeded);
- event-triggered broadcasting (threshold c0) against periodic, at the base period.

Each run is classified as in the direction study: ``tracks`` when it reaches t1 with max |x_i -
x_d| after ``settle`` seconds at most ``tolerance``; ``bounded`` when it reaches t1 without
tracking (``reached_t1`` when t1 <= settle); otherwise its status (``escaped``, ``diverged``,
``max_steps``...).
"""

from __future__ import annotations

import itertools
import json
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..control.scheme1 import Scheme1
from ..pipeline import simulate
from ..simulation.implementation import Implementation
from ..simulation.simulate import SolverOptions

__all__ = ["MarginSettings", "run_margins", "PERIODS"]

PERIODS = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2, 1e-1)
NOISES = (1e-5, 1e-4, 1e-3, 1e-2)
DELAYS = (1, 2, 5, 10)  # samples
LOSSES = (0.01, 0.05, 0.1, 0.3)
THRESHOLDS = (1e-4, 1e-3, 1e-2)


GAINS: dict[str, dict[str, Any]] = {
    "paper": {},
    "reduced": {"rho1": 3.0, "rho2": 10.0, "gamma1": 1.0, "gamma2": 1.0, "eta1": 20.0, "eta2": 20.0, "tau": 0.05},
}
# The continuous reference of Case 1 with filtered alpha-dot takes about 334,000 steps.
REFERENCE_MAX_STEPS = 2_000_000


@dataclass(frozen=True)
class MarginSettings:
    """What ``run_margins`` varies and how it classifies (defaults: the shipped study)."""

    cases: tuple[str, ...] = ("case1", "case2")
    gains: tuple[str, ...] = ("paper", "reduced")
    t1: float = 30.0
    period: float = 1e-3
    periods: tuple[float, ...] = PERIODS
    noises: tuple[float, ...] = NOISES
    delays: tuple[int, ...] = DELAYS
    losses: tuple[float, ...] = LOSSES
    thresholds: tuple[float, ...] = THRESHOLDS
    settle: float = 10.0
    tolerance: float = 0.05
    max_steps: int = 300_000
    seed: int = 0
    verify: bool = True


STOPPED = ("escaped", "diverged", "singular", "step_too_small", "non_finite")


def outcome(cls: str) -> str:
    """What a class says about the run: ``stopped`` for every way of running away, ``inconclusive``
    for the step cap, else the class (escape and divergence are told apart by a growth-rate
    test that can flip between tolerances; that they stop does not)."""
    if cls in STOPPED:
        return "stopped"
    return "inconclusive" if cls == "max_steps" else cls


def _classify(result, settle: float, tolerance: float) -> tuple[str, float]:
    """(class, max |x_i - x_d| after ``settle`` s over the solution, NaN if the run stopped before)."""
    if result.status != "success":
        return result.status, float("nan")
    if result.t[-1] <= settle:
        return "reached_t1", float("nan")  # a horizon too short to judge tracking
    err = float(np.max(result.extrema.window_max("dx", result.t, result.dx, settle)))
    return ("tracks" if err <= tolerance else "bounded"), err


def run_margins(out: str | Path, settings: MarginSettings = MarginSettings(), progress=print) -> Path:
    """Run the margins study into ``out``: ``margins.csv``, ``margins.json``, ``margins.md``, ``margins.png``."""
    from ..cases.paper import CASES

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    start = time.perf_counter()
    for case, gains in itertools.product(settings.cases, settings.gains):
        problem = CASES[case]()
        controller = Scheme1(alpha_dot="filtered", **GAINS[gains])
        base = Implementation(sample_period=settings.period, seed=settings.seed)
        plans: list[tuple[str, float, Implementation | None]] = [("continuous", 0.0, None)]
        plans += [("sample_period", T, Implementation(sample_period=T)) for T in settings.periods]
        plans += [("noise_std", s, replace(base, noise_x=s, noise_v=s)) for s in settings.noises]
        plans += [("delay_samples", d, replace(base, delay=d * settings.period)) for d in settings.delays]
        plans += [("loss", p, replace(base, loss=p)) for p in settings.losses]
        plans += [("event_threshold", 0.0, base)]
        plans += [("event_threshold", c, replace(base, trigger="event", trigger_c0=c)) for c in settings.thresholds]
        for margin, value, impl in plans:
            t = time.perf_counter()
            cap = REFERENCE_MAX_STEPS if impl is None else settings.max_steps
            solver = SolverOptions(max_steps=cap)
            result = simulate(problem, controller, t1=settings.t1, solver=solver, implementation=impl)
            cls, err = _classify(result, settings.settle, settings.tolerance)
            check = {}
            if settings.verify:
                # The same run at rtol and atol / 100 (room for the extra steps): does the class hold?
                tight = SolverOptions(rtol=solver.rtol / 100, atol=solver.atol / 100, max_steps=2 * cap)
                reference = simulate(problem, controller, t1=settings.t1, solver=tight, implementation=impl)
                ref_cls, ref_err = _classify(reference, settings.settle, settings.tolerance)
                same_err = (np.isnan(err) and np.isnan(ref_err)) or abs(err - ref_err) <= 0.05 * abs(ref_err)
                check = {"reference_class": ref_cls, "reference_max_dx": ref_err,
                         "confirmed": bool(outcome(ref_cls) == outcome(cls) and same_err)}  # fmt: skip
            samples = result.stats.get("samples", 0)
            sent = result.stats.get("transmissions", 0)
            rows.append(
                {
                    "case": case,
                    "gains": gains,
                    "margin": margin,
                    "value": value,
                    "class": cls,
                    "max_dx_after_settle": err,
                    "t_final": result.stats["t_final"],
                    "failing_agent": result.stats.get("failing_agent") or 0,
                    "samples": samples,
                    "transmissions": sent,
                    "transmissions_per_agent_sample": sent / (samples * problem.n) if samples else float("nan"),
                    "peak_u": float(np.max(result.extrema.peak["u"])) if result.extrema else float("nan"),
                    "steps": result.stats["steps"],
                    "seconds": time.perf_counter() - t,
                    "message": result.message,
                    **check,
                }
            )
            if progress:
                progress(f"{case} {gains} {margin} = {value:g}: {cls} (t = {result.stats['t_final']:.4g} s)")
    elapsed = time.perf_counter() - start
    _write(out, rows, settings, elapsed)
    return out


def _confirmed(row: dict) -> str:
    if "confirmed" not in row:
        return ""
    word = "yes" if row["confirmed"] else "**no**"
    return word if row["reference_class"] == row["class"] else f"{word} ({row['reference_class']} at 1e-8)"


def _write(out: Path, rows: list[dict], settings: MarginSettings, elapsed: float) -> None:
    import csv

    from ..plotting.studies import margins_figure

    names = list(rows[0])
    with (out / "margins.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, names)
        writer.writeheader()
        writer.writerows(rows)
    (out / "margins.json").write_text(json.dumps({"settings": settings.__dict__, "rows": rows}, indent=2) + "\n")
    margins_figure(rows, settings).savefig(out / "margins.png", dpi=120)
    lines = [
        "# Implementation margins of Scheme 1 (filtered alpha-dot)",
        "",
        f"Horizon {settings.t1:g} s; tracks: max |x_i - x_d| after {settings.settle:g} s <= {settings.tolerance:g} "
        f"over every accepted step; base implementation: T = {settings.period:g} s, nothing else; step cap "
        f"{settings.max_steps:,} per sampled run ({REFERENCE_MAX_STEPS:,} for the continuous one). Gains: paper "
        "= eq. (25)-(42)'s; reduced = rho1 3, rho2 10, gamma 1, eta 20, tau 0.05. Wall time "
        f"{elapsed:.1f} s. Produced by `mascot margins`.",
        "",
        "Each run was repeated at rtol and atol / 100 (1e-8, 1e-11) with twice the step cap: `confirmed` when "
        "the outcome is the same (tracks, bounded, stopped: escaped, diverged or step_too_small; inconclusive: "
        "the step cap) and the error changes by at most 5 %; the class at 1e-8 is given where it differs."
        if settings.verify
        else "Not verified at tighter tolerances.",
        "",
        "| case | gains | margin | value | class | max dx after settle | t_final (s) | peak abs u | failing follower "
        "| broadcasts per follower and sample | confirmed |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        err = "" if np.isnan(r["max_dx_after_settle"]) else f"{r['max_dx_after_settle']:.3g}"
        rate = r["transmissions_per_agent_sample"]
        lines.append(
            f"| {r['case']} | {r['gains']} | {r['margin']} | {r['value']:g} | {r['class']} | {err} | "
            f"{r['t_final']:.4g} | {r['peak_u']:.3g} | {r['failing_agent'] or ''} | "
            f"{'' if np.isnan(rate) else f'{rate:.3f}'} | "
            f"{_confirmed(r)} |"
        )
    (out / "margins.md").write_text("\n".join(lines) + "\n")
