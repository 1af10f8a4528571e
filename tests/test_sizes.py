"""Sizes the code keeps: library files ≤ 600 lines, functions ≤ 80, command modules ≤ 250; notebook prefixes unique.

The limits keep a file to one job and a function to one screen; a command only parses, calls the library and
formats. Lines are physical lines of the source (docstrings and comments count: they are read too).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from test_architecture import FILES

ROOT = Path(__file__).resolve().parents[1]
MAX_FILE_LINES = 600
MAX_FUNCTION_LINES = 80
MAX_COMMAND_LINES = 250


def _lines(path: Path) -> int:
    return len(path.read_text(encoding="utf-8").splitlines())


def long_functions(path: Path, limit: int = MAX_FUNCTION_LINES) -> list[tuple[str, int]]:
    """(name, lines) of each function or method in ``path`` longer than ``limit`` lines (decorators included)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
            if (n := node.end_lineno - first + 1) > limit:
                out.append((node.name, n))
    return out


@pytest.mark.parametrize("module", sorted(FILES))
def test_library_file_is_at_most_600_lines(module):
    assert (n := _lines(FILES[module])) <= MAX_FILE_LINES, f"{module}: {n} lines"


@pytest.mark.parametrize("module", sorted(FILES))
def test_no_function_over_80_lines(module):
    assert not long_functions(FILES[module]), f"{module}: {long_functions(FILES[module])}"


@pytest.mark.parametrize("module", sorted(m for m in FILES if m.startswith("eadrc.commands.")))
def test_command_module_is_at_most_250_lines(module):
    assert (n := _lines(FILES[module])) <= MAX_COMMAND_LINES, f"{module}: {n} lines"


def test_the_function_measure_counts_decorators_and_body(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("@dec\ndef f():\n" + "    x = 1\n" * 80 + "\n\ndef g():\n    pass\n")
    assert long_functions(f) == [("f", 82)] and long_functions(f, 82) == []


def test_notebook_prefixes_are_unique():
    prefixes = [p.name.split("_", 1)[0] for p in sorted((ROOT / "notebooks").glob("*.ipynb"))]
    assert len(prefixes) >= 9 and len(set(prefixes)) == len(prefixes), prefixes
