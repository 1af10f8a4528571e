"""eadrc — error-based ADRC with a resonant extended state observer: design, analysis, C code.

The names below are re-exported from :mod:`eadrc.design`, loaded on first use: ``import eadrc`` (and the
command line's ``--help`` and ``--version``) imports nothing heavy.

>>> import eadrc
>>> d = eadrc.Design()
>>> d.observer.name, d.wc, d.wo
('reso', 8.0, 150.0)
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["InputError", "Plant", "ObserverStructure", "reso", "gpio", "Design", "as_design", "DiscreteDesign",
           "PAPER_WR"]


def __getattr__(name: str):
    if name in __all__:
        from . import design

        return getattr(design, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
