"""Figures of a tuning result (matplotlib). Computation never imports this module."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import control
import matplotlib.pyplot as plt
import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .tuning import TuneResult

__all__ = ["tuning_figure", "plot_tuning"]


def _responses(design, w: np.ndarray, ts: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """S, T and Gc·S on ``w`` (sampled loop when ``ts``)."""
    gp = design.plant.state_space(1)
    if ts:
        gc, gp = design.discretize(ts).controller_ss(), control.c2d(gp, ts, "zoh")
        z = np.exp(1j * w * ts)
    else:
        gc, z = design.controller_ss(), 1j * w
    L = np.ravel((gc * gp)(z))
    C = np.ravel(gc(z))
    S = 1 / (1 + L)
    return S, S * L, C * S


def tuning_figure(res: TuneResult) -> Figure:
    """Sensitivity, balanced-disk and noise-gain curves of the tuned design and the baseline, with bounds.

    Parameters
    ----------
    res : TuneResult
        A result of :func:`eadrc.analysis.tuning.tune` (sampled curves when ``res.spec.ts``).

    Returns
    -------
    matplotlib.figure.Figure
        Three panels: |S|, |S − T| with the disk-margin bound 2/α, |Gc S| with the noise bound.
    """
    spec = res.spec
    hi = math.pi / spec.ts if spec.ts else 1e4
    w = np.logspace(-1, math.log10(hi) - 1e-9, 2000)
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.5), sharex=True)
    for design, label, style in ((res.design, "tuned", "-"), (res.baseline, "hand tuning (paper)", "--")):
        S, T, Gn = _responses(design, w, spec.ts)
        axes[0].semilogx(w, 20 * np.log10(np.abs(S)), style, label=label)
        axes[1].semilogx(w, 20 * np.log10(np.abs(S - T)), style, label=label)
        axes[2].semilogx(w, 20 * np.log10(np.abs(Gn)), style, label=label)
    axes[0].axvline(spec.w_ref, color="0.6", lw=0.8)
    axes[0].set_ylabel("|S| [dB]")
    req = spec.required_disk_margin()
    if req is not None:
        axes[1].axhline(20 * math.log10(2 / req[0]), color="r", lw=1, label=f"2/alpha, alpha={req[0]:.3g}")
    axes[1].set_ylabel("|S - T| [dB]")
    if spec.max_noise_gain_db is not None:
        axes[2].hlines(spec.max_noise_gain_db, spec.noise_corner, w[-1], color="r", lw=1, label="noise bound")
    axes[2].set_ylabel("|Gc S| [dB N m/rad]")
    axes[2].set_xlabel("frequency [rad/s]")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    d = res.design
    fig.suptitle(f"tuned wo={d.wo:.4g}, wr={d.wr[0] if d.wr else float('nan'):.4g} vs hand tuning"
                 + (f" (sampled, Ts={spec.ts:g} s)" if spec.ts else " (continuous)"))
    fig.tight_layout()
    return fig


def plot_tuning(res: TuneResult, path: str | Path) -> Path:
    """Write :func:`tuning_figure` to ``path`` (format from the suffix) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = tuning_figure(res)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
