"""The Nyquist criterion's count of closed-loop poles in the unstable region, from the loop's frequency response.

:func:`nyquist_count` sums Δarg(1 + W) over the positive-frequency half of the indented contour of any
:class:`~eadrc.analysis.frequency.response.LoopResponse`; :func:`phase_crossings` finds where W crosses the
negative real axis (shared with the margins).
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from ...design import Design, InputError
from ...design.plants import PlantBase
from .building import checked, factored, is_measured, measured
from .maps import closed_loop_maps
from .response import LoopResponse, ModelResponse, on_boundary

__all__ = ["NyquistCount", "NyquistCurve", "nyquist_count", "nyquist_curve", "phase_crossings"]

ASYMPTOTE_DEG = 60.0
"""Largest distance [deg] of the measured phase at the band's lower edge from its integrators' asymptote: below
the band the count takes the plant's phase change as less than this (it must start below the first pole)."""


@dataclass(frozen=True)
class NyquistCount:
    """The Nyquist criterion's count for one loop: ``unstable = open_loop_unstable − Δarg(1+W)/π`` over the
    positive-frequency half of the indented contour.

    Attributes
    ----------
    unstable : int
        Closed-loop poles in the right half plane (outside the unit circle with ``ts``).
    open_loop_unstable : int
        Open-loop poles of W there: the plant's (declared or computed) plus the controller's.
    integrators : int
        Open-loop poles of W at s = 0 (z = 1): the plant's plus the controller's (indented, not counted above).
    winding : float
        Δarg(1 + W)/π over the half contour (an integer up to round-off; its distance to one is ``residual``).
    residual : float
        |winding − round(winding)|: larger than 0.05 means the count is not to be trusted.
    edge_gain_db : tuple of float
        20·log10 |W| at the first and the last grid point.
    """

    unstable: int
    open_loop_unstable: int
    integrators: int
    winding: float
    residual: float
    edge_gain_db: tuple[float, float]


def wrap(x: float, period: float = 2 * math.pi) -> float:
    """``x`` reduced to (−period/2, period/2]."""
    return -((-x + period / 2) % period - period / 2)


def phase_crossings(fac: LoopResponse, g: np.ndarray, ang: np.ndarray | None = None) -> list[tuple[float, int]]:
    """The phase crossings ``arg W = −180° (mod 360°)`` on the grid ``g`` with their direction (+1: phase rising):
    the sign changes of sin(arg W) refined by Brent's method where cos(arg W) < 0 (W negative real; rising through
    −180° is sin going from + to −). Read off the values' arguments alone (no branch of the phase, no product that
    could underflow); ``ang``: arg W on ``g`` when known."""
    ang = fac.polar(g)[1] if ang is None else ang
    sn = np.sign(np.sin(ang))
    out = []

    def sin_arg(x: float) -> float:
        return math.sin(float(fac.polar(x)[1]))

    for i in np.flatnonzero(sn[:-1] * sn[1:] < 0):
        w = float(optimize.brentq(sin_arg, g[i], g[i + 1], xtol=1e-12 * g[i], rtol=1e-15))
        if math.cos(float(fac.polar(w)[1])) < 0.0:
            out.append((w, 1 if sn[i] > 0 else -1))
    return out


def _count(fac: LoopResponse, open_unstable: int, integrators: int, low_piece: float) -> NyquistCount:
    """Sum Δarg(1 + W) over the half contour: ``low_piece`` (from the real axis at s = 0+ to the first grid point,
    the integrators' quarter indentation included), each grid piece (principal values at its ends plus 2π per
    crossing of the ray (−∞, −1), by direction), each indentation at a boundary pole (|W| → ∞ there: arg W falls
    by π per pole, and arg(1 + 1/W) at its ends) and the tail to ω → ∞ (|W| < 1 beyond the grid: back to 0
    without crossing the ray)."""
    segs = fac.segments()
    total = low_piece
    for i, g in enumerate(segs):
        va, vb = complex(fac.value(g[0])), complex(fac.value(g[-1]))
        total += cmath.phase(1.0 + vb) - cmath.phase(1.0 + va)
        for w, direction in phase_crossings(fac, g):
            if float(fac.log_mag(w)) > 0.0:  # a crossing of the ray left of −1
                total += 2 * math.pi * direction
        if i + 1 < len(segs):  # the indentation at the boundary pole between this piece and the next
            b0, b1 = float(g[-1]), float(segs[i + 1][0])
            m = fac.multiplicity(math.sqrt(b0 * b1))
            raw = float(fac.phase(b1)) - float(fac.phase(b0))
            w0, w1 = complex(fac.value(b0)), complex(fac.value(b1))
            total += -m * math.pi + wrap(raw + m * math.pi) + cmath.phase(1.0 + 1.0 / w1) - cmath.phase(1.0 + 1.0 / w0)
    last = float(segs[-1][-1])
    total += -cmath.phase(1.0 + complex(fac.value(last)))
    winding = total / math.pi
    z = open_unstable - round(winding)
    edges = (20 * float(fac.log_mag(segs[0][0])) / math.log(10), 20 * float(fac.log_mag(last)) / math.log(10))
    return NyquistCount(unstable=int(z), open_loop_unstable=int(open_unstable), integrators=int(integrators),
                        winding=float(winding), residual=float(abs(winding - round(winding))), edge_gain_db=edges)


def unstable_count(p: np.ndarray, ts: float | None) -> int:
    """Poles strictly in the unstable region (the boundary's excluded)."""
    p = np.asarray(p, complex)
    off = ~on_boundary(p, ts)
    return int(np.sum(off & ((np.abs(p) > 1.0) if ts is not None else (p.real > 0))))


def _low_piece(ctrl: ModelResponse, k: int, first: float, value: complex, plant_phase: float | None = None,
               k_plant: int = 0) -> float:
    """Δarg(1 + W) from s = 0+ on the real axis to jω_first: the quarter indentation (−k·π/2) and the change of
    the other factors' angle (small: ω_first is below every mode), plus arg(1 + 1/W) at ω_first."""
    if plant_phase is None:  # a model: arg W on the real axis next to s = 0 is known
        d = -k * math.pi / 2 + wrap(float(ctrl.phase(first)) - ctrl.low_phase() + k * math.pi / 2)
    else:  # a measurement: the plant's phase at the band edge against its integrators' asymptote ±180°·sign
        kc = k - k_plant
        d = (-kc * math.pi / 2 + wrap(float(ctrl.phase(first)) - ctrl.low_phase() + kc * math.pi / 2)
             - k_plant * math.pi / 2 + wrap(plant_phase + k_plant * math.pi / 2, math.pi))
    if k == 0:  # no indentation: W(0) is finite and real (taken at |W(jω_first)|), no crossing below ω_first
        w0 = value * cmath.exp(-1j * d)
        return wrap(cmath.phase(1.0 + value) - cmath.phase(1.0 + w0))
    return d + cmath.phase(1.0 + 1.0 / value)


def nyquist_count(design: Design, plant: PlantBase | None = None, ts: float | None = None,
                  method: str = "zoh") -> NyquistCount:
    """The Nyquist criterion's count of closed-loop poles in the unstable region, from the frequency response.

    The half contour runs along the positive frequencies, round every open-loop pole on the stability boundary
    on a small indentation to its right (outside the unit circle with ``ts``) — the integrators at s = 0 (z = 1)
    of plant and controller and the controller's resonant poles ±jω_r — and closes through |s| → ∞ (ω = π/Ts),
    where W → 0. With ``unstable = P − Δarg(1 + W)/π``, P the open-loop poles in the unstable region: for a model
    computed from its poles, for a measured (``frd``) plant its declared ``unstable_poles`` and ``integrators``,
    plus the controller's, computed from its realisation. For a model this repeats the eigenvalue verdict of
    :func:`~eadrc.analysis.frequency.margins` by another path (the tests compare them); for a measured plant it is
    the verdict.

    Raises
    ------
    InputError
        For a measured plant: a boundary pole of the controller outside the band, or |W| at a band edge on the
        wrong side of 0 dB (above 0 dB at the top, below at the bottom: the count would need the response beyond
        the measurement).
    """
    plant, ts = checked(design, plant, ts, method)
    if is_measured(plant):
        return _measured_count(design, plant, ts, method)
    fl = factored(design, plant, ts, method, "nyquist_count").zpk
    k = fl.integrators()
    first = float(fl.segments()[0][0])
    low = _low_piece(fl, k, first, complex(fl.value(first)))
    return _count(fl, unstable_count(fl.poles, ts), k, low)


def _measured_count(design: Design, plant, ts: float | None, method: str) -> NyquistCount:
    """:func:`nyquist_count` of a measured plant: the band edges and the declared integrators checked first."""
    fl = measured(design, plant, ts, method)
    pc = fl.ctrl.poles
    o = 0.0 if ts is None else 1.0
    kc = int(np.sum(pc == o)) - int(np.sum(np.abs(fl.ctrl.zeros - o) <= 1e-12))
    k = kc + plant.integrators
    p_open = plant.unstable_poles + unstable_count(pc, ts)
    segs = fl.segments()
    first, last = float(segs[0][0]), float(segs[-1][-1])
    v0, v1 = complex(fl.value(first)), complex(fl.value(last))
    if abs(v1) >= 1.0:
        raise InputError(f"|W| = {20 * math.log10(abs(v1)):.1f} dB >= 0 dB at the top of the measured band "
                         f"({last:g} rad/s): the loop crosses over beyond the measurement, the Nyquist count needs "
                         "a response that reaches above the crossover (measure to higher frequencies, or lower wc)")
    if k > 0 and abs(v0) <= 1.0:
        raise InputError(f"|W| = {20 * math.log10(abs(v0)):.1f} dB <= 0 dB at the bottom of the measured band "
                         f"({first:g} rad/s): the loop crosses over below the measurement, the Nyquist count needs "
                         "a response that starts below the crossover (measure to lower frequencies)")
    ph0 = float(fl.plant_phase(first))
    dev = math.degrees(wrap(ph0 + plant.integrators * math.pi / 2, math.pi))
    if abs(dev) > ASYMPTOTE_DEG:
        raise InputError(f"integrators = {plant.integrators}: the measured phase at the bottom of the band "
                         f"({first:g} rad/s) is {dev:+.0f} deg away from the -90 deg x {plant.integrators} "
                         f"(+-180 deg) that the declared integrators give; check integrators, or measure "
                         f"from a lower frequency (the Nyquist count needs the plant near its asymptote "
                         f"there, within {ASYMPTOTE_DEG:g} deg)")
    low = _low_piece(fl.ctrl, k, first, v0, plant_phase=ph0, k_plant=plant.integrators)
    return _count(fl, p_open, k, low)


@dataclass(frozen=True, eq=False)
class NyquistCurve:
    """W on a frequency grid as a Nyquist figure draws it.

    Attributes
    ----------
    omega : numpy.ndarray
        Frequencies [rad/s].
    W : numpy.ndarray
        W there, NaN where the curve is not drawn: not finite, ``|W| ≥ max_abs``, or the step from the previous
        point passes through a pole on the frequency axis (the continuous phase jumps by more than π/2).
    """

    omega: np.ndarray
    W: np.ndarray


def nyquist_curve(design: Design, omega, plant: PlantBase | None = None, ts: float | None = None,
                  method: str = "zoh", max_abs: float = 1e6) -> NyquistCurve:
    """The :class:`NyquistCurve` of W = Gc·Gp on ``omega`` (from :func:`~eadrc.analysis.frequency.closed_loop_maps`;
    ``max_abs``: larger values are off the figure)."""
    maps = closed_loop_maps(design, omega, plant=plant, ts=ts, method=method)
    W = np.where(np.isfinite(maps.W) & (np.abs(maps.W) < max_abs), maps.W, np.nan)
    W[1:][np.abs(np.diff(maps.W_phase)) > math.pi / 2] = np.nan  # through a pole on the axis: no chord
    return NyquistCurve(omega=maps.omega, W=W)
