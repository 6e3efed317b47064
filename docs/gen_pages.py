"""Pages computed when the docs build (run by mkdocs-gen-files): the API reference from the
docstrings, the scenario-file reference from the reader's metadata, and the examples, each run
as a script so that its output and figures are computed, never stored.

A failing example fails the build. The functions are importable without mkdocs (the tests check
that every public name is in the API reference).
"""

from __future__ import annotations

import ast
import importlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DOCS = Path(__file__).resolve().parent
EXAMPLES = DOCS / "examples"

# page -> (module, one line on what it holds). Every name in each module's __all__ gets an entry.
API_PAGES = {
    "problem": ("mascot.problem", "The plant: followers, graph, leader, actuator faults, and the problem they make."),
    "control": ("mascot.control", "Controllers, the fuzzy basis and the Nussbaum functions."),
    "pipeline": ("mascot.pipeline", "simulate(), simulate_batch(), simulate_by_follower(): the entry points."),
    "simulation": ("mascot.simulation", "The engine under them: solver options, implementations, results."),
    "analysis": ("mascot.analysis", "Metrics over every accepted step, comparison tables, the bound of eq. (53)."),
    "plotting": ("mascot.plotting", "The paper's figures and comparison figures, from results only."),
    "cases": ("mascot.cases", "The paper's Case 1 and Case 2, their mixed-direction variants, the compared schemes."),
    "studies": ("mascot.studies", "Sweep files and their execution: sign patterns, grids, random draws."),
    "tuning": ("mascot.tuning", "Tuning files and the Optuna search for gains that work."),
    "scenario": ("mascot.scenario", "Scenario files (TOML): reading, checking, writing back."),
    "app": ("mascot.app", "What the commands do, as Python functions."),
    "testing": ("mascot.testing", "An independent NumPy reference implementation of Scheme 1."),
    "extending": (
        ("mascot.interface", "mascot.registry", "mascot.params"),
        "What a new component uses: the compiled interface, the registries and the field metadata.",
    ),
}


def public_names(module: str) -> list[str]:
    """The names in ``module.__all__``."""
    return list(importlib.import_module(module).__all__)


def _documented_at() -> dict[int, str]:
    """{id(object): full path of the entry that documents it} over the subpackage pages."""
    where: dict[int, str] = {}
    for module, _ in API_PAGES.values():
        for mod in (module,) if isinstance(module, str) else module:
            m = importlib.import_module(mod)
            for name in m.__all__:
                where.setdefault(id(getattr(m, name)), f"{mod}.{name}")
    return where


def api_pages() -> dict[str, str]:
    """{path under docs/: Markdown} of the API reference."""
    import mascot

    pages = {}
    for page, (module, intro) in API_PAGES.items():
        modules = (module,) if isinstance(module, str) else module
        lines = [f"# {' · '.join(f'`{m}`' for m in modules)}", ""]
        if len(modules) > 1:
            lines += [intro, ""]  # a single module's page opens with the module's own docstring
        for mod in modules:
            if len(modules) > 1:
                lines += [f"## `{mod}`", ""]
            lines += [f"::: {mod}", "    options:", "      members: false", "      show_root_heading: false", ""]
            level = 3 if len(modules) > 1 else 2
            for name in public_names(mod):
                lines += [f"::: {mod}.{name}", "    options:", f"      heading_level: {level}", ""]
        pages[f"reference/{page}.md"] = "\n".join(lines)
    where = _documented_at()
    lines = [
        "# API reference",
        "",
        "`import mascot` gives the names below; each is documented in the subpackage it lives in. The pages on "
        "the left cover every subpackage's `__all__`.",
        "",
        "| `mascot.` | documented at |",
        "|---|---|",
    ]
    for name in mascot.__all__:
        target = where.get(id(getattr(mascot, name)))
        if target is None:
            raise RuntimeError(f"mascot.{name} is not in any documented module's __all__")
        lines.append(f"| `{name}` | [`{target}`][{target}] |")
    lines += ["", "Subpackages:", ""]
    for page, (module, intro) in API_PAGES.items():
        title = module if isinstance(module, str) else ", ".join(module)
        lines.append(f"- [`{title}`]({page}.md): {intro}")
    pages["reference/index.md"] = "\n".join(lines) + "\n"
    return pages


def example_scripts() -> list[Path]:
    return sorted(EXAMPLES.glob("*.py"))


def _split(script: Path) -> tuple[str, str, str]:
    """(title, description, code) of an example: its docstring's first line, the rest, the source after it."""
    text = script.read_text()
    tree = ast.parse(text)
    doc = ast.get_docstring(tree) or script.stem
    first = tree.body[0]
    code = text
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
        code = "\n".join(text.splitlines()[first.end_lineno :])
    title, _, rest = doc.partition("\n")
    return title.rstrip("."), rest.strip(), code.strip()


def _title(script: Path) -> str:
    return _split(script)[0]


def run_example(script: Path, workdir: Path) -> tuple[str, list[Path], float]:
    """Run ``script`` in ``workdir``: (its standard output, the PNG files it wrote, seconds)."""
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONHASHSEED": "0"}
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, str(script)], cwd=workdir, env=env, capture_output=True, text=True, timeout=600
    )
    if done.returncode != 0:
        raise RuntimeError(f"docs example {script.name} failed (exit {done.returncode}):\n{done.stderr[-4000:]}")
    return done.stdout, sorted(workdir.rglob("*.png")), time.perf_counter() - start


def example_page(script: Path, stdout: str, figures: list[str], seconds: float) -> str:
    title, description, code = _split(script)
    lines = [f"# {title}", "", description, ""]
    lines += [f"Source: `docs/examples/{script.name}`, run when these docs were built ({seconds:.0f} s).", ""]
    lines += ["```python", code, "```", ""]
    if stdout.strip():
        lines += ["Output:", "", "```text", stdout.rstrip(), "```", ""]
    for fig in figures:
        lines += [f"![{fig}]({script.stem}/{fig})", ""]
    return "\n".join(lines)


def main() -> None:
    import mkdocs_gen_files

    from mascot.keyref import scenario_reference

    for path, text in api_pages().items():
        with mkdocs_gen_files.open(path, "w") as fh:
            fh.write(text)
    with mkdocs_gen_files.open("reference/scenario-keys.md", "w") as fh:
        fh.write(scenario_reference())
    index = ["# Examples", "", "Each is a script under `docs/examples/`, run when these docs are built.", ""]
    for script in example_scripts():
        with tempfile.TemporaryDirectory(prefix=f"mascot-docs-{script.stem}-") as tmp:
            stdout, pngs, seconds = run_example(script, Path(tmp))
            names = []
            for png in pngs:
                name = png.relative_to(tmp).as_posix().replace("/", "-")
                names.append(name)
                with mkdocs_gen_files.open(f"examples/{script.stem}/{name}", "wb") as fh:
                    fh.write(png.read_bytes())
        print(f"docs example {script.name}: {seconds:.1f} s, {len(names)} figures", file=sys.stderr)
        with mkdocs_gen_files.open(f"examples/{script.stem}.md", "w") as fh:
            fh.write(example_page(script, stdout, names, seconds))
        index.append(f"- [{_title(script)}]({script.stem}.md)")
    with mkdocs_gen_files.open("examples/index.md", "w") as fh:
        fh.write("\n".join(index) + "\n")


if __name__ in ("__main__", "<run_path>"):
    main()
