"""Welch PSD identification of the dominant frequency (Fig. 9), library and CLI."""

import doctest
import json
import math
import re

import numpy as np
import pytest
from eadrc.analysis.identify import psd as psd_module
from eadrc.analysis.identify.psd import (
    FFT_BYTES,
    TIME_JITTER,
    _interpolate_peak,
    _nfft,
    open_loop_run,
    read_csv_column,
    read_csv_table,
    sample_rate,
    sniff_delimiter,
    welch_psd,
)

from eadrc.cli import main


def tone(seconds: float, fs: float, f: float, snr_db: float, seed: int, phase: float = 0.3) -> np.ndarray:
    """A unit sine at ``f`` plus white noise of variance (1/2) / SNR (seeded)."""
    t = np.arange(int(round(seconds * fs))) / fs
    sigma = math.sqrt(0.5 / 10 ** (snr_db / 10))
    return np.sin(2 * math.pi * f * t + phase) + np.random.default_rng(seed).normal(0.0, sigma, t.size)


def test_module_docstring_example():
    assert doctest.testmod(psd_module, optionflags=doctest.NORMALIZE_WHITESPACE).failed == 0


def test_dominant_frequency_of_noisy_sine_within_resolution():
    fs = 500.0
    t = np.arange(20000) / fs  # 40 s
    x = 0.2 * np.sin(2 * np.pi * 3.7 * t) + 0.05 * np.random.default_rng(0).normal(size=t.size) + 0.01 * t
    res = welch_psd(x, fs)
    assert res.resolution_hz == pytest.approx(fs / 10000)
    assert res.nfft == 131072 and res.bin_hz == pytest.approx(fs / 131072)
    assert abs(res.dominant_hz - 3.7) <= 1e-3  # 0.05 Hz resolution, interpolated far below it
    # Parseval: integrated PSD ≈ signal variance after detrending (0.02 + 0.0025)
    var = np.trapezoid(res.pxx, res.f)
    assert var == pytest.approx(0.02 + 0.0025, rel=0.1)
    assert res.peak_psd >= res.pxx.max() and res.peak_psd <= 1.01 * res.pxx.max()


def test_requirement_4_s_at_500_hz_20_db_within_0_01_hz():
    """The requirement, over 20 seeds and tone frequencies between the bins (worst case, not one lucky draw)."""
    errs = []
    for seed in range(20):
        f = 3.5 + 0.5 * seed / 19
        res = welch_psd(tone(4.0, 500.0, f, 20.0, seed, phase=seed), 500.0)
        assert res.interpolated and res.resolution_hz == 0.5
        errs.append(abs(res.dominant_hz - f))
    assert max(errs) < 0.01
    assert np.median(errs) < 0.001  # the table: 0.0002 median, 0.0009 worst


def test_3_70_hz_is_read_as_3_70_not_3_75():
    """The former estimate, 0.25 Hz bins of 8 s at 1 kHz, read 3.75 Hz; the interpolated one reads 3.70."""
    x = tone(8.0, 1000.0, 3.70, 20.0, seed=1)
    res = welch_psd(x, 1000.0)
    assert res.resolution_hz == 0.25
    assert res.dominant_hz == pytest.approx(3.70, abs=0.01)
    assert res.dominant_hz == pytest.approx(3.70, abs=0.002)
    coarse = welch_psd(x, 1000.0, zero_pad=1)  # nfft = 4096 (the power of two above nperseg 4000)
    assert coarse.nfft == 4096 and abs(coarse.peak_bin_hz - 3.70) > 0.01


def test_interpolation_is_exact_on_a_gaussian_lobe():
    k = np.arange(40)
    for centre in (20.0, 20.3, 19.55):
        p = 5.0 * np.exp(-((k - centre) ** 2) / 7.0)
        delta, peak, ok = _interpolate_peak(p, int(np.argmax(p)))
        assert ok and int(np.argmax(p)) + delta == pytest.approx(centre, abs=1e-9)
        assert peak == pytest.approx(5.0, rel=1e-9)
    assert _interpolate_peak(p, 0) == (0.0, float(p[0]), False)  # edge: not interpolated


def test_nfft_zero_pads_8x_and_bounds_memory():
    assert _nfft(1000, 3, 8) == 8192
    assert _nfft(1024, 3, 8) == 8192
    assert _nfft(5000, 3, 8) == 65536
    big = _nfft(5_000_000, 3, 8)  # a 10-million-row record: 2**26 would need 1.6 GB of spectra
    assert big >= 5_000_000 and 3 * (big // 2 + 1) * 16 <= FFT_BYTES
    many = _nfft(8, 2_500_000, 8)  # 10 million samples in segments of 8: no padding left
    assert many == 8


def test_open_loop_run_identifies_the_paper_frequency():
    run = open_loop_run(duration=20.0)
    assert run.t.shape == run.theta1.shape == run.tau.shape
    res = welch_psd(run.theta1, 1000.0)
    assert res.dominant_hz == pytest.approx(2.44, abs=0.005)


def test_bad_input():
    with pytest.raises(ValueError, match="fs"):
        welch_psd(np.zeros(100), 0.0)
    with pytest.raises(ValueError, match="nperseg"):
        welch_psd(np.zeros(100), 1.0, nperseg=1000)
    with pytest.raises(ValueError, match="no power above 0 Hz"):
        welch_psd(np.arange(100.0), 1.0)  # a ramp: nothing left after the linear detrend


def test_sample_rate_of_a_time_column():
    t = np.arange(1000) * 2e-3
    assert sample_rate(t) == pytest.approx(500.0, rel=1e-12)
    jittered = t + np.random.default_rng(0).uniform(-0.2e-5, 0.2e-5, t.size)  # ±0.2 % of dt per interval
    assert sample_rate(jittered) == pytest.approx(500.0, rel=2e-3)
    gap = t.copy()
    gap[500:] += 0.1 * 2e-3 * 0.3  # one interval 3 % long
    with pytest.raises(ValueError, match=r"time column 't' must be uniformly sampled .*1 % .* samples 500 and 501"):
        sample_rate(gap)
    back = t.copy()
    back[10] = back[9]
    with pytest.raises(ValueError, match="time column 'time' must be increasing"):
        sample_rate(back, "time")
    with pytest.raises(ValueError, match="finite"):
        sample_rate(np.array([0.0, np.nan, 2.0]))
    assert TIME_JITTER == 0.01


@pytest.mark.parametrize("header, delim", [("t,theta1", ","), ("t;theta1", ";"), ("t\ttheta1", "\t"),
                                           ("t theta1", " "), ("t   theta1", " "), ("theta1", ","),
                                           ("t, theta1", ",")])
def test_sniff_delimiter(header, delim):
    assert sniff_delimiter(header + "\n") == delim


def _write(path, header: list[str], rows, sep: str = ",") -> None:
    path.write_text(sep.join(header) + "\n" + "".join(sep.join(str(v) for v in r) + "\n" for r in rows))


@pytest.mark.parametrize("sep", [",", ";", "\t", " ", "   "])
def test_delimiters_give_the_same_answer(tmp_path, sep, capsys):
    fs = 500.0
    x = tone(4.0, fs, 3.7, 20.0, seed=3)
    p = tmp_path / "s.csv"
    _write(p, ["time", "x"], ((f"{k / fs:.6f}", f"{v:.9g}") for k, v in enumerate(x)), sep)
    assert main(["identify", str(p), "--column", "x", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fs"] == pytest.approx(500.0, rel=1e-9) and out["fs_from"] == "column 'time'"
    assert out["dominant_hz"] == pytest.approx(welch_psd(x, fs).dominant_hz, abs=1e-6)
    assert out["dominant_hz"] == pytest.approx(3.7, abs=0.01)


@pytest.fixture
def csv_file(tmp_path):
    fs = 1000.0
    t = np.arange(8000) / fs
    y = np.sin(2 * np.pi * 5.0 * t)
    p = tmp_path / "run.csv"
    lines = ["t,theta1"] + [f"{a:.6f},{b:.12g}" for a, b in zip(t, y, strict=True)]
    p.write_text("\n".join(lines) + "\n")
    return p


def test_cli_identify_json(csv_file, capsys):
    assert main(["identify", str(csv_file), "--column", "theta1", "--fs", "1000", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dominant_hz"] == pytest.approx(5.0, abs=1e-4)
    assert out["resolution_hz"] == pytest.approx(0.25)
    assert out["fs_from"] == "--fs" and out["nfft"] == 32768 and out["samples"] == 8000
    numeric = {k for k, v in out.items() if isinstance(v, int | float) and not isinstance(v, bool)}
    assert numeric <= set(out["units"]) and out["units"]["dominant_hz"] == "Hz"
    assert out["units"]["peak_psd"] == "rad^2/Hz" and out["units"]["dominant_rad_s"] == "rad/s"
    assert np.allclose(read_csv_column(csv_file, "t")[:3], [0, 0.001, 0.002])


def test_cli_identify_fs_from_the_t_column_and_text_units(csv_file, capsys):
    assert main(["identify", str(csv_file), "--column", "theta1"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"dominant 5\.0000 Hz \(31\.4159 rad/s\); resolution 0\.25 Hz", out), out
    assert "fs 1000 Hz from column 't'" in out and "rad^2/Hz" in out


def test_cli_identify_time_column_named(tmp_path, capsys):
    fs = 200.0
    x = tone(10.0, fs, 7.3, 10.0, seed=4)
    p = tmp_path / "s.csv"
    _write(p, ["k", "clock", "y"], ((k, f"{5 + k / fs:.6f}", f"{v:.9g}") for k, v in enumerate(x)), ";")
    assert main(["identify", str(p), "--column", "y", "--time-column", "clock", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fs"] == pytest.approx(200.0, rel=1e-6) and out["dominant_hz"] == pytest.approx(7.3, abs=0.01)
    assert out["units"]["peak_psd"] == "unit^2/Hz"
    assert main(["identify", str(p), "--column", "y"]) == 2  # no t/time column and no --fs
    err = capsys.readouterr().err
    assert "--time-column NAME or give --fs HZ" in err and err.count("\n") == 1


def _multi(path, runs=("reso nominal", "reso wr 90%")):
    fs = 100.0
    rows = []
    for i, name in enumerate(runs):
        x = tone(20.0, fs, 2.0 + i, 20.0, seed=i)
        rows += [(name, f"{k / fs:.6f}", f"{v:.9g}") for k, v in enumerate(x)]
    _write(path, ["run", "t", "theta1"], rows)


def test_cli_identify_run_selection(tmp_path, capsys):
    p = tmp_path / "m.csv"
    _multi(p)
    assert main(["identify", str(p), "--column", "theta1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "2 runs" in err and "--run NAME ('reso nominal', 'reso wr 90%')" in err
    for name, f in (("reso nominal", 2.0), ("reso wr 90%", 3.0)):
        assert main(["identify", str(p), "--column", "theta1", "--run", name, "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["samples"] == 2000 and out["dominant_hz"] == pytest.approx(f, abs=0.01)
        assert out["source"].endswith(f"(run {name!r})")
    table = read_csv_table(p, ["theta1"], run="reso wr 90%")
    assert table.runs == ("reso nominal", "reso wr 90%") and table.rows == 4000
    with pytest.raises(ValueError, match="choose one"):
        read_csv_column(p, "theta1")


def test_cli_identify_plot(csv_file, tmp_path, capsys):
    png = tmp_path / "psd.png"
    assert main(["identify", str(csv_file), "--column", "theta1", "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert sorted(q.name for q in tmp_path.iterdir()) == ["psd.png", "run.csv"]  # no temporary file left


def test_plot_psd_labels():
    import matplotlib.pyplot as plt
    from eadrc.analysis.plots.time import plot_psd

    res = welch_psd(tone(4.0, 500.0, 3.7, 40.0, seed=0), 500.0)
    fig = plot_psd(res, title="s.csv:x", unit="rad")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "f [Hz]" and ax.get_ylabel() == "PSD [rad²/Hz]"
    assert ax.get_title().startswith("s.csv:x\n") and "nfft 8192" in ax.get_title()
    assert ax.get_legend().get_texts()[0].get_text() == "peak 3.700 Hz (23.25 rad/s)"
    plt.close(fig)


def test_readme_example(tmp_path, monkeypatch, capsys):
    """The README's two commands, exactly: the 2.44 Hz reference of Exp1, fs from the t column."""
    monkeypatch.chdir(tmp_path)
    assert main("simulate --experiment exp1 --duration 10 --csv run.csv".split()) == 0
    capsys.readouterr()
    assert main("identify run.csv --column theta1".split()) == 0
    out = capsys.readouterr().out
    m = re.search(r"dominant ([0-9.]+) Hz", out)
    assert m and float(m.group(1)) == pytest.approx(2.44, abs=0.01), out
    assert "fs 1000 Hz from column 't'" in out and "run 'reso nominal'" in out


@pytest.mark.parametrize(
    "extra, msg",
    [(["--column", "nope", "--fs", "1000"], "column 'nope'"), (["--column", "theta1", "--fs", "-1"], "--fs"),
     (["--fs", "1000"], "--column"), (["--column", "theta1", "--fs", "1000", "--time-column", "t"], "exclude"),
     (["--column", "theta1", "--time-column", "theta1"], "--time-column"),
     (["--column", "theta1", "--run", "a"], "--run: ")],
)
def test_cli_identify_bad_input(csv_file, extra, msg, capsys):
    assert main(["identify", str(csv_file), *extra]) == 2
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1


def test_cli_identify_missing_file(tmp_path, capsys):
    assert main(["identify", str(tmp_path / "none.csv"), "--column", "x", "--fs", "1"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_cli_identify_warns_when_the_peak_is_near_0_hz(tmp_path, capsys):
    """1 s at 500 Hz of a 3.7 Hz tone: segments of 0.5 s (resolution 2 Hz) hold under 2 periods."""
    fs = 500.0
    x = tone(1.0, fs, 3.7, 40.0, seed=0)
    p = tmp_path / "s.csv"
    _write(p, ["t", "x"], ((f"{k / fs:.6f}", f"{v:.9g}") for k, v in enumerate(x)))
    assert main(["identify", str(p), "--column", "x"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("eadrc: warning: the peak") and "--nperseg (at most 500)" in err
    assert main(["identify", str(p), "--column", "x", "--nperseg", "500", "--json"]) == 0  # one segment: 1 Hz
    captured = capsys.readouterr()
    assert captured.err == "" and json.loads(captured.out)["dominant_hz"] == pytest.approx(3.7, abs=0.01)


def test_identify_on_a_tf_plant_gives_the_wr_of_its_excitation(tmp_path, capsys):
    """A TF plant (order 3, 24 V limit): the simulated open-loop run at 0.7 Hz of 15 % of the limit (3.6 V) gives
    the dominant frequency 0.7 Hz within 0.01 Hz, printed as the RESO's wr [rad/s] with the plant table."""
    p = tmp_path / "tf.toml"
    p.write_text('[plant]\nkind = "tf"\nnum = [2000.0]\nden = [1.0, 60.0, 500.0, 0.0]\ninput_limit = 24.0\n'
                 'input_unit = "V"\n')
    assert main(["identify", "--plant", str(p), "--excitation-hz", "0.7", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert abs(doc["dominant_hz"] - 0.7) < 0.01 and doc["wr"] == pytest.approx(2 * math.pi * doc["dominant_hz"])
    assert doc["plant"]["kind"] == "tf" and "3.6 V" in doc["source"]
    from eadrc.plants import load_plant

    run = open_loop_run(load_plant(str(p)), freq_hz=0.7)
    assert run.amplitude == pytest.approx(3.6) and np.max(np.abs(run.tau)) <= 3.6


def test_open_loop_run_defaults_follow_the_plant():
    from eadrc.analysis.time.physical import ECP205A_PHYSICAL

    run = open_loop_run(ECP205A_PHYSICAL, duration=1.0)
    assert run.freq_hz == 2.44 and run.amplitude == 0.3       # the ECP 205a's reference_hz, 15 % of 2 N m
    from eadrc.design import TfPlant

    with pytest.raises(ValueError, match="freq_hz"):
        open_loop_run(TfPlant(num=(1.0,), den=(1.0, 1.0, 0.0)))
    with pytest.raises(ValueError, match="amplitude"):
        open_loop_run(TfPlant(num=(1.0,), den=(1.0, 1.0, 0.0)), freq_hz=1.0)
