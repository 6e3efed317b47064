"""The ``mascot`` command line: reproduce the paper, run a case or scenario file, compare schemes, sweep."""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
from pathlib import Path

from ._version import __version__
from .app import (
    COMPARISON_MAX_STEPS,
    DEFAULT_SCHEMES,
    REPRODUCE_ATOL,
    REPRODUCE_RTOL,
    OutputError,
    compare,
    is_paper_problem,
    prepare_output,
    reproduce,
    run_direction_study,
    run_scenario,
    scenario_from_result,
    summary_markdown,
    with_overrides,
    with_verification,
)
from .cases import CASES, SCHEMES
from .control.scheme1 import ALPHA_DOT_MODES
from .control.scheme2 import RECONSTRUCTION_NOTE
from .scenario import BUILTIN, ScenarioError, builtin_scenario, load_scenario, template_text
from .simulation import SolverOptions
from .studies.spec import BUILTIN_SWEEPS
from .tuning.spec import BUILTIN_TUNINGS

# Re-exported: the functions behind the commands live in ``mascot.app``.
__all__ = [
    "main",
    "build_parser",
    "run_scenario",
    "compare",
    "reproduce",
    "with_overrides",
    "scenario_from_result",
    "summary_markdown",
    "prepare_output",
    "is_paper_problem",
    "run_direction_study",
    "REPRODUCE_RTOL",
    "REPRODUCE_ATOL",
    "OutputError",
]


def _name_list(what: str, options, *, required: bool = False):
    """An argparse type: comma-separated names, each one of ``options`` (or of ``options()``, read late)."""

    def parse(text: str) -> tuple[str, ...]:
        allowed = options() if callable(options) else options
        names = tuple(name.strip() for name in text.split(",") if name.strip())
        if required and not names:
            raise argparse.ArgumentTypeError(f"expected at least one {what} name")
        for name in names:
            if name not in allowed:
                raise argparse.ArgumentTypeError(f"unknown {what} {name!r}; choose from {', '.join(allowed)}")
        return names

    return parse


def _gain_sets():
    from .studies.margins import GAINS

    return GAINS


_formats = _name_list("figure format", ("png", "pdf", "svg"))
_schemes = _name_list("scheme", SCHEMES, required=True)
_cases = _name_list("case", CASES)
_gains = _name_list("gain set", _gain_sets)


def _verify_choice(text: str):
    if text in ("all", "none"):
        return text
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected all, none or a number of runs, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number of runs >= 1, got {text!r}")
    return value


def _study_options(parser, what: str, builtin: tuple[str, ...], dask_help: str) -> None:
    """The arguments ``mascot sweep`` and ``mascot tune`` share: the file, the folder, where to run."""
    parser.add_argument("spec", help=f"a {what} file, or a built-in one ({', '.join(builtin)})")
    parser.add_argument("--out", type=Path, required=True, help=f"output folder (resumed if it holds this {what})")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    parser.add_argument("--dask", default=None, metavar="ADDRESS", help=dask_help)
    parser.add_argument("--formats", type=_formats, default=("png",), help="figure formats of the report")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument(
        "--allow-python",
        action="store_true",
        help="allow Python hooks in the base scenario (they run code from outside the file)",
    )


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mascot",
        description="Simulate adaptive fuzzy Nussbaum consensus tracking of leader-follower multi-agent systems.",
    )
    parser.add_argument("--version", action="version", version=f"mascot {__version__}")
    parser.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="MODULE",
        help="import MODULE first (repeatable): the schemes, faults and Nussbaum functions it defines become "
        "usable by their keys in scenario files, --schemes and sweeps",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--alpha-dot",
        choices=ALPHA_DOT_MODES,
        default=None,
        help="how alpha' is obtained: exact total derivative (the paper's, and the default) or a first-order "
        "filter; overrides the scenario",
    )
    common.add_argument("--formats", type=_formats, default=("png",), help="figure formats, e.g. png,pdf")
    common.add_argument("--method", choices=("RK45", "DOP853"), default=None, help="adaptive integrator (RK45)")
    common.add_argument(
        "--step-control", choices=("I", "PI"), default=None,
        help="step-size control: I (SciPy's, the default) or PI (Hairer's stabilised)",
    )  # fmt: skip
    common.add_argument(
        "--multirate", action="store_true", default=None,
        help="every follower with its own step size (RK45; for large networks)",
    )  # fmt: skip
    common.add_argument("--rtol", type=_positive_float, default=None, help="relative tolerance (1e-6)")
    common.add_argument("--atol", type=_positive_float, default=None, help="absolute tolerance (1e-9)")
    common.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    verify = argparse.ArgumentParser(add_help=False)
    verify.add_argument(
        "--verify",
        action="store_true",
        help="repeat every run at rtol and atol / 100 and print only the digits that it confirms",
    )

    rep = sub.add_parser(
        "reproduce",
        parents=[common],
        help="run both of the paper's cases and write figures and metrics",
        description="Run Case 1 and Case 2 over 30 s and write DIR/case1/ and DIR/case2/ with the paper's "
        "figures (3-9 and 10-16), metrics.json, results.nc and summary.md; DIR/comparison/ with the "
        "comparison of schemes on Case 2 (Figures 17-18, see `mascot compare`); DIR/directions/ with the "
        "study of all 256 sign patterns of Case 1's control directions (see `mascot sweep`); and DIR/summary.md.",
    )
    rep.add_argument("--out", type=Path, required=True, help="output folder")
    rep.add_argument(
        "--skip-directions", action="store_true", help="leave out the 256-run direction study (about 4 minutes)"
    )
    rep.add_argument(
        "--no-verify",
        action="store_true",
        help="do not repeat the two cases at rtol and atol / 100 (by default they are, and the tables "
        "print only the digits that the tighter runs confirm)",
    )

    run = sub.add_parser(
        "run",
        parents=[common, verify],
        help="run a built-in case or a scenario file",
        description="Run a built-in case (case1, case2) or a scenario file (TOML, see `mascot init`) and write "
        "its figures, metrics.json, results.nc (which records the resolved scenario) and summary.md. "
        "--from-result repeats the run recorded in a results.nc.",
    )
    run.add_argument("scenario", nargs="?", help="case1, case2, or a scenario file")
    run.add_argument("--from-result", type=Path, help="repeat the run recorded in this results.nc")
    run.add_argument("--t1", type=_positive_float, default=None, help="horizon in seconds (overrides the scenario)")
    run.add_argument(
        "--allow-python",
        action="store_true",
        help="allow the scenario's Python hooks (they run code from outside the file)",
    )
    run.add_argument("--out", type=Path, required=True, help="output folder")

    init = sub.add_parser(
        "init",
        help="write a commented example scenario file",
        description="Write NAME.toml: the paper's Case 1 as a scenario file, with every option explained.",
    )
    init.add_argument("name", help="file to write (.toml is added if missing)")
    init.add_argument("--force", action="store_true", help="overwrite an existing file")

    cmp_ = sub.add_parser(
        "compare",
        parents=[common, verify],
        help="compare schemes on one case (the paper's Figures 17-18)",
        description="Run several schemes on the same case and write fig17_x, fig18_v, comparison_dx and "
        "comparison_u figures, comparison.json and comparison.md (one row per scheme and agent), and "
        f"results_<scheme>.nc. Schemes: {', '.join(SCHEMES)}. {RECONSTRUCTION_NOTE}",
    )
    cmp_.add_argument("--case", choices=sorted(CASES), default="case2", help="built-in case (default case2)")
    cmp_.add_argument("--schemes", type=_schemes, default=DEFAULT_SCHEMES, help="comma-separated scheme names")
    cmp_.add_argument("--t1", type=_positive_float, default=30.0, help="horizon in seconds (default 30)")
    cmp_.add_argument(
        "--max-steps",
        type=int,
        default=COMPARISON_MAX_STEPS,
        help=f"stop a run after this many steps (default {COMPARISON_MAX_STEPS}), so a stiff scheme ends with a status",
    )
    cmp_.add_argument("--out", type=Path, required=True, help="output folder")

    sweep = sub.add_parser(
        "sweep",
        help="run a study: every sign pattern, a grid, random draws (resumable)",
        description="Run every run of a sweep file (see mascot.studies.spec; built-in: "
        f"{', '.join(BUILTIN_SWEEPS)}) in worker processes, or on a Dask cluster, and write DIR/runs.parquet "
        "(one row per run: what varied, status, metrics), written chunk by chunk under DIR/parts/, and the "
        "study report DIR/report/ (study.md and figures). An interrupted sweep (Ctrl-C, SIGTERM) keeps every "
        "finished chunk; the same command resumes it.",
    )
    _study_options(
        sweep,
        "sweep",
        BUILTIN_SWEEPS,
        "send the chunks to the Dask scheduler at ADDRESS (e.g. tcp://host:8786), or 'local' for a LocalCluster",
    )
    sweep.add_argument(
        "--verify",
        type=_verify_choice,
        default=None,
        metavar="all|none|N",
        help="re-run every run (all), none, or a seeded sample of N runs at rtol and atol / 100; a run whose "
        "outcome class changes is inconclusive (overrides the sweep file's verify)",
    )

    tune = sub.add_parser(
        "tune",
        help="search controller parameters with Optuna over a set of runs (resumable)",
        description="Run a tuning file (see mascot.tuning.spec; built-in: "
        f"{', '.join(BUILTIN_TUNINGS)}): Optuna trials, each judged on every run of the evaluation set (hardest "
        "first, stopped as soon as it fails a constraint or cannot beat the best), in worker processes or on "
        "Dask. Writes DIR/trials.parquet, DIR/best.toml (a scenario), the Pareto set for several objectives, the "
        "validation of the chosen parameters beside the base's on the full set (sweeps under DIR/validation/) "
        "and DIR/report/ (summary.md, figures). Stopped at any moment (Ctrl-C, SIGTERM, SIGKILL), the same "
        "command resumes it with no trial lost or repeated.",
    )
    _study_options(
        tune,
        "tuning",
        BUILTIN_TUNINGS,
        "evaluate the trials on the Dask scheduler at ADDRESS, or 'local' for a LocalCluster",
    )
    tune.add_argument("--no-validate", action="store_true", help="skip the validation sweeps of the chosen parameters")

    report = sub.add_parser(
        "report",
        help="write the study report of a finished sweep",
        description="Read DIR/runs.parquet and write study.md and the figures (sign-pattern heat map, metric "
        "distributions, 2-D parameter map when two settings vary on a grid) to DIR/report/ or --out.",
    )
    report.add_argument("folder", type=Path, help="the sweep's output folder")
    report.add_argument("--out", type=Path, default=None, help="report folder (default FOLDER/report)")
    report.add_argument("--formats", type=_formats, default=("png",), help="figure formats, e.g. png,pdf")
    margins = sub.add_parser(
        "margins",
        help="implementation margins: sample period, noise, delay, loss, event triggering",
        description="Run Scheme 1 (paper's gains, filtered alpha-dot) on the paper's cases as a digital, "
        "networked controller, one setting varied at a time, and write margins.md, margins.csv, margins.json "
        "and margins.png to --out.",
    )
    margins.add_argument("--out", type=Path, required=True, help="output folder")
    margins.add_argument("--cases", type=_cases, default=("case1", "case2"), help="comma-separated cases")
    margins.add_argument("--t1", type=float, default=30.0, help="horizon (s)")
    margins.add_argument("--period", type=float, default=1e-3, help="base sample period T (s) of the other margins")
    margins.add_argument("--gains", type=_gains, default=("paper", "reduced"), help="gain sets: paper,reduced")
    margins.add_argument("--periods", type=_numbers, default=None, help="sample periods to try, e.g. 1e-4,1e-3")
    margins.add_argument("--max-steps", type=int, default=300_000, help="step cap of each run")
    margins.add_argument("--no-verify", action="store_true", help="skip the re-runs at rtol and atol / 100")
    return parser


def _numbers(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not values or not all(v > 0 and v == v and v != float("inf") for v in values):
        raise argparse.ArgumentTypeError(f"expected positive, finite numbers, got {text!r}")
    return values


def _margins(args) -> int:
    from .studies.margins import PERIODS, MarginSettings, run_margins

    if args.max_steps < 1:
        raise ValueError(f"--max-steps: expected a positive integer, got {args.max_steps}")
    settings = MarginSettings(
        cases=args.cases,
        gains=args.gains,
        t1=args.t1,
        period=args.period,
        periods=args.periods or PERIODS,
        max_steps=args.max_steps,
        verify=not args.no_verify,
    )
    prepare_output(args.out)
    out = run_margins(args.out, settings, progress=lambda line: print(line, flush=True))
    print((out / "margins.md").read_text())
    print(f"wrote {out}")
    return 0


def load_plugins(argv: list[str] | None) -> None:
    """Import the ``--plugin`` modules before the arguments are checked (they add scheme names)."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--plugin", action="append", default=[])
    known, _ = pre.parse_known_args(argv)
    for module in known.plugin:
        try:
            importlib.import_module(module)
        except Exception as exc:  # an import runs the user's code: any error is theirs to see in one line
            reason = (str(exc).splitlines() or [""])[0]
            raise SystemExit(
                f"mascot: error: --plugin: cannot import {module!r}: {type(exc).__name__}: {reason}"
            ) from None


def main(argv: list[str] | None = None) -> int:
    load_plugins(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "init":
        return write_template(args.name, force=args.force)
    try:
        if args.command == "margins":
            return _margins(args)
        if args.command == "tune":
            if args.out.exists() and not args.out.is_dir():
                raise OutputError(f"--out: {args.out} is a file, not a folder")
            return run_tuning(args)
        if args.command in ("sweep", "report"):
            if getattr(args, "out", None) is not None and args.out.exists() and not args.out.is_dir():
                raise OutputError(f"--out: {args.out} is a file, not a folder")
            return run_study(args) if args.command == "sweep" else _report(args)
        return _dispatch(args, parser)
    except ScenarioError as exc:
        print(f"mascot: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, TypeError) as exc:
        # The API's own checks ("saveat: ... the limit is ..."): one line, the field first.
        print(f"mascot: error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}", file=sys.stderr)
        return 2


def run_study(args) -> int:
    """``mascot sweep``: run or resume a sweep, then write its report."""
    from .studies import builtin_sweep, load_sweep, run_sweep, write_report

    if args.workers is not None and args.workers < 1:
        print("mascot: error: --workers: expected a positive integer", file=sys.stderr)
        return 2
    if args.spec in BUILTIN_SWEEPS:
        spec = builtin_sweep(args.spec)
    else:
        spec = load_sweep(args.spec, allow_python=args.allow_python)
    if args.verify is not None:
        spec = with_verification(spec, args.verify)
    where = f"Dask ({args.dask})" if args.dask else "worker processes"
    # Solved by follower, a chunk is a whole group of runs that share solves (often > chunk_size).
    chunking = f"chunks of {spec.chunk_size}"
    if spec.by_follower:
        chunking = f"{len(spec.chunks())} chunks of runs that share solves"
    print(f"sweep {spec.name}: {spec.runs} runs in {chunking}, on {where}", flush=True)
    outcome = run_sweep(spec, args.out, workers=args.workers, dask=args.dask, progress=not args.no_progress)
    if outcome.interrupted:
        print(
            f"interrupted by {outcome.interrupted}: {outcome.runs_done} of {outcome.runs} runs are on disk in "
            f"{args.out}; run the same command to resume",
            file=sys.stderr,
        )
        return 128 + int(getattr(signal, outcome.interrupted))
    report = write_report(args.out, args.out / "report", formats=args.formats)
    from .htmlreport import write_index

    write_index(args.out, f"mascot sweep: {spec.name}", [(report.read_text(), report.parent)],
                {"runs": spec.runs, "rtol": spec.solver.rtol, "atol": spec.solver.atol})  # fmt: skip
    print(report.read_text())
    print(
        f"{outcome.computed} runs computed ({outcome.runs - outcome.computed} were on disk) in "
        f"{outcome.wall_time_s:.1f} s; wrote {outcome.table} and {report.parent}"
    )
    return 0


def run_tuning(args) -> int:
    """``mascot tune``: run or resume a tuning, validate its choice, write its report."""
    from .tuning import builtin_tuning, load_tuning, tune
    from .tuning.report import write_tuning_report

    if args.workers is not None and args.workers < 1:
        print("mascot: error: --workers: expected a positive integer", file=sys.stderr)
        return 2
    if args.spec in BUILTIN_TUNINGS:
        spec = builtin_tuning(args.spec)
    else:
        spec = load_tuning(args.spec, allow_python=args.allow_python)
    where = f"Dask ({args.dask})" if args.dask else "worker processes"
    print(f"tuning {spec.name}: {spec.trials} trials of {spec.evaluation.runs} runs, on {where}", flush=True)
    outcome = tune(spec, args.out, workers=args.workers, dask=args.dask, progress=not args.no_progress,
                   validate=not args.no_validate)  # fmt: skip
    if outcome.interrupted:
        print(
            f"interrupted by {outcome.interrupted}: {outcome.trials_done} of {outcome.trials} trials are in "
            f"{args.out}; run the same command to resume",
            file=sys.stderr,
        )
        return 128 + int(getattr(signal, outcome.interrupted))
    report = write_tuning_report(spec, args.out, formats=args.formats)
    print(report.read_text())
    print(f"{outcome.computed} trials evaluated in {outcome.wall_time_s:.1f} s; wrote {args.out} and {report.parent}")
    return 0 if outcome.best is not None else 2


def _report(args) -> int:
    from .studies import write_report

    default = (args.folder if args.folder.is_dir() else args.folder.parent) / "report"
    try:
        path = write_report(args.folder, args.out or default, formats=args.formats)
    except FileNotFoundError as exc:
        print(f"mascot: error: {exc}", file=sys.stderr)
        return 2
    print(path.read_text())
    print(f"wrote {path.parent}")
    return 0


def write_template(name: str, *, force: bool = False) -> int:
    """``mascot init``: write the commented example scenario."""
    path = Path(name if name.endswith(".toml") else f"{name}.toml")
    if path.exists() and not force:
        print(f"mascot: error: {path} exists; pass --force to overwrite it", file=sys.stderr)
        return 2
    if path.is_dir() or not path.parent.is_dir():
        where = "is a folder" if path.is_dir() else f"lies in {path.parent}, which is not an existing folder"
        print(f"mascot: error: {path} {where}", file=sys.stderr)
        return 2
    path.write_text(template_text())
    print(f"wrote {path}; run it with: mascot run {path} --out out/{path.stem}")
    return 0


def _capped_solver(args, max_steps: int) -> SolverOptions:
    """The comparison's solver: the command line's options (or the defaults) and a step cap."""
    defaults = SolverOptions()
    return SolverOptions(
        method=args.method or defaults.method,
        step_control=args.step_control or defaults.step_control,
        multirate=bool(args.multirate),
        rtol=args.rtol or defaults.rtol,
        atol=args.atol or defaults.atol,
        max_steps=max_steps,
    )


def _dispatch(args, parser) -> int:
    solver_opts = dict(
        method=args.method, step_control=args.step_control, multirate=args.multirate, rtol=args.rtol, atol=args.atol
    )
    overrides = dict(controller__alpha_dot=args.alpha_dot, **{f"solver__{k}": v for k, v in solver_opts.items()})
    progress = not args.no_progress
    if args.command == "compare":
        if args.max_steps < 1:
            parser.error("--max-steps: expected a positive integer")
        prepare_output(args.out)
        capped = _capped_solver(args, args.max_steps)
        compare(
            args.case,
            args.schemes,
            args.out,
            t1=args.t1,
            solver=capped,
            formats=args.formats,
            progress=progress,
            verify=args.verify,
        )
        print((args.out / "comparison.md").read_text())
        print(f"wrote {args.out}")
        return 0
    if args.command == "run":
        if (args.scenario is None) == (args.from_result is None):
            parser.error("give a scenario (case1, case2 or a file) or --from-result, not both")
        if args.from_result is not None:
            scenario = scenario_from_result(args.from_result, allow_python=args.allow_python)
        elif args.scenario in BUILTIN:
            scenario = builtin_scenario(args.scenario)
        else:
            scenario = load_scenario(args.scenario, allow_python=args.allow_python)
        scenario = with_overrides(scenario, allow_python=args.allow_python, simulation__t1=args.t1, **overrides)
        prepare_output(args.out)
        report = run_scenario(scenario, args.out, formats=args.formats, progress=progress, verify=args.verify)
        print(summary_markdown(report))
        print(f"wrote {args.out}")
        return 0 if report["status"] == "success" else 2
    for flag, value in (("--multirate", args.multirate), ("--step-control", args.step_control)):
        if value is not None:
            parser.error(f"{flag}: mascot reproduce runs the paper's solver settings; use it with mascot run")
    done = reproduce(
        args.out,
        rtol=args.rtol,
        atol=args.atol,
        method=args.method,
        alpha_dot=args.alpha_dot,
        formats=args.formats,
        progress=progress,
        verify=not args.no_verify,
        directions=not args.skip_directions,
    )
    if done.directions is not None and done.directions.interrupted:
        print(f"interrupted by {done.directions.interrupted}; run the same command to resume", file=sys.stderr)
        return 128 + int(getattr(signal, done.directions.interrupted))
    print(done.summary)
    print(f"wrote {args.out}")
    return 0 if done.success else 2


if __name__ == "__main__":
    sys.exit(main())
