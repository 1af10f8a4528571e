"""The interactive tuning view (notebook 09) without a browser: the callback's numbers, tables and figure.

``eadrc.widgets.update`` is what a slider change calls; its margins must be those of
``eadrc.analysis.frequency.margins`` for the same design, its curves the closed-loop maps, its Exp1 run the one
``run_experiment`` gives for the same knobs.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest
from eadrc.analysis.frequency import closed_loop_maps, margins
from eadrc.analysis.interactive import DEFAULT_OMEGA, EXP1_KEYS, evaluate, rows_markdown
from eadrc.analysis.time.experiments import run_experiment
from eadrc.design import PAPER_WR, Plant, as_design
from matplotlib.textpath import TextPath

from eadrc import widgets as tv


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _axes(fig, gid):
    (ax,) = [a for a in fig.axes if a.get_gid() == gid]
    return ax


def _row(u, quantity):
    (r,) = [r for r in u.view.rows if r.quantity == quantity]
    return r


@pytest.fixture(scope="module")
def table1():
    """Table 1's RESO loop (ωc = 10, ωo = 160, ω̂r = 16 rad/s), with a 2 s Exp1 run."""
    return tv.update(10.0, 160.0, 16.0, None, duration=2.0)


def test_margins_table_is_the_margin_finders(table1):
    d = as_design("reso", wc=10.0, wo=160.0, wr=(16.0,))
    cont, samp = margins(d), margins(d, ts=1e-3)
    for quantity, name, scale in (("+GM", "gm_upper_db", 1), ("−GM", "gm_lower_db", 1), ("PM", "pm_deg", 1),
                                  ("ω_gc", "w_gc", 1), ("disk margin α", "disk_margin", 1),
                                  ("disk phase ±", "disk_phase_deg", 1), ("delay margin", "delay_margin_s", 1e3)):
        row = _row(table1, quantity)
        assert row.continuous == pytest.approx(getattr(cont, name) * scale, rel=1e-12), quantity
        assert row.sampled == pytest.approx(getattr(samp, name) * scale, rel=1e-12), quantity
    assert _row(table1, "disk gain low").continuous == pytest.approx(cont.disk_gain_interval_db[0], rel=1e-12)
    assert _row(table1, "stable").continuous is True and _row(table1, "stable").sampled is True
    # sampling at 1 ms costs phase: the sampled PM is smaller, by less than a degree
    assert 0 < _row(table1, "PM").continuous - _row(table1, "PM").sampled < 1.0


def test_the_phase_margin_is_where_the_loop_gain_is_one(table1):
    """Independent of the margin finder: |W(jω_gc)| = 1 and 180° + arg W(jω_gc) = PM on the loop's maps."""
    pm, wgc = _row(table1, "PM").continuous, _row(table1, "ω_gc").continuous
    maps = closed_loop_maps(table1.view.design, [wgc])
    assert abs(maps.W[0]) == pytest.approx(1.0, abs=1e-8)
    assert math.degrees(np.angle(maps.W[0])) + 180.0 == pytest.approx(pm, abs=1e-6)
    assert 10 < pm < 60 and 100 < wgc < 250


def test_markdown_tables_show_the_numbers(table1):
    md = table1.margins_markdown
    assert md == rows_markdown(table1.view.rows, 1e-3)
    assert f"| PM | deg | {_row(table1, 'PM').continuous:.4g} | {_row(table1, 'PM').sampled:.4g} |" in md
    assert md.splitlines()[0] == "| quantity | unit | continuous | sampled, Ts = 1 ms |"
    for k in EXP1_KEYS:
        assert f"| {k} | {table1.view.exp1_metrics[k]:.4g} |" in table1.exp1_markdown


def test_figure_curves_are_the_closed_loop_maps(table1):
    fig = table1.figure
    assert {a.get_gid() for a in fig.axes} >= {"bode-mag", "bode-phase", "S", "GcS", "exp1-error", "exp1-control"}
    maps = closed_loop_maps(table1.view.design, DEFAULT_OMEGA)
    (s_line,) = [ln for ln in _axes(fig, "S").lines if ln.get_gid() == "S"]
    (g_line,) = [ln for ln in _axes(fig, "GcS").lines if ln.get_gid() == "GcS"]
    np.testing.assert_allclose(s_line.get_xdata(), DEFAULT_OMEGA)
    np.testing.assert_allclose(s_line.get_ydata(), 20 * np.log10(np.abs(1 / (1 + maps.W))), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(g_line.get_ydata(), 20 * np.log10(np.abs(maps.Gc / (1 + maps.W))), rtol=1e-9,
                               atol=1e-9)
    # the Bode magnitude curve is |W| on its own grid
    (w_line,) = [ln for ln in _axes(fig, "bode-mag").lines if ln.get_label() == "|W|"]
    w = np.asarray(w_line.get_xdata())
    np.testing.assert_allclose(w_line.get_ydata(), 20 * np.log10(np.abs(closed_loop_maps(table1.view.design, w).W)),
                               rtol=1e-9, atol=1e-9)
    # sensitivity peak in the title: max |S| in dB
    assert f"peak {np.max(s_line.get_ydata()):.2f} dB" in _axes(fig, "S").get_title()


def test_exp1_response_is_run_experiments(table1):
    ref = run_experiment("exp1", wc=10.0, wo=160.0, wr=16.0, duration=2.0, b0=Plant().b)
    r, got = ref.runs[0].result, table1.view.exp1.runs[0].result
    assert got.t[-1] == pytest.approx(r.t[-1]) and 1.9 < got.t[-1] <= 2.0
    np.testing.assert_allclose(got.e, r.e, rtol=0, atol=1e-12)
    m = r.metrics.to_dict()
    for k in EXP1_KEYS:
        assert table1.view.exp1_metrics[k] == pytest.approx(m[k], rel=1e-12)
    (e_line,) = _axes(table1.figure, "exp1-error").lines
    np.testing.assert_allclose(e_line.get_ydata(), r.e)
    assert table1.view.exp1_metrics["rms_error"] < 0.01  # the harmonic reference is tracked (0.5 rad amplitude)


def test_a_slider_change_changes_the_numbers_consistently():
    a, b = (tv.update(8.0, wo, PAPER_WR, None, simulate=False) for wo in (150.0, 250.0))
    ma, mb = (margins(as_design("reso", wc=8.0, wo=wo)) for wo in (150.0, 250.0))
    assert _row(a, "PM").continuous == pytest.approx(ma.pm_deg, rel=1e-12)
    assert _row(b, "PM").continuous == pytest.approx(mb.pm_deg, rel=1e-12)
    assert _row(a, "ω_gc").continuous != pytest.approx(_row(b, "ω_gc").continuous, rel=1e-3)
    assert a.exp1_markdown == "" and a.view.exp1 is None
    # b0 is used as given
    c = tv.update(8.0, 150.0, PAPER_WR, 200.0, simulate=False)
    assert c.view.design.b0 == 200.0
    assert _row(c, "PM").continuous == pytest.approx(margins(as_design("reso", b0=200.0)).pm_deg, rel=1e-12)


def test_an_unstable_design_shows_no_margins():
    u = tv.update(30.0, 40.0, PAPER_WR, None, simulate=False)
    assert _row(u, "stable").continuous is False and _row(u, "PM").continuous is None
    assert "| stable |  | **no** |" in u.margins_markdown and "| PM | deg | — |" in u.margins_markdown


def test_evaluate_matches_update():
    v = evaluate(8.0, 150.0, PAPER_WR, None, simulate=False)
    assert v.margins.pm_deg == pytest.approx(margins(as_design("reso")).pm_deg, rel=1e-12)
    assert v.margins_sampled.ts == 1e-3


def test_the_sliders_drive_update_and_the_view_is_drawn_into_widgets_it_owns(monkeypatch):
    """A slider change calls ``update`` with the sliders' values; the tables land in an ``HTML`` widget, the
    figure as PNG bytes in an ``Image`` widget (no ``Output`` capture, no figure left open in pyplot)."""
    w = pytest.importorskip("ipywidgets")
    calls, real = [], tv.update

    def recording(**kw):
        calls.append(kw)
        return real(**{**kw, "duration": 0.5})

    monkeypatch.setattr(tv, "update", recording)
    ui = tv.tuning_ui(duration=3.0, dpi=40)
    sliders = {s.description: s for box in ui.children[0].children for s in box.children}
    assert set(sliders) == {d for d, *_ in tv.SLIDERS.values()}
    assert calls[-1] == {"wc": 8.0, "wo": 150.0, "wr": round(PAPER_WR, 2), "b0": round(Plant().b, 1), "ts": 1e-3,
                         "duration": 3.0, "draw": False}
    status, tables, image = ui.children[1:]
    assert isinstance(tables, w.HTML) and isinstance(image, w.Image)
    assert not any(isinstance(c, w.Output) for c in ui.children)
    png0, pm0 = image.value, margins(as_design("reso", b0=round(Plant().b, 1))).pm_deg
    assert png0[:8] == b"\x89PNG\r\n\x1a\n" and f"<td style=\"text-align:right\">{pm0:.4g}</td>" in tables.value
    sliders[tv.SLIDERS["wo"][0]].value = 200.0
    assert calls[-1]["wo"] == 200.0 and len(calls) == 2
    pm1 = margins(as_design("reso", wo=200.0, b0=round(Plant().b, 1))).pm_deg
    assert f"{pm1:.4g}" in tables.value and f">{pm0:.4g}<" not in tables.value
    assert image.value[:8] == b"\x89PNG\r\n\x1a\n" and image.value != png0
    assert status.value == "view 2" and plt.get_fignums() == []
    assert all(not s.continuous_update for s in sliders.values())
    # a design the library refuses: the message, and the last accepted view stays
    monkeypatch.setattr(tv, "update", lambda **kw: (_ for _ in ()).throw(tv.InputError("wc: must be > 0")))
    sliders[tv.SLIDERS["wc"][0]].value = 9.0
    assert "wc: must be &gt; 0" in status.value and f"{pm1:.4g}" in tables.value


def test_the_sliders_start_on_their_step_grid():
    for name, (_, lo, hi, step, v0) in tv.SLIDERS.items():
        assert lo < v0 < hi, name
        assert (v0 - lo) / step == pytest.approx(round((v0 - lo) / step), abs=1e-9), name


def test_markdown_tables_become_html(table1):
    page = tv.markdown_table_html(table1.margins_markdown + "\n\n" + table1.exp1_markdown)
    assert page.count("<table>") == 2 and page.startswith("<table><thead><tr><th>quantity</th>")
    assert page.count("<tr>") == len(table1.view.rows) + 1 + len(EXP1_KEYS) + 1
    assert "<p>Exp1, 2 s on the physical plant:</p>" in page
    assert tv.markdown_table_html("| a | b |\n|---|---:|\n| **no** | x<1 |") == (
        '<table><thead><tr><th>a</th><th>b</th></tr></thead><tbody><tr><td style="text-align:left"><b>no</b></td>'
        '<td style="text-align:right">x&lt;1</td></tr></tbody></table>')


def test_the_figure_png_and_its_legends_are_legible(table1):
    """At the view's resolution the Bode legends' capitals are ≥ 9 px tall (they were ~5 px at 64 dpi, 7 pt)."""
    png = tv.figure_png(table1.figure, dpi=tv.LIVE_DPI)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    for gid in ("bode-mag", "bode-phase"):
        for t in _axes(table1.figure, gid).get_legend().get_texts():
            glyph = TextPath((0, 0), "W", size=t.get_fontsize(), prop=t.get_fontproperties())
            cap_px = glyph.get_extents().height * tv.LIVE_DPI / 72  # the ink of a capital, in pixels
            assert cap_px >= 9.0, (gid, t.get_text(), t.get_fontsize(), cap_px)
