"""Welch PSD identification of the dominant frequency (Fig. 9), library and CLI."""

import json

import numpy as np
import pytest
from eadrc.analysis.psd import open_loop_run, read_csv_column, welch_psd

from eadrc.cli import main


def test_dominant_frequency_of_noisy_sine_within_resolution():
    fs = 500.0
    t = np.arange(20000) / fs  # 40 s
    x = 0.2 * np.sin(2 * np.pi * 3.7 * t) + 0.05 * np.random.default_rng(0).normal(size=t.size) + 0.01 * t
    res = welch_psd(x, fs)
    assert res.resolution_hz == pytest.approx(fs / 10000)
    assert abs(res.dominant_hz - 3.7) <= res.resolution_hz / 2 + 1e-12
    # Parseval: integrated PSD ≈ signal variance after detrending (0.02 + 0.0025)
    var = np.trapezoid(res.pxx, res.f)
    assert var == pytest.approx(0.02 + 0.0025, rel=0.1)


def test_open_loop_run_identifies_the_paper_frequency():
    run = open_loop_run(duration=20.0)
    assert run.t.shape == run.theta1.shape == run.tau.shape
    res = welch_psd(run.theta1, 1000.0)
    assert abs(res.dominant_hz - 2.44) <= res.resolution_hz / 2 + 1e-12


def test_bad_input():
    with pytest.raises(ValueError, match="fs"):
        welch_psd(np.zeros(100), 0.0)
    with pytest.raises(ValueError, match="nperseg"):
        welch_psd(np.zeros(100), 1.0, nperseg=1000)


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
    assert abs(out["dominant_hz"] - 5.0) <= out["resolution_hz"] / 2
    assert out["resolution_hz"] == pytest.approx(0.25)
    assert np.allclose(read_csv_column(csv_file, "t")[:3], [0, 0.001, 0.002])


@pytest.mark.parametrize(
    "extra, msg",
    [(["--column", "nope", "--fs", "1000"], "column 'nope'"), (["--column", "theta1", "--fs", "-1"], "--fs"),
     (["--fs", "1000"], "--column")],
)
def test_cli_identify_bad_input(csv_file, extra, msg, capsys):
    assert main(["identify", str(csv_file), *extra]) == 2
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1


def test_cli_identify_missing_file(tmp_path, capsys):
    assert main(["identify", str(tmp_path / "none.csv"), "--column", "x", "--fs", "1"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
