"""The loop's frequency response as one protocol, :class:`LoopResponse`, with one vector API, and its two kinds.

* :class:`ModelResponse` — a loop (or one part of it) with a model: its values from the state spaces of its parts
  (:class:`~eadrc.analysis.frequency.zpk.StateSpaceResponse`), its zeros and poles for the grid, the boundary
  poles and the branch of the phase;
* :class:`MeasuredResponse` — W = Gc·[ZOH]·G on a measured band: the controller a :class:`ModelResponse`, the
  plant interpolated (log|G| and the unwrapped phase linear in log ω).

Every method takes ω as an array (a float is a 0-d array) and returns arrays of its shape; the margins and the
Nyquist count (:mod:`~eadrc.analysis.frequency.margin`, :mod:`~eadrc.analysis.frequency.nyquist`) see only the
protocol. The search grid of either (:meth:`LoopResponse.segments`) is cut at the poles on the stability boundary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .zpk import BOUNDARY_RTOL, StateSpaceResponse

__all__ = ["LoopResponse", "MeasuredResponse", "ModelResponse", "Modes", "mode_freqs", "on_boundary", "snap"]

# frequency grid: points per decade, and points across each lightly damped pole or zero
_PER_DECADE = 60
_PER_MODE = 41


class LoopResponse(Protocol):
    """What the margins and the Nyquist count need of a loop W: its values on the frequency axis, and the grid.

    Attributes
    ----------
    ts : float or None
        Sampling time (None: continuous).
    band_limited : bool
        True when W is known on its search grid only (a measurement: nothing is extrapolated beyond its band).
    """

    ts: float | None
    band_limited: bool

    def value(self, w) -> np.ndarray:
        """W at ω [rad/s] (complex, the shape of ``w``)."""

    def log_mag(self, w) -> np.ndarray:
        """ln |W| at ω (no under- or overflow of a product)."""

    def polar(self, w) -> tuple[np.ndarray, np.ndarray]:
        """(ln |W|, arg W) at ω, the argument modulo 2π."""

    def phase(self, w) -> np.ndarray:
        """arg W at ω [rad] on a branch continuous between the boundary poles."""

    def segments(self) -> list[np.ndarray]:
        """The search grids [rad/s] of the pieces between the poles on the stability boundary."""

    def multiplicity(self, w: float) -> int:
        """Number of poles (minus zeros) on the boundary at frequency ``w`` > 0."""


def _factor_angles(x: np.ndarray, roots: np.ndarray, ts: float | None) -> np.ndarray:
    """arg(x − r) for every root r (last axis), on a branch that is continuous in ω along the frequency axis
    (``x = jω``, or ``x = e^{jωTs}`` with ``0 < ωTs < π``) except where x passes through a root on it.

    The principal value jumps by 2π where ``x − r`` crosses the negative real axis away from r: for a root in the
    right half plane (continuous) or any root off the unit circle (discrete). Written with factors whose real
    part cannot change sign: ``jω − r = −(r − jω)`` for Re r > 0; ``x − r = x·(1 − r/x)`` for |r| < 1 and
    ``−r·(1 − x/r)`` for |r| > 1; on the unit circle ``e^{jθ} − e^{jθ_b} = 2j·sin((θ − θ_b)/2)·e^{j(θ + θ_b)/2}``.
    Equal to ``numpy.angle(x − r)`` modulo 2π; identical to it for the left-half-plane and imaginary-axis roots of
    the continuous loop.
    """
    x = np.asarray(x)[..., None]
    r = np.asarray(roots)
    if ts is None:
        rhp = r.real > 0
        if not np.any(rhp):
            return np.angle(x - r)
        return np.where(rhp, math.pi + np.angle(r - x), np.angle(x - r))
    th = np.angle(x)
    mag = np.abs(r)
    with np.errstate(divide="ignore", invalid="ignore"):
        inside = th + np.angle(1.0 - _quotient(r, x))
        outside = np.angle(-r) + np.angle(1.0 - _quotient(x, np.where(mag > 0, r, 1.0)))
    thb = np.angle(r)
    on = (th + thb) / 2 + math.pi / 2 * np.sign(np.sin((th - thb) / 2))
    return np.where(on_boundary(r, ts), on, np.where(mag < 1.0, inside, outside))


def _quotient(a, b) -> np.ndarray:
    """``a / b`` (complex arrays) rounded as Python's complex division (Smith's method, dividing by the
    denominator; numpy multiplies by its reciprocal, which can differ by an ulp)."""
    a, b = np.asarray(a, dtype=complex), np.asarray(b, dtype=complex)
    big_re = np.abs(b.real) >= np.abs(b.imag)
    ratio = np.where(big_re, b.imag / b.real, b.real / b.imag)
    denom = np.where(big_re, b.real + b.imag * ratio, b.real * ratio + b.imag)
    re = np.where(big_re, a.real + a.imag * ratio, a.real * ratio + a.imag) / denom
    im = np.where(big_re, a.imag - a.real * ratio, a.imag * ratio - a.real) / denom
    return re + 1j * im


def _sum_last(a: np.ndarray) -> np.ndarray:
    """The sum over the last axis, term by term from the first (the rounding of a plain loop, not numpy's pairwise
    one: the same at every ω whatever the shape of the grid)."""
    out = np.zeros(a.shape[:-1])
    for k in range(a.shape[-1]):
        out = out + a[..., k]
    return out


def on_boundary(p: np.ndarray, ts: float | None) -> np.ndarray:
    """Mask of the poles within ``BOUNDARY_RTOL`` of the stability boundary."""
    if ts is None:
        return np.abs(p.real) <= BOUNDARY_RTOL * np.maximum(1.0, np.abs(p))
    return np.abs(np.abs(p) - 1.0) <= BOUNDARY_RTOL


def snap(p: np.ndarray, ts: float | None) -> np.ndarray:
    """Poles moved exactly onto the stability boundary when within ``BOUNDARY_RTOL`` (:func:`on_boundary`)."""
    p = np.array(p, dtype=complex)
    on = on_boundary(p, ts)
    p[on] = 1j * p[on].imag if ts is None else np.exp(1j * np.angle(p[on]))
    return p


def boundary_frequencies(poles: np.ndarray, ts: float | None) -> tuple[float, ...]:
    """The frequencies [rad/s] > 0, sorted, of the (snapped) poles on the stability boundary."""
    on = on_boundary(poles, ts)
    wb = np.abs(poles[on].imag) if ts is None else np.abs(np.angle(poles[on])) / ts
    return tuple(sorted({float(w) for w in wb if w > 0.0}))


@dataclass(frozen=True, eq=False)
class ModelResponse:
    """A loop (or one part of it) with a model: its values from the state spaces of its parts (the product of
    their responses), its zeros and poles for the grid, the boundary poles and the branch of the phase."""

    zeros: np.ndarray
    poles: np.ndarray
    gain: float
    ts: float | None
    boundary: tuple[float, ...]  # frequencies [rad/s] > 0 of poles on the stability boundary
    parts: tuple[StateSpaceResponse, ...] = ()
    band_limited = False

    def point(self, w):
        """x = jω, or e^{jωTs}."""
        w = np.asarray(w, dtype=float)
        return np.exp(1j * w * self.ts) if self.ts is not None else 1j * w

    def value(self, w):
        """W at ω (array): the product of the parts' state-space responses."""
        out = np.ones(np.shape(w), dtype=complex)
        for r in self.parts:
            out = out * r(w)
        return out

    def log_mag(self, w):
        """ln |W| at ω (array), a sum over the parts (no under- or overflow of the product)."""
        return self.polar(w)[0]

    def polar(self, w):
        """(ln |W|, arg W) at ω (arrays; the argument modulo 2π), sums over the parts."""
        lm, ang = np.zeros(np.shape(w)), np.zeros(np.shape(w))
        for r in self.parts:
            v = r(w)
            with np.errstate(divide="ignore"):  # hypot: |v| rounded as Python's abs (numpy's may differ by 1 ulp)
                lm = lm + np.log(np.hypot(v.real, v.imag))
            ang = ang + np.angle(v)
        return lm, ang

    def branch(self, w):
        """A continuous branch of arg W at ω [rad] (array): the sum of the factor angles (:func:`_factor_angles`),
        continuous except at boundary poles."""
        x = self.point(w)
        return ((0.0 if self.gain > 0 else math.pi) + _sum_last(_factor_angles(x, self.zeros, self.ts))
                - _sum_last(_factor_angles(x, self.poles, self.ts)))

    def phase(self, w):
        """arg W at ω [rad] (array): the state-space phase on the branch of :meth:`branch` (which the zeros and
        poles give; the values never rest on them)."""
        br = self.branch(w)
        return br + np.angle(self.value(w) * np.exp(-1j * br))

    def w_max(self) -> float:
        """The top of the search grid: π/Ts, or 1000 × the fastest mode."""
        return math.pi / self.ts if self.ts is not None else 1e3 * max(mode_freqs(self).fastest, 1.0)

    def segments(self) -> list[np.ndarray]:
        """Frequency grids of the pieces between boundary poles: log-spaced plus dense across light modes."""
        mf = mode_freqs(self)
        lo = 1e-3 * mf.slowest
        hi = self.w_max() * (1.0 - 1e-9) if self.ts is not None else 1e3 * mf.fastest
        n = max(int(_PER_DECADE * math.log10(hi / lo)), 50)
        return split(np.concatenate([np.geomspace(lo, hi, n), *_mode_points(mf.modes)]), self.boundary, lo, hi)

    def multiplicity(self, w: float) -> int:
        """Number of poles (minus zeros) on the boundary at frequency ``w`` > 0."""
        x = complex(self.point(w))
        tol = 1e-7 * max(1.0, abs(x))
        return int(np.sum(np.abs(self.poles - x) <= tol) - np.sum(np.abs(self.zeros - x) <= tol))

    def integrators(self) -> int:
        """Poles at s = 0 (z = 1) minus zeros there."""
        o = 0.0 if self.ts is None else 1.0
        return int(np.sum(np.abs(self.poles - o) <= 1e-12) - np.sum(np.abs(self.zeros - o) <= 1e-12))

    def low_phase(self) -> float:
        """arg W on the real axis just right of s = 0 (outside z = 1): the start of the indentation there."""
        o = 0.0 if self.ts is None else 1.0
        keep_z = self.zeros[np.abs(self.zeros - o) > 1e-12]
        keep_p = self.poles[np.abs(self.poles - o) > 1e-12]
        v = self.gain * np.prod(o - keep_z) / np.prod(o - keep_p)
        return float(np.angle(v))


@dataclass(frozen=True, eq=False)
class MeasuredResponse:
    """W = Gc·[ZOH]·G on the measured band: the controller factored (exact), the plant interpolated (log|G| and the
    unwrapped phase linear in log ω), with ``ts`` the hold ``(1 − e^{−jωTs})/(jωTs)``."""

    ctrl: ModelResponse
    lw: np.ndarray  # ln ω of the measured points
    lmag: np.ndarray  # ln |G|
    phase_p: np.ndarray  # arg G [rad], unwrapped
    ts: float | None
    boundary: tuple[float, ...]
    lo: float
    hi: float
    band_limited = True

    def hold(self, w):
        """(ln |H|, arg H) of the zero-order hold (0, 0 for the continuous loop)."""
        if self.ts is None:
            return 0.0, 0.0
        x = np.asarray(w, dtype=float) * self.ts / 2
        return np.log(np.abs(np.sinc(x / math.pi))), -x

    def plant_phase(self, w):
        """arg of the measured plant [rad], interpolated, with the hold's."""
        return np.interp(np.log(w), self.lw, self.phase_p) + self.hold(w)[1]

    def log_mag(self, w):
        """ln |W| at ω (array)."""
        w = np.asarray(w, dtype=float)
        return self.ctrl.log_mag(w) + np.interp(np.log(w), self.lw, self.lmag) + self.hold(w)[0]

    def phase(self, w):
        """arg W at ω [rad] (array): the controller's continuous phase plus the measured one."""
        w = np.asarray(w, dtype=float)
        return self.ctrl.phase(w) + np.interp(np.log(w), self.lw, self.phase_p) + self.hold(w)[1]

    def value(self, w):
        """W at ω (array)."""
        return np.exp(self.log_mag(w) + 1j * self.phase(w))

    def polar(self, w):
        """(ln |W|, arg W) at ω (arrays)."""
        return self.log_mag(w), self.phase(w)

    def segments(self) -> list[np.ndarray]:
        """The measured points in the band plus dense points across the controller's modes, cut at its boundary
        poles."""
        modes = mode_freqs(self.ctrl).modes
        return split(np.concatenate([np.exp(self.lw), *_mode_points(modes)]), self.boundary, self.lo, self.hi)

    def multiplicity(self, w: float) -> int:
        """The controller's :meth:`ModelResponse.multiplicity` (a measured plant has no pole there)."""
        return self.ctrl.multiplicity(w)


@dataclass(frozen=True)
class Modes:
    """Natural frequencies of the poles and zeros of a factored loop."""

    fastest: float  # largest nonzero natural frequency [rad/s] (1 if there is none)
    slowest: float  # smallest nonzero natural frequency [rad/s] (1 if there is none)
    modes: list[tuple[float, float]]  # (ω_n, ζ) of every pole and zero with ω_n > 0


def mode_freqs(fac: ModelResponse) -> Modes:
    """:class:`Modes` of all poles and zeros of ``fac``."""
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
    return Modes(max(wns), min(wns), out)


def _mode_points(modes: list[tuple[float, float]]) -> list[np.ndarray]:
    """Grid points across each lightly damped mode: ``_PER_MODE`` points over ω_n·(1 ± 8ζ)."""
    pts = []
    for wn, zeta in modes:
        z = min(max(abs(zeta), 1e-6), 0.5)
        pts.append(wn * (1.0 + z * np.linspace(-8.0, 8.0, _PER_MODE)))
    return pts


def split(grid: np.ndarray, boundary: tuple[float, ...], lo: float, hi: float) -> list[np.ndarray]:
    """``grid`` within [lo, hi] cut at the ``boundary`` frequencies, each piece closed by a point at a relative
    distance 1e-6 from the boundary pole (pieces of fewer than two points dropped)."""
    grid = np.unique(grid)
    grid = grid[(grid >= lo) & (grid <= hi)]
    cuts = [0.0, *boundary, math.inf]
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
