"""Frequency-adaptive RESO: rescheduling accuracy, C bit for bit, Exp5 targets, frozen margins, LMI certificate."""

from __future__ import annotations

import math
import shutil
import subprocess

import control
import numpy as np
import pytest
from eadrc.codegen import write
from eadrc.codegen.adaptive import emit_adaptive
from eadrc.design import Design, InputError
from eadrc.design.adaptive import (
    AdaptiveDesign,
    AdaptiveOps,
    AdaptiveSettings,
    adaptive_step_program,
    initial_state,
    step,
)
from test_codegen import F32_OPS, WARN

GCC = shutil.which("gcc")
f32 = np.float32


@pytest.fixture(scope="module")
def ad():
    return AdaptiveDesign.from_design(Design(), 1e-3, u_max=2.0)


def test_scheduled_coefficients_equal_fresh_designs(ad):
    """At random ω_r in the range the polynomials give the discretised design's Ad, Lc, Kw (independent path:
    expm, pole placement and Francis solve of a new design)."""
    rng = np.random.default_rng(3)
    for w in rng.uniform(ad.settings.wr_min, ad.settings.wr_max, 5):
        Ad, _, Lc, Kw = ad.frozen_matrices(w)
        dd = Design(wr=(w,)).discretize(1e-3)
        for got, ref in ((Ad, dd.Ad), (Lc, dd.Lc), (Kw, dd.Kw)):
            assert np.max(np.abs(got - ref)) <= 1e-9 * np.max(np.abs(ref))
        # the internal model of the scheduled controller: poles at exp(±j·w·Ts) and z = 1
        Ac, *_ = ad.frozen_controller_matrices(w)
        z = np.linalg.eigvals(Ac)
        assert np.min(np.abs(z - np.exp(1j * w * 1e-3))) < 1e-9
        assert np.min(np.abs(z - 1.0)) < 1e-9


def _sine_errors(n, f_hz):
    t = np.arange(n) * 1e-3
    return 0.004 * np.sin(2 * np.pi * f_hz * t)


@pytest.mark.skipif(GCC is None, reason="gcc not found on PATH")
@pytest.mark.parametrize("precision", ["double", "float"])
def test_c_is_the_program_bit_for_bit(tmp_path, ad, precision):
    """Open loop in e: the double C equals the Python reference, the float C the program in float32 (command,
    status, ω̂_r and every coefficient), through many updates and saturations."""
    n = 6000
    rng = np.random.default_rng(1)
    errs = _sine_errors(n, 2.0) + 0.003 * rng.standard_normal(n)
    errs[100:103] = [math.nan, 1e30, -math.inf]
    write(emit_adaptive(ad, name="a", precision=precision), tmp_path)
    (tmp_path / "h.c").write_text(
        '#include <stdio.h>\n#include "a.h"\nint main(void){ a_state s; double e; int i; a_init(&s);\n'
        ' while (scanf("%lf", &e) == 1) { const a_real u = a_step(&s, (a_real)e);\n'
        '  printf("%.17g %u", (double)u, s.status);\n'
        '  for (i = 0; i < A_N_EST; ++i) printf(" %.17g", (double)s.est[i]);\n'
        '  for (i = 0; i < A_N_COEFS; ++i) printf(" %.17g", (double)s.coef[i]);\n'
        '  printf("\\n"); } return 0; }\n')
    exe = tmp_path / "h"
    res = subprocess.run([GCC, *WARN, "-O2", "-o", str(exe), str(tmp_path / "h.c"), str(tmp_path / "a.c")],
                         capture_output=True, text=True)
    assert res.returncode == 0 and res.stderr == "", res.stderr
    out = subprocess.run([str(exe)], input="\n".join(repr(float(e)) for e in errs) + "\n", capture_output=True,
                         text=True, timeout=60).stdout
    C = np.array([[float(v) for v in ln.split()] for ln in out.splitlines()])
    rows = []
    if precision == "double":
        st = initial_state(ad)
        for e in errs:
            st = step(ad, st, float(e))
            rows.append([st.u, st.status, *st.est, *st.coef])
    else:
        def clamp32(_n, v, lo, hi):
            v = v if math.isinf(lo) else max(v, f32(lo))
            return v if math.isinf(hi) else min(v, f32(hi))
        ops = AdaptiveOps(step=F32_OPS, clamp=clamp32)
        st0 = initial_state(ad)
        x, u, est, coef = [f32(v) for v in st0.x], f32(st0.u), [f32(v) for v in st0.est], [f32(v) for v in st0.coef]
        with np.errstate(all="ignore"):
            for e in errs:
                o = adaptive_step_program(ad, x, u, est, coef, f32(e), ops)
                x, u, est, coef = list(o.x), o.u, list(o.est), list(o.coef)
                rows.append([float(u), o.status, *map(float, est), *map(float, coef)])
    P = np.array(rows)
    np.testing.assert_array_equal(C, P)
    assert np.mean(P[:, 1] == 2) > 0.01  # saturated sometimes
    assert len(np.unique(P[:, 5])) > 50  # ω̂_r moved (many distinct estimates)


def test_estimator_tracks_a_switched_frequency_in_a_linear_loop(ad):
    """Linear nominal plant (ZOH), reference 0.5 rad at 2.44 Hz then 1.8 Hz: ω̂_r within 1 % of 2π·1.8 after 4 s,
    and the tracking error then close to the exact internal model's."""
    from eadrc.design.discrete import zoh

    Ap, Bp, Cp = ad.design.plant.matrices()
    Apd, Bpd = zoh(Ap, Bp.reshape(-1), 1e-3)
    st, x, ph, wr, es = initial_state(ad), np.zeros(Apd.shape[0]), 0.0, [], []
    for k in range(9000):
        t = k * 1e-3
        ph += 2 * np.pi * (2.44 if t < 3 else 1.8) * 1e-3
        e = 0.5 * math.sin(ph) * min(1.0, t) - float(Cp.reshape(-1) @ x)
        st = step(ad, st, e)
        x = Apd @ x + Bpd * st.u
        wr.append(st.wr)
        es.append(e)
    wr = np.array(wr)
    assert abs(wr[2900] / (2 * np.pi * 2.44) - 1) < 0.01
    assert np.all(np.abs(wr[7000:] / (2 * np.pi * 1.8) - 1) < 0.01)
    assert np.sqrt(np.mean(np.square(es[-1000:]))) < 1e-3


def test_settings_are_validated():
    with pytest.raises(InputError, match="wr_min must be < wr_max"):
        AdaptiveSettings(wr_min=20.0, wr_max=10.0)
    with pytest.raises(InputError, match="update_period must be an integer in"):
        AdaptiveSettings(update_period=0)
    with pytest.raises(InputError, match=r"must lie in \[wr_min, wr_max\]"):
        AdaptiveDesign.from_design(Design(), 1e-3, AdaptiveSettings(wr_min=20.0, wr_max=30.0))
    with pytest.raises(InputError, match="exactly one resonance"):
        from eadrc.design import as_design
        AdaptiveDesign.from_design(as_design("gpio"), 1e-3)


def test_a_range_with_an_unstable_frozen_loop_is_refused():
    """[5, 400] rad/s at update_period 1 (wr_max far above the loop's bandwidth) and a slow observer (wo = 30)
    over the default range: the frozen loop is unstable at some ω_r of the range, checked independently with
    python-control's poles of the loop built from a fresh design at the worst ω_r the error names."""
    import re

    cases = ((Design(), AdaptiveSettings(wr_min=5.0, wr_max=400.0, update_period=1)),
             (Design(wo=30.0), AdaptiveSettings()))
    for design, st in cases:
        with pytest.raises(InputError, match=r"unstable at wr = ") as exc:
            AdaptiveDesign.from_design(design, 1e-3, st)
        w = float(re.search(r"unstable at wr = ([0-9.e+-]+)", str(exc.value)).group(1))
        assert st.wr_min <= w <= st.wr_max
        dd = design.replace(wr=(w,)).discretize(1e-3)
        Ac, Bc, Cc, Dc = dd.controller_matrices()
        Ap, Bp, Cp = design.plant.matrices()
        Gp = control.c2d(control.ss(Ap, Bp.reshape(-1, 1), Cp.reshape(1, -1), 0), 1e-3, "zoh")
        K = control.ss(Ac, Bc, Cc, np.atleast_2d(Dc), 1e-3)
        assert np.max(np.abs(control.poles(control.feedback(Gp * K)))) > 1.0
        AdaptiveDesign.from_design(design, 1e-3, st, check_stability=False)  # the check alone refused it


def test_frozen_margins_against_python_control(ad):
    """The frozen-ω_r phase margin (the project's margins of an exact design) is the one of the loop built with
    python-control from the step's scheduled coefficients, at the reported crossover."""
    from eadrc.analysis.time.adaptive import frozen_margins

    fm = frozen_margins(ad, 3)
    for w, m in zip(fm.wr, fm.margins, strict=True):
        Ac, Bc, Cc, Dc = ad.frozen_controller_matrices(w)
        Ap, Bp, Cp = ad.design.plant.matrices()
        Gp = control.c2d(control.ss(Ap, Bp.reshape(-1, 1), Cp.reshape(1, -1), 0), 1e-3, "zoh")
        L = control.ss(Ac, Bc, Cc, [[Dc]], 1e-3) * Gp
        assert m.stable
        z = np.exp(1j * m.w_gc * 1e-3)  # the crossover the project reports, on the scheduled loop
        val = complex(L(z)[0, 0]) if np.ndim(L(z)) else complex(L(z))
        assert abs(val) == pytest.approx(1.0, abs=1e-6)
        assert 180.0 - abs(math.degrees(np.angle(val))) == pytest.approx(m.pm_deg, abs=1e-4)
    r = fm.ranges()
    assert 20 < r["pm_deg"][0] <= r["pm_deg"][1] < 35 and r["radius"][1] < 1


@pytest.mark.slow
def test_lyapunov_certificate_over_the_range(ad):
    """A common quadratic Lyapunov function exists over [wr_min, wr_max]; checked again on a dense grid of
    the exact (scheduled) loop matrices, not only at the SDP's vertices."""
    import scipy.linalg  # noqa: F401
    from eadrc.analysis.time.adaptive import lyapunov_certificate

    c = lyapunov_certificate(ad)
    assert c.found and c.worst_eig < 0 and c.rho < 1
    mid = ad.frozen_loop_matrix(ad.wr0)
    import scipy.linalg as sl
    P0 = sl.solve_discrete_lyapunov((mid / c.rho).T, np.eye(mid.shape[0]))
    Lm = np.linalg.cholesky(0.5 * (P0 + P0.T))
    Li = np.linalg.inv(Lm.T)
    lmin = np.min(np.linalg.eigvalsh(c.P))
    for w in np.linspace(ad.settings.wr_min, ad.settings.wr_max, 101):
        A = Lm.T @ ad.frozen_loop_matrix(w) @ Li
        assert np.max(np.linalg.eigvalsh(A.T @ c.P @ A - c.rho**2 * c.P)) < 0 * lmin


@pytest.mark.slow
def test_exp5_meets_its_targets():
    from eadrc.analysis.time.adaptive import run_exp5

    out = run_exp5(drift=True)
    m = {r.label: r for r in out.runs + out.drift}
    fixed, oracle, adapt = (m[k].result.metrics for k in ("reso-fixed", "reso-oracle", "reso-adaptive"))
    assert adapt.rms_error_ss <= 2 * oracle.rms_error_ss
    assert adapt.rms_error_ss <= 0.2 * fixed.rms_error_ss
    assert m["reso-adaptive"].wr_settle_s <= 3.0
    assert abs(m["reso-adaptive"].wr_final / (2 * np.pi * 1.8) - 1) < 0.02
    assert abs(adapt.control_noise_rms / fixed.control_noise_rms - 1) <= 0.1
    d = m["drift reso-adaptive"].result.metrics
    assert d.rms_error_ss <= 0.2 * m["drift reso-fixed"].result.metrics.rms_error_ss
    # settled: the last excursion from ±2 % of f(t). The switch's is after the switch (both measures agree);
    # the drift's estimate follows the chirp inside the band, its only excursion is the start-up (about 0.3-1.6 s),
    # which the figure must not hide behind "0.00 s after the chirp"
    sw, dr = m["reso-adaptive"], m["drift reso-adaptive"]
    assert sw.wr_settled_at_s == pytest.approx(10.0 + sw.wr_settle_s, abs=1e-9)
    assert dr.wr_settle_s == 0.0 and 0.5 < dr.wr_settled_at_s < 3.0


def test_exp5_plot_and_csv(tmp_path, capsys):
    """``--plot`` and ``--csv`` of exp5: the figure is a PNG; the CSV's last 10 s of e give the JSON's
    rms_error_ss of every run (recomputed from the written signals), and its wr_hat the adaptive run's wr_final."""
    import csv
    import json

    from eadrc.cli import main

    png, table = tmp_path / "e5.png", tmp_path / "e5.csv"
    assert main(["simulate", "--experiment", "exp5", "--duration", "11.5", "--plot", str(png), "--csv", str(table),
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    with open(table, newline="") as fh:
        rows = list(csv.reader(fh))
    # the column names of the other experiments' files (exp1: t, theta1, ...), one name per run
    assert rows[0] == ["case", "run", "t", "r", "f_ref", "theta1", "e", "u", "wr_hat"]
    data: dict = {}
    for case, run, t, r, f, th, e, _u, wr in rows[1:]:
        data.setdefault((case, run), []).append((float(t), float(r), float(f), float(th), float(e),
                                                 math.nan if wr == "" else float(wr)))
    assert len(data) == 8 and all(len(v) == 11500 for v in data.values())
    assert len({run for _case, run in data}) == 8
    from eadrc.analysis.time.adaptive import settled_at

    for part, case in (("runs", "switch"), ("drift", "drift")):
        for run in doc[part]:
            name = run["label"].replace(" ", "-")
            assert name.startswith("drift-") == (case == "drift")
            a = np.array(data[(case, name)])
            assert np.allclose(a[:, 4], a[:, 1] - a[:, 3], rtol=0, atol=1e-12)  # e = r - theta1
            ss = a[:, 0] >= 1.5 - 1e-9
            assert np.sqrt(np.mean(a[ss, 4] ** 2)) == pytest.approx(run["metrics"]["rms_error_ss"], rel=2e-3)
            if run.get("wr_final") is not None:
                assert a[-1, 5] == run["wr_final"]
                # from the written signals: the last time outside ±2 % of f(t), start-up included
                at = settled_at(a[:, 0], a[:, 5], 2 * np.pi * a[:, 2])
                expected = None if math.isinf(at) else pytest.approx(at, abs=1.5e-6)  # t written with 6 decimals
                assert run["wr_settled_at_s"] == expected
    # identify reads one run of the file by its name
    assert main(["identify", str(table), "--column", "e", "--run", "drift-reso-adaptive", "--json"]) == 0
    ident = json.loads(capsys.readouterr().out)
    assert ident["source"].endswith("(run 'drift-reso-adaptive')") and ident["fs"] == pytest.approx(1000.0)
    switch = np.array(data[("switch", "reso-oracle")])
    assert np.all(np.abs(switch[switch[:, 0] > 10.1, 5] / (2 * np.pi) - 1.8) < 1e-9)  # the oracle's given value


def test_frozen_margins_figure(ad):
    """The margins figure plots the computed numbers: its lines are the FrozenMargins columns."""
    import matplotlib

    matplotlib.use("Agg")
    from eadrc.analysis.plots.adaptive import plot_frozen_margins
    from eadrc.analysis.time.adaptive import frozen_margins

    fm = frozen_margins(ad, 4)
    fig = plot_frozen_margins(fm)
    ax = fig.axes
    assert [a.get_ylabel() for a in ax] == ["phase margin [deg]", "gain margin [dB]", "disk margin [1]",
                                            "largest closed-loop |z| [1]"]
    np.testing.assert_array_equal(ax[0].lines[0].get_ydata(), fm.column("pm_deg"))
    np.testing.assert_array_equal(ax[3].lines[0].get_ydata(), fm.radius)
    assert np.all(ax[3].lines[0].get_ydata() < 1.0)
