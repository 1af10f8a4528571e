"""GM/PM constraints as rays in the ``Z = S − T`` plane.

``gm_upper``, ``gm_lower``, ``pm``
    Exact gain- and phase-margin minima, imposed on ``Z = S − T = (1 − W)/(1 + W)`` (bounded for a stable
    loop; no division by the loop's poles on the axis). The Möbius map sends ``W = −1/k`` to the real point
    ``(k + 1)/(k − 1)`` and the unit circle to the imaginary axis, ``W = −e^{jφ}`` to ``j·cot(φ/2)``. Hence

    * ``k·W`` stable for every ``k`` in ``[1, k_hi]`` (given nominal stability) ⇔ ``Z(jω)`` never meets the ray
      ``Re Z >= (k_hi + 1)/(k_hi − 1)``, ``Im Z = 0`` (``gm_upper``);
    * for every ``k`` in ``[k_lo, 1]`` ⇔ ``Z`` never meets ``Re Z <= −(1 + k_lo)/(1 − k_lo)`` (``gm_lower``);
    * every gain crossing has a phase margin ``>= PM`` ⇔ ``Z`` never meets ``|Im Z| >= cot(PM/2)``, ``Re Z = 0``
      (``pm``; this is exactly the smallest-PM definition of the margin finder).

    Each ray is a constraint on every point of a dedicated margin grid (:func:`~.loop.margin_grid`: log points,
    a dense crossover band and clusters around the plant's modes and antiresonances): the squared distance of
    ``Z(jω_i)`` to the ray (a C¹ function, ``y² + max(0, ·)²``) must exceed ``κ (L_{i−1}² + L_i²)`` with
    ``L_i`` the chord ``|Z(jω_{i+1}) − Z(jω_i)|``.
    With ``κ = 0.3 > 1/4`` both ends of every chord are farther from the ray than half its length, so a curve
    that is straight between grid points cannot cross it (a restriction); ``κ = 0`` is the plain sampled
    constraint, which a ray (a set of measure zero) almost never catches, so only the restriction is used. The
    infeasibility report maximises each GM/PM on the restriction and reports the exact margin-finder value of the
    best design found (a reachable value; the restriction's conservatism bounds how much better the true optimum
    can be).

    Which gain margin: the constraint is the *stable-gain range* (``MarginResult.gain_interval_db``, the phase
    crossings nearest 0 dB on either side), a guarantee for every gain in the range. The paper's −GM (the last
    phase crossing below ω_gc) and +GM (the first above) are implied whenever −GM < 0 < +GM, but not the
    converse: the hand tuning has −GM = −9.89 dB (Ts = 1 ms) while it turns unstable at −8.39 dB (the crossing at
    53 rad/s). The verified value of ``gm_lower`` is therefore the larger of the two (``gm_upper``: the smaller),
    so a returned design meets the bound by both readings; ``pm`` is verified by the margin finder's PM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import casadi as ca

from .base import Constraint, Push, Rows
from .ops import CASADI, NUMPY, ArrayOps

if TYPE_CHECKING:
    from ..frequency import MarginResult

__all__ = ["GmUpper", "GmLower", "Pm", "RAY_KAPPA", "ray_start", "ray_value", "ray_gap"]

RAY_KAPPA = 0.3
"""Grid-spacing factor κ of the GM/PM ray constraints (> 1/4: a restriction for chord-straight curves)."""


@dataclass(frozen=True)
class _Ray(Constraint):
    """A GM/PM constraint: ``Z = S − T`` keeps off a ray starting at ``c`` (see the module docstring)."""

    unit = "dB"
    what: ClassVar[str]

    @staticmethod
    def start(value: float) -> float:
        """Ray start ``c`` in the ``Z`` plane for the bound ``value``."""
        raise NotImplementedError

    @staticmethod
    def value_of(c: float) -> float:
        """Inverse of :meth:`start`."""
        raise NotImplementedError

    @staticmethod
    def distance2(zr, zi, c, ops: ArrayOps):
        """Squared distance of ``Z`` to the ray."""
        raise NotImplementedError

    @staticmethod
    def of_margins(m: MarginResult) -> float:
        """The verified value from a margin-finder result (nan when the loop is unstable)."""
        raise NotImplementedError

    @classmethod
    def gap(cls, zr, zi, c, kappa: float, ops: ArrayOps = NUMPY):
        """``dist²(Z_i, ray_c) − κ (L_{i−1}² + L_i²)`` per grid point (>= 0 required); ``c`` float or CasADi."""
        d2 = cls.distance2(zr, zi, c, ops)
        if not kappa:
            return d2
        dr, di = ops.diff(zr), ops.diff(zi)
        L2 = dr * dr + di * di
        before, after = ops.pad(L2)
        return d2 - kappa * (before + after)

    def nlp(self, loop, target):
        return Rows(self.gap(*loop.z, self.start(target), loop.kappa, CASADI), 0.0, ca.inf)

    def push(self, loop, t):  # the smallest ray start c that Z can avoid: the largest GM or PM
        return Push(Rows(self.gap(*loop.z, t, loop.kappa, CASADI), 0.0, ca.inf), 1.0, (1.0 + 1e-9, 1e3), False)

    def verified(self, vl):
        return self.of_margins(vl.margins)

    def tighten(self, target, value):
        return target + ((self.bound - value if math.isfinite(value) else 1.0) + 0.02)

    def note(self, spec):
        return f" ({self.what}, by the margin finder)"


@dataclass(frozen=True)
class GmUpper(_Ray):
    """+GM >= ``min_gm_db``: ``Z`` never meets the ray ``Re Z >= c``, ``Im Z = 0``."""

    name, field, what = "gm_upper", "min_gm_db", "stable-gain range upper end"

    @staticmethod
    def start(value):
        k = 10 ** (value / 20)
        return (k + 1) / (k - 1)

    @staticmethod
    def value_of(c):
        return math.inf if c <= 1 else 20 * math.log10((c + 1) / (c - 1))

    @staticmethod
    def distance2(zr, zi, c, ops):
        return zi * zi + ops.fmax(0, c - zr) ** 2

    @staticmethod
    def of_margins(m):  # the smaller of the paper's +GM and the stable-gain range's upper end
        if not m.stable:
            return math.nan
        return min(m.gain_interval_db[1], m.gm_upper_db if m.gm_upper_db is not None else math.inf)


@dataclass(frozen=True)
class GmLower(_Ray):
    """−GM <= ``max_gm_lower_db``: ``Z`` never meets the ray ``Re Z <= −c``."""

    name, field, sense, what = "gm_lower", "max_gm_lower_db", "max", "stable-gain range lower end"

    @staticmethod
    def start(value):
        k = 10 ** (value / 20)
        return (1 + k) / (1 - k)

    @staticmethod
    def value_of(c):
        return -math.inf if c <= 1 else -20 * math.log10((c + 1) / (c - 1))

    @staticmethod
    def distance2(zr, zi, c, ops):
        return zi * zi + ops.fmax(0, zr + c) ** 2

    @staticmethod
    def of_margins(m):  # the larger of the paper's −GM and the stable-gain range's lower end
        if not m.stable:
            return math.nan
        return max(m.gain_interval_db[0], m.gm_lower_db if m.gm_lower_db is not None else -math.inf)

    def tighten(self, target, value):
        return target - ((value - self.bound if math.isfinite(value) else 1.0) + 0.02)

    def shortfall(self, reach):
        return (reach - self.bound) / -self.bound


@dataclass(frozen=True)
class Pm(_Ray):
    """PM >= ``min_pm_deg`` at every gain crossing: ``Z`` never meets ``|Im Z| >= c``, ``Re Z = 0``."""

    name, field, unit, what = "pm", "min_pm_deg", "deg", "smallest phase margin"

    @staticmethod
    def start(value):
        return 1.0 / math.tan(math.radians(value) / 2)

    @staticmethod
    def value_of(c):
        return math.degrees(2 * math.atan(1 / c)) if c > 0 else 180.0

    @staticmethod
    def distance2(zr, zi, c, ops):
        return zr * zr + ops.fmax(0, c - ops.fabs(zi)) ** 2

    @staticmethod
    def of_margins(m):  # the margin finder's (smallest) PM
        return math.nan if not m.stable or m.pm_deg is None else m.pm_deg

    def push(self, loop, t):
        p = super().push(loop, t)
        return Push(p.slack, p.sign, (1e-3, 1e3), p.direct)


_RAYS = {c.name: c for c in (GmUpper, GmLower, Pm)}


def ray_start(name: str, value: float) -> float:
    """Ray start ``c`` in the ``Z = S − T`` plane for a +GM [dB] > 0, −GM [dB] < 0 or PM [deg] bound."""
    return _RAYS[name].start(value)


def ray_value(name: str, c: float) -> float:
    """Inverse of :func:`ray_start`: the +GM/−GM [dB] or PM [deg] that the ray start ``c`` stands for."""
    return _RAYS[name].value_of(c)


def ray_gap(name: str, zr, zi, c, kappa: float, ops: ArrayOps = NUMPY):
    """:meth:`_Ray.gap` of the ray constraint ``name`` (``"gm_upper"``, ``"gm_lower"`` or ``"pm"``)."""
    return _RAYS[name].gap(zr, zi, c, kappa, ops)
