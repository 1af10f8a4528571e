"""The table of limits, the README's copy of it, and one meaning per public name."""

import importlib
import pathlib
import pkgutil
import re

import pytest
from eadrc.design.limits import LIMITS, check, markdown_table

from eadrc import InputError

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_readme_prints_the_enforced_table():
    text = (ROOT / "README.md").read_text()
    block = re.search(r"<!-- limits table:.*?-->\n(.*?)\n<!-- end of limits table -->", text, re.S).group(1)
    assert block == markdown_table()


@pytest.mark.parametrize("key", sorted(LIMITS))
def test_each_limit_accepts_its_bounds_and_refuses_beyond(key):
    lim = LIMITS[key]
    step = 1 if lim.integer else abs(lim.hi) * 1e-9 + 1e-12
    cast = int if lim.integer else float
    if lim.open_hi:
        with pytest.raises(InputError, match=rf"^{key} must be .*\)"):
            check(key, cast(lim.hi))
        assert check(key, cast(lim.hi - step)) == lim.hi - step
    else:
        assert check(key, cast(lim.hi)) == lim.hi
    with pytest.raises(InputError, match=rf"^{key} must be .*got"):
        check(key, cast(lim.hi + step))
    if lim.open_lo:
        with pytest.raises(InputError, match=key):
            check(key, cast(lim.lo))
    else:
        assert check(key, cast(lim.lo)) == lim.lo
        with pytest.raises(InputError, match=key):
            check(key, cast(lim.lo - step))


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), 1e308, True, "3", None])
def test_non_numbers_and_huge_values_are_named(value):
    with pytest.raises(InputError, match=r"^--wo must be .*\(0, 1e\+06\] rad/s"):
        check("frequency", value, "--wo")


def _public_packages():
    import eadrc

    out = [eadrc]
    for info in pkgutil.walk_packages(eadrc.__path__, "eadrc."):
        if info.ispkg:
            out.append(importlib.import_module(info.name))
    return out


def test_no_package_attribute_is_both_a_module_and_a_function():
    # every exported name read before and after all submodules are imported: the same object
    pkgs = _public_packages()
    before = {(p.__name__, n): getattr(p, n) for p in pkgs for n in getattr(p, "__all__", ())}
    for p in pkgs:
        for info in pkgutil.iter_modules(p.__path__, p.__name__ + "."):
            importlib.import_module(info.name)
    for (pkg, name), obj in before.items():
        after = getattr(importlib.import_module(pkg), name)
        assert after is obj, f"{pkg}.{name} changed from {type(obj).__name__} to {type(after).__name__}"
    for p in pkgs:
        for info in pkgutil.iter_modules(p.__path__):
            assert info.name not in getattr(p, "__all__", ()), f"{p.__name__}.{info.name} is a module and an export"


@pytest.mark.parametrize("kw, word", [
    (dict(wo=1e308), "wo"), (dict(wc=2e6), "wc"), (dict(wr=(1e308,)), r"wr\[0\]"), (dict(b0=1e308), "b0"),
    (dict(wo=float("nan")), "wo"), (dict(wc=-1.0), "wc"),
])
def test_design_refuses_values_beyond_the_limits(kw, word):
    from eadrc.design import Design

    with pytest.raises(InputError, match=rf"^{word} must be"):
        Design(**kw)


def test_default_wr_follows_the_observer():
    from eadrc.design import PAPER_WR, Design, as_design, gpio

    assert Design().wr == (PAPER_WR,) and Design(observer=gpio()).wr == ()
    with pytest.raises(InputError, match="observer must be reso, gpio or an ObserverStructure"):
        as_design(5)
