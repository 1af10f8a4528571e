"""Benchmark: error of the dominant frequency of ``welch_psd`` against record length and SNR (the table of
:mod:`eadrc.analysis.identify.psd`), deterministic.

A tone A·sin(2π f t + φ), f uniform in [3.5, 4] Hz and φ in [0, 2π) (seeded), plus white Gaussian noise of
variance (A²/2) / SNR, fs = 500 Hz, default nperseg (half the record). Prints |error| [Hz] median / worst over
the seeds, and the same without interpolation (the largest bin of the zero-padded spectrum) and without padding
(the former estimate, nfft = nperseg) for comparison. Run: ``.venv/bin/python tests/bench/bench_identify.py``.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.signal
from eadrc.analysis.identify.psd import welch_psd

FS = 500.0
LENGTHS_S = (1, 2, 4, 8, 16)
SNRS_DB = (0, 10, 20, 40)
SEEDS = range(20)


def signal(seconds: float, snr_db: float, seed: int) -> tuple[np.ndarray, float]:
    """The seeded test signal and its tone frequency [Hz]."""
    rng = np.random.default_rng(seed)
    f = rng.uniform(3.5, 4.0)
    phi = rng.uniform(0.0, 2 * math.pi)
    t = np.arange(int(round(seconds * FS))) / FS
    sigma = math.sqrt(0.5 / 10 ** (snr_db / 10))
    return np.sin(2 * math.pi * f * t + phi) + rng.normal(0.0, sigma, t.size), f


def errors(seconds: float, snr_db: float, mode: str = "interpolated") -> np.ndarray:
    """|error| [Hz] over the seeds; ``mode``: interpolated, bin (padded, no interpolation), unpadded (former)."""
    out = []
    for seed in SEEDS:
        x, f = signal(seconds, snr_db, seed)
        if mode == "unpadded":  # the former estimate: nfft = nperseg, the largest bin above 0 Hz
            fr, pxx = scipy.signal.welch(x, fs=FS, window="hann", nperseg=x.size // 2, detrend="linear")
            est = fr[1 + int(np.argmax(pxx[1:]))]
        else:
            res = welch_psd(x, FS)
            est = res.peak_bin_hz if mode == "bin" else res.dominant_hz
        out.append(abs(est - f))
    return np.array(out)


def table(mode: str = "interpolated") -> str:
    """The reST table of the module docstring (median / worst |error| [Hz])."""
    rule = "  ".join(["=" * 10] + ["=" * 15] * len(SNRS_DB))
    lines = [rule, "  ".join([f"{'record':10}"] + [f"{f'SNR {s} dB':15}" for s in SNRS_DB]), rule]
    for n in LENGTHS_S:
        cells = []
        for snr in SNRS_DB:
            e = errors(n, snr, mode)
            cells.append(f"{f'{np.median(e):.4f} / {e.max():.4f}':15}")
        lines.append("  ".join([f"{f'{n} s':10}"] + cells))
    lines.append(rule)
    return "\n".join(line.rstrip() for line in lines)


if __name__ == "__main__":
    for mode in ("interpolated", "bin", "unpadded"):
        print(f"{mode}: |error| [Hz], median / worst of {len(SEEDS)} seeds, fs = {FS:g} Hz")
        print(table(mode))
        print()
