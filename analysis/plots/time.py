"""Time plots like the paper's Figs 10–15 (matplotlib). Computation never imports this module.

:func:`plot_run` and :func:`plot_experiment` show the whole run next to a steady-state zoom (the last two
periods of the reference: 20 s of a 2.44 Hz signal is a solid band otherwise), every axis with its unit (the
plant's: θ [rad] and τ [N·m] of a chain, y and u in a TF plant's units), every
figure titled with its design (:func:`~eadrc.analysis.plots.frequency.design_label`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ...design.units import PlantUnits
from ..identify.psd import PSDResult
from ..time.experiments import ExperimentResult, Run
from .frequency import design_label

__all__ = ["plot_run", "plot_experiment", "plot_psd"]


def _finish(fig: Figure, path: str | None) -> Figure:
    """Lay out ``fig``; write it to ``path`` and close it when a path is given; return it."""
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


def _steady_window(t: np.ndarray, r: np.ndarray, periods: int = 2) -> tuple[float, float]:
    """The last ``periods`` periods of the reference ``r`` (its upward crossings of the mean over the second half
    of the run); the last 10 % of the run when ``r`` has no such period."""
    t_end = float(t[-1])
    half = t >= t[0] + 0.5 * (t_end - t[0])
    x = r[half] - np.mean(r[half])
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    if up.size >= 3:
        period = float(np.median(np.diff(t[half][up])))
        if periods * period < t_end - t[0]:
            return t_end - periods * period, t_end
    return t_end - 0.1 * (t_end - t[0]), t_end


@dataclass(frozen=True)
class _Names:
    """How a run's plant names its signals: the measured output, its unit, the input and its unit, F's unit."""

    y: str
    y_unit: str
    u: str
    u_unit: str
    F_unit: str


def _names(run: Run) -> _Names:
    """θ_sensor [rad] and τ [N·m] for a chain, y and u in the plant's units for a TF; F in output unit/s^n."""
    p = run.design.plant
    units = PlantUnits.of(p, run.design.observer.n)
    lab = p.signal_labels
    return _Names(lab.output, units.output, lab.input, lab.input_unit, units.disturbance_label)


def _run_title(run: Run, fields: Sequence[str] | None = None) -> str:
    """The design of a run: observer, ωc, ωo, ωr, b0, Ts, and the discretisation (method, control law)."""
    dd = run.dd
    return design_label(run.design, dd.ts, fields=fields) + f" ({dd.method}, {dd.law} law)"


def _grid_axes(rows: int, height: float) -> tuple[Figure, np.ndarray]:
    """``rows`` × 2 Axes: the whole run (left, shared t) and the steady-state zoom (right, shared t)."""
    fig = plt.figure(figsize=(12, height))
    gs = fig.add_gridspec(rows, 2, width_ratios=(2.2, 1.0))
    ax = np.empty((rows, 2), dtype=object)
    for i in range(rows):
        ax[i, 0] = fig.add_subplot(gs[i, 0], sharex=ax[0, 0] if i else None)
        ax[i, 1] = fig.add_subplot(gs[i, 1], sharex=ax[0, 1] if i else None)
    for i in range(rows - 1):
        for j in range(2):
            ax[i, j].tick_params(labelbottom=False)
    return fig, ax


def _finish_grid(fig: Figure, ax: np.ndarray, win: tuple[float, float], path: str | None,
                 bottom: float = 0.0) -> Figure:
    """Shade the zoom window on the whole-run panels, title the zoom column, grid, lay out, write."""
    for a in ax[:, 0]:
        a.axvspan(*win, color="0.85", zorder=0)
    ax[0, 0].set_title("whole run (grey: the zoom window)", fontsize=9)
    ax[0, 1].set_title(f"steady state: {win[0]:.3g} … {win[1]:.3g} s (last 2 reference periods)", fontsize=9)
    ax[-1, 0].set_xlabel("t [s]")
    ax[-1, 1].set_xlabel("t [s]")
    for a in ax.flat:
        a.grid(True, alpha=0.3)
    fig.tight_layout(rect=(0, bottom, 1, 0.955))
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


def plot_run(run: Run, path: str | None = None) -> Figure:
    """Fig. 10 layout for one run, the whole run (left) and a steady-state zoom (right, the last two periods of
    the reference); returns the Figure (written to ``path`` and closed when given).

    Rows: reference θ1* and disc angles θ1..θN [rad] (a TF plant: y* and y in its output unit); tracking error
    e = θ1* − θ1 (dark, thin, on top) and the observer's ê (wide, light, underneath); estimation error e − ê;
    command τ [N·m] (a TF: u in its input unit) with its limits; disturbance F of the error model (dark, on top)
    and its estimate F̂ (wide, light) [output unit/sⁿ]. The figure is titled with the run's label and design
    (observer, ωc, ωo, ωr, b0, Ts, discretisation).
    """
    s = run.result
    nm = _names(run)
    traces = run.design.plant.signal_labels.traces
    win = _steady_window(s.t, s.r)
    z = s.t >= win[0]
    fig, ax = _grid_axes(5, 12.5)
    for j, m in ((0, slice(None)), (1, z)):
        t = s.t[m]
        a = ax[0, j]
        a.plot(t, s.r[m], "k--", lw=1.2, label=f"{nm.y}* (reference)", zorder=4)
        for i in range(s.theta.shape[1]):
            a.plot(t, s.theta[m, i], color=f"C{i % 10}", lw=0.8, label=traces[i])
        a = ax[1, j]
        a.plot(t, s.e_hat[m], color="C1", lw=2.6, alpha=0.55, label="ê (observer estimate)", zorder=2)
        a.plot(t, s.e[m], color="navy", lw=0.8, label=f"e = {nm.y}* − {nm.y} (true)", zorder=3)
        ax[2, j].plot(t, (s.e - s.e_hat)[m], color="C4", lw=0.7, label="e − ê")
        a = ax[3, j]
        a.plot(t, s.u[m], color="C3", lw=0.7, label=f"{nm.u} (applied)")
        for lim in (run.dd.u_min, run.dd.u_max):
            if np.isfinite(lim) and j == 0:
                a.axhline(lim, color="C3", ls=":", lw=0.8, label="command limits" if lim == run.dd.u_max else None)
        a = ax[4, j]
        a.plot(t, s.F_hat[m], color="C2", lw=2.6, alpha=0.55, label="F̂ (observer estimate)", zorder=2)
        a.plot(t, s.F_true[m], color="darkgreen", lw=0.8, label="F (plant, true)", zorder=3)
    met = s.metrics
    for i, txt in ((1, f"RMS e (steady state) = {met.rms_error_ss:.3g} {nm.y_unit}"),
                   (2, f"RMS e − ê (steady state) = {met.est_error_rms:.3g} {nm.y_unit}")):
        ax[i, 1].text(0.01, 0.03, txt, transform=ax[i, 1].transAxes, va="bottom", fontsize=7, zorder=6,
                      bbox=dict(fc="white", ec="none", alpha=0.8))
    labels = (run.design.plant.signal_labels.quantity, f"error [{nm.y_unit}]",
              f"e − ê [{nm.y_unit}]", f"{nm.u} [{nm.u_unit}]", f"F [{nm.F_unit}]")
    for i, lab in enumerate(labels):
        ax[i, 0].set_ylabel(lab)
        ax[i, 1].set_ylabel(lab)
        ax[i, 1].legend(loc="upper right", fontsize=7, ncol=2 if i == 0 else 1)
    fig.suptitle(f"{run.label}: {_run_title(run)}", fontsize=10)
    return _finish_grid(fig, ax, win, path)


def plot_experiment(out: ExperimentResult, path: str | None = None) -> Figure:
    """Figs 11–15 layout: θ1 against the reference, tracking error e [rad] and command τ [N·m] of every run (the
    plant's measured output and units), overlaid, over the whole run (left) and the last two reference periods
    (right); returns the Figure.

    The title names the experiment and the design values every run shares; each legend entry the run's label,
    the values that differ and its steady-state RMS error. One run: :func:`plot_run`.
    """
    if len(out.runs) == 1:
        return plot_run(out.runs[0], path)
    keys = ("observer", "wc", "wo", "wr", "b0", "ts")
    vals = {k: {_run_title(r, (k,)) for r in out.runs} for k in keys}
    common = [k for k in keys if len(vals[k]) == 1]
    own = [k for k in keys if k not in common]
    s0 = out.runs[0].result
    nm = _names(out.runs[0])
    win = _steady_window(s0.t, s0.r)
    fig, ax = _grid_axes(3, 9.5)
    for k, run in enumerate(out.runs):
        s = run.result
        z = s.t >= win[0]
        lab = run.label + (f" [{design_label(run.design, run.dd.ts, fields=own)}]" if own else "") + \
            f", RMS e ss = {s.metrics.rms_error_ss:.3g} {nm.y_unit}"
        for j, m in ((0, slice(None)), (1, z)):
            c = f"C{k % 10}"
            ax[0, j].plot(s.t[m], s.y[m], color=c, lw=0.8, label=lab if j == 0 else None)
            ax[1, j].plot(s.t[m], s.e[m], color=c, lw=0.8)
            ax[2, j].plot(s.t[m], s.u[m], color=c, lw=0.6)
    for j, m in ((0, slice(None)), (1, s0.t >= win[0])):
        ax[0, j].plot(s0.t[m], s0.r[m], "k--", lw=1.2, label=f"{nm.y}* (reference)" if j == 0 else None, zorder=4)
    for i, lab in enumerate((f"{nm.y} [{nm.y_unit}]", f"e = {nm.y}* − {nm.y} [{nm.y_unit}]",
                             f"{nm.u} [{nm.u_unit}]")):
        ax[i, 0].set_ylabel(lab)
        ax[i, 1].set_ylabel(lab)
    n = len(out.runs) + 1
    fig.legend(*ax[0, 0].get_legend_handles_labels(), loc="lower center", ncol=2 if n > 3 else n, fontsize=7)
    shared = _run_title(out.runs[0], common) if common else ""
    fig.suptitle(f"{out.name}: {out.description}" + (f"\n{shared}" if shared else ""), fontsize=10)
    return _finish_grid(fig, ax, win, path, bottom=0.022 * ((n + 1) // 2) + 0.015)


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
