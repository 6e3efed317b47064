"""The ``mascot`` command line: reproduce the paper, or run one case."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import __version__
from .analysis import comparison_markdown, comparison_rows, theory_summary, tracking_metrics
from .cases import CASES, SCHEME_LABELS, SCHEMES, paper_controller
from .control.scheme1 import ALPHA_DOT_MODES
from .control.scheme2 import RECONSTRUCTION_NOTE
from .plotting import comparison_figures, paper_figures
from .simulation import SolverOptions, simulate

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


def run_case(
    case: str,
    out: Path,
    *,
    alpha_dot: str = "exact",
    t1: float = 30.0,
    solver: SolverOptions | None = None,
    formats: tuple[str, ...] = ("png",),
    progress: bool = True,
) -> dict:
    """Simulate one built-in case and write figures, metrics.json, results.nc and summary.md."""
    problem = CASES[case]()
    controller = paper_controller(alpha_dot)
    result = simulate(problem, controller, t1=t1, solver=solver, progress=progress)
    out.mkdir(parents=True, exist_ok=True)
    figures = paper_figures(
        result, out, first_number=FIRST_FIGURE[case], label=LABELS[case], formats=formats, units=UNITS[case]
    )
    metrics = tracking_metrics(result)
    report = {
        "case": case,
        "alpha_dot": alpha_dot,
        "status": result.status,
        "message": result.message,
        "metrics": metrics,
        "theory": theory_summary(problem.graph, controller),
        "solver_stats": result.stats,
        "figures": [p.name for p in figures],
    }
    (out / "metrics.json").write_text(json.dumps(report, indent=2) + "\n")
    result.to_netcdf(out / "results.nc")
    (out / "summary.md").write_text(summary_markdown(report))
    return report


def run_comparison(
    case: str,
    schemes: tuple[str, ...],
    out: Path,
    *,
    t1: float = 30.0,
    solver: SolverOptions | None = None,
    formats: tuple[str, ...] = ("png",),
    progress: bool = True,
) -> dict:
    """Run every scheme on one case; write the comparison figures, comparison.json/.md, results."""
    problem = CASES[case]()
    results = {}
    for name in schemes:
        results[name] = simulate(problem, SCHEMES[name](), t1=t1, solver=solver, progress=progress)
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
            name: {"status": r.status, "message": r.message, "t_final": float(r.t[-1]), "stats": r.stats}
            for name, r in results.items()
        },
        "rows": rows,
        "note": note,
        "figures": [p.name for p in figures],
    }
    (out / "comparison.json").write_text(json.dumps(report, indent=2) + "\n")
    text = comparison_markdown(rows, title=f"Comparison on {LABELS.get(case, case)}")
    runs = "\n".join(f"- {SCHEME_LABELS.get(n, n)}: **{r.status}** ({r.message})" for n, r in results.items())
    text += "\n" + runs + "\n" + (f"\n{note}\n" if note else "")
    (out / "comparison.md").write_text(text)
    for name, result in results.items():
        result.to_netcdf(out / f"results_{name}.nc")
    return report


def summary_markdown(report: dict) -> str:
    """A markdown table of the per-agent metrics of one run."""
    m = report["metrics"]
    keys = list(m["overall"])
    lines = [
        f"# {LABELS.get(report['case'], report['case'])}, alpha-dot {report['alpha_dot']}",
        "",
        f"Status: **{report['status']}** ({report['message']}); "
        f"{report['solver_stats']['steps']} steps, solve {report['solver_stats']['solve_time_s']:.3f} s.",
        "",
        "| agent | " + " | ".join(keys) + " |",
        "|---" * (len(keys) + 1) + "|",
    ]
    for i, row in enumerate(m["agents"]):
        lines.append(f"| {i + 1} | " + " | ".join(f"{row[k]:.4g}" for k in keys) + " |")
    lines.append("| worst | " + " | ".join(f"{m['overall'][k]:.4g}" for k in keys) + " |")
    th = report["theory"]
    lines += [
        "",
        f"lambda_min(H) = {th['lambda_min_H']:.4g}, lambda_max(H^-1) = {th['lambda_max_H_inv']:.4g}, "
        f"sigma (eq. 48) = {th['sigma']:.4g}.",
        "",
    ]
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
        default="exact",
        help="how alpha' is obtained: exact total derivative (reproduces the paper) or a first-order filter",
    )
    common.add_argument("--formats", type=_formats, default=("png",), help="figure formats, e.g. png,pdf")
    common.add_argument("--method", choices=("RK45", "DOP853"), default="RK45", help="adaptive integrator")
    common.add_argument("--rtol", type=_positive_float, default=1e-6, help="relative tolerance (default 1e-6)")
    common.add_argument("--atol", type=_positive_float, default=1e-9, help="absolute tolerance (default 1e-9)")
    common.add_argument("--no-progress", action="store_true", help="hide the progress bar")

    rep = sub.add_parser(
        "reproduce",
        parents=[common],
        help="run both of the paper's cases and write figures and metrics",
        description="Run Case 1 and Case 2 over 30 s and write DIR/case1/ and DIR/case2/ with the paper's "
        "figures (3-9 and 10-16), metrics.json, results.nc and summary.md; DIR/comparison/ with the "
        "comparison of schemes on Case 2 (Figures 17-18, see `mascot compare`); and DIR/summary.md.",
    )
    rep.add_argument("--out", type=Path, required=True, help="output folder")

    run = sub.add_parser(
        "run",
        parents=[common],
        help="run one built-in case",
        description="Run one built-in case and write its figures, metrics.json, results.nc and summary.md.",
    )
    run.add_argument("case", choices=sorted(CASES), help="built-in case")
    run.add_argument("--t1", type=_positive_float, default=30.0, help="horizon in seconds (default 30)")
    run.add_argument("--out", type=Path, required=True, help="output folder")

    cmp_ = sub.add_parser(
        "compare",
        parents=[common],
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
        default=300_000,
        help="stop a run after this many steps (default 300000), so a stiff scheme ends with a status",
    )
    cmp_.add_argument("--out", type=Path, required=True, help="output folder")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    solver = SolverOptions(method=args.method, rtol=args.rtol, atol=args.atol)
    common = dict(alpha_dot=args.alpha_dot, solver=solver, formats=args.formats, progress=not args.no_progress)
    if args.command == "compare":
        if args.max_steps < 1:
            build_parser().error("--max-steps: expected a positive integer")
        capped = SolverOptions(method=args.method, rtol=args.rtol, atol=args.atol, max_steps=args.max_steps)
        report = run_comparison(
            args.case,
            args.schemes,
            args.out,
            t1=args.t1,
            solver=capped,
            formats=args.formats,
            progress=not args.no_progress,
        )
        print((args.out / "comparison.md").read_text())
        print(f"wrote {args.out}")
        return 0
    if args.command == "run":
        report = run_case(args.case, args.out, t1=args.t1, **common)
        print(summary_markdown(report))
        print(f"wrote {args.out}")
        return 0 if report["status"] == "success" else 2
    reports = [run_case(case, args.out / case, **common) for case in ("case1", "case2")]
    capped = SolverOptions(method=args.method, rtol=args.rtol, atol=args.atol, max_steps=300_000)
    run_comparison(
        "case2",
        DEFAULT_SCHEMES,
        args.out / "comparison",
        solver=capped,
        formats=args.formats,
        progress=not args.no_progress,
    )
    text = "\n".join(summary_markdown(r) for r in reports)
    text += "\n" + (args.out / "comparison" / "comparison.md").read_text()
    (args.out / "summary.md").write_text(text)
    print(text)
    print(f"wrote {args.out}")
    return 0 if all(r["status"] == "success" for r in reports) else 2


if __name__ == "__main__":
    sys.exit(main())
