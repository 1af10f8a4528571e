"""Tuning optimiser: NLP building blocks against independent paths, returned designs rechecked, infeasibility."""

import json
import math
import shlex

import control
import numpy as np
import pytest
from eadrc.analysis import tuning as T
from eadrc.analysis.frequency import margins
from eadrc.analysis.time.physical import ECP205A_PHYSICAL
from eadrc.analysis.tuning import infeasibility
from eadrc.design import Design, InputError, as_design, gpio

from eadrc.cli import main
from eadrc.commands.tune import build
from eadrc.workflows.tune import TuneJob, emitted_controller

_INFEASIBLE: dict = {}


def _infeasible(n_starts, **kw):
    """The InfeasibleSpec of ``tune(TuneSpec(**kw), n_starts=n_starts)``, computed once per session."""
    key = (n_starts, tuple(sorted(kw.items())))
    if key not in _INFEASIBLE:
        with pytest.raises(T.InfeasibleSpec) as ei:
            T.tune(T.TuneSpec(**kw), n_starts=n_starts)
        _INFEASIBLE[key] = ei.value
    return _INFEASIBLE[key]


@pytest.fixture(scope="module")
def sampled():
    res = T.tune(T.TuneSpec(ts=1e-3), n_starts=3)
    return res.spec, res  # the resolved spec (the ECP 205a's tuner defaults)


def _sampled_loop(d, ts):
    return d.discretize(ts).controller_ss() * control.c2d(d.plant.state_space(1), ts, "zoh")


@pytest.mark.parametrize("obs,wc,wo,wr", [("reso", 8, 150, 15.33), ("reso", 12, 300, 9.0), ("gpio", 6, 90, None)])
def test_casadi_controller_coefficients_match_state_space(obs, wc, wo, wr):
    # the NLP's Gc(jω) (symbolic TF lambdified) against the numeric state space of the design stage
    d = as_design(obs, wc=wc, wo=wo, wr=None if wr is None else (wr,))
    prob = T.Problem(T.resolve_spec(T.TuneSpec(free=("wo",)), d.plant, d), d)
    num, den = prob.gc_coeffs(prob.values([math.log(wo)]))
    w = np.logspace(-1, 4, 50)
    ours = np.polyval(np.array(num, float), 1j * w) / np.polyval(np.array(den, float), 1j * w)
    ref = np.ravel(d.controller_ss()(1j * w))
    np.testing.assert_allclose(ours, ref, rtol=1e-8)


@pytest.mark.parametrize("wo,wr,sigma", [(150, 15.33, 0.2), (150, 15.33, 0.6), (40, 30.0, 0.1), (600, 5.0, 0.3)])
def test_routh_column_sign_matches_roots(wo, wr, sigma):
    d = Design(wo=wo, wr=(wr,))
    prob = T.Problem(T.resolve_spec(T.TuneSpec(), d.plant, d), d)
    cp = np.array(T.char_poly(prob, prob.values([math.log(wo), math.log(wr)])), float)
    q = T.shift_scale_matrix(len(cp) - 1, sigma, 50.0) @ cp
    col = np.array(T.routh_first_column(list(q / q[0])))
    cl = control.feedback(d.controller_ss() * d.plant.state_space(1), 1)
    decay = -np.max(np.linalg.eigvals(cl.A).real)
    assert (np.min(col) > 0) == (decay > sigma)


def test_evaluate_disk_margin_matches_margin_finder_and_python_control():
    d = Design()
    ev = T.evaluate(d, T.TuneSpec())
    assert ev.disk_margin == pytest.approx(margins(d).disk_margin, rel=2e-3)
    w = np.logspace(-2, 4, 20000)
    dm, _, _ = control.disk_margins(d.controller_ss() * d.plant.state_space(1), w)
    assert ev.disk_margin == pytest.approx(float(dm), rel=2e-3)


def test_sampled_tune_constraints_hold_by_independent_paths(sampled):
    spec, res = sampled
    d = res.design
    names = {c.name for c in res.constraints}
    assert names == {"disk_margin", "noise_gain", "decay", "wo_ts"}
    assert all(c.holds for c in res.constraints)
    L = _sampled_loop(d, spec.ts)
    w = np.logspace(-2, math.log10(math.pi / spec.ts) - 1e-6, 20000)
    dm, _, _ = control.disk_margins(L, w)
    assert float(dm) >= spec.min_disk_margin
    gn = control.feedback(d.discretize(spec.ts).controller_ss(), control.c2d(d.plant.state_space(1), spec.ts))
    wh = w[w >= spec.noise_corner]
    peak = 20 * np.log10(np.max(np.abs(np.ravel(gn(np.exp(1j * wh * spec.ts))))))
    assert peak <= spec.max_noise_gain_db + 1e-3
    poles = control.feedback(L, 1).poles()
    assert np.max(np.abs(poles)) < math.exp(-spec.min_decay * spec.ts)
    assert d.wo * spec.ts <= spec.max_wo_ts
    # the tuned design beats the hand tuning (objective 3 by construction) under the same constraints
    assert res.baseline_objective == 3.0
    assert res.objective < 0.7 * res.baseline_objective
    assert all(c.holds for c in res.baseline_constraints)


def test_sampled_tune_has_an_active_constraint(sampled):
    _, res = sampled
    assert any(c.active for c in res.constraints)


def test_free_wc_keeps_constraints():
    spec = T.TuneSpec(free=("wo", "wr", "wc"), min_disk_margin=0.4, max_noise_gain_db=45.0)
    res = T.tune(spec, n_starts=2)
    assert all(c.holds for c in res.constraints)
    dm, _, _ = control.disk_margins(res.design.controller_ss() * res.design.plant.state_space(1),
                                    np.logspace(-2, 4, 20000))
    assert float(dm) >= 0.4 * (1 - 1e-3)
    assert res.design.wc != 8.0


def test_gpio_tunes_wo_only():
    spec = T.TuneSpec(free=("wo",), min_disk_margin=0.3, max_noise_gain_db=40.0)
    res = T.tune(spec, as_design("gpio"), n_starts=2)
    assert res.design.observer == gpio() and res.design.wr == ()
    assert all(c.holds for c in res.constraints)


@pytest.mark.parametrize("free", [("wo", "wr"), ("wr",), ("wc", "wr", "b0")])
def test_free_wr_without_resonance_is_refused(free):
    # wr used to be dropped silently for the GPIO observer
    with pytest.raises(InputError, match=r"^free contains wr but the gpio observer has no resonant frequency"):
        T.tune(T.TuneSpec(free=free), as_design("gpio"), n_starts=1)


def test_grid_search_is_not_better_than_optimiser():
    spec = T.TuneSpec()
    res = T.tune(spec, n_starts=3)
    g = T.grid_search(spec, n=12)
    assert isinstance(g, T.GridSearchResult) and g.n_feasible > 0 and g.design is not None
    assert res.objective <= g.objective * (1 + 1e-6)
    norm, ev = T.evaluate(Design(), spec).terms, T.evaluate(g.design, spec).terms
    assert sum(ev[k] / norm[k] for k in ev) == pytest.approx(g.objective, rel=1e-3)


def test_infeasible_spec_names_binding_constraint():
    with pytest.raises(T.InfeasibleSpec) as ei:
        T.tune(T.TuneSpec(min_disk_margin=0.9), n_starts=1)
    assert ei.value.constraint == "disk_margin"
    assert 0.3 < ei.value.best < 0.9


@pytest.mark.slow
def test_cli_infeasible_exits_2_naming_constraint(capsys):
    rc = main(["tune", "--min-pm-deg", "60", "--starts", "1", "--no-simulate"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "constraint pm" in err and "best reachable" in err and len(err.strip().splitlines()) == 1


def test_cli_toml_and_json(tmp_path, capsys):
    f = tmp_path / "spec.toml"
    f.write_text('[design]\nwo = 150.0\n[constraints]\nmin_disk_margin = 0.4\nmax_noise_gain_db = 48.0\n'
                 '[tune]\nfree = ["wo", "wr"]\nn_starts = 2\n')
    rc = main(["tune", str(f), "--json", "--no-simulate"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert set(doc["design"]) >= {"wc", "wo", "wr", "b0", "ts"}
    assert {c["name"] for c in doc["constraints"]} == {"disk_margin", "noise_gain", "decay"}
    for c in doc["constraints"]:
        assert set(c) >= {"name", "bound", "value", "active"}
    ng = next(c for c in doc["constraints"] if c["name"] == "noise_gain")
    assert ng["bound"] == 48.0 and ng["value"] <= 48.0 + 1e-6
    assert doc["baseline"]["design"]["wo"] == 150.0
    assert doc["margins"]["disk_margin"] >= 0.4


@pytest.mark.parametrize("text,word", [("[constraints]\nmin_disk_margn = 0.4\n", "constraints.min_disk_margn"),
                                       ("[tuning]\nts = 0.001\n", "[tuning]"),
                                       ("[tune]\nobjective = \"fast\"\n", "objective")])
def test_cli_rejects_bad_toml(tmp_path, capsys, text, word):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    assert main(["tune", str(f), "--no-simulate"]) == 2
    assert word in capsys.readouterr().err


@pytest.mark.parametrize("kw,word", [({"min_disk_margin": 2.5}, "min_disk_margin"), ({"free": ("wo", "x")}, "free"),
                                     ({"max_gm_lower_db": 3.0}, "max_gm_lower_db"), ({"ts": -1.0}, "ts"),
                                     ({"wo_range": (100.0, 50.0)}, "wo_range"), ({"n_grid": 10}, "n_grid")])
def test_spec_validation(kw, word):
    with pytest.raises(ValueError, match=word):
        T.TuneSpec(**kw)


def test_required_disk_margin_is_the_disk_constraint_only():
    spec = T.TuneSpec(min_disk_margin=None, min_pm_deg=30.0, min_gm_db=6.0)
    assert spec.required_disk_margin() is None
    assert {c.name for k in (T.GmUpper, T.GmLower, T.Pm) if (c := k.from_spec(spec))} == {"pm", "gm_upper"}
    for name, val in (("gm_upper", 6.0), ("gm_lower", -9.0), ("pm", 30.0)):
        assert T.ray_value(name, T.ray_start(name, val)) == pytest.approx(val, rel=1e-12)


@pytest.mark.parametrize("ts", [None, 1e-3])
def test_ray_constraints_match_the_margin_finder(ts):
    # the NLP's Z = S − T ray distances (numpy path of the same formulas) change sign where the margin finder's
    # stable-gain range ends and at its phase margin (continuous loop: exactly; the sampled loop differs little)
    d = Design()
    m = margins(d, ts=ts)
    spec = T.resolve_spec(T.TuneSpec(), d.plant, d)
    prob = T.Problem(spec.replace(free=("wo",)), d)
    wm = T.margin_grid(spec, d.plant)
    zr, zi = T.z_plane(prob, prob.values([math.log(d.wo)]), wm, T.NUMPY)
    lo, hi = m.gain_interval_db
    tol = 0.3 if ts is None else 0.6
    for name, inside, outside in (("gm_lower", lo + tol, lo - tol), ("gm_upper", hi - tol, hi + tol),
                                  ("pm", m.pm_deg - tol, m.pm_deg + tol)):
        ok = np.min(T.ray_gap(name, zr, zi, T.ray_start(name, inside), T.RAY_KAPPA, T.NUMPY))
        bad = np.min(T.ray_gap(name, zr, zi, T.ray_start(name, outside), T.RAY_KAPPA, T.NUMPY))
        assert ok > 0 > bad, name
    # Z from the NLP formulas against python-control's S − T
    L = d.controller_ss() * d.plant.state_space(1)
    S = np.ravel(control.feedback(1, L)(1j * wm[::50]))
    np.testing.assert_allclose(zr[::50] + 1j * zi[::50], 2 * S - 1, rtol=1e-7, atol=1e-9)


def test_gm_lower_of_the_hand_tuning_is_reachable_exactly():
    # the disk-margin path called -9 dB infeasible (best -4.16 dB); the hand tuning has -GM = -9.89 dB (Ts 1 ms)
    spec = T.TuneSpec(ts=1e-3, max_gm_lower_db=-9.0)
    res = T.tune(spec, n_starts=2)
    m = margins(res.design, ts=1e-3)
    assert m.stable and m.gm_lower_db <= -9.0 and m.gain_interval_db[0] <= -9.0
    c = next(c for c in res.constraints if c.name == "gm_lower")
    assert c.holds and c.value == pytest.approx(max(m.gm_lower_db, m.gain_interval_db[0]))
    assert all(c.holds for c in res.constraints)


def _coarse_feasible_grid(spec, n=6):
    out = []
    for wo in np.geomspace(60.0, 600.0, n):
        for wr in np.geomspace(8.0, 40.0, n):
            d = Design(wo=float(wo), wr=(float(wr),))
            ev = T.evaluate(d, spec)
            m = margins(d)
            if m.stable and ev.disk_margin >= spec.min_disk_margin and ev.noise_gain_db <= spec.max_noise_gain_db:
                out.append(m)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("kw,name", [({"min_pm_deg": 60.0}, "pm"), ({"max_gm_lower_db": -40.0}, "gm_lower")])
def test_infeasible_gm_pm_best_is_not_beaten(kw, name):
    spec = T.resolve_spec(T.TuneSpec(**kw), Plant(), Design())
    e = _infeasible(1, **kw)
    assert e.constraint == name and f"constraint {name}" in str(e)
    pick = {"pm": lambda m: m.pm_deg, "gm_lower": lambda m: -m.gain_interval_db[0]}[name]
    best = e.best if name == "pm" else -e.best
    assert best < (60.0 if name == "pm" else 40.0)
    # neither the hand tuning nor a coarse grid under the same other constraints beats the reported best
    assert pick(margins(Design())) <= best + 1e-6
    grid = _coarse_feasible_grid(spec)
    assert len(grid) >= 2
    assert max(pick(m) for m in grid) <= best + 0.05 * abs(best)


def test_demo_writes_json_figure_and_c(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--no-simulate"]) == 0
    text = capsys.readouterr().out
    assert "natural frequencies [rad/s]: 0.00, 26.01, 55.12" in text and "controller gains k: 64, 16" in text
    doc = json.loads((out / "tune.json").read_text())
    assert doc["design"]["ts"] == 1e-3 and all(c["value"] is not None for c in doc["constraints"])
    assert (out / "tuning.png").read_bytes()[:4] == b"\x89PNG"
    assert "eadrc_tuned_step" in (out / "eadrc_tuned.h").read_text()
    lmi = json.loads((out / "lmi.json").read_text())
    rows = {r["label"]: r for r in lmi["comparison"]}
    assert rows["lmi"]["noise_rms"] < rows["placement"]["noise_rms"]


def test_noise_rms_constraint_holds_in_a_noise_simulation():
    spec = T.TuneSpec(ts=1e-3, noise_std=1e-4, max_noise_rms=0.012, max_noise_gain_db=None, min_disk_margin=0.4)
    res = T.tune(spec, n_starts=2)
    c = next(c for c in res.constraints if c.name == "noise_rms")
    assert c.holds and c.active  # the bound binds (the paper's tuning gives 0.0121 N m)
    gn = control.feedback(res.design.discretize(1e-3).controller_ss(),
                          control.c2d(res.design.plant.state_space(1), 1e-3))
    n = np.random.default_rng(1).normal(0.0, 1e-4, 200_000)
    u = control.forced_response(gn, U=n).outputs
    assert np.std(u[1000:]) == pytest.approx(c.value, rel=0.02)
    assert np.std(u[1000:]) <= 0.012 * 1.02


@pytest.mark.slow
def test_gm_pm_constraints_hold_by_the_margin_finder():
    spec = T.TuneSpec(min_disk_margin=None, min_pm_deg=25.0, max_gm_lower_db=-3.0, ts=1e-3)
    res = T.tune(spec, n_starts=2)
    m = margins(res.design, ts=1e-3)
    assert m.pm_deg >= 25.0 and m.gm_lower_db <= -3.0 and m.gain_interval_db[0] <= -3.0
    assert {c.name for c in res.constraints} >= {"pm", "gm_lower"}
    assert all(c.holds for c in res.constraints)


@pytest.mark.parametrize("wo,wr", [(150.0, 15.331), (60.0, 20.0), (900.0, 8.0)])
def test_ise_objective_matches_python_control_forced_response(wo, wr):
    d = Design(wo=wo, wr=(wr,))
    t = np.arange(2**T.ISE_DOUBLINGS) * T.ISE_DT
    r = T.ISE_AMPLITUDE * np.sin(T.PAPER_WR * t)
    y = control.forced_response(control.feedback(d.controller_ss() * d.plant.state_space(1), 1), T=t, U=r).outputs
    assert T.ise(d) == pytest.approx(np.sum((r - y) ** 2) * T.ISE_DT, rel=1e-3)


def test_tune_ise_objective():
    spec = T.TuneSpec(objective="ise")
    res = T.tune(spec, n_starts=2)
    assert all(c.holds for c in res.constraints)
    assert res.objective == pytest.approx(T.ise(res.design) / T.ise(Design()), rel=1e-6)
    assert res.objective < 0.8


# -- review findings (issue 6) ---------------------------------------------------------------------------------
def test_emit_c_writes_the_simulated_controller_and_a_command_that_regenerates_it(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["tune", "--starts", "1", "--no-simulate", "--json", "--emit-c", str(out)]) == 0
    doc = json.loads(capsys.readouterr().out)
    # the controller of the Exp1 simulation: the tuned design on the physical drive, its ±2 N m limits included
    d = Design(wc=doc["design"]["wc"], wo=doc["design"]["wo"], wr=tuple(doc["design"]["wr"]), b0=doc["design"]["b0"])
    sim = d.replace(plant=ECP205A_PHYSICAL).discretize(1e-3)
    assert (sim.u_min, sim.u_max) == (-2.0, 2.0)
    header = (out / "eadrc_tuned.h").read_text()
    assert "#define EADRC_TUNED_U_MIN ((eadrc_tuned_real)-2.0)" in header
    assert "#define EADRC_TUNED_U_MAX ((eadrc_tuned_real)2.0)" in header
    assert f"{sim.kx!r}" in (out / "eadrc_tuned.c").read_text()
    # the header's command, run on its own, writes the same files byte for byte
    cmd = doc["emit_command"]
    assert f"regenerate:    {cmd}" in header and cmd.startswith("eadrc codegen ") and "--umax 2.0" in cmd
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(before) == set(doc["emitted"])
    for p in out.iterdir():
        p.unlink()
    assert main(shlex.split(cmd)[1:]) == 0
    capsys.readouterr()
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


@pytest.mark.parametrize("wo,wr", [(170.0, (15.4,)), (90.0, (30.0,))])
def test_emitted_controller_equals_the_simulated_one(wo, wr):
    res = T.TuneResult(design=Design(wo=wo, wr=wr), spec=T.TuneSpec(ts=1e-3), objective=1.0, constraints=(),
                       margins=None, baseline=Design(), baseline_objective=3.0, baseline_constraints=(),
                       baseline_margins=None, starts=1, solve_time=0.0)
    a, b = emitted_controller(res), res.design.replace(plant=ECP205A_PHYSICAL).discretize(1e-3)
    for k in ("Ad", "Bd", "Lc", "Lp", "Kw"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    assert (a.kx, a.u_min, a.u_max, a.ts, a.method, a.law) == (b.kx, b.u_min, b.u_max, b.ts, b.method, b.law)


def test_infeasible_decay_reports_the_best_decay_reached():
    spec = T.TuneSpec(min_decay=3.0)
    e = _infeasible(2, min_decay=3.0)
    assert e.constraint == "decay" and e.bound == 3.0
    assert "best reachable" in str(e) and f"{infeasibility.reach_text(e.best, 'min')} 1/s" in str(e)
    # independently: the slowest pole of the reported design by python-control, the others constraints met
    cl = control.feedback(e.design.controller_ss() * e.design.plant.state_space(1), 1)
    assert e.best == pytest.approx(-np.max(cl.poles().real), rel=1e-6)
    assert all(c.holds for c in T.constraint_values(e.design, spec) if c.name != "decay")
    # the hand tuning (0.57 1/s) and a coarse grid under the same other constraints do not beat it
    hand = -np.max(control.feedback(Design().controller_ss() * Design().plant.state_space(1), 1).poles().real)
    assert hand == pytest.approx(0.570, abs=0.005) and e.best > hand
    grid = [ev.decay for wo in np.geomspace(40.0, 400.0, 6) for wr in np.geomspace(8.0, 40.0, 6)
            if (ev := T.evaluate(Design(wo=float(wo), wr=(float(wr),)), spec)).disk_margin >= 0.45
            and ev.noise_gain_db <= 50.0]
    assert len(grid) >= 5 and max(grid) <= e.best * (1 + 1e-3)
    assert e.best < 3.0


def test_cli_infeasible_decay_names_the_best_value(capsys):
    assert main(["tune", "--min-decay", "3", "--no-simulate", "--starts", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "constraint decay (bound 3 1/s)" in err
    best = float(err.split("best reachable ")[1].split(" 1/s")[0])
    assert 0.57 < best < 3.0


def test_ts_too_long_for_the_wo_range_is_named():
    d = Design()  # the ECP 205a's wo_range = (20, 1000) rad/s, known once the spec is resolved for it
    with pytest.raises(ValueError, match=r"ts=0\.5 s .*max_wo_ts/ts = 1\.2 .*wo_range\[0\] = 20"):
        T.resolve_spec(T.TuneSpec(ts=0.5), d.plant, d)
    T.resolve_spec(T.TuneSpec(ts=0.029), d.plant, d)  # 0.6/0.029 = 20.7 rad/s > 20: allowed
    with pytest.raises(ValueError, match="ts=0.03 s"):
        T.resolve_spec(T.TuneSpec(ts=0.03), d.plant, d)  # the bound equals wo_range[0]: no interval left
    with pytest.raises(ValueError, match="ts=0.5 s"):  # a given range is checked at once
        T.TuneSpec(ts=0.5, wo_range=(20.0, 1000.0))


def test_cli_ts_too_long_exits_2_on_one_line(capsys):
    assert main(["tune", "--ts", "0.5", "--no-simulate"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "ts=0.5 s" in err and "wo_range" in err and "max_wo_ts" in err


@pytest.mark.parametrize("ts", [None, 1e-4])
def test_peak_search_finds_a_narrow_resonance(ts):
    # |G| of a 2nd-order section with ζ = 1e-4 has a peak of half-width ζ ω0 = 0.12 rad/s at 1234.5 rad/s
    w0, z = 1234.5, 1e-4
    g = control.ss(control.tf([w0**2], [1, 2 * z * w0, w0**2]))
    if ts is None:
        ref = 1 / (2 * z * math.sqrt(1 - z * z))  # analytic peak
        hi = 1e4
    else:
        g = control.c2d(g, ts, "zoh")
        ww = np.linspace(w0 - 2, w0 + 2, 400_001)  # brute force near the pole (spacing 1e-5 rad/s), on the TF
        tf = control.ss2tf(g)
        zz = np.exp(1j * ww * ts)
        ref = float(np.max(np.abs(np.polyval(tf.num[0][0], zz) / np.polyval(tf.den[0][0], zz))))
        hi = math.pi / ts
    assert T.peak_abs(g, 100.0, hi, ts) == pytest.approx(ref, rel=1e-6)
    coarse = np.logspace(2, math.log10(hi), 1000)  # a fixed grid misses it by orders of magnitude
    arg = np.exp(1j * coarse * ts) if ts else 1j * coarse
    assert np.max(np.abs(np.ravel(g(arg)))) < 0.2 * ref
    # a band that excludes the peak: the value at the band's edge
    assert T.peak_abs(g, 2000.0, 3000.0, ts) == pytest.approx(abs(np.ravel(g(np.exp(2000j * ts) if ts else 2000j))[0]),
                                                               rel=1e-9)


@pytest.mark.parametrize("text,word", [
    ("[tune]\nwo_range = [1]\n", "wo_range must be two numbers [lo, hi]"),
    ("[tune]\nwo_range = [1, \"a\"]\n", "tune.wo_range[1] must be a finite number"),
    ("[tune]\nn_grid = \"x\"\n", "n_grid must be an integer in [50, 10000]"),
    ("[tune]\nn_grid = 100.5\n", "n_grid must be an integer in [50, 10000]"),
    ("[tune]\nn_grid = 100000000\n", "n_grid must be an integer in [50, 10000]"),
    ("[tune]\nfree = \"wo\"\n", "tune.free must be a non-empty list of names among wo, wr, wc, b0"),
    ("[tune]\nn_starts = \"x\"\n", "tune.n_starts must be an integer in [1, 64]"),
    ("[tune]\nw_ref = \"fast\"\n", "w_ref must be a number in (0, 1e+06] rad/s"),
    ("[constraints]\nnoise_corner = true\n",
     "constraints.noise_corner must be a finite number, or false to switch it off"),
    ("[design]\nwc = \"x\"\n", "design.wc must be a number"),
    ("[design]\nwr = [\"x\"]\n", "design.wr must be a number or a list of numbers"),
])
def test_cli_bad_toml_values_are_named_on_one_line(tmp_path, capsys, text, word):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    assert main(["tune", str(f), "--no-simulate"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and word in err, err


@pytest.mark.parametrize("flags,word", [(["--free", "wo,"], "free must be a list"),
                                        (["--starts", "0"], "--starts must be an integer in [1, 64]"),
                                        (["--free", "wo,wo"], "free must be a list")])
def test_cli_bad_flags_are_named_on_one_line(capsys, flags, word):
    assert main(["tune", *flags, "--no-simulate"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and word in err, err


def test_build_returns_a_named_job(tmp_path):
    import argparse

    f = tmp_path / "job.toml"
    f.write_text('[design]\nwo = 120.0\n[tune]\nfree = ["wo"]\nn_starts = 3\nts = 0.002\n')
    ns = argparse.Namespace(file=str(f), min_disk_margin=None, min_gm_db=None, max_gm_lower_db=None, min_pm_deg=None,
                            noise_std=None, max_noise_rms=None, max_noise_gain_db=None, min_decay=0.3, ts=None,
                            objective=None, free=None, starts=None)
    job = build(ns)
    assert isinstance(job, TuneJob) and job.n_starts == 3 and job.design.wo == 120.0
    assert job.spec.free == ("wo",) and job.spec.ts == 0.002 and job.spec.min_decay == 0.3


def test_disk_guarantee_matches_python_control():
    L = Design().controller_ss() * Design().plant.state_space(1)
    dm, dgm, dpm = control.disk_margins(L, np.logspace(-2, 4, 20000))
    g = T.disk_gm_db(float(dm))
    assert isinstance(g, T.DiskGuarantee)
    assert g.gm_upper_db == pytest.approx(float(dgm), rel=1e-6) and g.gm_lower_db == -g.gm_upper_db
    assert g.pm_deg == pytest.approx(float(dpm), rel=1e-6)
    assert T.disk_gm_db(2.0).gm_upper_db == math.inf
    with pytest.raises(ValueError, match="alpha"):
        T.disk_gm_db(0.0)


def test_spec_docstring_states_the_noise_default():
    # the 50 dB and 0.2 1/s are the ECP 205a's plant file's, not the tuner's: TuneSpec() leaves them to the plant
    assert T.TuneSpec().max_noise_gain_db is T.FROM_PLANT and T.TuneSpec().min_decay is T.FROM_PLANT
    doc = " ".join(T.TuneSpec.__doc__.split())
    assert "the ECP 205a: 50 dB" in doc and "start design's peak + 6 dB" in doc
    assert T.resolve_spec(T.TuneSpec(), Plant(), Design()).max_noise_gain_db == 50.0
    assert "tried" not in T.__doc__


# -- hardening: infeasibility analysis independent of the start count ------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("kw,name,lo,hi", [({"min_decay": 3.0}, "decay", 1.3, 1.7),
                                           ({"min_pm_deg": 60.0}, "pm", 27.0, 31.0)])
def test_infeasibility_report_does_not_depend_on_the_start_count(kw, name, lo, hi):
    # with 2 starts the decay case used to be reported as "combination": the drop-one solves now start from
    # points that meet the other constraints (a deterministic set) and a failed solve is "unknown", not a conflict
    reports = {n: _infeasible(n, **kw) for n in (1, 2, 4)}
    for n, e in reports.items():
        assert e.constraint == name, (n, str(e))
        assert lo < e.best < hi, (n, e.best)
        assert e.best == pytest.approx(reports[1].best, rel=0.01), n
        assert f"best reachable {infeasibility.reach_text(e.best, 'min')}" in str(e) and e.design is not None


def test_failed_drop_one_solves_count_as_unknown(monkeypatch):
    # no drop-one solve converges: no constraint is named (and none is blamed on a "combination")
    monkeypatch.setattr(infeasibility, "CONVERGED", ())
    with pytest.raises(T.InfeasibleSpec) as ei:
        T.tune(T.TuneSpec(min_decay=3.0, n_grid=100), n_starts=1)
    e = ei.value
    assert e.constraint == "unknown" and math.isnan(e.best) and e.design is None
    assert "no single one is shown to be binding" in str(e) and len(str(e).splitlines()) == 1


def test_analysis_start_set_is_deterministic_and_independent_of_n_starts():
    prob = T.Problem(T.resolve_spec(T.TuneSpec(), Plant(), Design()), Design())
    a, b = infeasibility.analysis_points(prob), infeasibility.analysis_points(prob)
    assert len(a) == 1 + 8 * 8 and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    lo, hi = prob.bounds()
    assert all(np.all(x >= lo) and np.all(x <= hi) for x in a)
    np.testing.assert_allclose(np.exp(a[0]), [150.0, T.PAPER_WR], rtol=1e-12)


# -- hardening: None switches any constraint off ----------------------------------------------------------------
# field -> (the constraint it belongs to, the spec where it is on)
_SWITCHES = {
    "min_disk_margin": ("disk_margin", {}),
    "min_gm_db": ("gm_upper", {"min_gm_db": 3.0}),
    "max_gm_lower_db": ("gm_lower", {"max_gm_lower_db": -3.0}),
    "min_pm_deg": ("pm", {"min_pm_deg": 20.0}),
    "noise_std": ("noise_rms", {"noise_std": 1e-4}),
    "max_noise_rms": ("noise_rms", {"noise_std": 1e-4}),
    "max_noise_gain_db": ("noise_gain", {}),
    "noise_corner": ("noise_gain", {}),
    "min_decay": ("decay", {}),
    "max_wo_ts": ("wo_ts", {"ts": 1e-3}),
}


def test_every_constraint_field_has_a_switch():
    assert set(_SWITCHES) == set(T.CONSTRAINT_FIELDS)


@pytest.mark.parametrize("field", sorted(_SWITCHES))
def test_none_switches_the_constraint_off(field):
    name, on = _SWITCHES[field]
    d = Design()
    spec_on = T.resolve_spec(T.TuneSpec(n_grid=50, **on), d.plant, d)
    spec_off = spec_on.replace(**{field: None})
    assert getattr(spec_off, field) is None
    assert name in {c.name for c in T.constraint_values(d, spec_on)}
    assert name not in {c.name for c in T.constraint_values(d, spec_off)}
    if name == "wo_ts":  # a variable bound, not a constraint group: without it only the validity limit bounds wo
        bounds = [math.exp(T.Problem(s, d).bounds()[1][0]) for s in (spec_on, spec_off)]
        assert bounds == pytest.approx([600.0, 1000.0], rel=1e-12)
        return
    groups = [{g for g, _ in T.make_nlp(T.Problem(s, d), s.grid(), {"ref": 1.0, "d": 1.0, "lf": 1.0}).groups}
              for s in (spec_on, spec_off)]
    assert name in groups[0] and name not in groups[1]
    assert ("stability" in groups[1]) == (field == "min_decay")  # stability stays imposed without the decay margin


@pytest.mark.parametrize("field,kw", [("min_decay", {}), ("noise_corner", {}), ("max_noise_rms", {"noise_std": 1e-4}),
                                      ("max_wo_ts", {"ts": 1e-3})])
def test_tune_with_a_constraint_switched_off(field, kw):
    # these four raised TypeError when the CLI mapped `constraint = false` to None
    spec = T.TuneSpec(n_grid=100, **kw, **{field: None})
    res = T.tune(spec, n_starts=1)
    names = {c.name for c in res.constraints}
    assert _SWITCHES[field][0] not in names and "disk_margin" in names
    assert all(c.holds for c in res.constraints)
    assert margins(res.design, ts=spec.ts).stable


# -- hardening: size and magnitude limits ------------------------------------------------------------------------
@pytest.mark.parametrize("kw,word", [
    ({"n_grid": 100_000_000}, "n_grid"), ({"n_grid": 49}, "n_grid"), ({"n_grid": 100.0}, "n_grid"),
    ({"n_grid": True}, "n_grid"),
    ({"wo_range": (1.0, 1e308)}, "wo_range"), ({"wo_range": (math.nan, 10.0)}, "wo_range"),
    ({"wr_range": (10.0, 5.0)}, "wr_range"), ({"wr_range": (5.0, 5.0)}, "wr_range"),
    ({"wc_range": (-1.0, 5.0)}, "wc_range"), ({"wc_range": (1.0, 2e6)}, "wc_range"),
    ({"b0_range": (0.0, 1.0)}, "b0_range"), ({"b0_range": (1.0, math.inf)}, "b0_range"),
    ({"w_ref": 1e308}, "w_ref"), ({"w_d": 0.0}, "w_d"), ({"w_lf": -1.0}, "w_lf"), ({"w_ref": 1.000001e6}, "w_ref"),
    ({"noise_corner": 1e308}, "noise_corner"), ({"noise_corner": 0.0}, "noise_corner"),
    ({"ts": 1e308}, "ts"), ({"ts": 0.0}, "ts"), ({"ts": 10.5}, "ts"), ({"ts": math.inf}, "ts"),
    ({"min_decay": 1e308}, "min_decay"), ({"min_gm_db": 1e308}, "min_gm_db"), ({"min_gm_db": 1e-300}, "min_gm_db"),
    ({"max_gm_lower_db": -1e308}, "max_gm_lower_db"), ({"max_noise_gain_db": 1e308}, "max_noise_gain_db"),
    ({"noise_std": 1e308}, "noise_std"), ({"max_noise_rms": 1e308}, "max_noise_rms"),
    ({"min_pm_deg": 1e308}, "min_pm_deg"), ({"max_wo_ts": 1e308}, "max_wo_ts"),
    ({"min_disk_margin": 1e308}, "min_disk_margin"),
])
def test_spec_limits_are_named(kw, word):
    with pytest.raises(InputError, match=rf"^{word} must be") as ei:
        T.TuneSpec(**kw)
    assert len(str(ei.value).splitlines()) == 1


@pytest.mark.parametrize("kw", [{"n_grid": 50}, {"n_grid": 10_000}, {"n_grid": np.int64(80)}, {"w_ref": 1e6},
                                {"wo_range": (1e-3, 1e6)}, {"ts": 10.0, "wo_range": (0.01, 1.0)}])
def test_spec_limits_admit_their_ends(kw):
    spec = T.TuneSpec(**kw)
    for k, v in kw.items():
        assert getattr(spec, k) == v


@pytest.mark.parametrize("n", [0, 65, 1e308, 2.0, True])
def test_n_starts_limits(n):
    with pytest.raises(InputError, match=r"^n_starts must be an integer in \[1, 64\]"):
        T.tune(T.TuneSpec(), n_starts=n)


def test_b0_range_resulting_b0_is_checked():
    from eadrc.design.limits import LIMITS

    b, hi = Design().plant.b, LIMITS["b0"].hi
    with pytest.raises(InputError, match=rf"^b0_range must be in .*, {hi:g}\]".replace("+", r"\+")):
        T.Problem(T.resolve_spec(T.TuneSpec(free=("wo", "b0"), b0_range=(1.0, 2 * hi / b)), Plant(), Design()),
                  Design())


# -- any plant ---------------------------------------------------------------------------------------------------
from pathlib import Path  # noqa: E402

from eadrc.design import PAPER_WR, Chain, FrdPlant, Plant  # noqa: E402

from eadrc.plants import load_plant  # noqa: E402

BASELINE = json.loads((Path(__file__).parent / "data" / "ecp205a_tune_baseline.json").read_text())
STAND_IN = Chain(inertias=(0.0037, 0.0011), stiffness=(1.3,), damping=(0.002, 0.0015))


@pytest.mark.parametrize("case", BASELINE["cases"][:2], ids=lambda c: c["name"])
def test_ecp205a_through_the_general_path_gives_the_recorded_tuning(case):
    res = T.tune(T.TuneSpec(**case["spec"]), Design(), n_starts=case["n_starts"])
    d, ref = res.design, case["design"]
    assert d.wo == pytest.approx(ref["wo"], rel=1e-6) and d.wr[0] == pytest.approx(ref["wr"][0], rel=1e-6)
    assert d.wc == ref["wc"] and d.b0 == pytest.approx(ref["b0"], rel=1e-12)
    assert res.objective == pytest.approx(case["objective"], rel=1e-6)
    for c in res.constraints:
        assert c.value == pytest.approx(case["constraints"][c.name], rel=1e-5, abs=1e-6), c.name
    assert res.baseline_label == "hand tuning (paper)" and res.refinements == 0 and res.at_bounds == ()


def test_cli_tune_on_the_default_plant_gives_the_recorded_tuning(capsys):
    assert main(["tune", "--json", "--ts", "1e-3", "--no-simulate"]) == 0
    doc = json.loads(capsys.readouterr().out)
    ref = BASELINE["cli_tune_json_ts_1e-3"]
    assert doc["design"]["wo"] == pytest.approx(ref["design"]["wo"], rel=1e-6)
    assert doc["design"]["wr"][0] == pytest.approx(ref["design"]["wr"][0], rel=1e-6)
    assert doc["plant"]["kind"] == "chain" and doc["plant"]["input_limit"] == 2.0
    assert doc["discrete"]["u_max"] == 2.0 and doc["baseline"]["label"] == "hand tuning (paper)"
    assert doc["tune_settings"]["wo_range"] == [20.0, 1000.0] and doc["refinements"] == 0


@pytest.mark.parametrize("plant", [Plant(), load_plant("ecp205a")], ids=["Plant()", "ecp205a"])
def test_the_ecp205a_spec_comes_from_its_plant_defaults(plant):
    d = Design(plant=plant)
    s = T.resolve_spec(T.TuneSpec(), plant, d)
    tune = dict(plant.defaults.tune)
    assert s.is_resolved and not T.TuneSpec().is_resolved
    for key in ("wo_range", "wr_range", "wc_range", "w_ref", "w_d", "noise_corner", "max_noise_rms",
                "max_noise_gain_db", "min_decay"):
        assert getattr(s, key) == pytest.approx(tune[key], rel=1e-15), key
    assert s.w_lf == pytest.approx(0.2 * tune["w_d"]) and s.b0_range == (0.5, 2.0) and s.min_decay == 0.2
    assert s.max_noise_gain_db == 50.0 and tune["max_noise_gain_db"] == 50.0 and tune["min_decay"] == 0.2
    assert T.resolve_spec(s, plant, d) is s


def test_the_ecp205a_plant_file_gives_the_python_defaults():
    from eadrc.design.plants.ecp205a import ECP205A_DEFAULTS

    assert load_plant("ecp205a").defaults == ECP205A_DEFAULTS == Plant().defaults
    assert dict(ECP205A_DEFAULTS.tune)["max_noise_gain_db"] == 50.0 and dict(ECP205A_DEFAULTS.tune)["min_decay"] == 0.2


def _noise_peak_db_and_decay(d, ts, corner):
    """Independent of the tuner's verification path: python-control's closed loop of the sampled controller and
    the ZOH plant built here from the chain's state space; the peak of |Gn| on a dense grid above ``corner``."""
    gc = d.discretize(ts).controller_ss()
    gp = control.c2d(d.plant.state_space(), ts, "zoh")
    gn = control.feedback(gc, gp)
    w = np.geomspace(corner, math.pi / ts, 200_000)
    peak = float(np.max(np.abs(np.ravel(gn(np.exp(1j * w * ts))))))
    z = control.feedback(gc * gp, 1).poles()
    return 20 * math.log10(peak), -math.log(float(np.max(np.abs(z)))) / ts


def test_noise_gain_and_decay_rules_follow_the_start_design():
    d = Design(plant=STAND_IN.replace(input_limit=3.0), wc=6.0, wo=90.0, wr=(12.0,))
    s = T.resolve_spec(T.TuneSpec(ts=1e-3), d.plant, d)
    peak_db, decay = _noise_peak_db_and_decay(d, 1e-3, s.noise_corner)
    assert s.noise_corner == 45.0
    assert s.max_noise_gain_db == pytest.approx(peak_db + 6.0, abs=1e-3)  # the start design + 6 dB
    assert s.min_decay == pytest.approx(0.5 * decay, rel=1e-6)
    assert T.NOISE_GAIN_HEADROOM_DB == 6.0 and T.DECAY_FRACTION == 0.5
    # so the start design meets both with room; a given value, a plant default and false stay as they are
    cons = {c.name: c for c in T.constraint_values(d, s)}
    assert cons["noise_gain"].value == pytest.approx(peak_db, abs=1e-3) and cons["noise_gain"].holds
    assert cons["decay"].value == pytest.approx(decay, rel=1e-6) and cons["decay"].holds
    given = T.resolve_spec(T.TuneSpec(ts=1e-3, max_noise_gain_db=30.0, min_decay=None), d.plant, d)
    assert given.max_noise_gain_db == 30.0 and given.min_decay is None
    assert T.resolve_spec(T.TuneSpec(ts=1e-3, noise_corner=None), d.plant, d).max_noise_gain_db is None


def test_an_unstable_start_design_needs_a_noise_gain_bound_and_gets_stability_only():
    d = Design(plant=STAND_IN, wc=60.0, wo=20.0, wr=(12.0,))  # the observer slower than the loop: unstable
    assert not margins(d).stable
    assert np.max(control.feedback(d.controller_ss() * STAND_IN.state_space(), 1).poles().real) > 1.0
    with pytest.raises(InputError, match="^max_noise_gain_db must be given .*unstable"):
        T.resolve_spec(T.TuneSpec(), d.plant, d)
    s = T.resolve_spec(T.TuneSpec(max_noise_gain_db=40.0), d.plant, d)
    assert s.min_decay is None and "stability" in [c.name for c in (T.Stability.from_spec(s),)]


def test_the_rules_follow_a_plant_without_defaults():
    d = Design(plant=STAND_IN.replace(input_limit=3.0), wc=6.0, wo=90.0, wr=(12.0,))
    s = T.resolve_spec(T.TuneSpec(), d.plant, d)
    assert s.wo_range == pytest.approx((90 / 8, 720)) and s.wc_range == pytest.approx((1.5, 24.0))
    assert s.wr_range == pytest.approx((4.0, 36.0)) and s.w_ref == 12.0 and s.w_d == 3.0
    assert s.w_lf == pytest.approx(0.6) and s.noise_corner == 45.0 and s.max_noise_rms == pytest.approx(0.075)
    assert T.resolve_spec(T.TuneSpec(), STAND_IN, d.replace(plant=STAND_IN)).max_noise_rms is None  # no input limit
    # given values stay; GPIO without a resonance needs w_ref
    assert T.resolve_spec(T.TuneSpec(w_ref=7.0, wo_range=(10.0, 50.0)), d.plant, d).wo_range == (10.0, 50.0)
    g = as_design("gpio", plant=STAND_IN, wc=6.0, wo=90.0)  # unstable: no noise-gain rule, stability only
    with pytest.raises(InputError, match="^w_ref must be given"):
        T.resolve_spec(T.TuneSpec(free=("wo",), max_noise_gain_db=40.0), g.plant, g)
    sg = T.resolve_spec(T.TuneSpec(free=("wo",), w_ref=5.0, max_noise_gain_db=40.0), g.plant, g)
    assert sg.wr_range == pytest.approx((5 / 3, 15.0)) and sg.min_decay is None


def _two_mass_ss(p):
    # the drive's state space, written here from its parameters: x = (θm, θl, ωm, ωl), motor angle measured
    (jm, jl), (k,), (cs,) = p.inertias, p.stiffness, p.coupling_damping
    bm, bl = p.damping
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-k / jm, k / jm, -(bm + cs) / jm, cs / jm],
                  [k / jl, -k / jl, cs / jl, -(bl + cs) / jl]])
    return control.ss(A, [[0], [0], [1 / jm], [0]], [[1, 0, 0, 0]], 0)


@pytest.fixture(scope="module")
def two_mass():
    p = load_plant("two-mass")
    d = Design(plant=p, wc=2.0, wo=40.0, wr=(15.0,))
    spec = T.TuneSpec(ts=1e-3, min_disk_margin=0.35)
    return spec, d, T.tune(spec, d, n_starts=2)


def test_two_mass_drive_tunes_and_verifies(two_mass):
    spec, d, res = two_mass
    ts = spec.ts
    assert all(c.holds for c in res.constraints) and res.baseline_label == "start design"
    m = margins(res.design, ts=ts)
    assert m.stable and m.disk_margin >= 0.35 * (1 - 1e-6)
    # independent: python-control on the drive's own state space and the discrete controller
    L = res.design.discretize(ts).controller_ss() * control.c2d(_two_mass_ss(d.plant), ts, "zoh")
    dm, _, _ = control.disk_margins(L, np.logspace(-2, math.log10(math.pi / ts) - 1e-6, 40000))
    assert float(dm) >= 0.35 * (1 - 2e-3)
    assert np.max(np.abs(control.feedback(L, 1).poles())) < math.exp(-0.2 * ts)
    assert res.objective < 0.5 * res.baseline_objective


def test_two_mass_needed_a_refinement_where_the_exact_check_disagreed(two_mass):
    spec, d, res = two_mass
    assert 1 <= res.refinements <= T.VERIFY_REFINEMENTS and res.grid_points > spec.n_grid
    raw = T.tune(spec, d, n_starts=2, verify_result=False)  # the 300-point grid's design, unchecked
    dm = next(c for c in T.constraint_values(raw.design, spec) if c.name == "disk_margin")
    assert not dm.holds and dm.value < 0.35


def test_verification_failure_is_reported_as_infeasible_spec(two_mass, monkeypatch):
    from eadrc.analysis.tuning import solve

    spec, d, _ = two_mass
    monkeypatch.setattr(solve, "verification_frequencies", lambda *a: np.zeros(0))  # refinement cannot help
    monkeypatch.setattr(solve, "_tighten", lambda *a: [])  # nor can the targets
    # nor the infeasibility analysis, which runs next (it finds designs that meet the spec here)
    unknown = T.InfeasibleSpec("unknown", math.nan, math.nan, "no single one is shown to be binding")
    monkeypatch.setattr(solve, "analyse_infeasibility", lambda *a, **k: unknown)
    with pytest.raises(T.InfeasibleSpec) as ei:
        T.tune(spec, d, n_starts=2)
    e = ei.value
    assert e.constraint == "disk_margin" and e.bound == 0.35 and e.best < 0.35 and e.design is not None
    assert f"{e.best:.4g}" in str(e) and "3 grid refinements" in str(e)
    assert margins(e.design, ts=spec.ts).disk_margin == pytest.approx(e.best, rel=1e-9)


def test_the_issue_example_squeezed_two_mass_tunes_on_the_default_grid():
    d = Design(plant=STAND_IN, wc=8.0, wo=150.0, wr=(PAPER_WR,))
    spec = T.TuneSpec(min_disk_margin=0.25)
    res = T.tune(spec, d, n_starts=2)
    assert all(c.holds for c in res.constraints)
    L = res.design.controller_ss() * STAND_IN.state_space()
    dm, _, _ = control.disk_margins(L, np.logspace(-2, 4, 40000))
    assert float(dm) >= 0.25 * (1 - 2e-3)


def test_a_parameter_at_its_range_bound_is_reported(tmp_path, capsys):
    res = T.tune(T.TuneSpec(wo_range=(20.0, 120.0)), n_starts=1)
    assert [(p.name, p.side) for p in res.at_bounds] == [("wo", "upper")]
    assert res.design.wo == pytest.approx(120.0, rel=1e-6)
    assert res.to_dict()["at_bounds"][0]["range"] == pytest.approx([20.0, 120.0], rel=1e-12)
    f = tmp_path / "s.toml"
    f.write_text("[tune]\nwo_range = [20.0, 120.0]\nn_starts = 1\n")
    assert main(["tune", str(f), "--no-simulate"]) == 0
    out = capsys.readouterr().out
    assert "note: wo ends at its upper bound 120" in out
    base = next(x for x in out.splitlines() if x.startswith("baseline:"))
    assert base.startswith("baseline: wc=8 wo=150 ") and base.endswith("(the hand tuning (paper))")
    assert sum(x.startswith("baseline") for x in out.splitlines()) == 1 and out.count("grid: ") == 1


def test_cli_tune_with_a_plant_table(tmp_path, capsys):
    f = tmp_path / "two.toml"
    f.write_text('[plant]\nkind = "chain"\ninertias = [0.005, 0.005]\nstiffness = [700.0]\ncoupling_damping = [0.01]\n'
                 "input_limit = 14.0\n[design]\nwc = 2.0\nwo = 40.0\nwr = 15.0\n[constraints]\nmin_disk_margin = 0.35\n"
                 "[tune]\nn_starts = 2\nts = 0.001\n")
    assert main(["tune", str(f), "--json"]) == 0
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert cap.err.splitlines()[-1].startswith("eadrc: warning: no Exp1 comparison: ") and "--amplitude" in cap.err
    assert doc["plant"]["inertias"] == [0.005, 0.005] and doc["discrete"]["u_max"] == 14.0
    assert doc["baseline"]["label"] == "start design" and doc["refinements"] >= 1
    assert doc["tune_settings"]["wo_range"] == [5.0, 320.0] and doc["tune_settings"]["w_ref"] == 15.0
    assert all(c["value"] >= c["bound"] * (1 - 1e-6) for c in doc["constraints"] if c["kind"] == "min")


def _frd_of(plant, w):
    g = plant.frequency_response(w)
    return FrdPlant(w=tuple(w), mag=tuple(np.abs(g)), phase_deg=tuple(np.degrees(np.angle(g))), relative_degree=2,
                    integrators=plant.integrators, unstable_poles=0)


def test_frd_plant_refuses_what_needs_a_model_by_name():
    frd = _frd_of(Plant(), np.logspace(-2, 4, 600))
    d = Design(plant=frd, wc=8.0, wo=150.0, wr=(PAPER_WR,), b0=Plant().b)
    s = T.resolve_spec(T.TuneSpec(), frd, d)
    assert s.min_decay is None and [c.name for c in T.constraints_of(s)] == ["disk_margin", "noise_gain"]
    for kw, word in (({"min_decay": 0.2}, "min_decay"), ({"noise_std": 1e-4}, "noise_std"),
                     ({"objective": "ise"}, "objective 'ise'"), ({"w_lf": 1e-2}, "w_lf")):
        with pytest.raises(InputError, match=f"^{word}"):
            T.resolve_spec(T.TuneSpec(**kw), frd, d)
    assert s.band(frd)[0] >= 1e-2 and s.grid(frd)[-1] <= 1e4


def test_frd_tune_uses_the_measured_response():
    frd = _frd_of(Plant(), np.logspace(-2, 4, 600))
    d = Design(plant=frd, wc=8.0, wo=150.0, wr=(PAPER_WR,), b0=Plant().b)
    try:
        margins(d)
    except (InputError, NotImplementedError, AttributeError) as exc:
        pytest.skip(f"margins of an frd plant (the Nyquist count) not available yet: {exc}")
    spec = T.TuneSpec(max_noise_gain_db=50.0)  # the ECP 205a's bound (the frd plant has no defaults)
    res = T.tune(spec, d, n_starts=2)
    assert {c.name for c in res.constraints} == {"disk_margin", "noise_gain"}
    assert all(c.holds for c in res.constraints) and res.margins.stable
    # the measured response is the ECP 205a's: the tuned design is about the model's (decay aside)
    ref = T.tune(T.TuneSpec(min_decay=None), Design(), n_starts=2).design
    assert res.design.wo == pytest.approx(ref.wo, rel=0.02) and res.design.wr[0] == pytest.approx(ref.wr[0], rel=0.02)
    m = margins(res.design.replace(plant=Plant()))
    assert m.stable and m.disk_margin >= 0.45 * (1 - 5e-3)


def test_buck_dc_motor_tunes_and_verifies():
    p = load_plant("buck-dc-motor")
    d = as_design("reso", plant=p, wc=20.0, wo=1000.0, wr=(4 * math.pi,))  # a stable start (disk margin 0.67)
    res = T.tune(T.TuneSpec(min_disk_margin=0.3), d, n_starts=2)
    assert all(c.holds for c in res.constraints) and res.objective < res.baseline_objective
    num, den = p.num, p.den
    L = res.design.controller_ss() * control.ss(control.tf(num, den))
    dm, _, _ = control.disk_margins(L, np.logspace(-2, 5, 40000))
    assert float(dm) >= 0.3 * (1 - 2e-3)
    s = res.spec  # the rules: the start design's decay / 2, its noise peak + 6 dB
    assert np.max(control.feedback(L, 1).poles().real) < -s.min_decay * (1 - 1e-6)
    start = {c.name: c.value for c in res.baseline_constraints}
    assert s.min_decay == pytest.approx(0.5 * start["decay"], rel=1e-9)
    assert s.max_noise_gain_db == pytest.approx(start["noise_gain"] + 6.0, abs=1e-9)


def test_a_baseline_value_that_violates_its_bound_is_marked(capsys):
    from eadrc.reports import tune_report_lines

    assert main(["tune", "--json", "--min-disk-margin", "0.47", "--starts", "1", "--no-simulate"]) == 0
    doc = json.loads(capsys.readouterr().out)
    base = margins(Design()).disk_margin  # the hand tuning's own, by the margin finder: 0.4667 < 0.47
    assert base == pytest.approx(0.4667, abs=1e-3) and doc["baseline"]["violates"] == ["disk_margin"]
    dm, dm_b = doc["constraints"][0], doc["baseline"]["constraints"][0]
    assert dm["holds"] and dm["value"] >= 0.47 * (1 - 1e-6)
    assert not dm_b["holds"] and dm_b["value"] == pytest.approx(base, rel=1e-9)
    assert all(c["holds"] for c in doc["baseline"]["constraints"][1:])
    lines = tune_report_lines(doc)
    row = next(x for x in lines if x.startswith("disk_margin >= 0.47"))
    assert row.split()[-1] in (f"{dm_b['value']:.4g}*", "active") and f"{dm_b['value']:.4g}*" in row
    assert "* the baseline violates this bound" in lines
    assert not any("*" in x for x in lines if x.startswith(("noise_gain", "decay")))


def test_noise_units_follow_the_plant():
    from eadrc.analysis.tuning.result import _constraint_docs

    p = load_plant("buck-dc-motor")  # input V, output rad/s
    d = as_design("reso", plant=p, wc=50.0, wo=5000.0, wr=(4 * math.pi,))
    ts = 5e-5
    s = T.resolve_spec(T.TuneSpec(ts=ts, noise_std=1e-3, max_noise_rms=1.0), p, d)
    cons = {c.name: c for c in T.constraint_values(d, s)}
    assert cons["noise_rms"].unit == "V" and cons["decay"].unit == "1/s" and cons["disk_margin"].unit == ""
    # the RMS itself, independently: sigma^2 (Ts/pi) * integral of |Gn|^2 over the Nyquist band (python-control)
    gn = control.feedback(d.discretize(ts).controller_ss(), control.c2d(control.ss(control.tf(p.num, p.den)), ts))
    w = np.linspace(0.0, math.pi / ts, 400_001)
    g2 = np.abs(np.ravel(gn(np.exp(1j * w * ts)))) ** 2
    rms = 1e-3 * math.sqrt(ts / math.pi * float(np.sum((g2[1:] + g2[:-1]) / 2 * np.diff(w))))
    assert cons["noise_rms"].value == pytest.approx(rms, rel=1e-3)
    docs = {c["name"]: c for c in _constraint_docs(tuple(cons.values()))}
    assert docs["noise_rms"]["unit"] == "V" and docs["disk_margin"]["unit"] == "1"
    assert docs["noise_gain"]["unit"] == "dB"
    assert T.spec_units(p)["noise_std"] == "rad/s" and T.spec_units(Plant())["max_noise_rms"] == "N m"
    assert T.constraint_unit("noise_rms", p) == "V" and T.constraint_unit("noise_rms") == "input unit"
    with pytest.raises(InputError, match=r"^noise_std must be in \(0, 1000\] output unit \(rad for the ECP 205a\)"):
        T.TuneSpec(noise_std=0.0)
    with pytest.raises(InputError, match=r"^max_noise_rms must be in \(0, 1e\+09\] input unit \(N m for the ECP"):
        T.TuneSpec(max_noise_rms=-1.0)


def test_tune_help_names_the_plant_units(capsys):
    with pytest.raises(SystemExit):
        main(["tune", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "[rad]" not in text and "[N m]" not in text
    assert "sensor-noise std [output unit; rad for the ECP 205a]" in text and "bound [input unit]" in text
    assert "dB re 1 input unit per output unit" in text


def test_verification_failure_reports_the_best_value_among_designs_failing_that_constraint():
    from eadrc.analysis.tuning import solve
    from eadrc.analysis.tuning.base import ConstraintValue as CV

    spec = T.resolve_spec(T.TuneSpec(ts=1e-3), Plant(), Design())
    prob = T.Problem(spec, Design())
    d1, d2, d3 = (Design(wo=w) for w in (150.0, 160.0, 170.0))
    failures = [  # d1 fails the noise gain only (its disk margin 0.4663 meets 0.45): no evidence on the margin
        (d1, (CV("disk_margin", 0.45, 0.4663, "min", False), CV("noise_gain", 50.0, 51.0, "max", False, "dB"))),
        (d2, (CV("disk_margin", 0.45, 0.43, "min", False), CV("noise_gain", 50.0, 49.0, "max", False, "dB"))),
        (d3, (CV("disk_margin", 0.45, 0.44, "min", False), CV("noise_gain", 50.0, 52.0, "max", False, "dB")))]
    e = solve._verification_failure("disk_margin", spec, failures, prob)
    assert e.constraint == "disk_margin" and e.best == 0.44 and e.design is d3 and "best verified 0.44 " in str(e)
    e = solve._verification_failure("noise_gain", spec, failures, prob)
    assert e.best == 51.0 and e.design is d1 and "best verified 51 dB" in str(e)


@pytest.mark.slow
def test_buck_verification_failure_never_reports_a_best_that_meets_the_bound():
    p = load_plant("buck-dc-motor")
    d = as_design("reso", plant=p, wc=50.0, wo=10000.0, wr=(4 * math.pi,))
    # the bounds the tuner once gave every plant (50 dB, 0.2 1/s): the exact check keeps failing here
    spec = T.resolve_spec(T.TuneSpec(ts=5e-5, free=("wo", "wr", "wc"), max_noise_gain_db=50.0, min_decay=0.2), p, d)
    try:
        res = T.tune(spec, d, n_starts=2)
    except T.InfeasibleSpec as e:
        assert e.constraint not in ("unknown", "stability"), str(e)
        sense = {c.name: c.sense for c in T.CONSTRAINTS}[e.constraint]
        assert (e.best < e.bound) if sense == "min" else (e.best > e.bound), str(e)
        v = {c.name: c for c in T.constraint_values(e.design, spec)}[e.constraint]
        assert v.value == pytest.approx(e.best, rel=1e-9) and not v.holds
    else:
        assert all(c.holds for c in res.constraints)


def test_infeasibility_best_reachable_is_not_below_the_start_design():
    p = load_plant("buck-dc-motor")
    d = as_design("reso", plant=p, wc=50.0, wo=5000.0, wr=(4 * math.pi,))
    # the bounds the tuner once gave every plant (with the rules, 55.3 dB, the disk margin 0.3 is reachable)
    spec = T.resolve_spec(T.TuneSpec(ts=5e-5, free=("wo",), min_disk_margin=0.3, max_noise_gain_db=50.0,
                                     min_decay=0.2), p, d)
    start = {c.name: c for c in T.constraint_values(d, spec)}  # the start design meets all but the disk margin
    assert [n for n, c in start.items() if not c.holds] == ["disk_margin"] and margins(d, ts=5e-5).stable
    with pytest.raises(T.InfeasibleSpec) as ei:
        T.tune(spec, d, n_starts=2)
    e = ei.value
    # both the disk margin and the noise gain are shown unreachable with the others imposed; the one furthest
    # (relatively) from its bound is named, the other listed
    assert e.constraint in ("disk_margin", "noise_gain")
    if e.constraint == "noise_gain":
        assert "also not reachable with the others imposed: disk_margin" in str(e)
    else:  # never below a design known to meet the others (the start design; its wo through exp(log wo))
        assert e.bound == 0.3 and start["disk_margin"].value * (1 - 1e-5) <= e.best < 0.3
    sense = {c.name: c.sense for c in T.CONSTRAINTS}[e.constraint]
    assert f"best reachable {infeasibility.reach_text(e.best, sense)}" in str(e)
    # the reported design meets the others and reaches the reported value on the verification path
    got = {c.name: c for c in T.constraint_values(e.design, spec)}
    assert got[e.constraint].value == pytest.approx(e.best, rel=1e-9) and not got[e.constraint].holds
    assert all(c.holds for n, c in got.items() if n != e.constraint)


def test_constraints_from_table_is_public_and_robust_uses_it():
    import inspect

    from eadrc.cli import CliError
    from eadrc.commands import robust
    from eadrc.commands.tunekeys import constraints_from_table

    kw, names = constraints_from_table({"min_disk_margin": 0.4, "max_noise_gain_db": False, "min_decay": 1})
    assert kw == {"min_disk_margin": 0.4, "max_noise_gain_db": None, "min_decay": 1.0}
    assert isinstance(kw["min_decay"], float) and names["min_decay"] == "constraints.min_decay"
    with pytest.raises(CliError, match=r"^unknown key constraints.min_dsk \(allowed: min_disk_margin,"):
        constraints_from_table({"min_dsk": 0.4})
    with pytest.raises(CliError, match="^constraints.min_pm_deg must be a finite number, or false"):
        constraints_from_table({"min_pm_deg": math.inf})
    src = inspect.getsource(robust)
    assert "_file_values" not in src and "constraints_from_table" in src


def test_exp1_comparison_uses_one_reference_for_both_designs():
    from types import SimpleNamespace

    from eadrc.analysis.time.experiments import run_experiment

    p = load_plant("two-mass")  # no reference_hz: the reference is w_ref/2π for both designs
    assert p.defaults.reference_hz is None
    tuned = Design(plant=p, wc=2.0, wo=40.0, wr=(15.0,))
    base = tuned.replace(wr=(25.0,))
    spec = T.resolve_spec(T.TuneSpec(ts=1e-3), p, tuned)
    assert spec.w_ref == 15.0
    cmp = T.exp1_comparison(SimpleNamespace(design=tuned, baseline=base, spec=spec), amplitude=0.1)
    assert cmp.reference_hz == pytest.approx(15.0 / (2 * math.pi), rel=1e-15)

    def own(d, hz):
        r = run_experiment("exp1", observer="reso", wc=d.wc, wo=d.wo, wr=d.wr[0], b0=d.b0, ts=1e-3, jit=True,
                           progress=False, plant=p, amplitude=0.1, reference_hz=hz)
        return r.runs[0].result.metrics.to_dict()["rms_error_ss"]

    assert cmp.baseline["rms_error_ss"] == pytest.approx(own(base, cmp.reference_hz), rel=1e-9)
    # the baseline's resonance (25 rad/s) is not at the reference: it does not track it perfectly ...
    assert cmp.baseline["rms_error_ss"] > 100 * cmp.tuned["rms_error_ss"]
    # ... though at its own frequency it would (the comparison the old code made)
    assert own(base, 25.0 / (2 * math.pi)) < 1e-2 * cmp.baseline["rms_error_ss"]


def test_the_report_has_one_baseline_line_with_its_label_and_the_grid():
    from eadrc.reports import tune_report_lines

    m = {k: 1.0 for k in ("disk_margin", "gm_upper_db", "gm_lower_db", "pm_deg", "delay_margin_s")}
    des = {"wc": 2.0, "wo": 40.0, "wr": [15.0], "b0": 200.0, "ts": 1e-3}
    doc = {"design": des, "margins": m, "objective": 0.3, "objective_terms": {"ref": 0.1}, "constraints": [],
           "solve_time_s": 1.0, "starts": 2, "grid_points": 413, "refinements": 1,
           "at_bounds": [{"name": "wr", "side": "lower", "value": 5.0, "range": [5.0, 45.0]}],
           "baseline": {"label": "start design", "design": des, "margins": m, "objective": 3.0, "constraints": []}}
    lines = tune_report_lines(doc)
    assert lines[1] == "baseline: wc=2 wo=40 wr=[15.0] rad/s b0=200 rad/(s^2 N m) (the start design)"
    assert "grid: 413 points, 1 refinement(s) where the exact check disagreed with it" in lines
    assert lines[-1].startswith("note: wr ends at its lower bound 5 (range 5 ... 45)")
    assert sum(x.startswith("baseline") for x in lines) == 1


def _tune_args(*argv):
    import argparse

    from eadrc.commands import tune as tune_cmd

    sub = argparse.ArgumentParser().add_subparsers()
    tune_cmd.register(sub)
    return sub.choices["tune"].parse_args(list(argv))


def test_design_flags_override_the_toml_design(tmp_path):
    f = tmp_path / "job.toml"
    f.write_text('[design]\nobserver = "reso"\nwc = 6.0\nwo = 120.0\nwr = 12.0\n')
    job = build(_tune_args(str(f), "--wo", "90", "--b0", "250"))
    assert (job.design.wc, job.design.wo, job.design.wr, job.design.b0) == (6.0, 90.0, (12.0,), 250.0)
    job = build(_tune_args(str(f), "--observer", "gpio"))
    assert job.design.observer.name == "gpio" and job.spec.free == ("wo",) and job.design.wo == 120.0
    job = build(_tune_args("--plant", "two-mass", "--wc", "2", "--wo", "40", "--wr", "15"))
    assert (job.design.wc, job.design.wo, job.design.wr) == (2.0, 40.0, (15.0,))
    assert job.design.plant == load_plant("two-mass") and job.design.b0 == pytest.approx(1 / 0.005, rel=1e-12)


@pytest.mark.slow
def test_cli_tune_two_mass_from_design_flags_equals_the_library(capsys):
    argv = ["tune", "--plant", "two-mass", "--wc", "2", "--wo", "40", "--wr", "15", "--ts", "1e-3",
            "--min-disk-margin", "0.35"]
    assert main([*argv, "--json", "--no-simulate"]) == 0
    doc = json.loads(capsys.readouterr().out)
    start = Design(plant=load_plant("two-mass"), wc=2.0, wo=40.0, wr=(15.0,))
    res = T.tune(T.TuneSpec(ts=1e-3, min_disk_margin=0.35), start, n_starts=4)
    assert doc["design"]["wo"] == pytest.approx(res.design.wo, rel=1e-9)
    assert doc["design"]["wr"][0] == pytest.approx(res.design.wr[0], rel=1e-9)
    assert doc["baseline"]["design"]["wo"] == 40.0 and all(c["holds"] for c in doc["constraints"])
    assert margins(res.design, ts=1e-3).disk_margin >= 0.35 * (1 - 1e-6)
