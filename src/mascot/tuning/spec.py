"""Tuning files: a base scenario, the runs each trial is judged on, a search space, objectives, constraints.

A tuning file (TOML)::

    name = "tune-case1-directions"
    base = "case1"                 # a built-in scenario or a scenario file (relative to this file)
    trials = 48                    # trials in all (a resumed tuning goes on to this number)
    seed = 0
    batch = 2                      # trials asked together; the table depends on seed and batch only
    sampler = "tpe"                # tpe (default for one objective), nsga2 (default for several), cmaes, random
    # startup_trials = 10          # tpe: random trials before the model is used
    # population = 16              # nsga2: population size
    pruning = true                 # stop a trial as soon as it fails a constraint or cannot beat the best
    t1 = 30.0                      # horizon of every run; default the base's
    rtol = 1e-6                    # tolerances and step cap of every run; default the base's
    atol = 1e-9
    max_steps = 300000

    [evaluate]                     # the runs of one trial: the keys of a sweep file
    directions = "all"             # none (default), all, a1, a2
    patterns = 32                  # a seeded sample of the sign patterns
    patterns_seed = 0
    # [evaluate.grid] / [evaluate.random] as in sweep files (initial states, fault parameters)

    [search]                       # any numeric controller parameter, a number or one per agent
    "controller.rho1" = { low = 1.0, high = 200.0, log = true }
    "controller.kappa2_0" = { low = 0.01, high = 10.0, log = true, per_agent = true }

    [[objective]]                  # one or more
    metric = "tracking_rate"       # tracking_rate, finished_rate, or a run metric with over = worst|mean

    [constraints]                  # must hold in every run; value: mean shortfall over the set (0 = met)
    finishes = true                # every run reaches t1
    tracks = true                  # every run tracks: max |x_i - x_d| after 10 s <= band
    peak_abs_u = 100.0             # max |u_i| over every accepted step <= this
    saturated_tracks = 100.0       # the same run with |uF| <= 100 added after the fault tracks
    # band = 0.05

    [validate]                     # the chosen parameters on the full set (all sign patterns), by the sweep engine
    rtol = 1e-8
    atol = 1e-11
    verify = false                 # as in sweep files: re-run at tolerances / 100

Every error is one line, ``FILE: key.path: reason``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .._version import __version__
from ..analysis.studies import TRACK_BAND
from ..reader import Reader, kind_of, parse_toml, read_text, shipped_text
from ..scenario import ScenarioError
from ..studies.spec import Sweep, SweepError, _numeric_fields, loads_sweep

__all__ = [
    "Tuning",
    "TuningError",
    "Objective",
    "SearchParameter",
    "load_tuning",
    "loads_tuning",
    "builtin_tuning",
    "BUILTIN_TUNINGS",
    "RUN_METRICS",
    "SET_METRICS",
]

BUILTIN_TUNINGS = ("tune-case1-directions", "tune-case1-bounded", "tune-case1-saturated", "tune-case2-bounded")
TOP_KEYS = (
    "name",
    "base",
    "trials",
    "seed",
    "batch",
    "sampler",
    "startup_trials",
    "population",
    "pruning",
    "t1",
    "saveat",
    "rtol",
    "atol",
    "max_steps",
    "evaluate",
    "search",
    "objective",
    "constraints",
    "validate",
)
EVALUATE_KEYS = ("directions", "patterns", "patterns_seed", "grid", "random")
SAMPLERS = ("tpe", "nsga2", "cmaes", "random")
# Metrics of one run (columns of a sweep table); an objective takes their worst or mean over the set.
RUN_METRICS = (
    "max_abs_dx_after_10s",
    "rms_dx_last_third",
    "iae",
    "ise",
    "itae",
    "peak_abs_u",
    "peak_abs_uF",
    "control_energy",
    "settling_time_band_0.05",
)
# Metrics of the whole set (maximised).
SET_METRICS = ("tracking_rate", "finished_rate")
AGGREGATES = ("worst", "mean")
# The constraints, in the order they are judged and listed.
CONSTRAINTS = ("finishes", "tracks", "peak_abs_u", "saturated_tracks")
CONSTRAINT_KEYS = (*CONSTRAINTS, "band")
VALIDATE_KEYS = ("enabled", "rtol", "atol", "max_steps", "verify", "verify_rounds", "chunk_size")
# Trials beyond this are almost certainly a typo.
MAX_TRIALS = 100_000


class TuningError(ScenarioError):
    """A tuning file that cannot be used; the message is ``FILE: key.path: reason``."""


class _TuningReader(Reader):
    error = TuningError


@dataclass(frozen=True)
class SearchParameter:
    """One searched controller parameter: ``controller.<field>`` in [low, high], one or per agent."""

    key: str
    low: float
    high: float
    log: bool = False
    per_agent: bool = False

    @property
    def field(self) -> str:
        """The controller's field name."""
        return self.key.partition(".")[2]

    def names(self, n: int) -> list[str]:
        """The optimiser's parameter names: the key, or ``key[i]`` per agent."""
        return [f"{self.key}[{i}]" for i in range(n)] if self.per_agent else [self.key]


@dataclass(frozen=True)
class Objective:
    """One objective: a set metric (maximised) or the worst or mean of a run metric (minimised)."""

    metric: str
    over: str | None = None

    @property
    def name(self) -> str:
        """Its column in the trials table."""
        return self.metric if self.over is None else f"{self.over}_{self.metric}"

    @property
    def direction(self) -> str:
        """``"maximize"`` for the rates, ``"minimize"`` for the rest."""
        return "maximize" if self.metric in SET_METRICS else "minimize"


@dataclass(frozen=True, eq=False)
class Tuning:
    """A resolved tuning file.

    Attributes
    ----------
    name : str
    evaluation : Sweep
        The runs every trial is judged on (the base scenario is ``evaluation.scenario``).
    search : tuple of SearchParameter
    objectives : tuple of Objective
    constraints : dict
        ``finishes``, ``tracks`` (bool), ``peak_abs_u``, ``saturated_tracks`` (float or None), ``band``.
    settings : dict
        Every setting of the file, defaults filled in.
    source : str
        Where it was read from (anchors a relative base).
    """

    name: str
    evaluation: Sweep
    search: tuple
    objectives: tuple
    constraints: dict
    settings: dict
    source: str
    allow_python: bool = False

    @property
    def scenario(self):
        """The base scenario (its parameters are the reference every trial is compared with)."""
        return self.evaluation.scenario

    @property
    def trials(self) -> int:
        return self.settings["trials"]

    @property
    def batch(self) -> int:
        return self.settings["batch"]

    @property
    def sampler(self) -> str:
        return self.settings["sampler"]

    @property
    def constraint_names(self) -> tuple[str, ...]:
        """The constraints that apply, in a fixed order."""
        return tuple(k for k in CONSTRAINTS if self.constraints[k])

    def parameter_names(self) -> list[str]:
        """Every optimiser parameter, in order."""
        n = self.scenario.problem.n
        return [name for p in self.search for name in p.names(n)]

    def variation(self, params: dict) -> dict:
        """The sweep variation (``controller.<field>`` keys) of the optimiser's parameter values."""
        n = self.scenario.problem.n
        out: dict[str, Any] = {}
        for p in self.search:
            if p.per_agent:
                out[p.key] = [float(params[name]) for name in p.names(n)]
            else:
                out[p.key] = float(params[p.key])
        return out

    def base_values(self) -> dict:
        """The base scenario's value of every searched parameter (per optimiser name)."""
        n = self.scenario.problem.n
        out = {}
        for p in self.search:
            value = np.broadcast_to(np.asarray(getattr(self.scenario.controller, p.field), dtype=float), (n,))
            if p.per_agent:
                out.update({name: float(v) for name, v in zip(p.names(n), value, strict=True)})
            else:
                out[p.key] = float(value[0]) if np.all(value == value[0]) else float("nan")
        return out

    def validation_sweep(self, base: str, name: str) -> Sweep:
        """The full evaluation set (every sign pattern, no sample) as a sweep of ``base``."""
        v = self.settings["validate"]
        raw = {k: v2 for k, v2 in self.settings["evaluate"].items() if k not in ("patterns", "patterns_seed")}
        raw.update(name=name, base=base, chunk_size=v["chunk_size"], max_steps=v["max_steps"])
        for key in ("t1", "saveat"):
            if key in self.settings:
                raw[key] = self.settings[key]
        raw.update(rtol=v["rtol"], atol=v["atol"], verify=v["verify"], verify_rounds=v["verify_rounds"])
        if raw["verify"] is False:
            del raw["verify"]
        return loads_sweep(tomli_w.dumps(raw), source=self.source, allow_python=self.allow_python)

    @property
    def fingerprint(self) -> str:
        """Hash of everything that decides the trials table: settings, base scenario, mascot version."""
        digest = hashlib.sha256()
        decisive = {k: v for k, v in self.settings.items() if k not in ("trials", "validate")}
        digest.update(json.dumps(decisive, sort_keys=True).encode())
        digest.update(self.scenario.to_toml().encode())
        digest.update(__version__.encode())
        return digest.hexdigest()[:16]

    def to_toml(self) -> str:
        """The resolved settings as TOML."""
        return tomli_w.dumps(self.settings)


def _search(r: Reader, raw, scenario) -> tuple[tuple, dict]:
    raw = r.table(raw, "search", tuple(raw) if isinstance(raw, dict) else ())
    if not raw:
        r.fail("search", 'expected at least one parameter, e.g. "controller.rho1" = { low = 1.0, high = 100.0 }')
    fields = _numeric_fields(scenario.controller)
    out, settings = [], {}
    for key, spec in raw.items():
        path = f'search."{key}"'
        section, _, name = key.partition(".")
        if section != "controller" or not name:
            r.fail(path, "expected controller.<field> (a numeric parameter of the base's controller)")
        if name not in fields:
            r.fail(path, f"the controller has no numeric setting {name!r}; it has: {', '.join(fields)}")
        spec = r.table(spec, path, ("low", "high", "log", "per_agent"), required=("low", "high"))
        low = r.number(spec["low"], f"{path}.low")
        high = r.number(spec["high"], f"{path}.high")
        if not low < high:
            r.fail(path, f"expected low < high, got low = {low:g}, high = {high:g}")
        flags = {}
        for flag in ("log", "per_agent"):
            value = spec.get(flag, False)
            if not isinstance(value, bool):
                r.fail(f"{path}.{flag}", f"expected true or false, got {kind_of(value)}")
            flags[flag] = value
        if flags["log"] and low <= 0:
            r.fail(f"{path}.low", f"a log-scale range needs low > 0, got {low:g}")
        n = scenario.problem.n
        for end, value in (("low", low), ("high", high)):
            try:
                dataclasses.replace(scenario.controller, **{name: [value] * n if flags["per_agent"] else value})
            except (ValueError, TypeError) as exc:
                r.fail(f"{path}.{end}", f"not a valid {name}: {exc}")
        out.append(SearchParameter(key, low, high, **flags))
        settings[key] = {"low": low, "high": high, **flags}
    return tuple(out), settings


def _objectives(r: Reader, raw, t1: float) -> tuple[tuple, list]:
    if isinstance(raw, dict):
        raw = [raw]
    if not isinstance(raw, list) or not raw:
        r.fail("objective", 'expected one or more [[objective]] tables, e.g. metric = "tracking_rate"')
    out, settings = [], []
    for k, item in enumerate(raw):
        path = f"objective[{k}]"
        item = r.table(item, path, ("metric", "over"), required=("metric",))
        metric = r.choice(item["metric"], f"{path}.metric", (*SET_METRICS, *RUN_METRICS))
        over = None
        if metric in RUN_METRICS:
            over = r.choice(item.get("over", "worst"), f"{path}.over", AGGREGATES)
        elif "over" in item:
            r.fail(f"{path}.over", f"{metric} is a rate over the whole set; over applies to run metrics")
        if metric == "max_abs_dx_after_10s" and t1 <= 10.0:
            r.fail(f"{path}.metric", f"max_abs_dx_after_10s needs a horizon past 10 s; t1 is {t1:g}")
        objective = Objective(metric, over)
        if objective in out:
            r.fail(path, f"the objective {objective.name} is given twice")
        out.append(objective)
        settings.append({"metric": metric, **({"over": over} if over else {})})
    return tuple(out), settings


def _constraints(r: Reader, raw, objectives: tuple) -> dict:
    raw = r.table(raw, "constraints", CONSTRAINT_KEYS)
    out: dict[str, Any] = {}
    for key in ("finishes", "tracks"):
        value = raw.get(key, False)
        if not isinstance(value, bool):
            r.fail(f"constraints.{key}", f"expected true or false, got {kind_of(value)}")
        out[key] = value
    for key in ("peak_abs_u", "saturated_tracks"):
        out[key] = r.number(raw[key], f"constraints.{key}", positive=True) if key in raw else None
    out["band"] = r.number(raw.get("band", TRACK_BAND), "constraints.band", positive=True)
    # A run metric is a number only for a run that reaches t1: such objectives need every run to finish.
    if any(o.over is not None for o in objectives) or out["tracks"] or out["peak_abs_u"]:
        out["finishes"] = True
    return out


def _validate(r: Reader, raw, settings: dict, scenario) -> dict:
    raw = r.table(raw, "validate", VALIDATE_KEYS)
    enabled = raw.get("enabled", True)
    if not isinstance(enabled, bool):
        r.fail("validate.enabled", f"expected true or false, got {kind_of(enabled)}")
    out: dict[str, Any] = {"enabled": enabled}
    out["rtol"] = r.number(raw.get("rtol", settings.get("rtol", scenario.solver.rtol)), "validate.rtol", positive=True)
    out["atol"] = r.number(raw.get("atol", settings.get("atol", scenario.solver.atol)), "validate.atol", positive=True)
    out["max_steps"] = r.integer(raw.get("max_steps", settings["max_steps"]), "validate.max_steps", minimum=1)
    out["chunk_size"] = r.integer(raw.get("chunk_size", 4), "validate.chunk_size", minimum=1)
    verify = raw.get("verify", False)
    if not (verify is False or verify == "all" or (isinstance(verify, int) and not isinstance(verify, bool))):
        r.fail("validate.verify", f'expected false, "all" or a number of runs to sample, got {verify!r}')
    out["verify"] = verify
    out["verify_rounds"] = r.integer(raw.get("verify_rounds", 2), "validate.verify_rounds", minimum=1)
    return out


def _evaluation(r: Reader, raw: dict, top: dict, source: str, allow_python: bool) -> Sweep:
    """The evaluation set, read by the sweep reader; its errors are given the tuning file's key paths."""
    evaluate = r.table(raw.get("evaluate", {}), "evaluate", EVALUATE_KEYS)
    sweep_raw = {"name": top["name"], "base": raw["base"], **evaluate, "max_steps": top["max_steps"]}
    for key in ("t1", "saveat", "rtol", "atol"):
        if key in raw:
            sweep_raw[key] = raw[key]
    try:
        return loads_sweep(tomli_w.dumps(sweep_raw), source=source, allow_python=allow_python)
    except SweepError as exc:
        message = str(exc)
        prefix = f"{source}: "
        if message.startswith(prefix):
            path, sep, reason = message[len(prefix) :].partition(": ")
            head = path.split(".")[0].split("[")[0].strip('"')
            if sep and head in EVALUATE_KEYS:
                raise TuningError(f"{source}: evaluate.{path}: {reason}") from None
        raise TuningError(message) from None


def loads_tuning(text: str, *, source: str = "<string>", allow_python: bool = False) -> Tuning:
    """Read a tuning from TOML text; ``source`` names it in errors and anchors a relative base."""
    r = _TuningReader(source)
    raw = parse_toml(text, source, TuningError)
    raw = r.table(raw, "", TOP_KEYS, required=("base", "search", "objective"))
    name = raw.get("name", Path(source).stem if not source.startswith("<") else "tuning")
    if not isinstance(name, str) or not name:
        r.fail("name", f"expected a non-empty string, got {kind_of(name)}")
    for key in ("t1", "saveat", "rtol", "atol"):
        if key in raw:
            r.number(raw[key], key, positive=True)
    top: dict[str, Any] = {"name": name, "max_steps": r.integer(raw.get("max_steps", 300_000), "max_steps", minimum=1)}
    evaluation = _evaluation(r, raw, top, source, allow_python)
    scenario = evaluation.scenario
    settings: dict[str, Any] = {
        "name": name,
        "base": raw["base"],
        "trials": r.integer(raw.get("trials", 50), "trials", minimum=1),
        "seed": r.integer(raw.get("seed", 0), "seed", minimum=0),
        "batch": r.integer(raw.get("batch", 2), "batch", minimum=1),
        "pruning": raw.get("pruning", True),
        "max_steps": top["max_steps"],
    }
    if settings["trials"] > MAX_TRIALS:
        r.fail("trials", f"at most {MAX_TRIALS:,}, got {settings['trials']:,}")
    if not isinstance(settings["pruning"], bool):
        r.fail("pruning", f"expected true or false, got {kind_of(settings['pruning'])}")
    for key in ("t1", "saveat", "rtol", "atol"):
        if key in raw:
            settings[key] = float(raw[key])
    search, settings["search"] = _search(r, raw["search"], scenario)
    varied = set(evaluation.grid_keys) | set(evaluation.random_keys)
    for p in search:
        if p.key in varied:
            r.fail(f'search."{p.key}"', "is also varied by [evaluate]; a parameter is either searched or varied")
    objectives, settings["objective"] = _objectives(r, raw["objective"], evaluation.t1)
    default_sampler = "tpe" if len(objectives) == 1 else "nsga2"
    settings["sampler"] = r.choice(raw.get("sampler", default_sampler), "sampler", SAMPLERS)
    constraints = _constraints(r, raw.get("constraints", {}), objectives)
    settings["constraints"] = {k: v for k, v in constraints.items() if v is not None}
    if settings["sampler"] == "cmaes":
        if len(objectives) > 1:
            r.fail("sampler", "cmaes optimises one objective; use nsga2 (or tpe) for several")
        if raw.get("constraints"):
            r.fail("sampler", "cmaes takes no constraints; use tpe or nsga2, or drop [constraints]")
    if "startup_trials" in raw:
        if settings["sampler"] != "tpe":
            r.fail("startup_trials", f"applies to sampler = 'tpe', not {settings['sampler']!r}")
        settings["startup_trials"] = r.integer(raw["startup_trials"], "startup_trials", minimum=1)
    if "population" in raw:
        if settings["sampler"] != "nsga2":
            r.fail("population", f"applies to sampler = 'nsga2', not {settings['sampler']!r}")
        settings["population"] = r.integer(raw["population"], "population", minimum=2)
    settings["evaluate"] = {k: v for k, v in raw.get("evaluate", {}).items()}
    settings["validate"] = _validate(r, raw.get("validate", {}), settings, scenario)
    return Tuning(name, evaluation, search, objectives, constraints, settings, source, allow_python)


def load_tuning(path: str | Path, *, allow_python: bool = False) -> Tuning:
    """Read a tuning file (see the module docstring); errors name the file and the key."""
    return loads_tuning(read_text(path, TuningError), source=str(path), allow_python=allow_python)


def builtin_tuning(name: str) -> Tuning:
    """A shipped tuning file (``BUILTIN_TUNINGS``)."""
    return loads_tuning(shipped_text(name, BUILTIN_TUNINGS, "tuning"), source=f"{name}.toml")
