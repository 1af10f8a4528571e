"""The figure of the interactive tuning view (notebook 09): loop Bode, |S| and |Gc·S|, the Exp1 response.

Drawn from a :class:`~eadrc.analysis.interactive.TuningView` (no computation of its own beyond dB and degrees):
the Bode plot of W with its margins marked (:func:`~eadrc.analysis.plots.frequency.loop_bode_plot`), |S| = |Ge|
and |Gc·S| = |Gn| of the continuous loop, and the tracking error and control signal of the Exp1 run.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ..interactive import TuningView
from .frequency import loop_bode_plot

__all__ = ["tuning_view_figure", "close_figure"]


def tuning_view_figure(view: TuningView) -> Figure:
    """One figure: |W| and arg W (full width, margins marked), then |S| and |Gc·S| [dB], then e(t) and τ(t).

    The panels carry gids ``bode-mag``, ``bode-phase``, ``S``, ``GcS``, ``exp1-error``, ``exp1-control``; the
    curves of |S| and |Gc·S| the gids ``S`` and ``GcS`` (values ``20·log10|·|`` of ``view.maps``).
    """
    fig = plt.figure(figsize=(9.5, 10.5))
    # fixed margins, room for the Bode legends on the right: the same layout for every design, and no tight
    # layout pass (it renders every tick label once more; the live view redraws this figure on every move)
    fig.subplots_adjust(left=0.1, right=0.7, top=0.95, bottom=0.055, hspace=0.6, wspace=0.34)
    ax = fig.subplot_mosaic([["mag", "mag"], ["ph", "ph"], ["S", "GcS"], ["e", "u"]],
                            height_ratios=[1.0, 0.8, 1.0, 1.0])
    bm, bp, s, gcs, e, u = (ax[k] for k in ("mag", "ph", "S", "GcS", "e", "u"))
    bm.sharex(bp)
    loop_bode_plot(view.design, view.margins, axes=(bm, bp))
    for a, gid in ((bm, "bode-mag"), (bp, "bode-phase"), (s, "S"), (gcs, "GcS"), (e, "exp1-error"),
                   (u, "exp1-control")):
        a.set_gid(gid)
    w = view.maps.omega
    with np.errstate(divide="ignore"):
        s_db = 20 * np.log10(np.abs(view.maps.S))
        gcs_db = 20 * np.log10(np.abs(view.maps.Gn))
    s.semilogx(w, s_db, color="C0", gid="S")
    s.axhline(0, color="k", lw=0.7)
    s.set_ylabel("|S| = |Ge| [dB]")
    s.set_title(f"sensitivity S = 1/(1 + W), peak {float(np.nanmax(s_db)):.2f} dB", fontsize=9)
    gcs.semilogx(w, gcs_db, color="C1", gid="GcS")
    gcs.set_ylabel("|Gc·S| = |Gn| [dB re N·m/rad]")
    gcs.set_title("noise to control Gc·S", fontsize=9)
    for a in (s, gcs):
        a.set_xlabel("ω [rad/s]")
        a.grid(True, which="both", alpha=0.3)
    if view.exp1 is not None:
        r = view.exp1.runs[0].result
        e.plot(r.t, r.e, lw=0.7, color="C0")
        u.plot(r.t, r.u, lw=0.5, color="C3")
        m = view.exp1_metrics
        e.set_title(f"Exp1 (physical plant, Ts = {view.ts * 1e3:g} ms)\nRMS e = {m['rms_error']:.3g} rad", fontsize=9)
        u.set_title(f"control: RMS τ = {m['control_rms']:.3g} N·m\nnoise RMS {m['control_noise_rms']:.3g} N·m",
                    fontsize=9)
    else:
        for a in (e, u):
            a.text(0.5, 0.5, "no simulation", transform=a.transAxes, ha="center")
    e.set_ylabel("e = θ1* − θ1 [rad]")
    u.set_ylabel("τ [N·m]")
    for a in (e, u):
        a.set_xlabel("t [s]")
        a.grid(True, alpha=0.3)
    return fig


def close_figure(fig: Figure) -> None:
    """Release ``fig`` from pyplot (the live view draws a new figure per slider change)."""
    plt.close(fig)
