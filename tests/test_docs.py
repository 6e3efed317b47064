"""The documentation site: every public name in the API reference, every scenario key in the key
reference, every example in the navigation, and the Python snippets of the pages run.

The site itself is built in strict mode by ``.ci/run`` (``mkdocs build --strict``), which runs the
examples and fails on a broken link or a missing reference; these tests need no mkdocs.
"""

import importlib
import importlib.util
import pkgutil
import re
import tomllib
from pathlib import Path

import pytest

import mascot
from mascot.keyref import scenario_reference

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _gen_pages():
    spec = importlib.util.spec_from_file_location("gen_pages", DOCS / "gen_pages.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GEN = _gen_pages()


def test_every_public_name_is_in_the_api_reference():
    pages = GEN.api_pages()
    text = "\n".join(pages.values())
    documented = set(re.findall(r"^::: (\S+)$", text, flags=re.M))
    for page, (module, _) in GEN.API_PAGES.items():
        for mod in (module,) if isinstance(module, str) else module:
            for name in importlib.import_module(mod).__all__:
                assert f"{mod}.{name}" in documented, f"{mod}.{name} is not on reference/{page}.md"
    index = pages["reference/index.md"]
    for name in mascot.__all__:
        assert re.search(rf"^\| `{re.escape(name)}` \| \[`mascot\.", index, flags=re.M), f"mascot.{name}"


def test_every_subpackage_with_public_names_has_a_reference_page():
    covered = {m for module, _ in GEN.API_PAGES.values() for m in ((module,) if isinstance(module, str) else module)}
    for info in pkgutil.iter_modules(mascot.__path__, "mascot."):
        if info.ispkg and hasattr(importlib.import_module(info.name), "__all__"):
            assert info.name in covered, f"{info.name} has an __all__ but no API reference page"


def _keys(table: dict, prefix: str = "") -> set[str]:
    """Flattened key paths of a TOML table (arrays of tables by their keys)."""
    out = set()
    for key, value in table.items():
        path = f"{prefix}{key}"
        out.add(path)
        if isinstance(value, dict):
            out |= _keys(value, f"{path}.")
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for item in value:
                out |= _keys(item, f"{path}.")
    return out


def test_every_scenario_key_is_in_the_scenario_reference():
    from mascot.params import params_of
    from mascot.reader import allowed_keys
    from mascot.registry import CONTROLLERS, FAULTS, GRAPH_BUILDERS, LEADERS
    from mascot.scenario import AGENT_KEYS, LINK_KEYS, SIMULATION_KEYS, TOP_KEYS, graph_keys, template_text
    from mascot.simulation import Implementation, SolverOptions

    reference = scenario_reference()
    keys = set(TOP_KEYS) | {f"agents.{k}" for k in AGENT_KEYS} | {f"graph.{k}" for k in graph_keys()}
    keys |= {f"leader.{name}" for _, spec in LEADERS.items() for name in spec.params} | {"leader.type"}
    keys |= {f"graph.{name}" for _, spec in GRAPH_BUILDERS.items() for name in spec.params}
    keys |= {f"fault.{name}" for _, cls in FAULTS.items() for name in cls.parameter_names()}
    keys |= {"fault.type", "fault.onset", "fault.agents", "controller.scheme", "controller.name"}
    keys |= {f"controller.{k}" for _, cls in CONTROLLERS.items() for k in allowed_keys(cls)}
    keys |= {f"solver.{f.name}" for f, _ in params_of(SolverOptions)}
    keys |= {f"implementation.{f.name}" for f, _ in params_of(Implementation)}
    keys |= {f"implementation.link.{k}" for k in LINK_KEYS} | {f"simulation.{k}" for k in SIMULATION_KEYS}
    # Independently of the reader's tables: every key the template and the shipped scenarios use.
    texts = [template_text()] + [
        p.read_text()
        for p in (ROOT / "src" / "mascot" / "scenarios").glob("*.toml")
        if "[agents]" in p.read_text() and p.stem != "template"  # the template has slots; template_text() fills them
    ]
    for text in texts:
        keys |= {k for k in _keys(tomllib.loads(text)) if not k.startswith("agents.parameters.")}
    missing = sorted(k for k in keys if f"`{k}`" not in reference and f"`{k} = " not in reference)
    assert not missing, f"not in the scenario reference: {missing}"
    assert len(keys) > 100


def test_an_unknown_key_is_refused_by_the_reader_the_reference_comes_from():
    from mascot.scenario import ScenarioError, loads_scenario

    text = (ROOT / "src" / "mascot" / "scenarios" / "case1.toml").read_text()
    text = text.replace("[simulation]", "[simulation]\nt2 = 3")
    with pytest.raises(ScenarioError, match="simulation.t2: unknown key"):
        loads_scenario(text, source="case1.toml")


def test_every_example_is_in_the_navigation_and_every_page_exists():
    config = (ROOT / "mkdocs.yml").read_text()
    nav = re.findall(r":\s*([\w/.-]+\.md)$|^\s*- ([\w/.-]+\.md)$", config, flags=re.M)
    pages = {a or b for a, b in nav}
    generated = {"reference/scenario-keys.md", "examples/index.md", *GEN.api_pages()}
    generated |= {f"examples/{p.stem}.md" for p in GEN.example_scripts()}
    for script in GEN.example_scripts():
        assert f"examples/{script.stem}.md" in pages, f"{script.name} is not in mkdocs.yml's nav"
    for page in pages:
        assert page in generated or (DOCS / page).is_file(), f"nav names {page}, which nothing writes"
    for md in DOCS.rglob("*.md"):
        assert md.relative_to(DOCS).as_posix() in pages, f"{md} is not in mkdocs.yml's nav"


def test_an_example_page_shows_the_code_after_the_docstring_and_its_output(tmp_path):
    script = GEN.EXAMPLES / "dead_zone.py"
    stdout, figures, seconds = GEN.run_example(script, tmp_path)
    assert "largest |phi| = 0.45" in stdout and [f.name for f in figures] == ["dead-zone.png"]
    page = GEN.example_page(script, stdout, ["dead-zone.png"], seconds)
    assert page.startswith("# The dead-zone and its decomposition\n")
    code = page.split("```python\n", 1)[1].split("```", 1)[0]
    assert code.startswith("import matplotlib") and '"""' not in code
    assert "![dead-zone.png](dead_zone/dead-zone.png)" in page


def test_a_failing_example_fails_the_build(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text('"""Broken."""\nraise SystemExit("no")\n')
    with pytest.raises(RuntimeError, match="docs example bad.py failed"):
        GEN.run_example(bad, tmp_path)


SNIPPET_PAGES = ["getting-started.md", "guide/problems.md", "guide/controllers.md", "guide/implementation.md"]


@pytest.mark.parametrize("page", SNIPPET_PAGES)
def test_python_snippets_of_the_pages_run(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    blocks = re.findall(r"```python\n(.*?)```", (DOCS / page).read_text(), flags=re.S)
    assert blocks
    for block in blocks:
        exec(compile(block, page, "exec"), {})


def test_every_page_with_python_snippets_is_checked():
    for md in DOCS.rglob("*.md"):
        rel = md.relative_to(DOCS).as_posix()
        assert "```python" not in md.read_text() or rel in SNIPPET_PAGES, f"{rel}: Python snippets no test runs"


def test_the_readme_states_the_docs_command_that_ci_runs():
    readme = (ROOT / "README.md").read_text()
    block = readme.split("## Documentation", 1)[1].split("```", 2)[1]
    assert 'pip install -e ".[docs]"' in block and "mkdocs build --strict" in block
    assert "mkdocs build --strict" in (ROOT / ".ci" / "run").read_text()
    assert (ROOT / "docs" / "assets" / "case1-errors.png").stat().st_size > 10_000  # the README's figure
