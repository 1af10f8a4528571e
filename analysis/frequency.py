"""Frequency-domain analysis of the loop W = Gc·Gp: closed-loop poles, crossings, gain/phase/disk/delay margins.

The loop is cut at the plant input: ``W(s) = Gc(s)·Gp(s)`` with ``Gp = θ1/τ`` (eq. 38, with friction) and
``Gc = τ/E`` the design's controller, ``e = r − θ1``. With ``ts`` the sampled loop is analysed instead: the
discrete controller of the design stage (``design.discretize(ts)``) with the ZOH-discretised plant.

Definitions (Tables 1–2 of the paper):

* every gain crossing ``|W(jω)| = 1`` and every phase crossing ``arg W(jω) = −180° (mod 360°)`` is found;
* ``w_gc`` is the gain crossing with the smallest phase margin; ``pm_deg`` is that margin;
* ``gm_upper_db`` is the gain margin at the first phase crossing above ``w_gc``;
* ``gm_lower_db`` is the gain margin at the last phase crossing below ``w_gc`` (negative dB);
* the balanced disk margin ``α = 2 / max_ω |S − T|`` and the gain and phase variations it guarantees;
* the delay margin: the smallest delay that brings a gain crossing to −180°.

The margins path (:func:`margins`, :func:`closed_loop_poles`, :func:`loop_response`, :func:`closed_loop_maps` of
the continuous loop) uses numpy and scipy.optimize only; python-control is imported by :func:`loop`, which returns
its systems, and by the sampled loop (the plant's ZOH and the invariant zeros of the pencil).

Stability is decided from the closed-loop poles (eigenvalues of the closed-loop state matrix), never from the
frequency grid. W has poles on the stability boundary (s = 0 and s = ±jω_r, or z = 1 and z = e^{±jω_r Ts}), so the
frequency axis is split at those poles and each piece is searched on its own.

Examples
--------
>>> from eadrc.design import as_design
>>> r = margins(as_design("reso", wc=10, wo=160, wr=(16.0,)))
>>> r.stable, round(r.pm_deg, 1)  # doctest: +SKIP
(True, 43.9)
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
from scipy import optimize

from ..design import Design, InputError, Plant
from ..design._validate import choice, instance_of, positive

if TYPE_CHECKING:  # python-control is imported where its objects are built (loop()): it costs seconds at start-up
    import control

__all__ = [
    "Crossing",
    "Loop",
    "MarginResult",
    "loop",
    "loop_response",
    "margins",
    "closed_loop_poles",
    "paper_grid",
    "ROW_KEYS",
    "ClosedLoopMaps",
    "closed_loop_maps",
    "is_stable",
]

ROW_KEYS = ("observer", "wc", "wo", "wr", "gm_upper_db", "gm_lower_db", "pm_deg", "w_gc", "disk_margin",
            "delay_margin_s", "stable", "crossings")
"""Keys of :meth:`MarginResult.to_dict` (the JSON row of ``eadrc margins --json``)."""

# poles this close (relative) to the stability boundary are taken as lying on it (s = jω or |z| = 1): the
# design puts them there exactly (integrator, resonant model, rigid-body mode); eigen-solvers return ~1e-16 off.
_BOUNDARY_RTOL = 1e-9
# frequency grid: points per decade, and points across each lightly damped pole or zero
_PER_DECADE = 60
_PER_MODE = 41


# ---------------------------------------------------------------------------------------------------------------
# the loop as python-control systems
@dataclass(frozen=True, eq=False)
class Loop:
    """The loop and its closed-loop transfer functions (python-control systems, discrete when ``ts`` is set).

    Attributes
    ----------
    W : control.StateSpace
        Loop ``Gc·Gp`` (τ-side cut), e → θ1.
    S, T : control.StateSpace
        Sensitivity ``1/(1+W)`` and complementary sensitivity ``W/(1+W)``.
    Ge : control.StateSpace
        Reference → tracking error, eq. (40) (equals S).
    Gd : control.StateSpace
        Load torque → θ1, eq. (41): ``Gp/(1+W)``.
    Gn : control.StateSpace
        Measurement noise → τ, eq. (42): ``Gc/(1+W)`` (the paper's sign).
    Gc, Gp : control.StateSpace
        Controller and plant used.
    ts : float or None
        Sampling time (None: continuous).

    Every system names its signals: W e → theta1, S (= Ge) r → e, T r → theta1, Gd d → theta1, Gn n → tau,
    Gc e → tau, Gp tau → theta1.
    """

    W: control.StateSpace
    S: control.StateSpace
    T: control.StateSpace
    Ge: control.StateSpace
    Gd: control.StateSpace
    Gn: control.StateSpace
    Gc: control.StateSpace
    Gp: control.StateSpace
    ts: float | None = None


def _checked(design: Design, plant: Plant | None, ts: float | None, method: str) -> tuple[Plant, float | None]:
    """The checked arguments every entry point takes: the plant (default ``design.plant``) and ``ts`` as float."""
    instance_of("design", design, Design, "an eadrc.design.Design")
    ts = None if ts is None else positive("ts", ts)
    choice("method", method, ("zoh", "euler"))
    return (design.plant if plant is None else plant), ts


@dataclass(frozen=True, eq=False)
class _PlantParts:
    """θ1/τ of one plant: a state-space realisation (A, B, C; D = 0) and its zeros, poles and gain."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    zeros: np.ndarray
    poles: np.ndarray
    gain: float


@lru_cache(maxsize=32)
def _plant_parts(plant: Plant, ts: float | None) -> _PlantParts:
    """θ1/τ in both forms; the continuous zpk from the eq. (38) polynomials. Cached per plant."""
    A, B, C = plant.matrices()  # θ1 measured: C = e_1ᵀ, D = 0
    if ts is None:
        z, p, k = _tf2zpk(*plant.tf_coefficients(1))
    else:
        import control

        ss = control.c2d(control.ss(A, B, C, 0.0), ts, "zoh")
        z, p, k = _zpk(ss.A, ss.B, ss.C, ss.D, ts)
        A, B, C = ss.A, ss.B, ss.C
    A, B, C = (np.array(m, dtype=float) for m in (A, B, C))
    return _PlantParts(A, B, C, np.asarray(z, complex), np.asarray(p, complex), float(np.real(k)))


def _tf2zpk(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Zeros, poles and gain of ``num/den`` (highest power first): ``scipy.signal.tf2zpk`` step by step.

    Leading zeros of ``den`` dropped, both divided by its leading coefficient, leading numerator coefficients of
    magnitude <= 1e-14 dropped (scipy warns there), then ``numpy.roots`` (as scipy does). Written out because
    ``scipy.signal`` costs half a second at import (it imports scipy.stats).
    """
    den = np.atleast_1d(np.asarray(den, dtype=float))
    num = np.atleast_1d(np.asarray(num, dtype=float))
    nz = np.flatnonzero(den != 0.0)
    den = den[nz[0]:] if nz.size else den[-1:]
    num, den = num / den[0], den / den[0]
    lead = 0
    while lead < num.size - 1 and abs(num[lead]) <= 1e-14:
        lead += 1
    num = num[lead:]
    k = num[0]
    return np.roots(num / num[0]), np.roots(den), k


def _ss2zpk(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """``scipy.signal.ss2zpk`` of a SISO system: ``ss2tf`` (``poly(A − B C) + (D − 1)·poly(A)``), then
    :func:`_tf2zpk`."""
    den = np.poly(A) if A.size else np.ones(1)
    num = np.poly(A - B @ C) + (D[0, 0] - 1.0) * den if A.size else np.ravel(D)
    return _tf2zpk(num, den)


def _zpk(A, B, C, D, ts: float | None) -> tuple[np.ndarray, np.ndarray, float]:
    """Zeros, poles and gain of a SISO state-space system, checked against the state-space resolvent.

    Two candidates: scipy's ``ss2zpk`` (roots of the ss2tf polynomials; accurate for the continuous controller,
    whose far zero makes the pencil badly scaled) and python-control's invariant zeros (QZ on the system pencil;
    better for the sampled plant, whose polynomial coefficients are badly conditioned). The one that reproduces
    ``C (xI − A)^-1 B + D`` best on a few test frequencies is kept; the gain of the pencil candidate is matched at
    a test point (no library call returns it).
    """
    A, B, C, D = (np.asarray(m, dtype=float) for m in (A, B, C, D))
    n = A.shape[0]
    p = np.linalg.eigvals(A)
    scale = 1.0 + np.max(np.abs(p), initial=0.0)
    wt = np.geomspace(1e-2, 1.0, 7) * (scale if ts is None else math.pi / ts) * 0.987
    xt = np.exp(1j * wt * ts) if ts is not None else 1j * wt
    href = np.array([(C @ np.linalg.solve(x * np.eye(n) - A, B))[0, 0] + D[0, 0] for x in xt])
    cands = []
    z1, p1, k1 = _ss2zpk(A, B, C, D)
    cands.append((np.asarray(z1, complex), np.asarray(p1, complex), float(np.real(k1))))

    def err(c) -> float:
        z, pp, k = c
        h = k * np.prod(xt[:, None] - z, axis=1) / np.prod(xt[:, None] - pp, axis=1)
        return float(np.max(np.abs(h / href - 1.0)))

    if err(cands[0]) < 1e-10:
        return cands[0]
    import control

    sys = control.ss(A, B, C, D) if ts is None else control.ss(A, B, C, D, ts)
    z2 = np.asarray(sys.zeros(), dtype=complex)
    z2 = z2[np.abs(z2) < 1e10 * scale]
    x0 = (1.7 + 0.3j) if ts is not None else (0.61 + 1.3j) * scale
    h0 = complex((C @ np.linalg.solve(x0 * np.eye(n) - A, B))[0, 0] + D[0, 0])
    cands.append((z2, p, float((h0 * np.prod(x0 - p) / np.prod(x0 - z2)).real)))
    return min(cands, key=err)


def _controller_ss(design: Design, ts: float | None, method: str = "zoh") -> control.StateSpace:
    return design.controller_ss() if ts is None else design.discretize(ts, method=method).controller_ss()


def _controller_matrices(design: Design, ts: float | None,
                         method: str = "zoh") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(Ac, Bc, Cc, Dc)`` (2-D float arrays) of the controller :func:`_controller_ss` builds, without
    python-control."""
    m = design.controller_matrices() if ts is None else design.discretize(ts, method=method).controller_matrices()
    Ac, Bc, Cc, Dc = (np.array(x, dtype=float) for x in m)
    n = Ac.shape[0]
    return Ac, Bc.reshape(n, 1), Cc.reshape(1, n), Dc.reshape(1, 1)


def loop(design: Design, plant: Plant | None = None, ts: float | None = None, method: str = "zoh") -> Loop:
    """The loop W = Gc·Gp and the closed-loop maps S, T, Ge (40), Gd (41), Gn (42).

    Parameters
    ----------
    design : Design
        The controller design (its own plant is the default ``plant``).
    plant : Plant, optional
        The plant the loop is closed around (default ``design.plant``).
    ts : float, optional
        Sampling time [s]: the discrete controller with the ZOH plant (dt = ts); None for the continuous loop.
    method : {"zoh", "euler"}
        Discretisation of the controller (``design.discretize(ts, method=method)``); the plant is always ZOH.

    Returns
    -------
    Loop
    """
    import control

    plant, ts = _checked(design, plant, ts, method)
    pp = _plant_parts(plant, ts)
    dt = {} if ts is None else {"dt": ts}
    Gp = control.ss(pp.A, pp.B, pp.C, 0.0, inputs="tau", outputs="theta1", name="Gp", **dt)
    Gc = _controller_ss(design, ts, method)
    W = control.series(Gc, Gp)
    one = control.ss([], [], [], [[1.0]], **dt)

    def named(sys, name: str, inp: str, out: str):  # python-control's interconnections drop the signal names
        return control.ss(sys, inputs=inp, outputs=out, name=name)

    S = named(control.feedback(one, W), "S", "r", "e")
    return Loop(W=named(W, "W", "e", "theta1"), S=S, T=named(control.feedback(W, one), "T", "r", "theta1"), Ge=S,
                Gd=named(control.feedback(Gp, Gc), "Gd", "d", "theta1"),
                Gn=named(control.feedback(Gc, Gp), "Gn", "n", "tau"), Gc=Gc, Gp=Gp, ts=ts)


# ---------------------------------------------------------------------------------------------------------------
# the loop in factored form: accurate magnitude and a continuous (unwrapped) phase between boundary poles
@dataclass(frozen=True, eq=False)
class _Factored:
    zeros: np.ndarray
    poles: np.ndarray
    gain: float
    ts: float | None
    boundary: tuple[float, ...]  # frequencies [rad/s] > 0 of poles on the stability boundary

    def point(self, w):
        w = np.asarray(w, dtype=float)
        return np.exp(1j * w * self.ts) if self.ts is not None else 1j * w

    def log_mag(self, w):
        """ln |W| at ω (array)."""
        x = self.point(w)[..., None]
        return (math.log(abs(self.gain)) + np.sum(np.log(np.abs(x - self.zeros)), axis=-1)
                - np.sum(np.log(np.abs(x - self.poles)), axis=-1))

    def phase(self, w):
        """arg W at ω [rad], a sum of factor angles: continuous except at boundary poles."""
        x = self.point(w)[..., None]
        return ((0.0 if self.gain > 0 else math.pi) + np.sum(np.angle(x - self.zeros), axis=-1)
                - np.sum(np.angle(x - self.poles), axis=-1))

    def value(self, w):
        return np.exp(self.log_mag(w) + 1j * self.phase(w))

    def _point1(self, w: float) -> complex:
        return cmath.exp(1j * w * self.ts) if self.ts is not None else 1j * w

    def log_mag1(self, w: float) -> float:
        """Scalar ln |W| (plain Python: the root finders call it thousands of times)."""
        x = self._point1(w)
        return (math.log(abs(self.gain)) + sum(math.log(abs(x - z)) for z in self.zeros.tolist())
                - sum(math.log(abs(x - p)) for p in self.poles.tolist()))

    def phase1(self, w: float) -> float:
        """Scalar arg W [rad], the same sum of factor angles as :meth:`phase`."""
        x = self._point1(w)
        return ((0.0 if self.gain > 0 else math.pi) + sum(cmath.phase(x - z) for z in self.zeros.tolist())
                - sum(cmath.phase(x - p) for p in self.poles.tolist()))

    def w_max(self) -> float:
        return math.pi / self.ts if self.ts is not None else 1e3 * max(_mode_freqs(self).fastest, 1.0)


def _on_boundary(p: np.ndarray, ts: float | None) -> np.ndarray:
    """Mask of the poles within ``_BOUNDARY_RTOL`` of the stability boundary."""
    if ts is None:
        return np.abs(p.real) <= _BOUNDARY_RTOL * np.maximum(1.0, np.abs(p))
    return np.abs(np.abs(p) - 1.0) <= _BOUNDARY_RTOL


def _snap(p: np.ndarray, ts: float | None) -> np.ndarray:
    """Poles moved exactly onto the stability boundary when within ``_BOUNDARY_RTOL`` (:func:`_on_boundary`)."""
    p = np.array(p, dtype=complex)
    on = _on_boundary(p, ts)
    p[on] = 1j * p[on].imag if ts is None else np.exp(1j * np.angle(p[on]))
    return p


@dataclass(frozen=True, eq=False)
class _FactoredLoop:
    """The loop W in factored form (``zpk``) and as a series state-space realisation (A, B, C; D = 0)."""

    zpk: _Factored
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    def closed_loop_poles(self, gain: complex = 1.0) -> np.ndarray:
        """Eigenvalues of ``A − gain·B·C``: the poles of the loop closed around ``gain·W``."""
        return np.linalg.eigvals(self.A - gain * (self.B @ self.C))


def _factored(design: Design, plant: Plant, ts: float | None, method: str = "zoh") -> _FactoredLoop:
    """The loop W = Gc·Gp, factored and realised (the controller first: state ``x = [xc, xp]``)."""
    pp = _plant_parts(plant, ts)
    Ac, Bc, Cc, Dc = _controller_matrices(design, ts, method)
    zc, pc, kc = _zpk(Ac, Bc, Cc, Dc, ts)
    zeros = np.concatenate([np.asarray(zc, complex), pp.zeros])
    raw = np.concatenate([np.asarray(pc, complex), pp.poles])
    poles, on = _snap(raw, ts), _on_boundary(raw, ts)
    wb = np.abs(poles[on].imag) if ts is None else np.abs(np.angle(poles[on])) / ts
    bw = sorted({float(w) for w in wb if w > 0.0})
    fac = _Factored(zeros=zeros, poles=poles, gain=float(np.real(kc)) * pp.gain, ts=ts, boundary=tuple(bw))
    nc, npl = Ac.shape[0], pp.A.shape[0]
    A = np.block([[Ac, np.zeros((nc, npl))], [pp.B @ Cc, pp.A]])
    B = np.vstack([Bc, pp.B @ Dc])
    C = np.hstack([np.zeros((1, nc)), pp.C])
    return _FactoredLoop(fac, A, B, C)


@dataclass(frozen=True)
class _Modes:
    """Natural frequencies of the poles and zeros of a factored loop."""

    fastest: float  # largest nonzero natural frequency [rad/s] (1 if there is none)
    slowest: float  # smallest nonzero natural frequency [rad/s] (1 if there is none)
    modes: list[tuple[float, float]]  # (ω_n, ζ) of every pole and zero with ω_n > 0


def _mode_freqs(fac: _Factored) -> _Modes:
    """:class:`_Modes` of all poles and zeros of ``fac``."""
    out = []
    for r in np.concatenate([fac.zeros, fac.poles]):
        if fac.ts is None:
            wn, zeta = abs(r), (-r.real / abs(r) if abs(r) > 0 else 1.0)
        else:
            if abs(r) == 0:
                continue
            s = np.log(r) / fac.ts
            wn, zeta = abs(s), (-s.real / abs(s) if abs(s) > 0 else 1.0)
        if wn > 0 and math.isfinite(wn):
            out.append((float(wn), float(zeta)))
    wns = [w for w, _ in out] or [1.0]
    return _Modes(max(wns), min(wns), out)


def _segments(fac: _Factored) -> list[np.ndarray]:
    """Frequency grids of the pieces between boundary poles: log-spaced plus dense across light modes."""
    mf = _mode_freqs(fac)
    lo = 1e-3 * mf.slowest
    hi = fac.w_max() * (1.0 - 1e-9) if fac.ts is not None else 1e3 * mf.fastest
    n = max(int(_PER_DECADE * math.log10(hi / lo)), 50)
    pts = [np.geomspace(lo, hi, n)]
    for wn, zeta in mf.modes:
        z = min(max(abs(zeta), 1e-6), 0.5)
        pts.append(wn * (1.0 + z * np.linspace(-8.0, 8.0, _PER_MODE)))
    grid = np.unique(np.concatenate(pts))
    grid = grid[(grid >= lo) & (grid <= hi)]
    cuts = [0.0, *fac.boundary, math.inf]
    segs = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        eps_a, eps_b = a * 1e-9, (b * 1e-9 if math.isfinite(b) else 0.0)
        g = grid[(grid > a + eps_a) & (grid < b - eps_b)]
        extra = [x for x in ((a + 1e3 * eps_a) if a > 0 else None, (b - 1e3 * eps_b) if math.isfinite(b) else None)
                 if x is not None and lo <= x <= hi]
        g = np.unique(np.concatenate([g, extra]))
        if g.size >= 2:
            segs.append(g)
    return segs


def _roots(f, grid: np.ndarray, values: np.ndarray) -> list[float]:
    """All sign changes of f on the grid, refined with Brent's method."""
    out = []
    s = np.sign(values)
    for i in np.flatnonzero(s == 0):
        out.append(float(grid[i]))
    for i in np.flatnonzero(s[:-1] * s[1:] < 0):
        out.append(float(optimize.brentq(f, grid[i], grid[i + 1], xtol=1e-12 * grid[i], rtol=1e-15)))
    return out


def _crossings(fac: _Factored) -> list[Crossing]:
    """Every gain crossing (value: phase margin there, deg) and phase crossing (value: gain margin there, dB)."""
    out = []
    for g in _segments(fac):
        lm = fac.log_mag(g)
        for w in _roots(fac.log_mag1, g, lm):
            ph = fac.phase1(w)
            pm = math.degrees((ph + math.pi) % (2 * math.pi))
            pm = pm - 360.0 if pm > 180.0 else pm
            out.append(Crossing("gain", w, pm))
        ph = fac.phase(g)
        # crossings of −180° + 360°·m: count levels between consecutive grid phases
        q = (ph + math.pi) / (2 * math.pi)
        for m in range(int(math.floor(q.min())), int(math.ceil(q.max())) + 1):
            vals = q - m
            for w in _roots(lambda x, m=m: (fac.phase1(x) + math.pi) / (2 * math.pi) - m, g, vals):
                out.append(Crossing("phase", w, -20.0 * fac.log_mag1(w) / math.log(10.0)))
    out.sort(key=lambda c: (c.omega, c.kind))
    return out


def _disk(fac: _Factored) -> tuple[float, float]:
    """(max_ω |S − T|, ω at the max): the two largest local grid maxima refined by a bounded search in log ω."""
    cands = []
    for g in _segments(fac):
        W = fac.value(g)
        v = np.abs((1.0 - W) / (1.0 + W))
        peaks = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])) + 1
        cands += [(float(v[i]), g[i - 1], g[i], g[i + 1]) for i in peaks]
    best, wbest = 1.0, math.inf  # |S − T| → 1 as ω → ∞ and at boundary poles
    z, p, k = fac.zeros, fac.poles, fac.gain

    def neg(lw: float) -> float:
        x = fac.point(math.exp(lw))
        w = k * np.prod(x - z) / np.prod(x - p)
        return -abs((1.0 - w) / (1.0 + w))

    for v, a, wi, b in sorted(cands, key=lambda c: c[0])[-2:]:
        res = optimize.minimize_scalar(neg, bounds=(math.log(a), math.log(b)), method="bounded",
                                       options={"xatol": 1e-9})
        cand, wc = max((-float(res.fun), math.exp(res.x)), (v, float(wi)))
        if cand > best:
            best, wbest = cand, wc
    return best, wbest


# ---------------------------------------------------------------------------------------------------------------
# results
@dataclass(frozen=True)
class Crossing:
    """One crossing of the loop's frequency response.

    Attributes
    ----------
    kind : {"gain", "phase"}
        ``gain``: ``|W| = 1``; ``phase``: ``arg W = −180° (mod 360°)``.
    omega : float
        Frequency [rad/s].
    value : float
        For a gain crossing the phase margin there [deg] in (−180, 180]; for a phase crossing the gain margin
        there [dB] (``−20 log10 |W|``; negative when |W| > 1).
    """

    kind: str
    omega: float
    value: float

    def to_dict(self) -> dict:
        return {"kind": self.kind, "omega": self.omega, "value": self.value}


@dataclass(frozen=True)
class MarginResult:
    """Stability verdict and margins of one loop; all margin fields are None when the loop is unstable.

    Attributes
    ----------
    observer : str
        Observer name of the design.
    wc, wo : float
        Design bandwidths [rad/s].
    wr : tuple of float
        Resonant frequencies [rad/s] (empty for GPIO).
    ts : float or None
        Sampling time of the analysed loop (None: continuous).
    stable : bool
        All closed-loop poles strictly inside the stability region.
    closed_loop_poles : tuple of complex
        Poles of 1/(1+W) (s-plane, or z-plane when ``ts`` is set).
    unstable_poles : tuple of complex
        Closed-loop poles on or outside the stability boundary.
    gm_upper_db, gm_lower_db : float or None
        +GM at the first phase crossing above ``w_gc``; −GM at the last one below (None when there is none).
    pm_deg : float or None
        Phase margin at ``w_gc`` [deg].
    w_gc : float or None
        The gain crossing with the smallest |phase margin| [rad/s].
    gain_interval_db : tuple of float or None
        The exact range (lo, hi) [dB] of a real loop-gain change that keeps the loop stable: the phase
        crossings nearest to 0 dB on either side. It differs from (``gm_lower_db``, ``gm_upper_db``) when a
        phase crossing other than the one the definitions pick is closer (several gain crossings).
    disk_margin : float or None
        Balanced (skew 0) disk margin α = 2 / max |S − T|.
    disk_gain_interval_db : tuple of float or None
        Gain variation (lo, hi) [dB] that α guarantees.
    disk_phase_deg : float or None
        Phase variation ± [deg] that α guarantees.
    disk_omega : float or None
        Frequency of max |S − T| [rad/s] (inf when the supremum is the high-frequency limit).
    delay_margin_s : float or None
        Smallest extra loop delay [s] that brings a gain crossing to −180°.
    crossings : tuple of Crossing
        Every gain and phase crossing, by frequency.
    """

    observer: str
    wc: float
    wo: float
    wr: tuple[float, ...]
    ts: float | None
    stable: bool
    closed_loop_poles: tuple[complex, ...]
    unstable_poles: tuple[complex, ...]
    gm_upper_db: float | None = None
    gm_lower_db: float | None = None
    pm_deg: float | None = None
    w_gc: float | None = None
    gain_interval_db: tuple[float, float] | None = None
    disk_margin: float | None = None
    disk_gain_interval_db: tuple[float, float] | None = None
    disk_phase_deg: float | None = None
    disk_omega: float | None = None
    delay_margin_s: float | None = None
    crossings: tuple[Crossing, ...] = field(default=())

    def to_dict(self) -> dict:
        """The plain-data row of ``eadrc margins --json`` (keys :data:`ROW_KEYS`, plus ts and unstable poles)."""
        fin = lambda x: None if x is None or not math.isfinite(x) else float(x)  # noqa: E731
        row = {
            "observer": self.observer,
            "wc": self.wc,
            "wo": self.wo,
            "wr": list(self.wr),
            "gm_upper_db": fin(self.gm_upper_db),
            "gm_lower_db": fin(self.gm_lower_db),
            "pm_deg": fin(self.pm_deg),
            "w_gc": fin(self.w_gc),
            "disk_margin": fin(self.disk_margin),
            "delay_margin_s": fin(self.delay_margin_s),
            "gain_interval_db": None if self.gain_interval_db is None else [fin(x) for x in self.gain_interval_db],
            "stable": self.stable,
            "crossings": [c.to_dict() for c in self.crossings] if self.stable else None,
            "ts": self.ts,
        }
        if not self.stable:
            row["unstable_poles"] = [[p.real, p.imag] for p in self.unstable_poles]
        return row


def closed_loop_poles(design: Design, plant: Plant | None = None, ts: float | None = None,
                      gain: complex = 1.0, method: str = "zoh") -> np.ndarray:
    """Poles of the loop closed around ``gain·W`` (``gain`` may be complex: a pure phase rotation).

    Eigenvalues of ``A − gain·B·C`` of the series realisation of W (strictly proper, D = 0); ``method`` is the
    controller's discretisation (with ``ts``).
    """
    plant, ts = _checked(design, plant, ts, method)
    return _factored(design, plant, ts, method).closed_loop_poles(gain)


def is_stable(poles: np.ndarray, ts: float | None) -> bool:
    """Strictly inside the stability region: Re p < 0 (continuous) or |p| < 1 (discrete)."""
    poles = np.asarray(poles)
    return bool(np.all(np.abs(poles) < 1.0)) if ts is not None else bool(np.all(poles.real < 0.0))


def loop_response(design: Design, omega, plant: Plant | None = None, ts: float | None = None,
                  method: str = "zoh") -> np.ndarray:
    """W(jω) (or W(e^{jωTs})) on ``omega`` [rad/s], from the factored loop (``method``: the controller's)."""
    plant, ts = _checked(design, plant, ts, method)
    return _factored(design, plant, ts, method).zpk.value(np.asarray(omega, dtype=float))


def margins(design: Design, plant: Plant | None = None, ts: float | None = None,
            method: str = "zoh") -> MarginResult:
    """Closed-loop stability and all margins of W = Gc·Gp (see the module docstring for the definitions).

    Parameters
    ----------
    design : Design
        The controller design.
    plant : Plant, optional
        Plant the loop is closed around (default ``design.plant``).
    ts : float, optional
        Sampling time [s] of the sampled loop (discrete controller + ZOH plant); None: continuous.
    method : {"zoh", "euler"}
        Discretisation of the controller with ``ts`` (``design.discretize(ts, method=method)``; default zoh).

    Returns
    -------
    MarginResult
    """
    plant, ts = _checked(design, plant, ts, method)
    fl = _factored(design, plant, ts, method)
    cl = fl.closed_loop_poles()
    cl = cl[np.lexsort((cl.imag, cl.real))]
    stable = is_stable(cl, ts)
    bad = cl[np.abs(cl) >= 1.0] if ts is not None else cl[cl.real >= 0.0]
    base = dict(observer=design.observer.name, wc=float(design.wc), wo=float(design.wo),
                wr=tuple(float(w) for w in design.wr), ts=ts, stable=stable,
                closed_loop_poles=tuple(complex(p) for p in cl), unstable_poles=tuple(complex(p) for p in bad))
    if not stable:
        return MarginResult(**base)
    cr = _crossings(fl.zpk)
    return MarginResult(**base, **_crossing_margins(cr), **_disk_margins(fl.zpk), crossings=tuple(cr))


def _crossing_margins(cr: list[Crossing]) -> dict:
    """The :class:`MarginResult` fields read off the crossings: gain, phase and delay margins, stable gain range."""
    gains = [c for c in cr if c.kind == "gain"]
    phases = [c for c in cr if c.kind == "phase"]
    w_gc = pm = gm_up = gm_lo = None
    if gains:
        g = min(gains, key=lambda c: abs(c.value))
        w_gc, pm = g.omega, g.value
        delay = min(math.radians(c.value % 360.0) / c.omega for c in gains)
        above = [c for c in phases if c.omega > w_gc]
        below = [c for c in phases if c.omega < w_gc]
        gm_up = above[0].value if above else math.inf
        gm_lo = below[-1].value if below else -math.inf
    else:  # |W| never crosses 1: no phase margin, no delay can destabilise through a crossing
        delay = math.inf
    interval_k = (max((c.value for c in phases if c.value < 0), default=-math.inf),
                  min((c.value for c in phases if c.value > 0), default=math.inf))
    return dict(gm_upper_db=gm_up, gm_lower_db=gm_lo, pm_deg=pm, w_gc=w_gc, gain_interval_db=interval_k,
                delay_margin_s=delay)


def _disk_margins(fac: _Factored) -> dict:
    """The :class:`MarginResult` fields of the balanced disk margin: α and the gain and phase variations it
    guarantees."""
    peak, wpeak = _disk(fac)
    alpha = 2.0 / peak
    lo_hi = ((1 - alpha / 2) / (1 + alpha / 2), (1 + alpha / 2) / (1 - alpha / 2) if alpha < 2 else math.inf)
    interval = (20 * math.log10(lo_hi[0]) if lo_hi[0] > 0 else -math.inf,
                20 * math.log10(lo_hi[1]) if math.isfinite(lo_hi[1]) else math.inf)
    return dict(disk_margin=alpha, disk_gain_interval_db=interval,
                disk_phase_deg=math.degrees(2 * math.atan(alpha / 2)), disk_omega=wpeak)


def paper_grid(wc: float) -> list[Design]:
    """The designs of the paper's Table 1 (wc = 10) or Table 2 (wc = 20): GPIO and RESO ωr ∈ {4, 16, 32}, ωo ∈
    {8, 16, 24}·ωc (12 designs), ordered by ωo, then GPIO before RESO, then ωr."""
    from ..design import as_design

    out = []
    for f in (8, 16, 24):
        out.append(as_design("gpio", wc=wc, wo=f * wc))
        for wr in (4.0, 16.0, 32.0):
            out.append(as_design("reso", wc=wc, wo=f * wc, wr=(wr,)))
    return out


# ---------------------------------------------------------------------------------------------------------------
# frequency responses of the closed-loop maps (for figures and tables)
@dataclass(frozen=True, eq=False)
class ClosedLoopMaps:
    """Frequency responses on ``omega`` [rad/s] (complex arrays): W, S, T, Ge (40), Gd (41), Gn (42), Gc, Gp.

    ``W_phase`` is the continuous (unwrapped between boundary poles) phase of W [rad].
    """

    omega: np.ndarray
    W: np.ndarray
    W_phase: np.ndarray
    S: np.ndarray
    T: np.ndarray
    Ge: np.ndarray
    Gd: np.ndarray
    Gn: np.ndarray
    Gc: np.ndarray
    Gp: np.ndarray


def closed_loop_maps(design: Design, omega, plant: Plant | None = None, ts: float | None = None,
                     method: str = "zoh") -> ClosedLoopMaps:
    """Evaluate the loop's closed-loop maps at ``omega`` from the factored controller and plant.

    ``method`` is the controller's discretisation with ``ts`` (default zoh).
    """
    plant, ts = _checked(design, plant, ts, method)
    omega = np.asarray(omega, dtype=float)
    if np.any(~np.isfinite(omega)) or np.any(omega < 0):
        raise InputError("omega must contain finite frequencies >= 0 [rad/s]")
    pp = _plant_parts(plant, ts)
    zc, pc, kc = _zpk(*_controller_matrices(design, ts, method), ts)
    fp = _Factored(zeros=pp.zeros, poles=_snap(pp.poles, ts), gain=pp.gain, ts=ts, boundary=())
    fc = _Factored(zeros=np.asarray(zc, complex), poles=_snap(pc, ts), gain=float(np.real(kc)), ts=ts, boundary=())
    with np.errstate(divide="ignore", invalid="ignore"):
        gp, gc = fp.value(omega), fc.value(omega)
        w = gp * gc
        s = 1.0 / (1.0 + w)
    return ClosedLoopMaps(omega=omega, W=w, W_phase=fp.phase(omega) + fc.phase(omega), S=s, T=w * s, Ge=s,
                          Gd=gp * s, Gn=gc * s, Gc=gc, Gp=gp)

