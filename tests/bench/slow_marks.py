"""Compare the ``slow`` marks with measured test times (the JUnit report that ``make test`` writes).

``python tests/bench/slow_marks.py build/test-report.xml`` lists the tests that took longer than ``--slow`` seconds
without the ``slow`` mark and the marked ones that took less than ``--fast`` seconds; it exits with 1 when there
are any, so the marks can follow the times measured on a clean 2-core run. Timing is never asserted in a unit
test (shared machines are noisy); this is a maintenance tool, run on a report, not part of the suite.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import xml.etree.ElementTree as ET

import pytest


def slow_marked() -> set[str]:
    """Node ids (``tests/test_x.py::test_y[param]``) of the tests that carry the ``slow`` mark."""

    class Collect:
        ids: set[str] = set()

        def pytest_collection_modifyitems(self, items):
            self.ids = {i.nodeid for i in items if i.get_closest_marker("slow")}

    plugin = Collect()
    with contextlib.redirect_stdout(io.StringIO()):  # the collection's listing is not this tool's output
        pytest.main(["--collect-only", "-q", "-p", "no:cacheprovider", "tests"], plugins=[plugin])
    return plugin.ids


def times(report: str) -> dict[str, float]:
    """Node id → seconds, from a JUnit XML report."""
    out = {}
    for case in ET.parse(report).getroot().iter("testcase"):
        path = case.get("classname", "").replace(".", "/")
        module, _, cls = path.partition("/Test")
        nodeid = f"{module}.py::" + (f"Test{cls}::" if cls else "") + case.get("name", "")
        out[nodeid] = float(case.get("time", 0.0))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report", help="JUnit XML report of a full run (make test writes build/test-report.xml)")
    ap.add_argument("--slow", type=float, default=20.0, help="a test slower than this (s) should be marked slow")
    ap.add_argument("--fast", type=float, default=5.0, help="a marked test faster than this (s) need not be")
    a = ap.parse_args()
    t, marked = times(a.report), slow_marked()
    unmarked = sorted((s, n) for n, s in t.items() if s > a.slow and n not in marked)
    needless = sorted((s, n) for n, s in t.items() if s < a.fast and n in marked)
    for s, n in unmarked[::-1]:
        print(f"{s:8.1f} s  not marked slow  {n}")
    for s, n in needless:
        print(f"{s:8.1f} s  marked slow      {n}")
    total = sum(t.values())
    fast = sum(s for n, s in t.items() if n not in marked)
    print(f"{len(t)} tests, {total / 60:.1f} min in all, {fast / 60:.1f} min without the slow ones "
          f"({len(marked & set(t))} marked slow)")
    return 1 if unmarked or needless else 0


if __name__ == "__main__":
    sys.exit(main())
