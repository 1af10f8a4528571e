"""The array operations that differ between the numpy and the CasADi evaluation of the tuner's formulas.

The loop quantities, the ray distances, the objective terms and the shifted Routh array are written once over
an :class:`ArrayOps` object (in the style of :class:`eadrc.design.program.StepOps`): :data:`NUMPY` evaluates
them on floats and arrays (the dense-grid evaluation and the tests), :data:`CASADI` builds the NLP's expressions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["ArrayOps", "NUMPY", "CASADI"]


@dataclass(frozen=True)
class ArrayOps:
    """Back-end operations of the tuner's formulas.

    Attributes
    ----------
    name : str
        ``"numpy"`` or ``"casadi"``.
    exp : callable
        ``exp`` of a scalar (a Python float for numpy).
    matvec : callable ``(M, coefficients) -> vector``
        A constant matrix (numpy) times a list of coefficients (numbers or expressions).
    const : callable ``(array) -> vector``
        A constant vector in the back end's type (to multiply expressions with).
    fmax, fabs : callable
        Element-wise maximum and absolute value.
    mean : callable
        Mean of a vector.
    scalar : callable
        Element ``0`` of a vector, as a float (numpy) or an expression (CasADi).
    diff : callable
        Differences of consecutive elements of a vector.
    pad : callable ``(v) -> (v0, v1)``
        ``v`` with a zero prepended and with a zero appended.
    zeros : callable ``(n) -> matrix``
        An ``n × n`` matrix of zeros whose entries may become expressions.
    """

    name: str
    exp: Callable[[Any], Any]
    matvec: Callable[[np.ndarray, Sequence], Any]
    const: Callable[[np.ndarray], Any]
    fmax: Callable[[Any, Any], Any]
    fabs: Callable[[Any], Any]
    mean: Callable[[Any], Any]
    scalar: Callable[[Any], Any]
    diff: Callable[[Any], Any]
    pad: Callable[[Any], tuple[Any, Any]]
    zeros: Callable[[int], Any]


def _ca_pad(v):
    z = ca.DM.zeros(1, 1)
    return ca.vertcat(z, v), ca.vertcat(v, z)


NUMPY = ArrayOps(
    name="numpy",
    exp=lambda a: math.exp(float(a)),
    matvec=lambda M, c: M @ np.array(c, float),
    const=lambda a: a,
    fmax=np.maximum,
    fabs=np.abs,
    mean=np.mean,
    scalar=lambda v: float(v[0]),
    diff=np.diff,
    pad=lambda v: (np.concatenate([[0.0], v]), np.concatenate([v, [0.0]])),
    zeros=lambda n: np.zeros((n, n)),
)
"""Floats and numpy arrays."""

CASADI = ArrayOps(
    name="casadi",
    exp=ca.exp,
    matvec=lambda M, c: ca.mtimes(ca.DM(M), ca.vertcat(*c)),
    const=ca.DM,
    fmax=ca.fmax,
    fabs=ca.fabs,
    mean=lambda v: ca.sum1(v) / v.shape[0],
    scalar=lambda v: v[0],
    diff=lambda v: v[1:] - v[: v.shape[0] - 1],
    pad=_ca_pad,
    zeros=lambda n: ca.SX.zeros(n, n),
)
"""CasADi SX expressions (the NLP)."""
