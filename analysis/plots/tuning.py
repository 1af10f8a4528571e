"""Figures of a tuning result (matplotlib). Computation never imports this module."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import control
import matplotlib.pyplot as plt
import numpy as np

from ...design.units import PlantUnits

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ...design import Design
    from ..tuning import TuneResult

__all__ = ["tuning_figure", "plot_tuning", "start_label"]


def _responses(design, w: np.ndarray, ts: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """S, T and Gc·S on ``w`` (sampled loop when ``ts``; a measured response: interpolated, with the ZOH factor
    when sampled, as the verification)."""
    if ts:
        gc, z = design.discretize(ts).controller_ss(), np.exp(1j * w * ts)
    else:
        gc, z = design.controller_ss(), 1j * w
    C = np.ravel(gc(z))
    if design.plant.has_model:
        gp = design.plant.state_space()
        G = np.ravel((control.c2d(gp, ts, "zoh") if ts else gp)(z))
    else:
        G = design.plant.frequency_response(w)
        if ts:
            G = G * (1 - np.exp(-1j * w * ts)) / (1j * w * ts)
    L = C * G
    S = 1 / (1 + L)
    return S, S * L, C * S


def start_label(design: Design) -> str:
    """The legend name of the tuner's start design: its plant's defaults' ``design_label`` when it is their start
    design (:func:`~eadrc.analysis.tuning.baseline_label`; the ECP 205a's file: "hand tuning (paper)"), else
    ``"start design"``."""
    from ..tuning.result import baseline_label

    return baseline_label(design)


def _describe(design: Design) -> str:
    wr = ", ".join(f"{w:.4g}" for w in design.wr)
    return (f"{design.observer.name} wc={design.wc:.4g}, wo={design.wo:.4g}" + (f", wr={wr}" if wr else "")
            + f" rad/s, b0={design.b0:.4g}")


def tuning_figure(res: TuneResult) -> Figure:
    """Sensitivity, balanced-disk and noise-gain curves of the tuned design and the start design, with bounds.

    Parameters
    ----------
    res : TuneResult
        A result of :func:`eadrc.analysis.tuning.tune` (sampled curves when ``res.spec.ts``).

    Returns
    -------
    matplotlib.figure.Figure
        Three panels: |S| with the reference frequency ω_ref, |S − T| with the disk-margin bound 2/α, |Gc S| with
        the noise bound. The start design is labelled ``res.baseline_label`` (the plant's defaults' name of their
        start design, else "start design"); the title names both designs. Units follow the plant.
    """
    spec = res.spec
    plant = res.design.plant
    lo, hi = spec.band(plant)
    w = np.logspace(math.log10(lo), math.log10(hi) - 1e-9, 2000)
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 9.0), sharex=True)
    base = res.baseline_label
    for design, label, style in ((res.design, "tuned", "-"), (res.baseline, base, "--")):
        S, T, Gn = _responses(design, w, spec.ts)
        axes[0].semilogx(w, 20 * np.log10(np.abs(S)), style, label=label)
        axes[1].semilogx(w, 20 * np.log10(np.abs(S - T)), style, label=label)
        axes[2].semilogx(w, 20 * np.log10(np.abs(Gn)), style, label=label)
    axes[0].axvline(spec.w_ref, color="0.6", lw=0.8, label=f"w_ref = {spec.w_ref:.4g} rad/s (reference)")
    axes[0].set_ylabel("|S| [dB]")
    req = spec.required_disk_margin()
    if req is not None:
        axes[1].axhline(20 * math.log10(2 / req[0]), color="r", lw=1, label=f"2/alpha, alpha={req[0]:.3g}")
    axes[1].set_ylabel("|S - T| [dB]")
    if spec.max_noise_gain_db is not None:
        axes[2].hlines(spec.max_noise_gain_db, spec.noise_corner, w[-1], color="r", lw=1,
                       label=f"noise bound {spec.max_noise_gain_db:g} dB above {spec.noise_corner:g} rad/s")
    units = PlantUnits.of(plant, res.design.observer.n)
    axes[2].set_ylabel(f"|Gc S| [dB re 1 {units.input}/{units.output}]")
    axes[2].set_xlabel("frequency [rad/s]")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    loop = f"sampled, Ts = {spec.ts:g} s" if spec.ts else "continuous"
    fig.suptitle(f"tuned: {_describe(res.design)}\n{base}: {_describe(res.baseline)}\n({loop}; b0 in "
                 f"{units.b0_inline})", fontsize=10)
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
