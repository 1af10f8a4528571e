"""``eadrc codegen``: files written, regenerating command in the header, TOML config, bad input."""

from __future__ import annotations

import re
import shlex

import pytest
from eadrc.codegen import emit
from eadrc.design import as_design

from eadrc.cli import main


def _files(d):
    return {p.name: p.read_text() for p in sorted(d.iterdir())}


def test_writes_the_emitted_files(tmp_path, capsys):
    rc = main(["codegen", "--observer", "gpio", "--wc", "10", "--wo", "80", "--umax", "1.5", "--precision", "float",
               "--name", "drv", "--out", str(tmp_path)])
    assert rc == 0
    got = _files(tmp_path)
    assert sorted(got) == ["drv.c", "drv.h", "drv.mk", "drv_example.c"]
    dd = as_design("gpio", wc=10, wo=80).discretize(1e-3, u_max=1.5)
    want = emit(dd, name="drv", precision="float")
    assert got["drv.c"] == want["drv.c"]
    assert "typedef float drv_real;" in got["drv.h"] and "DRV_U_MAX ((drv_real)1.5f)" in got["drv.h"]
    assert capsys.readouterr().out.count("drv") == 4


def test_header_command_regenerates_byte_identical(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["codegen", "--wr", "14.5", "--b0", "250", "--ts", "0.0005", "--umax", "2", "--umin", "-1",
                 "--name", "ctl", "--out", str(a)]) == 0
    header = (a / "ctl.h").read_text()
    line = re.search(r"regenerate:\s+(eadrc codegen .*)", header).group(1)
    argv = shlex.split(line)[1:]
    argv[argv.index("--out") + 1] = str(b)
    assert main(argv) == 0
    # byte-identical up to the output directory named in the regenerating command
    assert _files(b) == {k: v.replace(str(a), str(b)) for k, v in _files(a).items()}
    assert "CTL_U_MIN ((ctl_real)-1.0)" in header and "Ts             0.0005 s" in header


def test_config_file_and_flag_override(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('observer = "reso"\nwc = 6\nwo = 120\numax = 1.0\nprecision = "float"\nname = "k"\n')
    out = tmp_path / "o"
    assert main(["codegen", "--config", str(cfg), "--wo", "140", "--out", str(out)]) == 0
    want = emit(as_design("reso", wc=6, wo=140).discretize(1e-3, u_max=1.0), name="k", precision="float")
    assert (out / "k.c").read_text() == want["k.c"]


@pytest.mark.parametrize(
    "argv, text",
    [
        (["--ts", "-0.001"], "ts must be"),
        (["--name", "1bad"], "name must be a C identifier"),
        (["--umax", "1", "--umin", "2"], "u_min must be < u_max"),
        (["--precision", "half"], "--precision"),
        (["--wc", "0"], "--wc values must be > 0"),
    ],
)
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, argv, text):
    assert main(["codegen", *argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert text in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_config_unknown_key_is_named(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("wc = 8\nbandwidth = 3\n")
    assert main(["codegen", "--config", str(cfg), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "unknown key 'bandwidth'" in err and err.count("\n") == 1
