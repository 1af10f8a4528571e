"""Start-up of the command line: what each path imports (the import graph, read with ``python -X importtime``).

No timing here (that is ``tests/bench/bench_startup.py``): ``--help`` and ``--version`` import no numerical
library, and ``eadrc margins`` (continuous, the default design) neither SymPy nor python-control, which cost
seconds at start-up. Also: the ``--help`` texts show the defaults, ``--version`` prints the package version,
and the command table agrees with what each command module registers.
"""

from __future__ import annotations

import argparse
import math
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from eadrc.design import PAPER_WR, Design, Plant

import eadrc
from eadrc import cli

ROOT = Path(__file__).resolve().parents[1]


def imported_modules(argv: list[str]) -> tuple[set[str], str]:
    """Top-level package names imported by ``eadrc.cli.main(argv)`` in a fresh interpreter, and its stdout."""
    code = (f"import sys, eadrc.cli\ntry:\n    rc = eadrc.cli.main({argv!r})\n"
            "except SystemExit as e:\n    rc = e.code\nsys.exit(rc)")
    proc = subprocess.run([sys.executable, "-X", "importtime", "-c", code], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    names = set()
    for line in proc.stderr.splitlines():
        m = re.match(r"import time:\s+\d+\s+\|\s+\d+\s+\|\s*(\S+)", line)
        if m:
            names.add(m.group(1).split(".")[0])
    assert "eadrc" in names  # the importtime lines were read
    return names, proc.stdout


@pytest.mark.parametrize("argv", [["--help"], ["--version"], ["margins", "--help"]])
def test_help_and_version_import_no_numerical_library(argv):
    names, out = imported_modules(argv)
    assert not names & {"sympy", "control", "numpy", "scipy", "casadi", "matplotlib", "cvxpy"}, sorted(names)
    assert out.strip()


def test_margins_imports_neither_sympy_nor_control_and_prints_the_margins():
    names, out = imported_modules(["margins", "--json"])
    assert "sympy" not in names and "control" not in names
    assert "matplotlib" not in names and "casadi" not in names
    import json

    (row,) = json.loads(out)["rows"]
    assert row["stable"] is True
    assert row["pm_deg"] == pytest.approx(26.37, abs=0.01)
    assert row["gm_upper_db"] == pytest.approx(11.02, abs=0.01)


def test_the_tuner_spec_imports_no_heavy_library():
    """``TuneSpec`` (and its parts, keys and limits) is for writing a specification: no CasADi, SymPy,
    python-control or matplotlib until something is tuned."""
    code = ("import sys\nfrom eadrc.analysis.tuning import ConstraintBounds, TuneSpec\n"
            "from eadrc.analysis.tuning.spec import markdown_table\n"
            "TuneSpec(ts=1e-3, min_decay=0.5, free=['wo']), ConstraintBounds(), markdown_table()\n"
            "print(sorted(m for m in ('casadi', 'sympy', 'control', 'matplotlib') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[]"


def test_derive_is_the_command_that_imports_sympy():
    names, out = imported_modules(["derive", "--format", "json"])
    assert "sympy" in names
    assert '"observer": "reso"' in out


def test_version_is_the_package_version():
    proc = subprocess.run([sys.executable, "-m", "eadrc.cli", "--version"], capture_output=True, text=True,
                          cwd=ROOT, timeout=60)
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"eadrc {eadrc.__version__}" == "eadrc 0.1.0"
    assert tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"] == eadrc.__version__


def _subparsers(parser: argparse.ArgumentParser) -> argparse._SubParsersAction:
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return action


def test_command_table_matches_the_modules():
    """The help ``eadrc --help`` lists without importing a module equals the one the module registers."""
    full = _subparsers(cli.build_parser())
    lazy = _subparsers(cli.build_parser(()))
    helps = {a.dest: a.help for a in full._choices_actions}
    assert helps == {a.dest: a.help for a in lazy._choices_actions} == cli.COMMANDS
    assert list(full.choices) == list(cli.COMMANDS)


def test_every_option_help_names_its_default():
    """Every option with a value default shows it; options without one (None) say what happens instead."""
    full = _subparsers(cli.build_parser())
    for name, p in full.choices.items():
        text = p.format_help()
        for action in p._actions:
            if action.option_strings and action.default not in (None, False, argparse.SUPPRESS) \
                    and action.help is not argparse.SUPPRESS and not getattr(action, "required", False):
                h = p.formatter_class(prog="x")._get_help_string(action)
                assert "default" in h.lower(), (name, action.option_strings)
        assert "default" in text


def test_margins_help_shows_the_design_defaults():
    text = _subparsers(cli.build_parser(("margins",))).choices["margins"].format_help()
    flat = " ".join(text.split())
    for piece in ("8 for the ECP 205a", "150 for the ECP 205a", "2π·2.44 = 15.33 for the ECP 205a",
                  "1/J1 = 270.3 for the ECP 205a", "(default reso)", "(default ecp205a)", "two-mass"):
        assert piece in flat, piece
    sim = " ".join(_subparsers(cli.build_parser(("simulate",))).choices["simulate"].format_help().split())
    assert "(default 0.001)" in sim and "(default: zoh)" in sim


def test_the_defaults_epilog_states_the_design_defaults():
    d = Design()
    text = cli.DEFAULTS_EPILOG
    assert f"--wc {d.wc:g} rad/s" in text and f"--wo {d.wo:g} rad/s" in text
    assert f"{PAPER_WR:.2f} rad/s" in text and d.wr == (PAPER_WR,) and math.isclose(PAPER_WR, 2 * math.pi * 2.44)
    assert f"1/J1 = {1 / Plant().J1:.1f}" in text and d.b0 == 1 / Plant().J1
    assert f"--observer {d.observer.name}" in text
    from eadrc.plants import DEFAULT_PLANT, builtin_names, load_plant

    known = load_plant(DEFAULT_PLANT).defaults  # the CLI's default plant carries the same numbers
    assert (known.wc, known.wo, known.wr) == (d.wc, d.wo, d.wr) and f"{DEFAULT_PLANT}, the default" in text
    assert all(name in text for name in builtin_names())


def test_the_command_is_found_after_top_level_flags():
    assert cli._command_of(["margins", "--wc", "8"]) == "margins"
    assert cli._command_of(["--version"]) is None
    assert cli._command_of(["nope", "margins"]) is None  # not a command: argparse reports it
