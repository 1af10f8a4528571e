"""LMI observer gains: region and noise bound hold, the poles reproduce the gains, comparison with placement."""

import math

import control
import numpy as np
import pytest
from eadrc.analysis.robust.lmi import compare_observers, lmi_observer, noise_to_estimate_hinf
from eadrc.design import Design


@pytest.fixture(scope="module")
def res():
    return lmi_observer(Design(), decay=0.5, radius=3.0)


def test_poles_in_region(res):
    wo = 150.0
    assert np.all(res.poles.real <= -0.5 * wo * (1 - 1e-6))
    assert np.all(np.abs(res.poles) <= 3.0 * wo * (1 + 1e-6))


def test_design_from_poles_reproduces_gains(res):
    np.testing.assert_allclose(res.design.observer_gains, res.gains, rtol=1e-9)


def test_hinf_bound_holds_and_norm_matches_python_control(res):
    assert res.gamma <= res.gamma_bound * (1 + 1e-6)
    d = Design()
    H = d.A - np.outer(res.gains, d.C)
    e = control.ss(H, -res.gains.reshape(-1, 1), np.eye(5)[[d.observer.disturbance_index]], [[0.0]])
    w = np.logspace(0, 5, 20000)
    peak = float(np.max(np.abs(np.ravel(e(1j * w)))))
    assert res.gamma == pytest.approx(peak, rel=1e-3)


def test_lmi_beats_pole_placement_on_noise(res):
    assert res.gamma < res.gamma_pole_placement
    assert res.gamma_pole_placement == pytest.approx(noise_to_estimate_hinf(Design()), rel=1e-12)
    rows = {r.label: r for r in compare_observers({"lmi": res.design, "placement": Design()})}
    assert rows["lmi"].noise_rms < rows["placement"].noise_rms
    # the price: the internal model stays, but tracking near ω_ref and the disk margin are worse
    assert rows["lmi"].s_ref > rows["placement"].s_ref
    assert rows["lmi"].disk_margin < rows["placement"].disk_margin


@pytest.mark.parametrize("kw,word", [({"decay": 0.0}, "decay"), ({"radius": 0.4}, "radius"),
                                     ({"decay": math.nan}, "decay")])
def test_bad_region(kw, word):
    with pytest.raises(ValueError, match=word):
        lmi_observer(**kw)
