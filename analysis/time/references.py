"""Reference trajectories θ1*(t) with their first two derivatives.

Every reference is a frozen :class:`Reference` evaluated on a time grid by :meth:`Reference.evaluate`, which
returns ``r, ṙ, r̈`` (the simulator needs r̈ for the "true" total disturbance of Fig. 10f), and by
:meth:`Reference.derivatives` up to any order (a plant of relative degree n needs r … r^(n)).

* :func:`harmonic` — the paper's reference, ``A·sin(2π f t + φ) + offset`` (defaults: the ECP 205a's 0.5 rad at
  2.44 Hz; :func:`plant_harmonic` takes amplitude and frequency from a plant's defaults);
* :func:`polynomial` — rest-to-rest quintic moves through way points (smooth up to r̈);
* :func:`samples` — a user array, interpolated by a cubic spline (``scipy.interpolate.CubicSpline``).

Examples
--------
>>> import numpy as np
>>> r = harmonic(amplitude=0.5)
>>> float(np.round(r.evaluate(np.array([0.1]))[0][0], 4))
0.4996
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.interpolate

from ...design import PAPER_WR, InputError
from ...design._validate import finite, nonnegative, positive

__all__ = ["Reference", "harmonic", "plant_harmonic", "polynomial", "samples", "PAPER_FREQ_HZ", "PAPER_AMPLITUDE"]

PAPER_FREQ_HZ = PAPER_WR / (2.0 * math.pi)
"""Frequency of the paper's harmonic reference [Hz] (2.44 Hz: the design stage's ω̂_r = 2π·2.44 rad/s)."""
PAPER_AMPLITUDE = 0.5
"""Amplitude used for the harmonic reference [rad] (the paper's figures show about ±0.5 rad; an assumption)."""


@dataclass(frozen=True, eq=False)
class Reference:
    """A reference trajectory.

    Attributes
    ----------
    name : str
        Short description (shown in plots and JSON).
    fn : callable
        ``fn(t: ndarray) -> (r, rd, rdd)`` (each an ndarray shaped like ``t``).
    higher : callable or None
        ``higher(t, k) -> r^(k)`` for k >= 3 (None: the reference gives no derivative beyond r̈).
    """

    name: str
    fn: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]] = field(repr=False)
    higher: Callable[[np.ndarray, int], np.ndarray] | None = field(default=None, repr=False)

    def derivatives(self, t: np.ndarray, order: int) -> tuple[np.ndarray, ...]:
        """``(r, ṙ, …, r^(order))`` on the times ``t`` [s] (``order`` + 1 arrays).

        Raises
        ------
        InputError
            ``order`` > 2 for a reference without :attr:`higher`.
        """
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
            raise InputError(f"order must be an integer >= 0, got {order!r}")
        t = np.asarray(t, dtype=float)
        out = self.evaluate(t)[: order + 1]
        if order <= 2:
            return out
        if self.higher is None:
            raise InputError(f"reference {self.name!r} gives derivatives up to 2, the plant's order needs {order} "
                             "(use harmonic, polynomial or samples)")
        more = tuple(np.broadcast_to(np.asarray(self.higher(t, k), float), t.shape).copy()
                     for k in range(3, order + 1))
        return out + more

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(r, ṙ, r̈)`` on the times ``t`` [s]."""
        t = np.asarray(t, dtype=float)
        r, rd, rdd = self.fn(t)
        return (np.broadcast_to(np.asarray(r, float), t.shape).copy(),
                np.broadcast_to(np.asarray(rd, float), t.shape).copy(),
                np.broadcast_to(np.asarray(rdd, float), t.shape).copy())


def harmonic(amplitude: float = PAPER_AMPLITUDE, freq_hz: float = PAPER_FREQ_HZ, phase: float = 0.0,
             offset: float = 0.0, fade_in: float = 0.0, unit: str = "rad") -> Reference:
    """``amplitude·sin(2π·freq_hz·t + phase) + offset``; ``freq_hz`` > 0 (``unit``: the output's, for the name).

    ``fade_in`` > 0 [s] multiplies the sine by a quintic ramp from 0 to 1 over ``[0, fade_in]`` (zero slope
    and curvature at both ends), so the run starts at rest instead of with a velocity step.
    """
    a, f = finite("amplitude", amplitude), positive("freq_hz", freq_hz)
    ph, off = finite("phase", phase), finite("offset", offset)
    tf = nonnegative("fade_in", fade_in)
    w = 2 * math.pi * f

    def fn(t):
        arg = w * t + ph
        g, gd, gdd = a * np.sin(arg), a * w * np.cos(arg), -a * w * w * np.sin(arg)
        if tf > 0:
            s = np.clip(t / tf, 0.0, 1.0)
            inside = (t > 0) & (t < tf)
            e = 10 * s**3 - 15 * s**4 + 6 * s**5
            ed = np.where(inside, (30 * s**2 - 60 * s**3 + 30 * s**4) / tf, 0.0)
            edd = np.where(inside, (60 * s - 180 * s**2 + 120 * s**3) / tf**2, 0.0)
            g, gd, gdd = e * g, ed * g + e * gd, edd * g + 2 * ed * gd + e * gdd
        return g + off, gd, gdd

    ramp = np.polynomial.Polynomial([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])

    def higher(t, k):
        # Leibniz rule on (fade-in ramp) × sine: the k-th derivative of the sine is a·w^k·sin(arg + kπ/2)
        arg = w * t + ph
        sine = [a * w**j * np.sin(arg + j * math.pi / 2) for j in range(k + 1)]
        if tf <= 0:
            return sine[k]
        s = np.clip(t / tf, 0.0, 1.0)
        inside = (t > 0) & (t < tf)
        total = ramp(s) * sine[k]
        for j in range(1, k + 1):
            ej = np.where(inside, ramp.deriv(j)(s) / tf**j, 0.0)
            total = total + math.comb(k, j) * ej * sine[k - j]
        return total

    fade = f", {tf:g} s fade-in" if tf > 0 else ""
    return Reference(f"harmonic {a:g} {unit} at {f:g} Hz{fade}", fn, higher)


def plant_harmonic(plant, amplitude: float | None = None, freq_hz: float | None = None, *, wr: float | None = None,
                   fade_in: float = 0.0) -> Reference:
    """The experiments' sinusoidal reference for ``plant``: :func:`harmonic` with the amplitude and frequency given,
    else the plant's :class:`~eadrc.design.plants.PlantDefaults` (``reference_amplitude`` in the output's unit,
    ``reference_hz``; the ECP 205a: 0.5 rad at 2.44 Hz).

    Without a ``reference_hz`` the frequency follows the design's resonant frequency ``wr`` [rad/s] (the RESO is
    tuned to the harmonic it tracks: f = ω_r/2π). Without an amplitude (given or the plant's), or without any
    frequency, :class:`InputError` names what must be given.
    """
    known = plant.defaults
    if amplitude is None:
        amplitude = known.reference_amplitude
        if amplitude is None:
            raise InputError(f"amplitude must be given ({plant.output_unit}): the plant has no default "
                             "reference_amplitude")
    if freq_hz is None:
        freq_hz = known.reference_hz
        if freq_hz is None:
            if wr is None:
                raise InputError("reference_hz must be given (Hz): the plant has no default reference_hz and the "
                                 "design no resonant frequency wr to follow")
            freq_hz = positive("wr", wr) / (2.0 * math.pi)
    return harmonic(amplitude, freq_hz, fade_in=fade_in, unit=plant.output_unit)


def polynomial(points: Sequence[float], durations: Sequence[float], start: float = 0.0) -> Reference:
    """Rest-to-rest quintic moves from ``start`` through ``points``, move ``i`` lasting ``durations[i]`` [s].

    Each move is ``p0 + (p1 − p0)·(10σ³ − 15σ⁴ + 6σ⁵)``, σ = (t − t_i)/T_i: zero velocity and acceleration at
    both ends. The last point is held afterwards; before t = 0 the reference is ``start``.
    """
    pts = [finite("start", start)] + [finite(f"points[{i}]", p) for i, p in enumerate(points)]
    durs = [finite(f"durations[{i}]", d) for i, d in enumerate(durations)]
    if len(durs) != len(pts) - 1 or not durs:
        raise InputError(f"durations must have one entry per point ({len(pts) - 1}), got {len(durs)}")
    durs = [positive(f"durations[{i}]", d) for i, d in enumerate(durs)]
    t_starts = np.concatenate([[0.0], np.cumsum(durs)])

    def fn(t):
        r = np.full(t.shape, pts[-1])
        rd = np.zeros(t.shape)
        rdd = np.zeros(t.shape)
        r[t < 0] = pts[0]
        for i, T in enumerate(durs):
            m = (t >= t_starts[i]) & (t < t_starts[i + 1])
            s = (t[m] - t_starts[i]) / T
            d = pts[i + 1] - pts[i]
            r[m] = pts[i] + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
            rd[m] = d * (30 * s**2 - 60 * s**3 + 30 * s**4) / T
            rdd[m] = d * (60 * s - 180 * s**2 + 120 * s**3) / T**2
        return r, rd, rdd

    quintic = np.polynomial.Polynomial([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])

    def higher(t, k):
        out = np.zeros(t.shape)
        for i, T in enumerate(durs):
            m = (t >= t_starts[i]) & (t < t_starts[i + 1])
            out[m] = (pts[i + 1] - pts[i]) * quintic.deriv(k)((t[m] - t_starts[i]) / T) / T**k
        return out

    return Reference(f"quintic through {list(points)}", fn, higher)


def samples(t: Sequence[float], r: Sequence[float], name: str = "samples") -> Reference:
    """A user array ``r(t)`` (strictly increasing ``t``, at least 4 samples), cubic-spline interpolated.

    Outside ``[t[0], t[-1]]`` the end values are held (zero derivatives).
    """
    t = np.asarray(t, dtype=float)
    r = np.asarray(r, dtype=float)
    if t.ndim != 1 or t.shape != r.shape or t.size < 4:
        raise InputError(f"t and r must be 1-D arrays of the same length >= 4, got {t.shape} and {r.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(r))):
        raise InputError("t and r must be finite")
    if np.any(np.diff(t) <= 0):
        raise InputError("t must be strictly increasing")
    sp = scipy.interpolate.CubicSpline(t, r, bc_type="natural")
    d1, d2 = sp.derivative(1), sp.derivative(2)

    def fn(tt):
        inside = (tt >= t[0]) & (tt <= t[-1])
        out = np.where(tt < t[0], r[0], r[-1]).astype(float)
        out[inside] = sp(tt[inside])
        rd = np.zeros(tt.shape)
        rdd = np.zeros(tt.shape)
        rd[inside] = d1(tt[inside])
        rdd[inside] = d2(tt[inside])
        return out, rd, rdd

    d3 = sp.derivative(3)

    def higher(tt, k):
        out = np.zeros(tt.shape)
        inside = (tt >= t[0]) & (tt <= t[-1])
        if k == 3:
            out[inside] = d3(tt[inside])
        return out

    return Reference(name, fn, higher)
