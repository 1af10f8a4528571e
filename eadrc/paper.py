"""The paper's specifics: what the reproduced article chose for the ECP 205a, kept out of the generic stages.

The design, analysis and codegen stages know no particular plant or article (``tests/test_architecture.py``
checks that none of them imports this module). What they need of the paper is data of the plant: the ECP 205a's
plant file names the start design of its ``[defaults]`` "hand tuning (paper)"
(:attr:`~eadrc.design.plants.PlantDefaults.design_label`), which the tuner's reports and figures print.
The Tables 1–2 grid of designs (:func:`paper_grid`) is here too.
"""

from __future__ import annotations

import math

from eadrc.design import PAPER_WR, Design, as_design

__all__ = ["PAPER_LABEL", "is_paper_hand_tuning", "paper_grid"]

PAPER_LABEL = "hand tuning (paper)"
"""The name of the paper's hand tuning in reports and figures (the ECP 205a's ``design_label``)."""


def is_paper_hand_tuning(design: Design) -> bool:
    """Whether ``design`` is the paper's hand tuning: the ECP 205a
    (:attr:`~eadrc.design.plants.PlantBase.builtin_name`), RESO, ωc = 8, ωo = 150, ωr = 2π·2.44 rad/s,
    b0 = 1/J1, all observer poles at −ωo.

    Examples
    --------
    >>> is_paper_hand_tuning(Design()), is_paper_hand_tuning(Design(wo=200.0))
    (True, False)
    """
    p = design.plant
    return (p.builtin_name == "ecp205a" and design.observer.name == "reso" and design.poles is None
            and math.isclose(design.wc, 8.0) and math.isclose(design.wo, 150.0) and len(design.wr) == 1
            and math.isclose(design.wr[0], PAPER_WR) and math.isclose(design.b0, p.b))


def paper_grid(wc: float) -> list[Design]:
    """The designs of the paper's Table 1 (wc = 10) or Table 2 (wc = 20): GPIO and RESO ωr ∈ {4, 16, 32}, ωo ∈
    {8, 16, 24}·ωc (12 designs), ordered by ωo, then GPIO before RESO, then ωr."""
    out = []
    for f in (8, 16, 24):
        out.append(as_design("gpio", wc=wc, wo=f * wc))
        for wr in (4.0, 16.0, 32.0):
            out.append(as_design("reso", wc=wc, wo=f * wc, wr=(wr,)))
    return out
