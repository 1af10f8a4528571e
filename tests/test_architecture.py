"""The package's import graph, read from the source (AST): acyclic, and the stages only import backwards.

Stages, in the order data flows: ``design`` (frozen Design → DiscreteDesign, the step program) → ``analysis``
(results about a design) → ``codegen`` (C text of the step) → ``cli`` (:mod:`eadrc.cli`, :mod:`eadrc.commands`).
Every import counts (module level and inside functions, relative and absolute) except those under
``if TYPE_CHECKING:``, which never run. A module's edge goes to the module it names (``from .x import y``: to
``x``, or to ``x.y`` when that is a module); the implicit import of parent packages is not an edge.

``python tests/test_architecture.py`` prints the stage-level graph.
"""

from __future__ import annotations

import ast
import importlib.util
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGES = ("eadrc", "eadrc.design", "eadrc.analysis", "eadrc.codegen")
"""The top packages (each in its own source directory, see pyproject.toml); subpackages are found below them."""

STAGES = ("design", "analysis", "codegen", "cli")
"""Stages in data-flow order: a stage may import only stages before it (and itself)."""


@dataclass(frozen=True)
class Import:
    """One import statement's target, as seen in the importing module."""

    target: str  # a module of the package, or an outside module (``numpy``, ``matplotlib.pyplot``)
    line: int


def _source_files() -> dict[str, Path]:
    """Every module of the package: dotted name → file (packages as ``__init__.py``)."""
    files: dict[str, Path] = {}
    for pkg in PACKAGES:
        (root,) = importlib.util.find_spec(pkg).submodule_search_locations

        def walk(d: Path, name: str) -> None:
            for f in sorted(d.iterdir()):
                if f.is_dir() and (f / "__init__.py").is_file():
                    walk(f, f"{name}.{f.name}")
                elif f.suffix == ".py":
                    files[name if f.stem == "__init__" else f"{name}.{f.stem}"] = f

        walk(Path(root), pkg)
    return files


FILES = _source_files()


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_nodes(tree: ast.AST) -> Iterator[ast.Import | ast.ImportFrom]:
    """Every import in ``tree``, at any depth, except the bodies of ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        children = list(ast.iter_child_nodes(node))
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            children = node.orelse
        stack.extend(children)


def imports_of(module: str) -> list[Import]:
    """The imports ``module`` runs, resolved to module names (own modules by their full dotted name)."""
    path = FILES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = []
    for node in _import_nodes(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out += [Import(alias.name, node.lineno) for alias in node.names]
            continue
        if node.module == "__future__":
            continue
        base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
        base = f"{base}.{node.module}" if node.level and node.module else (base if node.level else node.module)
        for alias in node.names:
            sub = f"{base}.{alias.name}"
            out.append(Import(sub if sub in FILES else base, node.lineno))
    return out


def own(target: str) -> str | None:
    """The package module ``target`` names (itself or its nearest enclosing module), None for outside modules."""
    while target:
        if target in FILES:
            return target
        target = target.rpartition(".")[0]
    return None


GRAPH = {m: sorted({t for i in imports_of(m) if (t := own(i.target)) and t != m}) for m in FILES}
"""Module-level graph: module → the package modules it imports."""


def stage(module: str) -> str:
    """``design``, ``analysis``, ``codegen``, ``cli`` (every other module under ``eadrc``: the command line and
    its presentation), or ``top`` for the ``eadrc`` namespace itself (a re-export of the design stage)."""
    for s in ("design", "analysis", "codegen"):
        if module == f"eadrc.{s}" or module.startswith(f"eadrc.{s}."):
            return s
    return "top" if module == "eadrc" else "cli"


def is_plot(module: str) -> bool:
    return module == "eadrc.analysis.plots" or module.startswith("eadrc.analysis.plots.")


def stage_graph() -> dict[str, set[str]]:
    """Stage → the other stages it imports."""
    out: dict[str, set[str]] = {}
    for m, targets in GRAPH.items():
        out.setdefault(stage(m), set()).update(stage(t) for t in targets if stage(t) != stage(m))
    return out


def find_cycle(graph: dict[str, list[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a list of nodes (first repeated at the end), None when it is acyclic."""
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    path: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        path.append(n)
        for t in graph.get(n, ()):
            if state.get(t) == 1:
                return path[path.index(t):] + [t]
            if t not in state and (c := visit(t)):
                return c
        state[n] = 2
        path.pop()
        return None

    for n in sorted(graph):
        if n not in state and (c := visit(n)):
            return c
    return None


# -- tests --------------------------------------------------------------------------------------------------------
def test_every_stage_and_its_modules_are_found():
    assert {stage(m) for m in FILES} == {"top", *STAGES}
    assert {"eadrc.design.numeric", "eadrc.analysis.identify.psd", "eadrc.codegen.source", "eadrc.cli",
            "eadrc.commands.codegen"} <= set(FILES)


def test_the_reader_sees_function_level_imports_and_skips_type_checking_ones():
    assert "eadrc.codegen" in GRAPH["eadrc.commands.codegen"]  # imported inside run()
    assert "eadrc.design.numeric" not in GRAPH["eadrc.design.discrete"]  # for the annotations only
    assert own("numpy.linalg") is None and own("eadrc.design.Design") == "eadrc.design"


def test_import_graph_is_acyclic():
    assert find_cycle(GRAPH) is None, " -> ".join(find_cycle(GRAPH))


def test_the_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": ["b"], "b": ["c"], "c": ["a"], "d": ["a"]}) == ["a", "b", "c", "a"]


@pytest.mark.parametrize("module", sorted(FILES))
def test_stages_only_import_backwards(module):
    """design imports no later stage; analysis no codegen or cli; codegen no cli; the top namespace no cli."""
    s = stage(module)
    allowed = set(STAGES[:STAGES.index(s) + 1]) if s in STAGES else {"design", "top"}
    bad = [t for t in GRAPH[module] if stage(t) not in allowed | {"top"} or (s != "cli" and stage(t) == "cli")]
    assert not bad, f"{module} ({s}) imports {bad}"


@pytest.mark.parametrize("module", sorted(m for m in FILES if stage(m) != "cli"))
def test_library_modules_import_no_command_line_and_no_plot_module(module):
    """The CLI is a layer over the library; figures are drawn only where asked (computation never plots)."""
    bad = [t for t in GRAPH[module] if stage(t) == "cli" or (is_plot(t) and not is_plot(module))]
    assert not bad, f"{module} imports {bad}"


GENERIC_STAGES = ("design", "analysis", "codegen")
"""The stages that know no particular plant or paper: the paper's specifics (its hand tuning, the Tables' grid,
labels, the word "paper" in reports) live in :mod:`eadrc.paper`, which only the edge (CLI, reports) imports."""


def _names_paper(target: str) -> bool:
    """Whether an import target is :mod:`eadrc.paper` or inside it (``from eadrc import paper`` resolves to
    ``eadrc.paper`` once the module exists, else to ``eadrc``: :func:`imports_of` keeps the alias name apart)."""
    return target == "eadrc.paper" or target.startswith("eadrc.paper.")


def _imports_paper(module: str) -> list[int]:
    """The lines where ``module`` imports :mod:`eadrc.paper` (by module or as a name of ``eadrc``)."""
    path = FILES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    lines = [i.line for i in imports_of(module) if _names_paper(i.target)]
    for node in _import_nodes(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module != "__future__":
            base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
            base = f"{base}.{node.module}" if node.level and node.module else (base if node.level else node.module)
            lines += [node.lineno for a in node.names if base == "eadrc" and a.name == "paper"]
    return sorted(set(lines))


@pytest.mark.parametrize("module", sorted(m for m in FILES if stage(m) in GENERIC_STAGES))
def test_generic_stages_never_import_the_paper_module(module):
    bad = _imports_paper(module)
    assert not bad, f"{module} imports eadrc.paper (lines {bad}): pass the paper's specifics in from the edge"


def test_the_paper_rule_sees_every_spelling(tmp_path, monkeypatch):
    spellings = ["from eadrc import paper", "from eadrc.paper import X", "import eadrc.paper",
                 "from ... import paper", "from ...paper import X"]
    for text in spellings:
        f = tmp_path / "m.py"
        f.write_text(f"def f():\n    {text}\n")
        monkeypatch.setitem(FILES, "eadrc.analysis.tuning.m", f)
        assert _imports_paper("eadrc.analysis.tuning.m") == [2], text


MATPLOTLIB_OUTSIDE_PLOT = {
    "eadrc.cli": "Outputs.file asks matplotlib.backend_bases which figure suffixes a --plot path may have (no "
                 "figure is drawn); to move behind a function of eadrc.analysis.plots",
}
"""The known exceptions to "matplotlib only in eadrc.analysis.plots", each with its reason."""


@pytest.mark.parametrize("module", sorted(FILES))
def test_matplotlib_only_in_plot_modules(module):
    if is_plot(module) or module in MATPLOTLIB_OUTSIDE_PLOT:
        return
    bad = [(i.target, i.line) for i in imports_of(module) if i.target.split(".")[0] == "matplotlib"]
    assert not bad, f"{module} imports matplotlib: {bad}"


def test_the_matplotlib_exceptions_still_import_it():
    """An exception that no longer imports matplotlib is removed from the list."""
    for module in MATPLOTLIB_OUTSIDE_PLOT:
        assert any(i.target.split(".")[0] == "matplotlib" for i in imports_of(module)), module


if __name__ == "__main__":
    for s, targets in sorted(stage_graph().items(), key=lambda kv: (STAGES + ("top",)).index(kv[0])):
        print(f"{s:9s} -> {', '.join(sorted(targets, key=(STAGES + ('top',)).index)) or '(nothing)'}")
