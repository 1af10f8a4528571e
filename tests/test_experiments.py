"""Exp1–Exp4 scenarios and the Fig. 15 comparison in simulation."""

import numpy as np
import pytest
from eadrc.analysis.experiments import EXP3_LOAD, EXPERIMENTS, run_experiment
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
