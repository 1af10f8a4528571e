"""eadrc — error-based ADRC with a resonant extended state observer: design, analysis, C code.

The design names below are re-exported from :mod:`eadrc.design`, loaded on first use: ``import eadrc`` (and the
command line's ``--help`` and ``--version``) imports nothing heavy. The exceptions and the warning category
(:mod:`eadrc.errors`) and :func:`clear_caches` (:mod:`eadrc.caching`) are here directly.

>>> import eadrc
>>> d = eadrc.Design()
>>> d.observer.name, d.wc, d.wo
('reso', 8.0, 150.0)
"""

from __future__ import annotations

from .caching import clear_caches
from .errors import (
    CliError,
    EadrcError,
    EadrcWarning,
    FrequencyWarning,
    InfeasibleSpec,
    InputError,
    InternalError,
    SolverError,
    ToolFailed,
    ToolUnavailable,
    VerificationError,
)

__version__ = "0.1.0"

_DESIGN_NAMES = ("Plant", "ObserverStructure", "reso", "gpio", "Design", "as_design", "DiscreteDesign", "PAPER_WR")

__all__ = ["EadrcError", "InputError", "CliError", "InfeasibleSpec", "VerificationError", "ToolUnavailable",
           "ToolFailed", "SolverError", "InternalError", "EadrcWarning", "FrequencyWarning",
           "clear_caches", *_DESIGN_NAMES]


def __getattr__(name: str):
    if name in _DESIGN_NAMES:
        from . import design

        return getattr(design, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
