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


# -- the plant's transfer function ------------------------------------------------------------------------------
def _ss(inertias, stiffness, damping, coupling, sensor):
    """(A, B, C) of a chain, theta_sensor measured, written here from the parameters (Newton's law per disc)."""
    import numpy as np

    n = len(inertias)
    K, Cm = np.zeros((n, n)), np.diag(damping).astype(float)
    for i, (k, d) in enumerate(zip(stiffness, coupling, strict=True)):
        for M, v in ((K, k), (Cm, d)):
            M[i, i] += v
            M[i + 1, i + 1] += v
            M[i, i + 1] -= v
            M[i + 1, i] -= v
    Jinv = np.diag(1.0 / np.asarray(inertias))
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Jinv @ K, -Jinv @ Cm]])
    B = np.zeros((2 * n, 1))
    B[n, 0] = 1.0 / inertias[0]
    C = np.zeros((1, 2 * n))
    C[0, sensor - 1] = 1.0
    return A, B, C


def _same_tf(num, den, A, B, C, rtol=1e-8):
    """num/den has the degree of the state space (A, B, C) and its frequency response (python-control) at 0.1 to
    1000 rad/s."""
    import control
    import numpy as np

    assert len(den) == A.shape[0] + 1
    w = np.logspace(-1, 3, 60)
    g_ss = control.ss(A, B, C, 0.0)(1j * w)
    g = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    np.testing.assert_allclose(g, np.ravel(g_ss), rtol=rtol)


def test_two_mass_chain_derived_symbolically_and_with_its_numbers(capsys):
    out = _json(capsys, "--plant", "two-mass")
    pm, plant = out["plant_model"], out["plant"]
    assert plant["kind"] == "chain" and plant["inertias"] == [0.005, 0.005] and plant["stiffness"] == [700.0]
    assert pm["name"] == "theta_1/tau" and out["n"] == 2
    J1, J2, k1, c1, c2, d1 = sp.symbols("J_1 J_2 kappa_1 c_1 c_2 d_1")
    s = sp.Symbol("s")
    # Newton's law of the two discs, solved by hand: N = J2 s^2 + (c2 + d1) s + k1, D = det
    num_hand = J2 * s**2 + (c2 + d1) * s + k1
    den_hand = (J1 * s**2 + (c1 + d1) * s + k1) * (J2 * s**2 + (c2 + d1) * s + k1) - (d1 * s + k1) ** 2
    assert sp.expand(sp.sympify(pm["num_symbolic"]) - num_hand) == 0
    assert sp.expand(sp.sympify(pm["den_symbolic"]) - den_hand) == 0
    _same_tf(pm["num"], pm["den"], *_ss((0.005, 0.005), (700.0,), (0.0, 0.0), (0.01,), 1))
    assert pm["values"] == {"J_1": 0.005, "J_2": 0.005, "kappa_1": 700.0, "c_1": 0.0, "c_2": 0.0, "d_1": 0.01}
    # the numeric design needs values the plant file does not give
    assert out["discrete"] is None and "--wc, --wo, --wr are required" in out["discrete_design"]


def test_default_ecp205a_transfer_function_is_eq_38(capsys):
    from eadrc.design.plants.ecp205a import appendix_a_coefficients

    out = _json(capsys)
    pm = out["plant_model"]
    a = appendix_a_coefficients()
    s = sp.Symbol("s")
    # Appendix A in the plain symbols of the JSON text (its symbols carry positivity assumptions)
    num = sp.sympify(str(sum(a[f"a1{i}"] * s ** (5 - i) for i in range(1, 6))))
    den = sp.sympify(str(sum(a[f"a4{i}"] * s ** (7 - i) for i in range(1, 7))))
    assert sp.expand(sp.sympify(pm["num_symbolic"]) - num) == 0
    assert sp.expand(sp.sympify(pm["den_symbolic"]) - den) == 0
    _same_tf(pm["num"], pm["den"], *_ss((0.0037, 0.0011, 0.0011), (1.3, 1.2), (0.002, 0.0015, 0.0015),
                                           (0.0, 0.0), 1))
    assert out["plant"]["input_limit"] == 2.0 and out["units"]["discrete.kx"] == "N m/rad"


def test_tf_plant_keeps_its_transfer_function_and_sets_the_order(capsys):
    from eadrc.plants import load_plant

    buck = load_plant("buck-dc-motor")
    out = _json(capsys, "--plant", "buck-dc-motor")
    assert out["n"] == buck.relative_degree == 4 and len(out["states"]) == 4 + 1 + 2
    assert out["plant_model"]["num"] == list(buck.num) and out["plant_model"]["den"] == list(buck.den)
    assert out["plant_model"]["num_symbolic"] is None
    # units follow the plant: the command in V, the output in rad/s, b0 per s^4
    assert out["units"]["plant_model.num"].endswith("num/den in (rad/s) per V")
    assert out["units"]["discrete.kx"] == "V/(rad/s)" and out["units"]["discrete.b0"] == "(rad/s)/(s^4 V)"
    assert out["units"]["discrete.states"].startswith("names: e [rad/s], e_d1 [(rad/s)/s], ..., F [(rad/s)/s^4]")
    assert "plant_model.values" not in out["units"]
    assert not [k for k, v in out["units"].items() if "N m" in v], "a unit of the ECP 205a's torque is left"
    assert out["plant"] == buck.table()


def test_long_chain_and_other_sensor(tmp_path, capsys):
    f = tmp_path / "p.toml"
    f.write_text('[plant]\nkind = "chain"\ninertias = [0.01, 0.02, 0.01, 0.03, 0.02]\nstiffness = [50.0, 40.0, 60.0, '
                 '30.0]\ndamping = [0.01, 0.0, 0.02, 0.0, 0.01]\nsensor = 1\n')
    out = _json(capsys, "--plant", str(f))
    pm = out["plant_model"]
    assert pm["num_symbolic"] is None and "5 discs" in pm["note"]
    _same_tf(pm["num"], pm["den"], *_ss((0.01, 0.02, 0.01, 0.03, 0.02), (50.0, 40.0, 60.0, 30.0),
                                           (0.01, 0.0, 0.02, 0.0, 0.01), (0.0,) * 4, 1))
    f.write_text('[plant]\nkind = "chain"\ninertias = [0.01, 0.02, 0.01]\nstiffness = [50.0, 40.0]\n'
                 'coupling_damping = [0.1, 0.2]\nsensor = 2\n')
    out = _json(capsys, "--plant", str(f))
    assert out["n"] == 3 and out["plant_model"]["name"] == "theta_2/tau"  # non-collocated: relative degree 3
    _same_tf(out["plant_model"]["num"], out["plant_model"]["den"],
             *_ss((0.01, 0.02, 0.01), (50.0, 40.0), (0.0, 0.0, 0.0), (0.1, 0.2), 2))


def test_text_shows_the_plant_and_plant_order_mismatch_is_named(capsys):
    assert main(["derive", "--plant", "two-mass"]) == 0
    text = capsys.readouterr().out
    assert "plant (chain): theta_1/tau in rad per N m" in text and "  N(s) = 0.005*s^2 + 0.01*s + 700" in text
    assert main(["derive", "--plant", "two-mass", "--plant-order", "3"]) == 2
    err = capsys.readouterr().err
    assert "--plant-order 3" in err and "relative degree 2" in err and err.count("\n") == 1
    # without --plant the structure alone, of any order
    assert main(["derive", "--plant-order", "3"]) == 0
    assert "plant: none" in capsys.readouterr().out
