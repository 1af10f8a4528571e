"""Test-session hooks: the run ends with one line naming what was skipped and why.

A fresh machine without the Debian packages of the C checks (cppcheck, gcc-arm-none-eabi, qemu-system-arm, …)
skips those tests; pytest's own summary counts them, this line says which and how to get them (``make deps``).
"""

from __future__ import annotations

from collections import Counter

import pytest

DEPS_HINT = "`make deps` installs the Debian packages the C checks need"
"""The remedy the skip line names."""


def skip_line(reasons: Counter[str]) -> str | None:
    """One line for the skipped tests: how many, each distinct reason with its count, and the remedy; None when
    nothing was skipped."""
    n = sum(reasons.values())
    if not n:
        return None
    why = "; ".join(f"{reason} ({k})" for reason, k in reasons.most_common())
    return f"skipped {n} test{'s' if n > 1 else ''}: {why}. {DEPS_HINT}"


def _reason(report: pytest.TestReport) -> str:
    longrepr = report.longrepr
    text = longrepr[2] if isinstance(longrepr, tuple) and len(longrepr) == 3 else str(longrepr)
    return " ".join(str(text).removeprefix("Skipped: ").split())


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    reasons = Counter(_reason(r) for r in terminalreporter.stats.get("skipped", []))
    config.stash[_SKIPS] = skip_line(reasons)


def pytest_unconfigure(config) -> None:
    """After pytest's final counts: the skip line is the run's last line."""
    line = config.stash.get(_SKIPS, None)
    reporter = config.pluginmanager.get_plugin("terminalreporter")
    if line and reporter is not None:
        reporter.write_line(line, yellow=True)


_SKIPS = pytest.StashKey[str | None]()
