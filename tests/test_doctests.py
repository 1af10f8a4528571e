"""The examples in the docstrings run and print what they claim."""

import doctest
import importlib

import pytest

MODULES = [
    "eadrc",
    "eadrc.design.plant",
    "eadrc.design.observer",
    "eadrc.design.controller",
    "eadrc.design.numeric",
    "eadrc.design.discrete",
    "eadrc.design.program",
    "eadrc.design.limits",
    "eadrc.codegen.printer",
    "eadrc.codegen.source",
    "eadrc.cli",
    "eadrc.inputs",
    "eadrc.export",
    "eadrc.design._validate",
    "eadrc.analysis.frequency",
    "eadrc.analysis.references",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0


def test_readme_python_example_runs(capsys):
    import pathlib
    import re

    text = (pathlib.Path(__file__).resolve().parent.parent / "README.md").read_text()
    code = re.search(r"## Python example\n\n```python\n(.*?)```", text, re.S).group(1)
    exec(compile(code, "README.md", "exec"), {})
    assert float(capsys.readouterr().out) == pytest.approx(0.903067, rel=1e-5)
