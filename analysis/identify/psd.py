"""Power spectral density identification of the dominant frequency (Fig. 9), by Welch's method.

:func:`welch_psd` wraps ``scipy.signal.welch`` (Hann window, linear detrend: the rigid-body mode drifts in an
open-loop run) with zero-padding (``nfft`` the power of two >= 8 x ``nperseg``) and a Gaussian interpolation of
the peak (a parabola through the log-PSD of the largest bin and its two neighbours). ``resolution_hz`` =
fs/nperseg is the spacing at which two tones are told apart; the frequency of one dominant tone is found far
more finely than that. :func:`read_csv_table` reads the columns of a CSV signal file (delimiter sniffed from the
header line; one run of a multi-run ``eadrc simulate --csv`` file), :func:`sample_rate` the sampling frequency of
a time column, and :func:`open_loop_run` produces the signal of Fig. 9 in simulation: the physical plant (any chain
or TF with a model) driven open loop by a harmonic input, its measured output (θ1 of the ECP 205a) sampled at
1 kHz. The excitation frequency is the plant's ``reference_hz`` (the ECP 205a: 2.44 Hz) unless given, its amplitude
:data:`EXCITATION_FRACTION` of the plant's input limit (the ECP 205a: 0.3 N·m) unless given; a plant without them
needs both.

Accuracy of the dominant frequency (``tests/bench/bench_identify.py``): a tone A·sin(2π f t + φ) with f drawn
in [3.5, 4] Hz and φ in [0, 2π), white Gaussian noise of variance A²/2 / SNR, fs = 500 Hz, default ``nperseg``
(half the record), 20 seeds (0…19). |error| in Hz, median / worst of the 20:

==========  ===============  ===============  ===============  ===============
record      SNR 0 dB         SNR 10 dB        SNR 20 dB        SNR 40 dB
==========  ===============  ===============  ===============  ===============
1 s         0.1395 / 0.3146  0.1370 / 0.3134  0.1346 / 0.3131  0.1357 / 0.3129
2 s         0.0110 / 0.0390  0.0041 / 0.0138  0.0012 / 0.0055  0.0007 / 0.0021
4 s         0.0027 / 0.0089  0.0008 / 0.0028  0.0002 / 0.0009  0.0000 / 0.0001
8 s         0.0008 / 0.0024  0.0002 / 0.0008  0.0001 / 0.0003  0.0000 / 0.0000
16 s        0.0004 / 0.0016  0.0001 / 0.0005  0.0000 / 0.0002  0.0000 / 0.0000
==========  ===============  ===============  ===============  ===============

The requirement (4 s at 500 Hz, 20 dB: within 0.01 Hz) holds with a margin of 10. The former estimate (the largest
bin of the unpadded spectrum) was off by up to half a bin: 0.24 Hz worst at 4 s, 0.06 Hz at 16 s, at any SNR. At
1 s the segments (0.5 s, resolution 2 Hz) hold under two periods of the tone, whose main lobe then overlaps the
detrended 0 Hz component: a bias of 0.1–0.3 Hz; one segment (``nperseg`` = the record) reduces it to
0.004 / 0.010 Hz at 20 dB. Keep several periods of the tone per segment.

Examples
--------
>>> import numpy as np
>>> t = np.arange(2000) / 500.0
>>> res = welch_psd(np.sin(2 * np.pi * 3.7 * t), 500.0)
>>> round(res.dominant_hz, 3), res.resolution_hz, res.nfft
(3.7, 0.5, 8192)
"""

from __future__ import annotations

import array
import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.signal

from ...design import InputError
from ...design._validate import finite, positive
from ..time.physical import ECP205A_PHYSICAL, measured_output, min_substeps, n_loads, n_states, rk4_function, simulable

__all__ = ["PSDResult", "OpenLoopRun", "CsvTable", "welch_psd", "read_csv_table", "read_csv_column",
           "sample_rate", "time_jitter", "sniff_delimiter", "open_loop_run", "TIME_COLUMNS", "TIME_JITTER", "ZERO_PAD",
           "DELIMITERS", "EXCITATION_FRACTION"]

TIME_COLUMNS = ("t", "time")
"""Names of the time column [s] used by default when a file has one."""
TIME_JITTER = 0.01
"""Allowed deviation of every sample interval from their median, as a fraction of the median (1 %)."""
ZERO_PAD = 8
"""``nfft`` is the smallest power of two >= ``ZERO_PAD * nperseg`` (less when memory would exceed FFT_BYTES)."""
FFT_BYTES = 2**28
"""Memory budget of the zero-padded spectra of all segments (welch transforms them at once): 256 MB."""
DELIMITERS = ",;\t "
"""Delimiters the header line is sniffed for (comma, semicolon, tab, space; runs of spaces count as one)."""
HEADER_CHARS = 1_000_000
"""Longest header line read [characters]."""
EXCITATION_FRACTION = 0.15
"""Default amplitude of the open-loop excitation, as a fraction of the plant's input limit (0.3 N·m of 2 N·m for the
ECP 205a)."""


@dataclass(frozen=True, eq=False)
class OpenLoopRun:
    """An open-loop run of the physical plant: time [s], applied input τ (N·m for a chain, the input's unit of a TF),
    measured output ``theta1`` (θ_sensor of a chain [rad], y of a TF in its output unit; also :attr:`y`), the
    excitation's ``freq_hz`` [Hz] and ``amplitude``."""

    t: np.ndarray
    tau: np.ndarray
    theta1: np.ndarray
    freq_hz: float = math.nan
    amplitude: float = math.nan

    @property
    def y(self) -> np.ndarray:
        """The measured output (the same array as ``theta1``)."""
        return self.theta1


@dataclass(frozen=True, eq=False)
class PSDResult:
    """Welch PSD of a signal and its dominant frequency.

    Attributes
    ----------
    f : numpy.ndarray
        Frequencies [Hz] (spacing ``bin_hz``).
    pxx : numpy.ndarray
        PSD [unit²/Hz].
    dominant_hz : float
        Frequency of the largest PSD peak at or above ``resolution_hz`` [Hz], interpolated between the bins.
    resolution_hz : float
        fs/nperseg [Hz]: two tones closer than about twice this are not told apart (Hann main lobe).
    fs : float
        Sampling frequency [Hz].
    nperseg : int
        Welch segment length [samples].
    nfft : int
        FFT length [samples] (the segments are zero-padded to it).
    bin_hz : float
        Bin spacing fs/nfft [Hz].
    peak_bin_hz : float
        Frequency of the largest bin itself [Hz] (before interpolation).
    peak_psd : float
        PSD at the interpolated peak [unit²/Hz].
    interpolated : bool
        Whether the peak was interpolated (False at the edge of the spectrum).
    samples : int
        Length of the signal [samples].
    """

    f: np.ndarray
    pxx: np.ndarray
    dominant_hz: float
    resolution_hz: float
    fs: float
    nperseg: int
    nfft: int = 0
    bin_hz: float = math.nan
    peak_bin_hz: float = math.nan
    peak_psd: float = math.nan
    interpolated: bool = False
    samples: int = 0

    def units(self, unit: str = "unit") -> dict[str, str]:
        """The unit of every field of :meth:`to_dict` (``unit`` is the signal's)."""
        return {"dominant_hz": "Hz", "dominant_rad_s": "rad/s", "resolution_hz": "Hz", "bin_hz": "Hz",
                "peak_bin_hz": "Hz", "peak_psd": f"{unit}^2/Hz", "fs": "Hz", "nperseg": "1 (samples)",
                "nfft": "1 (samples)", "samples": "1 (count)", "duration_s": "s"}

    def to_dict(self, unit: str = "unit") -> dict:
        """Plain data (JSON), without the spectrum, with a ``units`` object (``unit`` is the signal's)."""
        return {"dominant_hz": self.dominant_hz, "dominant_rad_s": 2 * math.pi * self.dominant_hz,
                "resolution_hz": self.resolution_hz, "bin_hz": self.bin_hz, "peak_bin_hz": self.peak_bin_hz,
                "peak_psd": self.peak_psd, "interpolated": self.interpolated, "fs": self.fs,
                "nperseg": self.nperseg, "nfft": self.nfft, "samples": self.samples,
                "duration_s": self.samples / self.fs, "units": self.units(unit)}


def _nfft(nperseg: int, nseg: int, zero_pad: int) -> int:
    """The power of two >= zero_pad·nperseg, halved while the spectra of ``nseg`` segments exceed FFT_BYTES."""
    nfft = 1 << max(0, math.ceil(math.log2(zero_pad * nperseg)))
    while nfft // 2 >= nperseg and nseg * (nfft // 2 + 1) * 16 > FFT_BYTES:
        nfft //= 2
    return max(nfft, nperseg)


def _interpolate_peak(pxx: np.ndarray, k: int) -> tuple[float, float, bool]:
    """Offset [bins] and PSD of the peak at bin ``k``: the vertex of the parabola through ln PSD at k-1, k, k+1.

    Hand-written because scipy has no sub-bin peak estimator (``scipy.signal.find_peaks`` returns bins). On the
    log-PSD the parabola is exact for a Gaussian main lobe, and the zero-padded Hann lobe is close to one near
    its top: the bias is far below the noise-induced error (see the module's table). Returns (0, pxx[k], False)
    at the edge of the spectrum or when a neighbour is zero.
    """
    if not 0 < k < pxx.size - 1 or min(pxx[k - 1], pxx[k], pxx[k + 1]) <= 0:
        return 0.0, float(pxx[k]), False
    a, b, c = np.log(pxx[k - 1:k + 2])
    den = a - 2 * b + c
    if not den < 0:
        return 0.0, float(pxx[k]), False
    delta = 0.5 * (a - c) / den  # in [-1/2, 1/2]: b is the largest of the three
    return float(delta), float(np.exp(b - 0.25 * (a - c) * delta)), True


def welch_psd(x, fs: float, nperseg: int | None = None, *, zero_pad: int = ZERO_PAD) -> PSDResult:
    """Welch PSD of ``x`` sampled at ``fs`` and its dominant frequency, interpolated between the bins.

    Parameters
    ----------
    x : array_like
        The signal (at least 16 finite samples).
    fs : float
        Sampling frequency [Hz] (> 0).
    nperseg : int, optional
        Segment length in [8, len(x)] [samples]; default half the record (50 % overlap: 3 segments).
    zero_pad : int
        ``nfft`` is the power of two >= ``zero_pad * nperseg`` (1: no padding beyond the next power of two).

    Returns
    -------
    PSDResult
        The spectrum and the dominant frequency: the largest bin at or above fs/nperseg (the bins below lie in
        the main lobe of the detrended 0 Hz component), refined by :func:`_interpolate_peak`.
    """
    x = np.asarray(x, dtype=float).ravel()
    fs = positive("fs", fs)
    if x.size < 16:
        raise InputError(f"the signal must have at least 16 samples, got {x.size}")
    if not np.all(np.isfinite(x)):
        raise InputError("the signal must be finite (no NaN/inf samples)")
    n = x.size // 2 if nperseg is None else int(nperseg)
    if not 8 <= n <= x.size:
        raise InputError(f"nperseg must be in [8, {x.size}], got {nperseg!r}")
    if int(zero_pad) < 1:
        raise InputError(f"zero_pad must be an integer >= 1, got {zero_pad!r}")
    nseg = 1 + (x.size - n) // (n - n // 2)
    nfft = _nfft(n, nseg, int(zero_pad))
    f, pxx = scipy.signal.welch(x, fs=fs, window="hann", nperseg=n, nfft=nfft, detrend="linear")
    lo = int(math.ceil(nfft / n - 1e-9))  # first bin at or above fs/nperseg
    # rounding residue only (a constant or a ramp): no dominant frequency
    if lo >= pxx.size or float(np.sum(pxx[lo:])) * fs / nfft <= (1e-12 * float(np.max(np.abs(x)))) ** 2:
        raise InputError("the signal has no power above 0 Hz after removing its linear trend")
    k = lo + int(np.argmax(pxx[lo:]))
    delta, peak, ok = _interpolate_peak(pxx, k)
    bin_hz = fs / nfft
    return PSDResult(f=f, pxx=pxx, dominant_hz=float(f[k] + delta * bin_hz), resolution_hz=fs / n, fs=fs,
                     nperseg=n, nfft=nfft, bin_hz=bin_hz, peak_bin_hz=float(f[k]), peak_psd=peak,
                     interpolated=ok, samples=int(x.size))


def sample_rate(t, name: str = "t", jitter: float = TIME_JITTER) -> float:
    """Sampling frequency [Hz] of the time column ``t`` [s]: 1 / the median sample interval.

    The column must be finite and increasing, and every interval within ``jitter`` (a fraction) of the median;
    otherwise an :class:`InputError` names the column ``name``, the first offending samples and the allowed
    jitter.
    """
    t = np.asarray(t, dtype=float).ravel()
    if t.size < 2:
        raise InputError(f"time column {name!r} must have at least 2 samples, got {t.size}")
    if not np.all(np.isfinite(t)):
        raise InputError(f"time column {name!r} must be finite (no NaN/inf)")
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0])
        raise InputError(f"time column {name!r} must be increasing, got {t[k + 1]:.9g} s after {t[k]:.9g} s "
                         f"(samples {k + 1}, {k + 2})")
    med = float(np.median(dt))
    dev = np.abs(dt - med) / med
    k = int(np.argmax(dev))
    if dev[k] > jitter:  # time_jitter(t) is dev[k]
        raise InputError(f"time column {name!r} must be uniformly sampled (every interval within "
                         f"{100 * jitter:g} % of the median {med:.6g} s), got {dt[k]:.6g} s between samples "
                         f"{k + 1} and {k + 2}")
    from ...design.limits import check

    return float(check("fs", 1.0 / med, f"the sampling frequency of time column {name!r}"))


def time_jitter(t) -> float:
    """The measured jitter of a time column ``t`` [s]: the largest deviation of a sample interval from their
    median, as a fraction of the median (what :func:`sample_rate` compares with its allowed ``jitter``)."""
    dt = np.diff(np.asarray(t, dtype=float).ravel())
    med = float(np.median(dt))
    return float(np.max(np.abs(dt - med)) / med)


def sniff_delimiter(header: str) -> str:
    """The delimiter of a CSV file from its header line: one of :data:`DELIMITERS` (``csv.Sniffer``), else ``,``."""
    try:
        return csv.Sniffer().sniff(header, delimiters=DELIMITERS).delimiter
    except csv.Error:
        return ","


@dataclass(frozen=True, eq=False)
class CsvTable:
    """Numeric columns of a CSV file (one run of it when it has a ``run`` column).

    Attributes
    ----------
    columns : dict of str to numpy.ndarray
        The columns read, by name.
    header : list of str
        Every column name of the file.
    delimiter : str
        The delimiter found in the header line.
    runs : tuple of str
        The distinct values of the run column, in file order (empty without one).
    run : str or None
        The run read (None without a run column).
    """

    columns: dict[str, np.ndarray]
    header: list[str]
    delimiter: str
    runs: tuple[str, ...] = ()
    run: str | None = None
    rows: int = field(default=0)


def _shown(names: Sequence[str], limit: int = 200) -> str:
    text = ", ".join(repr(n) for n in names)
    return text if len(text) <= limit else text[:limit] + "..."


def read_csv_table(path: str | Path, columns: Sequence[str], *, optional: Sequence[str] = (),
                   run: str | None = None, run_column: str = "run", run_flag: str = "run",
                   max_rows: int | None = None) -> CsvTable:
    """The numeric ``columns`` (and those of ``optional`` that exist) of a CSV file with a header row.

    The delimiter is sniffed from the header line (:func:`sniff_delimiter`: comma, semicolon, tab or spaces).
    When the file has a column ``run_column`` (``eadrc simulate --csv`` writes one, the run's label) and it
    holds several runs, ``run`` selects one (an error lists the runs otherwise; ``run_flag`` is how the
    messages call the selector). At most ``max_rows`` data rows (default ``LIMITS["csv_rows"]``); a malformed
    file (a field longer than the csv module's limit, bytes that are not UTF-8 text) is an :class:`InputError`
    naming the file and the line, and so is a NaN or Inf in a column read (of the run chosen).
    """
    from ...design.limits import LIMITS

    max_rows = int(LIMITS["csv_rows"].hi) if max_rows is None else int(max_rows)
    line = 1
    with open(path, newline="", encoding="utf-8") as fh:
        try:
            text = fh.readline(HEADER_CHARS + 1)
            if not text.strip():
                raise InputError(f"{path}: empty CSV (no header line)")
            if len(text) > HEADER_CHARS:
                raise InputError(f"{path}: the header line is longer than {HEADER_CHARS} characters")
            delim = sniff_delimiter(text)
            header = [h.strip() for h in next(csv.reader([text], delimiter=delim, skipinitialspace=True))]
            while header and header[-1] == "" and delim == " ":
                header.pop()  # trailing spaces
            for c in columns:
                if c not in header:
                    raise InputError(f"column {c!r} not in {path} (columns: {_shown(header)})")
            names = list(dict.fromkeys([*columns, *(c for c in optional if c in header)]))
            idx = [header.index(c) for c in names]
            jr = header.index(run_column) if run_column in header else None
            if run is not None and jr is None:
                raise InputError(f"{run_flag}: {path} has no {run_column!r} column (columns: {_shown(header)})")
            values = [array.array("d") for _ in names]
            codes = array.array("l")
            runs: dict[str, int] = {}
            nonfinite: dict[int, tuple[int, str, str]] = {}
            reader = csv.reader(fh, delimiter=delim, skipinitialspace=True)
            nrows = 0
            for r in reader:
                line = reader.line_num + 1
                if not r or (len(r) == 1 and r[0].strip() == ""):
                    continue
                if nrows >= max_rows:
                    raise InputError(f"{path}: at most {max_rows} data rows (limit csv_rows), got more")
                nrows += 1
                if jr is not None:
                    label = r[jr].strip() if jr < len(r) else ""
                    codes.append(runs.setdefault(label, len(runs)))
                for c, j, out in zip(names, idx, values, strict=True):
                    try:
                        v = float(r[j])
                    except (ValueError, IndexError) as exc:
                        raise InputError(f"column {c!r} of {path} is not numeric at line {line}: "
                                         f"{str(exc)[:80]}") from None
                    if not math.isfinite(v):  # the first NaN or Inf of each run, named once its run is chosen
                        nonfinite.setdefault(codes[-1] if jr is not None else 0, (line, c, r[j].strip()[:20]))
                    out.append(v)
        except csv.Error as exc:
            raise InputError(f"{path}: not a valid CSV file at line {line}: {exc}") from None
        except UnicodeDecodeError:
            raise InputError(f"{path}: not a UTF-8 text file (line {line})") from None
    cols = {c: np.frombuffer(v, dtype=float) if len(v) else np.zeros(0) for c, v in zip(names, values, strict=True)}
    labels = tuple(runs)
    cols, chosen = _select_run(path, cols, runs, codes, jr is not None, run, run_column, run_flag)
    bad = nonfinite.get(runs[chosen] if chosen is not None else 0)
    if bad is not None:
        raise InputError(f"{path} line {bad[0]}: column {bad[1]!r} holds {bad[2]!r}, not a finite number")
    return CsvTable(columns=cols, header=header, delimiter=delim, runs=labels, run=chosen, rows=nrows)


def _select_run(path: str | Path, cols: dict[str, np.ndarray], runs: dict[str, int], codes: array.array,
                has_runs: bool, run: str | None, run_column: str,
                run_flag: str) -> tuple[dict[str, np.ndarray], str | None]:
    """The columns of the chosen run (:func:`read_csv_table`) and its label (None: the file has no run column or
    no rows); ``runs`` maps each label to its code, ``codes`` holds each row's code."""
    labels = tuple(runs)
    chosen = None
    if has_runs and labels:
        if run is None:
            if len(labels) > 1:
                raise InputError(f"{path} holds {len(labels)} runs in column {run_column!r}: choose one with "
                                 f"{run_flag} NAME ({_shown(labels)})")
            chosen = labels[0]
        elif run not in runs:
            raise InputError(f"{run_flag}: no run {run!r} in {path} (runs: {_shown(labels)})")
        else:
            chosen = run
        if len(labels) > 1:
            mask = np.frombuffer(codes, dtype=np.dtype("l")) == runs[chosen]
            cols = {c: v[mask] for c, v in cols.items()}
    return cols, chosen


def read_csv_column(path: str | Path, column: str, max_rows: int | None = None) -> np.ndarray:
    """The numeric column ``column`` of a CSV file with a header row (see :func:`read_csv_table`).

    A file with several runs in a ``run`` column is refused (:func:`read_csv_table` selects one).
    """
    return read_csv_table(path, [column], max_rows=max_rows).columns[column]


def open_loop_run(plant=ECP205A_PHYSICAL, freq_hz: float | None = None, amplitude: float | None = None,
                  duration: float = 20.0, ts: float = 1e-3, seed: int = 0) -> OpenLoopRun:
    """Open-loop run: τ = amplitude·sin(2π f t) on the physical plant (its output as measured).

    ``freq_hz`` [Hz] defaults to the plant's ``reference_hz`` and ``amplitude`` (the input's unit) to
    :data:`EXCITATION_FRACTION` × its ``input_limit``; :class:`InputError` when the plant has neither. The
    measurement is quantised and noisy like in the closed loop (``plant.encoder_counts``, ``noise_std``). A
    measured response (frd) has no model to run: refused.
    """
    plant = simulable(plant)
    if freq_hz is None:
        freq_hz = plant.defaults.reference_hz
        if freq_hz is None:
            raise InputError("freq_hz (the excitation frequency, Hz) must be given: the plant has no default "
                             "reference_hz")
    freq_hz = positive("freq_hz", freq_hz)
    if amplitude is None:
        if plant.input_limit is None:
            raise InputError(f"amplitude (of the excitation, {plant.input_unit}) must be given: the plant has no "
                             "input_limit to take a fraction of")
        amplitude = EXCITATION_FRACTION * plant.input_limit
    amplitude = finite("amplitude", amplitude)
    duration = positive("duration", duration)
    ts = positive("ts", ts)
    n = int(round(duration / ts))
    if n < 16:
        raise InputError(f"duration must cover at least 16 samples of ts={ts:g} s, got {duration!r}")
    t = np.arange(n) * ts
    tau = amplitude * np.sin(2 * math.pi * freq_hz * t)
    F = rk4_function(plant, ts, max(4, min_substeps(plant, ts))).mapaccum("open_loop", n)
    X = np.asarray(F(np.zeros(n_states(plant)), tau.reshape(1, -1), np.zeros((n_loads(plant), n))))
    th1 = np.concatenate([[0.0], np.asarray(measured_output(plant, X), dtype=float).ravel()[:-1]])
    if plant.encoder_counts is not None:
        q = 2 * math.pi / plant.encoder_counts
        th1 = q * np.floor(th1 / q + 0.5)
    rng = np.random.default_rng(seed)
    if plant.noise_std > 0:
        th1 = th1 + rng.normal(0.0, plant.noise_std, n)
    return OpenLoopRun(t=t, tau=tau, theta1=th1, freq_hz=float(freq_hz), amplitude=float(amplitude))
