"""Bit-identity of the solver: hashes of every result array of a fixed set of runs.

    python bench/golden.py                 # compute, compare with bench/golden.json (exit 1 on a difference)
    python bench/golden.py --update        # record this machine's hashes in bench/golden.json, print what changed
    python bench/golden.py --base 70a75a6  # the same runs on a worktree of a base commit: which arrays differ
    python bench/golden.py --only case1-rk45-I,batch   # a subset of the runs (any mode)

Each run is hashed array by array: the output times, every signal, the saved states, the extrema
(envelopes, tails, peaks and their times, the smallest alpha-dot denominators, the integrals), the
status and message, the step, rejection and evaluation counts and the controller's counters, and
for a digital run its samples, broadcasts and messages; a batch hashes its rows and every run's
result. Wall times, compile times and whether the code came from the disk cache are left out
(they change between processes, not with the numbers).

The numbers depend on the machine as well as the code (libm picks its FMA variants by CPU; numba
compiles for the host CPU), so ``golden.json`` keeps one table of hashes per machine signature
(CPU name, NumPy, numba and llvmlite versions). On a machine without a table the comparison says
so instead of failing; ``--base`` compares two commits on the same machine and always applies.
The base's worktree is kept in the temporary folder (``mascot-golden-<sha>``) and reused by the
next ``--base`` of that commit; ``git worktree remove`` it when done.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
STORE = HERE / "golden.json"

# Entries of result.stats that vary between processes, not with the computed numbers.
_UNSTABLE_STATS = ("compile_time_s", "solve_time_s", "cached_on_disk", "wall_time_s")


def machine_signature() -> str:
    """What besides the code decides the bits: the CPU numba compiles for and the numeric stack."""
    import llvmlite
    import llvmlite.binding as llvm
    import numba

    return (
        f"{platform.machine()}/{llvm.get_host_cpu_name()}/numpy-{np.__version__}/numba-{numba.__version__}"
        f"/llvmlite-{llvmlite.__version__}/{platform.libc_ver()[0]}-{platform.libc_ver()[1]}"
    )


def _digest(value) -> str:
    """sha256 of an array's dtype, shape and bytes, or of a plain value's JSON text."""
    h = hashlib.sha256()
    if isinstance(value, np.ndarray):
        value = np.ascontiguousarray(value)
        h.update(f"{value.dtype.str}{value.shape}".encode())
        h.update(value.tobytes())
    else:
        h.update(json.dumps(value, sort_keys=True, default=_plain).encode())
    return h.hexdigest()[:16]


def _plain(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return repr(value)


def result_arrays(result, prefix: str = "") -> dict[str, object]:
    """{name: array or plain value} of everything a SimulationResult computed."""
    out: dict[str, object] = {f"{prefix}t": result.t, f"{prefix}states": result.states}
    for name, values in result.signals.items():
        out[f"{prefix}signals.{name}"] = values
    out[f"{prefix}status"] = result.status
    out[f"{prefix}message"] = result.message
    for key, value in result.stats.items():
        if key not in _UNSTABLE_STATS:
            out[f"{prefix}stats.{key}"] = value
    ext = result.extrema
    if ext is not None:
        for part in ("envelope", "tail", "peak", "peak_time", "integrals"):
            for name, values in getattr(ext, part).items():
                out[f"{prefix}extrema.{part}.{name}"] = np.asarray(values)
        for part in ("min_denominator", "min_denominator_time"):
            if getattr(ext, part) is not None:
                out[f"{prefix}extrema.{part}"] = getattr(ext, part)
    sampled = result.sampled
    if sampled is not None:
        for part in ("sample_times", "sent", "transmissions", "edges", "messages_due", "messages_arrived"):
            out[f"{prefix}sampled.{part}"] = np.asarray(getattr(sampled, part))
        for name, values in sampled.received.items():
            out[f"{prefix}sampled.received.{name}"] = values
    return out


def batch_arrays(batch) -> dict[str, object]:
    """Rows (without wall times) and every kept result of a BatchResult."""
    out: dict[str, object] = {}
    for k, row in enumerate(batch.rows):
        out[f"rows[{k}]"] = {key: value for key, value in row.items() if key not in _UNSTABLE_STATS}
    for k, result in enumerate(batch.results or ()):
        out.update(result_arrays(result, prefix=f"results[{k}]."))
    return out


# --- The runs -------------------------------------------------------------------------------------


def _runs() -> dict[str, Callable[[], dict[str, object]]]:
    """name -> a function returning that run's arrays. Short horizons: every run takes < 2 s once compiled."""
    import mascot
    from mascot.cases.paper import case1_delta1, case1_delta2, case1_f, case1_g
    from mascot.control.scheme1 import PAPER_CENTRES

    ctrl = mascot.paper_controller()
    case1 = mascot.case1()

    def simulate(problem=case1, controller=ctrl, t1=3.0, **kwargs):
        def run():
            options = {k: v() if k == "solver" else v for k, v in kwargs.items()}
            return result_arrays(mascot.simulate(problem, controller, t1=t1, **options))

        return run

    def solver(**kwargs):
        # Made when the run runs: a base commit may refuse the options (a run it cannot do).
        return lambda: mascot.SolverOptions(**kwargs)

    def network(n: int, graph):
        rng = np.random.default_rng(n)
        agents = mascot.Agents(
            x0=rng.uniform(0.0, 0.4, n), v0=0.0, a1=1.5, a2=2.0,
            f=case1_f, g=case1_g, delta1=case1_delta1, delta2=case1_delta2,
        )  # fmt: skip
        return replace(case1, agents=agents, graph=graph, name=f"net{n}")

    def singular():
        # One follower whose exact alpha-dot denominator is driven through 0 within 11 ms.
        agents = mascot.Agents(x0=[0.3], v0=0.0, a1=1.0, a2=-2.0)
        graph = mascot.Graph.from_laplacian([[0]], [1])
        problem = mascot.Problem(agents, graph, mascot.Leader.constant(0.0), mascot.DeadZone(1.5, 0.3, 0.1), name="1")
        controller = replace(ctrl, w1_0=np.append(PAPER_CENTRES, 0.0), kappa1_0=0.5, kappa2_0=1.0)
        return problem, controller

    patterns = [
        {"agents.a1": list(1.5 * np.array(s1)), "agents.a2": list(2.0 * np.array(s2))}
        for s1, s2 in (
            ((1, 1, 1, 1), (1, 1, 1, 1)),
            ((1, 1, 1, 1), (-1, -1, -1, 1)),
            ((-1, 1, 1, 1), (1, -1, -1, -1)),
            ((1, 1, 1, -1), (1, 1, 1, 1)),
            ((1, 1, -1, 1), (1, 1, 1, 1)),
        )
    ]
    filtered = mascot.Scheme1(alpha_dot="filtered")
    impl = mascot.Implementation

    def by_follower():
        batch = mascot.simulate_by_follower(case1, ctrl, patterns, t1=2.0, keep_results=True)
        return batch_arrays(batch)

    def batch():
        return batch_arrays(mascot.simulate_batch(case1, ctrl, patterns[:3], t1=2.0, keep_results=True))

    def batch_sampled():
        digital = impl(sample_period=1e-3)
        variations = [{"implementation.seed": s, "implementation.noise_x": 1e-3} for s in (1, 2)]
        return batch_arrays(
            mascot.simulate_batch(case1, filtered, variations, t1=0.2, keep_results=True, implementation=digital)
        )

    def by_follower_sampled():
        digital = impl(sample_period=1e-3, noise_x=1e-4, trigger="event", trigger_c0=1e-4, delay=2e-3, loss=0.1)
        variations = [{"implementation.seed": s} for s in (1, 2)]
        return batch_arrays(
            mascot.simulate_by_follower(case1, filtered, variations, t1=0.2, keep_results=True, implementation=digital)
        )

    def in_memory():
        # A plant function with a closure cannot live in a generated module: compiled in memory.
        scale = 1.0

        def g(x, v):
            return scale * np.cos(x) * v

        agents = replace(case1.agents, g=g)
        return result_arrays(mascot.simulate(replace(case1, agents=agents), ctrl, t1=1.0))

    sp, sc = singular()
    links = (mascot.Link(1, 0, delay=5e-3), mascot.Link(0, "leader", loss=0.5))
    return {
        "case1-rk45-I": simulate(),
        "case1-rk45-PI": simulate(solver=solver(step_control="PI")),
        "case1-dop853-I": simulate(solver=solver(method="DOP853", rtol=1e-8, atol=1e-11)),
        "case1-dop853-PI": simulate(solver=solver(method="DOP853", step_control="PI")),
        "case1-saveat-array": simulate(t1=2.0, saveat=np.array([0.0, 0.5, 1.25, 2.0])),
        "case1-progress": simulate(progress=True),
        "case1-filtered": simulate(controller=filtered),
        "case2-rk45": simulate(problem=mascot.case2()),
        "multirate-tree12": simulate(
            problem=network(12, mascot.Graph.random_tree(12, seed=0)),
            t1=1.0,
            solver=solver(multirate=True, parallel_agents=0),
        ),  # fmt: skip
        "multirate-digraph10": simulate(
            problem=network(10, mascot.Graph.random_digraph(10, seed=1)),
            t1=0.5,
            solver=solver(multirate=True, parallel_agents=0),
        ),  # fmt: skip
        "multirate-digraph10-dop853-pi": simulate(
            problem=network(10, mascot.Graph.random_digraph(10, seed=1)),
            t1=0.5,
            solver=solver(multirate=True, method="DOP853", step_control="PI", parallel_agents=0),
        ),  # fmt: skip
        "by-follower-groups": by_follower,
        "batch": batch,
        "sampled-plain": simulate(controller=filtered, t1=0.2, implementation=impl(sample_period=1e-4)),
        "sampled-hold": simulate(controller=filtered, t1=0.2, implementation=impl(1e-3, discretisation="hold")),
        "sampled-noise": simulate(
            controller=filtered, t1=0.2, implementation=impl(sample_period=1e-4, noise_x=1e-3, noise_v=1e-3, seed=5)
        ),
        "sampled-delay": simulate(controller=filtered, t1=0.2, implementation=impl(sample_period=1e-4, delay=3e-4)),
        "sampled-loss": simulate(controller=filtered, t1=0.2, implementation=impl(1e-4, loss=0.3, seed=11)),
        "sampled-event": simulate(
            controller=filtered, t1=0.2, implementation=impl(sample_period=1e-4, trigger="event", trigger_c0=1e-3)
        ),
        "sampled-quantised": simulate(
            controller=filtered, t1=0.2, implementation=impl(sample_period=1e-4, rate_limit=1000.0, quantise_u=0.5)
        ),
        "sampled-links": simulate(controller=filtered, t1=0.2, implementation=impl(1e-3, links=links)),
        "batch-sampled": batch_sampled,
        "by-follower-sampled": by_follower_sampled,
        "parallel-kernel-160": simulate(problem=network(160, mascot.Graph.random_digraph(160, seed=0)), t1=0.03),
        "in-memory": in_memory,
        "fail-diverged": simulate(solver=solver(max_abs_state=5.0)),
        "fail-max-steps": simulate(solver=solver(max_steps=50)),
        "fail-escaped": simulate(problem=mascot.case1(a1=1.5 * np.array([1.0, 1.0, -1.0, 1.0])), t1=2.5),
        "fail-singular": simulate(problem=sp, controller=sc, t1=0.1),
        "fail-step-too-small": simulate(solver=solver(rtol=1e-300, atol=1e-300), t1=1.0),
        "fail-non-finite": simulate(controller=replace(ctrl, kappa1_0=[1e300, 0.01, 0.01, 0.01]), t1=1.0),
        "fail-multirate-escaped": simulate(
            problem=mascot.case1(a1=1.5 * np.array([1.0, 1.0, -1.0, 1.0])), t1=2.5, solver=solver(multirate=True)
        ),  # fmt: skip
    }


def compute(only: list[str] | None = None, verbose: bool = True) -> dict[str, dict[str, str]]:
    """{run: {array: hash}} of the fixed runs (or of those named in ``only``)."""
    runs = _runs()
    unknown = sorted(set(only or ()) - set(runs))
    if unknown:
        raise SystemExit(f"--only: unknown run(s) {', '.join(unknown)}; known: {', '.join(runs)}")
    out = {}
    for name, run in runs.items():
        if only and name not in only:
            continue
        start = time.perf_counter()
        try:
            arrays = run()
        except (ValueError, TypeError) as exc:  # refused (by a base commit that cannot do it)
            arrays = {"status": "refused", "refused": str(exc).splitlines()[0]}
        out[name] = {key: _digest(value) for key, value in arrays.items()}
        if verbose:
            status = arrays.get("status", arrays.get("rows[0]", {}))
            status = status if isinstance(status, str) else status.get("status", "?")
            print(
                f"  {name:24s} {len(arrays):5d} arrays  {status:16s} {time.perf_counter() - start:6.1f} s", flush=True
            )
    return out


def compare(old: dict[str, dict[str, str]], new: dict[str, dict[str, str]]) -> list[str]:
    """Lines naming every run and array that differs, is missing or is new (empty: identical)."""
    lines = []
    for run in sorted(set(old) | set(new)):
        if run not in new:
            lines.append(f"{run}: not computed now")
            continue
        if run not in old:
            lines.append(f"{run}: new run ({len(new[run])} arrays)")
            continue
        a, b = old[run], new[run]
        changed = [k for k in a if k in b and a[k] != b[k]]
        gone = [k for k in a if k not in b]
        added = [k for k in b if k not in a]
        for label, keys in (("differ", changed), ("missing now", gone), ("new", added)):
            if keys:
                shown = ", ".join(keys[:8]) + (f" and {len(keys) - 8} more" if len(keys) > 8 else "")
                lines.append(f"{run}: {len(keys)} of {len(a)} arrays {label}: {shown}")
    return lines


def load_store() -> dict:
    return json.loads(STORE.read_text()) if STORE.exists() else {"machines": {}}


def _base_hashes(commit: str, only: list[str] | None) -> dict[str, dict[str, str]]:
    """This script's runs on a worktree of ``commit``, in a fresh process that imports its mascot."""
    repo = HERE.parent
    sha = subprocess.run(["git", "rev-parse", commit], cwd=repo, check=True, capture_output=True, text=True).stdout
    sha = sha.strip()
    tree = Path(tempfile.gettempdir()) / f"mascot-golden-{sha[:12]}"
    if not tree.exists():
        subprocess.run(["git", "worktree", "add", "--detach", str(tree), sha], cwd=repo, check=True)
    out = tree / "golden-hashes.json"
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    cmd = [sys.executable, str(Path(__file__).resolve()), "--write", str(out)]
    if only:
        cmd += ["--only", ",".join(only)]
    print(f"base {sha[:12]} (worktree {tree}):", flush=True)
    subprocess.run(cmd, env=env, check=True)
    return json.loads(out.read_text())["runs"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--update", action="store_true", help="record this machine's hashes in bench/golden.json")
    parser.add_argument("--base", metavar="COMMIT", help="compare with the same runs on a worktree of COMMIT")
    parser.add_argument("--write", metavar="FILE", help="write the hashes to FILE and stop (used by --base)")
    parser.add_argument("--only", metavar="RUNS", help="comma-separated run names")
    args = parser.parse_args(argv)
    only = [s for s in args.only.split(",") if s] if args.only else None

    import mascot

    where = Path(mascot.__file__).resolve().parent
    signature = machine_signature()
    print(f"mascot from {where}\nmachine {signature}", flush=True)
    if args.write:
        Path(args.write).write_text(json.dumps({"machine": signature, "runs": compute(only)}, indent=1))
        return 0
    if args.base:
        base = _base_hashes(args.base, only)
        print("this tree:", flush=True)
        now = compute(only)
        lines = compare(base, now)
        total = sum(len(v) for v in now.values())
        same = [run for run in now if run in base and base[run] == now[run]]
        print("\n".join(lines) if lines else f"bit-identical: {total} arrays of {len(now)} runs against {args.base}")
        if lines:
            arrays = sum(len(now[run]) for run in same)
            print(f"bit-identical: {arrays} arrays of {len(same)} of {len(now)} runs against {args.base}: "
                  + ", ".join(same))  # fmt: skip
        return 1 if lines else 0
    now = compute(only)
    store = load_store()
    recorded = store["machines"].get(signature)
    if args.update:
        lines = compare(recorded or {}, now) if recorded else [f"first table for {signature}"]
        table = dict(recorded or {})
        table.update(now)
        store["machines"][signature] = dict(sorted(table.items()))
        STORE.write_text(json.dumps(store, indent=1, sort_keys=True) + "\n")
        print("\n".join(lines) if lines else "no change")
        print(f"wrote {STORE}")
        return 0
    if recorded is None:
        print(f"no hashes recorded for this machine ({signature}); --update records them, --base compares commits")
        return 2
    lines = compare({k: v for k, v in recorded.items() if not only or k in only}, now)
    total = sum(len(v) for v in now.values())
    print("\n".join(lines) if lines else f"bit-identical: {total} arrays of {len(now)} runs against {STORE.name}")
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main())
