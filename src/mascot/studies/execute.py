"""Running a sweep: chunks of runs in worker processes (or on a Dask cluster), a Parquet part per chunk.

Output folder::

    DIR/sweep.toml          the resolved sweep settings
    DIR/base.toml           the resolved base scenario
    DIR/manifest.json       fingerprint, number of runs and chunks (checked when resuming)
    DIR/parts/part-NNNNN.parquet   one per chunk, written atomically as each chunk ends
    DIR/runs.parquet        every run, in order, once all chunks are done
    DIR/report/             study report (``mascot.studies.report``)

A part file appears only once complete (written to a temporary name, then renamed), so a sweep
stopped at any moment, by SIGINT, SIGTERM or a crash, keeps every finished chunk; running the same
command again computes only the missing chunks. Each run is integrated on one core by the same
compiled code whatever the worker, so the table does not depend on how it was executed.
"""

from __future__ import annotations

import importlib
import json
import multiprocessing
import os
import signal
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._version import __version__
from ..analysis.verification import tightened
from ..registry import plugin_modules
from .spec import Sweep, SweepError

__all__ = ["run_sweep", "SweepOutcome", "run_chunk", "read_table"]

PARTS = "parts"
TABLE = "runs.parquet"
METADATA_KEY = b"mascot_sweep"
# Seconds to wait for a Dask scheduler given by address.
DASK_CONNECT_TIMEOUT_S = 30


@dataclass(frozen=True)
class SweepOutcome:
    """What a call of ``run_sweep`` did.

    Attributes
    ----------
    out : Path
        The sweep's folder.
    runs, runs_done : int
        Runs in the sweep, and runs with results on disk.
    computed : int
        Runs computed by this call (the rest were on disk already).
    interrupted : str or None
        ``"SIGINT"`` or ``"SIGTERM"`` when a signal stopped the sweep.
    wall_time_s : float
        Time of this call (s).
    table : Path or None
        ``runs.parquet``, once every run is done.
    """

    out: Path
    runs: int
    runs_done: int
    computed: int
    interrupted: str | None
    wall_time_s: float
    table: Path | None

    @property
    def complete(self) -> bool:
        """Every run is done."""
        return self.runs_done == self.runs


# ------------------------------------------------------------------------------ worker side
_BASES: dict = {}


def _worker_init(parent: int | None = None) -> None:
    # The parent decides when to stop; a Ctrl-C in the terminal must not kill workers mid-write.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _exit_with_parent(parent)


def _exit_with_parent(parent: int | None) -> None:
    """End this worker when the parent process dies, even by SIGKILL (which no handler sees)."""
    try:
        import ctypes

        # Linux: the kernel sends SIGKILL to this process when its parent exits.
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(1, signal.SIGKILL, 0, 0, 0) == 0:  # PR_SET_PDEATHSIG
            if parent is not None and os.getppid() != parent:
                os._exit(1)  # the parent died before prctl took effect
            return
    except (OSError, AttributeError):
        pass
    import threading

    def watch():
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    if parent is not None:
        threading.Thread(target=watch, daemon=True).start()


def run_chunk(task: dict) -> tuple[int, list[dict]]:
    """Run one chunk of a sweep on one core; returns (chunk index, table rows)."""
    import numba

    from ..analysis.studies import verification_columns
    from ..pipeline import simulate_batch, simulate_by_follower
    from ..scenario import loads_scenario

    numba.set_num_threads(1)
    for module in task.get("plugins", ()):
        importlib.import_module(module)  # registers the components the base scenario names
    key = (task["base_toml"], task["allow_python"])
    if key not in _BASES:
        _BASES[key] = loads_scenario(task["base_toml"], source="base.toml", allow_python=task["allow_python"])
    scenario = _BASES[key]

    def solve(variations, solver):
        if task.get("by_follower"):
            return simulate_by_follower(scenario.problem, scenario.controller, variations, t0=scenario.t0,
                                        t1=task["t1"], saveat=task["saveat"], solver=solver,
                                        implementation=scenario.implementation)  # fmt: skip
        return simulate_batch(scenario.problem, scenario.controller, variations, t0=scenario.t0, t1=task["t1"],
                              saveat=task["saveat"], solver=solver, chunk_size=len(variations),
                              implementation=scenario.implementation)  # fmt: skip

    batch = solve(task["variations"], task["solver"])
    rows = [{k: v for k, v in row.items() if k != "run" and k not in variation}
            for variation, row in zip(task["variations"], batch.rows, strict=True)]  # fmt: skip
    base_rtol = task["solver"].rtol
    values = {k: (rows[k], base_rtol) for k in range(len(rows))}
    checks = {}
    # Each round compares a run with the same run at tolerances / verify_factor; a run whose class
    # changes is compared again one round tighter, and takes the values of the tolerance confirmed.
    pending = list(task.get("verify", []))
    for depth, solver in enumerate(task.get("verify_solvers", []), start=1):
        if not pending:
            break
        reference = solve([task["variations"][k] for k in pending], solver)
        still = []
        for k, ref in zip(pending, reference.rows, strict=True):
            ref = {key: v for key, v in ref.items() if key != "run" and key not in task["variations"][k]}
            current, current_rtol = values[k]
            check = verification_columns(current, ref)
            check.update(rtol=current_rtol, reference_rtol=solver.rtol, verify_rounds=depth)
            checks[k] = check
            if not check["converged"]:
                values[k] = (ref, solver.rtol)
                still.append(k)
        pending = still
    out = []
    for k, cols in enumerate(task["columns"]):
        if k in checks and checks[k]["converged"]:
            row, _ = values[k]  # the values of the tolerance that the next one confirms
        else:
            row = rows[k]  # not verified, or never confirmed (inconclusive): the run as asked
        check = checks.get(k) or verification_columns(row, None)
        if not check["converged"]:
            check = {**check, "rtol": base_rtol}
        out.append({**cols, **row, **check})
    return task["index"], out


# ------------------------------------------------------------------------------ executors
class _Interrupted(Exception):
    def __init__(self, name: str):
        super().__init__(name)
        self.name = name


class _ProcessExecutor:
    """Chunks handed to worker processes one at a time (runs differ in cost by orders of magnitude)."""

    def __init__(self, workers: int):
        self.workers = workers
        self.pool: Any = None

    def __enter__(self):
        from concurrent.futures import ProcessPoolExecutor

        context = multiprocessing.get_context("spawn")
        self.pool = ProcessPoolExecutor(
            self.workers, mp_context=context, initializer=_worker_init, initargs=(os.getpid(),)
        )
        return self

    def map(self, tasks: list[dict], fn=run_chunk) -> Iterator[Any]:
        """``fn(task)`` of every task, as each finishes."""
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        processes: dict = {}
        futures = [self.pool.submit(fn, task) for task in tasks]
        processes.update(getattr(self.pool, "_processes", None) or {})
        try:
            for future in as_completed(futures):
                processes.update(getattr(self.pool, "_processes", None) or {})
                yield future.result()
        except BrokenProcessPool:
            processes.update(getattr(self.pool, "_processes", None) or {})
            codes = [p.exitcode for p in processes.values() if p.exitcode not in (None, 0)]
            killed = sorted({-c for c in codes if c < 0})
            if killed:
                names = ", ".join(signal.Signals(k).name if k in signal.Signals._value2member_map_ else str(k)
                                  for k in killed)  # fmt: skip
                raise SweepError(
                    f"a worker process was killed by {names} (out of memory, or stopped from outside); the "
                    "finished work is kept, run the same command to resume"
                ) from None
            raise SweepError(
                "a worker process died at start; when run_sweep or tune is called from a script, the call must sit "
                "under `if __name__ == '__main__':` (worker processes import the script)"
            ) from None

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.pool.shutdown(wait=True)
            return False
        # Stop now: drop queued chunks and end the running ones (their parts are not written).
        processes = list(getattr(self.pool, "_processes", {}).values())
        self.pool.shutdown(wait=False, cancel_futures=True)
        for process in processes or multiprocessing.active_children():
            process.terminate()
        for process in processes:
            process.join()
        return False


class _DaskExecutor:
    """Chunks submitted to a Dask distributed cluster (``"local"``: a LocalCluster on loopback)."""

    def __init__(self, address: str, workers: int):
        self.address = address
        self.workers = workers
        self.cluster = None
        self.client: Any = None
        self.futures: list = []

    def __enter__(self):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise SweepError("--dask: needs the 'distributed' package (pip install 'mascot[dask]')") from None
        if self.address == "local":
            self.cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
            )
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(self.address, timeout=DASK_CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError) as exc:
                raise SweepError(f"--dask: cannot reach a scheduler at {self.address!r}: {exc}") from None
        return self

    def map(self, tasks: list[dict], fn=run_chunk) -> Iterator[Any]:
        """``fn(task)`` of every task, as each finishes."""
        from distributed import as_completed

        self.futures = [self.client.submit(fn, task, pure=False) for task in tasks]
        for future in as_completed(self.futures):
            yield future.result()

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None and self.futures:
            self.client.cancel(self.futures)
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        return False


# ------------------------------------------------------------------------------ files
def _part_path(out: Path, index: int) -> Path:
    return out / PARTS / f"part-{index:05d}.parquet"


def resolve_workers(workers: int | None, error: type[Exception]) -> int:
    """``workers``, or one per core when None; ``error`` when it is not a positive integer."""
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers < 1:
        raise error(f"workers: expected a positive integer, got {workers}")
    return workers


def write_atomically(path: Path, write) -> None:
    """``write(tmp)`` to a temporary name beside ``path``, then rename: the file appears only complete."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        # A signal's exception (Ctrl-C, SIGTERM) may land mid-write: leave no half-written file.
        tmp.unlink(missing_ok=True)
        raise


def folder_fingerprint(out: Path) -> str | None:
    """The fingerprint in ``out/manifest.json`` (None when there is none or it cannot be read)."""
    try:
        return json.loads((out / "manifest.json").read_text()).get("fingerprint")
    except (OSError, ValueError, AttributeError):
        return None


def claim_folder(out: Path, manifest: dict, files: dict[str, str], what: str, error: type[Exception]) -> None:
    """Make ``out`` the folder of the work with ``manifest["fingerprint"]``: a new folder gets ``files``
    and the manifest; a folder of the same work is resumed; a folder of other work is refused."""
    if (out / "manifest.json").exists():
        old = folder_fingerprint(out)
        if old != manifest["fingerprint"]:
            raise error(
                f"{out}: holds another {what} (fingerprint {old!r}, this one {manifest['fingerprint']!r}); "
                "choose another --out or remove the folder"
            )
        return
    out.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (out / name).write_text(text)
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")


def _write_parquet(rows: list[dict], path: Path, metadata: dict) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist(rows)
    table = table.replace_schema_metadata({METADATA_KEY: json.dumps(metadata).encode()})
    write_atomically(path, lambda tmp: pq.write_table(table, tmp))


def _part_done(path: Path, fingerprint: str, runs: list[int]) -> bool:
    """A part holds exactly the runs ``runs`` of the sweep with ``fingerprint`` (else it is computed again).

    A part copied from another chunk, left by another sweep or cut short fails one of the checks.
    """
    import pyarrow.parquet as pq

    if not path.exists():
        return False
    try:
        table = pq.read_table(path, columns=["run"])
        meta = json.loads((table.schema.metadata or {}).get(METADATA_KEY, b"{}"))
        return meta.get("fingerprint") == fingerprint and table.column("run").to_pylist() == list(runs)
    except Exception:  # a damaged or foreign file is computed again
        return False


def read_table(path: str | Path):
    """The table of a sweep (its folder or its ``runs.parquet``) as a DataFrame, with ``.attrs["sweep"]``."""
    import pyarrow.parquet as pq

    path = Path(path)
    if path.is_dir():
        path = path / TABLE
    if not path.exists():
        raise FileNotFoundError(f"{path}: no sweep table (run the sweep to the end first)")
    try:
        table = pq.read_table(path)
        meta = table.schema.metadata or {}
        sweep = json.loads(meta[METADATA_KEY]) if METADATA_KEY in meta else None
    except Exception as exc:  # pyarrow raises several kinds for a file that is not Parquet
        raise SweepError(f"{path}: not a readable Parquet table ({type(exc).__name__}: {exc})") from None
    if sweep is None or not {"run", "status"} <= set(table.column_names):
        raise SweepError(f"{path}: not a table written by mascot sweep (no sweep metadata or run/status columns)")
    frame = table.to_pandas()
    frame.attrs["sweep"] = sweep
    return frame


def _prepare(sweep: Sweep, out: Path) -> None:
    manifest = {
        "fingerprint": sweep.fingerprint,
        "runs": sweep.runs,
        "chunk_size": sweep.chunk_size,
        "mascot_version": __version__,
    }
    files = {"sweep.toml": sweep.to_toml(), "base.toml": sweep.scenario.to_toml()}
    claim_folder(out, manifest, files, "sweep", SweepError)
    (out / PARTS).mkdir(exist_ok=True)


def _combine(out: Path, chunks: int, metadata: dict) -> Path:
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    frames = [pq.read_table(_part_path(out, k)).to_pandas() for k in range(chunks)]
    # Parts of a sweep solved by follower hold groups of runs, not consecutive ones.
    frame = pd.concat(frames, ignore_index=True).sort_values("run", kind="stable", ignore_index=True)
    table = pa.Table.from_pandas(frame, preserve_index=False)
    table = table.replace_schema_metadata({METADATA_KEY: json.dumps(metadata).encode()})
    path = out / TABLE
    write_atomically(path, lambda tmp: pq.write_table(table, tmp))
    return path


# ------------------------------------------------------------------------------ entry point
def run_sweep(
    sweep: Sweep,
    out: str | Path,
    *,
    workers: int | None = None,
    dask: str | None = None,
    progress: bool = True,
) -> SweepOutcome:
    """Run (or resume) a sweep into ``out``; see the module docstring for the files.

    Parameters
    ----------
    sweep : Sweep
        From ``load_sweep`` / ``loads_sweep``.
    out : path
        The sweep's folder; a folder holding part of the same sweep is resumed.
    workers : int, optional
        Worker processes (default: one per core), or Dask workers with ``dask="local"``.
    dask : str, optional
        Address of a Dask distributed scheduler, or ``"local"`` to start a LocalCluster.
    progress : bool
        Show a progress bar of runs.

    Returns
    -------
    SweepOutcome
        With ``interrupted`` set when SIGINT or SIGTERM stopped it (finished chunks are kept).
    """
    start = time.perf_counter()
    out = Path(out)
    workers = resolve_workers(workers, SweepError)
    _prepare(sweep, out)
    metadata = sweep.metadata()
    parts = sweep.chunks()
    chunks = len(parts)
    todo, done_runs = [], 0
    base_toml = sweep.scenario.to_toml()
    verified = sweep.verified_runs
    factor = sweep.settings.get("verify_factor", 100.0)
    verify_solvers, solver = [], sweep.solver
    for _ in range(sweep.settings.get("verify_rounds", 1)):
        solver = tightened(solver, factor)
        verify_solvers.append(solver)
    for k, runs in enumerate(parts):
        if _part_done(_part_path(out, k), sweep.fingerprint, runs):
            done_runs += len(runs)
            continue
        todo.append(
            {
                "index": k,
                "base_toml": base_toml,
                "allow_python": sweep.allow_python,
                "plugins": plugin_modules(sweep.scenario.problem, sweep.scenario.controller),
                "t1": sweep.t1,
                "saveat": sweep.settings.get("saveat", sweep.scenario.saveat),
                "solver": sweep.solver,
                "by_follower": sweep.by_follower,
                "variations": [sweep.variations[r] for r in runs],
                "columns": [sweep.columns[r] for r in runs],
                "verify": [pos for pos, r in enumerate(runs) if r in verified],
                "verify_solvers": verify_solvers,
            }
        )
    computed = 0
    interrupted = None
    if todo:
        from tqdm.auto import tqdm

        bar = tqdm(total=sweep.runs, initial=done_runs, unit="run", desc=sweep.name, disable=not progress)
        executor = _DaskExecutor(dask, workers) if dask else _ProcessExecutor(min(workers, len(todo)))

        def stop(signum, frame):
            raise _Interrupted(signal.Signals(signum).name)

        previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            with executor:
                for index, rows in executor.map(todo):
                    _write_parquet(rows, _part_path(out, index), metadata)
                    computed += len(rows)
                    done_runs += len(rows)
                    bar.update(len(rows))
        except _Interrupted as exc:
            interrupted = exc.name
        except KeyboardInterrupt:
            interrupted = "SIGINT"
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)
            bar.close()
    table = _combine(out, chunks, metadata) if done_runs == sweep.runs else None
    return SweepOutcome(out, sweep.runs, done_runs, computed, interrupted, time.perf_counter() - start, table)
