"""``eadrc derive`` and the CLI's error contract (one line on stderr, exit code 2)."""

import json
import subprocess
import sys

import pytest
import sympy as sp

from eadrc.cli import main


def _json(capsys, *args):
    assert main(["derive", "--format", "json", *args]) == 0
    return json.loads(capsys.readouterr().out)


def test_json_reso_matches_the_library(capsys):
    out = _json(capsys)
    assert out["states"] == ["e", "e_d1", "F", "Fw1_d1", "Fw1_d2"]
    for key in ("A", "b", "C", "gains", "char_poly", "symbols"):
        assert key in out
    assert out["A"][4][3] == "-omega_r**2"
    assert out["b"] == [["0"], ["-b_0"], ["0"], ["0"], ["0"]]
    assert out["C"] == [["1", "0", "0", "0", "0"]]
    g = [sp.sympify(x) for x in out["gains"]]
    wc, wo, wr = sp.symbols("omega_c omega_o omega_r")
    assert sp.expand(g[0] - (5 * wo - 2 * wc)) == 0
    assert sp.expand(g[4] - (wo**5 - 10 * wo**3 * wr**2 + 5 * wo * wr**4)) == 0
    assert {"s", "omega_c", "omega_r", "b_0"} <= set(out["symbols"])
    cp = sp.Poly(sp.sympify(out["char_poly"]), sp.Symbol("s"))
    assert cp.degree() == 5


def test_json_family_members(capsys):
    out = _json(capsys, "--observer", "gpio", "--harmonics", "2", "--plant-order", "3")
    assert len(out["states"]) == 3 + 3 + 4
    assert "omega_r1" in out["symbols"] and "omega_r2" in out["symbols"]
    out = _json(capsys, "--observer", "eso")
    assert out["states"] == ["y", "y_d1", "f"] and out["gains"] == ["3*omega_o", "3*omega_o**2", "omega_o**3"]


@pytest.mark.parametrize("fmt", ["text", "latex"])
def test_text_and_latex(capsys, fmt):
    assert main(["derive", "--format", fmt]) == 0
    out = capsys.readouterr().out
    assert "l_5" in out or "l_{5}" in out


@pytest.mark.parametrize("args, word", [(["--plant-order", "0"], "n"), (["--poly-order", "-1"], "m"),
                                        (["--harmonics", "-2"], "n_resonances"), (["--observer", "pid"], "observer"),
                                        (["--plant-order", "x"], "plant-order")])
def test_bad_input_one_line_exit_2(capsys, args, word):
    assert main(["derive", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and word in err and "Traceback" not in err


def test_console_script_exit_code():
    r = subprocess.run([sys.executable, "-m", "eadrc.cli", "derive", "--plant-order", "0"], capture_output=True,
                       text=True)
    assert r.returncode == 2 and r.stderr.strip().startswith("eadrc: error:") and r.stderr.count("\n") == 1
