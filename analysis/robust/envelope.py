"""The envelope of the sensitivity |S| over the stable samples of a Monte Carlo job (:class:`SensitivityEnvelope`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...design import Design
from .montecarlo import RobustJob, _sample

__all__ = ["SensitivityEnvelope", "sensitivity_envelope"]


@dataclass(frozen=True)
class SensitivityEnvelope:
    """|S| = |1/(1 + W)| of the stable samples on a frequency grid: the nominal loop and the spread.

    Attributes
    ----------
    w : numpy.ndarray
        Frequencies [rad/s].
    nominal : numpy.ndarray
        |S| of the nominal plant.
    lower, median, upper : numpy.ndarray
        Pointwise minimum, median and maximum of |S| over the samples.
    count : int
        Stable samples in the envelope.
    """

    w: np.ndarray
    nominal: np.ndarray
    lower: np.ndarray
    median: np.ndarray
    upper: np.ndarray
    count: int


def sensitivity_envelope(job: RobustJob, indices: Sequence[int], w: np.ndarray | None = None) -> SensitivityEnvelope:
    """The envelope of |S| over the stable samples ``indices`` of ``job`` (``frequency.loop``'s sensitivity,
    continuous or sampled at ``job.ts``; ``w`` default: 400 log points from 0.1 rad/s to 10 ω_o, below the
    Nyquist frequency when sampled)."""
    from ..frequency import loop

    d = job.design
    if w is None:
        hi = 10.0 * d.wo if job.ts is None else min(10.0 * d.wo, 0.999 * math.pi / job.ts)
        w = np.logspace(-1.0, math.log10(hi), 400)
    w = np.asarray(w, float)
    arg = 1j * w if job.ts is None else np.exp(1j * w * job.ts)

    def mag(design: Design) -> np.ndarray:
        return np.abs(np.ravel(loop(design, ts=job.ts, method=job.method).S(arg)))

    rows = []
    for i in indices:
        s, di = _sample(RobustJob(d, job.uncertainty, job.ts, job.method), int(i))
        if s.stable:
            rows.append(mag(di))
    a = np.array(rows) if rows else np.full((1, w.size), np.nan)
    return SensitivityEnvelope(w, mag(d), a.min(axis=0), np.median(a, axis=0), a.max(axis=0), len(rows))
