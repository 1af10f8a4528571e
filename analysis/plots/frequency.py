"""Figures like the paper's Figs 5–7 (|Ge|, |Gd|, |Gn| of RESO vs GPIO) and the Bode and Nyquist views of W.

* :func:`sensitivity_plot` — |Ge| (40), |Gd| (41) or |Gn| (42) of several designs (Figs 5–7);
* :func:`loop_bode_plot` — |W| and arg W of the loop W = Gc·Gp with the −180° (mod 360°) lines, the gain
  crossover ω_gc and its phase margin, every phase crossing and the +GM/−GM of the tables marked;
* :func:`nyquist_plot` — W in the Nyquist plane: a compressed-radius overview (the integrators and the resonant
  model make |W| unbounded) and a linear zoom around −1 with the unit circle and the exclusion disk of the
  balanced disk margin;
* :func:`design_label` — the one-line description of a design that titles every figure of the toolkit.

The marks are read from a :class:`~eadrc.analysis.frequency.MarginResult` (no second margin computation); the
curves from :func:`~eadrc.analysis.frequency.closed_loop_maps`. Each marked artist carries a ``gid``
(``phase-180``, ``w_gc``, ``pm``, ``gm+``, ``gm-``, ``phase-crossing``, ``disk``, ``unit-circle``,
``minus-one``) so that a test or a caller can find it.

Plotting only: computation (:mod:`eadrc.analysis.frequency`) never imports this module. The backend is
matplotlib's choice (Agg where there is no display, inline figures in a notebook).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Polygon

from ...design import (
    Design,
    InputError,
)
from ...design.units import PlantUnits
from ..frequency import Crossing, LoopModes, MarginResult, closed_loop_maps, loop_modes, nyquist_curve
from ..frequency.building import is_measured

__all__ = ["LEGEND_FONTSIZE", "sensitivity_plot", "sensitivity_title", "default_band", "loop_bode_plot", "nyquist_plot",
           "design_label", "disk_exclusion"]

LEGEND_FONTSIZE = 9.0
"""Font size [pt] of the legends: capitals ~9 px tall at 100 dpi, the notebooks' figure resolution."""

_WHICH = ("Ge", "Gd", "Gn")
_LOWEST = 0.05
"""Crossings below this frequency [rad/s] do not widen the default Bode range (they are listed instead)."""
_ZOOM = ((-3.0, 1.0), (-2.0, 2.0))
"""The Nyquist zoom window around −1: (Re range, Im range)."""


def _signals(plant) -> tuple[str, str]:
    """(measured output, command) as the titles name them, each with its unit: θ<sensor> and τ for a chain, y and
    u for any other plant (the names of the generated code's comments)."""
    labels = plant.signal_labels
    return f"{labels.tex_output} [{plant.output_unit}]", f"{labels.tex_input} [{plant.input_unit}]"


def sensitivity_title(which: str, plant) -> str:
    """The title of a :func:`sensitivity_plot` panel: the map, its equation and its signals in the plant's names
    and units (load at the plant input, in the input's unit; measurement noise in the output's).

    Examples
    --------
    >>> from eadrc.design import Plant
    >>> print(sensitivity_title("Gn", Plant()))
    $|G_n(j\\omega)|$ (42): noise [rad] $\\to$ $\\tau$ [N m]
    """
    if which not in _WHICH:
        raise InputError(f"which must be one of Ge, Gd, Gn, got {which!r}")
    y, u = _signals(plant)
    return {"Ge": rf"$|G_e(j\omega)|$ (40): reference $\to$ error [{plant.output_unit}]",
            "Gd": rf"$|G_d(j\omega)|$ (41): load [{plant.input_unit}] $\to$ {y}",
            "Gn": rf"$|G_n(j\omega)|$ (42): noise [{plant.output_unit}] $\to$ {u}"}[which]


def _fmt_ts(ts: float) -> str:
    return f"{ts * 1e3:g} ms" if ts < 1.0 else f"{ts:g} s"


def design_label(design: Design, ts: float | None = None, *, fields: Sequence[str] | None = None) -> str:
    """One line naming a design: observer, ωc, ωo, ωr [rad/s], b0 [the plant's output/(s^n input), rad/(s^2 N m)
    for a chain] and Ts (or "continuous").

    Parameters
    ----------
    design : Design
    ts : float, optional
        Sampling time [s] of the figure's loop or run; None: the continuous loop.
    fields : sequence of str, optional
        Only these of ``observer``, ``wc``, ``wo``, ``wr``, ``b0``, ``ts`` (default all), in that order.

    Examples
    --------
    >>> from eadrc.design import as_design
    >>> design_label(as_design("reso", wc=8, wo=150, wr=(15.33,)), 1e-3)
    'RESO ωc=8, ωo=150, ωr=15.33 rad/s, b0=270.3 rad/(s^2 N m), Ts=1 ms'
    """
    want = ("observer", "wc", "wo", "wr", "b0", "ts") if fields is None else tuple(fields)
    parts = {
        "observer": design.observer.name.upper(),
        "wc": f"ωc={design.wc:g}",
        "wo": f"ωo={design.wo:g}",
        "wr": "ωr=" + (",".join(f"{w:.4g}" for w in design.wr) if design.wr else "none"),
        "b0": f"b0={design.b0:.4g} {PlantUnits.of(design.plant, design.observer.n).b0_inline}",
        "ts": "continuous" if ts is None else f"Ts={_fmt_ts(ts)}",
    }
    items = [(k, parts[k]) for k in want if k != "wr" or design.wr or len(want) == 1]
    freq = [i for i, (k, _) in enumerate(items) if k in ("wc", "wo", "wr")]
    if freq:  # the unit closes the run of frequencies
        items[freq[-1]] = (items[freq[-1]][0], items[freq[-1]][1] + " rad/s")
    head = items.pop(0)[1] + " " if items and items[0][0] == "observer" else ""
    return (head + ", ".join(t for _, t in items)).strip()


def sensitivity_plot(designs: Sequence[Design], which: str = "Ge", omega=None, ts: float | None = None,
                     ax: Axes | None = None, method: str = "zoh") -> Axes:
    """Magnitude [dB] of Ge (Fig. 5), Gd (Fig. 6) or Gn (Fig. 7) for each design; returns the Axes.

    With ``ts`` the sampled loop, its controller discretised by ``method`` (``zoh`` or ``euler``). The title
    names the map with the plant's signals and units (:func:`sensitivity_title`) and the values all designs
    share; each legend entry the values that differ. The default ``omega`` follows the loops
    (:func:`default_band`: their plants' modes, ωc, ωo, ωr, the Nyquist frequency; a measured plant's band),
    refined across every lightly damped pole and zero.
    """
    if which not in _WHICH:
        raise InputError(f"which must be one of Ge, Gd, Gn, got {which!r}")
    if omega is None:
        bands = [default_band(d, ts, method) for d in designs]
        lo, hi = min(b[0] for b in bands), max(b[1] for b in bands)
        # a measured plant is known on its band only: the common part of the bands
        frd = [b for d, b in zip(designs, bands, strict=True) if is_measured(d.plant)]
        if frd:
            lo, hi = max(b[0] for b in frd), min(b[1] for b in frd)
        omega = np.unique(np.concatenate([_grid(d, ts, method, lo, hi, per_decade=300) for d in designs]))
    else:
        omega = np.asarray(omega, dtype=float)
    if ts is not None:
        omega = omega[omega < math.pi / ts]
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    common, own = _split_fields(designs, ts)
    for d in designs:
        maps = closed_loop_maps(d, omega, ts=ts, method=method)
        mag = np.abs(getattr(maps, which))
        ax.semilogx(omega, 20 * np.log10(np.maximum(mag, 1e-300)), label=design_label(d, ts, fields=own))
    ax.set_xlabel("ω [rad/s]")
    ax.set_ylabel("magnitude [dB]")
    ax.set_title(sensitivity_title(which, designs[0].plant)
                 + ("" if not common else "\n" + design_label(designs[0], ts, fields=common)), fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=LEGEND_FONTSIZE)
    return ax


def default_band(design: Design, ts: float | None = None, method: str = "zoh") -> tuple[float, float]:
    """The default frequency range [rad/s] of the figures of one loop.

    A model: from a tenth of the slowest of ωc, ωr and the (continuous) plant's poles and zeros to ten times
    the fastest of ωo and those poles and zeros, below the Nyquist frequency π/Ts with ``ts``. The ECP 205a's
    default design gives 0.085…1500 rad/s; a buck converter's LC mode at 1.2e4 rad/s is inside its range. A
    measured plant: its measured band (below π/Ts with ``ts``), where alone its response is known.
    """
    m = loop_modes(design, ts=ts, method=method)
    if m.band is not None:
        return m.band
    wp = [w for w, _ in loop_modes(design, method=method).plant] if ts is not None else [w for w, _ in m.plant]
    lo = 0.1 * min([float(design.wc), *map(float, design.wr), *wp])
    hi = 10.0 * max([float(design.wo), *wp])
    if ts is not None:
        hi = min(hi, math.pi / ts * (1 - 1e-6))
    return lo, hi


def _split_fields(designs: Sequence[Design], ts: float | None) -> tuple[list[str], list[str]]:
    """The label fields every design shares, and those that differ (at least the observer)."""
    keys = ("observer", "wc", "wo", "wr", "b0", "ts")
    vals = {k: {design_label(d, ts, fields=(k,)) for d in designs} for k in keys}
    common = [k for k in keys if len(vals[k]) == 1 and len(designs) > 1]
    own = [k for k in keys if k not in common] or ["observer"]
    return common, own


# ---------------------------------------------------------------------------------------------------------------
# loop Bode
def _checked_result(design: Design, result: MarginResult, ts: float | None) -> float | None:
    """``ts`` of the figure: the result's; a design or ``ts`` that is not the result's is an error."""
    if not isinstance(result, MarginResult):
        raise InputError(f"result must be a MarginResult, got {type(result).__name__}")
    if (result.observer, result.wc, result.wo, result.wr) != (design.observer.name, float(design.wc),
                                                               float(design.wo), tuple(design.wr)):
        raise InputError("result is not the margins of design (observer, wc, wo or wr differ)")
    if ts is not None and result.ts != ts:
        raise InputError(f"ts = {ts!r} is not the result's ts = {result.ts!r}")
    return result.ts


def _grid(design: Design, ts: float | None, method: str, lo: float, hi: float, per_decade: int = 400,
          extra=(), modes: LoopModes | None = None) -> np.ndarray:
    """Log grid on [lo, hi], refined across each lightly damped pole or zero of W (:func:`loop_modes`), with a
    measured plant's own frequencies and the points ``extra`` (crossings) in the range."""
    modes = loop_modes(design, ts=ts, method=method) if modes is None else modes
    if modes.band is not None:
        lo, hi = max(lo, modes.band[0]), min(hi, modes.band[1])
    w = [np.geomspace(lo, hi, max(int(per_decade * math.log10(hi / lo)), 200)), np.asarray(extra, dtype=float)]
    for wn, zeta in (*modes.plant, *modes.controller):
        if lo < wn < hi:
            z = min(max(abs(zeta), 1e-5), 0.3)
            w.append(wn * (1 + z * np.linspace(-10, 10, 81)))
    if modes.band is not None:
        w.append(np.asarray(design.plant.w, dtype=float))
    g = np.unique(np.concatenate(w))
    return g[(g >= lo) & (g <= hi) & (g > 0)]


def _result_points(result: MarginResult) -> list[float]:
    """The crossings' frequencies and that of the disk margin's peak (points every loop figure's grid holds)."""
    pts = [c.omega for c in result.crossings]
    if result.disk_omega is not None and math.isfinite(result.disk_omega):
        pts.append(result.disk_omega)
    return pts


def _level(phase_deg: float) -> float:
    """The −180° + 360°·k line nearest to ``phase_deg``."""
    return -180.0 + 360.0 * round((phase_deg + 180.0) / 360.0)


def _gm_crossings(result: MarginResult) -> tuple[Crossing | None, Crossing | None]:
    """The phase crossings the +GM and −GM of ``result`` are read at (first above, last below ω_gc)."""
    if result.w_gc is None:
        return None, None
    ph = [c for c in result.crossings if c.kind == "phase"]
    up = next((c for c in ph if c.omega > result.w_gc and c.value == result.gm_upper_db), None)
    lo = next((c for c in reversed(ph) if c.omega < result.w_gc and c.value == result.gm_lower_db), None)
    return up, lo


def loop_bode_plot(design: Design, result: MarginResult, omega=None, ts: float | None = None,
                   axes: Sequence[Axes] | None = None, method: str = "zoh") -> Sequence[Axes]:
    """Bode plot of W = Gc·Gp with its margins marked; returns the two Axes (|W| [dB], arg W [deg]).

    Drawn from ``result`` (no second margin computation): the 0 dB line; the −180° line and every
    −180° + 360°·k line the phase reaches (gid ``phase-180``); the gain crossover ω_gc (a marker at 0 dB,
    gid ``w_gc``) and an arrow from the −180° line to arg W(jω_gc) labelled with the PM (gid ``pm``); every
    phase crossing as a marker on its −180° line (gid ``phase-crossing``) and at its |W| on the magnitude
    panel; the crossings of +GM (first above ω_gc) and −GM (last below) with an arrow from |W| to 0 dB and
    their dB values (gids ``gm+``, ``gm-``). An unstable loop is drawn without marks (its margins are None).

    Parameters
    ----------
    design : Design
        The design ``result`` was computed for.
    result : MarginResult
        ``margins(design, ts=ts, method=method)``.
    omega : array_like, optional
        Frequencies [rad/s] (default: 0.5…3000 rad/s widened to every crossing above 0.05 rad/s, below π/Ts
        when sampled, within a measured plant's band, refined at the lightly damped poles and zeros). Crossings
        outside the drawn range are listed in a note on the magnitude panel.
    ts : float, optional
        Sampling time [s]; default (and it must equal) ``result.ts``.
    axes : pair of Axes, optional
        Where to draw (default a new figure).
    method : {"zoh", "euler"}
        Discretisation of the controller with ``ts`` (the one ``result`` was computed with).
    """
    ts = _checked_result(design, result, ts)
    if omega is None:
        ws = [c.omega for c in result.crossings if c.omega >= _LOWEST]
        lo, hi = min([0.5, *(0.5 * w for w in ws)]), max([3e3, *(2.0 * w for w in ws)])
        if ts is not None:
            hi = min(hi, math.pi / ts * (1 - 1e-6))
        omega = _grid(design, ts, method, lo, hi, extra=_result_points(result))
    else:
        omega = np.asarray(omega, dtype=float)
        if ts is not None:
            omega = omega[omega < math.pi / ts]
    maps = closed_loop_maps(design, omega, ts=ts, method=method)
    with np.errstate(divide="ignore"):
        mag = 20 * np.log10(np.abs(maps.W))
    ph = np.degrees(maps.W_phase)
    ph_line = ph.copy()
    ph_line[1:][np.abs(np.diff(ph)) > 90.0] = np.nan  # a jump through a pole on the axis: no vertical stroke
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(10, 6.5))
    a1, a2 = axes
    a1.semilogx(omega, mag, color="C0", lw=1.2, label="|W|")
    a2.semilogx(omega, ph_line, color="C0", lw=1.2, label="arg W")
    a1.axhline(0, color="k", lw=0.8, label="0 dB")
    fin = ph[np.isfinite(ph)]
    ks = range(math.ceil((fin.min() + 180) / 360), math.floor((fin.max() + 180) / 360) + 1) if fin.size else []
    levels = sorted({-180.0 + 360.0 * k for k in ks} | {-180.0})
    a2.axhline(-180.0, color="k", lw=1.0, gid="phase-180", label="−180°")
    for i, lv in enumerate(lv for lv in levels if lv != -180.0):
        a2.axhline(lv, color="k", lw=0.7, ls="-.", gid="phase-180", label="−180° + 360°·k" if i == 0 else None)
    if result.stable and result.w_gc is not None:
        _mark_bode(design, result, ts, method, a1, a2, (omega.min(), omega.max()))
    elif not result.stable:
        a1.text(0.5, 0.5, "closed loop UNSTABLE: no margins", transform=a1.transAxes, ha="center", color="r")
    top = np.nanpercentile(mag[np.isfinite(mag)], 99) if np.isfinite(mag).any() else 0.0
    a1.set_ylim(max(np.nanmin(mag[np.isfinite(mag)], initial=-100) - 5, -150), max(top + 10, 20))
    lo_ph = min(min(levels), np.nanmin(ph_line, initial=-180)) - 20
    hi_ph = max(max(levels), np.nanmax(ph_line, initial=-180)) + 20
    a2.set_ylim(lo_ph, hi_ph)
    step = 45 if hi_ph - lo_ph < 400 else 90
    a2.set_yticks(np.arange(step * math.ceil(lo_ph / step), hi_ph + 1, step))
    a1.set_ylabel("|W| [dB]")
    a2.set_ylabel("arg W [deg]")
    a2.set_xlabel("ω [rad/s]")
    a1.set_title("Loop W = Gc·Gp: " + design_label(design, ts) + _margin_summary(result), fontsize=9)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=LEGEND_FONTSIZE, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return axes


def _margin_summary(result: MarginResult) -> str:
    if not result.stable:
        return "\nclosed loop unstable"
    f = lambda x, u: "—" if x is None else (f"{x:.1f}{u}" if math.isfinite(x) else "none")  # noqa: E731
    gc = "—" if result.w_gc is None else f"{result.w_gc:.4g} rad/s"
    dm = "—" if result.disk_margin is None else f"{result.disk_margin:.3f}"
    return (f"\nPM={f(result.pm_deg, '°')} at ωgc={gc}, +GM={f(result.gm_upper_db, ' dB')}, "
            f"−GM={f(result.gm_lower_db, ' dB')}, disk α={dm}")


def _mark_bode(design: Design, result: MarginResult, ts: float | None, method: str, a1: Axes, a2: Axes,
               span: tuple[float, float]) -> None:
    """The ω_gc/PM and phase-crossing/GM marks of :func:`loop_bode_plot` (crossings outside ``span``: a note)."""
    out = [c for c in result.crossings if not span[0] <= c.omega <= span[1]]
    if out:
        a1.text(0.99, 0.97, "not drawn: " + "; ".join(
            f"{c.kind} crossing at {c.omega:.3g} rad/s ({c.value:.0f} {'dB' if c.kind == 'phase' else '°'})"
            for c in out), transform=a1.transAxes, ha="right", va="top", fontsize=7, color="0.3")
    result = replace(result, crossings=tuple(c for c in result.crossings if c not in out))
    w_gc, pm = result.w_gc, result.pm_deg
    ph_gc = float(np.degrees(closed_loop_maps(design, [w_gc], ts=ts, method=method).W_phase[0]))
    base = _level(ph_gc - pm)
    for ax in (a1, a2):
        ax.axvline(w_gc, color="C2", lw=0.8, ls="--")
    a1.plot([w_gc], [0.0], "o", color="C2", ms=7, gid="w_gc", label=f"ωgc = {w_gc:.4g} rad/s", zorder=5)
    a2.annotate("", xy=(w_gc, base + pm), xytext=(w_gc, base), gid="pm",
                arrowprops=dict(arrowstyle="->", color="C2", lw=1.8))
    a2.plot([w_gc], [base + pm], "o", color="C2", ms=6, label=f"PM = {pm:.1f}° at ωgc", zorder=5)
    a2.annotate(f"PM={pm:.1f}°", xy=(w_gc, base + pm / 2), xytext=(6, 0), textcoords="offset points",
                color="C2", fontsize=8, va="center")
    others = [c for c in result.crossings if c.kind == "gain" and c.omega != w_gc]
    if others:
        a1.plot([c.omega for c in others], [0.0] * len(others), "o", mfc="none", color="C2", ms=6,
                label="other gain crossings")
    up, lo = _gm_crossings(result)
    ph = [c for c in result.crossings if c.kind == "phase"]
    if ph:
        phs = np.degrees(closed_loop_maps(design, [c.omega for c in ph], ts=ts, method=method).W_phase)
        a2.plot([c.omega for c in ph], [_level(p) for p in phs], "s", color="C3", ms=5, mfc="none",
                gid="phase-crossing", label="phase crossings", zorder=5)
        rest = [c for c in ph if c is not up and c is not lo]
        a1.plot([c.omega for c in rest], [-c.value for c in rest], "x", color="0.4", ms=6,
                label="|W| at the other phase crossings")
    for c, name, col, gid in ((up, "+GM", "C3", "gm+"), (lo, "−GM", "C4", "gm-")):
        if c is None:
            continue
        for ax in (a1, a2):
            ax.axvline(c.omega, color=col, lw=0.7, ls=":")
        a1.annotate("", xy=(c.omega, 0.0), xytext=(c.omega, -c.value), gid=gid,
                    arrowprops=dict(arrowstyle="->", color=col, lw=1.8))
        a1.plot([c.omega], [-c.value], "D", color=col, ms=6, zorder=5,
                label=f"{name} = {c.value:.1f} dB at {c.omega:.4g} rad/s")
        right = c is up
        a1.annotate(f"{name}={c.value:.1f} dB", xy=(c.omega, -c.value / 2), xytext=(5 if right else -5, 0),
                    textcoords="offset points", color=col, fontsize=8, va="center", ha="left" if right else "right",
                    bbox=dict(fc="white", ec="none", alpha=0.8, pad=1))


# ---------------------------------------------------------------------------------------------------------------
# Nyquist
def disk_exclusion(alpha: float) -> tuple[float, float]:
    """Centre (on the real axis) and radius of the disk that the balanced disk margin ``alpha`` keeps W out of.

    The balanced disk margin is ``α = 2 / max_ω |S − T|`` with ``S − T = (1 − W)/(1 + W)``, so at every
    frequency ``|1 − W| < (2/α)·|1 + W|``. With ``β = 2/α > 1`` the boundary ``|1 − W| = β·|1 + W|`` is an
    Apollonius circle of the points 1 and −1; writing ``W = x + jy``::

        (β² − 1)(x² + y²) + 2(β² + 1)·x + (β² − 1) = 0

    a circle with centre ``c = −(β² + 1)/(β² − 1) = −(4 + α²)/(4 − α²)`` and radius
    ``R = 2β/(β² − 1) = 4α/(4 − α²)``, which crosses the real axis at ``−(1 − α/2)/(1 + α/2)`` and
    ``−(1 + α/2)/(1 − α/2)``. Inside it (it contains −1) ``|S − T| > 2/α``: the Nyquist curve of W stays out
    of this disk. Equivalently, W·f avoids −1 for every multiplicative gain-phase perturbation ``f`` in the
    balanced disk ``{(1 + α/2·δ)/(1 − α/2·δ) : |δ| ≤ 1}`` (its real points are the guaranteed gain range
    ``[(1 − α/2)/(1 + α/2), (1 + α/2)/(1 − α/2)]``); the set ``{−1/f}`` is the same disk. For ``α ≥ 2`` it
    degenerates (a half-plane at α = 2): None is not returned, an InputError (a ValueError) is raised.

    Examples
    --------
    >>> c, r = disk_exclusion(0.5)
    >>> round(c - r, 4), round(c + r, 4)  # −(1 + α/2)/(1 − α/2), −(1 − α/2)/(1 + α/2)
    (-1.6667, -0.6)
    """
    if not 0 < alpha < 2:
        raise InputError(f"alpha must be in (0, 2) for a bounded exclusion disk, got {alpha!r}")
    return -(4 + alpha**2) / (4 - alpha**2), 4 * alpha / (4 - alpha**2)


def _compress(w: np.ndarray) -> np.ndarray:
    """Radius compression of the Nyquist overview: |W| inside the unit circle, 1 + log10|W| outside."""
    r = np.abs(w)
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.where(r <= 1.0, r, 1.0 + np.log10(np.maximum(r, 1.0)))
        return np.where(r > 0, w / np.where(r > 0, r, 1.0) * rho, np.where(np.isnan(r), np.nan, 0.0))


def nyquist_plot(design: Design, result: MarginResult, omega=None, ts: float | None = None,
                 axes: Sequence[Axes] | None = None, method: str = "zoh") -> Sequence[Axes]:
    """Nyquist plot of W = Gc·Gp in two panels; returns the two Axes (overview, zoom).

    * overview: the whole curve with its radius compressed (``|W|`` inside the unit circle,
      ``1 + log10 |W|`` outside, rings at 20, 40, 60, … dB), so the branches that the integrators and the
      resonant model send to infinity stay on the figure while the unit circle and −1 keep their places;
    * zoom: the linear plane on [−3, 1] × [−2, 2] with the unit circle (gid ``unit-circle``), the −1 point
      (gid ``minus-one``) and the exclusion disk of the balanced disk margin α (gid ``disk``; centre and radius
      from :func:`disk_exclusion`: the disk between −(1 + α/2)/(1 − α/2) and −(1 − α/2)/(1 + α/2) that
      ``|S − T| < 2/α`` keeps W out of), touched by W at ``result.disk_omega``.

    Both show ω > 0 (solid) and its mirror ω < 0 (dashed), W at ω_gc (on the unit circle) and at the +GM/−GM
    phase crossings (on the negative real axis). Parameters as :func:`loop_bode_plot`; the curve is
    :func:`~eadrc.analysis.frequency.nyquist_curve`'s.
    """
    ts = _checked_result(design, result, ts)
    if omega is None:
        ws = [c.omega for c in result.crossings]
        lo, hi = min([1e-2, *(0.1 * w for w in ws)]), max([1e4, *(10.0 * w for w in ws)])
        if ts is not None:
            hi = min(hi, math.pi / ts * (1 - 1e-6))
        omega = _grid(design, ts, method, lo, hi, per_decade=300, extra=_result_points(result))
    else:
        omega = np.asarray(omega, dtype=float)
        if ts is not None:
            omega = omega[omega <= math.pi / ts]
    W = nyquist_curve(design, omega, ts=ts, method=method).W
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(12, 7.5))
    a1, a2 = axes
    th = np.linspace(0, 2 * np.pi, 361)
    curve = (r"$W(j\omega)$" if ts is None else r"$W(e^{j\omega T_s})$") + ", ω > 0"
    for ax, f in ((a1, _compress), (a2, lambda z: z)):
        z = f(W)
        ax.plot(z.real, z.imag, color="C0", lw=1.1, label=curve)
        ax.plot(z.real, -z.imag, color="C0", lw=0.7, ls="--", alpha=0.6, label="ω < 0 (mirror)")
        ax.plot(np.cos(th), np.sin(th), color="k", lw=0.7, gid="unit-circle", label="unit circle |W| = 1")
        ax.plot([-1.0], [0.0], "+", color="r", ms=12, mew=2, gid="minus-one", label="−1", zorder=6)
        ax.axhline(0, color="0.5", lw=0.5)
        ax.axvline(0, color="0.5", lw=0.5)
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
    rmax = float(np.nanmax(np.abs(_compress(W)), initial=1.0))
    for k in range(1, int(math.floor(rmax - 1)) + 1):
        a1.plot((1 + k) * np.cos(th), (1 + k) * np.sin(th), color="0.7", lw=0.5, ls=":")
        a1.text((1 + k) * math.cos(math.radians(60)), (1 + k) * math.sin(math.radians(60)), f"{20 * k} dB",
                fontsize=6, color="0.4")
    _nyquist_marks(design, result, ts, method, a1, a2, th)
    _nyquist_frame(result, a1, a2, rmax)
    a1.figure.suptitle("Nyquist of W = Gc·Gp: " + design_label(design, ts) + _margin_summary(result), fontsize=10)
    return axes


def _nyquist_marks(design: Design, result: MarginResult, ts: float | None, method: str, a1: Axes, a2: Axes,
                   th: np.ndarray) -> None:
    """The exclusion disk of the disk margin and the points at max |S − T|, ω_gc and the ±GM crossings."""
    if result.stable and result.disk_margin is not None and 0 < result.disk_margin < 2:
        c, r = disk_exclusion(result.disk_margin)
        lab = (f"exclusion disk of α={result.disk_margin:.3f}: centre {c:.3f}, radius {r:.3f}\n"
               f"(W avoids it: ±{result.disk_phase_deg:.1f}°, "
               f"{result.disk_gain_interval_db[0]:.1f}…{result.disk_gain_interval_db[1]:.1f} dB guaranteed)")
        a2.add_patch(Circle((c, 0.0), r, facecolor="C3", alpha=0.2, edgecolor="C3", gid="disk", label=lab))
        edge = (c + r * np.exp(1j * th))
        a1.add_patch(Polygon(np.column_stack([_compress(edge).real, _compress(edge).imag]), closed=True,
                             facecolor="C3", alpha=0.2, edgecolor="C3", label="exclusion disk (compressed)"))
        if result.disk_omega is not None and math.isfinite(result.disk_omega):
            wd = complex(closed_loop_maps(design, [result.disk_omega], ts=ts, method=method).W[0])
            a2.plot([wd.real], [wd.imag], "*", color="C3", ms=10, zorder=6,
                    label=f"max |S−T| at ω = {result.disk_omega:.4g} rad/s")
    if result.stable and result.w_gc is not None:
        pts = [(result.w_gc, "o", "C2", f"ωgc: PM = {result.pm_deg:.1f}°")]
        up, lo = _gm_crossings(result)
        pts += [(c.omega, "D", col, f"{n} = {c.value:.1f} dB") for c, n, col in ((up, "+GM", "C3"), (lo, "−GM", "C4"))
                if c is not None]
        vals = closed_loop_maps(design, [p[0] for p in pts], ts=ts, method=method).W
        for (_, mk, col, lab), v in zip(pts, vals, strict=True):
            for ax, f in ((a1, _compress), (a2, lambda z: z)):
                z = complex(f(np.array([v]))[0])
                ax.plot([z.real], [z.imag], mk, color=col, ms=6, zorder=6, label=lab if ax is a2 else None)


def _nyquist_frame(result: MarginResult, a1: Axes, a2: Axes, rmax: float) -> None:
    """Limits, labels, titles and legends of the two Nyquist panels (the zoom widened to keep the −GM point)."""
    lim = rmax * 1.05
    a1.set_xlim(-lim, lim)
    a1.set_ylim(-lim, lim)
    x0 = _ZOOM[0][0]
    if result.stable and result.gm_lower_db is not None and math.isfinite(result.gm_lower_db):
        x0 = min(x0, -1.15 * 10 ** (-result.gm_lower_db / 20))  # keep the −GM point in the zoom
    a2.set_xlim(x0, _ZOOM[0][1])
    a2.set_ylim(*(np.array(_ZOOM[1]) * (_ZOOM[0][1] - x0) / (_ZOOM[0][1] - _ZOOM[0][0])))
    a1.set_xlabel("Re W, radius compressed: 1 + log10|W| outside |W| = 1")
    a1.set_ylabel("Im W (compressed radius)")
    a2.set_xlabel("Re W")
    a2.set_ylabel("Im W")
    a1.set_title("overview (compressed radius)", fontsize=9)
    a2.set_title("zoom around −1 (linear)", fontsize=9)
    for ax in (a1, a2):
        ax.legend(fontsize=LEGEND_FONTSIZE, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2)
