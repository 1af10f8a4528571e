"""The frequency-adaptive RESO in closed loop: simulation, experiment Exp5, frozen-ω_r margins, LMI certificate.

* :func:`simulate_adaptive` — the sampled loop of :func:`~eadrc.analysis.time.simulation.simulate` with the adaptive
  step (:func:`eadrc.design.adaptive.adaptive_step_program` on CasADi symbols: the program the C prints);
  optionally with ω_r given (the oracle run).
* :func:`run_exp5` — Exp5: the reference 0.5·sin φ(t), φ̇ = 2π·f(t), f switched 2.44 → 1.8 Hz at 10 s
  (phase-continuous), 30 s, four runs (``reso-fixed``, ``reso-oracle``, ``reso-adaptive``, ``gpio``); and a slow
  drift (a chirp 2.44 → 1.9 Hz over 10–25 s) reported the same way.
* :func:`frozen_margins` — the loop's stability margins with ω̂_r frozen, over ``[wr_min, wr_max]``.
* :func:`lyapunov_certificate` — a common quadratic Lyapunov function of the frozen loops over the range
  (cvxpy), which proves stability of the loop with ω̂_r moving arbitrarily fast within the range, when it
  exists (see its docstring for what it does and does not cover).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ...caching import cached
from ...design import InputError, Plant, as_design
from ...design._validate import integer_at_least, positive
from ...design.adaptive import (
    EST_NAMES,
    AdaptiveDesign,
    AdaptiveOps,
    AdaptiveSettings,
    adaptive_reset_program,
    adaptive_step_program,
)
from ...design.program import STATUS_SATURATED
from .adaptive_stability import FrozenMargins, LyapunovCertificate, frozen_margins, lyapunov_certificate
from .physical import ECP205A_PHYSICAL, dynamics_function, min_substeps, rk4_function
from .references import Reference
from .run import Load, SimResult, _inputs, _result, _samples_count
from .simulation import simulate
from .step_graph import CASADI_STEP_OPS, _quantum

__all__ = [
    "CASADI_ADAPTIVE_OPS",
    "frequency_reference",
    "AdaptiveSimResult",
    "simulate_adaptive",
    "EXP5_F1",
    "EXP5_F2",
    "EXP5_SWITCH",
    "EXP5_DURATION",
    "Exp5Run",
    "Exp5Result",
    "run_exp5",
    "exp5_frequencies",
    "settle_time",
    "settled_at",
    "FrozenMargins",
    "frozen_margins",
    "LyapunovCertificate",
    "lyapunov_certificate",
]


def _casadi_clamp(_name: str, v, lo: float, hi: float):
    if not math.isinf(lo):
        v = ca.fmax(v, lo)
    if not math.isinf(hi):
        v = ca.fmin(v, hi)
    return v


CASADI_ADAPTIVE_OPS = AdaptiveOps(step=CASADI_STEP_OPS, clamp=_casadi_clamp)
"""The adaptive program's operations on CasADi SX symbols."""


# -- references with a moving frequency --------------------------------------------------------------------
def frequency_reference(name: str, freq: Callable[[np.ndarray], np.ndarray], dfreq: Callable[[np.ndarray], np.ndarray],
                        phase: Callable[[np.ndarray], np.ndarray], amplitude: float = 0.5,
                        fade_in: float = 1.0) -> Reference:
    """``amplitude·g(t)·sin φ(t)`` with φ̇ = 2π·f(t): ``phase(t)`` is φ, ``freq(t)`` f [Hz], ``dfreq(t)`` ḟ [Hz/s];
    ``g`` the quintic fade-in of :func:`~eadrc.analysis.time.references.harmonic` over ``fade_in`` seconds."""
    a, tf = float(amplitude), positive("fade_in", fade_in)

    def fn(t):
        ph, w, wd = phase(t), 2 * np.pi * freq(t), 2 * np.pi * dfreq(t)
        s = np.clip(t / tf, 0.0, 1.0)
        inside = (t > 0) & (t < tf)
        g = 10 * s**3 - 15 * s**4 + 6 * s**5
        gd = np.where(inside, (30 * s**2 - 60 * s**3 + 30 * s**4) / tf, 0.0)
        gdd = np.where(inside, (60 * s - 180 * s**2 + 120 * s**3) / tf**2, 0.0)
        sn, cs = np.sin(ph), np.cos(ph)
        r = a * g * sn
        rd = a * (gd * sn + g * w * cs)
        rdd = a * (gdd * sn + 2 * gd * w * cs + g * (wd * cs - w * w * sn))
        return r, rd, rdd

    return Reference(name, fn)


def _switched(f1: float, f2: float, t_s: float) -> tuple[Reference, Callable]:
    freq = lambda t: np.where(t < t_s, f1, f2)  # noqa: E731
    phase = lambda t: 2 * np.pi * np.where(t < t_s, f1 * t, f1 * t_s + f2 * (t - t_s))  # noqa: E731
    ref = frequency_reference(f"0.5 rad at {f1:g} Hz, {f2:g} Hz from {t_s:g} s (phase-continuous)", freq,
                              lambda t: np.zeros_like(t), phase)
    return ref, freq


def _chirp(f1: float, f2: float, t0: float, t1: float) -> tuple[Reference, Callable]:
    k = (f2 - f1) / (t1 - t0)
    freq = lambda t: np.where(t < t0, f1, np.where(t < t1, f1 + k * (t - t0), f2))  # noqa: E731
    dfreq = lambda t: np.where((t >= t0) & (t < t1), k, 0.0)  # noqa: E731

    def phase(t):
        tc = np.clip(t, t0, t1)
        return 2 * np.pi * (f1 * np.minimum(t, t0) + f1 * (tc - t0) + 0.5 * k * (tc - t0) ** 2 + f2 * np.maximum(
            t - t1, 0.0))

    ref = frequency_reference(f"0.5 rad, {f1:g} Hz drifting linearly to {f2:g} Hz over {t0:g}-{t1:g} s", freq,
                              dfreq, phase)
    return ref, freq


# -- simulation --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class AdaptiveSimResult:
    """A run of the adaptive loop: the usual :class:`~eadrc.analysis.time.simulation.SimResult` and the estimate
    ω̂_r [rad/s] after each sample."""

    result: SimResult
    wr: np.ndarray


def _step_function(ad: AdaptiveDesign, plant: Plant, substeps: int, oracle: bool) -> ca.Function:
    """``f(z, w) -> (z⁺, y)``: ``z = [x_plant(6); x̄(N); u; est(6); coef(M)]``, ``w = [r, ṙ, r̈, noise, l1..l3,
    ω_r given]``, ``y`` the 14 outputs of :func:`~eadrc.analysis.time.simulation.step_function` on the ECP 205a (θ1 is
    the measured y) and ω̂_r."""
    N, E, M = ad.order, len(EST_NAMES), ad.n_coefs
    rk4 = rk4_function(plant, ad.ts, substeps)
    f = dynamics_function(plant)
    z = ca.SX.sym("z", 6 + N + 1 + E + M)
    w = ca.SX.sym("w", 8)
    xp, xc, u_last = z[:6], z[6:6 + N], z[6 + N]
    est, coef = z[7 + N:7 + N + E], z[7 + N + E:]
    q = _quantum(plant)
    th1m = q * ca.floor(xp[0] / q + 0.5) if q is not None else xp[0]
    e_m = w[0] - (th1m + w[3])
    out = adaptive_step_program(ad, [xc[i] for i in range(N)], u_last, [est[i] for i in range(E)],
                                [coef[i] for i in range(M)], e_m, CASADI_ADAPTIVE_OPS, wr_ext=w[7] if oracle else None)
    u = out.u
    load = w[4:7]
    xnext = rk4(xp, u, load)
    acc = f(xp, u, load)[3]
    des = ad.design
    k2 = float(des.controller_gains[1])
    F_true = (w[2] - acc) + k2 * (w[1] - xp[3]) + des.b0 * u
    iF = des.observer.disturbance_index
    sat = ca.if_else(out.status == STATUS_SATURATED, 1.0, 0.0)
    y = ca.vertcat(xp, e_m, u, F_true, out.xhat[iF], out.xhat[0], sat, xp[0], xp[3], out.est[3])
    outs = ca.cse([ca.vertcat(xnext, *out.x, u, *out.est, *out.coef), y])
    return ca.Function("adaptive_step", [z, w], outs, ["z", "w"], ["z_next", "y"])


_BLOCK = 10


@cached(maxsize=8)
def _block(ad: AdaptiveDesign, plant: Plant, substeps: int, oracle: bool) -> ca.Function:
    f = _step_function(ad, plant, substeps, oracle)
    z = ca.SX.sym("z", f.size1_in(0))
    w = ca.SX.sym("w", 8 * _BLOCK)
    zk, ys = z, []
    for k in range(_BLOCK):
        zk, y = f(zk, w[8 * k:8 * k + 8])
        ys.append(y)
    return ca.Function("adaptive_block", [z, w], [zk, ca.vertcat(*ys)])


def simulate_adaptive(ad: AdaptiveDesign, plant: Plant, reference: Reference, duration: float, *, seed: int = 0,
                      loads: Sequence[Load] | None = None, wr_given: Callable[[np.ndarray], np.ndarray] | None = None,
                      ss_start: float | None = None, substeps: int | None = None,
                      chunk_blocks: int = 200) -> AdaptiveSimResult:
    """Simulate the sampled loop of the adaptive controller ``ad`` on the physical ``plant``.

    As :func:`~eadrc.analysis.time.simulation.simulate` (same inputs, noise, quantisation, metrics). ``wr_given``
    (``t -> ω_r`` [rad/s]) replaces the estimate at every update by the given value (the oracle run).
    """
    n = _samples_count(duration, ad.ts)
    substeps = max(4, min_substeps(plant, ad.ts)) if substeps is None else integer_at_least("substeps", substeps, 1)
    t, W7 = _inputs(ad.base, plant, reference, loads, n, seed)
    wext = np.asarray(wr_given(t), dtype=float) if wr_given is not None else np.zeros(n)
    W = np.vstack([W7, np.broadcast_to(wext, (n,))])
    g = _block(ad, plant, substeps, wr_given is not None)
    start = adaptive_reset_program(ad, float(W[0, 0]), 0.0)
    z = np.concatenate([np.zeros(6), np.asarray(start[:ad.order + 1], float),
                        np.asarray(start[ad.order + 2:], float)])
    n_blocks = -(-n // _BLOCK)
    Wp = np.concatenate([W, np.repeat(W[:, -1:], n_blocks * _BLOCK - n, axis=1)], axis=1)
    Wf = Wp.T.reshape(n_blocks, 8 * _BLOCK).T  # column b: the block's samples one after the other
    Y = []
    done = 0
    while done < n_blocks:
        m = min(chunk_blocks, n_blocks - done)
        F = g.mapaccum("loop", m)
        Z, Yc = F(z, Wf[:, done:done + m])
        z = np.asarray(Z[:, -1]).reshape(-1)
        Y.append(np.asarray(Yc).T.reshape(-1, 15))
        done += m
    Yall = np.concatenate(Y)[:n].T
    res = _result(ad.base, plant, t, W[0], Yall[:14], ss_start)
    return AdaptiveSimResult(res, Yall[14].copy())


# -- Exp5 --------------------------------------------------------------------------------------------------
EXP5_F1, EXP5_F2, EXP5_SWITCH, EXP5_DURATION = 2.44, 1.8, 10.0, 30.0
"""Exp5: reference frequency before / after the switch [Hz], switch time [s], run length [s]."""
EXP5_DRIFT = (2.44, 1.9, 10.0, 25.0)
"""The drift case: a linear chirp from 2.44 to 1.9 Hz between 10 and 25 s."""
SETTLE_BAND = 0.02
"""ω̂_r has settled when it stays within 2 % of the final reference frequency."""


def settle_time(t: np.ndarray, wr: np.ndarray, target: float, t_from: float, band: float = SETTLE_BAND) -> float:
    """Time after ``t_from`` [s] until ``wr`` stays within ``band`` (relative) of ``target``; ``inf`` when it
    does not settle before the end."""
    bad = np.flatnonzero((t >= t_from) & (np.abs(wr - target) > band * target))
    if bad.size == 0:
        return 0.0
    if bad[-1] == t.size - 1:
        return math.inf
    return float(t[bad[-1] + 1] - t_from)


def settled_at(t: np.ndarray, wr: np.ndarray, target: np.ndarray, band: float = SETTLE_BAND) -> float:
    """The time [s] from which on ``wr`` stays within ``band`` (relative) of ``target`` (an array over ``t``, e.g.
    2π·f(t)), over the whole record: the sample after the last one outside the band; ``t[0]`` when it never
    leaves the band, ``inf`` when it is outside at the end. Unlike :func:`settle_time` nothing before an event
    is left out, so an excursion at the start counts too."""
    t, wr, target = (np.asarray(x, dtype=float) for x in (t, wr, target))
    bad = np.flatnonzero(np.abs(wr - target) > band * np.abs(target))
    if bad.size == 0:
        return float(t[0])
    if bad[-1] == t.size - 1:
        return math.inf
    return float(t[bad[-1] + 1])


def exp5_frequencies(duration: float = EXP5_DURATION) -> tuple[Callable, Callable]:
    """The reference frequency f(t) [Hz] of Exp5's two cases for a run of ``duration`` [s]: the switch
    (2.44 → 1.8 Hz at 10 s) and the drift (the chirp of :data:`EXP5_DRIFT`, ended 1 s before the run's end when
    the run is shorter), as the runs of :func:`run_exp5` use them."""
    f1, f2, t0, t1 = EXP5_DRIFT
    return _switched(EXP5_F1, EXP5_F2, EXP5_SWITCH)[1], _chirp(f1, f2, t0, min(t1, duration - 1.0))[1]


@dataclass(frozen=True, eq=False)
class Exp5Run:
    """One run of Exp5: label, the simulated result, and (adaptive runs) the ω̂_r trace with its summary."""

    label: str
    observer: str
    result: SimResult
    wr_trace: np.ndarray | None = None
    wr_final: float | None = None
    wr_settle_s: float | None = None
    wr_settled_at_s: float | None = None

    def to_dict(self) -> dict:
        """Plain data: label, observer, metrics and, for the adaptive run, ``wr_final`` [rad/s], ``wr_settle_s``
        [s] and ``wr_settled_at_s`` [s] (:func:`settled_at` against f(t); None when ω̂_r never settles)."""
        out = {"label": self.label, "observer": self.observer, "metrics": self.result.metrics.to_dict()}
        if self.wr_final is not None:
            out["wr_final"] = self.wr_final
            for key in ("wr_settle_s", "wr_settled_at_s"):
                v = getattr(self, key)
                out[key] = v if v is not None and math.isfinite(v) else None
        return out


@dataclass(frozen=True, eq=False)
class Exp5Result:
    """The runs of Exp5 (frequency switch) and of the drift case."""

    name: str
    description: str
    runs: tuple[Exp5Run, ...]
    drift: tuple[Exp5Run, ...]
    settings: AdaptiveSettings

    def to_dict(self) -> dict:
        """``{"experiment", "runs", "drift", "adaptive"}`` (the runs' :meth:`Exp5Run.to_dict`)."""
        return {"experiment": self.name, "runs": [r.to_dict() for r in self.runs],
                "drift": [r.to_dict() for r in self.drift], "adaptive": self.settings.to_dict()}


def _case(ad, ad_fixed_dd, gpio_dd, plant, ref, freq, t_from, target, duration, seed, ss_start, progress, prefix=""):
    def tick():
        if progress is not None:
            progress()
    runs = []
    res = simulate(ad_fixed_dd, plant, ref, duration, seed=seed, ss_start=ss_start)
    runs.append(Exp5Run(prefix + "reso-fixed", "reso", res))
    tick()
    o = simulate_adaptive(ad, plant, ref, duration, seed=seed, ss_start=ss_start,
                          wr_given=lambda t: 2 * np.pi * freq(t))
    runs.append(Exp5Run(prefix + "reso-oracle", "reso", o.result, o.wr))
    tick()
    a = simulate_adaptive(ad, plant, ref, duration, seed=seed, ss_start=ss_start)
    ts = settle_time(a.result.t, a.wr, target, t_from)
    at = settled_at(a.result.t, a.wr, 2 * np.pi * np.asarray(freq(a.result.t), dtype=float))
    runs.append(Exp5Run(prefix + "reso-adaptive", "reso", a.result, a.wr, float(a.wr[-1]), ts, at))
    tick()
    res = simulate(gpio_dd, plant, ref, duration, seed=seed, ss_start=ss_start)
    runs.append(Exp5Run(prefix + "gpio", "gpio", res))
    tick()
    return tuple(runs)


def run_exp5(wc: float = 8.0, wo: float = 150.0, duration: float = EXP5_DURATION, seed: int = 0, *,
             settings: AdaptiveSettings | None = None, plant: Plant | None = None, ts: float = 1e-3,
             drift: bool = True, progress: Callable[[], None] | None = None) -> Exp5Result:
    """Exp5 on :data:`~eadrc.analysis.time.physical.ECP205A_PHYSICAL` (see the module docstring).

    ``rms_error_ss`` and the control noise are over the last 10 s. The adaptive run starts at ω̂_r = 2π·2.44;
    its ``wr_settle_s`` is the time after the switch (drift: after the end of the chirp) until ω̂_r stays within
    2 % of 2π·f_final. ``progress`` is called after each run (8 with the drift, else 4).
    """
    plant = ECP205A_PHYSICAL if plant is None else plant
    duration = positive("duration", duration)
    if not duration > EXP5_SWITCH + 1.0:
        raise InputError(f"duration must be > {EXP5_SWITCH + 1.0:g} s for exp5 (the switch is at {EXP5_SWITCH:g} s), "
                         f"got {duration!r}")
    d = as_design("reso", wc=wc, wo=wo, wr=(2 * np.pi * EXP5_F1,), plant=plant)
    ad = AdaptiveDesign.from_design(d, ts, settings)
    dd_fixed = d.discretize(ts)
    dd_gpio = as_design("gpio", wc=wc, wo=wo, plant=plant).discretize(ts)
    ss = max(0.0, duration - 10.0)
    ref, freq = _switched(EXP5_F1, EXP5_F2, EXP5_SWITCH)
    runs = _case(ad, dd_fixed, dd_gpio, plant, ref, freq, EXP5_SWITCH, 2 * np.pi * EXP5_F2, duration, seed, ss,
                 progress)
    drift_runs: tuple[Exp5Run, ...] = ()
    if drift:
        f1, f2, t0, t1 = EXP5_DRIFT
        t1 = min(t1, duration - 1.0)
        ref, freq = _chirp(f1, f2, t0, t1)
        drift_runs = _case(ad, dd_fixed, dd_gpio, plant, ref, freq, t1, 2 * np.pi * f2, duration, seed, ss,
                           progress, prefix="drift ")
    return Exp5Result("exp5", "frequency-adaptive RESO: reference 2.44 Hz switched to 1.8 Hz at 10 s; drift: chirp "
                      "2.44 -> 1.9 Hz over 10-25 s", runs, drift_runs, ad.settings)
