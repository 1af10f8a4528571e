"""The edge: every JSON document has ``units``; the exported discrete controller (JSON, .mat) reproduces the step."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.io
from eadrc.design import Design, initial_state, step

from eadrc.cli import main
from eadrc.export import (
    DISCRETE_UNITS,
    MARGINS_UNITS,
    MAT_KEYS,
    METRIC_UNITS,
    crossing_unit,
    discrete_document,
    discrete_units,
    margins_document,
    mat_arrays,
    units_for,
    write_mat,
)
from eadrc.plants import load_plant


def _json(capsys, *argv) -> dict:
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def _replay(doc: dict, errors: np.ndarray) -> np.ndarray:
    """The step written from the exported arrays alone (what a MATLAB user would write)."""
    Ad, Bd, Lc, Lp, Kw = (np.asarray(doc[k], float) for k in ("Ad", "Bd", "Lc", "Lp", "Kw"))
    lo = -math.inf if doc["u_min"] is None else doc["u_min"]
    hi = math.inf if doc["u_max"] is None else doc["u_max"]
    x = np.zeros(len(Bd))
    out = []
    for e in errors:
        nu = e - x[0]
        xhat = x + Lc * nu
        u = min(max(doc["kx"] * e + Kw @ xhat, lo), hi)
        x = Ad @ xhat + Bd * u + Lp * nu
        out.append(u)
    return np.array(out)


def _python_step(dd, errors: np.ndarray) -> np.ndarray:
    st = initial_state(dd)
    out = []
    for e in errors:
        st = step(dd, st, float(e))
        out.append(st.u)
    return np.array(out)


ERRORS = 0.02 * np.sin(2 * np.pi * 2.44 * 1e-3 * np.arange(100)) + 0.01  # 100 samples at 1 ms


@pytest.mark.parametrize("method", ["zoh", "euler"])
def test_exported_matrices_reproduce_the_python_step(method):
    dd = Design(wo=100.0).discretize(1e-3, method=method, u_max=0.5)
    doc = json.loads(json.dumps(discrete_document(dd)))  # through JSON text
    ref = _python_step(dd, ERRORS)
    assert np.max(np.abs(ref)) > 0.1 and np.any(np.abs(ref) == 0.5)  # a real signal, saturating at times
    np.testing.assert_allclose(_replay(doc, ERRORS), ref, rtol=1e-9, atol=1e-12)


def test_mat_round_trip_equals_the_json_arrays_exactly(tmp_path):
    dd = Design().discretize(1e-3)  # unlimited command: -Inf/Inf in the .mat, null in JSON
    doc = json.loads(json.dumps(discrete_document(dd)))
    f = tmp_path / "c.mat"
    write_mat(f, doc, discrete_units(dd.design.plant))
    m = scipy.io.loadmat(f)
    for key in MAT_KEYS:
        want = doc[key]
        if key in ("u_min", "u_max"):
            assert want is None
            want = -math.inf if key == "u_min" else math.inf
        np.testing.assert_array_equal(m[key].ravel(), np.ravel(want), err_msg=key)
    assert m["Ad"].shape == (5, 5) and m["Bd"].shape == (5, 1) and m["Kw"].shape == (1, 5)
    assert [str(s[0]) for s in m["states"].ravel()] == ["e", "e_d1", "F", "Fw1_d1", "Fw1_d2"]
    assert str(m["units"]["kx"][0, 0][0]) == "N m/rad"
    # the units say what the file stores for an unlimited command: -Inf/Inf (JSON: null)
    assert str(m["units"]["u_min"][0, 0][0]) == "N m (-Inf: unlimited)" and m["u_min"][0, 0] == -math.inf
    assert str(m["units"]["u_max"][0, 0][0]) == "N m (Inf: unlimited)" and m["u_max"][0, 0] == math.inf
    assert doc["k"] == [64.0, 16.0] and doc["L"][0] == pytest.approx(734.0)
    assert doc["kx"] == pytest.approx(64.0 / doc["b0"], rel=1e-15)


def test_mat_units_are_the_json_units_of_the_plant(tmp_path, capsys):
    # the buck-fed motor: input V, output rad/s, plant order 4; the .mat once had the ECP 205a's N m and rad
    f = tmp_path / "buck.mat"
    doc = _json(capsys, "derive", "--plant", "buck-dc-motor", "--format", "json", "--wc", "100", "--wo", "2000",
                "--wr", "6.28", "--ts", "5e-5", "--mat", str(f))
    m = scipy.io.loadmat(f)
    mat_units = {k: str(m["units"][k][0, 0][0]) for k in m["units"].dtype.names}
    json_units = {k.removeprefix("discrete."): v for k, v in doc["units"].items() if k.startswith("discrete.")}
    assert mat_units == {k: v.replace("(null:", "(-Inf:" if k == "u_min" else "(Inf:") for k, v in json_units.items()}
    assert mat_units["b0"] == "(rad/s)/(s^4 V)" and mat_units["kx"] == "V/(rad/s)" and mat_units["e_max"] == "rad/s"
    assert mat_units["u_max"] == "V (Inf: unlimited)" and m["u_max"][0, 0] == doc["discrete"]["u_max"] == 32.0
    assert not [u for u in mat_units.values() if "N m" in u or u.split(" ")[0] == "rad"]


def test_mat_arrays_shapes():
    doc = discrete_document(Design(observer=Design().observer, wo=120.0).discretize(2e-3, u_max=2.0))
    a = mat_arrays(doc, DISCRETE_UNITS)
    assert a["u_max"][0, 0] == 2.0 and a["u_min"][0, 0] == -2.0 and a["ts"][0, 0] == 2e-3
    assert a["L"].shape == (5, 1) and a["k"].shape == (1, 2)


def test_margins_json_has_units_and_a_unit_per_crossing(capsys):
    doc = _json(capsys, "margins", "--json", "--wc", "10", "--wo", "80", "--wr", "4")
    assert doc["units"] == MARGINS_UNITS
    assert doc["units"]["pm_deg"] == "deg" and doc["units"]["delay_margin_s"] == "s"
    row = doc["rows"][0]
    assert set(MARGINS_UNITS) - {"crossings[].omega", "crossings[].value", "unstable_poles"} <= set(row)
    kinds = {c["kind"]: c for c in row["crossings"]}
    assert kinds["gain"]["unit"] == "deg" and kinds["gain"]["pm_deg"] == kinds["gain"]["value"]
    assert kinds["phase"]["unit"] == "dB" and kinds["phase"]["gm_db"] == kinds["phase"]["value"]
    # the row's PM is the value of the gain crossing at w_gc (deg); -GM the gain margin of a phase crossing (dB)
    gc = next(c for c in row["crossings"] if c["kind"] == "gain" and c["omega"] == row["w_gc"])
    assert gc["pm_deg"] == row["pm_deg"] == pytest.approx(18.71, abs=0.01)
    assert row["gm_lower_db"] in [c["gm_db"] for c in row["crossings"] if c["kind"] == "phase"]
    assert row["gm_lower_db"] == pytest.approx(-6.24, abs=0.01)
    assert row["gain_interval_db"][0] == pytest.approx(-0.99, abs=0.01)  # the Table 1 row the footer explains


def test_margins_table_footer_explains_gm_and_the_stable_range(capsys):
    assert main(["margins", "--wc", "10", "--wo", "80", "--wr", "4"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "w_gc[rad/s]" in out[0] and "+GM[dB]" in out[0] and "delay[ms]" in out[0]
    assert "-6.24" in out[1] and "-0.99..9.98" in out[1]
    # the footer (then the plant's line)
    i = next(k for k, ln in enumerate(out) if ln.startswith("wc, wo, wr, w_gc in rad/s"))
    assert "last phase crossing below w_gc" in out[i + 1] and "stable gain range" in out[i + 1]


def test_crossing_unit():
    assert (crossing_unit("phase"), crossing_unit("gain")) == ("dB", "deg")
    doc = margins_document([{"crossings": None, "stable": False}])
    assert doc["rows"][0]["crossings"] is None


def test_simulate_json_has_a_unit_for_every_metric(capsys):
    doc = _json(capsys, "simulate", "--experiment", "exp1", "--duration", "0.5", "--json")
    metrics = doc["runs"][0]["metrics"]
    assert set(metrics) == set(METRIC_UNITS)
    assert {k.removeprefix("runs[].metrics.") for k in doc["units"] if k.startswith("runs[].metrics.")} == set(metrics)
    assert doc["units"]["runs[].metrics.control_rms"] == "N m" and metrics["control_rms"] > 0.01


def test_simulate_table_headers_carry_units(capsys):
    assert main(["simulate", "--experiment", "exp1", "--duration", "0.5"]) == 0
    head = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("run "))
    assert "rms_error[rad]" in head and "iae[rad s]" in head and "control_noise_rms[N m]" in head


def test_derive_json_carries_the_numeric_controller(capsys, tmp_path):
    f = tmp_path / "d.mat"
    doc = _json(capsys, "derive", "--format", "json", "--wo", "120", "--ts", "0.002", "--mat", str(f))
    # the default plant is the ECP 205a file, with its 2 N m drive limit: the command limits follow it
    dd = Design(wo=120.0, plant=load_plant("ecp205a")).discretize(2e-3)
    ref = discrete_document(dd)
    assert ref["u_max"] == 2.0 and ref["u_min"] == -2.0
    for key in MAT_KEYS:
        assert doc["discrete"][key] == ref[key], key
    assert "wo=120" in doc["discrete_design"] and "ts=0.002 s" in doc["discrete_design"]
    assert doc["units"]["discrete.kx"] == "N m/rad" and doc["units"]["discrete.ts"] == "s"
    assert doc["A"] and doc["gains"]  # the symbolic document is unchanged
    m = scipy.io.loadmat(f)
    np.testing.assert_array_equal(m["Ad"], np.asarray(doc["discrete"]["Ad"]))
    np.testing.assert_allclose(_replay(doc["discrete"], ERRORS), _python_step(dd, ERRORS), rtol=1e-9, atol=1e-12)


def test_derive_says_when_there_is_no_numeric_design(capsys):
    doc = _json(capsys, "derive", "--format", "json", "--observer", "eso")
    assert doc["discrete"] is None and doc["discrete_design"].startswith("none: ")
    doc = _json(capsys, "derive", "--format", "json", "--harmonics", "2", "--wr", "15,30")
    assert doc["discrete"]["wr"] == [15.0, 30.0] and len(doc["discrete"]["Ad"]) == 7


def test_tune_json_units_discrete_and_mat(capsys, tmp_path):
    f = tmp_path / "t.mat"
    doc = _json(capsys, "tune", "--starts", "1", "--no-simulate", "--json", "--ts", "1e-3", "--mat", str(f))
    u = doc["units"]
    assert u["design.wc"] == "rad/s" and u["margins.pm_deg"] == "deg" and u["baseline.margins.gm_upper_db"] == "dB"
    assert u["discrete.Kw"].startswith("N m") and u["solve_time_s"] == "s"
    units = {c["name"]: c["unit"] for c in doc["constraints"]}
    assert units["disk_margin"] == "1" and units["noise_gain"] == "dB" and units["decay"] == "1/s"
    disc = doc["discrete"]
    assert disc["ts"] == 1e-3 and (disc["u_min"], disc["u_max"]) == (-2.0, 2.0)
    assert disc["wo"] == doc["design"]["wo"] and disc["wr"] == doc["design"]["wr"]
    d = Design(wc=disc["wc"], wo=disc["wo"], wr=tuple(disc["wr"]), b0=disc["b0"])
    dd = d.discretize(1e-3, u_min=-2.0, u_max=2.0)
    np.testing.assert_allclose(_replay(disc, 5 * ERRORS), _python_step(dd, 5 * ERRORS), rtol=1e-9, atol=1e-12)
    m = scipy.io.loadmat(f)
    for key in ("Ad", "Bd", "Lc", "Kw", "kx", "u_min", "u_max", "e_max", "ts", "L", "k"):
        np.testing.assert_array_equal(m[key].ravel(), np.ravel(disc[key]), err_msg=key)


def test_tune_report_names_units():
    from eadrc.reports import tune_report_lines

    m = {"disk_margin": 0.47, "gm_upper_db": 11.0, "gm_lower_db": -9.8, "pm_deg": 27.0, "delay_margin_s": 0.0027}
    des = {"wc": 8.0, "wo": 170.0, "wr": [15.4], "b0": 270.27, "ts": 0.001}
    c = [{"name": "decay", "bound": 0.2, "value": 0.57, "kind": "min", "active": False, "unit": "1/s"}]
    doc = {"design": des, "margins": m, "objective": 1.4, "objective_terms": {"ref": 0.45}, "constraints": c,
           "solve_time_s": 1.0, "starts": 1,
           "baseline": {"design": des, "margins": m, "objective": 3.0, "constraints": c}}
    lines = tune_report_lines(doc)
    text = "\n".join(lines)
    assert "quantity [unit]" in text and "PM [deg]" in text and "delay margin [ms]" in text
    row = next(ln for ln in lines if ln.startswith("delay margin"))
    assert row.split()[-2:] == ["2.7", "2.7"]  # 0.0027 s in ms, the unit of the margins table and the README
    assert "decay >= 0.2 1/s" in text and "ts=0.001 s" in lines[0]


def test_tuning_figure_labels_the_start_design():
    from eadrc.analysis.plots.tuning import start_label

    from eadrc.paper import PAPER_LABEL, is_paper_hand_tuning

    assert is_paper_hand_tuning(Design()) and start_label(Design()) == "hand tuning (paper)" == PAPER_LABEL
    ecp = load_plant("ecp205a")  # the plant file names the paper's hand tuning: the label is data, not a test
    assert ecp.defaults.design_label == PAPER_LABEL and start_label(Design(plant=ecp)) == PAPER_LABEL
    assert is_paper_hand_tuning(Design(plant=ecp))  # the file's data and the paper's numbers agree
    for d in (Design(wo=200.0), Design(b0=300.0), Design(plant=ecp, wc=9.0)):
        assert start_label(d) == "start design" and not is_paper_hand_tuning(d)
    assert start_label(Design(wo=200.0)) == "start design"
    assert start_label(Design(b0=300.0)) == "start design"


def test_tune_units_name_the_exp1_metrics():
    from eadrc.analysis.tuning import EXP1_KEYS

    from eadrc.export import EXP1_METRICS, TUNE_UNITS

    assert EXP1_METRICS == EXP1_KEYS
    assert {k.removeprefix("exp1.") for k in TUNE_UNITS if k.startswith("exp1.")} == set(EXP1_KEYS)


@pytest.mark.parametrize("ts", [None, 1e-3])
def test_python_control_objects_name_their_signals(ts):
    from eadrc.analysis.frequency import loop
    from eadrc.design import Design

    d = Design()
    lp = loop(d, ts=ts)
    names = {k: (getattr(lp, k).input_labels, getattr(lp, k).output_labels) for k in ("W", "S", "T", "Gd", "Gn",
                                                                                       "Gc", "Gp")}
    assert names == {"W": (["e"], ["theta1"]), "S": (["r"], ["e"]), "T": (["r"], ["theta1"]),
                     "Gd": (["d"], ["theta1"]), "Gn": (["n"], ["tau"]), "Gc": (["e"], ["tau"]),
                     "Gp": (["tau"], ["theta1"])}
    # renaming kept the numbers: S + T = 1 at a test frequency
    x = 1j * 7.0 if ts is None else np.exp(1j * 7.0 * ts)
    assert abs(complex(lp.S(x)) + complex(lp.T(x)) - 1.0) < 1e-9
    assert (d.controller_tf().input_labels, d.controller_tf().output_labels) == (["e"], ["tau"])
    assert d.plant.transfer_function(3).output_labels == ["theta3"]


def test_tune_report_takes_the_units_of_the_document():
    from eadrc.reports import tune_report_lines

    d = {"wc": 8.0, "wo": 150.0, "wr": [15.3], "b0": 200.0, "ts": 1e-3}
    m = {k: 1.0 for k in ("disk_margin", "gm_upper_db", "gm_lower_db", "pm_deg", "delay_margin_s")}
    doc = {"design": d, "objective": 2.0, "objective_terms": {"noise": 1.0}, "margins": m, "constraints": [],
           "exp1": {"control_rms": 1.5}, "solve_time_s": 1.0, "starts": 1,
           "baseline": {"design": d, "objective": 3.0, "margins": m, "constraints": [], "exp1": {"control_rms": 2.0}}}
    ecp = "\n".join(tune_report_lines(doc))
    assert "b0=200 rad/(s^2 N m)" in ecp and "exp1 control_rms [N m]" in ecp
    doc["units"] = {"design.b0": "rad/s/(s^4 V)", "exp1.control_rms": "V"}
    buck = "\n".join(tune_report_lines(doc))
    assert "b0=200 rad/s/(s^4 V)" in buck and "exp1 control_rms [V]" in buck and "N m" not in buck


def _numeric_paths(doc, prefix: str = "") -> set[str]:
    """Field paths (``a.b``, ``[]`` for a list item) of every number or null in ``doc`` (``units`` left out)."""
    out: set[str] = set()
    if isinstance(doc, dict):
        for k, v in doc.items():
            if k != "units" or prefix:
                out |= _numeric_paths(v, f"{prefix}.{k}" if prefix else k)
    elif isinstance(doc, list):
        for v in doc:
            out |= _numeric_paths(v, f"{prefix}[]")
    elif doc is None or (isinstance(doc, (int, float)) and not isinstance(doc, bool)):
        out.add(prefix)
    return out


def test_exp5_json_has_a_unit_for_every_number(capsys):
    """Every number of the exp5 document (metrics of both cases, wr_final, wr_settle_s, the settings, the design)
    has a unit, and every unit names a field of the document."""
    from eadrc.export import ADAPTIVE_UNITS, EXP5_UNITS

    doc = _json(capsys, "simulate", "--experiment", "exp5", "--duration", "11.5", "--json")
    paths = _numeric_paths(doc)
    assert paths <= set(doc["units"]), paths - set(doc["units"])
    assert set(doc["units"]) == set(EXP5_UNITS) and paths == set(EXP5_UNITS)
    assert doc["units"]["runs[].wr_final"].startswith("rad/s") and doc["units"]["runs[].wr_settle_s"].startswith("s ")
    assert {k: doc["units"][f"adaptive.{k}"] for k in ADAPTIVE_UNITS} == units_for(ADAPTIVE_UNITS, None)
    assert doc["adaptive"]["update_period"] == 10 and doc["design"]["wr0"] == pytest.approx(2 * math.pi * 2.44)
    adaptive = next(r for r in doc["runs"] if r["label"] == "reso-adaptive")
    assert 2 * math.pi * 1.2 <= adaptive["wr_final"] <= 2 * math.pi * 4


def test_frozen_margins_table_units():
    """The frozen-wr margins document: a unit per column, the same as the analysis stage's own table."""
    from eadrc.analysis.time.adaptive import frozen_margins
    from eadrc.design.adaptive import AdaptiveDesign

    from eadrc.export import FROZEN_MARGINS_UNITS, frozen_margins_document

    raw = frozen_margins(AdaptiveDesign.from_design(Design(), 1e-3), 3).to_dict()
    doc = frozen_margins_document(raw)
    assert set(doc) - {"units"} == set(FROZEN_MARGINS_UNITS) == set(raw["units"])
    assert {k: v.split(" ")[0] for k, v in FROZEN_MARGINS_UNITS.items()} == raw["units"]
    assert len(doc["pm_deg"]) == 3 and all(20 < v < 35 for v in doc["pm_deg"])


@pytest.mark.parametrize("inp, out, n, b0, inline, F, gain, energy", [
    ("N m", "rad", 2, "rad/(s^2 N m)", "rad/(s^2 N m)", "rad/s^2", "N m/rad", "N^2 m^2 s"),  # the ECP 205a
    ("V", "rad/s", 4, "(rad/s)/(s^4 V)", "rad/s/(s^4 V)", "(rad/s)/s^4", "V/(rad/s)", "V^2 s"),  # the buck motor
    ("N", "m", 3, "m/(s^3 N)", "m/(s^3 N)", "m/s^3", "N/m", "N^2 s"),
    ("N m", "rad", 3, "rad/(s^3 N m)", "rad/(s^3 N m)", "rad/s^3", "N m/rad", "N^2 m^2 s"),  # non-collocated chain
    ("A", "N m", 2, "N m/(s^2 A)", "N m/(s^2 A)", "N m/s^2", "A/(N m)", "A^2 s"),
])
def test_plant_units_follow_from_input_output_and_order(inp, out, n, b0, inline, F, gain, energy):
    from eadrc.design.units import PlantUnits

    u = PlantUnits(inp, out, n)
    assert (u.b0, u.b0_inline, u.disturbance, u.gain) == (b0, inline, F, gain)
    assert u.render_all(METRIC_UNITS)["energy"] == energy
    doc = u.render_all(DISCRETE_UNITS)
    assert doc["b0"] == b0 and doc["kx"] == gain and doc["e_max"] == out and doc["u_max"].startswith(f"{inp} (")
    assert doc["states"].startswith(f"names: e [{out}], ") and f"F [{F}]" in doc["states"]
    assert all("{" not in v for v in doc.values())  # every placeholder filled


def test_plant_units_of_a_plant_and_of_no_plant():
    from eadrc.design.plants import TfPlant
    from eadrc.design.units import PlantUnits

    assert PlantUnits.of(None) == PlantUnits() == PlantUnits("N m", "rad", 2) == PlantUnits.of(Design().plant)
    p = TfPlant(num=(1.0,), den=(1.0, 2.0, 3.0, 0.0), input_unit="V", output_unit="rad/s")
    assert PlantUnits.of(p) == PlantUnits("V", "rad/s", 3) and PlantUnits.of(p, 2).order == 2
    assert PlantUnits().render("plain words") == "plain words"
