"""The package's import graph, read from the source (AST): acyclic, and the stages only import backwards.

Stages, in the order data flows: ``base`` (:mod:`eadrc.errors`, :mod:`eadrc.caching`: used by every stage, importing
none) → ``design`` (frozen Design → DiscreteDesign, the step program) → ``analysis`` (results about a design) →
``codegen`` (C text of the step) → ``workflows`` (whole jobs returning a report, :mod:`eadrc.workflows`, and the
documents and files of a job, :mod:`eadrc.export`) → ``cli`` (:mod:`eadrc.cli`, :mod:`eadrc.commands`).
Every import counts (module level and inside functions, relative and absolute) except those under
``if TYPE_CHECKING:``, which never run. A module's edge goes to the module it names (``from .x import y``: to
``x``, or to ``x.y`` when that is a module); the implicit import of parent packages is not an edge.

``python tests/test_architecture.py`` prints the stage-level graph.
"""

from __future__ import annotations

import ast
import builtins
import importlib.util
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

import eadrc
from eadrc import errors

PACKAGES = ("eadrc", "eadrc.design", "eadrc.analysis", "eadrc.codegen")
"""The top packages (each in its own source directory, see pyproject.toml); subpackages are found below them."""

STAGES = ("base", "design", "analysis", "codegen", "workflows", "cli")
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


def _import_nodes(tree: ast.AST, type_checking: bool = False) -> Iterator[ast.Import | ast.ImportFrom]:
    """Every import in ``tree``, at any depth, except the bodies of ``if TYPE_CHECKING:`` (unless
    ``type_checking``)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        children = list(ast.iter_child_nodes(node))
        if isinstance(node, ast.If) and _is_type_checking(node.test) and not type_checking:
            children = node.orelse
        stack.extend(children)


def imports_of(module: str, type_checking: bool = False) -> list[Import]:
    """The imports ``module`` runs (``type_checking``: and those for the type checker only), resolved to module
    names (own modules by their full dotted name)."""
    path = FILES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = []
    for node in _import_nodes(ast.parse(path.read_text(encoding="utf-8"), str(path)), type_checking):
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


BASE = ("eadrc.errors", "eadrc.caching")
"""The ``base`` stage: the exceptions and the cache helper, below the design stage."""
WORKFLOW_MODULES = ("eadrc.workflows", "eadrc.export")
"""The workflows stage: the jobs and the documents (and ``.mat`` files) they return."""


def stage(module: str) -> str:
    """``base`` (:data:`BASE`), ``design``, ``analysis``, ``codegen``, ``workflows`` (:data:`WORKFLOW_MODULES`),
    ``cli`` (every other module under ``eadrc``: the command line and its presentation), or ``top`` for the
    ``eadrc`` namespace itself (a re-export of the design stage, the exceptions and :func:`eadrc.clear_caches`)."""
    if module in BASE:
        return "base"
    for s in ("design", "analysis", "codegen"):
        if module == f"eadrc.{s}" or module.startswith(f"eadrc.{s}."):
            return s
    if any(module == m or module.startswith(f"{m}.") for m in WORKFLOW_MODULES):
        return "workflows"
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
    assert {"eadrc.design.numeric", "eadrc.analysis.identify.psd", "eadrc.codegen.source", "eadrc.workflows.tune",
            "eadrc.cli", "eadrc.commands.codegen"} <= set(FILES)
    assert stage("eadrc.workflows.tune") == stage("eadrc.export") == "workflows" and stage("eadrc.reports") == "cli"


def test_the_reader_sees_function_level_imports_and_skips_type_checking_ones():
    assert "eadrc.codegen" in GRAPH["eadrc.commands.codegen"]  # imported inside run()
    assert "eadrc.design.numeric" not in GRAPH["eadrc.design.discrete"]  # for the annotations only
    assert own("numpy.linalg") is None and own("eadrc.design.Design") == "eadrc.design"


def test_import_graph_is_acyclic():
    assert find_cycle(GRAPH) is None, " -> ".join(find_cycle(GRAPH))


TUNING = "eadrc.analysis.tuning"


def test_the_tuning_package_has_no_cycle_even_with_type_checking_imports():
    """Inside the tuner every import counts, function-level and ``if TYPE_CHECKING:`` ones too: the spec at the
    bottom, the constraints above it, the verification and the solver on top (no module needs one above it)."""
    inside = [m for m in FILES if m.startswith(TUNING + ".")]
    graph = {m: sorted({t for i in imports_of(m, type_checking=True) if (t := own(i.target)) and t != m
                        and t.startswith(TUNING + ".")}) for m in inside}
    assert "eadrc.analysis.tuning.spec" in graph and not graph["eadrc.analysis.tuning.spec"]
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))


ANNOTATION_EDGES = {
    ("eadrc.design.discrete", "eadrc.design.numeric"): "DiscreteDesign.design is annotated with the numeric Design, "
                                                       "whose discretize() builds a DiscreteDesign",
    ("eadrc.design.plants._table", "eadrc.design.plants.base"): "the kind registry's results are annotated with "
                                                                "PlantBase, whose methods ask the registry",
    ("eadrc.design.plants._builtin", "eadrc.design.plants.base"): "builtin_name(plant) is annotated with PlantBase, "
                                                                  "whose builtin_name property calls it",
}
"""The ``if TYPE_CHECKING:`` imports (for annotations only, never run) that close a cycle, each with its reason."""


def test_no_cycle_even_with_type_checking_imports_but_the_listed_annotations():
    graph = {m: sorted({t for i in imports_of(m, type_checking=True) if (t := own(i.target)) and t != m
                        and (m, t) not in ANNOTATION_EDGES}) for m in FILES}
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))
    for (m, t), why in ANNOTATION_EDGES.items():  # each listed edge is still an annotation-only import
        assert t in {own(i.target) for i in imports_of(m, type_checking=True)} - set(GRAPH[m]), (m, t, why)


def _module_level(tree: ast.Module) -> Iterator[ast.stmt]:
    """The statements that run when the module is imported (not in functions; class bodies and the branches of
    module-level ``if``/``try``/``with`` included; ``if __name__ == "__main__":`` left out)."""
    stack: list[ast.stmt] = list(reversed(tree.body))
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        if isinstance(node, ast.If) and ast.unparse(node.test) in ("__name__ == '__main__'",):
            continue
        yield node
        inner = [s for name in ("body", "orelse", "finalbody") for s in getattr(node, name, None) or []]
        inner += [s for h in getattr(node, "handlers", None) or [] for s in h.body]
        stack.extend(reversed(inner))


def registrations(module: str) -> list[str]:
    """Module-level statements of ``module`` that act on something else at import: a bare call (its only purpose
    is a side effect, e.g. registering into another module) or an assignment into an imported name."""
    path = FILES[module]
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    imported = {(a.asname or a.name).split(".")[0] for n in _import_nodes(tree, True) for a in n.names}
    out = []
    for node in _module_level(tree):
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Call):
            out.append(f"{node.lineno}: {ast.unparse(node)}")
        targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(
            node, (ast.AugAssign, ast.AnnAssign)) else []
        for t in targets:
            base = t
            while isinstance(base, (ast.Attribute, ast.Subscript)):
                base = base.value
            if base is not t and isinstance(base, ast.Name) and base.id in imported:
                out.append(f"{node.lineno}: {ast.unparse(node)}")
    return out


@pytest.mark.parametrize("module", sorted(FILES))
def test_no_registration_at_import(module):
    """Importing a module changes nothing elsewhere: who needs a function imports it (no module fills another's
    table when it is imported)."""
    assert not registrations(module), f"{module}: {registrations(module)}"


def test_the_registration_finder_finds_one(tmp_path):
    src = "from .spec import register, TABLE\nregister(f)\nTABLE[:] = [f]\nif __name__ == '__main__':\n    main()\n"
    f = tmp_path / "m.py"
    f.write_text(src)
    FILES["tmp.m"] = f
    try:
        assert registrations("tmp.m") == ["2: register(f)", "3: TABLE[:] = [f]"]
    finally:
        del FILES["tmp.m"]


def test_the_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": ["b"], "b": ["c"], "c": ["a"], "d": ["a"]}) == ["a", "b", "c", "a"]


@pytest.mark.parametrize("module", sorted(FILES))
def test_stages_only_import_backwards(module):
    """base imports nothing but base; design no later stage; analysis no codegen, workflows or cli; codegen no
    workflows or cli; workflows no cli; the top namespace no cli."""
    s = stage(module)
    allowed = set(STAGES[:STAGES.index(s) + 1]) if s in STAGES else {"base", "design", "top"}
    if s != "base":
        allowed.add("top")
    bad = [t for t in GRAPH[module] if stage(t) not in allowed or (s != "cli" and stage(t) == "cli")]
    assert not bad, f"{module} ({s}) imports {bad}"


@pytest.mark.parametrize("module", sorted(m for m in FILES if stage(m) != "cli"))
def test_library_modules_import_no_command_line_and_no_plot_module(module):
    """The CLI is a layer over the library; figures are drawn only where asked (computation never plots)."""
    bad = [t for t in GRAPH[module] if stage(t) == "cli" or (is_plot(t) and not is_plot(module))]
    assert not bad, f"{module} imports {bad}"


def _calls(module: str) -> list[tuple[str, int]]:
    """The names ``module`` calls (``print(...)``: ``print``; ``sys.stderr.write(...)``: ``write``), with lines."""
    tree = ast.parse(FILES[module].read_text(encoding="utf-8"))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.id if isinstance(f, ast.Name) else (f.attr if isinstance(f, ast.Attribute) else "")
            out.append((name, node.lineno))
    return out


@pytest.mark.parametrize("module", sorted(m for m in FILES if stage(m) == "workflows"))
def test_workflows_parse_no_flags_print_nothing_and_touch_no_terminal(module):
    """A workflow runs a job and returns its report: no argparse, no sys (streams, exit), no print, no plot."""
    bad = [(i.target, i.line) for i in imports_of(module) if i.target.split(".")[0] in ("argparse", "sys")]
    bad += [(name, line) for name, line in _calls(module) if name in ("print", "exit", "input")]
    assert not bad, f"{module}: {bad}"


def test_the_workflow_rule_sees_a_print_and_every_workflow_is_found():
    assert "print" in {name for name, _ in _calls("eadrc.cli")}  # eadrc.cli.warn prints
    assert {"eadrc.workflows.tune", "eadrc.workflows.robust", "eadrc.workflows.simulate", "eadrc.export"} <= {
        m for m in FILES if stage(m) == "workflows"}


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
    "eadrc.outputs": "Outputs.file asks matplotlib.backend_bases which figure suffixes a --plot path may have (no "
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



# -- one error root -------------------------------------------------------------------------------------------
BUILTIN_EXCEPTIONS = frozenset(n for n, v in vars(builtins).items() if isinstance(v, type)
                               and issubclass(v, BaseException))
"""The builtin exception (and warning) class names."""
ERROR_NAMES = frozenset(n for n, v in vars(errors).items() if isinstance(v, type) and v.__module__ == errors.__name__)
"""The classes of :mod:`eadrc.errors`: every exception (and warning) class of the package derives from them."""


def _trees() -> Iterator[tuple[str, ast.Module]]:
    for module, path in sorted(FILES.items()):
        yield module, ast.parse(path.read_text(encoding="utf-8"), str(path))


def _name(node: ast.expr) -> str | None:
    """``X`` of ``X``, ``a.X``, ``X(...)``; None for anything else."""
    node = node.func if isinstance(node, ast.Call) else node
    return node.id if isinstance(node, ast.Name) else node.attr if isinstance(node, ast.Attribute) else None


def exception_classes_outside_the_root() -> list[str]:
    """Classes of the package that derive from an exception (or warning) class not of :mod:`eadrc.errors` (a builtin
    one, or any base named ``…Error``, ``…Exception``, ``…Warning``); in :mod:`eadrc.errors` itself only
    :class:`~eadrc.errors.EadrcError` and :class:`~eadrc.errors.EadrcWarning` derive from builtins alone."""
    bad = []
    for module, tree in _trees():
        for node in ast.walk(tree):
            if not isinstance(node, ast.ClassDef):
                continue
            bases = {b for b in map(_name, node.bases) if b}
            foreign = {b for b in bases - ERROR_NAMES
                       if b in BUILTIN_EXCEPTIONS or b.endswith(("Error", "Exception", "Warning"))}
            if module == errors.__name__:
                foreign = set() if bases & ERROR_NAMES or node.name in ("EadrcError", "EadrcWarning") else foreign
            if foreign:
                bad.append(f"{module}.{node.name}({', '.join(sorted(foreign))})")
    return bad


def builtin_raises() -> list[str]:
    """``raise`` of a builtin exception in the package, except ``NotImplementedError`` (an abstract method) and
    ``AttributeError`` in a ``__getattr__`` (the protocol of attribute lookup)."""
    bad = []
    for module, tree in _trees():
        stack: list[tuple[ast.AST, str]] = [(tree, "")]  # (node, the function it is in)
        while stack:
            node, func = stack.pop()
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                func = node.name
            if isinstance(node, ast.Raise) and node.exc is not None:
                name = _name(node.exc)
                allowed = name == "NotImplementedError" or (name == "AttributeError" and func == "__getattr__")
                if name in BUILTIN_EXCEPTIONS and not allowed:
                    bad.append(f"{module}:{node.lineno} raise {name}")
            stack.extend((child, func) for child in ast.iter_child_nodes(node))
    return bad


def test_every_exception_class_derives_from_the_one_root():
    """One root: ``except eadrc.EadrcError`` catches whatever the toolkit raises; warnings are EadrcWarnings."""
    assert not exception_classes_outside_the_root()
    for name in ERROR_NAMES:
        cls = getattr(errors, name)
        assert issubclass(cls, (errors.EadrcError, errors.EadrcWarning)), name
        assert getattr(eadrc, name) is cls, f"eadrc.{name} is not exported"


def test_no_builtin_exception_is_raised():
    assert not builtin_raises()


def test_the_error_rules_see_a_violation():
    code = ("class Bad(ValueError): ...\nclass Fine(InputError): ...\ndef f():\n    raise RuntimeError('x')\n"
            "def __getattr__(name):\n    raise AttributeError(name)\n")
    tree = ast.parse(code)
    classes = [n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)]
    assert [c.name for c in classes if {_name(b) for b in c.bases} & BUILTIN_EXCEPTIONS] == ["Bad"]
    raises = [_name(n.exc) for n in ast.walk(tree) if isinstance(n, ast.Raise)]
    assert raises == ["RuntimeError", "AttributeError"]


def test_the_documented_old_names_are_the_same_classes():
    from eadrc import analysis, cli, design

    assert design.InputError is cli.InputError is eadrc.InputError and cli.CliError is eadrc.CliError
    assert analysis.InfeasibleSpec is eadrc.InfeasibleSpec and analysis.VerificationError is eadrc.VerificationError
    assert not issubclass(eadrc.InfeasibleSpec, eadrc.InputError) and issubclass(eadrc.InfeasibleSpec, ValueError)


# -- bounded caches -------------------------------------------------------------------------------------------
PER_OBJECT_MEMOS = {
    "eadrc.design.program": "_PLANS: a WeakKeyDictionary, one plan per live DiscreteDesign, dropped with it (like "
                            "cached_property: per object, not global)",
}
"""Module-level stores allowed outside :mod:`eadrc.caching`, each with its reason."""


def unbounded_caches() -> list[str]:
    """Caches outside :mod:`eadrc.caching`: ``functools.cache``, ``functools.lru_cache`` (bounded or not: every cache
    is :func:`eadrc.caching.cached`, so that :func:`eadrc.clear_caches` reaches it) and module-level dicts named
    like a cache (``_CACHE``, ``_FUNCS``, … assigned ``{}``, ``dict()``, ``OrderedDict()`` or a weak dictionary).

    ``functools.cached_property`` is allowed: on a frozen object it is per object and goes with it."""
    bad = []
    for module, tree in _trees():
        if module == "eadrc.caching":
            continue
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = {a.name for a in node.names}
                if (isinstance(node, ast.ImportFrom) and node.module == "functools"
                        and names & {"cache", "lru_cache"}):
                    bad.append(f"{module}:{node.lineno} from functools import {', '.join(sorted(names))}")
            elif isinstance(node, ast.Attribute) and node.attr in ("cache", "lru_cache") and (
                    isinstance(node.value, ast.Name) and node.value.id == "functools"):
                bad.append(f"{module}:{node.lineno} functools.{node.attr}")
        for node in tree.body:
            target = node.target if isinstance(node, ast.AnnAssign) else (
                node.targets[0] if isinstance(node, ast.Assign) and len(node.targets) == 1 else None)
            value = getattr(node, "value", None)
            if not isinstance(target, ast.Name) or value is None or module in PER_OBJECT_MEMOS:
                continue
            empty_map = isinstance(value, ast.Dict) and not value.keys or (
                isinstance(value, ast.Call) and not value.args and _name(value) in (
                    "dict", "OrderedDict", "WeakKeyDictionary", "WeakValueDictionary"))
            if empty_map and target.id.startswith("_"):
                bad.append(f"{module}:{node.lineno} {target.id} = a module-level dict")
    return bad


def test_no_cache_outside_the_helper():
    assert not unbounded_caches()


def test_the_per_object_memos_still_exist():
    """An entry of :data:`PER_OBJECT_MEMOS` that no longer keeps its store is removed from it."""
    for module in PER_OBJECT_MEMOS:
        assert "WeakKeyDictionary()" in FILES[module].read_text(encoding="utf-8"), module

# -- plant kinds: one class each, in eadrc.design.plants -----------------------------------------------------------
PLANT_KIND_CLASSES = ("Chain", "TfPlant", "FrdPlant", "ZpkPlant", "SsPlant", "LinearPlant")
"""The concrete kinds (and the model base): an ``isinstance`` of one outside the plants package is a dispatch."""

KIND_DISPATCH_ELSEWHERE: dict[str, str] = {}
"""Modules that still test a plant's kind, each with its reason; the test below fails when one no longer does."""


def _kind_dispatch(module: str) -> list[tuple[int, str]]:
    """Lines of ``module`` that compare a ``kind`` with a plant kind's string or ``isinstance`` a concrete kind."""
    from eadrc.design.plants import kinds

    names = set(kinds())
    out = []
    tree = ast.parse(FILES[module].read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            strings = {c.value for side in sides for c in ast.walk(side) if isinstance(c, ast.Constant)
                       and isinstance(c.value, str)}
            kindish = any((isinstance(n, ast.Attribute) and n.attr == "kind") or (isinstance(n, ast.Name)
                          and n.id == "kind") for side in sides for n in ast.walk(side))
            if kindish and strings & names:
                out.append((node.lineno, f"kind compared with {sorted(strings & names)}"))
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "isinstance" \
                and len(node.args) == 2:
            hit = {n.id if isinstance(n, ast.Name) else n.attr for n in ast.walk(node.args[1])
                   if isinstance(n, (ast.Name, ast.Attribute))} & set(PLANT_KIND_CLASSES)
            if hit:
                out.append((node.lineno, f"isinstance of {sorted(hit)}"))
    return out


@pytest.mark.parametrize("module", sorted(m for m in FILES if not m.startswith("eadrc.design.plants")))
def test_plant_kinds_are_tested_only_inside_the_plants_package(module):
    """A plant kind's behaviour is a method of its class (eadrc.design.plants): no ``kind == "chain"`` and no
    ``isinstance(plant, Chain)`` elsewhere, except the listed modules (:data:`KIND_DISPATCH_ELSEWHERE`)."""
    if module in KIND_DISPATCH_ELSEWHERE:
        return
    bad = _kind_dispatch(module)
    assert not bad, f"{module} tests a plant's kind: {bad}"


def test_the_kind_dispatch_exceptions_still_dispatch():
    """An exception that no longer tests a kind is removed from the list."""
    for module in KIND_DISPATCH_ELSEWHERE:
        assert _kind_dispatch(module), module


if __name__ == "__main__":
    for s, targets in sorted(stage_graph().items(), key=lambda kv: (STAGES + ("top",)).index(kv[0])):
        print(f"{s:9s} -> {', '.join(sorted(targets, key=(STAGES + ('top',)).index)) or '(nothing)'}")
