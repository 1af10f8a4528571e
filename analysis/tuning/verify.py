"""Verification: every constraint rechecked by paths independent of the NLP.

Margins come from the exact margin finder (all crossings; the sampled loop when ``spec.ts``); the noise gain,
noise RMS and pole decay from python-control state-space models of the closed loop (discrete ones, ZOH plant and
discrete controller, when ``spec.ts``; the RMS then from the discrete Lyapunov equation). A plant without a model
(a measured response): the noise gain on the measured response (its own points and a dense interpolation within
the band; sampled loop: the response times the ZOH's ``(1 − e^{−jωTs})/(jωTs)``, aliasing neglected), the
stability from the margin finder's Nyquist count. A violated constraint raises :class:`~.spec.VerificationError`
(internal: :func:`~.solve.tune` refines its grid, then reports :class:`~.spec.InfeasibleSpec`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cached_property
from typing import TYPE_CHECKING

import control
import numpy as np
import scipy.linalg

from ...design import InputError
from .base import ConstraintValue
from .loop import plant_response, plant_ss
from .spec import DECAY_FRACTION, NOISE_GAIN_HEADROOM_DB, SPEC_LIMITS, TuneSpec, VerificationError, register_start_rules

if TYPE_CHECKING:
    from ...design import Design
    from ..frequency import MarginResult

__all__ = ["VerifiedLoop", "constraint_values", "verify", "start_rules", "peak_abs", "closed_loop_decay",
           "sampled_loop", "PEAK_CLUSTER", "measured_noise_peak"]

PEAK_CLUSTER = np.linspace(-6.0, 6.0, 49)
"""Offsets of the clustered peak-search points around each pole and zero, in units of its decay |Re p|."""


def peak_abs(sys: control.StateSpace, w_lo: float, w_hi: float, ts: float | None = None, n_log: int = 2000,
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


def sampled_loop(design: Design, ts: float) -> tuple[control.StateSpace, control.StateSpace]:
    """The discrete controller (ZOH current observer, Francis law) and the ZOH plant at ``ts``."""
    dd = design.discretize(ts)
    gp = control.c2d(plant_ss(design.plant), ts, "zoh")
    return dd.controller_ss(), gp


def _loop(design: Design, spec: TuneSpec) -> tuple[control.StateSpace, control.StateSpace]:
    return sampled_loop(design, spec.ts) if spec.ts else (design.controller_ss(), plant_ss(design.plant))


def measured_noise_peak(design: Design, spec: TuneSpec, w_lo: float, w_hi: float, n_log: int = 20000) -> float:
    """max |Gc S| over ``[w_lo, w_hi]`` for a plant without a model: on its measured points and ``n_log`` log
    points between them (interpolated response); the sampled loop with the ZOH factor (aliasing neglected)."""
    plant = design.plant
    m = np.array(plant.w)  # type: ignore[attr-defined]
    w = np.union1d(np.logspace(math.log10(w_lo), math.log10(w_hi), n_log), m[(m >= w_lo) & (m <= w_hi)])
    g = plant_response(plant, w)[0]
    if spec.ts:
        ts = spec.ts
        gc = np.ravel(design.discretize(ts).controller_ss()(np.exp(1j * w * ts)))
        g = g * (1 - np.exp(-1j * w * ts)) / (1j * w * ts)
    else:
        gc = np.ravel(design.controller_ss()(1j * w))
    return float(np.max(np.abs(gc / (1 + gc * g))))


def closed_loop_decay(design: Design, spec: TuneSpec, gc: control.StateSpace | None = None,
                      gp: control.StateSpace | None = None) -> float:
    """Decay rate [1/s] of the slowest closed-loop pole: ``−max Re λ`` (continuous) or ``−log max|z| / Ts``
    (sampled loop when ``spec.ts``), from the eigenvalues of the python-control closed loop."""
    if gc is None or gp is None:
        gc, gp = _loop(design, spec)
    eig = np.linalg.eigvals(control.feedback(gc * gp, 1).A)
    return -math.log(float(np.max(np.abs(eig)))) / spec.ts if spec.ts else -float(np.max(eig.real))


class VerifiedLoop:
    """A design's loop on the verification paths (the controller discretised at ``spec.ts`` when given).

    Attributes
    ----------
    design : Design
    spec : TuneSpec
    margins : MarginResult
        The exact margin finder's result at ``spec.ts`` (given, or computed when first asked for).
    """

    def __init__(self, design: Design, spec: TuneSpec, margins_result: MarginResult | None = None):
        spec = spec.resolved(design.plant, design)
        self.design, self.spec = design, spec
        if margins_result is not None:
            self.__dict__["margins"] = margins_result
        self.model = design.plant.has_model
        self.gc, self.gp = _loop(design, spec) if self.model else (None, None)
        self.w_hi = float(spec.band(design.plant)[1])

    @cached_property
    def margins(self) -> MarginResult:
        """The exact margin finder's result at ``spec.ts``."""
        from ..frequency import margins as exact_margins

        return exact_margins(self.design, ts=self.spec.ts)

    @cached_property
    def noise(self) -> control.StateSpace:
        """Sensor noise → torque: ``Gc/(1 + Gc Gp)``."""
        return control.feedback(self.gc, self.gp)

    @cached_property
    def decay(self) -> float:
        """:func:`closed_loop_decay` of the loop."""
        return closed_loop_decay(self.design, self.spec, self.gc, self.gp)

    def noise_gain_db(self, corner: float) -> float:
        """Peak ``20 log10 |Gn|`` above ``corner`` (:func:`peak_abs`; −inf when the band is empty)."""
        if corner >= self.w_hi:
            peak = 0.0
        elif self.model:
            peak = peak_abs(self.noise, corner, self.w_hi, self.spec.ts)
        else:
            peak = measured_noise_peak(self.design, self.spec, corner, self.w_hi)
        return 20 * math.log10(peak) if peak > 0 else -math.inf

    def noise_rms(self, std: float) -> float | None:
        """Control-noise RMS [N m] for white sensor noise of std ``std`` (discrete Lyapunov equation when
        sampled; the continuous loop: the dense-grid integral of :func:`~.objectives.evaluate`)."""
        if not self.spec.ts:
            from .objectives import evaluate

            return evaluate(self.design, self.spec).noise_rms
        gn = self.noise
        # balance first: a plant with widely spread coefficients (the buck-dc-motor's den up to 2e12) gives a
        # closed-loop A with condition number ~1e57, on which both Lyapunov solvers return nonsense
        a, (s, _) = scipy.linalg.matrix_balance(gn.A, permute=False, separate=True)
        b, c = gn.B / s[:, None], gn.C * s[None, :]
        P = scipy.linalg.solve_discrete_lyapunov(a, b @ b.T)
        return std * math.sqrt(float((c @ P @ c.T + gn.D @ gn.D.T)[0, 0]))


def constraint_values(design: Design, spec: TuneSpec, margins_result: MarginResult | None = None,
                      tol_active: float = 0.02) -> tuple[ConstraintValue, ...]:
    """Every constraint of ``spec`` evaluated for ``design`` by paths independent of the NLP (:class:`VerifiedLoop`).

    A spec with fields that follow the plant is resolved against ``design`` (:meth:`TuneSpec.resolved`).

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
    vl = VerifiedLoop(design, spec, margins_result)
    return tuple(c.value(vl, tol_active) for c in vl.spec.constraints())


def verify(design: Design, spec: TuneSpec, constraints: Sequence[ConstraintValue] | None = None) -> None:
    """Raise :class:`~.spec.VerificationError` unless every constraint holds when rechecked by the independent
    paths of :func:`constraint_values` (and the loop is stable by the margin finder)."""
    from ..frequency import margins as exact_margins

    spec = spec.resolved(design.plant, design)
    cons = constraints if constraints is not None else constraint_values(design, spec)
    bad = [c for c in cons if not c.holds]
    if bad:
        c = bad[0]
        raise VerificationError(f"constraint {c.name} fails verification: value {c.value:.6g}, bound {c.bound:.6g}")
    if not exact_margins(design, ts=spec.ts).stable:
        raise VerificationError("closed loop is unstable by the margin finder")


def start_rules(self: TuneSpec, start: Design, keys: list[str]) -> TuneSpec:
    """The start-design rules of :meth:`TuneSpec.resolved`: ``self`` (resolved but for ``keys``, which hold None)
    with ``max_noise_gain_db`` and ``min_decay`` from the start design's verified loop
    (:data:`~.spec.NOISE_GAIN_HEADROOM_DB`, :data:`~.spec.DECAY_FRACTION`)."""
    vl = VerifiedLoop(start, self)
    stable = (vl.decay > 0) if start.plant.has_model else bool(vl.margins.stable)
    changes: dict = {}
    if "min_decay" in keys and start.plant.has_model and stable:
        changes["min_decay"] = min(DECAY_FRACTION * vl.decay, SPEC_LIMITS["min_decay"][1])
    if "max_noise_gain_db" in keys and self.noise_corner is not None:
        if not stable:
            from .spec import spec_units

            raise InputError(f"max_noise_gain_db must be given ({spec_units(start.plant)['max_noise_gain_db']}), or "
                             "false: the plant has no default and the start design's closed loop is unstable, so its "
                             "noise gain gives no rule")
        peak = vl.noise_gain_db(self.noise_corner)
        lo, hi = SPEC_LIMITS["max_noise_gain_db"][:2]
        changes["max_noise_gain_db"] = (None if not math.isfinite(peak)
                                        else min(max(peak + NOISE_GAIN_HEADROOM_DB, lo), hi))
    return self.replace(**changes) if changes else self


register_start_rules(start_rules)
