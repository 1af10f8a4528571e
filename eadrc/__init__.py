"""eadrc — error-based ADRC with a resonant extended state observer: design, analysis, C code.

>>> import eadrc
>>> d = eadrc.Design()
>>> d.observer.name, d.wc, d.wo
('reso', 8.0, 150.0)
"""

from eadrc.design import (
    PAPER_WR,
    Design,
    DiscreteDesign,
    InputError,
    ObserverStructure,
    Plant,
    as_design,
    gpio,
    reso,
)

__all__ = ["InputError", "Plant", "ObserverStructure", "reso", "gpio", "Design", "as_design", "DiscreteDesign",
           "PAPER_WR"]
__version__ = "0.1.0"
