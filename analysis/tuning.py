"""Tuning optimiser: choose ω_o, ω_r (optionally ω_c, b_0) under robustness, noise and stability limits.

The problem is a CasADi NLP solved by IPOPT with CasADi's exact derivatives. Its variables are the natural
logarithms of the free parameters (the parameters span decades; logs keep IPOPT well scaled). The controller
Gc(s) = Nc(s)/Dc(s) is the *symbolic* transfer function of :func:`eadrc.design.controller_tf_symbolic` with
the closed-form gains, lambdified into CasADi expressions, so the NLP sees the same formulas as the numeric
design. CasADi has no complex type: Nc(jω), Dc(jω) are split into real and imaginary parts, and the plant's
Np(jω), Dp(jω) are constants on the grid.

Constraints (each one named; see :class:`TuneSpec`)

``disk_margin``
    Balanced disk margin α >= α_min, sampled as ``|S(jω) − T(jω)| <= 2/α`` on the frequency grid
    (``S − T = (Dc Dp − Nc Np)/(Dc Dp + Nc Np)``, no division in the NLP).
``gm_upper``, ``gm_lower``, ``pm``
    Exact gain- and phase-margin minima, imposed on ``Z = S − T = (1 − W)/(1 + W)`` (bounded for a stable
    loop; no division by the loop's poles on the axis). The Möbius map sends ``W = −1/k`` to the real point
    ``(k + 1)/(k − 1)`` and the unit circle to the imaginary axis, ``W = −e^{jφ}`` to ``j·cot(φ/2)``. Hence

    * ``k·W`` stable for every ``k`` in ``[1, k_hi]`` (given nominal stability) ⇔ ``Z(jω)`` never meets the ray
      ``Re Z >= (k_hi + 1)/(k_hi − 1)``, ``Im Z = 0`` (``gm_upper``);
    * for every ``k`` in ``[k_lo, 1]`` ⇔ ``Z`` never meets ``Re Z <= −(1 + k_lo)/(1 − k_lo)`` (``gm_lower``);
    * every gain crossing has a phase margin ``>= PM`` ⇔ ``Z`` never meets ``|Im Z| >= cot(PM/2)``, ``Re Z = 0``
      (``pm``; this is exactly the smallest-PM definition of the margin finder).

    Each ray is a constraint on every point of a dedicated margin grid (:func:`margin_grid`: log points, a dense
    crossover band and clusters around the plant's modes and antiresonances): the squared distance of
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
``noise_gain``
    ``|Gn(jω)| = |Gc S|`` (sensor noise to torque) <= the bound for every grid ω >= the noise corner. The
    verification's peak search (:func:`_peak_abs`) adds points clustered at every closed-loop pole and zero and
    maximises locally, so a narrow peak between grid points is found.
``noise_rms``
    Control-noise RMS for white sensor noise of std ``noise_std`` sampled at Ts:
    ``σ_u² = σ² (Ts/π) ∫_0^{π/Ts} |Gn(jω)|² dω`` (trapezoid on the grid) <= ``max_noise_rms²``.
``decay``
    Closed-loop stability with a pole-decay margin: every root of ``Dc Dp + Nc Np`` has real part
    < −``min_decay``. Imposed as positivity of the first column of the Routh array of the shifted,
    frequency-scaled characteristic polynomial (necessary and sufficient when no entry vanishes). The
    infeasibility report makes the shift σ itself a variable, maximises it, and reports the slowest closed-loop
    pole of the design found (by the verification path: eigenvalues, of the sampled loop when ``ts``).
``wo_ts``
    ``ω_o·Ts <= max_wo_ts`` (variable bound, so ``max_wo_ts/ts`` must exceed ``wo_range[0]``; the ZOH current
    observer is exact for any ω_o·Ts, the bound keeps the observer poles ``exp(−ω_o Ts)`` away from the origin
    and the numbers well conditioned).

Sampled loop: when ``ts`` is given the NLP constrains the continuous loop and the result is verified on the
exact sampled loop (ZOH plant, discrete current-observer controller with the Francis law): margins from
:mod:`eadrc.analysis.frequency` at ``ts``, noise gain from the discrete frequency response. If a sampled value
misses its bound, the NLP's internal target is tightened by the measured gap and the NLP solved again (at most
``max_refine`` times). The NLP's loop carries no sampling delay: a delay of Ts in the continuous loop would be
far too conservative (disk margin 0.31 against the exact sampled 0.46 at the paper's tuning), because the
current observer with the Francis law recovers most of the ZOH's half-sample delay.

Objectives (``objective=``; all normalised so that the paper's hand tuning scores 1 per term)

``rejection`` (default)
    ``m_ref + m_d + m_lf``: ``m_ref`` the mean of ``|S(jω)|²`` over ``[0.9, 1.1]·ω_ref`` (tracking at the
    reference frequency, robust to a ±10 % error in ω̂_r), ``m_d = |Gd(jω_d)|²`` with ``Gd = Gp S`` (input
    load to θ1), ``m_lf`` the mean of ``|S|²`` over ``[ω_lf/10, ω_lf]`` (low-frequency sensitivity).
``tracking``
    ``m_ref`` only.
``ise``
    ISE of the continuous linear closed loop (CasADi) for ``r = 0.5 sin(ω_ref t)`` from rest over 4.1 s
    (:func:`ise`), relative to the hand tuning.

Verification (:func:`verify`): the optimum's margins are recomputed by the exact margin finder (all crossings)
and every constraint is re-evaluated on a dense grid and with the closed-loop eigenvalues. A violated
constraint raises :class:`VerificationError` — never a result. An infeasible specification raises
:class:`InfeasibleSpec` naming the binding constraint and the best value reachable for it.

Infeasibility analysis (when no start of the main NLP ends feasible): each constraint in turn is dropped and
pushed as far as the others allow. These solves start from points that meet the other constraints — the main
solve's least-infeasible point, the optima of the earlier drop-one solves and a deterministic grid over the free
parameters (the same whatever ``n_starts``) —, and only a solve that converged to a design meeting the others
counts: a failed one is "unknown", never evidence of a conflict. The constraint furthest from its bound among the
proven ones is named (``"unknown"`` when none is proven); a drop-one optimum that meets every constraint is
handed back to the main NLP instead.

Every constraint field of :class:`TuneSpec` accepts ``None`` (off); nominal stability is always imposed.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import TYPE_CHECKING

import casadi as ca
import control
import numpy as np
import scipy.linalg
import sympy as sp

from ..design import (
    PAPER_WR,
    Design,
    InputError,
    ObserverStructure,
    Plant,
    controller_state_space_symbolic,
    controller_tf_symbolic,
)
from ..design.discrete import ZOH_MAX_WO_TS
from ..design.limits import LIMITS, check
from ..design.observer import b_0, omega_c, omega_o, s

if TYPE_CHECKING:
    from .frequency import MarginResult

__all__ = [
    "TuneSpec",
    "ConstraintValue",
    "TuneResult",
    "Evaluation",
    "InfeasibleSpec",
    "VerificationError",
    "tune",
    "evaluate",
    "verify",
    "grid_search",
    "GridSearchResult",
    "disk_gm_db",
    "DiskGuarantee",
    "constraint_values",
    "ise",
    "FREE_NAMES",
    "OBJECTIVES",
]

FREE_NAMES = ("wo", "wr", "wc", "b0")
OBJECTIVES = ("rejection", "tracking", "ise")


class InfeasibleSpec(InputError):
    """No design meets the specification; names the binding constraint and its best reachable value.

    Attributes
    ----------
    constraint : str
        The binding constraint's name, or ``"unknown"`` when no drop-one solve of the analysis converged to a design
        that shows one (bound and best are then nan).
    bound : float
        Its bound.
    best : float
        The best value reached for it with the other constraints imposed (nan if none).
    design : Design or None
        The design that reaches ``best``.
    """

    def __init__(self, constraint: str, bound: float, best: float, message: str, design: Design | None = None):
        super().__init__(message)
        self.constraint = constraint
        self.bound = bound
        self.best = best
        self.design = design


class VerificationError(RuntimeError):
    """The optimiser's result violates a constraint when rechecked (a bug, never a result)."""


def _number(name: str, v: object, form: str) -> float:
    """``v`` as a float, or a one-line ValueError naming ``name`` and the allowed ``form``."""
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} must be {form}, got {v!r}")
    return float(v)


def _opt_positive(name: str, v: object) -> float | None:
    if v is None:
        return None
    v = _number(name, v, "a finite number > 0")
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"{name} must be a finite number > 0, got {v!r}")
    return v


def _in_range(name: str, v: object, lo: float, hi: float, unit: str, open_lo: bool = False,
              open_hi: bool = False) -> float | None:
    """``v`` as a float if it lies in the interval ``lo … hi`` (None passes), else a one-line InputError naming
    ``name`` and the interval (so a huge finite value is refused here, never an OverflowError later)."""
    if v is None:
        return None
    form = f"{'(' if open_lo else '['}{lo:g}, {hi:g}{')' if open_hi else ']'}{' ' + unit if unit else ''}"
    x = _number(name, v, f"a number in {form}")
    if not (math.isfinite(x) and (lo < x if open_lo else lo <= x) and (x < hi if open_hi else x <= hi)):
        raise InputError(f"{name} must be in {form}, got {v!r}")
    return x


def _limit(key: str, v: object, name: str) -> float | int:
    """``v`` checked against the toolkit's table of limits (:mod:`eadrc.design.limits`), numpy scalars accepted."""
    if isinstance(v, np.integer):
        v = int(v)
    elif isinstance(v, np.floating):
        v = float(v)
    return check(key, v, name)


SPEC_LIMITS: dict[str, tuple[float, float, str, bool, bool]] = {
    "min_disk_margin": (0.0, 2.0, "", True, True),
    "min_gm_db": (0.01, 100.0, "dB", False, False),
    "max_gm_lower_db": (-100.0, -0.01, "dB", False, False),
    "min_pm_deg": (0.01, 90.0, "deg", False, True),
    "noise_std": (0.0, 1e3, "rad", True, False),
    "max_noise_rms": (0.0, 1e9, "N m", True, False),
    "max_noise_gain_db": (-200.0, 200.0, "dB", False, False),
    "min_decay": (0.0, 1e6, "1/s", True, False),
    "max_wo_ts": (0.0, 3.0, "", True, False),
}
"""Allowed ranges of the tuner's own constraint fields: ``(lo, hi, unit, lo excluded, hi excluded)`` (the
frequencies, ``ts``, ``n_grid`` and ``n_starts`` use :data:`eadrc.design.limits.LIMITS`)."""

CONSTRAINT_FIELDS = ("min_disk_margin", "min_gm_db", "max_gm_lower_db", "min_pm_deg", "noise_std", "max_noise_rms",
                     "max_noise_gain_db", "noise_corner", "min_decay", "max_wo_ts")
"""The constraint fields of :class:`TuneSpec`; ``None`` switches the constraint they belong to off."""


@dataclass(frozen=True)
class TuneSpec:
    """What the tuner must meet and what it optimises.

    Every constraint field (:data:`CONSTRAINT_FIELDS`) accepts ``None``, which switches the constraint it belongs
    to off: it is then neither in the NLP nor in the verification (``TuneResult.constraints`` has no entry for it).
    Nominal closed-loop stability is always imposed and verified (with ``min_decay=None`` as a decay margin of 0).

    Parameters
    ----------
    min_disk_margin : float or None
        Balanced disk margin α_min in (0, 2) (:func:`disk_gm_db` gives the GM and PM it guarantees). Default 0.45.
        None: no ``disk_margin`` constraint.
    min_gm_db : float or None
        +GM minimum [dB] in [0.01, 100]; None: no ``gm_upper`` constraint (the default).
    max_gm_lower_db : float or None
        −GM maximum [dB] in [−100, −0.01] (the loop must tolerate a gain reduction down to this); None: no
        ``gm_lower`` constraint (the default).
    min_pm_deg : float or None
        PM minimum [deg] in [0.01, 90); None: no ``pm`` constraint (the default).
    noise_std : float or None
        Sensor-noise std [rad] in (0, 1000] (white, sampled at ``ts`` or 1 ms); with ``max_noise_rms`` a
        control-noise RMS bound. None (the default): no ``noise_rms`` constraint.
    max_noise_rms : float or None
        Control-noise RMS bound [N m] in (0, 1e9], used when ``noise_std`` is given; None: no ``noise_rms``
        constraint.
    max_noise_gain_db : float or None
        Bound on ``20 log10 |Gn(jω)|`` [dB re 1 N m/rad] in [−200, 200] for ω >= ``noise_corner``. Default 50 dB.
        None: no ``noise_gain`` constraint.
    noise_corner : float or None
        Noise corner [rad/s] in (0, 1e6]; None: no ``noise_gain`` constraint.
    min_decay : float or None
        Closed-loop pole-decay margin [1/s] in (0, 1e6]; None: no ``decay`` constraint (stability only).
    ts : float or None
        Sampling time [s] in [1e-7, 10]; None tunes the continuous loop. With ``ts``, ``max_wo_ts/ts`` must exceed
        ``wo_range[0]`` (else no ω_o is allowed).
    max_wo_ts : float or None
        Bound on ω_o·Ts (with ``ts``), in (0, 3]. None: no ``wo_ts`` constraint; ω_o·Ts is then bounded only by
        the discrete design's validity limit :data:`eadrc.design.discrete.ZOH_MAX_WO_TS` (a variable bound).
    free : sequence of str
        Free parameters, a subset of ``("wo", "wr", "wc", "b0")`` (``wr`` only for observers with resonances:
        :func:`tune` refuses it for an observer without one); a list or tuple of names, not a single string.
    objective : str
        One of :data:`OBJECTIVES`.
    w_ref, w_d, w_lf : float
        Reference, load-disturbance and low-frequency-band frequencies [rad/s], each in (0, 1e6].
    wo_range, wr_range, wc_range, b0_range : tuple of float
        Bounds ``(lo, hi)`` of the free parameters, two finite numbers with ``0 < lo < hi``; the frequency ranges
        within (0, 1e6] rad/s, ``b0_range`` as factors of the nominal 1/J1 (the resulting b0 within the limit
        ``"b0"`` of :data:`eadrc.design.limits.LIMITS`).
    n_grid : int
        Frequency-grid points (log spaced), an integer in [50, 10000].

    Raises
    ------
    InputError
        One line naming the field and its allowed range or form (a ValueError).
    """

    min_disk_margin: float | None = 0.45
    min_gm_db: float | None = None
    max_gm_lower_db: float | None = None
    min_pm_deg: float | None = None
    noise_std: float | None = None
    max_noise_rms: float | None = 0.05
    max_noise_gain_db: float | None = 50.0
    noise_corner: float | None = 100.0
    min_decay: float | None = 0.2
    ts: float | None = None
    max_wo_ts: float | None = 0.6
    free: tuple[str, ...] = ("wo", "wr")
    objective: str = "rejection"
    w_ref: float = PAPER_WR
    w_d: float = 5.0
    w_lf: float = 1.0
    wo_range: tuple[float, float] = (20.0, 1000.0)
    wr_range: tuple[float, float] = (5.0, 40.0)
    wc_range: tuple[float, float] = (2.0, 30.0)
    b0_range: tuple[float, float] = (0.5, 2.0)
    n_grid: int = 300

    def __post_init__(self) -> None:
        for name, (lo, hi, unit, open_lo, open_hi) in SPEC_LIMITS.items():
            val = _in_range(name, getattr(self, name), lo, hi, unit, open_lo, open_hi)
            object.__setattr__(self, name, val)
        for name in ("w_ref", "w_d", "w_lf"):
            object.__setattr__(self, name, float(_limit("frequency", getattr(self, name), name)))
        if self.noise_corner is not None:
            object.__setattr__(self, "noise_corner", float(_limit("frequency", self.noise_corner, "noise_corner")))
        if self.ts is not None:
            object.__setattr__(self, "ts", float(_limit("ts", self.ts, "ts")))
        form = f"a list of distinct names among {', '.join(FREE_NAMES)} (e.g. [\"wo\", \"wr\"])"
        if isinstance(self.free, str) or not isinstance(self.free, (list, tuple)):
            raise InputError(f"free must be {form}, got {self.free!r}")
        free = tuple(self.free)
        bad = [f for f in free if f not in FREE_NAMES]
        if bad or not free or len(set(free)) != len(free):
            raise InputError(f"free must be {form}, got {list(free)!r}")
        object.__setattr__(self, "free", free)
        if self.objective not in OBJECTIVES:
            raise InputError(f"objective must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}")
        for name in ("wo_range", "wr_range", "wc_range", "b0_range"):
            val = getattr(self, name)
            form = "two numbers [lo, hi] with 0 < lo < hi"
            if name != "b0_range":
                form += f" <= {LIMITS['frequency'].hi:g} rad/s"
            if isinstance(val, str) or not isinstance(val, (list, tuple)) or len(val) != 2:
                raise InputError(f"{name} must be {form}, got {val!r}")
            if any(isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)) for x in val):
                raise InputError(f"{name} must be {form}, got {val!r}")
            lo, hi = float(val[0]), float(val[1])
            top = LIMITS["frequency"].hi if name != "b0_range" else math.inf
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi <= top):
                raise InputError(f"{name} must be {form}, got {val!r}")
            object.__setattr__(self, name, (lo, hi))
        object.__setattr__(self, "n_grid", int(_limit("n_grid", self.n_grid, "n_grid")))
        if self.ts is not None:
            m = self.wo_ts_limit()
            if not m / self.ts > self.wo_range[0]:
                what = "max_wo_ts" if self.max_wo_ts is not None else "ZOH_MAX_WO_TS"
                raise InputError(f"ts={self.ts:g} s allows wo <= {what}/ts = {m / self.ts:.4g} rad/s, "
                                 f"not above wo_range[0] = {self.wo_range[0]:g} rad/s: ts must be < "
                                 f"{what}/wo_range[0] = {m / self.wo_range[0]:.4g} s")

    def wo_ts_limit(self) -> float:
        """The bound on ω_o·Ts: ``max_wo_ts``, or the discrete design's validity limit when it is None."""
        return self.max_wo_ts if self.max_wo_ts is not None else ZOH_MAX_WO_TS

    def noise_gain_on(self) -> bool:
        """Whether the ``noise_gain`` constraint is imposed (``max_noise_gain_db`` and ``noise_corner`` set)."""
        return self.max_noise_gain_db is not None and self.noise_corner is not None

    def noise_rms_on(self) -> bool:
        """Whether the ``noise_rms`` constraint is imposed (``noise_std`` and ``max_noise_rms`` set)."""
        return self.noise_std is not None and self.max_noise_rms is not None

    def replace(self, **changes) -> TuneSpec:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def required_disk_margin(self) -> tuple[float, str] | None:
        """The disk margin the spec imposes and its constraint name (``None``: no disk-margin constraint).

        +GM, −GM and PM minima are separate, exact constraints (:meth:`margin_rays`), not disk margins."""
        return None if self.min_disk_margin is None else (self.min_disk_margin, "disk_margin")

    def margin_rays(self) -> dict[str, float]:
        """The ray start ``c`` of each GM/PM constraint in the ``Z = S − T`` plane (see the module docstring)."""
        return _ray_starts({"gm_upper": self.min_gm_db, "gm_lower": self.max_gm_lower_db, "pm": self.min_pm_deg})

    def grid(self) -> np.ndarray:
        """The frequency grid [rad/s]: log spaced from 0.1·min(ω_lf, ω_d) to the Nyquist frequency (or 1e4)."""
        hi = math.pi / self.ts if self.ts else 1e4
        lo = 0.1 * min(self.w_lf / 10, self.w_d)
        return np.logspace(math.log10(lo), math.log10(hi), int(self.n_grid))


RAY_NAMES = ("gm_upper", "gm_lower", "pm")
RAY_KAPPA = 0.3
"""Grid-spacing factor κ of the GM/PM ray constraints (> 1/4: a restriction for chord-straight curves)."""


def ray_start(name: str, value: float) -> float:
    """Ray start ``c`` in the ``Z = S − T`` plane for a +GM [dB] > 0, −GM [dB] < 0 or PM [deg] bound."""
    if name == "pm":
        return 1.0 / math.tan(math.radians(value) / 2)
    k = 10 ** (value / 20)
    return (k + 1) / (k - 1) if name == "gm_upper" else (1 + k) / (1 - k)


def ray_value(name: str, c: float) -> float:
    """Inverse of :func:`ray_start`: the +GM/−GM [dB] or PM [deg] that the ray start ``c`` stands for."""
    if name == "pm":
        return math.degrees(2 * math.atan(1 / c)) if c > 0 else 180.0
    if c <= 1:
        return math.inf if name == "gm_upper" else -math.inf
    k = (c + 1) / (c - 1)
    return 20 * math.log10(k) if name == "gm_upper" else -20 * math.log10(k)


def _ray_starts(bounds: dict) -> dict[str, float]:
    return {n: ray_start(n, float(b)) for n, b in bounds.items() if b is not None}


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
    a = _opt_positive("alpha", alpha)
    lo = (1 - a / 2) / (1 + a / 2)
    gm = 20 * math.log10(lo) if lo > 0 else -math.inf
    return DiskGuarantee(gm_lower_db=gm, gm_upper_db=-gm, pm_deg=math.degrees(2 * math.atan(a / 2)))


@dataclass(frozen=True)
class ConstraintValue:
    """One constraint of the spec evaluated for a design (``value`` in the constraint's own units)."""

    name: str
    bound: float
    value: float
    kind: str  # "min" (value >= bound) or "max" (value <= bound)
    active: bool

    @property
    def holds(self) -> bool:
        """Whether the constraint is met (with a relative tolerance of 1e-6)."""
        tol = 1e-6 * max(1.0, abs(self.bound))
        return self.value >= self.bound - tol if self.kind == "min" else self.value <= self.bound + tol

    def to_dict(self) -> dict:
        """Plain dict for JSON: name, bound, value, kind, active."""
        return {"name": self.name, "bound": self.bound, "value": self.value, "kind": self.kind,
                "active": self.active}


@dataclass(frozen=True)
class Evaluation:
    """Frequency-domain metrics of one design under one spec (numpy, dense grid)."""

    disk_margin: float
    noise_gain_db: float
    noise_rms: float | None
    decay: float
    objective: float
    terms: dict


@dataclass(frozen=True)
class TuneResult:
    """The tuned design and its evidence.

    Attributes
    ----------
    design : Design
        The tuned continuous design (discretise it at ``spec.ts`` for the drive).
    spec : TuneSpec
    objective : float
        Objective value (1 per term = the paper's hand tuning).
    constraints : tuple of ConstraintValue
        Every constraint, verified (margins from the exact margin finder).
    margins : object
        The margin finder's result for the design (``eadrc.analysis.frequency.MarginResult``).
    baseline : Design
    baseline_objective : float
    baseline_constraints : tuple of ConstraintValue
    baseline_margins : object
    starts : int
        Number of multi-start runs; ``solve_time`` the optimiser wall time [s].
    """

    design: Design
    spec: TuneSpec
    objective: float
    constraints: tuple[ConstraintValue, ...]
    margins: object
    baseline: Design
    baseline_objective: float
    baseline_constraints: tuple[ConstraintValue, ...]
    baseline_margins: object
    starts: int
    solve_time: float
    history: tuple[dict, ...] = field(default=())

    def design_dict(self) -> dict:
        """The tuned design for JSON: observer, wc, wo, wr (list), b0, ts."""
        d = self.design
        return {"observer": d.observer.name, "wc": d.wc, "wo": d.wo, "wr": list(d.wr), "b0": d.b0,
                "ts": self.spec.ts}


# -- symbolic → CasADi ----------------------------------------------------------------------------------------
@cache
def _gc_coefficients(structure: ObserverStructure) -> Callable:
    """Gc numerator/denominator coefficients (highest power first) as a CasADi-callable of (wc, wo, wr…, b0)."""
    tf = controller_tf_symbolic(structure, closed_form=True)
    num = sp.Poly(tf.num, s).all_coeffs()
    den = sp.Poly(tf.den, s).all_coeffs()
    args = (omega_c, omega_o, *structure.omega_r, b_0)
    # modules: the expressions are polynomials, CasADi SX/MX overload + − * **
    return sp.lambdify(args, [num, den], modules=[{"sqrt": ca.sqrt}])


@cache
def _plant_polys(plant: Plant) -> tuple[np.ndarray, np.ndarray]:
    """θ1/τ numerator and denominator coefficients (the plant's symbolic TF is slow to rebuild)."""
    gp = plant.transfer_function(1)
    return np.asarray(gp.num[0][0], float), np.asarray(gp.den[0][0], float)


@cache
def _plant_ss(plant: Plant) -> control.StateSpace:
    return plant.state_space(1)


PEAK_CLUSTER = np.linspace(-6.0, 6.0, 49)
"""Offsets of the clustered peak-search points around each pole and zero, in units of its decay |Re p|."""


def _peak_abs(sys: control.StateSpace, w_lo: float, w_hi: float, ts: float | None = None, n_log: int = 2000,
              n_refine: int = 8) -> float:
    """max |G(jω)| (``ts``: |G(e^{jωTs})|) over ``[w_lo, w_hi]``, refined so that a narrow peak is not missed.

    python-control's L∞ norm is over all frequencies, not a band, hence this search: a log grid, plus clusters
    around every pole and zero of ``sys`` (at ``Im p + |Re p|·t``, ``t`` in :data:`PEAK_CLUSTER`, in the
    continuous-time equivalent ``log(z)/Ts`` when sampled) — a lightly damped pole's peak has a half-width
    ``|Re p|`` that a fixed grid misses — then a bounded Brent maximisation between the neighbours of the
    ``n_refine`` largest local maxima.
    """
    from scipy.optimize import minimize_scalar

    def mag(x):
        x = np.atleast_1d(np.asarray(x, float))
        arg = np.exp(1j * x * ts) if ts else 1j * x
        return np.abs(np.ravel(sys(arg)))

    pts = [np.logspace(math.log10(w_lo), math.log10(w_hi), n_log)]
    roots = np.concatenate([np.asarray(sys.poles()), np.asarray(sys.zeros())])
    if ts:
        roots = np.log(roots[roots != 0].astype(complex)) / ts
    for r in roots:
        if np.isfinite(r):
            pts.append(abs(r.imag) + abs(r.real) * PEAK_CLUSTER)
            pts.append(np.array([abs(r)]))
    w = np.unique(np.concatenate(pts))
    w = w[(w >= w_lo) & (w <= w_hi)]
    m = mag(w)
    best = float(np.max(m))
    interior = np.flatnonzero((m[1:-1] >= m[:-2]) & (m[1:-1] >= m[2:])) + 1
    for i in interior[np.argsort(-m[interior])][:n_refine]:
        res = minimize_scalar(lambda x: -float(mag(x)[0]), bounds=(w[i - 1], w[i + 1]), method="bounded",
                              options={"xatol": 1e-10 * w[i]})
        best = max(best, -float(res.fun))
    return best


def _powers_matrices(w: np.ndarray, deg: int) -> tuple[np.ndarray, np.ndarray]:
    """Real/imag parts of (jω)^k for coefficient vectors ordered highest power first (k = deg … 0)."""
    k = np.arange(deg, -1, -1)
    P = (1j * w[:, None]) ** k[None, :]
    return P.real, P.imag


class _Problem:
    """The parametrised loop on a frequency grid, as CasADi expressions and as numpy evaluations."""

    def __init__(self, spec: TuneSpec, base: Design):
        self.spec, self.base = spec, base
        st = base.observer
        self.structure = st
        if "wr" in spec.free and st.n_resonances == 0:
            raise InputError(f"free contains wr but the {st.name} observer has no resonant frequency "
                             f"(allowed for it: {', '.join(f for f in FREE_NAMES if f != 'wr')})")
        if st.n_resonances > 1 and "wr" in spec.free:
            raise InputError(f"free contains wr but the {st.name} observer has {st.n_resonances} resonant "
                             "frequencies (wr is tunable for one resonance only)")
        self.free = tuple(spec.free)
        if "b0" in self.free:
            for f in spec.b0_range:
                _limit("b0", f * base.plant.b, "b0_range")
        self.np_, self.dp_ = _plant_polys(base.plant)

    # parameter vector ↔ design
    def values(self, x) -> dict:
        """Parameter values (CasADi or float) from log-variables ``x`` for the free names."""
        b = self.base
        out = {"wc": b.wc, "wo": b.wo, "wr": b.wr[0] if b.wr else None, "b0": b.b0}
        for i, name in enumerate(self.free):
            out[name] = ca.exp(x[i]) if isinstance(x, (ca.SX, ca.MX)) else math.exp(float(x[i]))
        return out

    def design(self, x) -> Design:
        v = self.values(x)
        wr = (v["wr"],) if self.structure.n_resonances == 1 else self.base.wr
        return self.base.replace(wc=v["wc"], wo=v["wo"], wr=wr, b0=v["b0"])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        sp_ = self.spec
        lo, hi = [], []
        for name in self.free:
            a, b = getattr(sp_, f"{name}_range")
            if name == "b0":
                a, b = a * self.base.plant.b, b * self.base.plant.b
            if name == "wo" and sp_.ts:
                b = min(b, sp_.wo_ts_limit() / sp_.ts)
            lo.append(math.log(a))
            hi.append(math.log(b))
        return np.array(lo), np.array(hi)

    def gc_coeffs(self, v: dict):
        wr = (v["wr"],) if self.structure.n_resonances == 1 else tuple(self.base.wr)
        num, den = _gc_coefficients(self.structure)(v["wc"], v["wo"], *wr, v["b0"])
        return num, den


def _poly_mul(a: list, b: Sequence[float]) -> list:
    out = [0] * (len(a) + len(b) - 1)
    for i, ai in enumerate(a):
        for j, bj in enumerate(b):
            if bj != 0:
                out[i + j] = out[i + j] + ai * bj
    return out


def _poly_add(a: list, b: list) -> list:
    n = max(len(a), len(b))
    a = [0] * (n - len(a)) + list(a)
    b = [0] * (n - len(b)) + list(b)
    return [x + y for x, y in zip(a, b, strict=True)]


def _shift_scale_matrix(deg: int, sigma, ws: float):
    """Matrix M with q = M p: q(z) = p(ws·z − σ)/ws^deg (coefficients highest power first).

    ``sigma`` a float (numpy matrix) or a CasADi symbol (CasADi matrix, for the decay maximisation)."""
    M = ca.SX.zeros(deg + 1, deg + 1) if isinstance(sigma, ca.SX) else np.zeros((deg + 1, deg + 1))
    for j in range(deg + 1):  # p term c_j s^(deg−j) → (ws z − σ)^(deg−j)
        k = deg - j
        for i in range(k + 1):  # z^i coefficient: C(k,i) ws^i (−σ)^(k−i)
            M[deg - i, j] += math.comb(k, i) * ws**i * (-sigma) ** (k - i) / ws**deg
    return M


def _routh_first_column(c) -> list:
    """First column of the Routh array of a polynomial with coefficients ``c`` (highest first, c[0] > 0)."""
    n = len(c) - 1
    r0 = [c[i] for i in range(0, n + 1, 2)]
    r1 = [c[i] for i in range(1, n + 1, 2)]
    col = [r0[0], r1[0]]
    rows = [r0, r1]
    for _ in range(n - 1):
        a, b = rows[-2], rows[-1]
        new = []
        for j in range(len(a) - 1):
            bj1 = b[j + 1] if j + 1 < len(b) else 0
            new.append((b[0] * a[j + 1] - a[0] * bj1) / b[0])
        if not new:
            break
        rows.append(new)
        col.append(new[0])
    return col


def _loop_terms(prob: _Problem, v: dict, w: np.ndarray, delay: float | None, lib):
    """(Re, Im) of Nc, Dc at jω and the plant constants; ``lib`` is ca or np (element ops)."""
    num, den = prob.gc_coeffs(v)
    Rn, In = _powers_matrices(w, len(num) - 1)
    Rd, Id = _powers_matrices(w, len(den) - 1)
    if lib is ca:
        nv, dv = ca.vertcat(*num), ca.vertcat(*den)
        ncr, nci = ca.mtimes(ca.DM(Rn), nv), ca.mtimes(ca.DM(In), nv)
        dcr, dci = ca.mtimes(ca.DM(Rd), dv), ca.mtimes(ca.DM(Id), dv)
    else:
        nv, dv = np.array(num, float), np.array(den, float)
        ncr, nci, dcr, dci = Rn @ nv, In @ nv, Rd @ dv, Id @ dv
    Np = np.polyval(prob.np_, 1j * w)
    Dp = np.polyval(prob.dp_, 1j * w)
    if delay:
        Np = Np * np.exp(-1j * w * delay)
    return ncr, nci, dcr, dci, Np, Dp


def _cmul(ar, ai, b: np.ndarray):
    """(ar + j ai)·b with b a numpy complex constant vector."""
    return ar * b.real - ai * b.imag, ar * b.imag + ai * b.real


def _quantities(prob: _Problem, v: dict, w: np.ndarray, lib):
    """Squared magnitudes on the grid: |S−T|², |Gn|², |S|², |Gd|² (CasADi vectors or numpy arrays)."""
    ncr, nci, dcr, dci, Np, Dp = _loop_terms(prob, v, w, None, lib)
    ar, ai = _cmul(ncr, nci, Np)  # Nc Np
    br, bi = _cmul(dcr, dci, Dp)  # Dc Dp

    def mag2(r, i):
        return r * r + i * i

    chi = mag2(br + ar, bi + ai)  # |Dc Dp + Nc Np|²
    st = mag2(br - ar, bi - ai) / chi
    gnr, gni = _cmul(ncr, nci, Dp)
    gn = mag2(gnr, gni) / chi
    sens = mag2(br, bi) / chi
    gd = sens * (np.abs(Np) ** 2 / np.abs(Dp) ** 2) if lib is np else sens * ca.DM(np.abs(Np) ** 2 / np.abs(Dp) ** 2)
    return st, gn, sens, gd


def _z_plane(prob: _Problem, v: dict, w: np.ndarray, lib):
    """Re, Im of ``Z = S − T = (Dc Dp − Nc Np)/(Dc Dp + Nc Np)`` on ``w`` (CasADi vectors or numpy arrays)."""
    ncr, nci, dcr, dci, Np, Dp = _loop_terms(prob, v, w, None, lib)
    ar, ai = _cmul(ncr, nci, Np)  # N = Nc Np
    br, bi = _cmul(dcr, dci, Dp)  # D = Dc Dp
    chi = (br + ar) * (br + ar) + (bi + ai) * (bi + ai)
    # (D − N)·conj(D + N) = |D|² − |N|² + 2j (Re N Im D − Im N Re D)
    return (br * br + bi * bi - ar * ar - ai * ai) / chi, 2 * (ar * bi - ai * br) / chi


@cache
def _margin_grid_cached(lo: float, hi: float, n: int, modes: tuple[float, ...]) -> np.ndarray:
    base = np.logspace(math.log10(lo), math.log10(hi), n)
    band = np.logspace(math.log10(max(lo, 30.0)), math.log10(min(hi, 1000.0)), 2 * n // 3)
    base = np.union1d(base, band)
    clusters = [m * (1 + np.linspace(-0.12, 0.12, 121)) for m in modes if m > 0]
    w = np.union1d(base, np.concatenate(clusters)) if clusters else base
    return w[(w >= lo) & (w <= hi)]


def margin_grid(spec: TuneSpec, plant: Plant) -> np.ndarray:
    """The GM/PM ray constraints' grid: ``3·n_grid`` log points over :meth:`TuneSpec.grid`'s range, ``2·n_grid``
    more over the crossover band 30–1000 rad/s and 121 points within ±12 % of each plant mode and antiresonance
    (where the Nyquist curve moves fastest). On the hand tuning the restriction (κ = 0.3) then costs <= 0.3 dB
    of stable-gain range and <= 0.3 deg of phase margin (tests/test_tune.py)."""
    g = spec.grid()
    m = plant.modes()
    return _margin_grid_cached(float(g[0]), float(g[-1]), 3 * int(spec.n_grid),
                               tuple(float(x) for x in (*m.frequencies, *m.antiresonances)))


def _ray_gap(name: str, zr, zi, c, kappa: float, lib):
    """``dist²(Z_i, ray_c) − κ (L_{i−1}² + L_i²)`` per grid point (>= 0 required); ``c`` float or CasADi."""
    fmax = ca.fmax if lib is ca else np.maximum
    absf = ca.fabs if lib is ca else np.abs
    if name == "gm_upper":  # ray Re Z >= c on the real axis
        d2 = zi * zi + fmax(0, c - zr) ** 2
    elif name == "gm_lower":  # ray Re Z <= −c
        d2 = zi * zi + fmax(0, zr + c) ** 2
    else:  # pm: rays |Im Z| >= c on the imaginary axis
        d2 = zr * zr + fmax(0, c - absf(zi)) ** 2
    if not kappa:
        return d2
    n = zr.shape[0]
    if lib is ca:
        dr, di = zr[1:] - zr[: n - 1], zi[1:] - zi[: n - 1]
        L2 = dr * dr + di * di
        z = ca.DM.zeros(1, 1)
        return d2 - kappa * (ca.vertcat(z, L2) + ca.vertcat(L2, z))
    L2 = np.diff(zr) ** 2 + np.diff(zi) ** 2
    return d2 - kappa * (np.concatenate([[0.0], L2]) + np.concatenate([L2, [0.0]]))


def _char_poly(prob: _Problem, v: dict) -> list:
    num, den = prob.gc_coeffs(v)
    return _poly_add(_poly_mul(list(den), prob.dp_), _poly_mul(list(num), prob.np_))


def _objective_grids(spec: TuneSpec) -> dict[str, np.ndarray]:
    return {
        "ref": np.linspace(0.9 * spec.w_ref, 1.1 * spec.w_ref, 21),
        "d": np.array([spec.w_d]),
        "lf": np.logspace(math.log10(spec.w_lf / 10), math.log10(spec.w_lf), 11),
    }


ISE_DT = 2.5e-4
"""RK4 step of the ISE objective [s]."""
ISE_DOUBLINGS = 14
"""The ISE horizon is ``2**ISE_DOUBLINGS`` RK4 steps (4.1 s)."""
ISE_AMPLITUDE = 0.5
"""Reference amplitude of the ISE objective [rad] (the paper's)."""


@cache
def _ise_function(structure: ObserverStructure, plant: Plant, w_ref: float) -> ca.Function:
    """ISE ∫_0^T e² dt of the continuous linear closed loop for ``r = A sin(ω_ref t)`` from rest, as a CasADi
    function of (ω_c, ω_o, ω_r…, b_0).

    The loop with the reference's exosystem is autonomous, ``z' = M z``, ``e = h z``. One RK4 step is the
    matrix ``Φ = Σ_{k<=4} (M dt)^k/k!``; the rectangle sum ``Σ_k (h Φ^k z_0)² dt`` over ``2^m`` steps is built
    by doubling (``Q ← Q + Φᵀ Q Φ``, ``Φ ← Φ²``), so the graph has m matrix products, not 16384 steps, and
    IPOPT gets its exact gradient. The controller states are scaled by ``ω_o^(1−i)`` (Theorem 1) so that the
    matrix entries stay within a few decades.
    """
    Ac, Bc, Cc, Dc = controller_state_space_symbolic(structure, structure.gains())
    N = structure.order
    args = (omega_c, omega_o, *structure.omega_r, b_0)
    f = sp.lambdify(args, list(Ac) + list(Bc) + list(Cc) + [Dc], modules=[{"sqrt": ca.sqrt}])
    sym = [ca.SX.sym(str(a)) for a in args]
    ent = [ca.SX(e) if not isinstance(e, ca.SX) else e for e in f(*sym)]
    A_c = ca.reshape(ca.vertcat(*ent[: N * N]), N, N).T
    B_c = ca.vertcat(*ent[N * N: N * N + N])
    C_c = ca.horzcat(*ent[N * N + N: N * N + 2 * N])
    D_c = ent[-1]
    scale = ca.vertcat(*[sym[1] ** (-i) for i in range(N)])  # x̃ = T x, T = diag(ω_o^(−i))
    A_c = (scale @ (1 / scale).T) * A_c  # T A T⁻¹ elementwise: A_ij · t_i / t_j
    B_c = scale * B_c
    C_c = C_c * (1 / scale).T
    Ap, Bp, Cp = plant.matrices()
    Cp = Cp.reshape(1, -1)
    n_p = Ap.shape[0]
    W = np.array([[0.0, w_ref], [-w_ref, 0.0]])
    ra = np.zeros((1, 2))
    ra[0, 0] = ISE_AMPLITUDE
    M = ca.vertcat(
        ca.horzcat(Ap - Bp @ Cp * D_c, Bp @ C_c, Bp @ ra * D_c),
        ca.horzcat(-B_c @ Cp, A_c, B_c @ ra),
        ca.horzcat(ca.DM.zeros(2, n_p + N), W),
    )
    h = ca.horzcat(-Cp, ca.DM.zeros(1, N), ra)
    n = n_p + N + 2
    X = M * ISE_DT
    X2 = X @ X
    Phi = ca.DM.eye(n) + X + X2 / 2 + X2 @ X / 6 + X2 @ X2 / 24
    Q = h.T @ h * ISE_DT
    for _ in range(ISE_DOUBLINGS):
        Q = Q + Phi.T @ Q @ Phi
        Phi = Phi @ Phi
    z0 = np.zeros(n)
    z0[-1] = 1.0  # w = (sin, cos)(ω t) at t = 0
    return ca.Function("ise", sym, [ca.bilin(Q, z0, z0)])


def ise(design: Design, w_ref: float = PAPER_WR) -> float:
    """The ISE objective's value for ``design`` (closed-form gains): ∫_0^T e² dt [rad² s], T = 4.1 s."""
    if design.poles is not None:
        raise InputError("design.poles must be None for ise (closed-form gains)")
    fn = _ise_function(design.observer, design.plant, float(w_ref))
    return float(fn(design.wc, design.wo, *design.wr, design.b0))


def _objective_terms(prob: _Problem, v: dict, lib) -> dict:
    if prob.spec.objective == "ise":
        fn = _ise_function(prob.structure, prob.base.plant, float(prob.spec.w_ref))
        wr = (v["wr"],) if prob.structure.n_resonances == 1 else tuple(prob.base.wr)
        val = fn(v["wc"], v["wo"], *wr, v["b0"])
        return {"ise": val if lib is ca else float(val)}
    g = _objective_grids(prob.spec)
    mean = (lambda x: ca.sum1(x) / x.shape[0]) if lib is ca else np.mean
    _, _, s_ref, _ = _quantities(prob, v, g["ref"], lib)
    _, _, _, gd = _quantities(prob, v, g["d"], lib)
    _, _, s_lf, _ = _quantities(prob, v, g["lf"], lib)
    terms = {"ref": mean(s_ref), "d": gd[0] if lib is ca else float(gd[0]), "lf": mean(s_lf)}
    if prob.spec.objective == "tracking":
        return {"ref": terms["ref"]}
    return terms


def _noise_weights(spec: TuneSpec, w: np.ndarray) -> np.ndarray:
    """Trapezoid weights for σ_u² = σ² (Ts/π) ∫_0^{π/Ts} |Gn|² dω on the grid ``w``."""
    ts = spec.ts or 1e-3
    wq = np.concatenate([[0.0], w[w <= math.pi / ts]])
    tw = np.zeros(len(wq))
    dw = np.diff(wq)
    tw[:-1] += dw / 2
    tw[1:] += dw / 2
    out = np.zeros(len(w))
    out[: len(wq) - 1] = tw[1:]  # |Gn(0)| = 0 is not assumed: the ω = 0 share goes to the first point
    out[0] += tw[0]
    return out * ts / math.pi


def evaluate(design: Design, spec: TuneSpec, n_dense: int = 20000) -> Evaluation:
    """The spec's metrics for ``design`` on a dense grid (numpy; same formulas as the NLP, independent grid).

    The formulas are those of the closed-form gains (all observer poles at −ω_o); a design with explicit
    ``poles`` is rejected (use :func:`constraint_values`, which is numeric)."""
    if design.poles is not None:
        raise InputError("design.poles must be None for evaluate (closed-form gains); use constraint_values")
    prob = _Problem(spec.replace(free=("wo",)), design)
    v = prob.values([math.log(design.wo)])
    w = np.logspace(math.log10(spec.grid()[0]), math.log10(spec.grid()[-1]), n_dense)
    st, gn, _, _ = _quantities(prob, v, w, np)
    dm = 2.0 / math.sqrt(float(np.max(st)))
    hi = w >= (spec.noise_corner if spec.noise_corner is not None else math.inf)
    ng = 10 * math.log10(float(np.max(gn[hi]))) if np.any(hi) else -math.inf
    rms = None
    if spec.noise_std is not None:
        rms = spec.noise_std * math.sqrt(float(np.sum(_noise_weights(spec, w) * gn)))
    roots = np.roots(np.array(_char_poly(prob, v), float))
    terms = _objective_terms(prob, v, np)
    return Evaluation(disk_margin=dm, noise_gain_db=ng, noise_rms=rms, decay=float(-np.max(roots.real)),
                      objective=float(sum(terms.values())), terms={k: float(x) for k, x in terms.items()})


# -- the NLP ---------------------------------------------------------------------------------------------------
@dataclass
class _Nlp:
    solver: object
    lbg: np.ndarray
    ubg: np.ndarray
    groups: list  # (name, slice) of g
    lbx: np.ndarray
    ubx: np.ndarray
    gfun: object
    ffun: object


NLP_CACHE_SIZE = 16
"""NLPs kept by :func:`_build_nlp` (building one costs 0.5–5 s; the same problem recurs across calls)."""
_NLP_CACHE: dict[tuple, _Nlp] = {}


def _build_nlp(prob: _Problem, w: np.ndarray, norm: dict, *, drop: str | None = None,
               maximise: str | None = None, verbose: bool = False, targets: dict | None = None) -> _Nlp:
    """The NLP in log-variables; ``drop`` leaves one constraint group out, ``maximise`` makes its value the
    objective (used for the infeasibility report).

    Built NLPs are kept (at most :data:`NLP_CACHE_SIZE`, the oldest dropped first) under everything they depend
    on: the spec, the start design, the grid, the normalisation, ``drop``, ``maximise`` and the targets. An IPOPT
    solve keeps no state between calls, so a kept NLP gives the same solutions as a new one."""
    key = (prob.spec, prob.base, np.asarray(w, float).tobytes(), tuple(sorted(norm.items())), drop, maximise,
           verbose, None if targets is None else tuple(sorted(targets.items())))
    nlp = _NLP_CACHE.get(key)
    if nlp is None:
        nlp = _make_nlp(prob, w, norm, drop=drop, maximise=maximise, verbose=verbose, targets=targets)
        while len(_NLP_CACHE) >= NLP_CACHE_SIZE:
            del _NLP_CACHE[next(iter(_NLP_CACHE))]
        _NLP_CACHE[key] = nlp
    return nlp


def _make_nlp(prob: _Problem, w: np.ndarray, norm: dict, *, drop: str | None = None,
              maximise: str | None = None, verbose: bool = False, targets: dict | None = None) -> _Nlp:
    """Build the NLP of :func:`_build_nlp` (uncached)."""
    spec = prob.spec
    nx = len(prob.free)
    x = ca.SX.sym("x", nx)
    v = prob.values(x)
    st, gn, _, _ = _quantities(prob, v, w, ca)
    g, lbg, ubg, groups = [], [], [], []

    def add(name, expr, lo, hi):
        n0 = sum(int(e.numel()) for e in g)
        g.append(expr)
        lbg.extend([lo] * int(expr.numel()))
        ubg.extend([hi] * int(expr.numel()))
        groups.append((name, slice(n0, n0 + int(expr.numel()))))

    req = spec.required_disk_margin()
    targets = targets or {}
    if req is not None and targets.get("alpha") is not None:
        req = (targets["alpha"], req[1])
    noise_db = targets.get("noise_db", spec.max_noise_gain_db)
    decay = targets.get("decay", spec.min_decay)
    values = {}
    if req is not None:
        # log10 |S − T| <= log10(2/α)  ⇔  α_grid := 2/|S − T| >= α
        lg = 0.5 * ca.log10(st)
        values["disk_margin"] = (lg, "max", math.log10(2 / req[0]))
    if spec.noise_gain_on():
        hi = w >= spec.noise_corner
        if np.any(hi):
            values["noise_gain"] = (10 * ca.log10(gn[np.flatnonzero(hi).tolist()]), "max", noise_db)
    if spec.noise_rms_on():
        wts = _noise_weights(spec, w)
        var = ca.dot(ca.DM(wts), gn) * spec.noise_std**2
        values["noise_rms"] = (0.5 * ca.log10(var), "max", math.log10(targets.get("noise_rms", spec.max_noise_rms)))
    rays = {n: c for n, c in _ray_starts({"gm_upper": targets.get("gm_upper", spec.min_gm_db),
                                          "gm_lower": targets.get("gm_lower", spec.max_gm_lower_db),
                                          "pm": targets.get("pm", spec.min_pm_deg)}).items()}
    kappa = targets.get("kappa", RAY_KAPPA)
    if rays or maximise in RAY_NAMES:
        wm = margin_grid(spec, prob.base.plant)
        zr, zi = _z_plane(prob, v, wm, ca)
    for name, c in rays.items():
        values[name] = (_ray_gap(name, zr, zi, c, kappa, ca), "min", 0.0)
    cp = _char_poly(prob, v)
    deg = len(cp) - 1

    def routh(sigma):
        M = _shift_scale_matrix(deg, sigma, 50.0)
        q = ca.mtimes(M if isinstance(M, ca.SX) else ca.DM(M), ca.vertcat(*cp))
        q = q / q[0]
        return ca.vertcat(*_routh_first_column([q[i] for i in range(deg + 1)])[1:])

    # nominal stability is always imposed: as the decay margin, or (min_decay None) as a margin of 0
    if spec.min_decay is not None:
        values["decay"] = (routh(decay), "min", 0.0)
    else:
        values["stability"] = (routh(0.0), "min", 0.0)

    for name, (expr, kind, bound) in values.items():
        if name == drop:
            continue
        if kind == "max":
            add(name, expr, -ca.inf, bound)
        else:
            add(name, expr, bound if name not in ("decay", "stability") else 1e-12, ca.inf)
    terms = _objective_terms(prob, v, ca)
    f = sum(terms[k] / norm[k] for k in terms)
    t_bounds = (-1e6, 1e6)
    if maximise in RAY_NAMES:  # the smallest ray start c that Z can avoid: the largest GM or PM
        t = ca.SX.sym("t")
        x = ca.vertcat(x, t)
        add("slack", _ray_gap(maximise, zr, zi, t, kappa, ca), 0.0, ca.inf)
        f = t
        t_bounds = (1e-3, 1e3) if maximise == "pm" else (1.0 + 1e-9, 1e3)
    elif maximise == "decay":  # the largest shift σ with every root left of −σ: the best decay itself
        t = ca.SX.sym("t")
        x = ca.vertcat(x, t)
        add("slack", routh(t), 1e-12, ca.inf)
        f = -t
        t_bounds = (0.0, 1e4)  # σ >= 0: the loop stays stable (the other constraints mean nothing otherwise)
    elif maximise is not None:
        expr, kind, bound = values[maximise]
        t = ca.SX.sym("t")
        x = ca.vertcat(x, t)
        add("slack", (expr - t) if kind == "max" else (expr - t), -ca.inf if kind == "max" else 0.0,
            0.0 if kind == "max" else ca.inf)
        f = t if kind == "max" else -t
    G = ca.vertcat(*g)
    opts = {"ipopt.print_level": 5 if verbose else 0, "ipopt.sb": "yes", "print_time": False, "ipopt.max_iter": 300,
            "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-6}
    if spec.objective == "ise":  # the doubling graph's exact Hessian costs more than it saves
        opts["ipopt.hessian_approximation"] = "limited-memory"
    solver = ca.nlpsol("tune", "ipopt", {"x": x, "f": f, "g": G}, opts)
    lbx, ubx = prob.bounds()
    if maximise is not None:
        lbx, ubx = np.append(lbx, t_bounds[0]), np.append(ubx, t_bounds[1])
    return _Nlp(solver=solver, lbg=np.array(lbg), ubg=np.array(ubg), groups=groups, lbx=lbx, ubx=ubx,
                gfun=ca.Function("g", [x], [G]), ffun=ca.Function("f", [x], [f]))


def _starts(prob: _Problem, n: int) -> list[np.ndarray]:
    lo, hi = prob.bounds()
    base = []
    for name in prob.free:
        b = prob.base
        val = {"wo": b.wo, "wr": b.wr[0] if b.wr else 1.0, "wc": b.wc, "b0": b.b0}[name]
        base.append(math.log(val))
    out = [np.clip(np.array(base), lo, hi)]
    rng = np.random.default_rng(0)
    for i in range(1, n):
        frac = (i - 0.5) / (n - 1)
        x = lo + (hi - lo) * np.where(np.arange(len(lo)) == 0, frac, rng.uniform(0.2, 0.8, len(lo)))
        out.append(x)
    return out


def _feasible(nlp: _Nlp, x: np.ndarray, tol: float = 1e-6) -> bool:
    gv = np.asarray(nlp.gfun(x)).ravel()
    if not np.all(np.isfinite(gv)):
        return False
    return bool(np.all(gv >= nlp.lbg - tol) and np.all(gv <= nlp.ubg + tol))


def _sampled_loop(design: Design, ts: float):
    dd = design.discretize(ts)
    gp = control.c2d(_plant_ss(design.plant), ts, "zoh")
    return dd.controller_ss(), gp


def _closed_loop_decay(design: Design, spec: TuneSpec, gc: control.StateSpace | None = None,
                       gp: control.StateSpace | None = None) -> float:
    """Decay rate [1/s] of the slowest closed-loop pole: ``−max Re λ`` (continuous) or ``−log max|z| / Ts``
    (sampled loop when ``spec.ts``), from the eigenvalues of the python-control closed loop."""
    if gc is None or gp is None:
        gc, gp = _sampled_loop(design, spec.ts) if spec.ts else (design.controller_ss(), _plant_ss(design.plant))
    eig = np.linalg.eigvals(control.feedback(gc * gp, 1).A)
    return -math.log(float(np.max(np.abs(eig)))) / spec.ts if spec.ts else -float(np.max(eig.real))


def constraint_values(design: Design, spec: TuneSpec, margins_result: MarginResult | None = None,
                      tol_active: float = 0.02) -> tuple[ConstraintValue, ...]:
    """Every constraint of ``spec`` evaluated for ``design`` by paths independent of the NLP.

    Margins come from the exact margin finder (all crossings; the sampled loop when ``spec.ts``); the noise
    gain, noise RMS and pole decay from python-control state-space models of the closed loop (discrete ones,
    ZOH plant and discrete controller, when ``spec.ts``; the RMS then from the discrete Lyapunov equation).

    Parameters
    ----------
    design : Design
        The design to check (the controller is discretised at ``spec.ts`` when given).
    spec : TuneSpec
        The constraints.
    margins_result : MarginResult, optional
        The margin finder's result for ``design`` at ``spec.ts`` (computed when omitted).
    tol_active : float
        A constraint is *active* when its value is within this relative distance of its bound.

    Returns
    -------
    tuple of ConstraintValue
        One per constraint of the spec, in the order disk margin, GM/PM, noise, decay, ω_o·Ts.
    """
    from .frequency import margins as exact_margins

    m = margins_result if margins_result is not None else exact_margins(design, ts=spec.ts)
    out = []

    def add(name, bound, value, kind):
        value = math.nan if value is None else float(value)
        rel = abs(value - bound) / max(abs(bound), 1e-12)
        out.append(ConstraintValue(name, float(bound), value, kind, bool(rel < tol_active)))

    if spec.ts:
        gc, gp = _sampled_loop(design, spec.ts)
        w_hi = math.pi / spec.ts
    else:
        gc, gp = design.controller_ss(), _plant_ss(design.plant)
        w_hi = float(spec.grid()[-1])
    gn = control.feedback(gc, gp)  # sensor noise → torque: Gc/(1 + Gc Gp)
    decay = _closed_loop_decay(design, spec, gc, gp)

    if spec.min_disk_margin is not None:
        add("disk_margin", spec.min_disk_margin, m.disk_margin if m.stable else 0.0, "min")
    if spec.min_gm_db is not None:
        add("gm_upper", spec.min_gm_db, _verified_margin("gm_upper", m), "min")
    if spec.max_gm_lower_db is not None:
        add("gm_lower", spec.max_gm_lower_db, _verified_margin("gm_lower", m), "max")
    if spec.min_pm_deg is not None:
        add("pm", spec.min_pm_deg, _verified_margin("pm", m), "min")
    if spec.noise_gain_on():
        peak = _peak_abs(gn, spec.noise_corner, w_hi, spec.ts) if spec.noise_corner < w_hi else 0.0
        add("noise_gain", spec.max_noise_gain_db, 20 * math.log10(peak) if peak > 0 else -math.inf, "max")
    if spec.noise_rms_on():
        if spec.ts:
            P = scipy.linalg.solve_discrete_lyapunov(gn.A, gn.B @ gn.B.T)
            var = float((gn.C @ P @ gn.C.T + gn.D @ gn.D.T)[0, 0])
            add("noise_rms", spec.max_noise_rms, spec.noise_std * math.sqrt(var), "max")
        else:
            add("noise_rms", spec.max_noise_rms, evaluate(design, spec).noise_rms, "max")
    if spec.min_decay is not None:
        add("decay", spec.min_decay, decay, "min")
    if spec.ts and spec.max_wo_ts is not None:
        add("wo_ts", spec.max_wo_ts, design.wo * spec.ts, "max")
    return tuple(out)


_CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""IPOPT return statuses that count as a converged solve (anything else is "unknown")."""
ANALYSIS_POINTS = 64
"""Size of the deterministic start set of the infeasibility analysis: a full grid over the free parameters' log
box with ``max(3, round(ANALYSIS_POINTS ** (1/n_free)))`` cell centres per axis (plus the start design)."""
ANALYSIS_GRID_STARTS = 3
"""Drop-one solves started from the deterministic set: its best points for the dropped constraint among those
that meet all the others."""


def _violation(nlp: _Nlp, gv: np.ndarray, skip: str | None = None) -> float:
    """Sum over the constraint groups (except ``skip``) of each group's largest violation (inf if not finite)."""
    if not np.all(np.isfinite(gv)):
        return math.inf
    tot = 0.0
    for name, sl in nlp.groups:
        if name != skip:
            v = gv[sl]
            tot += float(np.max(np.maximum(nlp.lbg[sl] - v, v - nlp.ubg[sl]), initial=0.0))
    return tot


def _analysis_points(prob: _Problem) -> list[np.ndarray]:
    """The analysis's deterministic start set (independent of ``n_starts``): the start design, then a full grid
    of cell centres over the free parameters' log box (:data:`ANALYSIS_POINTS`)."""
    lo, hi = prob.bounds()
    k = max(3, round(ANALYSIS_POINTS ** (1 / len(lo))))
    axes = [lo[i] + (hi[i] - lo[i]) * (np.arange(k) + 0.5) / k for i in range(len(lo))]
    return [_starts(prob, 1)[0], *(np.array(p) for p in itertools.product(*axes))]


def _slack_value(nlp: _Nlp, group: str, x: np.ndarray) -> tuple[float | None, float]:
    """For a drop-one NLP at ``x``: the best value ``t`` of the dropped constraint's variable for which the slack
    constraint holds (None: none within its bounds), slightly backed off into the interior, and the violation of
    the remaining constraints (which do not depend on ``t``)."""
    sl = dict(nlp.groups)["slack"]
    lo_t, hi_t = float(nlp.lbx[-1]), float(nlp.ubx[-1])

    def g(t: float) -> np.ndarray:
        return np.asarray(nlp.gfun(np.append(x, t))).ravel()

    if group in RAY_NAMES or group == "decay":  # feasible for t <= t* (decay) or c >= c* (rays): bisection
        def ok(gv):
            return bool(np.all(np.isfinite(gv[sl])) and np.all(gv[sl] >= nlp.lbg[sl]))

        good, bad = (lo_t, hi_t) if group == "decay" else (hi_t, lo_t)
        g0 = g(good)
        viol = _violation(nlp, g0, skip="slack")
        if not ok(g0):
            return None, viol
        if ok(g(bad)):
            return bad, viol
        for _ in range(40):
            mid = 0.5 * (good + bad)
            if ok(g(mid)):
                good = mid
            else:
                bad = mid
        back = 1e-3 * (1 + abs(good))
        return (max(good - back, lo_t) if group == "decay" else min(good + back, hi_t)), viol
    gv = g(0.0)  # "max" kinds: the slack is value − t <= 0
    viol = _violation(nlp, gv, skip="slack")
    t = float(np.max(gv[sl])) if np.all(np.isfinite(gv[sl])) else math.nan
    if not (math.isfinite(t) and t <= hi_t):
        return None, viol
    return max(t + 1e-6 * (1 + abs(t)), lo_t), viol


def _drop_one(prob: _Problem, w: np.ndarray, norm: dict, targets: dict, group: str, seeds: list[np.ndarray],
              grid: list[np.ndarray]) -> tuple[tuple[float, np.ndarray] | None, list[str]]:
    """Drop ``group`` and push it as far as the other constraints allow.

    Starts: the ``seeds`` (the main solve's least-infeasible point, the other drop-one optima) and the best
    :data:`ANALYSIS_GRID_STARTS` points of ``grid`` for the dropped constraint, each only if it meets every other
    constraint; when none does, the grid point nearest to meeting them. A solve counts only if IPOPT converged to
    a point that meets the others.

    Returns
    -------
    tuple
        ``((t, x), statuses)``: the best converged value of the NLP's variable ``t`` and its parameters, or None
        when no solve converged to such a point; the IPOPT statuses of the solves.
    """
    nlp = _build_nlp(prob, w, norm, drop=group, maximise=group, targets=targets)
    sign = -1.0 if group == "decay" else 1.0  # decay: t is maximised; the others: t minimised
    starts: list[tuple[np.ndarray, float]] = []

    def known(x):
        return any(float(np.max(np.abs(x - y))) < 1e-6 for y, _ in starts)

    for x in seeds:
        t, viol = _slack_value(nlp, group, x)
        if t is not None and viol <= 1e-6 and not known(x):
            starts.append((x, t))
    ranked, fallback = [], []
    for i, x in enumerate(grid):
        t, viol = _slack_value(nlp, group, x)
        if t is not None and viol <= 1e-6:
            ranked.append((sign * t, i, x, t))
        else:
            lenient = float(nlp.lbx[-1] if group == "decay" else nlp.ubx[-1]) if t is None else t
            fallback.append((viol, i, x, lenient))
    if ranked or starts:
        pool, limit = sorted(ranked, key=lambda r: r[:2]), ANALYSIS_GRID_STARTS
    else:  # no known point meets the others: one solve from the grid point nearest to meeting them
        pool, limit = sorted(fallback, key=lambda r: r[:2]), 1
    n_grid_starts = 0
    for _, _, x, t in pool:
        if n_grid_starts == limit:
            break
        if not known(x):
            starts.append((x, t))
            n_grid_starts += 1
    best: tuple[float, np.ndarray] | None = None
    statuses = []
    for x0, t0 in starts:
        sol = nlp.solver(x0=np.append(x0, t0), lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
        status = str(nlp.solver.stats().get("return_status"))
        statuses.append(status)
        xs = np.asarray(sol["x"]).ravel()
        if status not in _CONVERGED or not _feasible(nlp, xs, 1e-5):
            continue  # unknown: neither evidence of a conflict nor of the best value
        if best is None or sign * xs[-1] < sign * best[0]:
            best = (float(xs[-1]), xs[:-1])
    return best, statuses


def _infeasibility(prob: _Problem, w: np.ndarray, norm: dict, main_best: np.ndarray | None, targets: dict,
                   main: _Nlp, say: Callable[[str], None] | None = None) -> InfeasibleSpec | list[np.ndarray]:
    """Find the binding constraint: for each one, the best value reachable with the others imposed.

    Each constraint in turn is dropped and pushed as far as the others allow (:func:`_drop_one`), from points that
    meet the others: the main solve's least-infeasible point ``main_best``, the optima of the drop-one solves
    before it, and a deterministic set (:func:`_analysis_points`), so the result does not depend on ``n_starts``.
    A solve that does not converge to a point meeting the others is "unknown", never evidence that they conflict;
    a constraint is named only when a converged solve shows it cannot reach its bound. A GM/PM constraint is
    maximised on its grid restriction; the best design found is then rechecked by the exact margin finder and that
    value is the one reported (and compared with the bound).

    Returns
    -------
    InfeasibleSpec or list of ndarray
        The report, or the drop-one optima that meet every constraint of ``main`` (the main solve missed them).
    """
    from .frequency import margins as exact_margins

    say = say or (lambda _msg: None)
    spec = prob.spec
    groups = [g for g, on in (("disk_margin", spec.min_disk_margin is not None),
                              ("gm_upper", spec.min_gm_db is not None),
                              ("gm_lower", spec.max_gm_lower_db is not None),
                              ("pm", spec.min_pm_deg is not None),
                              ("noise_gain", spec.noise_gain_on()),
                              ("noise_rms", spec.noise_rms_on()),
                              ("decay", spec.min_decay is not None)) if on]
    grid = _analysis_points(prob)
    optima: list[np.ndarray] = []
    feasible: list[np.ndarray] = []
    failing = []  # (relative shortfall, exception)
    unknown = []
    for group in groups:
        seeds = ([main_best] if main_best is not None else []) + optima
        res, statuses = _drop_one(prob, w, norm, targets, group, seeds, grid)
        if res is None:
            say(f"{group} dropped: no converged solve meets the others ({', '.join(statuses) or 'no start'})")
            unknown.append(group)
            continue
        best, best_x = res
        optima.append(best_x)
        if _feasible(main, best_x):
            feasible.append(best_x)
            continue
        bound = _bound(spec, group)
        if group == "disk_margin":
            reach = 2 / 10**best
            short = (bound - reach) / bound
        elif group in RAY_NAMES:  # the exact value of the best design found (at least the restriction's)
            reach = _verified_margin(group, exact_margins(prob.design(best_x), ts=spec.ts))
            if not math.isfinite(reach):
                reach = ray_value(group, best)
            short = (bound - reach) / bound if group != "gm_lower" else (reach - bound) / -bound
        elif group == "noise_gain":
            reach = best
            short = 10 ** ((best - bound) / 20) - 1
        elif group == "noise_rms":
            reach = 10**best
            short = reach / bound - 1
        else:  # decay: the slowest closed-loop pole of the best design, by the verification path
            reach = _closed_loop_decay(prob.design(best_x), spec)
            short = (bound - reach) / bound
        say(f"{group} dropped: best reachable {reach:.4g}{_UNITS[group]} (bound {bound:g})")
        if short > 1e-6:
            failing.append((short, _infeasible_message(group, spec, reach, prob, prob.design(best_x))))
    if feasible:
        return feasible
    if failing:
        # the binding constraint: the one furthest (relatively) from its bound with the others imposed
        failing.sort(key=lambda p: -p[0])
        exc = failing[0][1]
        others = [f[1].constraint for f in failing[1:]]
        if others:
            exc.args = (exc.args[0] + f"; also not reachable with the others imposed: {', '.join(others)}",)
        if unknown:
            exc.args = (exc.args[0] + f" (analysis inconclusive for {', '.join(unknown)})",)
        return exc
    free = ",".join(prob.free)
    return InfeasibleSpec("unknown", math.nan, math.nan,
                          f"infeasible: no design found over free {free} that meets every constraint, and no single "
                          f"one is shown to be binding (with each of {', '.join(groups)} dropped in turn, no solve "
                          "converged to a design meeting the others); relax several constraints or widen the ranges")


def _bound(spec: TuneSpec, name: str) -> float:
    return float({"disk_margin": spec.min_disk_margin, "gm_upper": spec.min_gm_db, "gm_lower": spec.max_gm_lower_db,
                  "pm": spec.min_pm_deg, "noise_gain": spec.max_noise_gain_db, "noise_rms": spec.max_noise_rms,
                  "decay": spec.min_decay}[name])


def _verified_margin(name: str, m) -> float:
    """The verified value of a GM/PM constraint from a margin-finder result (see the module docstring):
    +GM the smaller of the paper's +GM and the stable-gain range's upper end, −GM the larger of −GM and the
    lower end, PM the margin finder's PM (nan when the loop is unstable)."""
    if not m.stable or m.pm_deg is None and name == "pm":
        return math.nan
    lo, hi = m.gain_interval_db
    if name == "gm_upper":
        return min(hi, m.gm_upper_db if m.gm_upper_db is not None else math.inf)
    if name == "gm_lower":
        return max(lo, m.gm_lower_db if m.gm_lower_db is not None else -math.inf)
    return m.pm_deg


_UNITS = {"disk_margin": "", "gm_upper": " dB", "gm_lower": " dB", "pm": " deg", "noise_gain": " dB",
          "noise_rms": " N m", "decay": " 1/s"}


def _infeasible_message(name: str, spec: TuneSpec, reach: float | None, prob: _Problem,
                        design: Design | None = None) -> InfeasibleSpec:
    bound = _bound(spec, name)
    best = math.nan if reach is None else reach
    unit = _UNITS[name]
    free = ",".join(prob.free)
    reach_txt = "no design with the other constraints met" if reach is None else f"best reachable {best:.4g}{unit}"
    msg = (f"infeasible: constraint {name} (bound {bound:g}{unit}) cannot be met over free {free} "
           f"with the other constraints imposed; {reach_txt}")
    if name in RAY_NAMES and reach is not None:
        what = {"gm_upper": "stable-gain range upper end", "gm_lower": "stable-gain range lower end",
                "pm": "smallest phase margin"}[name]
        msg += f" ({what}, by the margin finder)"
    if name == "decay" and reach is not None:
        msg += " (slowest closed-loop pole of the best design" + (", sampled loop)" if spec.ts else ")")
    return InfeasibleSpec(name, bound, float(best), msg, design)


def tune(spec: TuneSpec | None = None, design: Design | None = None, *, n_starts: int = 4,
         verify_result: bool = True, progress: Callable[[str], None] | None = None,
         max_refine: int = 3) -> TuneResult:
    """Tune ``design`` (default: the paper's hand tuning, which is also the baseline) under ``spec``.

    Parameters
    ----------
    spec : TuneSpec, optional
        Constraints, objective and settings (default :class:`TuneSpec()`).
    design : Design, optional
        Start and fixed values of the parameters that are not free; the baseline the result is compared to.
    n_starts : int
        Multi-start runs, an integer in [1, 64] (the first from ``design``, the others spread over the ω_o range).
        The infeasibility analysis does not depend on it beyond its first start (see :func:`_infeasibility`).
    verify_result : bool
        Recheck every constraint with the exact margin finder and dense grids (raises
        :class:`VerificationError` if one fails).
    progress : callable, optional
        Called with one line per start and stage.
    max_refine : int
        Grid refinements: the dense-grid worst frequencies are added to the NLP grid and the NLP is solved again.

    Raises
    ------
    InfeasibleSpec
        No design meets the spec (names the binding constraint and its best reachable value).
    VerificationError
        The result fails a recheck.
    """
    spec = spec or TuneSpec()
    base = design or Design()
    n_starts = int(_limit("n_starts", n_starts, "n_starts"))
    say = progress or (lambda _msg: None)
    prob = _Problem(spec, base)
    t0 = time.perf_counter()
    norm = evaluate(base, spec).terms
    w = spec.grid()
    starts = _starts(prob, n_starts)
    req = spec.required_disk_margin()
    targets = {"alpha": req[0] if req else None, "noise_db": spec.max_noise_gain_db, "decay": spec.min_decay,
               "noise_rms": spec.max_noise_rms, "gm_upper": spec.min_gm_db, "gm_lower": spec.max_gm_lower_db,
               "pm": spec.min_pm_deg, "kappa": RAY_KAPPA}
    history: list[dict] = []
    for _refine in range(max_refine + 1):
        nlp = _build_nlp(prob, w, norm, targets=targets)
        best_x, best_f = None, math.inf
        least: tuple[float, np.ndarray] | None = None  # the least-infeasible point (the analysis's first start)
        for i, x0 in enumerate(starts):
            sol = nlp.solver(x0=x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
            xs = np.asarray(sol["x"]).ravel()
            f = float(sol["f"])
            ok = _feasible(nlp, xs)
            viol = _violation(nlp, np.asarray(nlp.gfun(xs)).ravel())
            if least is None or viol < least[0]:
                least = (viol, xs)
            stats = nlp.solver.stats()
            history.append({"start": i, "x": [math.exp(a) for a in xs], "objective": f, "feasible": ok,
                            "status": stats.get("return_status"), "iterations": stats.get("iter_count")})
            say(f"start {i + 1}/{len(starts)}: {stats.get('return_status')}, objective {f:.4g}"
                f"{'' if ok else ' (infeasible)'}")
            if ok and f < best_f:
                best_x, best_f = xs, f
        if best_x is None:
            say("no feasible start: looking for the binding constraint")
            found = _infeasibility(prob, w, norm, None if least is None else least[1], targets, nlp, say)
            if isinstance(found, InfeasibleSpec):
                raise found
            say(f"the analysis found {len(found)} design(s) meeting every constraint: solving from them")
            for x0 in found:  # each meets every constraint itself: the solve from it can only improve
                sol = nlp.solver(x0=x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
                for cand in (np.asarray(sol["x"]).ravel(), x0):
                    f = float(nlp.ffun(cand))
                    if _feasible(nlp, cand) and f < best_f:
                        best_x, best_f = cand, f
        d = prob.design(best_x)
        # 1. the NLP grid may miss a peak: add the dense-grid worst frequencies
        ev = evaluate(d, spec)
        missed = []
        if req is not None and ev.disk_margin < targets["alpha"] * (1 - 1e-6):
            missed.append("disk margin")
        if spec.max_noise_gain_db is not None and ev.noise_gain_db > targets["noise_db"] + 1e-6:
            missed.append("noise gain")
        if missed:
            w = np.union1d(w, _peak_frequencies(d, spec))
            starts = [best_x]  # later rounds start from the best point only
            say(f"grid refined ({', '.join(missed)} peak between grid points): {len(w)} points")
            continue
        # 2. the sampled (or exact) values may miss a bound: tighten the internal target by the gap
        cons = {c.name: c for c in constraint_values(d, spec)}
        tightened = []
        for c in cons.values():
            if c.holds:
                continue
            if c.name == "disk_margin":
                targets["alpha"] *= c.bound / max(c.value, 1e-6) * 1.002
                tightened.append(c.name)
            elif c.name in ("gm_upper", "pm"):
                gap = c.bound - c.value if math.isfinite(c.value) else 1.0
                targets[c.name] += gap + 0.02
                tightened.append(c.name)
            elif c.name == "gm_lower":
                gap = c.value - c.bound if math.isfinite(c.value) else 1.0
                targets[c.name] -= gap + 0.02
                tightened.append(c.name)
            elif c.name == "noise_gain":
                targets["noise_db"] -= c.value - c.bound + 0.02
                tightened.append(c.name)
            elif c.name == "noise_rms":
                targets["noise_rms"] *= c.bound / c.value * 0.998
                tightened.append(c.name)
            elif c.name == "decay":
                targets["decay"] += c.bound - c.value + 0.01
                tightened.append(c.name)
        if not tightened:
            break
        starts = [best_x]
        say(f"verified values miss their bounds ({', '.join(sorted(set(tightened)))}): targets tightened")
    solve_time = time.perf_counter() - t0
    tuned = prob.design(best_x)
    from .frequency import margins as exact_margins

    m_t = exact_margins(tuned, ts=spec.ts)
    m_b = exact_margins(base, ts=spec.ts)
    cons = constraint_values(tuned, spec, m_t)
    if verify_result:
        verify(tuned, spec, cons)
    return TuneResult(design=tuned, spec=spec, objective=best_f, constraints=cons, margins=m_t, baseline=base,
                      baseline_objective=float(len(norm)), baseline_constraints=constraint_values(base, spec, m_b),
                      baseline_margins=m_b, starts=n_starts, solve_time=solve_time, history=tuple(history))


def _peak_frequencies(d: Design, spec: TuneSpec, n_dense: int = 20000) -> np.ndarray:
    prob = _Problem(spec.replace(free=("wo",)), d)
    v = prob.values([math.log(d.wo)])
    w = np.logspace(math.log10(spec.grid()[0]), math.log10(spec.grid()[-1]), n_dense)
    st, gn, _, _ = _quantities(prob, v, w, np)
    corner = spec.noise_corner if spec.noise_corner is not None else math.inf
    i, j = int(np.argmax(st)), int(np.argmax(np.where(w >= corner, gn, -np.inf)))
    pts = [w[i], w[j]]
    return np.array(sorted({float(p) * f for p in pts for f in (0.999, 1.0, 1.001)}))


def verify(design: Design, spec: TuneSpec, constraints: Sequence[ConstraintValue] | None = None) -> None:
    """Raise :class:`VerificationError` unless every constraint holds when rechecked by the independent paths
    of :func:`constraint_values` (and the loop is stable by the margin finder)."""
    from .frequency import margins as exact_margins

    cons = constraints if constraints is not None else constraint_values(design, spec)
    bad = [c for c in cons if not c.holds]
    if bad:
        c = bad[0]
        raise VerificationError(f"constraint {c.name} fails verification: value {c.value:.6g}, bound {c.bound:.6g}")
    if not exact_margins(design, ts=spec.ts).stable:
        raise VerificationError("closed loop is unstable by the margin finder")


@dataclass(frozen=True)
class GridSearchResult:
    """Best point of :func:`grid_search`.

    Attributes
    ----------
    design : Design or None
        The best feasible grid design (None: no grid point is feasible).
    objective : float
        Its objective (inf when none is feasible).
    n_feasible : int
        Feasible grid points.
    """

    design: Design | None
    objective: float
    n_feasible: int


def grid_search(spec: TuneSpec, design: Design | None = None, n: int = 50) -> GridSearchResult:
    """Brute force over an ``n × n`` log grid of (ω_o, ω_r) with the same constraints, on the NLP's grid.

    Parameters
    ----------
    spec : TuneSpec
        Constraints and objective (``free`` is replaced by ``("wo", "wr")``).
    design : Design, optional
        Fixed values of ω_c, b_0 and the normalisation (default: the paper's hand tuning).
    n : int
        Points per axis, >= 2.

    Returns
    -------
    GridSearchResult
        The best feasible point (for the benchmark against :func:`tune`).
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise InputError(f"n must be an integer >= 2, got {n!r}")
    base = design or Design()
    spec = spec.replace(free=("wo", "wr"))
    prob = _Problem(spec, base)
    norm = evaluate(base, spec).terms
    nlp = _build_nlp(prob, spec.grid(), norm)
    lo, hi = prob.bounds()
    best, best_f, count = None, math.inf, 0
    for a in np.linspace(lo[0], hi[0], n):
        for b in np.linspace(lo[1], hi[1], n):
            x = np.array([a, b])
            if _feasible(nlp, x):
                count += 1
                f = float(nlp.ffun(x))
                if f < best_f:
                    best, best_f = x, f
    return GridSearchResult(design=None if best is None else prob.design(best), objective=best_f, n_feasible=count)
