"""Time plots like the paper's Figs 10–15 (matplotlib). Computation never imports this module."""

from __future__ import annotations

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from .experiments import ExperimentResult, Run
from .psd import PSDResult

__all__ = ["plot_run", "plot_experiment", "plot_psd"]


def _finish(fig: Figure, path: str | None) -> Figure:
    """Lay out ``fig``; write it to ``path`` and close it when a path is given; return it."""
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


def plot_run(run: Run, path: str | None = None) -> Figure:
    """Fig. 10 layout for one run: positions, error and estimate, estimation error, control, F vs F̂."""
    s = run.result
    fig, ax = plt.subplots(5, 1, figsize=(8, 10), sharex=True)
    ax[0].plot(s.t, s.r, "k--", lw=0.8, label="θ1*")
    for i in range(3):
        ax[0].plot(s.t, s.theta[:, i], lw=0.8, label=f"θ{i + 1}")
    ax[0].set_ylabel("angle [rad]")
    ax[0].legend(loc="upper right", ncol=4, fontsize=7)
    ax[1].plot(s.t, s.e, lw=0.8, label="e")
    ax[1].plot(s.t, s.e_hat, lw=0.8, label="ê")
    ax[1].set_ylabel("error [rad]")
    ax[1].legend(loc="upper right", fontsize=7)
    ax[2].plot(s.t, s.e - s.e_hat, lw=0.8)
    ax[2].set_ylabel("e − ê [rad]")
    ax[3].plot(s.t, s.u, lw=0.6)
    ax[3].set_ylabel("τ [N·m]")
    ax[4].plot(s.t, s.F_true, lw=0.8, label="F (plant)")
    ax[4].plot(s.t, s.F_hat, lw=0.8, label="F̂")
    ax[4].set_ylabel("F [rad/s²]")
    ax[4].set_xlabel("t [s]")
    ax[4].legend(loc="upper right", fontsize=7)
    fig.suptitle(run.label)
    return _finish(fig, path)


def plot_experiment(out: ExperimentResult, path: str | None = None) -> Figure:
    """Figs 11–15 layout: tracking error and control signal of every run of an experiment, overlaid."""
    if len(out.runs) == 1:
        return plot_run(out.runs[0], path)
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for run in out.runs:
        s = run.result
        ax[0].plot(s.t, s.theta[:, 0], lw=0.8, label=run.label)
        ax[1].plot(s.t, s.e, lw=0.8, label=run.label)
        ax[2].plot(s.t, s.u, lw=0.5, label=run.label)
    ax[0].plot(out.runs[0].result.t, out.runs[0].result.r, "k--", lw=0.8, label="θ1*")
    ax[0].set_ylabel("θ1 [rad]")
    ax[1].set_ylabel("e [rad]")
    ax[2].set_ylabel("τ [N·m]")
    ax[2].set_xlabel("t [s]")
    ax[1].legend(loc="upper right", fontsize=7)
    fig.suptitle(f"{out.name}: {out.description}")
    return _finish(fig, path)


def plot_psd(res: PSDResult, path: str | None = None, *, title: str | None = None, unit: str = "unit") -> Figure:
    """Fig. 9b: the Welch PSD [unit²/Hz] against f [Hz], the dominant frequency marked.

    ``title`` names the source (default none); ``unit`` is the signal's unit (the PSD is in ``unit``²/Hz).
    """
    import math  # here: the module's imports belong to the other figures

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.semilogy(res.f, res.pxx, lw=0.8)
    peak = res.peak_psd if math.isfinite(res.peak_psd) else float(res.pxx.max())
    ax.axvline(res.dominant_hz, color="r", ls="--", lw=0.8)
    ax.plot([res.dominant_hz], [peak], "rv", ms=6,
            label=f"peak {res.dominant_hz:#.4g} Hz ({2 * math.pi * res.dominant_hz:#.4g} rad/s)")
    f_hi = min(res.fs / 2, 20 * res.dominant_hz)
    ax.set_xlim(0, f_hi)
    shown = res.pxx[(res.f <= f_hi) & (res.pxx > 0)]
    if shown.size:  # the decades shown: those of the plotted band, not of the band up to fs/2
        ax.set_ylim(max(float(shown.min()), peak * 1e-14) / 3, 3 * max(peak, float(shown.max())))
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel(f"PSD [{unit}²/Hz]")
    ax.set_title((f"{title}\n" if title else "") + f"Welch: fs {res.fs:.4g} Hz, nperseg {res.nperseg} "
                 f"(resolution {res.resolution_hz:.3g} Hz), nfft {res.nfft}", fontsize=9)
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax.legend(fontsize=8)
    return _finish(fig, path)
