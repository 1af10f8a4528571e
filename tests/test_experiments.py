"""Exp1–Exp4 scenarios and the Fig. 15 comparison in simulation."""

import json
from pathlib import Path

import numpy as np
import pytest
from eadrc.analysis.time.experiments import EXP3_LOAD, EXPERIMENTS, ExperimentSetup, run_experiment
from eadrc.design import Plant


@pytest.fixture(scope="module")
def exp4():
    return run_experiment("exp4", duration=10.0)


def test_exp4_runs_and_bandwidths(exp4):
    wo = [(r.design.observer.name, round(r.design.wo)) for r in exp4.runs]
    assert wo == [("gpio", 99), ("gpio", 150), ("gpio", 200), ("reso", 99), ("reso", 150), ("reso", 200)]


def test_exp4_fig15_claim_in_simulation(exp4):
    """Fig. 15: RESO moderate beats GPIO aggressive in tracking error (steady state) with no more control
    effort; RESO conservative beats GPIO moderate and aggressive in steady-state tracking."""
    m = {r.label.split(" (")[0]: r.result.metrics for r in exp4.runs}
    assert m["reso moderate"].rms_error_ss < 0.5 * m["gpio aggressive"].rms_error_ss
    assert m["reso moderate"].control_noise_rms < m["gpio aggressive"].control_noise_rms
    assert m["reso moderate"].energy < 1.05 * m["gpio aggressive"].energy
    assert m["reso conservative"].rms_error_ss < m["gpio moderate"].rms_error_ss
    assert m["reso conservative"].rms_error_ss < m["gpio aggressive"].rms_error_ss
    # larger ω_o: better tracking, more control noise, for both observers
    for obs in ("gpio", "reso"):
        ss = [m[f"{obs} {k}"].rms_error_ss for k in ("conservative", "moderate", "aggressive")]
        nz = [m[f"{obs} {k}"].control_noise_rms for k in ("conservative", "moderate", "aggressive")]
        assert ss[0] > ss[1] > ss[2] and nz[0] < nz[1] < nz[2]


def test_fig15_claim_also_against_gpio_with_the_naive_law(exp4):
    """On a harmonic reference GPIO tracks better with the continuous (naive) law than with the Francis
    feedforward; RESO (Francis) still beats it."""
    naive = run_experiment("exp4", duration=10.0, law="naive")
    g = {r.label.split(" (")[0]: r.result.metrics for r in naive.runs if r.design.observer.name == "gpio"}
    m = {r.label.split(" (")[0]: r.result.metrics for r in exp4.runs}
    assert g["gpio aggressive"].rms_error_ss < m["gpio aggressive"].rms_error_ss
    assert m["reso moderate"].rms_error_ss < 0.5 * g["gpio aggressive"].rms_error_ss
    assert m["reso conservative"].rms_error_ss < g["gpio moderate"].rms_error_ss
    assert m["reso moderate"].control_noise_rms < g["gpio aggressive"].control_noise_rms
    assert m["reso moderate"].energy < g["gpio aggressive"].energy


def test_exp2_variations():
    out = run_experiment("exp2", duration=3.0)
    labels = [r.label for r in out.runs]
    assert labels == ["reso nominal", "reso wr 90%", "reso wr 110%", "reso b0 75%", "reso b0 125%"]
    b = Plant().b
    assert [r.design.b0 / b for r in out.runs] == pytest.approx([1, 1, 1, 0.75, 1.25])
    assert out.runs[1].design.wr[0] == pytest.approx(0.9 * 2 * np.pi * 2.44)
    gp = run_experiment("exp2", observer="gpio", duration=1.0)
    assert [r.label for r in gp.runs] == ["gpio nominal", "gpio b0 75%", "gpio b0 125%"]


def test_exp3_bottom_load_hurts_most():
    out = run_experiment("exp3", duration=6.0)
    by = {r.label: r for r in out.runs}
    assert by["reso load bottom"].loads[0].disc == 1
    peak = {k: np.max(np.abs(r.result.e[(r.result.t >= 1.5) & (r.result.t < 2.0)])) for k, r in by.items()}
    # the load steps in at 1.5 s: the bottom (driven) disc sees the largest error peak
    assert peak["reso load bottom"] > peak["reso load middle"] > peak["reso no load"]
    assert peak["reso load bottom"] > peak["reso load top"]
    # … and every load is rejected: 2–4 s after the step the RMS error is back within 25 % of the no-load
    # level and under 15 % of the peak
    late = {k: np.sqrt(np.mean(r.result.e[(r.result.t >= 4.0) & (r.result.t < 6.0)] ** 2)) for k, r in by.items()}
    for k in ("reso load top", "reso load middle", "reso load bottom"):
        assert late[k] < 1.25 * late["reso no load"] and late[k] < 0.15 * peak[k]
    assert float(by["reso load bottom"].loads[0].fn(np.array([5.0]))[0]) == pytest.approx(EXP3_LOAD)


def test_unknown_experiment():
    with pytest.raises(ValueError, match="experiment must be one of exp1"):
        run_experiment("exp5")
    for name in EXPERIMENTS:  # every named scenario builds its designs and runs
        assert run_experiment(name, duration=0.05).runs


# --- the general path ---------------------------------------------------------------------------------------------
DATA = Path(__file__).parent / "data"
BASELINE = json.loads((DATA / "ecp205a_experiments_baseline.json").read_text())
SENSITIVITY = json.loads((DATA / "ecp205a_experiments_sensitivity.json").read_text())
"""Measured by ``tests/bench/sensitivity_experiments.py --store``: the largest relative change of each metric of
each experiment when one input (wo, J1, J2 or the Coulomb torque of disc 1) is perturbed by 1e-15 relative, over
14 perturbations and every run. Measured (20 s, seed 0): exp1 and exp2 move by at most 1.0e-8 and 1.2e-8
(``max_error_ss``; ``est_error_rms`` 1.1e-9 and 2.2e-9, the rest below 4e-10); exp3 and exp4 by up to 1.5e-2 and
1.2e-2 (``control_noise_rms``, ``est_error_rms``, ``disturbance_error_rms``, exp3's ``max_error_ss``; ``iae``
3e-4, ``control_rms`` and ``energy`` below 2e-5, ``max_error`` below 1e-9): in those runs one sample of the
perturbed run lands on the other side of an encoder step, and the rest of the run is another realisation of the
quantisation and the friction's stick-slip. (The design's arrays computed under the Prescott and Haswell kernels
differ by 8e-20 of their largest entry: a 1e-15 perturbation of wo is larger than what a kernel changes.)"""

SIM_FACTOR = 10.0
"""Tolerance = SIM_FACTOR x the measured sensitivity of the metric in its experiment: the perturbations sample
which encoder steps flip, and a flip elsewhere in the run may move a metric more than the 14 measured did. The
recorded baseline (made by an earlier version of the simulator, a larger change than a BLAS kernel's) differs
from today's run by up to 5x the measured sensitivity (exp3 ``iae`` 1.5e-3 against 3.0e-4; ``max_error_ss``
4.4e-2 against 1.5e-2; exp1 ``max_error_ss`` 1.8e-8 against 1.0e-8): the factor keeps 2x above that."""
SIM_FLOOR = 1e-9
"""Least tolerance (a metric the perturbations did not move): what the linear algebra promises."""

NOT_RESOLVED = {"exp3": {"control_noise_rms", "disturbance_error_rms", "est_error_rms", "max_error_ss"}}
"""Metrics whose runs differ by less than twice their tolerance: a last-bit difference moves them as much as
the load's position does (exp3's noise metrics and the steady-state error peak, 0.5-15 % apart between load
positions, move by up to 1.5 % under a 1e-15 perturbation). The comparison still bounds them."""


def sim_rel(name: str, metric: str) -> float:
    """Relative tolerance of ``metric`` of experiment ``name`` against the recorded baseline (see SIM_FACTOR)."""
    return max(SIM_FACTOR * SENSITIVITY["relative_change"][name][metric], SIM_FLOOR)


@pytest.mark.parametrize("name", ["exp1", "exp2", "exp3", "exp4"])
def test_ecp205a_experiments_equal_the_baseline(name):
    """The ECP 205a through the general simulator: every Exp1–Exp4 metric equals the recorded ``eadrc simulate
    --experiment expK --json`` (20 s, seed 0) to its tolerance (:func:`sim_rel`, from the measured sensitivity),
    run labels and designs (1e-12 relative) included."""
    out = run_experiment(name).to_dict()
    base = BASELINE[name]["runs"]
    assert [r["label"] for r in out["runs"]] == [r["label"] for r in base]
    for mine, ref in zip(out["runs"], base, strict=True):
        for key in ("wc", "wo", "wr", "b0"):
            if ref[key] is None:
                assert mine[key] is None
            else:
                assert mine[key] == pytest.approx(ref[key], rel=1e-12, abs=0), (ref["label"], key)
        for key, v in ref["metrics"].items():
            if v is None:
                assert mine["metrics"][key] is None
            else:
                rel = sim_rel(name, key)
                assert mine["metrics"][key] == pytest.approx(v, rel=rel, abs=0), (ref["label"], key, rel)


@pytest.mark.parametrize("name", ["exp1", "exp2", "exp3", "exp4"])
def test_the_baseline_tolerances_tell_the_runs_apart(name):
    """Each metric's tolerance is less than half the largest relative difference between two runs of the
    experiment (exp1, a single run: between the runs of exp2, which holds its design), so the comparison can tell
    them apart; metrics equal in every run (``saturated_fraction`` 0) are compared exactly (``abs=0``), and only
    the metrics of :data:`NOT_RESOLVED` are not resolved."""
    assert set(SENSITIVITY["relative_change"]) == {"exp1", "exp2", "exp3", "exp4"}
    assert SENSITIVITY["eps"] == 1e-15 and len(SENSITIVITY["perturbations"]) == 14
    runs = BASELINE["exp2" if name == "exp1" else name]["runs"]
    unresolved = set()
    for key in runs[0]["metrics"]:
        vals = [r["metrics"][key] for r in runs]
        assert SENSITIVITY["relative_change"][name][key] < 0.05, key  # a last-bit change, not another loop
        if len(set(vals)) == 1:
            assert vals[0] == 0.0, key  # compared exactly
            continue
        largest = max(abs(a - b) / max(abs(a), abs(b)) for a in vals for b in vals if a != b)
        if sim_rel(name, key) >= 0.5 * largest:
            unresolved.add(key)
    assert unresolved == NOT_RESOLVED.get(name, set())


def test_the_sensitivity_of_exp1_is_what_was_measured():
    """Measured again (exp1, 15 runs of 20 s, ~8 s): the stored sensitivity is what the perturbations give to within
    a factor 3 either way (the tolerance's basis is reproducible, not a number written once)."""
    import sys

    sys.path.insert(0, str(Path(__file__).parent / "bench"))
    from sensitivity_experiments import sensitivity

    got, stored = sensitivity("exp1"), SENSITIVITY["relative_change"]["exp1"]
    assert set(got) == set(stored)
    for key, v in stored.items():
        if v == 0.0:
            assert got[key] == 0.0, key
        elif v > 1e-11:  # below that, a metric's change is a few of its own ulp, noise of the noise
            assert v / 3 <= got[key] <= 3 * v, (key, got[key], v)
        else:
            assert got[key] <= max(3 * v, 1e-11), (key, got[key], v)


def test_a_plant_without_defaults_needs_the_values():
    from eadrc.plants import load_plant

    two = load_plant("two-mass")
    with pytest.raises(ValueError, match="wc must be given"):
        run_experiment("exp1", plant=two, duration=0.1)
    with pytest.raises(ValueError, match="wr must be given"):
        run_experiment("exp1", plant=two, wc=10.0, wo=400.0, duration=0.1)
    with pytest.raises(ValueError, match="amplitude must be given"):
        run_experiment("exp1", plant=two, wc=10.0, wo=400.0, wr=6.0, duration=0.1)
    with pytest.raises(ValueError, match="reference_hz must be given"):
        run_experiment("exp1", observer="gpio", plant=two, wc=10.0, wo=400.0, amplitude=1.0, duration=0.1)
    with pytest.raises(ValueError, match="load must be given"):
        run_experiment("exp3", plant=two, wc=10.0, wo=400.0, wr=6.0, amplitude=1.0, duration=0.1)
    with pytest.raises(ValueError, match=r"disc index in \[1, 2\]"):
        run_experiment("exp3", plant=two, wc=10.0, wo=400.0, wr=6.0, amplitude=1.0, load=1.0, load_discs=(3,),
                       duration=0.1)


def test_reference_follows_the_design_wr_and_the_noise_corner_the_reference():
    from eadrc.plants import load_plant

    two = load_plant("two-mass")
    out = run_experiment("exp2", plant=two, wc=10.0, wo=400.0, wr=2 * np.pi * 4.0, amplitude=1.0, duration=1.0)
    st = out.setup
    assert st.reference_hz == pytest.approx(4.0, rel=1e-15) and st.noise_corner_hz == 80.0
    # every run tracks the same reference (the wr mismatch runs too) and b0 follows the plant's 1/J_M = 200
    assert all(np.array_equal(r.result.r, out.runs[0].result.r) for r in out.runs)
    assert [r.design.b0 for r in out.runs] == pytest.approx([200.0, 200.0, 200.0, 150.0, 250.0])
    assert ExperimentSetup is not None and run_experiment("exp1").setup.noise_corner_hz == 50.0
    # the corner's floor is a tenth of the Nyquist frequency: 500 Hz at Ts = 0.1 ms, 20 x 4 Hz = 80 Hz above it
    from eadrc.analysis.time.experiments import experiment_setup

    assert experiment_setup("exp1", two, 2 * np.pi * 4.0, amplitude=1.0, ts=1e-4).noise_corner_hz == 500.0
    assert experiment_setup("exp1", two, 2 * np.pi * 4.0, amplitude=1.0, ts=2e-3).noise_corner_hz == 80.0


def test_exp3_on_a_chain_loads_every_disc_and_on_a_tf_the_input():
    """Two-mass: loads on disc 2 (top) then disc 1 (bottom), 1 N·m at a quarter of the run, both rejected (the
    late error back within 2x of the unloaded run); a TF: one input-disturbance run, whose step shows in u."""
    from eadrc.design import TfPlant

    from eadrc.plants import load_plant

    two = load_plant("two-mass")
    out = run_experiment("exp3", plant=two, wc=10.0, wo=400.0, wr=2 * np.pi, amplitude=1.0, load=1.0, duration=4.0)
    assert [r.label for r in out.runs] == ["reso no load", "reso load top", "reso load bottom"]
    assert [r.loads[0].disc for r in out.runs[1:]] == [2, 1]
    base = out.runs[0].result
    for r in out.runs[1:]:
        s = r.result
        peak = np.max(np.abs(s.e[(s.t >= 1.0) & (s.t < 1.5)]))
        late = np.sqrt(np.mean(s.e[s.t >= 3.0] ** 2))
        assert peak > 1e-4 and late < 0.05 * peak and late < 2 * np.sqrt(np.mean(base.e[base.t >= 3.0] ** 2)) + 1e-7
    tf = TfPlant(num=(2000.0,), den=(1.0, 60.0, 500.0, 0.0), input_unit="V")
    out = run_experiment("exp3", plant=tf, wc=10.0, wo=100.0, wr=np.pi, amplitude=1.0, load=2.0, duration=4.0)
    assert [r.label for r in out.runs] == ["reso no load", "reso load input"]
    assert "input-disturbance" in out.runs[1].loads[0].name and "V" in out.runs[1].loads[0].name
    s0, s1 = out.runs[0].result, out.runs[1].result
    # the controller cancels the input disturbance: u drops by ~2 V after the step
    assert np.mean((s0.u - s1.u)[s1.t >= 3.0]) == pytest.approx(2.0, rel=0.02)


def test_frd_plant_refused_by_the_experiments():
    from eadrc.design import FrdPlant

    w = np.geomspace(1.0, 100.0, 16)
    frd = FrdPlant(w=tuple(w), mag=tuple(1.0 / w**2), phase_deg=(-180.0,) * 16, relative_degree=2)
    with pytest.raises(ValueError, match="simulate needs a plant model"):
        run_experiment("exp1", plant=frd, wc=8.0, wo=150.0, wr=10.0, b0=270.0)
