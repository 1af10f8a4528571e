"""Scenario tuning: every constraint imposed on several plants in one NLP (``tune(..., scenarios=...)``,
``eadrc tune --scenarios M``) and the out-of-sample pass rate on a fresh draw.

Independent checks: each scenario's disk margin by python-control's ``disk_margins`` on a chain state space this
file builds from the drawn parameters (not the plant's own matrices), stability from that loop's eigenvalues;
the out-of-sample rates recounted sample by sample. The heavy case (the notebook's ±20 % on every inertia and
stiffness, J1 ±25 %, 16 scenarios, 1000 fresh draws) is marked slow.
"""

from __future__ import annotations

import json

import control
import numpy as np
import pytest
from eadrc.analysis.tuning import InfeasibleSpec, TuneSpec, constraint_values, resolve_spec, tune
from eadrc.analysis.tuning import nlp as nlp_module
from eadrc.analysis.tuning.scenarios import fresh_uncertainty, out_of_sample, worst_values
from eadrc.design import Design
from eadrc.design.plants import TfPlant
from eadrc.design.uncertainty import Uncertainty

from eadrc.cli import main
from eadrc.plants import load_plant

ECP = load_plant("ecp205a")
SPREAD = {"seed": 1, "inertias[1]": {"relative": 0.25}, "inertias[2]": {"relative": 0.2},
          "inertias[3]": {"relative": 0.2}, "stiffness[1]": {"relative": 0.2}, "stiffness[2]": {"relative": 0.2}}
"""The notebook's case: ±20 % on every inertia and stiffness, J1 ±25 % (the b0 mismatch of the paper's Exp2)."""
SMALL = {"seed": 3, "inertias[1]": {"relative": 0.15}, "stiffness[1]": {"relative": 0.15},
         "stiffness[2]": {"relative": 0.15}}
UNC_TOML = "[uncertainty]\n" + "\n".join(
    f'"{k}" = {{ relative = {v["relative"]} }}' if k != "seed" else f"seed = {v}" for k, v in SPREAD.items()) + "\n"


def chain_ss(inertias, stiffness, damping) -> control.StateSpace:
    """θ1 of a free chain (torque on disc 1), built here from the parameters: J θ'' + C θ' + K θ = e1 u."""
    n = len(inertias)
    K = np.zeros((n, n))
    for i, k in enumerate(stiffness):
        K[i:i + 2, i:i + 2] += k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    Jinv = np.diag(1.0 / np.asarray(inertias))
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Jinv @ K, -Jinv @ np.diag(damping)]])
    B = np.zeros((2 * n, 1))
    B[n, 0] = 1.0 / inertias[0]
    C = np.zeros((1, 2 * n))
    C[0, 0] = 1.0
    return control.ss(A, B, C, 0.0)


def independent_disk_margin(design: Design, plant) -> tuple[float, bool]:
    """The balanced disk margin (python-control) and the stability (eigenvalues) of the controller on ``plant``."""
    assert plant.coupling_damping == (0.0, 0.0)
    L = design.controller_ss() * chain_ss(plant.inertias, plant.stiffness, plant.damping)
    stable = bool(np.max(np.linalg.eigvals(control.feedback(L, 1).A).real) < 0)
    w = np.unique(np.concatenate([np.logspace(-2, 4, 30000),
                                  *[m * np.linspace(0.8, 1.2, 801) for m in plant.modes().frequencies if m > 0]]))
    return float(control.disk_margins(L, w, skew=0.0)[0]), stable


def independent_noise_gain_db(design: Design, plant, corner: float = 100.0) -> float:
    """max 20 log10 |Gc/(1 + Gc Gp)| over ω >= ``corner`` on a dense grid (python-control, the chain built here)."""
    gp = chain_ss(plant.inertias, plant.stiffness, plant.damping)
    gn = control.feedback(design.controller_ss(), gp)
    w = np.logspace(np.log10(corner), 4, 40000)
    return float(20 * np.log10(np.max(np.abs(gn(1j * w)))))


@pytest.fixture(scope="module")
def small():
    """A scenario tuning on three plants (the nominal and draws 0, 1 of a ±15 % spread) and the plain tuning."""
    unc = Uncertainty.from_table(SMALL, ECP)
    base = Design(plant=ECP)
    return unc, base, tune(TuneSpec(), base), tune(TuneSpec(), base, scenarios=unc.plants(0, 2))


@pytest.mark.slow
def test_every_scenario_meets_every_constraint_verified_and_by_python_control(small):
    unc, base, plain, res = small
    assert len(res.scenarios) == 3 and res.scenarios[0].plant == ECP
    assert [s.plant for s in res.scenarios[1:]] == unc.plants(0, 2)
    for s in res.scenarios:
        assert s.holds and s.margins.stable
        dm, stable = independent_disk_margin(res.design, s.plant)
        assert stable
        assert dm >= 0.45 * (1 - 1e-4)
        disk = next(c for c in s.constraints if c.name == "disk_margin")
        assert disk.value == pytest.approx(dm, rel=2e-3)
        ng = independent_noise_gain_db(res.design, s.plant)
        assert ng <= 50.0 + 1e-4
        assert next(c for c in s.constraints if c.name == "noise_gain").value == pytest.approx(ng, abs=1e-3)
        # the result's values are the verification path's on that plant
        again = constraint_values(res.design.replace(plant=s.plant), res.spec)
        assert [c.value for c in again] == pytest.approx([c.value for c in s.constraints], rel=1e-9)
    # the nominal entries are the result's own
    assert [c.value for c in res.scenarios[0].constraints] == [c.value for c in res.constraints]
    # the plain tuning misses the noise-gain bound on the drawn scenarios (50.95, 50.53 dB): they change the answer
    plain_ng = [independent_noise_gain_db(plain.design, s.plant) for s in res.scenarios[1:]]
    assert min(plain_ng) > 50.3
    assert res.design.wo != pytest.approx(plain.design.wo, rel=1e-3)


def test_objective_is_the_nominal_plants_and_no_better_than_the_plain_tuning(small):
    _, _, plain, res = small
    # the scenario set only adds constraints to the same objective: it cannot beat the plain optimum
    assert res.objective >= plain.objective * (1 - 1e-6)
    doc = res.to_dict()
    assert doc["objective_plant"] == "nominal"
    assert [s["meets_spec"] for s in doc["scenarios"]] == [True, True, True]
    assert {c["name"] for c in doc["scenarios"][1]["constraints"]} == {"disk_margin", "noise_gain", "decay"}


def test_worst_values_picks_the_worst_scenario(small):
    _, _, _, res = small
    worst = worst_values([s.constraints for s in res.scenarios])
    for k, w in enumerate(worst):
        vals = [s.constraints[k].value for s in res.scenarios]
        assert w.value == (min(vals) if w.kind == "min" else max(vals))


def test_one_scenario_equals_the_plain_tuning():
    """M = 1 (the nominal alone), and the nominal stacked twice (as a TF plant: the same loop, another object):
    the plain tuning within the solver's tolerance."""
    base = Design(plant=ECP)
    plain = tune(TuneSpec(), base)
    key = lambda r: (r.design.wc, r.design.wo, r.design.wr, r.design.b0, r.objective)  # noqa: E731
    assert key(tune(TuneSpec(), base, scenarios=[])) == key(plain)
    same = tune(TuneSpec(), base, scenarios=[ECP])  # a scenario equal to the nominal: left out
    assert same.scenarios == () and key(same) == key(plain)
    num, den = ECP.tf_coefficients()
    twin = TfPlant(num=tuple(num), den=tuple(den))
    assert twin != ECP
    res = tune(TuneSpec(), base, scenarios=[twin])
    assert len(res.scenarios) == 2
    assert res.design.wo == pytest.approx(plain.design.wo, rel=1e-5)
    assert res.design.wr[0] == pytest.approx(plain.design.wr[0], rel=1e-5)
    assert res.objective == pytest.approx(plain.objective, rel=1e-6)


def test_cli_one_scenario_is_the_plain_tuning(tmp_path, capsys):
    f = tmp_path / "u.toml"
    f.write_text(UNC_TOML, encoding="utf-8")
    assert main(["tune", "--no-simulate", "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main(["tune", str(f), "--scenarios", "1", "--check-samples", "0", "--no-simulate", "--json"]) == 0
    one = json.loads(capsys.readouterr().out)
    assert one["scenario_count"] == 1 and one["scenarios"] == [] and "out_of_sample" not in one
    for key in ("wo", "wr"):
        assert np.asarray(one["design"][key]) == pytest.approx(np.asarray(plain["design"][key]), rel=1e-6)


def test_deterministic(small):
    """The same scenarios give the same design bit for bit, with the kept NLPs dropped in between."""
    unc, base, _, res = small
    nlp_module.build_nlp.cache_clear()
    again = tune(TuneSpec(), base, scenarios=unc.plants(0, 2))
    assert (again.design.wo, again.design.wr) == (res.design.wo, res.design.wr)
    assert again.objective == res.objective


def test_bad_scenarios_are_refused():
    base = Design(plant=ECP)
    with pytest.raises(ValueError, match=r"scenarios\[0\].*relative degree"):
        tune(TuneSpec(), base, scenarios=[TfPlant(num=(1.0, 0.0), den=(1.0, 1.0, 0.0))])


def test_cli_scenarios_and_out_of_sample_counts(tmp_path, capsys):
    """``--scenarios 3 --check-samples 12``: three verified scenarios; the pass rates recounted draw by draw on
    the fresh draw (seed + 1, draws 0 … 11) by constraint_values, and the same for nominal and scenario tuning."""
    f = tmp_path / "u.toml"
    f.write_text(UNC_TOML, encoding="utf-8")
    assert main(["tune", str(f), "--scenarios", "3", "--check-samples", "12", "--no-simulate", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["scenario_count"] == 3 and len(doc["scenarios"]) == 3
    assert all(s["meets_spec"] for s in doc["scenarios"])
    oos = doc["out_of_sample"]
    assert oos["seed"] == 2 and oos["draws"] == [0, 11] and oos["samples"] == 12
    unc = fresh_uncertainty(Uncertainty.from_table(SPREAD, ECP))
    spec = resolve_spec(TuneSpec(), ECP, Design(plant=ECP))
    nom = oos["nominal_design"]
    designs = {"nominal": Design(plant=ECP, wc=nom["wc"], wo=nom["wo"], wr=tuple(nom["wr"]), b0=nom["b0"]),
               "scenario": Design(plant=ECP, wc=doc["design"]["wc"], wo=doc["design"]["wo"],
                                  wr=tuple(doc["design"]["wr"]), b0=doc["design"]["b0"])}
    for rate in oos["rates"]:
        d = designs[rate["label"]]
        passed = 0
        for i in range(12):
            ds = d.replace(plant=unc.plant(i))
            passed += all(c.holds for c in constraint_values(ds, spec)) and independent_disk_margin(ds, ds.plant)[1]
        assert rate["passed"] == passed
        assert rate["pass_rate"] == pytest.approx(passed / 12)


@pytest.mark.slow
def test_notebook_case_scenario_tuning_beats_the_nominal_out_of_sample():
    """The issue's case: 16 scenarios (the nominal and draws 0 … 14 of ±20 %, J1 ±25 %), every scenario verified,
    and on 1000 fresh draws the scenario tuning's pass rate is at least the nominal tuning's (measured: 29 % and
    93 % on draws 0 … 999 of seed 2)."""
    unc = Uncertainty.from_table(SPREAD, ECP)
    base = Design(plant=ECP)
    plain = tune(TuneSpec(), base)
    res = tune(TuneSpec(), base, scenarios=unc.plants(0, 15))
    assert len(res.scenarios) == 16 and all(s.holds for s in res.scenarios)
    for s in res.scenarios[::5]:
        dm, stable = independent_disk_margin(res.design, s.plant)
        assert stable and dm >= 0.45 * (1 - 1e-4)
    oos = out_of_sample({"nominal": plain.design, "scenario": res.design}, res.spec, unc, 1000)
    nominal, scenario = oos.rate("nominal"), oos.rate("scenario")
    assert scenario.rate >= nominal.rate
    assert scenario.rate > 0.9 and nominal.rate < 0.6


@pytest.mark.slow
def test_too_wide_a_spread_is_reported_infeasible():
    """±60 % on J1 (b0 off by up to a factor 2.5) with a disk margin of 0.6: no design meets it on every scenario;
    the report names the scenario set."""
    unc = Uncertainty.from_table({"seed": 5, "inertias[1]": {"relative": 0.6}}, ECP)
    with pytest.raises(InfeasibleSpec, match="scenario plants"):
        tune(TuneSpec(min_disk_margin=0.6), Design(plant=ECP), scenarios=unc.plants(0, 5))
