"""Tuning any controller's parameters: Optuna trials judged on sets of runs, resumable, validated by a sweep."""

from .run import TuneOutcome, read_trials, scenario_toml, tune
from .spec import (
    BUILTIN_TUNINGS,
    Objective,
    SearchParameter,
    Tuning,
    TuningError,
    builtin_tuning,
    load_tuning,
    loads_tuning,
)

__all__ = [
    "BUILTIN_TUNINGS",
    "Objective",
    "SearchParameter",
    "TuneOutcome",
    "Tuning",
    "TuningError",
    "builtin_tuning",
    "load_tuning",
    "loads_tuning",
    "read_trials",
    "scenario_toml",
    "tune",
]
