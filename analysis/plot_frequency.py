"""Figures like the paper's Figs 5–7 (|Ge|, |Gd|, |Gn| of RESO vs GPIO) and a Nyquist/Bode view of W.

Plotting only: computation (:mod:`eadrc.analysis.frequency`) never imports this module. The backend is
matplotlib's choice (Agg where there is no display, inline figures in a notebook).
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from ..design import (
    Design,
    InputError,
)
from .frequency import MarginResult, closed_loop_maps

__all__ = ["sensitivity_plot", "loop_bode_plot"]

_TITLES = {"Ge": r"$|G_e(j\omega)|$ (40): reference $\to$ error", "Gd": r"$|G_d(j\omega)|$ (41): load $\to\theta_1$",
           "Gn": r"$|G_n(j\omega)|$ (42): noise $\to\tau$"}


def _label(d: Design) -> str:
    wr = "" if not d.wr else ", ωr=" + ",".join(f"{w:g}" for w in d.wr)
    return f"{d.observer.name.upper()} ωc={d.wc:g}, ωo={d.wo:g}{wr}"


def sensitivity_plot(designs: Sequence[Design], which: str = "Ge", omega=None, ts: float | None = None,
                     ax: Axes | None = None, method: str = "zoh") -> Axes:
    """Magnitude [dB] of Ge (Fig. 5), Gd (Fig. 6) or Gn (Fig. 7) for each design; returns the Axes.

    With ``ts`` the sampled loop, its controller discretised by ``method`` (``zoh`` or ``euler``).
    """
    if which not in _TITLES:
        raise InputError(f"which must be one of Ge, Gd, Gn, got {which!r}")
    omega = np.geomspace(0.1, 1e3, 3000) if omega is None else np.asarray(omega, dtype=float)
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    for d in designs:
        maps = closed_loop_maps(d, omega, ts=ts, method=method)
        mag = np.abs(getattr(maps, which))
        ax.semilogx(omega, 20 * np.log10(np.maximum(mag, 1e-300)), label=_label(d))
    ax.set_xlabel("ω [rad/s]")
    ax.set_ylabel("magnitude [dB]")
    ax.set_title(_TITLES[which])
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return ax


def loop_bode_plot(design: Design, result: MarginResult, omega=None, ts: float | None = None,
                   axes: Sequence[Axes] | None = None) -> Sequence[Axes]:
    """Bode plot of W with every crossing marked; returns the two Axes."""
    omega = np.geomspace(0.5, 3e3, 4000) if omega is None else np.asarray(omega, dtype=float)
    if ts is not None:
        omega = omega[omega < np.pi / ts]
    maps = closed_loop_maps(design, omega, ts=ts)
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    a1, a2 = axes
    a1.semilogx(omega, 20 * np.log10(np.abs(maps.W)))
    a2.semilogx(omega, np.degrees(maps.W_phase))
    a1.axhline(0, color="k", lw=0.5)
    for c in result.crossings:
        ax = a1 if c.kind == "gain" else a2
        ax.axvline(c.omega, color="C1" if c.kind == "gain" else "C3", lw=0.6, ls="--")
    a1.set_ylabel("|W| [dB]")
    a2.set_ylabel("arg W [deg]")
    a2.set_xlabel("ω [rad/s]")
    a1.set_title(_label(design) + ("" if ts is None else f", Ts={ts:g} s"))
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    return axes

