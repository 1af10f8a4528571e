"""The tuner's keys are declared once (the fields of :class:`TuneSpec` and their :class:`Key`): the command line's
flags, the TOML keys, the limits, the plant files' ``[defaults.tune]`` keys and the README's table agree with them.

No tuning runs here: every check reads tables, builds a parser or constructs a spec.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import math
import re
from pathlib import Path

import pytest
from eadrc.analysis.tuning import spec as S
from eadrc.design.limits import LIMITS

from eadrc.commands import tune as tune_command
from eadrc.commands import tunekeys as cmd

ROOT = Path(__file__).resolve().parents[1]


def _tune_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser()
    tune_command.register(p.add_subparsers())
    return p._subparsers._group_actions[0].choices["tune"]


def test_the_parts_are_the_spec():
    fields = [f.name for f in dataclasses.fields(S.TuneSpec)]
    parts = [n for part in S.PARTS for n in S.keys(part)]
    assert sorted(fields) == sorted(parts) and len(parts) == len(set(parts))
    assert S.CONSTRAINT_FIELDS == tuple(S.keys(S.ConstraintBounds))
    assert {"ipopt_max_iter", "ipopt_tol", "ipopt_acceptable_tol"} <= set(S.SOLVER_FIELDS)
    assert S.TuneSpec().ipopt_options() == {"ipopt.max_iter": 300, "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-6}


def test_toml_keys_are_the_fields_with_a_section():
    spec_keys = {name: k.section for name, k in S.keys().items() if k.section is not None}
    assert cmd.SECTIONS["constraints"] == S.CONSTRAINT_FIELDS  # every constraint field is a TOML key
    assert set(cmd.SECTIONS["tune"]) == {n for n, s in spec_keys.items() if s == "tune"} | set(cmd.JOB_KEYS)
    library_only = {n for n, k in S.keys().items() if k.section is None}
    assert library_only == {"ipopt_max_iter", "ipopt_tol", "ipopt_acceptable_tol"}


def test_flags_are_the_keys_flags():
    p = _tune_parser()
    by_dest = {a.dest: a.option_strings for a in p._actions if a.option_strings}
    for name, key in (*S.keys().items(), *cmd.JOB_KEYS.items()):
        if key.flag is None:
            continue
        dest = "starts" if name == "n_starts" else name
        assert by_dest[dest] == [key.flag], name
        assert cmd.FLAG_KEYS[name] == key.flag
    assert set(cmd.FLAG_KEYS) == {n for n, k in (*S.keys().items(), *cmd.JOB_KEYS.items()) if k.flag}


@pytest.mark.parametrize("name", [n for n, k in S.keys().items() if k.limit is not None])
def test_each_spec_limit_is_enforced_and_named(name):
    """A field with a limit refuses a value beyond it, naming the field and the range of :data:`LIMITS`."""
    lim = LIMITS[S.keys()[name].limit]
    beyond = lim.hi + 1 if lim.integer else lim.hi + abs(lim.hi) + 1.0
    with pytest.raises(S.InputError, match=rf"^{name} must be .*{re.escape(f'{lim.hi:g}')}"):
        S.TuneSpec(**{name: beyond})
    inside = lim.hi if not lim.open_hi else (lim.lo + lim.hi) / 2
    assert getattr(S.TuneSpec(**{name: inside}), name) == inside


@pytest.mark.parametrize("name", [n for n, k in (*S.keys().items(), *cmd.JOB_KEYS.items())
                                  if k.section == "tune" and k.limit is not None])
def test_each_tune_table_limit_is_enforced_and_named(name):
    key = S.keys().get(name) or cmd.JOB_KEYS[name]
    lim = LIMITS[key.limit]
    beyond = int(lim.hi) + 1 if lim.integer else math.inf
    with pytest.raises(ValueError, match=rf"^tune\.{name} must be"):
        cmd._tune_value(name, beyond, f"tune.{name}")


def test_plant_defaults_take_the_fields_that_follow_the_plant():
    try:  # the plant kinds' package, else the one plant module
        plants = importlib.import_module("eadrc.design.plants")
        keys = plants.TUNE_DEFAULT_KEYS
    except (ImportError, AttributeError):
        keys = importlib.import_module("eadrc.design.plants").TUNE_DEFAULT_KEYS
    assert tuple(keys) == S.PLANT_FIELDS
    assert all(S.keys()[k].follows_plant for k in keys)
    assert all(getattr(S.TuneSpec(), k) is S.FROM_PLANT for k in keys)
    from eadrc.analysis.tuning.resolve import RULES

    assert set(RULES) == set(S.PLANT_FIELDS)


def test_readme_prints_the_key_table():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- tuner keys:.*?-->\n(.*?)\n<!-- end of tuner keys -->", text, re.S).group(1)
    assert block == cmd.markdown_table()
    for name in (*S.CONSTRAINT_FIELDS, *cmd.SECTIONS["tune"]):
        assert f"`{'constraints' if name in S.CONSTRAINT_FIELDS else 'tune'}.{name}`" in block, name
