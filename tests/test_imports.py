"""The package's import graph has no cycle (every import counted, those inside functions included)."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _type_checking_only(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST, package: str, modules: dict) -> set[str]:
    """The mascot modules imported anywhere in ``tree`` (a module of ``package``), bar TYPE_CHECKING ones."""
    found: set[str] = set()
    pending = [tree]
    while pending:
        for child in ast.iter_child_nodes(pending.pop()):
            if isinstance(child, ast.If) and _type_checking_only(child):
                pending.extend(child.orelse)
                continue
            if isinstance(child, ast.Import):
                found.update(alias.name for alias in child.names)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    parts = package.split(".")[: len(package.split(".")) - (child.level - 1)]
                    target = ".".join(parts + ([child.module] if child.module else []))
                else:
                    target = child.module or ""
                for alias in child.names:
                    sub = f"{target}.{alias.name}"
                    found.add(sub if sub in modules else target)
            pending.append(child)
    return {m for m in found if m in modules}


def import_graph() -> dict[str, set[str]]:
    """{module: the mascot modules it imports}, from each module's own import statements.

    Imports under ``if TYPE_CHECKING:`` are left out (they never run); every other one counts,
    at module level or inside a function. ``from package import name`` points at the submodule
    when ``name`` is one, else at the package.
    """
    modules = {_module_name(p): p for p in (SRC / "mascot").rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        tree = ast.parse(path.read_text(), filename=str(path))
        graph[name] = _imports(tree, package, modules) - {name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return found


def test_the_graph_builder_sees_lazy_imports_and_finds_a_cycle():
    graph = import_graph()
    assert "mascot.plotting.figures" in graph["mascot.simulation.result"]  # imported inside a method
    assert "mascot.simulation.result" not in graph["mascot.plotting.figures"]  # under TYPE_CHECKING only
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycle_in_the_package():
    found = cycles(import_graph())
    assert not found, "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


# The layers, lowest first: a module may import its own layer and those below, never one above.
# ``mascot.simulation.result`` reaching ``mascot.plotting.figures`` (``result.plot``, inside the
# method) is the one edge allowed upward: the figure reads the result it is handed, nothing else.
LAYERS = (
    ("mascot.simulation",),
    ("mascot.analysis", "mascot.plotting"),
    ("mascot.pipeline",),
    ("mascot.studies", "mascot.tuning"),
    ("mascot.app", "mascot.cli"),
)
ALLOWED_UP = {("mascot.simulation.result", "mascot.plotting.figures")}


def _layer(module: str) -> int | None:
    for k, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return k
    return None


def test_layers_point_one_way():
    graph = import_graph()
    upward = sorted(
        f"{a} -> {b}"
        for a, targets in graph.items()
        for b in targets
        if _layer(a) is not None and _layer(b) is not None and _layer(b) > _layer(a) and (a, b) not in ALLOWED_UP
    )
    assert not upward, "imports of a higher layer: " + "; ".join(upward)
    # The checker itself: the engine importing the metrics would be caught.
    assert _layer("mascot.analysis.metrics") > _layer("mascot.simulation.batch")
