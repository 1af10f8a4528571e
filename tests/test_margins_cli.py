"""``eadrc margins``: table, JSON rows, plot, sampled loop, and the bad-input contract (one line, exit 2)."""

import json

import pytest
from eadrc.analysis.frequency import ROW_KEYS, margins
from eadrc.design import as_design

from eadrc.cli import main


def _rows(capsys, *args):
    assert main(["margins", "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)["rows"]


def test_json_rows_one_per_combination_and_equal_to_the_library(capsys):
    rows = _rows(capsys, "--wc", "10", "--wo", "80,160", "--wr", "4,16")
    assert len(rows) == 4
    assert [(r["wo"], r["wr"]) for r in rows] == [(80.0, [4.0]), (80.0, [16.0]), (160.0, [4.0]), (160.0, [16.0])]
    for r in rows:
        assert set(ROW_KEYS) <= set(r) and r["stable"] is True
        ref = margins(as_design("reso", wc=10, wo=r["wo"], wr=tuple(r["wr"]))).to_dict()
        for k in ("gm_upper_db", "gm_lower_db", "pm_deg", "w_gc", "disk_margin", "delay_margin_s"):
            assert r[k] == pytest.approx(ref[k], rel=1e-12)
        assert len(r["crossings"]) == len(ref["crossings"])


def test_gpio_ignores_wr_and_sampled_loop(capsys):
    rows = _rows(capsys, "--observer", "gpio", "--wc", "10", "--wo", "160", "--wr", "4,16", "--ts", "0.001")
    assert len(rows) == 1 and rows[0]["wr"] == [] and rows[0]["ts"] == 0.001
    cont = _rows(capsys, "--observer", "gpio", "--wc", "10", "--wo", "160")
    assert rows[0]["pm_deg"] < cont[0]["pm_deg"]  # sampling costs phase


def test_text_table(capsys):
    assert main(["margins", "--wc", "10", "--wo", "160", "--wr", "16"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:7] == ["observer", "wc", "wo", "wr", "+GM[dB]", "-GM[dB]", "PM[deg]"]
    r = margins(as_design("reso", wc=10, wo=160, wr=(16.0,)))
    assert f"{r.pm_deg:.2f}" in out[1] and f"{r.gm_upper_db:.2f}" in out[1] and out[1].endswith("yes")


def test_unstable_loop_listed_with_poles_and_warning(capsys):
    rows = _rows(capsys, "--observer", "gpio", "--wc", "10", "--wo", "5")
    err = capsys.readouterr().err
    r = rows[0]
    assert r["stable"] is False and r["pm_deg"] is None and r["gm_upper_db"] is None and r["unstable_poles"]
    assert main(["margins", "--observer", "gpio", "--wc", "10", "--wo", "5"]) == 0
    cap = capsys.readouterr()
    assert "NO:" in cap.out
    warn = [line for line in cap.err.splitlines() if "warning" in line]
    assert len(warn) == 1 and "wo = 5 <= wc = 10" in warn[0]
    assert err == "" or "warning" in err


def test_plot_writes_a_png(tmp_path, capsys):
    f = tmp_path / "fig.png"
    assert main(["margins", "--wc", "10", "--wo", "160", "--wr", "8,16", "--plot", str(f)]) == 0
    assert f.stat().st_size > 10_000 and f.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("args,needle", [
    (["--wo", ""], "--wo"),
    (["--wo", ","], "--wo"),
    (["--wc", "nan"], "--wc"),
    (["--wr", "4,nan"], "--wr"),
    (["--wo", "-150"], "--wo"),
    (["--b0", "-1"], "--b0"),
    (["--ts", "0"], "--ts"),
    (["--ts", "abc"], "--ts"),
    (["--observer", "eso"], "--observer"),
    (["--observer", "gpio", "--wr", "-3"], "--wr"),
])
def test_bad_input_one_line_exit_2(capsys, args, needle):
    assert main(["margins", *args]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and needle in err and "Traceback" not in err
