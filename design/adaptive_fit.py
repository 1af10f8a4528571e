"""The rescheduling fit of the frequency-adaptive RESO: each ω_r-dependent coefficient of the discrete step as a
polynomial in ``t = α·ω̂² + β`` over ``[ω_min, ω_max]`` (:func:`_fit`, evaluated by :func:`_horner`); see the
module docstring of :mod:`eadrc.design.adaptive`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._validate import InputError
from .numeric import Design

__all__ = ["FIT_TOLERANCE"]

FIT_TOLERANCE = 1e-10
"""Largest error of a coefficient's polynomial, relative to the coefficient's magnitude over the range."""
_MAX_DEGREE = 8
_NODES, _CHECKS = 16, 41  # fit nodes and check points in t (each a discretisation, ~10 ms)


@dataclass(frozen=True)
class _Coef:
    """One ω_r-dependent coefficient: power-basis polynomial in t (lowest power first) and where it is used."""

    poly: tuple[float, ...]
    uses: tuple[tuple[str, int, int], ...]  # ("Ad", i, j), ("Lc", i, 0), ("Kw", i, 0)
    error: float  # largest relative error over the check grid


def _coefficient_vector(design: Design, ts: float, w: float) -> np.ndarray:
    dd = design.replace(wr=(float(w),)).discretize(ts)
    return np.concatenate([dd.Ad.ravel(), dd.Lc, dd.Kw])


def _fit(design: Design, ts: float, w_min: float, w_max: float) -> tuple[tuple[_Coef, ...], float, float]:
    """The polynomials of the coefficients that vary over ``[w_min, w_max]`` (in t = α·ω² + β)."""
    N = design.observer.order
    lo, hi = w_min**2, w_max**2
    alpha, beta = 2.0 / (hi - lo), -(hi + lo) / (hi - lo)
    nodes = np.cos(np.pi * (np.arange(_NODES) + 0.5) / _NODES)  # Chebyshev nodes in t
    check = np.linspace(-1.0, 1.0, _CHECKS)
    at = lambda tt: np.array([_coefficient_vector(design, ts, math.sqrt((x - beta) / alpha)) for x in tt])  # noqa
    V, Vc = at(nodes), at(check)
    labels = [("Ad", i, j) for i in range(N) for j in range(N)] + [("Lc", i, 0) for i in range(N)] + [
        ("Kw", i, 0) for i in range(N)]
    coefs: list[_Coef] = []
    for k, use in enumerate(labels):
        if np.ptp(Vc[:, k]) == 0.0 and np.ptp(V[:, k]) == 0.0:
            continue  # the same number for every ω_r: a constant of the step
        scale = float(np.max(np.abs(Vc[:, k])))
        for deg in range(_MAX_DEGREE + 1):
            c = np.polynomial.chebyshev.cheb2poly(np.polynomial.chebyshev.chebfit(nodes, V[:, k], deg))
            err = float(np.max(np.abs(np.polynomial.polynomial.polyval(check, c) - Vc[:, k]))) / scale
            if err <= FIT_TOLERANCE:
                break
        else:
            raise InputError(f"the coefficient {use[0]}[{use[1]}] cannot be fitted over wr in [{w_min:g}, {w_max:g}]"
                             f" rad/s to {FIT_TOLERANCE:g} (error {err:.3g}); narrow the range")
        if deg == 0:
            continue  # constant to the tolerance: the design's value at the start frequency is used
        poly = tuple(float(x) for x in c)
        vals = np.polynomial.polynomial.polyval(check, c)
        for q, other in enumerate(coefs):  # the same function (e.g. the two cos(ω_r·Ts) of Ad): shared
            diff = np.max(np.abs(np.polynomial.polynomial.polyval(check, other.poly) - vals))
            if diff <= FIT_TOLERANCE * scale:
                coefs[q] = _Coef(other.poly, other.uses + (use,), max(other.error, err))
                break
        else:
            coefs.append(_Coef(poly, (use,), err))
    return tuple(coefs), alpha, beta


def _horner(poly: Sequence[float], t):
    acc = poly[-1]
    for c in reversed(poly[:-1]):
        acc = acc * t + c
    return acc
