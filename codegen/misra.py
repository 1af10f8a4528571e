"""MISRA C:2012 status of the generated controller (``NAME.c``, ``NAME.h``), as cppcheck's MISRA addon sees it.

The check is ``cppcheck --addon=misra`` (:data:`CPPCHECK_ARGS`); the rule texts are not distributed with
cppcheck, so findings carry rule numbers only. :data:`DEVIATIONS` lists every rule the generated files deviate
from, with the reason, and :func:`header_lines` gives the comment lines the generated header prints. A test keeps
the list exact: cppcheck's findings on the generated files are a subset of it, and every listed deviation still
occurs. The harness of the processor-in-the-loop run (``codegen/pil/``) is test code and not part of the check.

Examples
--------
>>> header_lines()[0]
'MISRA C:2012 (checked with cppcheck --addon=misra): deviations, all from advisory rules:'
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["Deviation", "DEVIATIONS", "CPPCHECK_ARGS", "header_lines", "parse_findings"]

CPPCHECK_ARGS = ("--addon=misra", "--std=c99", "--enable=style", "-q")
"""cppcheck arguments of the check (then the files ``NAME.c NAME.h``); findings go to standard error."""


@dataclass(frozen=True)
class Deviation:
    """One MISRA C:2012 rule the generated code deviates from.

    Attributes
    ----------
    rule : str
        Rule number, e.g. ``"12.1"``.
    category : str
        ``"advisory"``, ``"required"`` or ``"mandatory"`` (MISRA C:2012 Appendix A).
    reason : str
        Why the generated code keeps the construct (one sentence).
    """

    rule: str
    category: str
    reason: str


DEVIATIONS: tuple[Deviation, ...] = (
    Deviation("2.5", "advisory",
              "the header defines NAME_TS, NAME_WC, NAME_WO, NAME_WRk and NAME_B0 (and other design macros) for "
              "the caller's use (scheduling, logging, checks); the controller source does not need them"),
)
"""The deviations of the generated ``NAME.c``/``NAME.h`` (every finding of :data:`CPPCHECK_ARGS`)."""

_FINDING = re.compile(r"\[misra-c2012-(\d+\.\d+)\]")


def parse_findings(text: str) -> set[str]:
    """Rule numbers (``"12.1"``) of the MISRA findings in cppcheck's output ``text``."""
    return set(_FINDING.findall(text))


def header_lines(deviations: tuple[Deviation, ...] = DEVIATIONS) -> list[str]:
    """Comment lines for the generated header: the checker and each deviation with its rule and reason.

    Lines are at most 106 characters (a ``" * "`` prefix keeps them within the generated files' width).
    """
    cats = sorted({d.category for d in deviations})
    head = "MISRA C:2012 (checked with cppcheck --addon=misra): "
    if not deviations:
        return [head + "no findings."]
    lines = [head + ("deviations, all from advisory rules:" if cats == ["advisory"] else "deviations:")]
    for d in deviations:
        words = f"Rule {d.rule} ({d.category}): {d.reason}.".split()
        cur = "  " + words[0]
        for w in words[1:]:
            if len(cur) + 1 + len(w) > 106:
                lines.append(cur)
                cur = "      " + w
            else:
                cur += " " + w
        lines.append(cur)
    return lines
