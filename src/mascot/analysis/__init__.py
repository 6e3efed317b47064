"""Analysis of results: tracking metrics, the verification of a run at tighter tolerances, and the
paper's theoretical quantities."""

from .comparison import comparison_markdown, comparison_rows
from .metrics import (
    METRIC_DESCRIPTIONS,
    control_energy,
    describe_metric,
    iae,
    ise,
    itae,
    max_error_after,
    peak_abs,
    rms_last_third,
    settling_time,
    tracking_metrics,
)
from .theory import h_spectrum, lambda_max_h_inv, lambda_min_h, sigma, theory_summary, ultimate_bound
from .verification import compare_runs, tightened, verify

__all__ = [
    "METRIC_DESCRIPTIONS",
    "compare_runs",
    "comparison_markdown",
    "comparison_rows",
    "control_energy",
    "describe_metric",
    "h_spectrum",
    "iae",
    "ise",
    "itae",
    "lambda_max_h_inv",
    "lambda_min_h",
    "max_error_after",
    "peak_abs",
    "rms_last_third",
    "settling_time",
    "sigma",
    "theory_summary",
    "tightened",
    "tracking_metrics",
    "ultimate_bound",
    "verify",
]
