"""Figures of the frequency-adaptive RESO (matplotlib). Computation never imports this module.

:func:`plot_exp5` shows Exp5: the estimate ω̂_r(t) of the adaptive run (and the oracle's scheduled value)
against the reference's true frequency, and the tracking error of the four runs, for the frequency switch and
(when run) the drift. :func:`plot_frozen_margins` shows the frozen-ω_r margins over [wr_min, wr_max]: phase
margin, gain margins, disk margin and the largest closed-loop |z|. Every axis names its unit.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ..time.adaptive import Exp5Result, Exp5Run, FrozenMargins, exp5_frequencies

__all__ = ["plot_exp5", "plot_frozen_margins"]

_COLORS = {"reso-fixed": "C0", "reso-oracle": "C2", "reso-adaptive": "C3", "gpio": "C7"}


def _save(fig: Figure, path: str | None) -> Figure:
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


def _case_column(ax: np.ndarray, runs: tuple[Exp5Run, ...], freq, title: str, band: float = 0.02) -> None:
    """One case of Exp5 in a column of three axes: ω̂_r/2π against f(t) [Hz], e [rad] of every run, and a zoom
    of e over the last 10 s (the window of rms_error_ss)."""
    t = runs[0].result.t
    f_true = np.asarray(freq(t), dtype=float)
    ax[0].plot(t, f_true, "k--", lw=1.2, label="f(t) (reference)", zorder=4)
    ax[0].fill_between(t, f_true * (1 - band), f_true * (1 + band), color="0.85", zorder=0,
                       label=f"±{100 * band:g} % of f(t)")
    for run in runs:
        base = run.label.removeprefix("drift ")
        c = _COLORS.get(base, "C1")
        if run.wr_trace is not None:
            ax[0].plot(t, run.wr_trace / (2 * math.pi), color=c, lw=1.0, label=f"{base}: ω̂r/2π")
        res = run.result
        lab = f"{base}, RMS e ss = {res.metrics.rms_error_ss:.3g} rad"
        ax[1].plot(t, res.e, color=c, lw=0.6, label=lab)
        z = t >= t[-1] - 10.0
        ax[2].plot(t[z], res.e[z], color=c, lw=0.6)
    ax[0].set_ylabel("frequency [Hz]")
    ax[1].set_ylabel("e = θ1* − θ1 [rad]")
    ax[2].set_ylabel("e, last 10 s [rad]")
    ax[2].set_xlabel("t [s]")
    ax[0].set_title(title, fontsize=9)
    ax[0].legend(fontsize=7, loc="upper right")
    ax[1].legend(fontsize=7, loc="upper right")
    # the adaptive run's summary, on the estimate's panel
    ad = next((r for r in runs if r.wr_final is not None), None)
    if ad is not None:
        at = ad.wr_settled_at_s
        st = ("never settles" if at is None or not math.isfinite(at) else
              f"within ±{100 * band:g} % of f(t) from t = {at:.2f} s on")
        ax[0].text(0.01, 0.04, f"ω̂r final {ad.wr_final:.4g} rad/s ({ad.wr_final / (2 * math.pi):.4g} Hz), {st}",
                   transform=ax[0].transAxes, fontsize=7)
    for a in ax:
        a.grid(True, alpha=0.3)


def plot_exp5(out: Exp5Result, path: str | None = None) -> Figure:
    """Exp5 (and the drift case, when run): per case the estimate against the true frequency, the tracking
    errors of the four runs and their last 10 s; returns the Figure (written to ``path`` and closed when given).
    """
    duration = float(out.runs[0].result.t[-1] + (out.runs[0].result.t[1] - out.runs[0].result.t[0]))
    f_switch, f_drift = exp5_frequencies(duration)
    cases = [(out.runs, f_switch, "frequency switch 2.44 → 1.8 Hz at 10 s")]
    if out.drift:
        cases.append((out.drift, f_drift, "drift: linear chirp 2.44 → 1.9 Hz"))
    fig, ax = plt.subplots(3, len(cases), figsize=(6.5 * len(cases), 8.5), squeeze=False)
    for j in range(len(cases)):  # the estimate and the whole-run error share t; the last row is a zoom
        ax[1, j].sharex(ax[0, j])
        ax[0, j].tick_params(labelbottom=False)
    for j, (runs, freq, title) in enumerate(cases):
        _case_column(ax[:, j], runs, freq, title)
    s = out.settings
    fig.suptitle(f"{out.name}: frequency-adaptive RESO on the ECP 205a (ωr range [{s.wr_min:.4g}, {s.wr_max:.4g}] "
                 f"rad/s, update every {s.update_period} samples, rate ≤ {s.rate:g} rad/s², FLL gain {s.gain:g} 1/s)",
                 fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return _save(fig, path)


def plot_frozen_margins(fm: FrozenMargins, path: str | None = None, *, title: str | None = None) -> Figure:
    """The frozen-ω_r margins against ω_r [rad/s]: phase margin [deg], upper and lower gain margins [dB], disk
    margin [1] and the largest closed-loop |z| (with the stability bound 1); returns the Figure."""
    w = fm.wr
    fig, ax = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    ax[0, 0].plot(w, fm.column("pm_deg"), "o-", ms=3)
    ax[0, 0].set_ylabel("phase margin [deg]")
    ax[0, 1].plot(w, fm.column("gm_upper_db"), "o-", ms=3, label="upper (gain increase)")
    ax[0, 1].plot(w, -fm.column("gm_lower_db"), "s-", ms=3, label="lower (gain decrease), sign flipped")
    ax[0, 1].set_ylabel("gain margin [dB]")
    ax[0, 1].legend(fontsize=7)
    ax[1, 0].plot(w, fm.column("disk_margin"), "o-", ms=3)
    ax[1, 0].set_ylabel("disk margin [1]")
    ax[1, 1].plot(w, fm.radius, "o-", ms=3, label="scheduled coefficients")
    ax[1, 1].axhline(1.0, color="k", ls="--", lw=1, label="|z| = 1 (stability bound)")
    ax[1, 1].set_ylabel("largest closed-loop |z| [1]")
    ax[1, 1].legend(fontsize=7)
    for a in ax[1]:
        a.set_xlabel("frozen ωr [rad/s]")
    for a in ax.flat:
        a.grid(True, alpha=0.3)
    fig.suptitle(title or f"frozen-ωr margins over [{w[0]:.4g}, {w[-1]:.4g}] rad/s ({w.size} points)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return _save(fig, path)
