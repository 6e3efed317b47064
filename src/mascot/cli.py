"""The ``mascot`` command line: reproduce the paper, run a case or scenario file, compare schemes, sweep."""

from __future__ import annotations

import argparse
import copy
import json
import signal
import sys
from importlib import resources
from pathlib import Path

import tomli_w

from . import __version__
from .analysis import comparison_markdown, comparison_rows, describe_metric, theory_summary, tracking_metrics
from .cases import CASES, SCHEME_LABELS, SCHEMES
from .control.scheme1 import ALPHA_DOT_MODES, Scheme1
from .control.scheme2 import RECONSTRUCTION_NOTE
from .plotting import comparison_figures, paper_figures
from .scenario import BUILTIN, Scenario, ScenarioError, builtin_scenario, load_scenario, loads_scenario
from .simulation import SolverOptions, simulate
from .studies.spec import BUILTIN_SWEEPS

FIRST_FIGURE = {"case1": 3, "case2": 10}
LABELS = {
    "case1": "Case 1",
    "case2": "Case 2, ship steering",
    "case1-mixed": "Case 1 with a_12 < 0, a_31 < 0",
    "case2-mixed": "Case 2 with a_12 < 0, a_31 < 0",
}
# Case 2's output is the ship's heading and its derivative the yaw rate.
UNITS = {"case1": None, "case2": {"x": "rad", "dx": "rad", "v": "rad/s", "alpha": "rad/s"}}
DEFAULT_SCHEMES = ("scheme1", "scheme2", "fixed+", "fixed-")
# ``mascot reproduce`` runs the two cases at these tolerances: at rtol 1e-6 Case 2's control energy
# changes by 3.5 % when the tolerances are divided by 100; here every printed metric holds.
REPRODUCE_RTOL = 1e-8
REPRODUCE_ATOL = 1e-11
# Each compared run stops after this many steps, so a scheme that stiffens ends with a status.
COMPARISON_MAX_STEPS = 300_000


def with_overrides(scenario: Scenario, *, allow_python: bool = False, **changes) -> Scenario:
    """The scenario with some settings replaced (``section__key=value``; None leaves it)."""
    if all(value is None for value in changes.values()):
        return scenario
    settings = copy.deepcopy(scenario.settings)
    for key, value in changes.items():
        if value is not None:
            section, name = key.split("__")
            settings[section][name] = value
    return loads_scenario(
        tomli_w.dumps(settings), source=f"{scenario.name} (with command-line options)", allow_python=allow_python
    )


def run_scenario(
    scenario: Scenario,
    out: Path,
    *,
    formats: tuple[str, ...] = ("png",),
    progress: bool = True,
    verify: bool = False,
) -> dict:
    """Simulate a scenario and write figures, metrics.json, results.nc and summary.md.

    The results record the resolved scenario (``scenario_toml``) and the mascot version, so
    ``mascot run --from-result out/results.nc`` repeats the run. With ``verify`` the run is
    repeated at rtol and atol / 100, and the tables show the digits that this confirms.
    """
    problem, controller = scenario.problem, scenario.controller
    text = scenario.to_toml()
    metadata = {"scenario_toml": text, "scenario_sha256": _sha256(text), "mascot_version": __version__}
    result = simulate(
        problem,
        controller,
        t0=scenario.t0,
        t1=scenario.t1,
        saveat=scenario.saveat,
        solver=scenario.solver,
        progress=progress,
        metadata=metadata,
        verify=verify,
    )
    out.mkdir(parents=True, exist_ok=True)
    name = scenario.name
    # The paper's figure numbers, titles and units only for the paper's own problem, not for
    # any scenario that happens to be called case1 or case2.
    paper = name if is_paper_problem(scenario) else None
    figures = paper_figures(
        result,
        out,
        first_number=FIRST_FIGURE.get(paper, 1),
        label=LABELS.get(paper, name),
        formats=formats,
        units=UNITS.get(paper),
    )
    report = {
        "case": name,
        "paper_case": paper is not None,
        "controller": controller.describe(),
        "alpha_dot": scenario.settings["controller"].get("alpha_dot"),
        "status": result.status,
        "message": result.message,
        "metrics": tracking_metrics(result),
        "theory": theory_summary(problem.graph, controller) if isinstance(controller, Scheme1) else None,
        "solver_stats": result.stats,
        "solver": {"method": scenario.solver.method, "rtol": scenario.solver.rtol, "atol": scenario.solver.atol},
        "verification": None if result.verification is None else result.verification.to_dict(),
        "figures": [p.name for p in figures],
    }
    (out / "metrics.json").write_text(json.dumps(report, indent=2) + "\n")
    result.to_netcdf(out / "results.nc")
    (out / "summary.md").write_text(summary_markdown(report))
    return report


def _sha256(text: str) -> str:
    import hashlib

    return hashlib.sha256(text.encode()).hexdigest()


def is_paper_problem(scenario: Scenario) -> bool:
    """The scenario's agents, graph, leader and fault are those of the shipped case of its name."""
    if scenario.name not in BUILTIN:
        return False
    shipped = builtin_scenario(scenario.name).settings
    return all(scenario.settings.get(k) == shipped.get(k) for k in ("agents", "graph", "leader", "fault"))


def scenario_from_result(path: Path, *, allow_python: bool = False) -> Scenario:
    """The scenario recorded in a results.nc written by ``mascot run`` or ``reproduce``."""
    import xarray as xr

    try:
        with xr.open_dataset(path) as ds:
            attrs = dict(ds.attrs)
    except (OSError, ValueError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ScenarioError(f"{path}: cannot read as NetCDF: {reason}") from None
    if "scenario_toml" not in attrs:
        raise ScenarioError(f"{path}: records no scenario (it was not written by mascot run or reproduce)")
    text = attrs["scenario_toml"]
    if not isinstance(text, str):
        raise ScenarioError(f"{path}: the recorded scenario is not text (got {type(text).__name__})")
    if "scenario_sha256" in attrs and attrs["scenario_sha256"] != _sha256(text):
        raise ScenarioError(
            f"{path}: the recorded scenario was changed after the run (its checksum does not match), so this "
            "would not repeat it; save the scenario to a file and use mascot run FILE"
        )
    if attrs.get("mascot_version") != __version__:
        print(f"note: {path} was written by mascot {attrs.get('mascot_version')}, this is {__version__}")
    return loads_scenario(text, source=f"{path} (recorded scenario)", allow_python=allow_python)


def run_comparison(
    case: str,
    schemes: tuple[str, ...],
    out: Path,
    *,
    t1: float = 30.0,
    solver: SolverOptions | None = None,
    formats: tuple[str, ...] = ("png",),
    progress: bool = True,
    verify: bool = False,
) -> dict:
    """Run every scheme on one case; write the comparison figures, comparison.json/.md, results."""
    problem = CASES[case]()
    results = {}
    for name in schemes:
        results[name] = simulate(problem, SCHEMES[name](), t1=t1, solver=solver, progress=progress, verify=verify)
    out.mkdir(parents=True, exist_ok=True)
    note = RECONSTRUCTION_NOTE if "scheme2" in schemes else ""
    figures = comparison_figures(
        results, out, labels=SCHEME_LABELS, case_label=LABELS.get(case, case), formats=formats, note=note
    )
    rows = comparison_rows(results)
    report = {
        "case": case,
        "schemes": list(schemes),
        "runs": {
            name: {
                "status": r.status,
                "message": r.message,
                "t_final": r.stats["t_final"],
                "stats": r.stats,
                "verification": None if r.verification is None else r.verification.to_dict(),
            }
            for name, r in results.items()
        },
        "rows": rows,
        "note": note,
        "figures": [p.name for p in figures],
    }
    (out / "comparison.json").write_text(json.dumps(report, indent=2) + "\n")
    text = comparison_markdown(rows, title=f"Comparison on {LABELS.get(case, case)}")
    runs = "\n".join(
        f"- {SCHEME_LABELS.get(n, n)}: **{r.status}** ({r.message})"
        + ("" if r.verification is None or not r.converged else f"; {r.verification.summary()}")
        for n, r in results.items()
    )
    text += "\n" + runs + "\n" + (f"\n{note}\n" if note else "")
    (out / "comparison.md").write_text(text)
    for name, result in results.items():
        result.to_netcdf(out / f"results_{name}.nc")
    return report


def summary_markdown(report: dict) -> str:
    """A markdown table of the per-agent metrics of one run."""
    m = report["metrics"]
    keys = list(m["overall"])
    mode = f", alpha-dot {report['alpha_dot']}" if report.get("alpha_dot") else ""
    solver = report.get("solver")
    tolerances = f" (rtol {solver['rtol']:g}, atol {solver['atol']:g})" if solver else ""
    check = report.get("verification")
    lines = [
        f"# {LABELS.get(report['case'], report['case']) if report.get('paper_case', True) else report['case']}{mode}",
        "",
        f"Status: **{report['status']}** ({report['message']}); "
        f"{report['solver_stats']['steps']} steps{tolerances}, solve {report['solver_stats']['solve_time_s']:.3f} s.",
        "",
    ]
    if check:
        verdict = "confirmed" if check["converged"] else "**NOT confirmed** (unconverged)"
        lines += [
            f"Verified by a run at rtol {check['rtol']:g}, atol {check['atol']:g} "
            f"(status {check['reference_status']}): {verdict}. Each value is printed to the significant digits "
            "that run confirms (a relative change below 5e-4 confirms 3 digits); `~` marks a value that it "
            "does not confirm to one digit.",
            "",
        ]
    lines += [
        "| agent | " + " | ".join(keys) + " |",
        "|---" * (len(keys) + 1) + "|",
    ]

    def cell(value: float, name: str, agent: int | None) -> str:
        if not check or name not in check["digits"]:
            return f"{value:.4g}"
        digits = check["digits"][name] if agent is None else check["agent_digits"].get(name, [4] * (agent + 1))[agent]
        if digits < 1:
            return f"~{value:.1g}"
        return f"{value:.{min(digits, 6)}g}"

    for i, row in enumerate(m["agents"]):
        lines.append(f"| {i + 1} | " + " | ".join(cell(row[k], k, i) for k in keys) + " |")
    lines.append("| worst | " + " | ".join(cell(m["overall"][k], k, None) for k in keys) + " |")
    lines += ["", "Metrics: " + "; ".join(f"`{k}`: {describe_metric(k)}" for k in keys) + "."]
    th = report.get("theory")
    if th:
        lines += [
            "",
            f"lambda_min(H) = {th['lambda_min_H']:.4g}, lambda_max(H^-1) = {th['lambda_max_H_inv']:.4g}, "
            f"sigma (eq. 48) = {th['sigma']:.4g}.",
        ]
    lines.append("")
    return "\n".join(lines)


def _formats(text: str) -> tuple[str, ...]:
    formats = tuple(f.strip() for f in text.split(",") if f.strip())
    for f in formats:
        if f not in ("png", "pdf", "svg"):
            raise argparse.ArgumentTypeError(f"unknown figure format {f!r}; choose from png, pdf, svg")
    return formats


def _schemes(text: str) -> tuple[str, ...]:
    names = tuple(name.strip() for name in text.split(",") if name.strip())
    if not names:
        raise argparse.ArgumentTypeError("expected at least one scheme name")
    for name in names:
        if name not in SCHEMES:
            raise argparse.ArgumentTypeError(f"unknown scheme {name!r}; choose from {', '.join(SCHEMES)}")
    return names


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
    sweep.add_argument("spec", help=f"a sweep file, or a built-in sweep ({', '.join(BUILTIN_SWEEPS)})")
    sweep.add_argument("--out", type=Path, required=True, help="output folder (resumed if it holds this sweep)")
    sweep.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    sweep.add_argument(
        "--dask",
        default=None,
        metavar="ADDRESS",
        help="send the chunks to the Dask scheduler at ADDRESS (e.g. tcp://host:8786), or 'local' for a LocalCluster",
    )
    sweep.add_argument("--formats", type=_formats, default=("png",), help="figure formats of the report")
    sweep.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    sweep.add_argument(
        "--verify",
        type=_verify_choice,
        default=None,
        metavar="all|none|N",
        help="re-run every run (all), none, or a seeded sample of N runs at rtol and atol / 100; a run whose "
        "outcome class changes is inconclusive (overrides the sweep file's verify)",
    )
    sweep.add_argument(
        "--allow-python",
        action="store_true",
        help="allow Python hooks in the base scenario (they run code from outside the file)",
    )

    report = sub.add_parser(
        "report",
        help="write the study report of a finished sweep",
        description="Read DIR/runs.parquet and write study.md and the figures (sign-pattern heat map, metric "
        "distributions, 2-D parameter map when two settings vary on a grid) to DIR/report/ or --out.",
    )
    report.add_argument("folder", type=Path, help="the sweep's output folder")
    report.add_argument("--out", type=Path, default=None, help="report folder (default FOLDER/report)")
    report.add_argument("--formats", type=_formats, default=("png",), help="figure formats, e.g. png,pdf")
    return parser


# What ``run``, ``compare`` and ``reproduce`` write into a folder: removed before a new run writes
# there, so that no figure of an earlier run is left beside the new ones.
OUTPUT_PATTERNS = ("fig*.png", "fig*.pdf", "fig*.svg", "comparison*.png", "comparison*.pdf", "comparison*.svg",
                   "metrics.json", "results*.nc", "summary.md", "comparison.json", "comparison.md")  # fmt: skip


class OutputError(ScenarioError):
    """An output folder that cannot be used."""


def prepare_output(out: Path, subfolders: tuple[str, ...] = ("",)) -> None:
    """Create ``out`` (and ``subfolders``) before anything is computed; remove an earlier run's outputs.

    Raises ``OutputError`` when ``out`` or a folder above it is a file, or it cannot be created.
    """
    for sub in subfolders:
        folder = out / sub if sub else out
        for parent in (folder, *folder.parents):
            if parent.exists() and not parent.is_dir():
                raise OutputError(f"--out: {parent} is a file, not a folder")
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"--out: cannot create {folder}: {exc.strerror or exc}") from None
        for pattern in OUTPUT_PATTERNS:
            for stale in folder.glob(pattern):
                if stale.is_file():
                    stale.unlink()


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "init":
        return write_template(args.name, force=args.force)
    try:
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


def run_direction_study(out: Path, *, formats: tuple[str, ...] = ("png",), progress: bool = True, workers=None):
    """The built-in direction study (every sign pattern of Case 1) into ``out``; returns its outcome."""
    from .studies import builtin_sweep, run_sweep, write_report

    outcome = run_sweep(builtin_sweep("directions-case1"), out, workers=workers, progress=progress)
    if outcome.complete:
        write_report(out, out / "report", formats=formats)
    return outcome


def with_verification(spec, verify):
    """The sweep with its ``verify`` setting replaced ("all", "none" or a sample size)."""
    import dataclasses

    settings = {**spec.settings, "verify": False if verify == "none" else verify}
    return dataclasses.replace(spec, settings=settings)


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
    print(f"sweep {spec.name}: {spec.runs} runs in chunks of {spec.chunk_size}, on {where}", flush=True)
    outcome = run_sweep(spec, args.out, workers=args.workers, dask=args.dask, progress=not args.no_progress)
    if outcome.interrupted:
        print(
            f"interrupted by {outcome.interrupted}: {outcome.runs_done} of {outcome.runs} runs are on disk in "
            f"{args.out}; run the same command to resume",
            file=sys.stderr,
        )
        return 128 + int(getattr(signal, outcome.interrupted))
    report = write_report(args.out, args.out / "report", formats=args.formats)
    print(report.read_text())
    print(
        f"{outcome.computed} runs computed ({outcome.runs - outcome.computed} were on disk) in "
        f"{outcome.wall_time_s:.1f} s; wrote {outcome.table} and {report.parent}"
    )
    return 0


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
    path.write_text(resources.files("mascot.scenarios").joinpath("template.toml").read_text())
    print(f"wrote {path}; run it with: mascot run {path} --out out/{path.stem}")
    return 0


def _capped_solver(args, max_steps: int) -> SolverOptions:
    """The comparison's solver: the command line's options (or the defaults) and a step cap."""
    defaults = SolverOptions()
    return SolverOptions(
        method=args.method or defaults.method,
        rtol=args.rtol or defaults.rtol,
        atol=args.atol or defaults.atol,
        max_steps=max_steps,
    )


def _dispatch(args, parser) -> int:
    solver_opts = dict(method=args.method, rtol=args.rtol, atol=args.atol)
    overrides = dict(controller__alpha_dot=args.alpha_dot, **{f"solver__{k}": v for k, v in solver_opts.items()})
    progress = not args.no_progress
    if args.command == "compare":
        if args.max_steps < 1:
            parser.error("--max-steps: expected a positive integer")
        prepare_output(args.out)
        capped = _capped_solver(args, args.max_steps)
        report = run_comparison(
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
    prepare_output(args.out, ("", "case1", "case2", "comparison"))
    # The cases at tolerances where their printed numbers hold (verified at / 100 by default).
    case_overrides = {
        **overrides,
        "solver__rtol": args.rtol or REPRODUCE_RTOL,
        "solver__atol": args.atol or REPRODUCE_ATOL,
    }
    reports = [
        run_scenario(
            with_overrides(builtin_scenario(case), **case_overrides),
            args.out / case,
            formats=args.formats,
            progress=progress,
            verify=not args.no_verify,
        )
        for case in ("case1", "case2")
    ]
    capped = _capped_solver(args, COMPARISON_MAX_STEPS)
    run_comparison(
        "case2",
        DEFAULT_SCHEMES,
        args.out / "comparison",
        solver=capped,
        formats=args.formats,
        progress=progress,
    )
    text = "\n".join(summary_markdown(r) for r in reports)
    text += "\n" + (args.out / "comparison" / "comparison.md").read_text()
    if not args.skip_directions:
        outcome = run_direction_study(args.out / "directions", formats=args.formats, progress=progress)
        if outcome.interrupted:
            print(f"interrupted by {outcome.interrupted}; run the same command to resume", file=sys.stderr)
            return 128 + int(getattr(signal, outcome.interrupted))
        text += "\n" + (args.out / "directions" / "report" / "study.md").read_text()
    (args.out / "summary.md").write_text(text)
    print(text)
    print(f"wrote {args.out}")
    return 0 if all(r["status"] == "success" for r in reports) else 2


if __name__ == "__main__":
    sys.exit(main())
