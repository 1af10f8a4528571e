"""The ``zpk`` and ``ss`` plant kinds, each one module of :mod:`eadrc.design.plants`.

(a) A zpk and an ss plant equal to a tf plant give the tf's margins and simulation. (b) A plant of order 10 with
lightly damped modes at 300-1500 rad/s, whose expanded coefficients (up to 3.9e28) no tf accepts (|c| <= 1e15),
goes through design, margins, simulation and C code on the command line, as zpk and as ss. (c) The table round
trips; the bad-input rows of the new keys are in ``tests/test_bad_input.py``.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
from eadrc.analysis.frequency import margins
from eadrc.analysis.time.experiments import run_experiment
from eadrc.design import Design, InputError, TfPlant, as_design
from eadrc.design.plants import from_table, kinds
from eadrc.design.plants.ss import SsPlant
from eadrc.design.plants.zpk import ZpkPlant

from eadrc.cli import main
from eadrc.plants import load_plant

MARGIN_FIELDS = ("gm_upper_db", "gm_lower_db", "pm_deg", "w_gc", "disk_margin", "delay_margin_s")


def _mode(w: float, zeta: float = 0.02) -> list[float]:
    return [-zeta * w, w * np.sqrt(1.0 - zeta**2)]


def _three(zeros: list, poles: list, gain: float) -> tuple[TfPlant, ZpkPlant, SsPlant]:
    """One G(s) as tf (expanded from the roots), zpk, and ss (the zpk's cascade realisation: another state basis
    than the tf's canonical form)."""
    z = ZpkPlant.from_table({"zeros": zeros, "poles": poles, "gain": gain})
    num, den = z.tf_coefficients()
    tf = TfPlant(num=tuple(num), den=tuple(den))
    A, B, C = z.matrices()
    ss = SsPlant(A=tuple(map(tuple, A)), B=tuple(map(tuple, B)), C=tuple(map(tuple, C)))
    return tf, z, ss


CASES = {  # (zeros, poles, gain, wc, wo, wr, ts)
    "integrator and a pole": ([], [[0.0, 0.0], [-50.0, 0.0]], 2500.0, 8.0, 150.0, 15.0, 1e-4),
    "the buck-fed motor's poles": ([], [[-2866.693390088037, 11504.260022571501], [-69.10272771196423,
                                                                                   110.52706562499546]],
                                   1.9712774301e13, 100.0, 20000.0, 2 * np.pi, 5e-5),
    "a zero, an integrator": ([[-30.0, 0.0]], [[0.0, 0.0], [-20.0, 40.0], [-200.0, 0.0]], 4.0e4, 10.0, 300.0, 12.0,
                              1e-4),
}


@pytest.mark.parametrize("case", CASES)
def test_zpk_and_ss_equal_to_a_tf_give_its_margins_and_simulation(case):
    zeros, poles, gain, wc, wo, wr, ts = CASES[case]
    plants = _three(zeros, poles, gain)
    tf = plants[0]
    for p in plants[1:]:
        assert p.relative_degree == tf.relative_degree and p.integrators == tf.integrators
        assert p.b == pytest.approx(tf.b, rel=1e-15)
        w = np.logspace(-1, 5, 200) * 1.013
        # G(jω) through three realisations of one G(s): the tf's coefficients are the roots' expansion rounded to
        # float64 (relative 1e-16 each); the responses agree to the roots' sensitivity to them, < 1e-12 here
        np.testing.assert_allclose(p.frequency_response(w), tf.frequency_response(w), rtol=1e-10)
    ref = margins(as_design("reso", plant=tf, wc=wc, wo=wo, wr=(wr,)), ts=ts)
    for p in plants[1:]:
        m = margins(as_design("reso", plant=p, wc=wc, wo=wo, wr=(wr,)), ts=ts)
        assert m.stable == ref.stable
        for key in MARGIN_FIELDS:  # the same loop; each margin a root or extremum of it: 1e-8 of rounding room
            a, b = getattr(m, key), getattr(ref, key)
            assert (a is None) == (b is None) and (a is None or a == pytest.approx(b, rel=1e-8, abs=1e-9)), key
    sims = [run_experiment("exp1", wc=wc, wo=wo, wr=wr, plant=p, amplitude=1.0, reference_hz=wr / (2 * np.pi),
                           duration=0.3, ts=ts) for p in plants]
    y0 = sims[0].runs[0].result
    for s in sims[1:]:
        y = s.runs[0].result
        # RK4 commutes with a linear change of state basis: the runs differ by rounding, ~1e-13 of the signals
        np.testing.assert_allclose(y.e, y0.e, rtol=0, atol=1e-9 * float(np.max(np.abs(y0.r))))
        np.testing.assert_allclose(y.u, y0.u, rtol=0, atol=1e-9 * float(np.max(np.abs(y0.u))))


def test_tables_round_trip_and_the_kinds_are_found():
    assert {"chain", "tf", "frd", "zpk", "ss"} <= set(kinds())
    _, z, s = _three([[-3.0, 4.0], [-1.0, 0.0]], [[-2.0, 5.0], [-1.0, 2.0], [0.0, 0.0]], 7.0)
    assert from_table(z.table()) == z and from_table(s.table()) == s
    assert z.table()["zeros"] == [[-3.0, 4.0], [-1.0, 0.0]] and z.relative_degree == 2
    assert s.relative_degree == 2 and s.b == pytest.approx(7.0, rel=1e-14)
    order = lambda r: sorted(r, key=lambda x: (round(x.real, 9), round(x.imag, 9)))  # noqa: E731
    np.testing.assert_allclose(order(s.zeros), order(z.zeros), rtol=1e-12)  # the pencil's eigenvalues, well posed
    assert s.integrators == z.integrators == 1
    with pytest.raises(InputError, match="conjugate pairs"):
        ZpkPlant(z=(), p=(1 + 2j,), k=1.0)


ORDER10 = {"zeros": [_mode(w) for w in (400.0, 650.0, 950.0, 1300.0)],
           "poles": [_mode(w) for w in (300.0, 500.0, 800.0, 1100.0, 1500.0)], "gain": 200.0}


def _toml(kind: str) -> str:
    if kind == "zpk":
        body = (f"zeros = {json.dumps(ORDER10['zeros'])}\npoles = {json.dumps(ORDER10['poles'])}\n"
                f"gain = {ORDER10['gain']!r}\n")
    else:
        A, B, C = ZpkPlant.from_table(ORDER10).matrices()
        body = f"A = {json.dumps(A.tolist())}\nB = {json.dumps(B.tolist())}\nC = {json.dumps(C.tolist())}\n"
    return f'[plant]\nkind = "{kind}"\n{body}input_limit = 50.0\ninput_unit = "N m"\noutput_unit = "rad"\n'


@pytest.mark.parametrize("kind", ["zpk", "ss"])
def test_an_order_10_plant_goes_through_every_stage_on_the_command_line(kind, tmp_path, capsys):
    path = tmp_path / f"p_{kind}.toml"
    path.write_text(_toml(kind))
    plant = load_plant(path)
    num, den = plant.tf_coefficients()
    assert np.max(np.abs(den)) > 1e28  # as a tf: refused (|coefficient| <= 1e15)
    with pytest.raises(InputError, match="den"):
        TfPlant(num=tuple(num), den=tuple(den))
    flags = ["--plant", str(path), "--wc", "10", "--wo", "100", "--wr", "20"]
    assert main(["derive", *flags[:2], "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["plant_model"]["kind"] == kind and len(doc["plant_model"]["den"]) == 11
    assert main(["margins", *flags, "--ts", "1e-4", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)["rows"][0]
    ref = margins(Design(plant=ZpkPlant.from_table(ORDER10), wc=10.0, wo=100.0, wr=(20.0,)), ts=1e-4)
    assert ref.stable and row["stable"] is True
    assert row["pm_deg"] == pytest.approx(ref.pm_deg, rel=1e-8)
    out = tmp_path / "c"
    assert main(["codegen", *flags, "--ts", "1e-4", "--out", str(out)]) == 0
    header = (out / "eadrc_ctrl.h").read_text()
    assert f"plant          {kind}" in header and "loop           stable" in header
    if shutil.which("gcc"):
        for c in out.glob("*.c"):
            subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-c", str(c), "-o",
                            str(tmp_path / (c.stem + ".o"))], check=True, cwd=out)
    capsys.readouterr()
    assert main(["simulate", *flags, "--ts", "1e-4", "--experiment", "exp1", "--amplitude", "0.01",
                 "--reference-hz", "2", "--duration", "0.2", "--json"]) == 0
    sim = capsys.readouterr().out
    assert "rms" in sim and "nan" not in sim.lower() and "inf" not in sim.lower()


@pytest.mark.slow
def test_tune_gives_the_tf_result_for_an_equal_zpk_and_ss_plant(tmp_path, capsys):
    files = {"tf": "num = [2500.0]\nden = [1.0, 50.0, 0.0]\n",
             "zpk": "poles = [[0.0, 0.0], [-50.0, 0.0]]\ngain = 2500.0\n",
             "ss": "A = [[0.0, 1.0], [0.0, -50.0]]\nB = [[0.0], [2500.0]]\nC = [[1.0, 0.0]]\n"}
    designs = {}
    for kind, body in files.items():
        path = tmp_path / f"{kind}.toml"
        path.write_text(f'[plant]\nkind = "{kind}"\n{body}input_limit = 12.0\ninput_unit = "V"\n')
        assert main(["tune", "--plant", str(path), "--wc", "8", "--wo", "150", "--wr", "15", "--json"]) == 0
        designs[kind] = json.loads(capsys.readouterr().out)["design"]
    for kind in ("zpk", "ss"):
        # one NLP on plant data equal to rounding (1e-14): measured 1e-13 apart; IPOPT's tolerance (1e-8 on the
        # scaled KKT error) bounds what a different rounding path could move them
        for key in ("wc", "wo", "b0"):
            assert designs[kind][key] == pytest.approx(designs["tf"][key], rel=1e-6), (kind, key)
        assert designs[kind]["wr"] == pytest.approx(designs["tf"]["wr"], rel=1e-6)
