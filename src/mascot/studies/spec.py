"""Sweep specifications: one base scenario and what varies over the runs of a study.

A sweep file (TOML) names a base (a built-in scenario or a scenario file) and any of: every
sign pattern of the control directions (``directions``), a grid of settings (every combination),
and seeded random draws from stated distributions. The runs are their product, in a fixed order
(patterns, then grid points, then draws), so the same file always gives the same runs::

    name = "directions-case1"
    base = "case1"                 # case1, case2, or a scenario file (relative to this file)
    directions = "all"             # every sign of (a_i1, a_i2): 2^(2n) patterns; "a1", "a2", "none"
    # patterns = 32                # a seeded sample of the sign patterns (kept in their order)
    # patterns_seed = 0
    chunk_size = 8                 # runs per task and per part file of the table
    # t1 = 30.0                    # horizon (s); default the scenario's
    # max_steps = 3000000          # step cap of each run (a run that hits it is inconclusive)
    # method = "DOP853"            # integrator of every run (RK45 or DOP853); default the scenario's
    # step_control = "PI"          # its step-size control (I or PI); default the scenario's
    # rtol = 1e-8                  # tolerances of every run; default the scenario's
    # atol = 1e-11
    # solve = "by_follower"        # each follower on its own, shared between runs ("network": all at once)
    # verify = "all"               # re-run every run (or an integer: a seeded sample) at rtol/100
    # verify_seed = 0
    # verify_factor = 100.0
    # verify_rounds = 2            # a run whose class changes is compared again, one round tighter

    [grid]                         # every combination; a value is a number or one per agent
    "controller.rho1" = [10.0, 50.0]

    [random]
    draws = 20
    seed = 1
    [random.vary]                  # uniform, normal, loguniform [a, b]; choice [values]
    "agents.x0" = { uniform = [0.0, 0.5], per_agent = true }
    "fault.omega" = { uniform = [1.0, 2.0] }

Keys of ``grid`` and ``random.vary`` are ``agents.<x0|v0|a1|a2>``, ``fault.<parameter>``,
``controller.<numeric field>`` or ``implementation.<numeric field>`` (sample_period, noise_x,
delay, loss, trigger_c0, ...). Every error is one line, ``FILE: key.path: reason``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .._version import __version__
from ..reader import Reader, kind_of, parse_toml, read_text, shipped_text
from ..scenario import BUILTIN, Scenario, ScenarioError, builtin_scenario, check_output_times, load_scenario
from ..simulation._engine import initial_state
from ..simulation.batch import SOLVES
from ..simulation.numerics.tableaux import METHODS, STEP_CONTROLS
from ..simulation.variations import apply_implementation, apply_variation, check_same_structure

__all__ = ["Sweep", "SweepError", "load_sweep", "loads_sweep", "builtin_sweep", "BUILTIN_SWEEPS"]

TOP_KEYS = (
    "name",
    "base",
    "directions",
    "patterns",
    "patterns_seed",
    "chunk_size",
    "t1",
    "saveat",
    "max_steps",
    "method",
    "step_control",
    "rtol",
    "atol",
    "solve",
    "verify",
    "verify_seed",
    "verify_factor",
    "verify_rounds",
    "grid",
    "random",
)
DIRECTIONS = ("none", "all", "a1", "a2")
DISTRIBUTIONS = ("uniform", "normal", "loguniform", "choice")
AGENT_FIELDS = ("x0", "v0", "a1", "a2")
BUILTIN_SWEEPS = ("directions-case1",)
# Step cap of a run: high enough that the bounded runs of the shipped study never reach it (the
# most a finished run of directions-case1 takes is about 354,000 steps at rtol 1e-6 and 850,000 at
# 1e-8); a run that does is inconclusive, not a failure.
DEFAULT_MAX_STEPS = 3_000_000
# A sweep larger than this is almost certainly a typo (2^(2n) with a large n).
MAX_RUNS = 1_000_000


class SweepError(ScenarioError):
    """A sweep file that cannot be used; the message is ``FILE: key.path: reason``."""


class _SweepReader(Reader):
    error = SweepError


@dataclass(frozen=True, eq=False)
class Sweep:
    """A resolved sweep: the base scenario and every run's variation, in order.

    Attributes
    ----------
    name : str
        The sweep's name.
    scenario : Scenario
        The base run.
    variations : list of dict
        Per run, the settings that differ from the base (``simulate_batch`` keys).
    columns : list of dict
        Per run, the table columns that say what was varied (pattern, grid and drawn values).
    settings : dict
        Every setting of the sweep file, defaults filled in.
    grid_keys, random_keys : tuple of str
        The keys varied on the grid and by the draws.
    """

    name: str
    scenario: Scenario
    variations: list
    columns: list
    settings: dict
    grid_keys: tuple
    random_keys: tuple
    allow_python: bool = False

    @property
    def runs(self) -> int:
        """Number of runs."""
        return len(self.variations)

    @property
    def chunk_size(self) -> int:
        """Runs per task and per part file."""
        return self.settings["chunk_size"]

    @property
    def t1(self) -> float:
        """Horizon (s) of every run."""
        return self.settings.get("t1", self.scenario.t1)

    @property
    def solver(self):
        """The base scenario's solver options with the sweep's step cap (and integrator settings, if set)."""
        overrides = {k: self.settings[k] for k in ("method", "step_control", "rtol", "atol") if k in self.settings}
        return dataclasses.replace(self.scenario.solver, max_steps=self.settings["max_steps"], **overrides)

    @property
    def by_follower(self) -> bool:
        """Whether every run is solved follower by follower (``solve = "by_follower"``)."""
        return self.settings.get("solve", "network") == "by_follower"

    @property
    def solver_line(self) -> str:
        """The integrator of every run in words, for reports."""
        s = self.solver
        way = "; each follower solved on its own (by_follower)" if self.by_follower else ""
        return (
            f"{s.method} ({s.step_control} step control) rtol {s.rtol:g}, atol {s.atol:g}, "
            f"at most {s.max_steps:,} steps{way}"
        )

    def chunks(self) -> list[list[int]]:
        """The runs of each task and part file, in order: ``chunk_size`` consecutive runs, or, when
        solved by follower, whole groups of runs that share the solves of every follower that
        someone hears (so that those are shared), packed until a chunk holds ``chunk_size`` runs."""
        size = self.chunk_size
        if not self.by_follower:
            return [list(range(lo, min(self.runs, lo + size))) for lo in range(0, self.runs, size)]
        from ..simulation.byfollower import sharing_groups

        out: list[list[int]] = []
        for group in sharing_groups(self.scenario.problem, self.variations):
            if out and len(out[-1]) < size:
                out[-1].extend(group)
            else:
                out.append(list(group))
        return out

    @property
    def verified_runs(self) -> frozenset:
        """Indices of the runs re-run at tighter tolerances (``verify``: all, or a seeded sample)."""
        verify = self.settings.get("verify", False)
        if verify is False:
            return frozenset()
        if verify == "all" or verify >= self.runs:
            return frozenset(range(self.runs))
        rng = np.random.default_rng(self.settings.get("verify_seed", 0))
        return frozenset(int(k) for k in rng.choice(self.runs, size=verify, replace=False))

    def to_toml(self) -> str:
        """The resolved sweep settings as TOML (the base by name; ``scenario.to_toml()`` resolves it)."""
        return tomli_w.dumps(self.settings)

    @property
    def fingerprint(self) -> str:
        """Hash of everything that decides the table: settings, base scenario, mascot version."""
        digest = hashlib.sha256()
        digest.update(json.dumps(self.settings, sort_keys=True).encode())
        digest.update(self.scenario.to_toml().encode())
        digest.update(__version__.encode())
        return digest.hexdigest()[:16]

    def _repr_html_(self) -> str:
        """A compact table for notebooks: runs, what varies, tolerances, verification."""
        from ..htmlreport import html_table

        s = self.settings
        rows = [
            ("base", s["base"]),
            ("runs", f"{self.runs:,} (chunks of {self.chunk_size})"),
            ("sign patterns", s["directions"] + (f", a sample of {s['patterns']}" if "patterns" in s else "")),
            ("grid", ", ".join(f"{k} ({len(v)})" for k, v in s["grid"].items()) or "none"),
            (
                "random draws",
                f"{s['random']['draws']} of {', '.join(self.random_keys)}" if self.random_keys else "none",
            ),  # fmt: skip
            ("horizon", f"{self.t1:g} s"),
            ("solver", self.solver_line),
            ("verify", s.get("verify", False)),
        ]
        return html_table(f"Sweep {self.name}", rows)

    def metadata(self) -> dict:
        """What reports need to know about the table: agents, the varied keys, directions."""
        return {
            "name": self.name,
            "n_agents": self.scenario.problem.n,
            "directions": self.settings["directions"],
            "grid_keys": list(self.grid_keys),
            "random_keys": list(self.random_keys),
            "t1": self.t1,
            "runs": self.runs,
            "fingerprint": self.fingerprint,
            "verify": self.settings.get("verify", False),
            "verify_factor": self.settings.get("verify_factor", 100.0),
            "verify_rounds": self.settings.get("verify_rounds", 1),
            "solver": self.solver_line,
        }


def _numeric_fields(obj) -> tuple[str, ...]:
    """The dataclass fields of ``obj`` that hold numbers (scalars or arrays)."""
    out = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, bool) or isinstance(value, str):
            continue
        if isinstance(value, int | float | np.ndarray) and np.asarray(value).dtype.kind in "fi":
            out.append(f.name)
    return tuple(out)


def _check_key(r: Reader, key: str, path: str, scenario: Scenario) -> None:
    section, _, field = key.partition(".")
    allowed = {
        "agents": AGENT_FIELDS,
        "fault": _numeric_fields(scenario.problem.shared_actuator) if scenario.problem.shared_actuator else (),
        "controller": _numeric_fields(scenario.controller),
        "implementation": _numeric_fields(scenario.implementation),
    }
    if section not in allowed or not field:
        r.fail(path, "expected agents.<field>, fault.<field>, controller.<field> or implementation.<field>")
    if field not in allowed[section]:
        fields = ", ".join(allowed[section]) or "none"
        r.fail(path, f"{section} has no numeric setting {field!r}; it has: {fields}")


def _verify(r: Reader, value) -> bool | str | int:
    """False, "all", or the size of a seeded sample of runs to verify."""
    if value is False or value == "none":
        return False
    if value is True or value == "all":
        return "all"
    if isinstance(value, int) and not isinstance(value, bool):
        return r.integer(value, "verify", minimum=1)
    r.fail("verify", f'expected false, "all" or a number of runs to sample, got {value!r}')


def _value(r: Reader, value, path: str, n: int):
    """A number, or a list of n numbers (one per agent)."""
    if isinstance(value, list):
        return r.number_list(value, path, length=n)
    return r.number(value, path)


def _grid(r: Reader, raw, scenario: Scenario) -> dict[str, list]:
    raw = r.table(raw, "grid", tuple(raw) if isinstance(raw, dict) else ())
    n = scenario.problem.n
    grid = {}
    for key, values in raw.items():
        path = f'grid."{key}"'
        _check_key(r, key, path, scenario)
        if not isinstance(values, list) or not values:
            r.fail(path, f"expected a non-empty list of values, got {kind_of(values)}")
        grid[key] = [_value(r, v, f"{path}[{i}]", n) for i, v in enumerate(values)]
    return grid


def _distribution(r: Reader, raw, path: str) -> dict:
    if not isinstance(raw, dict):
        r.fail(path, f"expected a table such as {{ uniform = [0.0, 1.0] }}, got {kind_of(raw)}")
    kinds = [k for k in raw if k in DISTRIBUTIONS]
    r.table(raw, path, (*DISTRIBUTIONS, "per_agent"))
    if len(kinds) != 1:
        r.fail(path, f"give exactly one distribution: {', '.join(DISTRIBUTIONS)}")
    kind = kinds[0]
    per_agent = raw.get("per_agent", False)
    if not isinstance(per_agent, bool):
        r.fail(f"{path}.per_agent", f"expected true or false, got {kind_of(per_agent)}")
    if kind == "choice":
        values = r.number_list(raw[kind], f"{path}.choice")
        if not values:
            r.fail(f"{path}.choice", "expected at least one value")
        return {kind: values, "per_agent": per_agent}
    a, b = r.number_list(raw[kind], f"{path}.{kind}", length=2)
    if kind in ("uniform", "loguniform") and not a < b:
        r.fail(f"{path}.{kind}", f"expected [low, high] with low < high, got [{a:g}, {b:g}]")
    if kind == "loguniform" and a <= 0:
        r.fail(f"{path}.{kind}", f"loguniform needs low > 0, got {a:g}")
    if kind == "normal" and b <= 0:
        r.fail(f"{path}.{kind}", f"expected [mean, standard deviation > 0], got [{a:g}, {b:g}]")
    return {kind: [a, b], "per_agent": per_agent}


def _random(r: Reader, raw, scenario: Scenario) -> tuple[dict, dict]:
    raw = r.table(raw, "random", ("draws", "seed", "vary"), required=("draws", "vary"))
    draws = r.integer(raw["draws"], "random.draws", minimum=1)
    seed = r.integer(raw.get("seed", 0), "random.seed", minimum=0)
    vary = raw["vary"]
    if not isinstance(vary, dict) or not vary:
        r.fail("random.vary", "expected a table of key = { distribution = [...] }")
    dists: dict[str, dict] = {}
    for key, dist in vary.items():
        path = f'random.vary."{key}"'
        _check_key(r, key, path, scenario)
        dists[key] = _distribution(r, dist, path)
    return {"draws": draws, "seed": seed, "vary": dists}, dists


def _draw(rng: np.random.Generator, dist: dict, count: int, n: int) -> np.ndarray:
    size = (count, n if dist["per_agent"] else 1)
    if "uniform" in dist:
        low, high = dist["uniform"]
        return rng.uniform(low, high, size=size)
    if "normal" in dist:
        mean, std = dist["normal"]
        return rng.normal(mean, std, size=size)
    if "loguniform" in dist:
        low, high = np.log(dist["loguniform"])
        return np.exp(rng.uniform(low, high, size=size))
    return rng.choice(np.asarray(dist["choice"]), size=size)


def sign_patterns(n: int, directions: str, base: tuple | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """(signs of a_i1, signs of a_i2) of every pattern, all positive first.

    ``base``: the base scenario's signs (default all +), kept in the layer that does not vary
    (``"a1"`` varies a_i1 only, ``"a2"`` a_i2 only, ``"none"`` neither).
    """
    s1_base, s2_base = (np.ones(n), np.ones(n)) if base is None else (np.asarray(b, dtype=float) for b in base)
    if directions == "none":
        return [(s1_base.copy(), s2_base.copy())]
    layers = {"all": 2 * n, "a1": n, "a2": n}[directions]
    out = []
    for bits in itertools.product([1.0, -1.0], repeat=layers):
        signs = np.array(bits)
        if directions == "all":
            out.append((signs[:n], signs[n:]))
        elif directions == "a1":
            out.append((signs, s2_base.copy()))
        else:
            out.append((s1_base.copy(), signs))
    return out


def pattern_label(s1: np.ndarray, s2: np.ndarray) -> str:
    """``"+-++/++-+"``: the signs of a_i1 then of a_i2."""
    sym = {1.0: "+", -1.0: "-"}
    return "".join(sym[float(s)] for s in s1) + "/" + "".join(sym[float(s)] for s in s2)


def _columns_of(key: str, value) -> dict:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return {key: float(arr)}
    return {f"{key}[{i}]": float(v) for i, v in enumerate(arr)}


def _base(r: Reader, raw, source: str, allow_python: bool) -> tuple[str, Scenario]:
    if not isinstance(raw, str) or not raw:
        r.fail("base", f"expected a built-in scenario ({', '.join(BUILTIN)}) or a scenario file, got {kind_of(raw)}")
    if raw in BUILTIN:
        return raw, builtin_scenario(raw)
    path = Path(raw)
    if not path.is_absolute() and not source.startswith("<"):
        path = Path(source).parent / path
    if not path.exists():
        r.fail("base", f"no built-in scenario or file named {raw!r} (looked for {path})")
    return raw, load_scenario(path, allow_python=allow_python)


def loads_sweep(text: str, *, source: str = "<string>", allow_python: bool = False) -> Sweep:
    """Read a sweep from TOML text; ``source`` names it in errors and anchors a relative base."""
    r = _SweepReader(source)
    raw = parse_toml(text, source, SweepError)
    raw = r.table(raw, "", TOP_KEYS, required=("base",))
    base_name, scenario = _base(r, raw["base"], source, allow_python)
    n = scenario.problem.n
    name = raw.get("name", Path(source).stem if not source.startswith("<") else "sweep")
    if not isinstance(name, str) or not name:
        r.fail("name", f"expected a non-empty string, got {kind_of(name)}")
    directions = r.choice(raw.get("directions", "none"), "directions", DIRECTIONS)
    settings: dict[str, Any] = {
        "name": name,
        "base": base_name,
        "directions": directions,
        "chunk_size": r.integer(raw.get("chunk_size", 8), "chunk_size", minimum=1),
        "max_steps": r.integer(raw.get("max_steps", DEFAULT_MAX_STEPS), "max_steps", minimum=1),
        "verify": _verify(r, raw.get("verify", False)),
        "verify_seed": r.integer(raw.get("verify_seed", 0), "verify_seed", minimum=0),
        "verify_factor": r.number(raw.get("verify_factor", 100.0), "verify_factor", positive=True),
        "verify_rounds": r.integer(raw.get("verify_rounds", 2), "verify_rounds", minimum=1),
    }
    if settings["verify_rounds"] > 3:
        r.fail("verify_rounds", f"at most 3 (each round divides the tolerances by verify_factor again), got "
               f"{settings['verify_rounds']}")  # fmt: skip
    if "method" in raw:
        settings["method"] = r.choice(raw["method"], "method", METHODS)
    if "step_control" in raw:
        settings["step_control"] = r.choice(raw["step_control"], "step_control", STEP_CONTROLS)
    for key in ("rtol", "atol"):
        if key in raw:
            settings[key] = r.number(raw[key], key, positive=True)
    if "solve" in raw:
        settings["solve"] = r.choice(raw["solve"], "solve", SOLVES)
        if settings["solve"] == "by_follower":
            _check_by_follower(r, scenario)
    if settings["verify_factor"] <= 1.0:
        r.fail("verify_factor", f"must be > 1 (the reference runs use rtol and atol divided by it), got "
               f"{settings['verify_factor']:g}")  # fmt: skip
    if "t1" in raw:
        settings["t1"] = r.number(raw["t1"], "t1", positive=True)
        if settings["t1"] <= scenario.t0:
            r.fail("t1", f"must be after the scenario's t0 = {scenario.t0:g}")
    if "saveat" in raw:
        settings["saveat"] = r.number(raw["saveat"], "saveat", positive=True)
    horizon = settings.get("t1", scenario.t1) - scenario.t0
    if settings.get("saveat", scenario.saveat) > horizon:
        where = "saveat" if "saveat" in raw else "t1"
        r.fail(
            where, f"the output step {settings.get('saveat', scenario.saveat):g} s exceeds the horizon {horizon:g} s"
        )
    check_output_times(r, "saveat" if "saveat" in raw else "t1", horizon, settings.get("saveat", scenario.saveat))
    try:
        scenario.problem.check_horizon(scenario.t0, scenario.t0 + horizon)
    except ValueError as exc:
        r.fail("t1", f"the base's fault over this horizon: {exc}")
    grid = _grid(r, raw.get("grid", {}), scenario)
    settings["grid"] = grid
    random: dict[str, Any] = {"draws": 1, "seed": 0, "vary": {}}
    dists: dict[str, dict] = {}
    if "random" in raw:
        random, dists = _random(r, raw["random"], scenario)
    settings["random"] = random
    for key in grid:
        if key in dists:
            r.fail(f'random.vary."{key}"', "is also on the grid; vary a key either on the grid or by the draws")
    if directions != "none":
        for key in (*grid, *dists):
            if key in ("agents.a1", "agents.a2"):
                where = "grid" if key in grid else "random.vary"
                r.fail(f'{where}."{key}"', f"the signs of {key} are set by directions = {directions!r}")
    # Counted before anything is built: 2^(2n) patterns of a large network would not fit in memory.
    draws = random["draws"]
    layers = {"none": 0, "all": 2 * n, "a1": n, "a2": n}[directions]
    total = 2**layers * int(np.prod([len(v) for v in grid.values()], dtype=object)) * draws
    if total > MAX_RUNS:
        r.fail("", f"{total:,} runs is more than {MAX_RUNS:,}; narrow the sweep")
    base_signs = (np.sign(scenario.problem.agents.a1), np.sign(scenario.problem.agents.a2))
    patterns = sign_patterns(n, directions, base_signs)
    indices = list(range(len(patterns)))
    if "patterns_seed" in raw and "patterns" not in raw:
        r.fail("patterns_seed", "seeds the sample of sign patterns; give patterns = <how many> too")
    if "patterns" in raw:
        if directions == "none":
            r.fail("patterns", 'samples the sign patterns of directions = "all", "a1" or "a2"; directions is "none"')
        size = r.integer(raw["patterns"], "patterns", minimum=1)
        if size > len(patterns):
            r.fail("patterns", f"a sample of {size} from {len(patterns)} sign patterns; give at most {len(patterns)}")
        settings["patterns"] = size
        settings["patterns_seed"] = r.integer(raw.get("patterns_seed", 0), "patterns_seed", minimum=0)
        rng_patterns = np.random.default_rng(settings["patterns_seed"])
        indices = sorted(int(k) for k in rng_patterns.choice(len(patterns), size=size, replace=False))
    grid_points = list(itertools.product(*grid.values())) if grid else [()]
    rng = np.random.default_rng(random["seed"])
    drawn = {key: _draw(rng, dist, draws, n) for key, dist in dists.items()}
    base_a1, base_a2 = np.abs(scenario.problem.agents.a1), np.abs(scenario.problem.agents.a2)
    variations: list[dict] = []
    columns: list[dict[str, Any]] = []
    for p in indices:
        s1, s2 = patterns[p]
        for g, point in enumerate(grid_points):
            for d in range(draws):
                variation: dict[str, Any] = {}
                cols: dict[str, Any] = {"run": len(variations)}
                if directions != "none":
                    variation["agents.a1"] = (base_a1 * s1).tolist()
                    variation["agents.a2"] = (base_a2 * s2).tolist()
                    negative = int((s1 < 0).sum() + (s2 < 0).sum())
                    cols.update(pattern=pattern_label(s1, s2), pattern_index=p, n_negative=negative)
                if grid:
                    cols["grid_point"] = g
                for key, value in zip(grid, point, strict=True):
                    variation[key] = value
                    cols.update(_columns_of(key, value))
                if dists:
                    cols["draw"] = d
                for key, values in drawn.items():
                    row = values[d]
                    value = float(row[0]) if row.size == 1 else row.tolist()
                    variation[key] = value
                    cols.update(_columns_of(key, value))
                variations.append(variation)
                columns.append(cols)
    _check_runs(r, scenario, variations, columns)
    return Sweep(name, scenario, variations, columns, settings, tuple(grid), tuple(dists), allow_python)


def _check_by_follower(r: Reader, scenario: Scenario) -> None:
    """What solving follower by follower needs: no cycle among the followers, one rate."""
    from ..simulation.byfollower import follower_order

    try:
        follower_order(scenario.problem)
    except ValueError as exc:
        r.fail("solve", str(exc).partition(": ")[2])
    if scenario.solver.multirate:
        r.fail("solve", "by_follower gives every follower its own steps; the base scenario sets solver.multirate")


def _check_runs(r: Reader, scenario: Scenario, variations: list, columns: list) -> None:
    """Every run must build (a drawn omega < 0, a wrong shape...) before anything is computed."""
    checked = set()
    for variation, cols in zip(variations, columns, strict=True):
        key = json.dumps(variation, sort_keys=True)
        if key in checked:
            continue
        checked.add(key)
        try:
            problem, controller = apply_variation(scenario.problem, scenario.controller, variation)
            # What a worker would do first: same compiled structure, states and parameters that fit.
            check_same_structure(scenario.problem, problem, variation)
            initial_state(problem, controller)
            controller.pack(problem)
            implementation = apply_implementation(scenario.implementation, variation)
            implementation.check(problem, scenario.t0, scenario.t1)
            controller.for_sample_period(implementation.sample_period)
        except (ValueError, TypeError) as exc:
            r.fail(f"run {cols['run']}", f"{exc} (with {variation})")


def load_sweep(path: str | Path, *, allow_python: bool = False) -> Sweep:
    """Read a sweep file (see the module docstring); errors name the file and the key."""
    return loads_sweep(read_text(path, SweepError), source=str(path), allow_python=allow_python)


def builtin_sweep(name: str) -> Sweep:
    """A shipped sweep: ``directions-case1`` (the 256 sign patterns of Case 1)."""
    return loads_sweep(shipped_text(name, BUILTIN_SWEEPS, "sweep"), source=f"{name}.toml")
