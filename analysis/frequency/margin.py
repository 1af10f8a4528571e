"""Stability verdict and the gain, phase, disk and delay margins of the loop (:func:`margins`, :class:`MarginResult`).

The crossings and the disk margin are found on any :class:`~eadrc.analysis.frequency.response.LoopResponse`: a
model's (verdict from the closed-loop eigenvalues) or a measurement's (verdict from
:func:`~eadrc.analysis.frequency.nyquist.nyquist_count`, what it rests on in :attr:`MarginResult.note`).
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from ...design import Design
from ...design.plants import FrdPlant, PlantBase
from .building import checked, factored, is_measured, measured
from .notes import EDGE_DB, MeasuredNote, NoteWarning, describe
from .nyquist import nyquist_count, phase_crossings
from .response import LoopResponse

__all__ = ["Crossing", "MarginResult", "ROW_KEYS", "closed_loop_poles", "is_stable", "margins"]

ROW_KEYS = ("observer", "wc", "wo", "wr", "gm_upper_db", "gm_lower_db", "pm_deg", "w_gc", "disk_margin",
            "delay_margin_s", "stable", "crossings", "method", "note", "unstable_count")
"""Keys of :meth:`MarginResult.to_dict` (the JSON row of ``eadrc margins --json``)."""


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
        """The plain-data form (JSON)."""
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
    method : {"model", "frd"}
        ``model``: the plant's model (verdict from the closed-loop eigenvalues); ``frd``: a measured response
        (crossings interpolated between the measured points, verdict from the Nyquist count).
    note : MeasuredNote or None
        What the numbers rest on when that is not the model (the band, the interpolation, the hold, a band edge
        too close to 0 dB, as data; :func:`~eadrc.analysis.frequency.notes.describe` words it); None for a model.
    unstable_count : int
        Closed-loop poles in the unstable region (``len(unstable_poles)`` for a model; the Nyquist count for a
        measured plant, whose poles are not known).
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
    method: str = "model"
    note: MeasuredNote | None = None
    unstable_count: int = 0

    def to_dict(self) -> dict:
        """The plain-data row of ``eadrc margins --json`` (keys :data:`ROW_KEYS`, plus ts and unstable poles; the
        note worded by :func:`~eadrc.analysis.frequency.notes.describe`)."""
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
            "method": self.method,
            "note": describe(self.note),
            "unstable_count": self.unstable_count,
        }
        if not self.stable:
            row["unstable_poles"] = [[p.real, p.imag] for p in self.unstable_poles]
        return row


def closed_loop_poles(design: Design, plant: PlantBase | None = None, ts: float | None = None,
                      gain: complex = 1.0, method: str = "zoh") -> np.ndarray:
    """Poles of the loop closed around ``gain·W`` (``gain`` may be complex: a pure phase rotation).

    Eigenvalues of ``A − gain·B·C`` of the series realisation of W (strictly proper, D = 0); ``method`` is the
    controller's discretisation (with ``ts``).
    """
    plant, ts = checked(design, plant, ts, method)
    return factored(design, plant, ts, method, "closed_loop_poles").closed_loop_poles(gain)


def is_stable(poles: np.ndarray, ts: float | None) -> bool:
    """Strictly inside the stability region: Re p < 0 (continuous) or |p| < 1 (discrete)."""
    poles = np.asarray(poles)
    return bool(np.all(np.abs(poles) < 1.0)) if ts is not None else bool(np.all(poles.real < 0.0))


def margins(design: Design, plant: PlantBase | None = None, ts: float | None = None,
            method: str = "zoh") -> MarginResult:
    """Closed-loop stability and all margins of W = Gc·Gp (see :mod:`eadrc.analysis.frequency` for the
    definitions).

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
    plant, ts = checked(design, plant, ts, method)
    if is_measured(plant):
        return _measured_margins(design, plant, ts, method)
    fl = factored(design, plant, ts, method, "margins")
    cl = fl.closed_loop_poles()
    cl = cl[np.lexsort((cl.imag, cl.real))]
    stable = is_stable(cl, ts)
    bad = cl[np.abs(cl) >= 1.0] if ts is not None else cl[cl.real >= 0.0]
    base = dict(observer=design.observer.name, wc=float(design.wc), wo=float(design.wo),
                wr=tuple(float(w) for w in design.wr), ts=ts, stable=stable,
                closed_loop_poles=tuple(complex(p) for p in cl), unstable_poles=tuple(complex(p) for p in bad),
                unstable_count=int(bad.size))
    if not stable:
        return MarginResult(**base)
    cr = _crossings(fl.zpk)
    return MarginResult(**base, **_crossing_margins(cr), **_disk_margins(fl.zpk), crossings=tuple(cr))


def _measured_margins(design: Design, plant: FrdPlant, ts: float | None, method: str) -> MarginResult:
    """:func:`margins` of a measured plant: crossings on the interpolated band, verdict by :func:`nyquist_count`."""
    count = nyquist_count(design, plant, ts, method)
    fl = measured(design, plant, ts, method)
    n_in = int(np.sum((np.array(plant.w) >= fl.lo) & (np.array(plant.w) <= fl.hi)))
    lo_db, hi_db = count.edge_gain_db
    flags = ((NoteWarning.LOW_EDGE, lo_db < EDGE_DB and count.integrators > 0),
             (NoteWarning.HIGH_EDGE, hi_db > -EDGE_DB), (NoteWarning.NEGATIVE_COUNT, count.unstable < 0),
             (NoteWarning.UNRELIABLE_WINDING, count.residual > 0.05))
    note = MeasuredNote(points=n_in, band=(fl.lo, fl.hi), plant_integrators=plant.integrators,
                        plant_unstable_poles=plant.unstable_poles, open_loop_unstable=count.open_loop_unstable,
                        loop_integrators=count.integrators, ts=ts, edge_gain_db=count.edge_gain_db,
                        count=count.unstable, winding=count.winding, warnings=tuple(w for w, on in flags if on))
    stable = count.unstable == 0
    base = dict(observer=design.observer.name, wc=float(design.wc), wo=float(design.wo),
                wr=tuple(float(w) for w in design.wr), ts=ts, stable=stable, closed_loop_poles=(),
                unstable_poles=(), method="frd", note=note, unstable_count=max(count.unstable, 0))
    if not stable:
        return MarginResult(**base)
    cr = _crossings(fl)
    return MarginResult(**base, **_crossing_margins(cr), **_disk_margins(fl), crossings=tuple(cr))


def _roots(f, grid: np.ndarray, values: np.ndarray) -> list[float]:
    """All sign changes of f on the grid (zeros of the grid included), refined with Brent's method."""
    out = [float(grid[i]) for i in np.flatnonzero(np.sign(values) == 0)]
    s = np.sign(values)
    for i in np.flatnonzero(s[:-1] * s[1:] < 0):
        out.append(float(optimize.brentq(f, grid[i], grid[i + 1], xtol=1e-12 * grid[i], rtol=1e-15)))
    return out


def _segment_values(fac: LoopResponse) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``(grid, ln |W|, arg W)`` of every search piece (:meth:`segments`), evaluated once per loop (the crossings
    and the disk margin share them); near-duplicate points dropped (a peak's bracket must be a real interval)."""
    memo = fac.__dict__.setdefault("_memo", {})
    if "segment_values" not in memo:
        out = []
        for g in fac.segments():
            g = g[np.concatenate([[True], np.diff(g) > 1e-9 * g[1:]])]
            out.append((g, *fac.polar(g)))
        memo["segment_values"] = out
    return memo["segment_values"]


def _crossings(fac: LoopResponse) -> list[Crossing]:
    """Every gain crossing (value: phase margin there, deg) and phase crossing (value: gain margin there, dB)."""
    out = []

    def log_mag(x: float) -> float:
        return float(fac.log_mag(x))

    for g, lm, ang in _segment_values(fac):
        for w in _roots(log_mag, g, lm):
            pm = math.degrees((cmath.phase(complex(fac.value(w))) + math.pi) % (2 * math.pi))
            pm = pm - 360.0 if pm > 180.0 else pm
            out.append(Crossing("gain", w, pm))
        for w, _ in phase_crossings(fac, g, ang):
            out.append(Crossing("phase", w, -20.0 * log_mag(w) / math.log(10.0)))
    out.sort(key=lambda c: (c.omega, c.kind))
    return out


def _disk(fac: LoopResponse) -> tuple[float, float]:
    """(max_ω |S − T|, ω at the max): the largest local grid maxima refined by a bounded search in log ω."""
    cands = []
    edges = []
    for g, lm, ang in _segment_values(fac):
        W = np.exp(lm + 1j * ang)
        v = np.abs((1.0 - W) / (1.0 + W))
        peaks = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])) + 1
        cands += [(float(v[i]), g[i - 1], g[i], g[i + 1]) for i in peaks]
        edges += [(float(v[0]), float(g[0])), (float(v[-1]), float(g[-1]))]
    if fac.band_limited:  # nothing is known outside the band: its largest value, the edges included
        best, wbest = max(edges)
    else:
        best, wbest = 1.0, math.inf  # |S − T| → 1 as ω → ∞ and at boundary poles

    def neg(lw: float) -> float:
        w = complex(fac.value(math.exp(lw)))
        return -abs((1.0 - w) / (1.0 + w))

    # refine the two largest grid maxima and every other within 10 % of the largest: two nearly equal peaks of a
    # lightly damped mode can swap places on the grid
    cands.sort(key=lambda c: c[0])
    top = cands[-1][0] if cands else 0.0
    for v, a, wi, b in [c for i, c in enumerate(cands) if i >= len(cands) - 2 or c[0] >= 0.9 * top]:
        res = optimize.minimize_scalar(neg, bounds=(math.log(a), math.log(b)), method="bounded",
                                       options={"xatol": 1e-9})
        cand, wc = max((-float(res.fun), math.exp(res.x)), (v, float(wi)))
        if cand > best:
            best, wbest = cand, wc
    return best, wbest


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


def _disk_margins(fac: LoopResponse) -> dict:
    """The :class:`MarginResult` fields of the balanced disk margin: α and the gain and phase variations it
    guarantees."""
    peak, wpeak = _disk(fac)
    alpha = 2.0 / peak
    lo_hi = ((1 - alpha / 2) / (1 + alpha / 2), (1 + alpha / 2) / (1 - alpha / 2) if alpha < 2 else math.inf)
    interval = (20 * math.log10(lo_hi[0]) if lo_hi[0] > 0 else -math.inf,
                20 * math.log10(lo_hi[1]) if math.isfinite(lo_hi[1]) else math.inf)
    return dict(disk_margin=alpha, disk_gain_interval_db=interval,
                disk_phase_deg=math.degrees(2 * math.atan(alpha / 2)), disk_omega=wpeak)
