"""The figure of a Monte Carlo run (:mod:`eadrc.analysis.robust`): histograms of the margins over the samples
and the envelope of |S| over the stable samples, with the nominal loop's |S| and the spec's disk-margin bound.

Plotting only: :mod:`eadrc.analysis.robust` never imports this module. Artists carry a ``gid`` (``hist-<key>``,
``bound-disk_margin``, ``nominal-S``, ``envelope-S``) so that a test or a caller can find them.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ..robust import MARGIN_KEYS, RobustResult, SensitivityEnvelope

__all__ = ["robust_plot", "LABELS"]

LABELS = {"gm_upper_db": "+GM [dB]", "gm_lower_db": "−GM [dB]", "pm_deg": "PM [deg]", "disk_margin": "disk margin α",
          "delay_margin_s": "delay margin [ms]"}
"""Axis label of each margin's histogram."""


def robust_plot(result: RobustResult, envelope: SensitivityEnvelope, path: str | None = None) -> Figure:
    """Histograms of every margin over ``result.samples`` and the |S| ``envelope``; written to ``path`` if given.

    Parameters
    ----------
    result : RobustResult
        The run (its kept samples are histogrammed).
    envelope : SensitivityEnvelope
        From :func:`eadrc.analysis.robust.sensitivity_envelope`.
    path : str or None
        Output file (format from the suffix).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), constrained_layout=True)
    flat = axes.ravel()
    s = result.summary
    spec = result.job.spec
    for ax, key in zip(flat[:5], MARGIN_KEYS, strict=True):
        vals = np.array([getattr(x, key) for x in result.samples if getattr(x, key) is not None], float)
        vals = vals[np.isfinite(vals)]
        if key == "delay_margin_s":
            vals = 1e3 * vals
        if vals.size:
            ax.hist(vals, bins=min(40, max(5, int(math.sqrt(vals.size)))), color="tab:blue", alpha=0.8,
                    gid=f"hist-{key}")
        else:
            ax.text(0.5, 0.5, "no finite value", ha="center", va="center", transform=ax.transAxes)
        if key == "disk_margin" and spec is not None and spec.min_disk_margin is not None:
            ax.axvline(spec.min_disk_margin, color="tab:red", ls="--", gid="bound-disk_margin",
                       label=f"spec α ≥ {spec.min_disk_margin:g}")
            ax.legend(loc="upper left", fontsize=8)
        ax.set_xlabel(LABELS[key])
        ax.set_ylabel("samples")
    ax = flat[5]
    e = envelope
    if e.count:
        ax.fill_between(e.w, 20 * np.log10(e.lower), 20 * np.log10(e.upper), color="tab:orange", alpha=0.3,
                        gid="envelope-S", label=f"min–max over {e.count} stable samples")
        ax.semilogx(e.w, 20 * np.log10(e.median), color="tab:orange", lw=1, label="median")
    ax.semilogx(e.w, 20 * np.log10(e.nominal), color="k", lw=1.2, gid="nominal-S", label="nominal")
    ax.set_xscale("log")
    ax.set_xlabel("ω [rad/s]")
    ax.set_ylabel("|S| [dB]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    d = result.job.design
    spec_txt = "" if s.fraction_meeting_spec is None else f", {100 * s.fraction_meeting_spec:.1f} % meet the spec"
    loop_txt = "continuous loop" if result.job.ts is None else f"sampled loop, Ts = {result.job.ts:g} s"
    fig.suptitle(f"{d.observer.name.upper()} ω_c = {d.wc:g}, ω_o = {d.wo:g} rad/s on {s.n_samples} plants "
                 f"({loop_txt}): {100 * s.fraction_stable:.1f} % stable{spec_txt}")
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
