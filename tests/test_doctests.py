"""The examples in the docstrings run and print what they claim."""

import doctest
import importlib

import pytest

MODULES = [
    "eadrc",
    "eadrc.design.plants",
    "eadrc.design.plants.chain",
    "eadrc.design.plants.ecp205a",
    "eadrc.design.plants.zpk",
    "eadrc.design.plants.ss",
    "eadrc.plants",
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
    "eadrc.design.units",
    "eadrc.paper",
    "eadrc.design._validate",
    "eadrc.analysis.frequency",
    "eadrc.analysis.time.references",
    "eadrc.errors",
    "eadrc.caching",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0

