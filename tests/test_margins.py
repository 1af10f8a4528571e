"""Margins of W = Gc·Gp: every margin confirmed by an independent closed-loop check.

Independent checks used here (none reuses the crossing finder):

* gain margins: eigenvalues of the closed loop around k·W for k = 10^((GM ± 0.1 dB)/20);
* phase margin: eigenvalues of the closed loop around the *complex* constant e^{−jφ}·W. A root can reach the
  imaginary axis (unit circle) only where 1 + e^{−jφ}W = 0, i.e. at a gain crossing rotated onto −1, so the loop
  stays stable for |φ| < |PM| and loses stability just beyond the PM, on the side of its sign (Padé-free);
* delay margin (sampled loop): an exact integer delay z^{−d} appended to the loop, d just below / above;
* crossings: against python-control's ``stability_margins(returnall=True)`` (polynomial method);
* disk margin: against python-control's ``disk_margins`` on a dense grid, and a closed loop with the
  guaranteed gain / phase variation just inside the disk.
"""

import math

import control
import numpy as np
import pytest
from eadrc.analysis.frequency import (
    ROW_KEYS,
    closed_loop_maps,
    closed_loop_poles,
    is_stable,
    loop,
    loop_response,
    margins,
)
from eadrc.design import Plant, as_design
from eadrc.design.plants import Chain, TfPlant

from eadrc.paper import paper_grid

GRID = paper_grid(10) + paper_grid(20)
IDS = [f"{d.observer.name}-wc{d.wc:g}-wo{d.wo:g}-wr{','.join(f'{w:g}' for w in d.wr)}" for d in GRID]
SAMPLED = [(as_design("reso", wc=8, wo=150), 1e-3), (as_design("gpio", wc=10, wo=160), 1e-3),
           (as_design("reso", wc=20, wo=480, wr=(32.0,)), 2e-3)]


@pytest.fixture(scope="module")
def results():
    return [margins(d) for d in GRID]


def _stable(design, ts, gain):
    return is_stable(closed_loop_poles(design, ts=ts, gain=gain), ts)


def _n_unstable(design, ts, gain):
    p = closed_loop_poles(design, ts=ts, gain=gain)
    return int(np.sum(np.abs(p) >= 1)) if ts is not None else int(np.sum(p.real >= 0))


@pytest.mark.parametrize("i", range(len(GRID)), ids=IDS)
def test_gain_margins_bracket_the_stability_change(results, i):
    d, r = GRID[i], results[i]
    assert r.stable and _stable(d, None, 1.0)
    assert r.gm_upper_db is not None and math.isfinite(r.gm_upper_db) and r.gm_upper_db > 0
    assert r.gm_lower_db is not None and math.isfinite(r.gm_lower_db) and r.gm_lower_db < 0
    # the exact stable range of a real gain change: stable just inside, unstable just outside
    lo, hi = r.gain_interval_db
    assert _stable(d, None, 10 ** ((hi - 0.1) / 20)) and not _stable(d, None, 10 ** ((hi + 0.1) / 20))
    assert _stable(d, None, 10 ** ((lo + 0.1) / 20)) and not _stable(d, None, 10 ** ((lo - 0.1) / 20))
    # every phase crossing (so also +GM and −GM of the definitions) is where the closed loop changes: the number
    # of unstable closed-loop poles differs on the two sides of k = 10^(GM/20)
    vals = sorted(c.value for c in r.crossings if c.kind == "phase")
    for v in vals:
        if min((abs(v - u) for u in vals if u != v), default=1.0) < 0.25:
            continue  # two crossings within the ±0.1 dB bracket
        assert _n_unstable(d, None, 10 ** ((v - 0.1) / 20)) != _n_unstable(d, None, 10 ** ((v + 0.1) / 20)), v
    assert r.gm_upper_db in vals and r.gm_lower_db in vals
    assert r.gm_upper_db == hi  # on this grid the first crossing above ω_gc is always the nearest one


@pytest.mark.parametrize("i", range(len(GRID)), ids=IDS)
def test_phase_margin_by_complex_rotation(results, i):
    d, r = GRID[i], results[i]
    pm = r.pm_deg
    assert 0 < abs(pm) < 180
    sgn = math.copysign(1.0, pm)
    inside = math.radians(abs(pm) - 0.1)
    assert _stable(d, None, np.exp(-1j * inside)) and _stable(d, None, np.exp(1j * inside))
    assert not _stable(d, None, np.exp(-1j * sgn * math.radians(abs(pm) + 0.1)))
    # the gain crossing with the smallest |PM| is the one that reaches −1: W(jω_gc)·e^{−jPM} = −1
    w = loop_response(d, [r.w_gc])[0] * np.exp(-1j * math.radians(pm))
    assert abs(w + 1) < 1e-9


@pytest.mark.parametrize("design,ts", SAMPLED, ids=["reso-1ms", "gpio-1ms", "reso-2ms"])
def test_sampled_margins_confirmed_by_closed_loop(design, ts):
    r = margins(design, ts=ts)
    assert r.stable and r.ts == ts
    assert all(abs(p) < 1 for p in r.closed_loop_poles)
    (lo, up), pm = r.gain_interval_db, r.pm_deg
    assert _stable(design, ts, 10 ** ((up - 0.1) / 20)) and not _stable(design, ts, 10 ** ((up + 0.1) / 20))
    assert _stable(design, ts, 10 ** ((lo + 0.1) / 20)) and not _stable(design, ts, 10 ** ((lo - 0.1) / 20))
    sgn = math.copysign(1.0, pm)
    assert _stable(design, ts, np.exp(-1j * sgn * math.radians(abs(pm) - 0.1)))
    assert not _stable(design, ts, np.exp(-1j * sgn * math.radians(abs(pm) + 0.1)))
    # sampling costs margin against the continuous loop, but not much at these rates
    rc = margins(design)
    assert r.pm_deg < rc.pm_deg and rc.pm_deg - r.pm_deg < (2.5 if ts <= 1e-3 else 8.0)
    assert r.gm_upper_db < rc.gm_upper_db


def _stable_with_delay(design, ts, d_samples):
    """Closed loop of W·z^{-d} (exact integer delay, a shift register after the controller)."""
    L = loop(design, ts=ts)
    W = L.W
    if d_samples:
        A = np.diag(np.ones(d_samples - 1), -1)
        B = np.zeros((d_samples, 1))
        B[0, 0] = 1.0
        C = np.zeros((1, d_samples))
        C[0, -1] = 1.0
        W = control.series(control.ss(A, B, C, 0.0, ts), W)
    A = W.A - W.B @ W.C / (1.0 + W.D[0, 0])
    return bool(np.all(np.abs(np.linalg.eigvals(A)) < 1))


def test_delay_margin_by_exact_sample_delays():
    design, ts = as_design("reso", wc=8, wo=150), 2.4e-4
    r = margins(design, ts=ts)
    n = r.delay_margin_s / ts
    assert 1.2 < n and abs(n - round(n)) > 0.1, n  # the check needs a delay margin away from an integer
    assert _stable_with_delay(design, ts, math.floor(n))
    assert not _stable_with_delay(design, ts, math.ceil(n))


def test_crossings_agree_with_python_control(results):
    for d, r in zip(GRID[:8], results[:8], strict=True):
        gm, pm, _, wpc, wgc, _ = control.stability_margins(control.ss2tf(loop(d).W), returnall=True)
        # beyond 1e4 rad/s: python-control's polynomial round-off; at ω_r: the phase jump through the jω-axis
        # pole (|W| = ∞ there), which python-control lists and which is not a crossing of the Nyquist curve
        ref_p = sorted(w for w in wpc if 1e-2 < w < 1e4 and all(abs(w - x) > 1e-6 * x for x in d.wr))
        ref_g = sorted(w for w in wgc if 1e-2 < w < 1e4)
        mine_p = [c.omega for c in r.crossings if c.kind == "phase"]
        mine_g = [c.omega for c in r.crossings if c.kind == "gain"]
        np.testing.assert_allclose(mine_p, ref_p, rtol=1e-6)
        np.testing.assert_allclose(mine_g, ref_g, rtol=1e-6)
        gm_ref = {round(w, 3): 20 * math.log10(g) for w, g in zip(wpc, gm, strict=True)}
        for c in r.crossings:
            if c.kind == "phase":
                assert c.value == pytest.approx(gm_ref[round(c.omega, 3)], abs=1e-6)
        assert r.pm_deg == pytest.approx(min(pm, key=abs), abs=1e-6)


def test_factored_response_matches_state_space():
    d = as_design("reso", wc=8, wo=150)
    w = np.array([0.7, 3.3, 27.0, 60.0, 200.0, 1000.0, 2500.0])
    for ts, tol in ((None, 1e-8), (1e-3, 1e-5)):
        L = loop(d, ts=ts)
        x = 1j * w if ts is None else np.exp(1j * w * ts)
        ref = np.array([complex(L.W(xx)) for xx in x])
        np.testing.assert_allclose(loop_response(d, w, ts=ts), ref, rtol=tol)
        m = closed_loop_maps(d, w, ts=ts)
        np.testing.assert_allclose(m.S + m.T, 1.0, atol=1e-12)
        np.testing.assert_allclose(m.Gd, np.array([complex(L.Gd(xx)) for xx in x]), rtol=10 * tol)
        np.testing.assert_allclose(m.Gn, np.array([complex(L.Gn(xx)) for xx in x]), rtol=10 * tol)
        np.testing.assert_allclose(m.Ge, np.array([complex(L.S(xx)) for xx in x]), rtol=10 * tol)


def test_closed_loop_poles_match_loop_sensitivity_and_paper_claims():
    d = as_design("reso", wc=8, wo=150)
    r = margins(d)
    ref = np.sort_complex(control.poles(loop(d).S))  # feedback realisation: 11 states, no cancellation
    mine = np.sort_complex(np.array(r.closed_loop_poles))
    assert mine.size == 11 and ref.size == 11
    np.testing.assert_allclose(mine, ref, rtol=1e-6, atol=1e-6)
    # the resonant internal model: |S(jω_r)| ~ 0 (RESO cancels the reference at ω_r exactly)
    assert abs(closed_loop_maps(d, [d.wr[0]]).S[0]) < 1e-12
    # the lightly damped closed-loop poles near the antiresonances (decay ~0.57 1/s)
    assert -0.7 < max(p.real for p in r.closed_loop_poles) < -0.4


def test_disk_margin_against_python_control_and_closed_loop(results):
    for d, r in list(zip(GRID, results, strict=True))[::8]:
        omega = np.unique(np.concatenate([np.geomspace(1e-2, 1e4, 8000),
                                          r.disk_omega * (1 + np.linspace(-1e-3, 1e-3, 201))]))
        dm, _, dpm = control.disk_margins(loop(d).W, omega, skew=0.0)
        assert r.disk_margin <= dm * (1 + 1e-9) and r.disk_margin == pytest.approx(dm, rel=1e-4)
        assert r.disk_phase_deg == pytest.approx(dpm, rel=1e-4)
        lo, hi = r.disk_gain_interval_db
        assert _stable(d, None, 10 ** (0.99 * hi / 20)) and _stable(d, None, 10 ** (0.99 * lo / 20))
        assert _stable(d, None, np.exp(1j * math.radians(0.99 * r.disk_phase_deg)))
        # a disk margin never promises more than the classical margins
        glo, ghi = r.gain_interval_db
        assert hi <= ghi + 1e-9 and lo >= glo - 1e-9 and r.disk_phase_deg <= abs(r.pm_deg)


def test_paper_trends(results):
    """Tables 1–2 narrative: larger ω_r helps RESO against GPIO; larger ω_o helps both."""
    by = {(d.observer.name, d.wc, d.wo, d.wr): r for d, r in zip(GRID, results, strict=True)}
    for wc in (10.0, 20.0):
        for f in (8, 16, 24):
            g = by[("gpio", wc, f * wc, ())]
            r4, r32 = by[("reso", wc, f * wc, (4.0,))], by[("reso", wc, f * wc, (32.0,))]
            assert r4.pm_deg == pytest.approx(g.pm_deg, abs=0.1)  # low ω_r: RESO ≈ GPIO
            assert r32.pm_deg > r4.pm_deg and r32.gm_upper_db > r4.gm_upper_db
        pms = [by[("gpio", wc, f * wc, ())].pm_deg for f in (8, 16, 24)]
        assert pms[0] < pms[1] < pms[2]


def test_unstable_loop_reported_without_margins():
    d = as_design("gpio", wc=10, wo=5)
    r = margins(d)
    assert not r.stable and r.unstable_poles and all(p.real >= 0 for p in r.unstable_poles)
    assert r.pm_deg is None and r.gm_upper_db is None and r.disk_margin is None and r.crossings == ()
    row = r.to_dict()
    assert set(ROW_KEYS) <= set(row) and row["stable"] is False and row["pm_deg"] is None
    assert row["unstable_poles"]


def test_plant_mismatch_changes_the_loop():
    d = as_design("reso", wc=8, wo=150)
    heavy = Plant(J1=0.0037 * 1.5)
    r0, r1 = margins(d), margins(d, plant=heavy)
    assert r1.stable and r1.gm_upper_db == pytest.approx(r0.gm_upper_db + 20 * math.log10(1.5), abs=1.5)


def test_row_and_crossings_are_plain_data(results):
    row = results[0].to_dict()
    assert set(ROW_KEYS) <= set(row)
    assert all(set(c) == {"kind", "omega", "value"} for c in row["crossings"])
    kinds = [c["kind"] for c in row["crossings"]]
    assert "gain" in kinds and "phase" in kinds


@pytest.mark.parametrize("ts", [0.0, -1e-3, float("nan"), "x"])
def test_bad_ts(ts):
    with pytest.raises(ValueError, match="ts must be"):
        margins(as_design("reso"), ts=ts)


def test_bad_design_and_omega():
    with pytest.raises(ValueError, match="design must be"):
        margins("reso")
    with pytest.raises(ValueError, match="omega must"):
        closed_loop_maps(as_design("reso"), [1.0, -2.0])


# ---------------------------------------------------------------------------------------------------------------
# any plant: the example plants and plants of other shapes, against python-control on a state space built here
def _plant_file(name: str) -> dict:
    import tomllib
    from importlib import resources

    fname = {"two-mass": "two_mass.toml", "buck-dc-motor": "buck_dc_motor.toml", "ecp205a": "ecp205a.toml"}[name]
    return tomllib.loads((resources.files("eadrc") / "plantfiles" / fname).read_text(encoding="utf-8"))["plant"]


def _chain_ss(t: dict) -> control.StateSpace:
    """x = [θ_1..θ_N, θ_1'..θ_N'] from the file's numbers (springs and dampers written out disc by disc)."""
    J = np.array(t["inertias"], float)
    n = J.size
    k = list(t.get("stiffness", []))
    cg = list(t.get("damping", [0.0] * n))
    ck = list(t.get("coupling_damping", [0.0] * (n - 1)))
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    for i in range(n):  # J_i θ_i'' = −c_i θ_i' + Σ_springs (k (θ_j − θ_i) + d (θ_j' − θ_i')) + τ δ_i1
        A[n + i, n + i] -= cg[i] / J[i]
        for j, kk, dd in ((i - 1, k[i - 1] if i > 0 else 0, ck[i - 1] if i > 0 else 0),
                          (i + 1, k[i] if i < n - 1 else 0, ck[i] if i < n - 1 else 0)):
            if 0 <= j < n:
                A[n + i, i] -= kk / J[i]
                A[n + i, j] += kk / J[i]
                A[n + i, n + i] -= dd / J[i]
                A[n + i, n + j] += dd / J[i]
    B = np.zeros((2 * n, 1))
    B[n, 0] = 1.0 / J[0]
    C = np.zeros((1, 2 * n))
    C[0, t.get("sensor", 1) - 1] = 1.0
    return control.ss(A, B, C, 0.0)


def _reference(design, gp: control.StateSpace, ts):
    """(stable, PM [deg] with the smallest |PM|, its ω, +GM [dB] at the first phase crossing above it, disk α)
    of Gc·Gp by python-control (the design's own controller, the plant as given): closed-loop poles of
    ``control.feedback``; crossings on python-control's response on 60 000 log points (linear interpolation
    between them, dense next to ±jω_r; points next to a pole on the axis skipped); ``control.disk_margins`` on
    that grid."""
    if ts is None:
        gc = design.controller_ss()
    else:
        gc = design.discretize(ts).controller_ss()
        gp = control.c2d(gp, ts, "zoh")
    W = control.series(gc, gp)
    p = control.feedback(W, 1).poles()
    stable = bool(np.all(p.real < 0)) if ts is None else bool(np.all(np.abs(p) < 1))
    wmax = 1e5 if ts is None else math.pi / ts
    near = [w * (1 + sgn * np.geomspace(1e-7, 1e-1, 3000)) for w in design.wr for sgn in (-1, 1)]
    omega = np.unique(np.concatenate([np.geomspace(1e-2, 0.9999 * wmax, 60_000), *near]))
    H = np.ravel(W.frequency_response(omega).complex)
    lm = np.log(np.abs(H))
    ok = (np.abs(H[:-1]) < 1e6) & (np.abs(H[1:]) < 1e6)
    gains = []
    for i in np.flatnonzero(ok & (np.sign(lm[:-1]) != np.sign(lm[1:]))):
        t = lm[i] / (lm[i] - lm[i + 1])
        h = H[i] + t * (H[i + 1] - H[i])
        gains.append((omega[i] * (omega[i + 1] / omega[i]) ** t, math.degrees(np.angle(-h))))
    wgc, pm = min(gains, key=lambda g: abs(g[1]))
    phases = []
    for i in np.flatnonzero(ok & (np.sign(H.imag[:-1]) != np.sign(H.imag[1:])) & (H.real[:-1] < 0)):
        t = H.imag[i] / (H.imag[i] - H.imag[i + 1])
        h = H[i] + t * (H[i + 1] - H[i])
        phases.append((omega[i] * (omega[i + 1] / omega[i]) ** t, -20 * math.log10(abs(h.real))))
    above = [g for w, g in phases if w > wgc]
    dm, _, _ = control.disk_margins(W, omega[::4], skew=0.0)
    return stable, pm, wgc, (above[0] if above else math.inf), float(dm)


EXAMPLES = [("two-mass", dict(wc=10.0, wo=400.0, wr=(200.0,))), ("two-mass", dict(wc=2.0, wo=200.0, wr=(200.0,)))]


@pytest.mark.parametrize("ts", [None, 1e-3], ids=["continuous", "1ms"])
@pytest.mark.parametrize("name,kw", EXAMPLES, ids=["two-mass-a", "two-mass-b"])
def test_example_plant_margins_against_python_control(name, kw, ts):
    from eadrc.plants import load_plant

    plant = load_plant(name)
    d = as_design("reso", plant=plant, **kw)
    r = margins(d, ts=ts)
    stable, pm, wgc, gm, dm = _reference(d, _chain_ss(_plant_file(name)), ts)
    assert r.stable and stable
    assert r.pm_deg == pytest.approx(pm, abs=1e-2) and r.w_gc == pytest.approx(wgc, rel=1e-5)
    assert r.gm_upper_db == pytest.approx(gm, abs=1e-2)
    assert r.disk_margin == pytest.approx(dm, rel=1e-3) and r.disk_margin <= dm * (1 + 1e-6)


@pytest.mark.parametrize("ts", [None, 1e-3], ids=["continuous", "1ms"])
def test_buck_dc_motor_margins_against_python_control(ts):
    from eadrc.plants import load_plant

    t = _plant_file("buck-dc-motor")
    # the loop gain of this plant is small except near the resonant model: the crossings lie 1e-3 from ω_r
    d = as_design("reso", wc=100.0, wo=500.0, wr=(50.0,), plant=load_plant("buck-dc-motor"))
    assert d.observer.n == 4  # relative degree 4
    gp = control.ss(control.tf(t["num"], t["den"]))
    r = margins(d, ts=ts)
    stable, pm, wgc, gm, dm = _reference(d, gp, ts)
    assert r.stable and stable
    assert r.pm_deg == pytest.approx(pm, abs=1e-2) and r.w_gc == pytest.approx(wgc, rel=1e-5)
    assert r.gm_upper_db == pytest.approx(gm, abs=1e-2)
    assert r.disk_margin == pytest.approx(dm, rel=1e-3)


# a chain measured away from the driven disc, and TF plants of order 3 and 4 (relative degrees 4, 2 and 3); each
# with its python-control reference built from the parameters written here, never from the toolkit's matrices
NONCOLLOCATED_PARAMS = dict(inertias=(0.004, 0.002), stiffness=(40.0,), damping=(0.004, 0.001),
                            coupling_damping=(0.02,), sensor=2)
NONCOLLOCATED = Chain(**NONCOLLOCATED_PARAMS)
TF4_NUM, TF4_DEN = (3.0e4, 6.0e5), (1.0, 30.0, 2500.0, 2.0e4, 0.0)
TF3_NUM, TF3_DEN = (9000.0,), (1.0, 60.0, 900.0, 0.0)
TF4 = TfPlant(num=TF4_NUM, den=TF4_DEN)
TF3 = TfPlant(num=TF3_NUM, den=TF3_DEN)
# every design listed is stable (python-control says so too) and all its margins are compared; the chain's
# mode at 173 rad/s with the sensor behind the spring (relative degree 4) allows only slow designs
OTHER = [
    ("noncollocated", NONCOLLOCATED, lambda: _chain_ss(NONCOLLOCATED_PARAMS),
     ((0.5, 10.0, 1.0), (1.0, 20.0, 2.0), (2.0, 20.0, 2.0))),
    ("tf4", TF4, lambda: control.ss(control.tf(TF4_NUM, TF4_DEN)), ((1.0, 20.0, 2.0), (5.0, 100.0, 10.0),
                                                                    (10.0, 200.0, 20.0))),
    ("tf3", TF3, lambda: control.ss(control.tf(TF3_NUM, TF3_DEN)), ((1.0, 20.0, 2.0), (5.0, 100.0, 10.0),
                                                                    (10.0, 200.0, 20.0))),
]


@pytest.mark.parametrize("ts", [None, 1e-3], ids=["continuous", "1ms"])
@pytest.mark.parametrize("name,plant,reference,designs", OTHER, ids=[o[0] for o in OTHER])
def test_other_plants_against_python_control(name, plant, reference, designs, ts):
    """The loop of each plant against python-control on a state space built here from the plant's parameters,
    closed-loop poles against control.feedback; gain and phase margins confirmed by closed loops just inside and
    outside. Every design is checked."""
    gp = reference()
    for wc, wo, wr in designs:
        d = as_design("reso", wc=wc, wo=wo, wr=(wr,), plant=plant)
        r = margins(d, ts=ts)
        stable, pm, wgc, gm, dm = _reference(d, gp, ts)
        assert r.stable and stable, (wc, wo, wr)
        assert r.unstable_count == len(r.unstable_poles) == 0
        assert r.pm_deg == pytest.approx(pm, abs=1e-2) and r.w_gc == pytest.approx(wgc, rel=1e-5)
        assert r.gm_upper_db == pytest.approx(gm, abs=1e-2)
        assert r.disk_margin == pytest.approx(dm, rel=1e-3) and r.disk_margin <= dm * (1 + 1e-6)
        lo, hi = r.gain_interval_db
        if math.isfinite(hi):
            assert _stable(d, ts, 10 ** ((hi - 0.1) / 20)) and not _stable(d, ts, 10 ** ((hi + 0.1) / 20))
        sgn = math.copysign(1.0, r.pm_deg)
        assert _stable(d, ts, np.exp(-1j * sgn * math.radians(abs(r.pm_deg) - 0.1)))
        assert not _stable(d, ts, np.exp(-1j * sgn * math.radians(abs(r.pm_deg) + 0.1)))


@pytest.mark.parametrize("ts", [None, 1e-3], ids=["continuous", "1ms"])
def test_unstable_noncollocated_loop_agrees_with_python_control(ts):
    d = as_design("reso", wc=5.0, wo=100.0, wr=(10.0,), plant=NONCOLLOCATED)
    r = margins(d, ts=ts)
    gc = d.controller_ss() if ts is None else d.discretize(ts).controller_ss()
    gp = _chain_ss(NONCOLLOCATED_PARAMS) if ts is None else control.c2d(_chain_ss(NONCOLLOCATED_PARAMS), ts, "zoh")
    p = control.feedback(control.series(gc, gp), 1).poles()
    bad = p[p.real >= 0] if ts is None else p[np.abs(p) >= 1]
    assert not r.stable and r.pm_deg is None and r.unstable_count == len(r.unstable_poles) == bad.size > 0
    np.testing.assert_allclose(np.sort_complex(np.array(r.unstable_poles)), np.sort_complex(bad), rtol=1e-6)


def test_loop_names_the_plant_signals():
    L = loop(as_design("reso", wc=5.0, wo=100.0, wr=(10.0,), plant=NONCOLLOCATED))
    assert L.W.output_labels == ["theta2"] and L.Gp.output_labels == ["theta2"] and L.Gn.output_labels == ["tau"]
    assert L.Gp.input_labels == ["tau"]
    L = loop(as_design("reso", wc=5.0, wo=100.0, wr=(10.0,), plant=TF3))
    assert L.W.output_labels == ["y"]
    # the measured output is the sensor's disc, not disc 1: θ2/τ of the two-disc chain written out,
    # (d s + k) / ((J1 s² + (c1 + d) s + k)(J2 s² + (c2 + d) s + k) − (d s + k)²)
    (j1, j2), (k,), (c1, c2), (dd,) = (NONCOLLOCATED_PARAMS[key] for key in ("inertias", "stiffness", "damping",
                                                                             "coupling_damping"))
    w = np.array([0.5, 3.0, 30.0, 173.0, 400.0])
    s = 1j * w
    ref = (dd * s + k) / ((j1 * s**2 + (c1 + dd) * s + k) * (j2 * s**2 + (c2 + dd) * s + k) - (dd * s + k) ** 2)
    m = closed_loop_maps(as_design("reso", wc=5.0, wo=100.0, wr=(10.0,), plant=NONCOLLOCATED), w)
    np.testing.assert_allclose(m.Gp, ref, rtol=1e-9)
    np.testing.assert_allclose(loop(as_design("reso", wc=5.0, wo=100.0, wr=(10.0,), plant=TF3)).Gp(1j * w),
                               np.polyval(TF3_NUM, s) / np.polyval(TF3_DEN, s), rtol=1e-9)


# ---------------------------------------------------------------------------------------------------------------
# a fast-sampled high-order loop: the buck-fed motor (n = 4, a 7-state observer) at Ts = 50 µs and 20 µs, where
# the crossings lie at ω·Ts ~ 1e-3 and the controller's zeros cluster near z = 1
FAST = dict(wc=50.0, wo=5065.55, wr=(23.4092,))


def _fast_loop(ts):
    """(design, controller matrices, ZOH plant built here from the file's num/den)."""
    from eadrc.plants import load_plant

    t = _plant_file("buck-dc-motor")
    d = as_design("reso", plant=load_plant("buck-dc-motor"), **FAST)
    gc = d.discretize(ts).controller_ss()
    gp = control.c2d(control.ss(control.tf(t["num"], t["den"])), ts, "zoh")
    return d, gc, gp


def _mp_response(sys, theta, dps=50):
    """C (zI − A)^-1 B + D at z = e^{jθ} in ``dps``-digit arithmetic (mpmath), for every θ."""
    import mpmath

    A, B, C, D = (np.asarray(m, float) for m in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    out = []
    with mpmath.workdps(dps):
        for th in theta:
            z = mpmath.exp(mpmath.mpc(0, float(th)))
            M = mpmath.matrix(n, n)
            for i in range(n):
                for j in range(n):
                    M[i, j] = (z if i == j else 0) - mpmath.mpf(A[i, j])
            v = mpmath.lu_solve(M, mpmath.matrix([mpmath.mpf(b) for b in B[:, 0]]))
            out.append(complex(sum(mpmath.mpf(C[0, i]) * v[i] for i in range(n)) + mpmath.mpf(D[0, 0])))
    return np.array(out)


def _check_against_extended_precision(d, gc, gp, ts, n_boundary):
    """W on ω·Ts in [1e-5, 1] against :func:`_mp_response` of ``gc``·``gp``.

    The toolkit puts the poles the design places on the unit circle (integrators, e^{±jω_r Ts}) exactly there;
    the stored realisation has them a distance δ_i (~1e-13) off, which moves W by at most Σ δ_i/|z − p_i|: that,
    and 1e-9, is the tolerance.
    """
    import mpmath

    theta = np.geomspace(1e-5, 1.0, 31)
    ref = _mp_response(gc, theta) * _mp_response(gp, theta)
    with mpmath.workdps(50):
        pc = np.array([complex(e) for e in mpmath.eig(mpmath.matrix(gc.A.tolist()), left=False, right=False)])
    near = pc[np.abs(np.abs(pc) - 1.0) < 1e-9]
    assert near.size == n_boundary
    z = np.exp(1j * theta)
    tol = 1e-9 + np.sum(np.abs(np.abs(near) - 1.0)[None, :] / np.abs(z[:, None] - near[None, :]), axis=1) * 1.01
    err = np.abs(loop_response(d, theta / ts, ts=ts) / ref - 1.0)
    assert np.all(err <= tol), (theta[err > tol], err[err > tol])
    assert np.max(err[theta >= 1e-3]) < 1e-9


@pytest.mark.parametrize("ts", [5e-5, 2e-5], ids=["50us", "20us"])
def test_fast_sampled_buck_response_against_extended_precision(ts):
    """The buck's sampled loop (its controller's zeros cluster near z = 1; double-precision roots are 10 % off)."""
    _check_against_extended_precision(*_fast_loop(ts), ts, n_boundary=3)


@pytest.mark.parametrize("design,ts,n_boundary", [(as_design("gpio", wc=10, wo=80), 2.4e-4, 3),
                                                  (as_design("reso", wc=10, wo=80, wr=(4.0,)), 1e-3, 3),
                                                  (as_design("reso", wc=8, wo=150), 2.4e-4, 3)],
                         ids=["gpio-240us", "reso-wr4-1ms", "reso-240us"])
def test_sampled_ecp_response_against_extended_precision(design, ts, n_boundary):
    """The ECP 205a's sampled loop on the plant's ZOH built here (python-control's c2d of the chain written out
    from the plant file's parameters)."""
    gp = control.c2d(_chain_ss(_plant_file("ecp205a")), ts, "zoh")
    _check_against_extended_precision(design, design.discretize(ts).controller_ss(), gp, ts, n_boundary)


@pytest.mark.parametrize("ts", [5e-5, 2e-5], ids=["50us", "20us"])
def test_fast_sampled_buck_margins_against_python_control(ts):
    """PM, ω_gc, +GM and the disk margin of the fast-sampled buck loop against python-control on the loop built
    here (``_reference``: crossings interpolated on 60 000 points, ``control.disk_margins``), then the PM and
    the disk margin at their own frequencies against python-control's response there."""
    d, gc, gp = _fast_loop(ts)
    r = margins(d, ts=ts)
    t = _plant_file("buck-dc-motor")
    stable, pm, wgc, gm, dm = _reference(d, control.ss(control.tf(t["num"], t["den"])), ts)
    assert r.stable and stable
    assert r.pm_deg == pytest.approx(pm, abs=1e-4) and r.w_gc == pytest.approx(wgc, rel=1e-6)
    assert r.gm_upper_db == pytest.approx(gm, abs=1e-4)
    assert r.disk_margin == pytest.approx(dm, rel=2e-5) and r.disk_margin <= dm * (1 + 1e-9)
    W = control.series(gc, gp)
    w = complex(W(np.exp(1j * r.w_gc * ts)))  # python-control's double-precision solve: good to ~2e-7 here
    assert abs(w) == pytest.approx(1.0, abs=5e-7) and math.degrees(np.angle(-w)) == pytest.approx(r.pm_deg, abs=5e-5)
    om = r.disk_omega * (1 + np.linspace(-1e-3, 1e-3, 2001))
    dm_near, _, _ = control.disk_margins(W, om, skew=0.0)
    assert r.disk_margin == pytest.approx(float(dm_near), rel=1e-6)
    # and against the 50-digit response next to the peak: α on a grid is never below the true α
    theta = r.disk_omega * ts * (1 + np.linspace(-2e-3, 2e-3, 41))
    h = _mp_response(gc, theta) * _mp_response(gp, theta)
    dm_mp = 2.0 / np.max(np.abs((1.0 - h) / (1.0 + h)))
    assert r.disk_margin == pytest.approx(dm_mp, rel=1e-8) and r.disk_margin <= dm_mp * (1 + 1e-9)


def test_zeros_poles_record_their_path_and_warn_on_the_fallback():
    from eadrc.analysis.frequency import FrequencyWarning, ZpkPath
    from eadrc.analysis.frequency.building import controller_part, plant_part
    from eadrc.analysis.frequency.zpk import StateSpaceResponse, zeros_poles

    d = as_design("reso", wc=8, wo=150)
    for ts in (None, 1e-3):
        assert controller_part(d, ts).zpk.path is ZpkPath.PENCIL
        assert plant_part(d.plant, ts).zpk.path is ZpkPath.PENCIL
    empty = np.zeros((0, 0))
    static = zeros_poles(empty, np.zeros((0, 1)), np.zeros((1, 0)), np.array([[2.5]]), None, 0,
                         StateSpaceResponse.of(empty, [], [], [[2.5]], None))
    assert static.path is ZpkPath.STATIC and static.gain == 2.5 and static.zeros.size == static.poles.size == 0
    # an output that sees no state: the response is 0 at the gain's point, the second point is tried, with a warning
    A, B, C, D = np.array([[-1.0]]), np.array([[1.0]]), np.array([[0.0]]), np.array([[0.0]])
    with pytest.warns(FrequencyWarning, match="taken at x"):
        zpk = zeros_poles(A, B, C, D, None, 0, StateSpaceResponse.of(A, B, C, D, None))
    assert zpk.path is ZpkPath.PENCIL_SECOND_POINT


def test_loop_responses_take_a_float_as_a_0d_array():
    """One vector API: a float gives the value of a one-point grid, for a model and for a measurement."""
    from eadrc.analysis.frequency.building import factored, measured
    from eadrc.design.plants import FrdPlant

    d = as_design("reso", wc=8, wo=150)
    w = np.geomspace(0.1, 1e3, 40)
    g = d.plant.frequency_response(w)
    frd = FrdPlant(w=tuple(w), mag=tuple(np.abs(g)), phase_deg=tuple(np.degrees(np.angle(g))), relative_degree=2,
                   integrators=1)
    for ts in (None, 1e-3):
        for fac in (factored(d, d.plant, ts).zpk, measured(d.replace(plant=frd, b0=d.b0), frd, ts, "zoh")):
            assert fac.band_limited is (fac.__class__.__name__ == "MeasuredResponse")
            grid = np.array([1.3, 17.0, 240.0])
            for name in ("value", "log_mag", "phase"):
                vec = getattr(fac, name)(grid)
                assert np.shape(getattr(fac, name)(17.0)) == () and vec.shape == (3,)
                # the same products and sums, but numpy's SIMD kernels may round a one-point array and a
                # three-point one differently (a few ulp over ~20 factors): 1e-12 relative bounds that
                assert abs(getattr(fac, name)(17.0) - vec[1]) <= 1e-12 * max(1.0, abs(vec[1]))
            np.testing.assert_allclose(fac.polar(17.0), [a[1] for a in fac.polar(grid)], rtol=1e-12, atol=1e-12)


def test_nyquist_curve_breaks_at_the_poles_on_the_axis():
    from eadrc.analysis.frequency import nyquist_curve

    d = as_design("reso", wc=8, wo=150)  # poles of W at s = 0 (three) and ±jωr
    w = np.concatenate([np.geomspace(1e-3, 15.3, 200), np.geomspace(15.36, 1e4, 200)])
    c = nyquist_curve(d, w)
    m = closed_loop_maps(d, w)
    keep = np.isfinite(c.W)
    np.testing.assert_array_equal(c.W[keep], m.W[keep])
    jump = np.concatenate([[False], np.abs(np.diff(m.W_phase)) > math.pi / 2])
    np.testing.assert_array_equal(~keep, (np.abs(m.W) >= 1e6) | jump)
    assert jump[200] and np.sum(jump) == 1  # the step through ±jωr is not drawn
    assert not keep[0] and keep[-1]  # |W| → ∞ at s = 0 (off the figure), → 0 at high frequency
