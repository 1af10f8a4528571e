"""The figures build headless and show what they claim: the marks sit where the MarginResult says, the disk is the
one the disk margin certifies, e is drawn over ê, the zoom covers two reference periods, titles name the design."""

from __future__ import annotations

import math
import os

os.environ["MPLBACKEND"] = "Agg"  # before pyplot is imported (headless)

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from eadrc.analysis.frequency import loop_response, margins  # noqa: E402
from eadrc.analysis.plots import frequency as pf  # noqa: E402
from eadrc.analysis.plots import time as pt  # noqa: E402
from eadrc.analysis.time.experiments import run_experiment  # noqa: E402
from eadrc.design import InputError, as_design  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from eadrc.cli import main  # noqa: E402

DESIGN_TEXT = ("RESO", "ωc=8", "ωo=150", "ωr=15.33", "b0=270.3")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def design():
    return as_design("reso", wc=8, wo=150)


@pytest.fixture(scope="module", params=[None, 1e-3], ids=["continuous", "sampled"])
def loop_case(request, design):
    return design, margins(design, ts=request.param), request.param


def _by_gid(ax, gid):
    return [a for a in ax.get_children() if a.get_gid() == gid]


# ---------------------------------------------------------------------------------------------------------------
# Bode
def test_bode_marks_come_from_the_margin_result(loop_case):
    d, r, ts = loop_case
    a1, a2 = pf.loop_bode_plot(d, r)
    # the −180° line, and every −180° + 360°·k line is one of that family
    levels = [ln.get_ydata()[0] for ln in _by_gid(a2, "phase-180")]
    assert -180.0 in levels
    assert all(abs((lv + 180.0) % 360.0) < 1e-12 for lv in levels)
    # the gain crossover: a marker at 0 dB whose x is MarginResult.w_gc
    (gc,) = _by_gid(a1, "w_gc")
    assert gc.get_xdata()[0] == r.w_gc and gc.get_ydata()[0] == 0.0
    # the PM arrow: from a −180° line, PM long, at w_gc
    (pm,) = _by_gid(a2, "pm")
    assert pm.xy[0] == r.w_gc and pm.xy[1] - pm.xyann[1] == pytest.approx(r.pm_deg, abs=1e-9)
    assert abs((pm.xyann[1] + 180.0) % 360.0) < 1e-9
    # +GM / −GM arrows at the first phase crossing above / the last below w_gc, from |W| to 0 dB
    ph = [c for c in r.crossings if c.kind == "phase"]
    up = next(c for c in ph if c.omega > r.w_gc)
    lo = [c for c in ph if c.omega < r.w_gc][-1]
    for gid, c, gm in (("gm+", up, r.gm_upper_db), ("gm-", lo, r.gm_lower_db)):
        (arrow,) = _by_gid(a1, gid)
        assert arrow.xy == (c.omega, 0.0) and arrow.xyann == (c.omega, -gm)
    assert r.gm_upper_db > 0 > r.gm_lower_db
    # every drawn phase crossing marked on a −180° line
    (marks,) = _by_gid(a2, "phase-crossing")
    drawn = [c.omega for c in ph if c.omega <= a2.get_xlim()[1]]
    assert sorted(marks.get_xdata()) == pytest.approx(sorted(drawn))
    assert all(abs((y + 180.0) % 360.0) < 1e-9 for y in marks.get_ydata())
    # the title names the design and the margins
    title = a1.get_title()
    for s in (*DESIGN_TEXT, "continuous" if ts is None else "Ts=1 ms", f"PM={r.pm_deg:.1f}°"):
        assert s in title
    assert a1.get_ylabel() == "|W| [dB]" and a2.get_ylabel() == "arg W [deg]" and a2.get_xlabel() == "ω [rad/s]"


def test_bode_refuses_a_result_of_another_loop(design):
    r = margins(design)
    with pytest.raises(InputError, match="result"):
        pf.loop_bode_plot(as_design("reso", wc=8, wo=100), r)
    with pytest.raises(InputError, match="ts"):
        pf.loop_bode_plot(design, r, ts=1e-3)


def test_bode_of_an_unstable_loop_has_no_marks():
    d = as_design("reso", wc=8, wo=20)
    r = margins(d)
    assert not r.stable
    a1, a2 = pf.loop_bode_plot(d, r, omega=np.geomspace(1, 1e3, 300))
    assert not _by_gid(a1, "w_gc") and "unstable" in a1.get_title()


# ---------------------------------------------------------------------------------------------------------------
# Nyquist
@pytest.mark.parametrize("alpha", [0.1, 0.4667, 1.0, 1.9])
def test_disk_exclusion_formula(alpha):
    c, rad = pf.disk_exclusion(alpha)
    assert c - rad == pytest.approx(-(1 + alpha / 2) / (1 - alpha / 2))
    assert c + rad == pytest.approx(-(1 - alpha / 2) / (1 + alpha / 2))
    # on its boundary |S − T| = |(1 − W)/(1 + W)| = 2/α
    w = c + rad * np.exp(1j * np.linspace(0, 2 * np.pi, 37))
    assert np.abs((1 - w) / (1 + w)) == pytest.approx(2 / alpha)


def test_disk_exclusion_rejects_alpha_outside_0_2():
    for a in (0.0, 2.0, -1.0):
        with pytest.raises(ValueError, match="alpha"):
            pf.disk_exclusion(a)


def test_nyquist_disk_unit_circle_and_minus_one(loop_case):
    d, r, ts = loop_case
    a1, a2 = pf.nyquist_plot(d, r)
    (disk,) = _by_gid(a2, "disk")
    assert isinstance(disk, Circle)
    alpha = r.disk_margin
    assert disk.center == pytest.approx((-(4 + alpha**2) / (4 - alpha**2), 0.0))
    assert disk.radius == pytest.approx(4 * alpha / (4 - alpha**2))
    # the certificate: W stays out of the disk (and touches it near disk_omega)
    w = np.geomspace(0.5, 0.999 * (math.pi / ts if ts else 1e4), 4000)
    W = loop_response(d, w, ts=ts)
    dist = np.abs(W - disk.center[0])
    assert np.nanmin(dist) >= disk.radius * (1 - 1e-6)
    touch = abs(loop_response(d, [r.disk_omega], ts=ts)[0] - disk.center[0])
    assert touch == pytest.approx(disk.radius, rel=1e-6)
    for ax in (a1, a2):
        (uc,) = _by_gid(ax, "unit-circle")
        assert np.hypot(uc.get_xdata(), uc.get_ydata()) == pytest.approx(1.0)
        (m1,) = _by_gid(ax, "minus-one")
        assert (m1.get_xdata()[0], m1.get_ydata()[0]) == (-1.0, 0.0)
    x0, x1 = a2.get_xlim()
    y0, y1 = a2.get_ylim()
    assert x0 <= -3 and x1 >= 1 and y0 <= -2 + 1e-9 and y1 >= 2 - 1e-9
    title = a1.figure._suptitle.get_text()
    for s in (*DESIGN_TEXT, f"disk α={alpha:.3f}"):
        assert s in title


# ---------------------------------------------------------------------------------------------------------------
# time plots
@pytest.fixture(scope="module")
def exp1():
    return run_experiment("exp1", duration=3.0)


def test_plot_run_zoom_e_over_e_hat_units_title(exp1):
    run = exp1.runs[0]
    fig = pt.plot_run(run)
    axes = fig.axes
    assert len(axes) == 10  # 5 rows × (whole run, zoom)
    for ax in axes:
        assert "[" in ax.get_ylabel() and "]" in ax.get_ylabel()
    assert axes[-1].get_xlabel() == "t [s]" and axes[-2].get_xlabel() == "t [s]"
    zoom = axes[3]  # row 1 (error), right column
    lines = {ln.get_label(): ln for ln in zoom.get_lines()}
    e = lines["e = θ1* − θ1 (true)"]
    eh = lines["ê (observer estimate)"]
    assert e.get_zorder() > eh.get_zorder() and e.get_color() != eh.get_color()
    assert eh.get_linewidth() > e.get_linewidth()
    # the zoom: the last two periods of the 2.44 Hz reference
    t = e.get_xdata()
    assert t[-1] == pytest.approx(run.result.t[-1])
    assert t[-1] - t[0] == pytest.approx(2 / 2.44, abs=3e-3)
    title = fig._suptitle.get_text()
    for s in (*DESIGN_TEXT, "Ts=1 ms", run.label):
        assert s in title


def test_plot_experiment_titles_and_legend_name_the_designs():
    out = run_experiment("exp4", duration=2.0)
    fig = pt.plot_experiment(out)
    title = fig._suptitle.get_text()
    assert "exp4" in title and "ωc=8" in title and "Ts=1 ms" in title
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    for wo in ("ωo=99", "ωo=150", "ωo=200"):
        assert sum(wo in lab for lab in labels) == 2  # GPIO and RESO
    assert "θ1* (reference)" in labels
    assert all("[" in ax.get_ylabel() for ax in fig.axes)


# ---------------------------------------------------------------------------------------------------------------
# the command
def _saved_figures(monkeypatch):
    """Record the axes titles of each figure the command saves (and still write it)."""
    from matplotlib.figure import Figure

    seen = []
    orig = Figure.savefig

    def savefig(self, *a, **k):
        seen.append([ax.get_title() for ax in self.axes])
        return orig(self, *a, **k)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return seen


@pytest.mark.parametrize(("kind", "n_axes", "needle"), [(None, 3, "G_e"), ("bode", 2, "Loop W"),
                                                        ("nyquist", 2, "zoom around")])
def test_margins_plot_kind(tmp_path, monkeypatch, capsys, kind, n_axes, needle):
    seen = _saved_figures(monkeypatch)
    f = tmp_path / "fig.png"
    argv = ["margins", "--plot", str(f)] + ([] if kind is None else ["--plot-kind", kind])
    assert main(argv) == 0
    assert f.stat().st_size > 0
    (titles,) = seen
    assert len(titles) == n_axes and needle in titles[0] + titles[-1]


# ---------------------------------------------------------------------------------------------------------------
# any plant: the sensitivity titles name the plant's signals and units, the default grid follows the loop, and a
# measured plant is drawn on its band
def _buck_design():
    from eadrc.plants import load_plant

    return as_design("reso", plant=load_plant("buck-dc-motor"), wc=50.0, wo=5065.55, wr=(23.4092,))


def test_sensitivity_titles_name_the_plant_signals_and_units():
    from eadrc.design.plants import Chain

    chain = Chain(inertias=(0.004, 0.002), stiffness=(40.0,), damping=(0.004, 0.001), sensor=2)
    d2 = as_design("reso", wc=5.0, wo=100.0, wr=(10.0,), plant=chain)
    cases = [(as_design("reso", wc=8, wo=150), r"load [N m] $\to$ $\theta_{1}$ [rad]",
              r"noise [rad] $\to$ $\tau$ [N m]"),
             (d2, r"load [N m] $\to$ $\theta_{2}$ [rad]", r"noise [rad] $\to$ $\tau$ [N m]"),
             (_buck_design(), r"load [V] $\to$ $y$ [rad/s]", r"noise [rad/s] $\to$ $u$ [V]")]
    for d, gd, gn in cases:
        titles = {w: pf.sensitivity_plot([d], w, omega=np.geomspace(1, 100, 50), ax=plt.subplots()[1]).get_title()
                  for w in ("Ge", "Gd", "Gn")}
        assert gd in titles["Gd"] and gn in titles["Gn"], titles
        assert f"error [{d.plant.output_unit}]" in titles["Ge"]
        assert "theta" not in titles["Gd"] or d.plant.kind == "chain"


@pytest.mark.parametrize("ts", [None, 5e-5], ids=["continuous", "50us"])
def test_sensitivity_default_grid_reaches_the_buck_lc_mode(ts):
    """|Gd| of the buck-fed motor peaks at the converter's LC mode, 2867 ± 11504j rad/s (|p| = 11 856 rad/s, from
    the plant file's notes): the default grid reaches it and draws its peak (python-control on the loop built
    here, a fine grid across the mode)."""
    import control

    d = _buck_design()
    ax = pf.sensitivity_plot([d], "Gd", ts=ts)
    (line,) = ax.get_lines()
    w, db = line.get_xdata(), line.get_ydata()
    assert w.max() > 5e4 and w.min() < 10.0
    if ts is not None:
        assert w.max() < math.pi / ts
    t = __import__("tomllib").loads((__import__("importlib").resources.files("eadrc") / "plantfiles"
                                     / "buck_dc_motor.toml").read_text(encoding="utf-8"))["plant"]
    gp = control.ss(control.tf(t["num"], t["den"]))
    gc = d.controller_ss() if ts is None else d.discretize(ts).controller_ss()
    if ts is not None:
        gp = control.c2d(gp, ts, "zoh")
    fine = np.geomspace(8e3, 2e4, 4001)
    hp, hc = (np.ravel(g.frequency_response(fine).complex) for g in (gp, gc))
    # Gp/(1 + Gp·Gc) from the two responses: the 11-state realisation of control.feedback loses 13 dB here
    ref = 20 * np.log10(np.abs(hp / (1.0 + hp * hc)))
    k = int(np.argmax(ref))
    assert 1.0e4 < fine[k] < 1.4e4
    band = (w > 8e3) & (w < 2e4)
    assert np.max(db[band]) == pytest.approx(ref[k], abs=0.05)


def _measured(lo, hi):
    from eadrc.design import Plant
    from eadrc.design.plants import FrdPlant

    ecp = Plant().linear()
    w = np.geomspace(lo, hi, 1500)
    g = ecp.frequency_response(w)
    frd = FrdPlant(w=tuple(w), mag=tuple(np.abs(g)), phase_deg=tuple(np.degrees(np.angle(g))), relative_degree=2,
                   integrators=1)
    return as_design("reso", wc=8, wo=150, wr=(15.33,), plant=frd, b0=270.27)


@pytest.mark.parametrize("ts", [None, 1e-3], ids=["continuous", "sampled"])
def test_measured_plant_figures_on_its_band(ts):
    d = _measured(1.0, 800.0)  # narrower than every default range
    r = margins(d, ts=ts)
    assert r.stable and r.method == "frd"
    ax = pf.sensitivity_plot([d], "Gd", ts=ts)
    w = ax.get_lines()[0].get_xdata()
    assert w.min() == pytest.approx(1.0) and w.max() == pytest.approx(800.0)
    a1, a2 = pf.loop_bode_plot(d, r, ts=ts)
    wb = a1.get_lines()[0].get_xdata()
    assert wb.min() >= 1.0 and wb.max() <= 800.0 and wb.max() > 700.0
    (gc,) = _by_gid(a1, "w_gc")
    assert gc.get_xdata()[0] == pytest.approx(r.w_gc)
    b1, b2 = pf.nyquist_plot(d, r, ts=ts)
    assert _by_gid(b2, "disk")


def test_cli_plot_of_a_measured_plant(tmp_path, monkeypatch, capsys):
    d = _measured(0.05, 2e4)
    w = np.array(d.plant.w)
    g = np.array(d.plant.mag) * np.exp(1j * np.radians(d.plant.phase_deg))
    lines = ["w,mag,phase_deg"] + [f"{float(a)!r},{float(abs(b))!r},{math.degrees(float(np.angle(b)))!r}"
                                   for a, b in zip(w, g, strict=True)]
    (tmp_path / "sweep.csv").write_text("\n".join(lines) + "\n")
    (tmp_path / "p.toml").write_text('[plant]\nkind = "frd"\nfile = "sweep.csv"\nrelative_degree = 2\n'
                                     "integrators = 1\n")
    seen = _saved_figures(monkeypatch)
    for kind in ("sensitivity", "bode", "nyquist"):
        f = tmp_path / f"{kind}.png"
        argv = ["margins", "--plant", str(tmp_path / "p.toml"), "--wc", "8", "--wo", "150", "--wr", "15.33",
                "--b0", "270.27", "--plot", str(f), "--plot-kind", kind]
        assert main(argv) == 0, capsys.readouterr().err
        assert f.stat().st_size > 0
    assert len(seen) == 3 and r"$u$ [N m]" in seen[0][-1]
