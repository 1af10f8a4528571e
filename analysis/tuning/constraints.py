"""The tuner's constraints: one class each, behind one protocol (:class:`Constraint`).

A constraint knows its name, unit, sense (``"min"``: value >= bound, ``"max"``: value <= bound) and bound; its
NLP rows (:meth:`Constraint.nlp`, at an internal *target* that starts at the bound); its verified value by a
path independent of the NLP (:meth:`Constraint.verified`); how to tighten the target when the verified value
misses the bound (:meth:`Constraint.tighten`); and how the infeasibility analysis pushes it as far as the others
allow (:meth:`Constraint.push`, :meth:`Constraint.shortfall`; the value it reports is the verified one).
:data:`CONSTRAINTS` lists the classes in report order; adding a constraint means adding one class there.

``disk_margin``
    Balanced disk margin α >= α_min, sampled as ``|S(jω) − T(jω)| <= 2/α`` on the frequency grid
    (``S − T = (Dc Dp − Nc Np)/(Dc Dp + Nc Np)``, no division in the NLP).
``gm_upper``, ``gm_lower``, ``pm``
    Exact gain- and phase-margin minima, imposed as rays that ``Z = S − T`` must keep off (:mod:`.rays`).
``noise_gain``
    ``|Gn(jω)| = |Gc S|`` (sensor noise to the plant input; dB re 1 input unit per output unit) <= the bound
    for every grid ω >= the noise corner. The
    verification's peak search (:func:`~.verify.peak_abs`) adds points clustered at every closed-loop pole and
    zero and maximises locally, so a narrow peak between grid points is found.
``noise_rms``
    Control-noise RMS [input unit] for white sensor noise of std ``noise_std`` [output unit] sampled at Ts:
    ``σ_u² = σ² (Ts/π) ∫_0^{π/Ts} |Gn(jω)|² dω`` (trapezoid on the grid) <= ``max_noise_rms²``.
``decay``
    Closed-loop stability with a pole-decay margin: every root of ``Dc Dp + Nc Np`` has real part
    < −``min_decay``. Imposed as positivity of the first column of the Routh array of the shifted,
    frequency-scaled characteristic polynomial (necessary and sufficient when no entry vanishes). The
    infeasibility report makes the shift σ itself a variable, maximises it, and reports the slowest closed-loop
    pole of the design found (by the verification path: eigenvalues, of the sampled loop when ``ts``).
    Without ``min_decay`` the NLP imposes :class:`Stability` (the same rows at σ = 0), never reported.
``wo_ts``
    ``ω_o·Ts <= max_wo_ts`` (variable bound, so ``max_wo_ts/ts`` must exceed ``wo_range[0]``; the ZOH current
    observer is exact for any ω_o·Ts, the bound keeps the observer poles ``exp(−ω_o Ts)`` away from the origin
    and the numbers well conditioned).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ...design._validate import positive
from .base import Constraint, ConstraintValue, Push, Rows
from .rays import RAY_KAPPA, GmLower, GmUpper, Pm, ray_gap, ray_start, ray_value

if TYPE_CHECKING:
    from .spec import TuneSpec

__all__ = ["Constraint", "Rows", "Push", "ConstraintValue", "DiskMargin", "GmUpper", "GmLower", "Pm", "NoiseGain",
           "NoiseRms", "Decay", "Stability", "WoTs", "CONSTRAINTS", "RAY_KAPPA", "ray_start", "ray_value",
           "ray_gap", "DiskGuarantee", "disk_gm_db", "constraints_of"]


def _slack(expr) -> Push:
    """The push of a measured value: ``value − t <= 0``, ``t`` minimised."""
    return Push(Rows(expr, -ca.inf, 0.0), 1.0, (-1e6, 1e6), True)


@dataclass(frozen=True)
class DiskMargin(Constraint):
    """Balanced disk margin α >= ``min_disk_margin`` (NLP: ``log10 |S − T| <= log10(2/α)``)."""

    name, field = "disk_margin", "min_disk_margin"

    def nlp(self, loop, target):
        # log10 |S − T| <= log10(2/α)  ⇔  α_grid := 2/|S − T| >= α
        return Rows(0.5 * ca.log10(loop.q.st), -ca.inf, math.log10(2 / target))

    def push(self, loop, t):
        return _slack(0.5 * ca.log10(loop.q.st) - t)

    def verified(self, vl):
        return vl.margins.disk_margin if vl.margins.stable else 0.0

    def misses_dense(self, ev, target):
        return ev.disk_margin < target * (1 - 1e-6)

    def tighten(self, target, value):
        return target * (self.bound / max(value, 1e-6) * 1.002)


@dataclass(frozen=True)
class NoiseGain(Constraint):
    """``20 log10 |Gn(jω)| <= max_noise_gain_db`` for ω >= ``noise_corner`` [dB re 1 input unit per output unit;
    the ECP 205a: N m/rad]."""

    name, unit, sense = "noise_gain", "dB", "max"
    corner: float = math.inf

    @classmethod
    def from_spec(cls, spec):
        return cls(float(spec.max_noise_gain_db), float(spec.noise_corner)) if spec.noise_gain_on() else None

    def _expr(self, loop):
        hi = np.flatnonzero(loop.w >= self.corner)
        return 10 * ca.log10(loop.q.gn[hi.tolist()]) if hi.size else None

    def nlp(self, loop, target):
        e = self._expr(loop)
        return None if e is None else Rows(e, -ca.inf, target)

    def push(self, loop, t):
        return _slack(self._expr(loop) - t)

    def verified(self, vl):
        return vl.noise_gain_db(self.corner)

    def misses_dense(self, ev, target):
        return ev.noise_gain_db > target + 1e-6

    def tighten(self, target, value):
        return target - (value - self.bound + 0.02)

    def shortfall(self, reach):
        return 10 ** ((reach - self.bound) / 20) - 1


@dataclass(frozen=True)
class NoiseRms(Constraint):
    """Control-noise RMS for white sensor noise of std ``noise_std`` [output unit] <= ``max_noise_rms`` [input
    unit] (the ECP 205a: rad and N m)."""

    name, unit, sense = "noise_rms", "input unit", "max"
    std: float = 0.0

    def unit_for(self, plant):
        return self.unit if plant is None else plant.input_unit

    @classmethod
    def from_spec(cls, spec):
        return cls(float(spec.max_noise_rms), float(spec.noise_std)) if spec.noise_rms_on() else None

    def _expr(self, loop):
        var = ca.dot(ca.DM(loop.noise_weights), loop.q.gn) * self.std**2
        return 0.5 * ca.log10(var)

    def nlp(self, loop, target):
        return Rows(self._expr(loop), -ca.inf, math.log10(target))

    def push(self, loop, t):
        return _slack(self._expr(loop) - t)

    def verified(self, vl):
        if not vl.spec.ts:  # the continuous loop: the dense-grid integral
            from .objectives import evaluate

            return evaluate(vl.design, vl.spec).noise_rms
        return vl.noise_rms(self.std)

    def tighten(self, target, value):
        return target * (self.bound / value * 0.998)

    def shortfall(self, reach):
        return reach / self.bound - 1


@dataclass(frozen=True)
class Decay(Constraint):
    """Every closed-loop pole decays faster than ``min_decay`` [1/s] (Routh array of the shifted polynomial)."""

    name, field, unit = "decay", "min_decay", "1/s"

    def nlp(self, loop, target):
        return Rows(loop.routh(target), 1e-12, ca.inf)

    def push(self, loop, t):  # the largest shift σ with every root left of −σ: the best decay itself
        # σ >= 0: the loop stays stable (the other constraints mean nothing otherwise)
        return Push(Rows(loop.routh(t), 1e-12, ca.inf), -1.0, (0.0, 1e4), False)

    def verified(self, vl):
        return vl.decay

    def tighten(self, target, value):
        return target + (self.bound - value + 0.01)

    def note(self, spec):
        return " (slowest closed-loop pole of the best design" + (", sampled loop)" if spec.ts else ")")


@dataclass(frozen=True)
class Stability(Decay):
    """Nominal closed-loop stability (the NLP's rows when ``min_decay`` is None; verified by the margin finder)."""

    name, pushable = "stability", False

    @classmethod
    def from_spec(cls, spec):
        return cls(0.0) if spec.min_decay is None else None

    def push(self, loop, t):
        return None


@dataclass(frozen=True)
class WoTs(Constraint):
    """``ω_o·Ts <= max_wo_ts`` with ``ts`` (a bound of the ω_o variable, no NLP rows)."""

    name, field, sense, pushable = "wo_ts", "max_wo_ts", "max", False

    @classmethod
    def from_spec(cls, spec):
        return cls(float(spec.max_wo_ts)) if spec.ts and spec.max_wo_ts is not None else None

    def verified(self, vl):
        return vl.design.wo * vl.spec.ts


CONSTRAINTS: tuple[type[Constraint], ...] = (DiskMargin, GmUpper, GmLower, Pm, NoiseGain, NoiseRms, Decay, WoTs)
"""The reported constraints, in report order (:class:`Stability` is the NLP's alone)."""


def constraints_of(spec: TuneSpec) -> tuple[Constraint, ...]:
    """The constraint objects ``spec`` imposes, in report order (:data:`CONSTRAINTS`; ``spec`` resolved)."""
    spec.require_resolved("constraints_of(spec)")
    return tuple(c for c in (k.from_spec(spec) for k in CONSTRAINTS) if c is not None)


@dataclass(frozen=True)
class DiskGuarantee:
    """Gain and phase margins that a balanced disk margin guarantees.

    Attributes
    ----------
    gm_lower_db : float
        −GM [dB] (< 0; −inf for α >= 2).
    gm_upper_db : float
        +GM [dB] (> 0; +inf for α >= 2).
    pm_deg : float
        PM [deg].
    """

    gm_lower_db: float
    gm_upper_db: float
    pm_deg: float


def disk_gm_db(alpha: float) -> DiskGuarantee:
    """The −GM, +GM [dB] and PM [deg] guaranteed by a balanced disk margin ``alpha``.

    Parameters
    ----------
    alpha : float
        Balanced disk margin, > 0.

    Returns
    -------
    DiskGuarantee
        ``k`` in ``[(1 − α/2)/(1 + α/2), (1 + α/2)/(1 − α/2)]`` and PM ``2 atan(α/2)``.
    """
    a = positive("alpha", alpha)
    lo = (1 - a / 2) / (1 + a / 2)
    gm = 20 * math.log10(lo) if lo > 0 else -math.inf
    return DiskGuarantee(gm_lower_db=gm, gm_upper_db=-gm, pm_deg=math.degrees(2 * math.atan(a / 2)))
