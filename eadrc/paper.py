"""The paper's specifics: what the reproduced article chose for the ECP 205a, kept out of the generic stages.

The design, analysis and codegen stages know no particular plant or article (``tests/test_architecture.py``
checks that none of them imports this module). What they need of the paper is data of the plant: the ECP 205a's
plant file names the start design of its ``[defaults]`` "hand tuning (paper)"
(:attr:`~eadrc.design.plant.PlantDefaults.design_label`), which the tuner's reports and figures print.
"""

from __future__ import annotations

import math

from eadrc.design import PAPER_WR, Design, Plant

__all__ = ["PAPER_LABEL", "is_paper_hand_tuning"]

PAPER_LABEL = "hand tuning (paper)"
"""The name of the paper's hand tuning in reports and figures (the ECP 205a's ``design_label``)."""


def is_paper_hand_tuning(design: Design) -> bool:
    """Whether ``design`` is the paper's hand tuning: the ECP 205a's linear model (physical effects aside), RESO,
    ωc = 8, ωo = 150, ωr = 2π·2.44 rad/s, b0 = 1/J1, all observer poles at −ωo.

    Examples
    --------
    >>> is_paper_hand_tuning(Design()), is_paper_hand_tuning(Design(wo=200.0))
    (True, False)
    """
    p = design.plant
    return (p.kind == "chain" and p.linear() == Plant().linear() and design.observer.name == "reso"
            and design.poles is None and math.isclose(design.wc, 8.0) and math.isclose(design.wo, 150.0)
            and len(design.wr) == 1 and math.isclose(design.wr[0], PAPER_WR) and math.isclose(design.b0, p.b))
