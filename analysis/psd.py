"""Power spectral density identification of the dominant frequency (Fig. 9), by Welch's method.

:func:`welch_psd` wraps ``scipy.signal.welch`` (Hann window, linear detrend: the rigid-body mode drifts in an
open-loop run) and reports the dominant frequency with its resolution ``fs/nperseg`` (the bin spacing).
:func:`open_loop_run` produces the signal of Fig. 9 in simulation: the physical plant driven open loop by a
harmonic torque, θ1 sampled at 1 kHz.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.signal

from ..design import InputError, Plant
from ..design._validate import positive
from .physical import ECP205A_PHYSICAL, rk4_function
from .references import PAPER_FREQ_HZ

__all__ = ["PSDResult", "OpenLoopRun", "welch_psd", "read_csv_column", "open_loop_run"]


@dataclass(frozen=True, eq=False)
class OpenLoopRun:
    """An open-loop run of the physical plant: time [s], applied torque τ [N·m], measured θ1 [rad]."""

    t: np.ndarray
    tau: np.ndarray
    theta1: np.ndarray


@dataclass(frozen=True, eq=False)
class PSDResult:
    """Welch PSD of a signal and its dominant frequency.

    Attributes
    ----------
    f : numpy.ndarray
        Frequencies [Hz].
    pxx : numpy.ndarray
        PSD [unit²/Hz].
    dominant_hz : float
        Frequency of the largest PSD bin above 0 Hz.
    resolution_hz : float
        Bin spacing fs/nperseg [Hz] (the dominant frequency is known to ± half of it).
    fs : float
    nperseg : int
    """

    f: np.ndarray
    pxx: np.ndarray
    dominant_hz: float
    resolution_hz: float
    fs: float
    nperseg: int

    def to_dict(self) -> dict:
        """Plain data (JSON), without the spectrum."""
        return {"dominant_hz": self.dominant_hz, "dominant_rad_s": 2 * math.pi * self.dominant_hz,
                "resolution_hz": self.resolution_hz, "fs": self.fs, "nperseg": self.nperseg}


def welch_psd(x, fs: float, nperseg: int | None = None) -> PSDResult:
    """Welch PSD of ``x`` sampled at ``fs`` [Hz] (> 0); ``nperseg`` defaults to half the record (>= 8 samples)."""
    x = np.asarray(x, dtype=float).ravel()
    fs = positive("fs", fs)
    if x.size < 16:
        raise InputError(f"the signal must have at least 16 samples, got {x.size}")
    if not np.all(np.isfinite(x)):
        raise InputError("the signal must be finite (no NaN/inf samples)")
    n = x.size // 2 if nperseg is None else int(nperseg)
    if not 8 <= n <= x.size:
        raise InputError(f"nperseg must be in [8, {x.size}], got {nperseg!r}")
    f, pxx = scipy.signal.welch(x, fs=fs, window="hann", nperseg=n, detrend="linear")
    k = 1 + int(np.argmax(pxx[1:]))
    return PSDResult(f=f, pxx=pxx, dominant_hz=float(f[k]), resolution_hz=fs / n, fs=fs, nperseg=n)


def read_csv_column(path: str | Path, column: str, max_rows: int | None = None) -> np.ndarray:
    """The numeric column ``column`` of a CSV file with a header row.

    At most ``max_rows`` data rows (default ``LIMITS["csv_rows"]``); a malformed file (a field longer than the
    csv module's limit, bytes that are not UTF-8 text) is an :class:`InputError` naming the file and the line.
    """
    from ..design.limits import LIMITS

    max_rows = int(LIMITS["csv_rows"].hi) if max_rows is None else int(max_rows)
    values: list[float] = []
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        try:
            header = next(reader, None)
            if header is None:
                raise InputError(f"{path}: empty CSV")
            header = [h.strip() for h in header]
            if column not in header:
                shown = ", ".join(header) if len(", ".join(header)) <= 200 else ", ".join(header)[:200] + "..."
                raise InputError(f"column {column!r} not in {path} (columns: {shown})")
            j = header.index(column)
            for r in reader:
                if not r:
                    continue
                if len(values) >= max_rows:
                    raise InputError(f"{path}: at most {max_rows} data rows (limit csv_rows), got more")
                try:
                    values.append(float(r[j]))
                except (ValueError, IndexError) as exc:
                    text = str(exc)[:80]
                    raise InputError(f"column {column!r} of {path} is not numeric at line {reader.line_num}: "
                                     f"{text}") from None
        except csv.Error as exc:
            raise InputError(f"{path}: not a valid CSV file at line {reader.line_num}: {exc}") from None
        except UnicodeDecodeError:
            raise InputError(f"{path}: not a UTF-8 text file (line {reader.line_num + 1})") from None
    return np.array(values, dtype=float)


def open_loop_run(plant: Plant = ECP205A_PHYSICAL, freq_hz: float = PAPER_FREQ_HZ, amplitude: float = 0.3,
                  duration: float = 20.0, ts: float = 1e-3, seed: int = 0) -> OpenLoopRun:
    """Open-loop run: τ = amplitude·sin(2π f t) on the physical plant (θ1 as measured).

    The measurement is quantised and noisy like in the closed loop (``plant.encoder_counts``, ``noise_std``).
    """
    duration = positive("duration", duration)
    n = int(round(duration / ts))
    t = np.arange(n) * ts
    tau = amplitude * np.sin(2 * math.pi * freq_hz * t)
    F = rk4_function(plant, ts).mapaccum("open_loop", n)
    X = np.asarray(F(np.zeros(6), tau.reshape(1, -1), np.zeros((3, n))))
    th1 = np.concatenate([[0.0], X[0, :-1]])
    if plant.encoder_counts is not None:
        q = 2 * math.pi / plant.encoder_counts
        th1 = q * np.floor(th1 / q + 0.5)
    rng = np.random.default_rng(seed)
    if plant.noise_std > 0:
        th1 = th1 + rng.normal(0.0, plant.noise_std, n)
    return OpenLoopRun(t=t, tau=tau, theta1=th1)
