"""The application layer: what the command line does, as functions that return objects.

``run_scenario`` simulates a scenario and writes its figures and tables; ``compare`` runs several
schemes on one case; ``reproduce`` does the paper's whole job (both cases, the comparison, the
direction study); ``with_overrides`` changes settings through the scenario reader (so every
change is checked like a file). ``mascot.cli`` only parses arguments and prints.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from pathlib import Path

import tomli_w

from ._version import __version__
from .analysis import comparison_markdown, comparison_rows, describe_metric, theory_summary, tracking_metrics
from .cases import CASES, SCHEME_LABELS, SCHEMES
from .control.scheme1 import Scheme1
from .control.scheme2 import RECONSTRUCTION_NOTE
from .pipeline import simulate
from .plotting import comparison_figures, paper_figures
from .scenario import PAPER_CASES, Scenario, ScenarioError, builtin_scenario, loads_scenario
from .simulation import SolverOptions
from .studies.execute import SweepOutcome

__all__ = [
    "run_scenario",
    "compare",
    "reproduce",
    "Reproduction",
    "with_overrides",
    "scenario_from_result",
    "summary_markdown",
    "prepare_output",
    "run_direction_study",
]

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


def with_overrides(
    scenario: Scenario, changes: dict | None = None, *, allow_python: bool = False, **keywords
) -> Scenario:
    """The scenario with some settings replaced, checked by the scenario reader like a file.

    Parameters
    ----------
    scenario : Scenario
        The scenario to change.
    changes : dict, optional
        Nested (``{"controller": {"rho1": 40.0}}``) or dotted (``{"controller.rho1": 40.0,
        "solver.rtol": 1e-8}``); a value of None leaves the setting as it is.
    allow_python : bool
        Allow Python hooks in the scenario (as ``load_scenario``).
    **keywords
        ``section__key=value``, the same as a dotted key.

    Returns
    -------
    Scenario
        A new scenario; a bad value raises ``ScenarioError`` naming the key.
    """
    flat = {}
    for key, value in (changes or {}).items():
        if isinstance(value, dict):
            flat.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            flat[key] = value
    flat.update({key.replace("__", "."): value for key, value in keywords.items()})
    flat = {key: value for key, value in flat.items() if value is not None}
    if not flat:
        return scenario
    settings = copy.deepcopy(scenario.settings)
    for key, value in flat.items():
        section, _, name = key.partition(".")
        if section not in settings or not name or not isinstance(settings[section], dict):
            known = ", ".join(k for k, v in settings.items() if isinstance(v, dict))
            raise ScenarioError(f"{scenario.name}: {key}: expected <section>.<key> with a section of {known}")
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
    """Simulate a scenario and write figures, metrics.json, results.nc and summary.md into ``out``.

    The results record the resolved scenario (``scenario_toml``) and the mascot version, so
    ``mascot run --from-result out/results.nc`` repeats the run.

    Parameters
    ----------
    scenario : Scenario
        From ``load_scenario``, ``builtin_scenario`` or ``with_overrides``.
    out : Path
        Output folder (created).
    formats : tuple of str
        Figure formats, e.g. ("png", "pdf").
    progress : bool
        Show a progress bar.
    verify : bool
        Repeat the run at rtol and atol / 100; the tables show the digits that this confirms.

    Returns
    -------
    dict
        The report written to metrics.json (status, message, metrics, solver statistics).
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
        implementation=scenario.implementation,
    )
    out.mkdir(parents=True, exist_ok=True)
    name = scenario.name
    # The paper's figure numbers, titles and units only for the paper's own problem, not for
    # any scenario that happens to be called case1 or case2.
    paper = name if is_paper_problem(scenario) else ""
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
        "paper_case": bool(paper),
        "controller": controller.describe(),
        "alpha_dot": scenario.settings["controller"].get("alpha_dot"),
        "status": result.status,
        "message": result.message,
        "metrics": tracking_metrics(result),
        "theory": theory_summary(problem.graph, controller) if isinstance(controller, Scheme1) else None,
        "solver_stats": result.stats,
        "solver": {
            "method": scenario.solver.method,
            "step_control": scenario.solver.step_control,
            "multirate": scenario.solver.multirate,
            "rtol": scenario.solver.rtol,
            "atol": scenario.solver.atol,
        },
        "verification": None if result.verification is None else result.verification.to_dict(),
        "implementation": _implementation_report(scenario.implementation, result),
        "figures": [p.name for p in figures],
    }
    (out / "metrics.json").write_text(json.dumps(report, indent=2) + "\n")
    result.to_netcdf(out / "results.nc")
    (out / "summary.md").write_text(summary_markdown(report))
    return report


def _implementation_report(implementation, result) -> dict | None:
    """What a digital run did: its settings, samples and broadcasts per follower (None when continuous)."""
    if not implementation.sampled or result.sampled is None:
        return None
    samples = int(result.stats["samples"])
    return {
        "settings": implementation.describe(),
        "samples": samples,
        "transmissions": [int(k) for k in result.sampled.transmissions],
        "broadcast_fraction": float(result.sampled.transmissions.sum() / max(1, samples * result.n_agents)),
    }


def _sha256(text: str) -> str:
    import hashlib

    return hashlib.sha256(text.encode()).hexdigest()


def is_paper_problem(scenario: Scenario) -> bool:
    """The scenario's agents, graph, leader and fault are those of the shipped case of its name."""
    if scenario.name not in PAPER_CASES:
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
        import warnings

        written = attrs.get("mascot_version")
        warnings.warn(f"{path} was written by mascot {written}, this is {__version__}", stacklevel=2)
    return loads_scenario(text, source=f"{path} (recorded scenario)", allow_python=allow_python)


def compare(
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
    """Run every scheme on one case; write the comparison figures, comparison.json/.md and results.

    Parameters
    ----------
    case : str
        A built-in case: case1, case2, case1-mixed, case2-mixed.
    schemes : tuple of str
        Scheme names: the paper's variants (scheme1, scheme1-filtered, scheme2, fixed+, fixed-) or
        any registered scheme key (its default object).
    out : Path
        Output folder (created).
    t1 : float
        Horizon (s).
    solver : SolverOptions, optional
        Integrator settings of every run.
    formats : tuple of str
        Figure formats.
    progress : bool
        Show a progress bar.
    verify : bool
        Verify every run at tolerances / 100.

    Returns
    -------
    dict
        The report written to comparison.json.
    """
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
    from .htmlreport import write_index

    write_index(out, f"mascot compare: {LABELS.get(case, case)}", [(text, out)], {"schemes": ", ".join(schemes)})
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
    digital = report.get("implementation")
    if digital:
        settings = ", ".join(f"{k.removeprefix('implementation_')} {v}" for k, v in digital["settings"].items())
        lines += [
            f"Digital implementation ({settings}): {digital['samples']:,} samples; broadcasts per follower "
            f"{', '.join(f'{k:,}' for k in digital['transmissions'])} "
            f"({100 * digital['broadcast_fraction']:.1f} % of the samples).",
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


# What ``run``, ``compare`` and ``reproduce`` write into a folder: removed before a new run writes
# there, so that no figure of an earlier run is left beside the new ones.
OUTPUT_PATTERNS = ("fig*.png", "fig*.pdf", "fig*.svg", "comparison*.png", "comparison*.pdf", "comparison*.svg",
                   "metrics.json", "results*.nc", "summary.md", "comparison.json", "comparison.md",
                   "index.html")  # fmt: skip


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


@dataclass(frozen=True, eq=False)
class Reproduction:
    """What ``reproduce`` did: the two cases' reports, the comparison's, the direction study's outcome.

    Attributes
    ----------
    cases : dict of str to dict
        ``{"case1": report, "case2": report}`` as returned by ``run_scenario``.
    comparison : dict
        The report of ``compare`` on Case 2.
    directions : object or None
        The ``SweepOutcome`` of the direction study (None when skipped).
    summary : str
        Every table, as written to ``out/summary.md``.
    """

    cases: dict
    comparison: dict
    directions: SweepOutcome | None
    summary: str

    @property
    def success(self) -> bool:
        """Both cases reached the end of the horizon."""
        return all(r["status"] == "success" for r in self.cases.values())


def reproduce(
    out: str | Path,
    *,
    rtol: float | None = None,
    atol: float | None = None,
    method: str | None = None,
    alpha_dot: str | None = None,
    formats: tuple[str, ...] = ("png",),
    progress: bool = True,
    verify: bool = True,
    directions: bool = True,
) -> Reproduction:
    """The paper's results into ``out``: Case 1 and 2 (Figures 3-16), the comparison (17-18), the
    direction study, and ``out/summary.md`` with every table.

    Parameters
    ----------
    out : str or Path
        Output folder.
    rtol, atol : float, optional
        Tolerances of the two cases (default 1e-8 and 1e-11) and of the comparison (default
        SolverOptions').
    method : {"RK45", "DOP853"}, optional
        Integrator.
    alpha_dot : {"exact", "filtered"}, optional
        Scheme 1's alpha-dot in the two cases (default: the scenario's, exact).
    formats : tuple of str
        Figure formats.
    progress : bool
        Show progress bars.
    verify : bool
        Repeat each case at tolerances / 100 and print only confirmed digits.
    directions : bool
        Run the direction study (all 256 sign patterns of Case 1).

    Returns
    -------
    Reproduction
        The reports, and the summary text written to ``out/summary.md``.
    """
    out = Path(out)
    prepare_output(out, ("", "case1", "case2", "comparison"))
    changes: dict[str, object] = {"controller.alpha_dot": alpha_dot, "solver.method": method}
    changes.update({"solver.rtol": rtol or REPRODUCE_RTOL, "solver.atol": atol or REPRODUCE_ATOL})
    reports = {
        case: run_scenario(
            with_overrides(builtin_scenario(case), changes), out / case, formats=formats, progress=progress,
            verify=verify,
        )
        for case in ("case1", "case2")
    }  # fmt: skip
    defaults = SolverOptions()
    capped = SolverOptions(
        method=method or defaults.method, rtol=rtol or defaults.rtol, atol=atol or defaults.atol,
        max_steps=COMPARISON_MAX_STEPS,
    )  # fmt: skip
    comparison = compare(
        "case2", DEFAULT_SCHEMES, out / "comparison", solver=capped, formats=formats, progress=progress
    )
    # (markdown, folder of its figures): summary.md joins the markdown, index.html shows both.
    sections = [(summary_markdown(r), out / case) for case, r in reports.items()]
    sections.append(((out / "comparison" / "comparison.md").read_text(), out / "comparison"))
    outcome = None
    if directions:
        outcome = run_direction_study(out / "directions", formats=formats, progress=progress)
        if outcome.complete:
            report = out / "directions" / "report"
            sections.append(((report / "study.md").read_text(), report))
    text = "\n".join(markdown for markdown, _ in sections)
    if outcome is None or outcome.complete:
        (out / "summary.md").write_text(text)
        from .htmlreport import write_index

        settings = {"rtol": rtol or REPRODUCE_RTOL, "atol": atol or REPRODUCE_ATOL, "method": capped.method,
                    "alpha_dot": alpha_dot or "exact", "verify": verify}  # fmt: skip
        write_index(out, "mascot reproduce: Mathematics 2022, 10, 2655", sections, settings)
    return Reproduction(reports, comparison, outcome, text)
