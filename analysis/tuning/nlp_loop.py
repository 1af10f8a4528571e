"""The loop's CasADi expressions in the NLP's log-variables (:class:`NlpLoop`), which the constraints' NLP rows
are written over (:meth:`~.base.Constraint.nlp`)."""

from __future__ import annotations

from functools import cached_property

import casadi as ca
import numpy as np

from .loop import (
    LoopQuantities,
    Problem,
    char_poly,
    margin_grid,
    noise_weights,
    quantities,
    routh_first_column,
    routh_scale,
    shift_scale_matrix,
    z_plane,
)
from .ops import CASADI

__all__ = ["NlpLoop"]


class NlpLoop:
    """The loop's CasADi expressions in the log-variables ``x``, built when a constraint asks for them.

    Attributes
    ----------
    prob : Problem
    w : ndarray
        The frequency grid.
    x : casadi.SX
        The log-variables; ``v`` the parameter values.
    kappa : float
        The ray constraints' grid-spacing factor (:data:`~.rays.RAY_KAPPA`).
    x : casadi.SX, optional
        Log-variables to build on (the scenarios of one NLP share them); new symbols when omitted.
    """

    def __init__(self, prob: Problem, w: np.ndarray, kappa: float, x=None):
        self.prob, self.w, self.kappa = prob, w, kappa
        self.x = ca.SX.sym("x", len(prob.free)) if x is None else x
        self.v = prob.values(self.x, CASADI)

    @cached_property
    def q(self) -> LoopQuantities:
        """The squared magnitudes on the grid."""
        return quantities(self.prob, self.v, self.w, CASADI)

    @cached_property
    def z(self) -> tuple:
        """Re, Im of ``Z = S − T`` on the margin grid (:func:`~.loop.margin_grid`)."""
        return z_plane(self.prob, self.v, margin_grid(self.prob.spec, self.prob.base.plant), CASADI)

    @cached_property
    def noise_weights(self) -> np.ndarray:
        """The noise-RMS trapezoid weights on the grid."""
        return noise_weights(self.prob.spec, self.w)

    @cached_property
    def _char_poly(self) -> list:
        return char_poly(self.prob, self.v)

    def routh(self, sigma):
        """The Routh array's first column (after the first entry) of the characteristic polynomial shifted by
        ``σ`` (a float or a CasADi symbol) and frequency-scaled by :func:`~.loop.routh_scale` (50 rad/s for the ECP
        205a's hand design): all > 0 ⇔ every pole left of −σ."""
        cp = self._char_poly
        deg = len(cp) - 1
        q = ca.mtimes(shift_scale_matrix(deg, sigma, routh_scale(self.prob.base), CASADI), ca.vertcat(*cp))
        q = q / q[0]
        return ca.vertcat(*routh_first_column([q[i] for i in range(deg + 1)])[1:])
