"""Scalar figures of one closed-loop run (:class:`Metrics`) and the noise corner of the control-noise metric.

The metrics use the true error ``e = r − y`` (not the measured one). The steady-state window is the second half
of the run unless ``ss_start`` is given; the control-noise RMS is the RMS, over the steady-state window, of τ
high-passed above ``noise_corner_hz`` (default :data:`NOISE_CORNER_HZ`; 4th-order Butterworth, zero-phase).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.signal

__all__ = ["NOISE_CORNER_HZ", "Metrics", "compute_metrics"]

NOISE_CORNER_HZ = 50.0
"""Default corner [Hz] above which τ counts as control noise (the ECP 205a: 20× its 2.44 Hz reference, below the
observer poles); :func:`simulate` takes another (the experiments use max(50 Hz, 20× the reference frequency))."""


@dataclass(frozen=True)
class Metrics:
    """Scalar figures of one run (true error e = r − y, command τ = u). Units for the ECP 205a (output rad, input
    N·m, order n = 2); another plant's follow its output and input units and its order (:func:`eadrc.export.units_for`).

    Attributes
    ----------
    rms_error, max_error : float
        RMS and max |e| over the whole run [rad].
    rms_error_ss, max_error_ss : float
        The same over the steady-state window [rad].
    iae, ise : float
        ∫|e| dt [rad·s], ∫e² dt [rad²·s] over the whole run.
    control_rms : float
        RMS of τ over the whole run [N·m].
    control_noise_rms : float
        RMS over the steady-state window of τ high-passed above the noise corner [N·m].
    energy : float
        ∫τ² dt over the whole run [N²·m²·s].
    est_error_rms : float
        RMS of the estimation error e − ê over the steady-state window [rad].
    disturbance_error_rms : float
        RMS of F − F̂ over the steady-state window [rad/s^n].
    saturated_fraction : float
        Fraction of samples where the command was saturated.
    """

    rms_error: float
    max_error: float
    rms_error_ss: float
    max_error_ss: float
    iae: float
    ise: float
    control_rms: float
    control_noise_rms: float
    energy: float
    est_error_rms: float
    disturbance_error_rms: float
    saturated_fraction: float

    def to_dict(self) -> dict[str, float | None]:
        """Plain dict (JSON); a metric that is not defined (NaN, e.g. the control noise when the sampling is
        too slow to separate it above the corner) is None."""
        return {k: (float(v) if math.isfinite(v) else None) for k, v in self.__dict__.items()}


def compute_metrics(t, e, u, e_hat, F_true, F_hat, saturated, ts: float, t_ss: float,
                    noise_corner_hz: float = NOISE_CORNER_HZ) -> Metrics:
    """:class:`Metrics` of sampled signals (see the module docstring for the windows and the noise corner)."""
    ss = t >= t_ss
    rms = lambda x: float(np.sqrt(np.mean(np.square(x))))  # noqa: E731
    fs = 1.0 / ts
    if noise_corner_hz < 0.5 * fs * 0.95:
        sos = scipy.signal.butter(4, noise_corner_hz, btype="highpass", fs=fs, output="sos")
        u_hp = scipy.signal.sosfiltfilt(sos, u) if u.size > 30 else u - np.mean(u)
        noise = rms(u_hp[ss])
    else:
        noise = float("nan")  # sampling too slow to separate noise above the corner
    return Metrics(
        rms_error=rms(e), max_error=float(np.max(np.abs(e))), rms_error_ss=rms(e[ss]),
        max_error_ss=float(np.max(np.abs(e[ss]))), iae=float(np.sum(np.abs(e)) * ts),
        ise=float(np.sum(e**2) * ts), control_rms=rms(u), control_noise_rms=noise,
        energy=float(np.sum(u**2) * ts), est_error_rms=rms((e - e_hat)[ss]),
        disturbance_error_rms=rms((F_true - F_hat)[ss]), saturated_fraction=float(np.mean(saturated)),
    )
