"""Margins of a measured plant (kind "frd") against the model it was sampled from, and the Nyquist verdict.

The measured response is made here by sampling a model densely (2000 log-spaced points); its margins come from
the interpolated response and the verdict from the Nyquist count, so they are checked against the model's
margins and closed-loop eigenvalues (another path). Tolerances follow from the interpolation: log|G| and the
phase are linear in log ω between points 0.2 % apart, an error of ~(Δ ln ω)²/8 × the curvature, well below
0.05 dB and 0.2 deg away from the lightly damped modes, which the test designs keep away from the crossings.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from eadrc.analysis.frequency import (
    NoteWarning,
    closed_loop_maps,
    closed_loop_poles,
    describe,
    loop_response,
    margins,
    nyquist_count,
)
from eadrc.design import InputError, Plant, as_design
from eadrc.design.plants import FrdPlant, TfPlant

from eadrc.cli import main


def frd_of(plant, lo: float, hi: float, n: int = 2000, **over) -> FrdPlant:
    """The response of a model plant on ``n`` log points in [lo, hi], phase wrapped (as a sweep would give it)."""
    w = np.geomspace(lo, hi, n)
    g = plant.frequency_response(w)
    kw = dict(relative_degree=plant.relative_degree, integrators=plant.integrators,
              unstable_poles=plant.unstable_poles)
    kw.update(over)
    return FrdPlant(w=tuple(w), mag=tuple(np.abs(g)), phase_deg=tuple(np.degrees(np.angle(g))), **kw)


ECP = Plant().linear()
ECP_FRD = frd_of(ECP, 0.05, 2e4)
# an open-loop unstable plant (poles 2.36 and -42.4 rad/s), rel. degree 2, no integrator
UNSTABLE = TfPlant(num=(2500.0,), den=(1.0, 40.0, -100.0))
# a plant of order 3 with an integrator and a lightly damped pair (rel. degree 2): poles 0, -2 +- 39.9j
TF3 = TfPlant(num=(800.0, 8000.0), den=(1.0, 4.0, 1600.0, 0.0))


def _pair(model_design, frd_plant):
    return model_design, model_design.replace(plant=frd_plant, b0=model_design.b0)


CASES = [
    ("ecp-reso", as_design("reso"), ECP_FRD),
    ("ecp-gpio", as_design("gpio", wc=10, wo=160), ECP_FRD),
    ("ecp-reso-32", as_design("reso", wc=20, wo=320, wr=(32.0,)), ECP_FRD),
    ("tf3", as_design("reso", wc=5, wo=100, wr=(10.0,), plant=TF3), frd_of(TF3, 0.01, 3e4)),
    ("unstable-plant", as_design("reso", wc=10, wo=200, wr=(8.0,), plant=UNSTABLE), frd_of(UNSTABLE, 0.01, 3e4)),
]


@pytest.mark.parametrize("ts", [None, 1e-3], ids=["continuous", "1ms"])
@pytest.mark.parametrize("name,design,frd", CASES, ids=[c[0] for c in CASES])
def test_frd_margins_equal_the_model_margins(name, design, frd, ts):
    model, meas = _pair(design, frd)
    r0, r1 = margins(model, ts=ts), margins(meas, ts=ts)
    assert r0.method == "model" and r1.method == "frd"
    assert r0.stable and r1.stable and r1.unstable_count == 0
    # the sampled loop of a measurement neglects the aliasing of the plant above pi/Ts: ~(w/ws)^2 at the crossings
    gm_tol, pm_tol = (0.05, 0.2)
    assert r1.pm_deg == pytest.approx(r0.pm_deg, abs=pm_tol)
    assert r1.w_gc == pytest.approx(r0.w_gc, rel=2e-3)
    assert r1.gm_upper_db == pytest.approx(r0.gm_upper_db, abs=gm_tol)
    if math.isfinite(r0.gm_lower_db):
        assert r1.gm_lower_db == pytest.approx(r0.gm_lower_db, abs=gm_tol)
    assert r1.disk_margin == pytest.approx(r0.disk_margin, rel=2e-3)
    assert r1.delay_margin_s == pytest.approx(r0.delay_margin_s, rel=5e-3)
    # every crossing of the model within the band is found on the measurement
    band = (frd.w[0], frd.w[-1] if ts is None else min(frd.w[-1], math.pi / ts))
    mine = [c for c in r0.crossings if band[0] < c.omega < band[1]]
    assert [c.kind for c in r1.crossings] == [c.kind for c in mine]
    np.testing.assert_allclose([c.omega for c in r1.crossings], [c.omega for c in mine], rtol=2e-3)
    assert "interpolated" in describe(r1.note) and r0.note is None
    row = r1.to_dict()
    assert row["method"] == "frd" and row["note"] == describe(r1.note) and row["unstable_count"] == 0


@pytest.mark.parametrize("ts", [None, 1e-3], ids=["continuous", "1ms"])
def test_nyquist_count_of_a_model_equals_the_eigenvalues(ts):
    """The count by the frequency response (indentations at s = 0, ±jω_r) against the closed-loop eigenvalues."""
    designs = [as_design("reso"), as_design("gpio", wc=10, wo=5), as_design("reso", wc=10, wo=8, wr=(16.0,)),
               as_design("gpio", wc=20, wo=480), as_design("reso", wc=10, wo=200, wr=(8.0,), plant=UNSTABLE),
               as_design("reso", wc=5, wo=100, wr=(10.0,), plant=TF3), as_design("gpio", wc=40, wo=60)]
    seen = set()
    for d in designs:
        p = closed_loop_poles(d, ts=ts)
        n_eig = int(np.sum(np.abs(p) >= 1)) if ts is not None else int(np.sum(p.real >= 0))
        c = nyquist_count(d, ts=ts)
        assert c.unstable == n_eig, (d.observer.name, d.wc, d.wo, d.wr)
        assert c.residual < 1e-3
        seen.add(n_eig)
    assert 0 in seen and len(seen) >= 2  # stable and unstable loops both checked


def test_unstable_loop_counted_from_the_measurement():
    d_model = as_design("gpio", wc=10, wo=5)
    _, d = _pair(d_model, ECP_FRD)
    n_eig = int(np.sum(closed_loop_poles(d_model).real >= 0))
    r = margins(d)
    assert n_eig == 2 and not r.stable and r.unstable_count == n_eig
    assert r.pm_deg is None and r.crossings == () and r.unstable_poles == ()
    assert r.to_dict()["unstable_count"] == 2


def test_wrong_declared_unstable_poles_change_the_verdict():
    d_model = as_design("reso", wc=10, wo=200, wr=(8.0,), plant=UNSTABLE)
    good = frd_of(UNSTABLE, 0.01, 3e4)
    assert good.unstable_poles == 1
    assert margins(d_model.replace(plant=good, b0=d_model.b0)).stable
    # declared stable: the same response then has a count of -1 (impossible): no verdict, said in the note
    r0 = margins(d_model.replace(plant=good.replace(unstable_poles=0), b0=d_model.b0))
    assert not r0.stable and "negative" in describe(r0.note)
    assert NoteWarning.NEGATIVE_COUNT in r0.note.warnings and r0.note.count == -1
    # declared two unstable poles: one closed-loop pole counted unstable
    r2 = margins(d_model.replace(plant=good.replace(unstable_poles=2), b0=d_model.b0))
    assert not r2.stable and r2.unstable_count == 1
    # a stable loop around the ECP 205a declared with an unstable pole: counted unstable
    _, d = _pair(as_design("reso"), ECP_FRD.replace(unstable_poles=1))
    r = margins(d)
    assert not r.stable and r.unstable_count == 1


def test_wrong_declared_integrators_are_refused():
    _, d = _pair(as_design("reso"), ECP_FRD.replace(integrators=0))
    with pytest.raises(InputError, match="integrators = 0"):
        margins(d)
    _, d = _pair(as_design("reso"), ECP_FRD.replace(integrators=2))
    with pytest.raises(InputError, match="integrators = 2"):
        margins(d)


def test_band_must_reach_beyond_the_crossover():
    short = frd_of(ECP, 0.05, 100.0)  # the gain crossover is at 153 rad/s
    _, d = _pair(as_design("reso"), short)
    with pytest.raises(InputError, match="top of the measured band"):
        margins(d)
    late = frd_of(ECP, 200.0, 2e4)  # starts above the crossover
    _, d = _pair(as_design("gpio", wc=10, wo=160), late)
    with pytest.raises(InputError, match="bottom of the (measured )?band"):
        margins(d)
    _, d = _pair(as_design("reso"), frd_of(ECP, 20.0, 2e4))  # wr = 15.3 rad/s below the band
    with pytest.raises(InputError, match="outside the measured band"):
        margins(d)
    # close to 0 dB at the top edge: computed, with a warning in the note
    edge = frd_of(ECP, 0.05, 250.0)  # |W| = -4.5 dB there
    _, d = _pair(as_design("reso"), edge)
    r = margins(d)
    assert r.stable and "WARNING" in describe(r.note) and "top of the band" in describe(r.note)
    assert r.note.warnings == (NoteWarning.HIGH_EDGE,)


def test_sampled_frd_above_the_nyquist_frequency_is_cut_and_refused_when_empty():
    _, d = _pair(as_design("reso"), ECP_FRD)
    r = margins(d, ts=1e-3)
    assert "3142" in describe(r.note) and "aliasing" in describe(r.note)
    with pytest.raises(InputError, match="Nyquist"):
        margins(d.replace(plant=frd_of(ECP, 2000.0, 2e4), b0=d.b0), ts=1e-2)


def test_frd_responses_and_what_needs_a_model():
    model, d = _pair(as_design("reso"), ECP_FRD)
    w = np.array([1.0, 10.0, 40.0, 100.0, 1000.0])  # away from the antiresonance at 26 rad/s
    np.testing.assert_allclose(loop_response(d, w), loop_response(model, w), rtol=1e-5)
    m0, m1 = closed_loop_maps(model, w), closed_loop_maps(d, w)
    for key in ("S", "T", "Gd", "Gn", "Gp", "Gc"):
        np.testing.assert_allclose(getattr(m1, key), getattr(m0, key), rtol=1e-5)
    with pytest.raises(InputError, match="outside the measured band"):
        loop_response(d, [1e-3])
    with pytest.raises(InputError, match="needs a plant model"):
        closed_loop_poles(d)


def test_loop_response_of_a_measured_plant_evaluates_its_maps_once(monkeypatch):
    import eadrc.analysis.frequency.maps as F

    _, d = _pair(as_design("reso"), ECP_FRD)
    calls = []
    real = F.measured_maps
    monkeypatch.setattr(F, "measured_maps", lambda *a, **k: calls.append(a) or real(*a, **k))
    w = np.array([1.0, 10.0, 100.0])
    h = loop_response(d, w)
    assert len(calls) == 1
    gp, gc = real(d, d.plant, w, None, "zoh")
    np.testing.assert_array_equal(h, gp * gc)


def _write_frd(tmp_path, plant, **table) -> str:
    w = np.geomspace(0.05, 2e4, 2000)
    g = plant.frequency_response(w)
    lines = ["w,mag,phase_deg"] + [f"{float(a)!r},{float(abs(b))!r},{math.degrees(float(np.angle(b)))!r}"
                                   for a, b in zip(w, g, strict=True)]
    (tmp_path / "sweep.csv").write_text("\n".join(lines) + "\n")
    body = "".join(f"{k} = {v}\n" for k, v in table.items())
    (tmp_path / "p.toml").write_text('[plant]\nkind = "frd"\nfile = "sweep.csv"\nrelative_degree = 2\n' + body)
    return str(tmp_path / "p.toml")


def test_cli_margins_of_a_measured_plant(tmp_path, capsys):
    import json

    path = _write_frd(tmp_path, ECP, integrators=1)
    args = ["margins", "--plant", path, "--wc", "8", "--wo", "150", "--wr", "15.33", "--b0", "270.27"]
    assert main([*args, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    row = doc["rows"][0]
    ref = margins(as_design("reso", wc=8, wo=150, wr=(15.33,), b0=270.27))
    assert row["method"] == "frd" and row["stable"] is True and "interpolated" in row["note"]
    assert row["pm_deg"] == pytest.approx(ref.pm_deg, abs=0.2)
    assert row["gm_upper_db"] == pytest.approx(ref.gm_upper_db, abs=0.05)
    assert doc["plant"]["kind"] == "frd" and doc["plant"]["file"] == "sweep.csv"
    assert main(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[1].endswith("yes*")
    assert any(line.startswith("plant: frd sweep.csv: 2000 points") for line in out)
    assert any(line.startswith("* measured response (2000 points") for line in out)
    # b0 is required: a measurement has no model
    assert main(["margins", "--plant", path, "--wc", "8", "--wo", "150", "--wr", "15.33"]) == 2
    assert "b0" in capsys.readouterr().err
