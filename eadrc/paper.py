"""The paper's specifics: what reproduces its tables and figures, kept out of the generic layers.

The design, analysis and codegen stages never import this module; the command line and the notebooks do.
"""

from __future__ import annotations

from eadrc.design import Design, as_design

__all__ = ["paper_grid"]


def paper_grid(wc: float) -> list[Design]:
    """The designs of the paper's Table 1 (wc = 10) or Table 2 (wc = 20): GPIO and RESO ωr ∈ {4, 16, 32}, ωo ∈
    {8, 16, 24}·ωc (12 designs), ordered by ωo, then GPIO before RESO, then ωr."""
    out = []
    for f in (8, 16, 24):
        out.append(as_design("gpio", wc=wc, wo=f * wc))
        for wr in (4.0, 16.0, 32.0):
            out.append(as_design("reso", wc=wc, wo=f * wc, wr=(wr,)))
    return out
