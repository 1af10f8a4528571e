"""Frequency-adaptive RESO: online estimation of ω_r inside the controller step, and rescheduling.

The RESO's internal model is only as good as ω̂_r. This module adds to the discrete step an estimator of the
dominant frequency of the total-disturbance estimate F̂ and reschedules the step's ω_r-dependent coefficients
from it, all in one program (:func:`adaptive_step_program`) that runs on Python floats, NumPy float32 scalars,
CasADi symbols and the C printer, like :func:`eadrc.design.program.step_program`.

Estimator: a frequency-locked loop on a second-order generalised integrator (SOGI-FLL) with amplitude
normalisation and a DC state. In the error-based form F = ë + k_2·ė + b_0·τ carries the reference's (and a
periodic load's) harmonic content; its constant part (friction, a load step) is taken by the DC state so that
it does not bias the frequency. The SOGI-FLL is the standard estimator of drives and grid converters
(Rodriguez et al., "Multiresonant frequency-locked loop for grid synchronization of power converters under
distorted grid conditions", IEEE TIE 58(1), 2011; its FLL gain normalisation makes the frequency dynamics
first order with a rate independent of the signal's amplitude and frequency; Golestan et al. on tuning and on
DC offsets). It is chosen over an adaptive notch filter because the normalisation gives a settling time set by
one gain and because its states (band-pass, quadrature, DC) are cheap and well conditioned at a decimated rate.

Per sample (``Ts``) the step accumulates F̂; every ``update_period`` = D samples (``h = D·Ts``, decimated: at
1 kHz and 2.4 Hz ω·Ts ≈ 0.015, at h = 10 ms ω·h ≈ 0.15, so the integrator coefficients ``h·ω̂`` keep float32
digits) it runs, on the mean ``v`` of F̂ over the period::

    ε  = v − a − d                              error of the SOGI with DC state d
    a⁺ = a + h·ω̂·(k·ε − b)                      band-pass output (symplectic Euler)
    b⁺ = b + h·ω̂·a⁺                             quadrature output
    d⁺ = d + h·ω̂·k_0·ε                          DC estimate
    A² = a⁺² + b⁺²                              squared amplitude
    δ  = −γ·h·k·ω̂·ε·b⁺ / max(A², A_f²)          normalised FLL
    δ  = clamp(δ, ±rate·h); δ = 0 if A² <= A_f² (freeze: no excitation, no drift)
    ω̂⁺ = clamp(ω̂ + δ, ω_min, ω_max)

and then reschedules the coefficients. With ``k = √2`` the discrete FLL converges within 0.05 % of the input
frequency at ω·h ≤ 0.3 (no pre-warping needed; measured in the tests).

Rescheduling. The observer model depends on ω_r only through ω_r², so the ZOH matrices ``Ad``, the current
observer's ``Lc`` and the Francis feedforward ``K_w`` are analytic in ω_r². Each coefficient that varies over
``[ω_min, ω_max]`` is fitted once, at design time, by a polynomial in ``t = (ω̂² − c)/r`` (t in [−1, 1]) of the
lowest degree whose error over a dense check grid is at most :data:`FIT_TOLERANCE` times the coefficient's
magnitude (degree 0–3 for the ECP 205a at Ts = 1 ms; identical fits are shared). The rescheduling is thus a
few Horner evaluations, no libm call (no sin, cos or exp: the polynomials carry them), the same operations in
every back end. The measured fit error is :attr:`AdaptiveDesign.fit_error`; it is far below float32 rounding.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Generic, TypeVar

import numpy as np

from ._validate import InputError, positive
from .adaptive_fit import FIT_TOLERANCE, _Coef, _fit, _horner
from .adaptive_settings import (
    ADAPTIVE_FLOAT_OPS,
    DEFAULT_SETTINGS,
    SETTING_RANGES,
    AdaptiveOps,
    AdaptiveSettings,
)
from .discrete import DiscreteDesign, zoh
from .numeric import Design
from .program import STATUS_IMPLAUSIBLE, STATUS_NONFINITE, STATUS_RESET, _bumpless, _term, plan

__all__ = [
    "AdaptiveSettings",
    "DEFAULT_SETTINGS",
    "SETTING_RANGES",
    "FIT_TOLERANCE",
    "SOGI_K",
    "SOGI_K_DC",
    "AdaptiveOps",
    "ADAPTIVE_FLOAT_OPS",
    "AdaptiveDesign",
    "AdaptiveStepOutput",
    "AdaptiveState",
    "adaptive_step_program",
    "adaptive_reset_program",
    "initial_state",
    "reset",
    "step",
    "EST_NAMES",
]

T = TypeVar("T")

SOGI_K = math.sqrt(2.0)
"""SOGI damping gain k (band-pass bandwidth k·ω̂; √2 is the usual compromise of speed and harmonic rejection)."""
SOGI_K_DC = 0.5
"""Gain of the DC state (rate k_0·ω̂)."""
EST_NAMES = ("sogi_a", "sogi_b", "sogi_dc", "wr", "acc", "count")
"""The estimator's state, in order: band-pass, quadrature and DC outputs [units of F̂], ω̂_r [rad/s], the sum of
F̂ over the current period, and the samples in it."""


@dataclass(frozen=True, eq=False)
class AdaptiveDesign:
    """A RESO design whose ω_r is estimated online and whose step is rescheduled from the estimate.

    Built by :meth:`from_design`. ``base`` is the discrete design at the start value ``wr0`` (its constant
    coefficients are the step's; its ω_r-dependent ones are replaced by the polynomials ``coefs``).

    Attributes
    ----------
    design : Design
        The RESO design (one resonance) at the start value ω̂_r(0) = ``design.wr[0]``.
    base : DiscreteDesign
        ``design.discretize(ts, …)`` (ZOH, Francis law).
    settings : AdaptiveSettings
    coefs : tuple
        The rescheduled coefficients (polynomial in t = α·ω̂² + β and where each is used).
    alpha, beta : float
        The map from ω̂_r² to t.
    """

    design: Design
    base: DiscreteDesign
    settings: AdaptiveSettings
    coefs: tuple[_Coef, ...]
    alpha: float
    beta: float

    @classmethod
    def from_design(cls, design: Design, ts: float = 1e-3, settings: AdaptiveSettings | None = None,
                    u_min: float | None = None, u_max: float | None = None, e_max: float | None = None,
                    check_stability: bool = True) -> AdaptiveDesign:
        """The adaptive form of the RESO ``design`` at ``ts`` (ZOH current observer, Francis law).

        Raises :class:`InputError` when the observer has not exactly one resonance, when ω̂_r(0) lies outside
        ``[wr_min, wr_max]``, when ``wr_max`` is not below the Nyquist frequency, when ``gain`` exceeds
        ``0.2/(update_period·ts)`` or ``wr_max·update_period·ts`` exceeds 0.5 (the decimated estimator), or
        (``check_stability``) when the frozen-ω_r sampled loop with the design's nominal plant is unstable
        somewhere on the range (41 points, :meth:`frozen_pole_radius`).
        """
        settings = DEFAULT_SETTINGS if settings is None else settings
        if not isinstance(settings, AdaptiveSettings):
            raise InputError(f"settings must be AdaptiveSettings, got {type(settings).__name__}")
        if not isinstance(design, Design):
            raise InputError(f"design must be a Design, got {type(design).__name__}")
        if design.observer.n_resonances != 1:
            raise InputError(f"the adaptive step needs an observer with exactly one resonance (reso), got "
                             f"{design.observer.name}")
        ts = positive("ts", ts)
        s = settings
        w0 = design.wr[0]
        if not s.wr_min <= w0 <= s.wr_max:
            raise InputError(f"wr = {w0:g} rad/s (the start value) must lie in [wr_min, wr_max] = [{s.wr_min:g}, "
                             f"{s.wr_max:g}] rad/s")
        if not s.wr_max * ts < math.pi:
            raise InputError(f"wr_max must be below the Nyquist frequency pi/ts = {math.pi / ts:.6g} rad/s, got "
                             f"{s.wr_max:g}")
        h = s.update_period * ts
        if not s.wr_max * h <= 0.5:
            raise InputError(f"wr_max*update_period*ts must be <= 0.5 (the decimated estimator), got "
                             f"{s.wr_max * h:.4g}; lower update_period or wr_max")
        if not s.gain * h <= 0.2:
            raise InputError(f"gain must be <= 0.2/(update_period*ts) = {0.2 / h:.6g} 1/s, got {s.gain:g}")
        base = design.discretize(ts, method="zoh", law="francis", u_min=u_min, u_max=u_max, e_max=e_max)
        coefs, alpha, beta = _fit(design, ts, s.wr_min, s.wr_max)
        ad = cls(design=design, base=base, settings=s, coefs=coefs, alpha=alpha, beta=beta)
        if check_stability and design.plant.has_model:
            grid = np.linspace(s.wr_min, s.wr_max, 41)
            radii = [ad.frozen_pole_radius(w) for w in grid]
            worst = int(np.argmax(radii))
            if not radii[worst] < 1.0:
                raise InputError(f"[wr_min, wr_max] = [{s.wr_min:g}, {s.wr_max:g}] rad/s: the frozen-wr sampled loop "
                                 f"with the nominal plant is unstable at wr = {grid[worst]:.6g} rad/s (largest |z| = "
                                 f"{radii[worst]:.6g}); narrow the range")
        return ad

    # -- numbers ------------------------------------------------------------------------------------------
    @property
    def ts(self) -> float:
        return self.base.ts

    @property
    def order(self) -> int:
        return self.base.order

    @property
    def wr0(self) -> float:
        """The start value of ω̂_r [rad/s]."""
        return float(self.design.wr[0])

    @property
    def h(self) -> float:
        """Estimator period ``update_period·Ts`` [s]."""
        return self.settings.update_period * self.ts

    @property
    def fit_error(self) -> float:
        """Largest relative error of the coefficient polynomials over the check grid."""
        return max((c.error for c in self.coefs), default=0.0)

    @property
    def n_coefs(self) -> int:
        return len(self.coefs)

    def coefficient_values(self, wr: float) -> tuple[float, ...]:
        """The rescheduled coefficients at ``wr`` [rad/s], in Python floats (the program's Horner evaluation)."""
        t = wr * wr * self.alpha + self.beta
        return tuple(float(_horner(c.poly, t)) for c in self.coefs)

    @cached_property
    def initial_coefs(self) -> tuple[float, ...]:
        """The coefficients at the start value (what init and a reset set)."""
        return self.coefficient_values(self.wr0)

    def frozen_matrices(self, wr: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(Ad, Bd, Lc, Kw)`` that the step runs with when ω̂_r = ``wr`` is frozen (scheduled coefficients)."""
        b = self.base
        Ad, Lc, Kw = b.Ad.copy(), b.Lc.copy(), b.Kw.copy()
        for c, v in zip(self.coefs, self.coefficient_values(wr), strict=True):
            for kind, i, j in c.uses:
                if kind == "Ad":
                    Ad[i, j] = v
                elif kind == "Lc":
                    Lc[i] = v
                else:
                    Kw[i] = v
        return Ad, b.Bd.copy(), Lc, Kw

    def frozen_controller_matrices(self, wr: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """``(Ac, Bc, Cc, Dc)`` of the linear controller e → τ at frozen ω̂_r = ``wr`` (as
        :meth:`DiscreteDesign.controller_matrices`)."""
        Ad, Bd, Lc, Kw = self.frozen_matrices(wr)
        N = self.order
        C = np.zeros((1, N))
        C[0, 0] = 1.0
        corr = np.eye(N) - np.outer(Lc, C)
        K = Kw.reshape(1, N)
        B = Bd.reshape(N, 1)
        Ac = (Ad + B @ K) @ corr
        Bc = (Ad + B @ K) @ Lc.reshape(N, 1) + B * self.base.kx
        Cc = K @ corr
        Dc = float((K @ Lc.reshape(N, 1))[0, 0] + self.base.kx)
        return Ac, Bc, Cc, Dc

    def frozen_loop_matrix(self, wr: float, plant=None) -> np.ndarray:
        """The sampled closed-loop matrix with the (nominal, linear) plant at frozen ω̂_r = ``wr``, θ1 measured."""
        plant = self.design.plant if plant is None else plant
        plant.require_model("the frozen-wr loop")
        Ap, Bp, Cp = plant.matrices()
        Apd, Bpd = zoh(Ap, Bp.reshape(-1), self.ts)
        Bpd, Cp = Bpd.reshape(-1, 1), Cp.reshape(1, -1)
        Ac, Bc, Cc, Dc = self.frozen_controller_matrices(wr)
        return np.block([[Apd - Dc * (Bpd @ Cp), Bpd @ Cc], [-Bc @ Cp, Ac]])

    def frozen_pole_radius(self, wr: float) -> float:
        """Largest |z| of the frozen-ω̂_r sampled loop (< 1: stable)."""
        return float(np.max(np.abs(np.linalg.eigvals(self.frozen_loop_matrix(wr)))))

    def to_dict(self) -> dict:
        """Plain data: the base design's summary, the settings and the rescheduling's size and fit error."""
        out = self.base.to_dict()
        out["adaptive"] = self.settings.to_dict() | {"coefficients": self.n_coefs, "fit_error": self.fit_error}
        return out


# -- the program -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AdaptiveStepOutput(Generic[T]):
    """What one adaptive step computes: as :class:`~eadrc.design.program.StepOutput`, plus the estimator state
    ``est`` (:data:`EST_NAMES`) and the rescheduled coefficients ``coef`` after the sample."""

    u: T
    x: tuple[T, ...]
    status: T
    est: tuple[T, ...]
    coef: tuple[T, ...]
    nu: T
    v: T
    xhat: tuple[T, ...]


def _names(ad: AdaptiveDesign) -> tuple[str, ...]:
    return tuple(f"x{i}" for i in range(ad.order)) + ("u", "status") + EST_NAMES + tuple(
        f"c{k}" for k in range(ad.n_coefs))


def _entries(ad: AdaptiveDesign, coef: Sequence) -> tuple[dict, dict, dict]:
    """Ad, Lc and Kw as {(i, j): value} maps over their non-zero entries: constants (floats) or coefficients."""
    b = ad.base
    N = b.order
    Ad = {(i, j): float(b.Ad[i, j]) for i in range(N) for j in range(N) if b.Ad[i, j] != 0.0}
    Lc = {i: float(b.Lc[i]) for i in range(N) if b.Lc[i] != 0.0}
    Kw = {i: float(b.Kw[i]) for i in range(N) if b.Kw[i] != 0.0}
    for c, val in zip(ad.coefs, coef, strict=True):
        for kind, i, j in c.uses:
            if kind == "Ad":
                Ad[(i, j)] = val
            elif kind == "Lc":
                Lc[i] = val
            else:
                Kw[i] = val
    return Ad, Lc, Kw


def _mul(c, x):
    """``c·x``; a constant c of ±1 is not multiplied (as the fixed step)."""
    return _term(c, x) if isinstance(c, float) else c * x


def _sum(terms):
    acc = None
    for c, x in terms:
        t = _mul(c, x)
        acc = t if acc is None else acc + t
    return 0.0 if acc is None else acc


def _schedule(ad: AdaptiveDesign, w, ops: AdaptiveOps) -> list:
    """The coefficients at ω̂_r = ``w`` (Horner in t = α·w² + β)."""
    let = ops.step.let
    t = let("sched_t", w * w * ad.alpha + ad.beta)
    out = []
    for k, c in enumerate(ad.coefs):
        out.append(c.poly[0] if len(c.poly) == 1 else let(f"cn{k}", _horner(c.poly, t)))
    return out


def _estimate(ad: AdaptiveDesign, est: Sequence, vin, ops: AdaptiveOps, wr_ext=None) -> list:
    """One update of the SOGI-FLL on the period's mean ``vin`` of F̂ (see the module docstring)."""
    s, let, h = ad.settings, ops.step.let, ad.h
    a, b, d, w = est[0], est[1], est[2], est[3]
    eps = let("fll_eps", vin - a - d)
    hw = let("fll_hw", h * w)
    a1 = let("fll_a", a + hw * (SOGI_K * eps - b))
    b1 = let("fll_b", b + hw * a1)
    d1 = let("fll_d", d + (hw * SOGI_K_DC) * eps)
    amp2 = let("fll_amp2", a1 * a1 + b1 * b1)
    thr2 = s.freeze_amplitude**2
    den = ops.clamp("fll_den", amp2, thr2, math.inf)
    delta = let("fll_delta", ((-s.gain * h * SOGI_K) * w) * eps * b1 / den)
    step_max = s.rate * h
    dl = ops.clamp("fll_dlim", delta, -step_max, step_max)
    (dz,) = ops.step.branch(ops.step.within(amp2, thr2), lambda: (0.0,), lambda: (dl,), ("fll_step",))
    w1 = ops.clamp("fll_w", w + dz, s.wr_min, s.wr_max) if wr_ext is None else wr_ext
    return [a1, b1, d1, w1]


def adaptive_step_program(ad: AdaptiveDesign, x: Sequence[T], u_prev: T, est: Sequence[T], coef: Sequence[T], e: T,
                          ops: AdaptiveOps = ADAPTIVE_FLOAT_OPS, wr_ext: T | None = None) -> AdaptiveStepOutput[T]:
    """One sample of the adaptive controller.

    The fixed step of :func:`eadrc.design.program.step_program` with the ω_r-dependent coefficients taken from
    ``coef`` (the state), then::

        acc⁺ = acc + F̂,  count⁺ = count + 1
        count⁺ == D:  estimator update on acc⁺/D, ω̂_r⁺, coef⁺ = schedule(ω̂_r⁺), acc⁺ = count⁺ = 0
        |e| <= e_max and the new state (observer + estimator) finite:  accepted
        |e| <= e_max, not finite:  observer reset bumplessly, estimator and coef back to the start (STATUS_RESET)
        otherwise:                 everything held (IMPLAUSIBLE or NONFINITE), as the fixed step

    ``wr_ext`` (simulation only) replaces the estimate at each update by a given ω_r (the oracle run).
    """
    p, so = plan(ad.base), ops.step
    N = p.n_states
    Ad, Lc, Kw = _entries(ad, coef)
    names = _names(ad)
    nu = so.let("nu", e - x[0])
    xhat = list(x)
    for i in sorted(Lc):
        xhat[i] = so.let(f"xh{i}", x[i] + _mul(Lc[i], nu))
    v = so.let("v", _sum([(p.kx, e)] + [(Kw[i], xhat[i]) for i in sorted(Kw)]))
    u, saturated = so.sat("usat", v, p.lo, p.hi) if p.limited else (v, 0)
    D = ad.settings.update_period
    est_names, coef_names = names[N + 2:N + 2 + len(EST_NAMES)], names[N + 2 + len(EST_NAMES):]

    def accepted() -> tuple:
        nxt = []
        for i in range(N):
            terms = [(Ad[(i, j)], xhat[j]) for j in range(N) if (i, j) in Ad]
            if p.Bd[i] != 0.0:
                terms.append((p.Bd[i], u))
            nxt.append(so.let(f"xn{i}", _sum(terms)))
        acc1 = so.let("acc1", est[4] + xhat[p.iF])
        cnt1 = so.let("cnt1", est[5] + 1.0)

        def update() -> tuple:
            a1, b1, d1, w1 = _estimate(ad, est, acc1 * (1.0 / D), ops, wr_ext)
            return (a1, b1, d1, w1, 0.0, 0.0, *_schedule(ad, w1, ops))

        def hold() -> tuple:
            return (est[0], est[1], est[2], est[3], acc1, cnt1, *coef)

        new = so.branch(so.within(cnt1 - float(D), 0.5), update, hold, est_names + coef_names)
        total = so.let("xsum", _sum([(1.0, xi) for xi in nxt] + [(1.0, q) for q in new[:4]] + [(1.0, new[4])]))
        restart = (*_bumpless(p, e, u_prev), u_prev, STATUS_RESET, 0.0, 0.0, 0.0, ad.wr0, 0.0, 0.0,
                   *ad.initial_coefs)
        return so.branch(so.finite(total), lambda: (*nxt, u, saturated, *new), lambda: restart, names)

    def rejected() -> tuple:
        status = so.branch(so.finite(e), lambda: (STATUS_IMPLAUSIBLE,), lambda: (STATUS_NONFINITE,),
                           names[N + 1:N + 2])
        return (*x, u_prev) + status + (
            *est, *coef)

    out = so.branch(so.within(e, p.e_max), accepted, rejected, names)
    E = len(EST_NAMES)
    return AdaptiveStepOutput(u=out[N], x=tuple(out[:N]), status=out[N + 1], est=tuple(out[N + 2:N + 2 + E]),
                              coef=tuple(out[N + 2 + E:]), nu=nu, v=v, xhat=tuple(xhat))


def adaptive_reset_program(ad: AdaptiveDesign, e0: T, u0: T, ops: AdaptiveOps = ADAPTIVE_FLOAT_OPS) -> tuple:
    """Bumpless start ``(x̄…, u, status, est…, coef…)``: the observer as :func:`~eadrc.design.program.reset_program`,
    the estimator at its start (ω̂_r = ``design.wr[0]``, zero filter states) and the coefficients of that value."""
    from .program import reset_program

    *xo, uo, so = reset_program(ad.base, e0, u0, ops.step)
    return (*xo, uo, so, 0.0, 0.0, 0.0, ad.wr0, 0.0, 0.0, *ad.initial_coefs)


# -- Python reference --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AdaptiveState:
    """Adaptive controller state: observer ``x``, command ``u``, ``status``, estimator ``est``
    (:data:`EST_NAMES`; ``est[3]`` is ω̂_r [rad/s]) and rescheduled coefficients ``coef``."""

    x: tuple[float, ...]
    u: float
    status: int
    est: tuple[float, ...]
    coef: tuple[float, ...]
    xhat: tuple[float, ...] | None = field(default=None, compare=False)

    @property
    def wr(self) -> float:
        """The current estimate ω̂_r [rad/s]."""
        return self.est[3]


def initial_state(ad: AdaptiveDesign) -> AdaptiveState:
    """Zero observer state, the command of init, the estimator at its start (what ``NAME_init`` sets)."""
    return AdaptiveState(x=(0.0,) * ad.order, u=plan(ad.base).u_init, status=0,
                         est=(0.0, 0.0, 0.0, ad.wr0, 0.0, 0.0), coef=ad.initial_coefs)


def reset(ad: AdaptiveDesign, e0: float, u0: float) -> AdaptiveState:
    """Bumpless start (:func:`adaptive_reset_program`)."""
    out = adaptive_reset_program(ad, float(e0), float(u0))
    N, E = ad.order, len(EST_NAMES)
    return AdaptiveState(x=tuple(out[:N]), u=float(out[N]), status=int(out[N + 1]), est=tuple(out[N + 2:N + 2 + E]),
                         coef=tuple(out[N + 2 + E:]))


def step(ad: AdaptiveDesign, state: AdaptiveState, e: float) -> AdaptiveState:
    """One sample of the reference adaptive controller (:func:`adaptive_step_program`)."""
    out = adaptive_step_program(ad, state.x, state.u, state.est, state.coef, float(e))
    rejected = out.status in (STATUS_IMPLAUSIBLE, STATUS_NONFINITE)
    return AdaptiveState(x=out.x, u=out.u, status=out.status, est=out.est, coef=out.coef,
                         xhat=state.xhat if rejected else out.xhat)
