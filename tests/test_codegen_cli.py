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


# -- any plant --------------------------------------------------------------------------------------------------
def test_builtin_plant_limits_units_and_regenerating_command(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["codegen", "--plant", "two-mass", "--wc", "10", "--wo", "400", "--wr", "12.566", "--name", "tm",
                 "--out", str(a)]) == 0
    header = (a / "tm.h").read_text()
    assert "TM_U_MAX ((tm_real)14.0)" in header and "TM_U_MIN ((tm_real)-14.0)" in header  # the plant's limit
    assert "#define TM_B0 200.0 /* input gain estimate [rad/(s^2 N m)] */" in header
    line = re.search(r"regenerate:\s+(eadrc codegen .*)", header).group(1)
    assert line.startswith("eadrc codegen --plant two-mass --observer reso --wc 10.0 --wo 400.0 --wr 12.566 ")
    argv = shlex.split(line)[1:]
    argv[argv.index("--out") + 1] = str(b)
    assert main(argv) == 0
    assert _files(b) == {k: v.replace(str(a), str(b)) for k, v in _files(a).items()}
    # the ECP 205a file's 2 N m drive limit is the default of the default plant (no longer unlimited)
    assert main(["codegen", "--name", "e", "--out", str(tmp_path / "e")]) == 0
    assert "E_U_MAX ((e_real)2.0)" in (tmp_path / "e" / "e.h").read_text()


def test_plant_file_from_the_config_third_order(tmp_path):
    (tmp_path / "p.toml").write_text('[plant]\nkind = "tf"\nnum = [2500.0]\nden = [1.0, 50.0, 400.0, 0.0]\n'
                                     'input_limit = 24.0\ninput_unit = "V"\n')
    cfg = tmp_path / "c.toml"
    cfg.write_text('[design]\nplant = "p.toml"\nwc = 5\nwo = 100\nwr = 10\n[codegen]\nname = "v"\n')
    out = tmp_path / "o"
    assert main(["codegen", "--config", str(cfg), "--out", str(out)]) == 0
    from eadrc.plants import load_plant

    want = emit(as_design("reso", wc=5, wo=100, wr=(10.0,), plant=load_plant(tmp_path / "p.toml")).discretize(1e-3),
                name="v")
    assert (out / "v.c").read_text() == want["v.c"]
    header = (out / "v.h").read_text()
    assert "#define V_N_STATES 6" in header and "V_U_MAX ((v_real)24.0)" in header and "[V]" in header
    # a user's file: the command names it as the config resolved it, and writes the same files again
    line = re.search(r"regenerate:\s+(eadrc codegen .*)", header).group(1)
    assert f"--plant {tmp_path / 'p.toml'} " in line and "--observer reso" in line
    before = {p.name: p.read_text() for p in out.iterdir()}
    for p in out.iterdir():
        p.unlink()
    assert main(shlex.split(line)[1:]) == 0
    assert {p.name: p.read_text() for p in out.iterdir()} == before


def test_frd_plant_needs_allow_unstable_and_says_why(tmp_path, capsys):
    import numpy as np
    from eadrc.design import Plant

    w = np.logspace(0, 3, 40)
    g = Plant().frequency_response(w)
    (tmp_path / "s.csv").write_text("w,mag,phase_deg\n" + "".join(
        f"{float(a)!r},{float(abs(b))!r},{float(np.degrees(np.angle(b)))!r}\n" for a, b in zip(w, g, strict=True)))
    (tmp_path / "f.toml").write_text('[plant]\nkind = "frd"\nfile = "s.csv"\nrelative_degree = 2\nintegrators = 1\n')
    argv = ["codegen", "--plant", str(tmp_path / "f.toml"), "--wc", "8", "--wo", "150", "--wr", "15.33", "--b0", "270",
            "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "stability is not checked" in err and "--allow-unstable" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()
    assert main([*argv, "--allow-unstable"]) == 0
    err = capsys.readouterr().err
    assert err.startswith("eadrc: warning: the sampled loop's stability is not checked") and err.count("\n") == 1
    header = (tmp_path / "o" / "eadrc_ctrl.h").read_text()
    assert "loop           not checked: the plant is a measured response (frd)" in header
    assert "frd: measured response s.csv, 40 points in [1.0, 1000.0] rad/s, relative degree 2" in header
