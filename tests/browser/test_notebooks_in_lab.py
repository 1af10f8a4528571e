"""The notebooks in a real browser: JupyterLab in headless Chromium (Selenium), the live view of notebook 09.

What a user does: open the notebook (it must not show as modified), run all cells, move each slider of the live
view with the mouse and release it. After every move the view's figure must be drawn (its image, drawn onto a
canvas in the page, has non-background pixels) and the margins table must have changed; the update latency
(pointer release to new tables and new figure in the page) is printed. The first move after a kernel start
is checked twice (after the first run and after a restart): that is where a figure rendered inside an
``Output`` widget went missing.

Marked ``browser``: they need Debian's ``chromium`` and ``chromium-driver`` and the ``selenium`` package; outside
CI they skip without them, in CI (``CI=true``) they fail. ``make test-browser`` runs them alone.
"""

from __future__ import annotations

import os
import shutil
import statistics
import time
from pathlib import Path

import pytest

from . import lab as L

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = ROOT / "notebooks"
LIVE = "09_interactive_tuning.ipynb"
SLIDERS = ("wc", "wo", "wr", "b0")
"""The live view's sliders in page order."""
OPENED = ("02_frequency_analysis.ipynb", LIVE)
MIN_DRAWN = 0.01
"""Least share of a figure's pixels that differ from its background (the live figure draws ~10 %; blank: 0)."""
UPDATE_TIMEOUT = 60.0
"""Seconds a move may take to show its new view (one update takes ~1 s here; 2 cores shared)."""


def _unavailable(message: str):
    if os.environ.get("CI") == "true":
        pytest.fail(message)
    pytest.skip(message)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """JupyterLab on copies of the notebooks, and a headless Chromium driving it."""
    try:
        chromium, driver = L.find_browser()
    except L.BrowserUnavailable as exc:
        _unavailable(str(exc))
    work = tmp_path_factory.mktemp("lab")
    root = work / "notebooks"
    root.mkdir()
    for name in OPENED:
        shutil.copy(NOTEBOOKS / name, root / name)
    lab = L.start_lab(root, work)
    try:
        drv = L.start_driver(chromium, driver)
    except Exception:
        lab.stop()
        raise
    yield drv, lab
    drv.quit()
    lab.stop()
    for name in OPENED:  # autosave is off and nothing is saved: the copies are as they were
        assert (root / name).read_bytes() == (NOTEBOOKS / name).read_bytes(), name


def _open(drv, lab, name: str) -> dict:
    drv.get(lab.url(f"lab/tree/{name}"))

    def idle():
        s = drv.execute_script(L.JS_PANEL)
        return s if s and s["path"] == name and s["ready"] and s["kernel"] == "idle" else None

    return L.wait_for(idle, 120, f"{name} open with an idle kernel")


def _run_all(drv) -> None:
    drv.execute_script(L.JS_COMMAND, "notebook:run-all-cells")
    L.wait_for(lambda: drv.execute_script(L.JS_CELLS)[-1]["state"] == "running", 60, "the run to start",
               poll=0.02)

    def done():
        cells = drv.execute_script(L.JS_CELLS)
        return (all(c["count"] is not None and c["state"] != "running" for c in cells)
                and drv.execute_script(L.JS_PANEL)["kernel"] == "idle")

    L.wait_for(done, 300, "all cells run", poll=0.2)
    # the live view is there: tables and a figure
    L.wait_for(lambda: drv.execute_script(L.JS_TABLES), 60, "the live view's tables")
    L.wait_for(lambda: _figures(drv), 60, "the live view's figure")


def _figures(drv) -> list[dict]:
    return drv.execute_async_script(L.JS_PIXELS)


def _blank(figs: list[dict]) -> bool:
    return not figs or any(f["drawn"] < MIN_DRAWN * f["w"] * f["h"] for f in figs)


def _move(drv, index: int, dx: int) -> dict:
    """Drag slider ``index`` of the live view by ``dx`` pixels and release; wait for the new view."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    before = drv.execute_script(L.JS_SLIDERS)[index]
    cells = drv.find_elements(By.CSS_SELECTOR, ".jp-Notebook .jp-CodeCell")
    handle = cells[-1].find_elements(By.CSS_SELECTOR, ".widget-slider .noUi-handle")[index]
    drv.execute_script("arguments[0].scrollIntoView({block: 'center'});", handle)
    tables0 = drv.execute_script(L.JS_WATCH)
    ActionChains(drv).click_and_hold(handle).move_by_offset(dx // 2, 0).move_by_offset(dx - dx // 2, 0) \
        .release().perform()
    after = drv.execute_script(L.JS_SLIDERS)[index]
    assert after["value"] != before["value"], f"the drag did not move {before['label']}"

    def landed():
        p = drv.execute_script(L.JS_PROBE)
        return p if p["up"] is not None and p["tablesAt"] is not None and p["figureAt"] is not None else None

    try:
        p = L.wait_for(landed, UPDATE_TIMEOUT, f"the view after moving {before['label']}")
        tables_ms, figure_ms = p["tablesAt"] - p["up"], p["figureAt"] - p["up"]
    except AssertionError:  # no new figure (or tables) in the page: counted as blank below
        tables_ms = figure_ms = float("nan")
    time.sleep(0.2)
    figs = _figures(drv)
    tables = drv.execute_script(L.JS_TABLES)
    knobs = {k: float(v["value"]) for k, v in zip(SLIDERS, drv.execute_script(L.JS_SLIDERS), strict=True)}
    return {"slider": before["label"], "from": before["value"], "to": after["value"], "tables_ms": tables_ms,
            "latency_ms": figure_ms, "figures": figs, "tables_changed": tables != tables0 and bool(tables),
            "pm_shown": _pm(tables), "pm": _pm_of(**knobs)}


def _pm(tables: str) -> str | None:
    """The continuous loop's PM as the page's margins table shows it (cells of a row are tab-separated)."""
    rows = [ln.split("\t") for ln in tables.splitlines()]
    return next((r[2].strip() for r in rows if r[0].strip() == "PM"), None)


def _pm_of(wc: float, wo: float, wr: float, b0: float) -> str:
    """The PM of the sliders' design by the library, as the table writes it (4 significant digits)."""
    from eadrc.analysis.frequency import margins
    from eadrc.design import as_design

    return f"{margins(as_design('reso', wc=wc, wo=wo, wr=(wr,), b0=b0)).pm_deg:.4g}"


# slider index and drag [px] of each move: every slider, to the right and back
MOVES = [(0, 40), (1, 30), (2, 30), (3, 30), (1, -45), (0, -40), (2, -45), (3, -45)]


def test_opening_does_not_mark_a_notebook_modified(browser):
    drv, lab = browser
    for name in OPENED:
        _open(drv, lab, name)
        time.sleep(2.0)  # the kernel's info has arrived and been written into the model by now
        state = drv.execute_script(L.JS_PANEL)
        assert state["path"] == name and not state["dirty"], f"{name} opens as modified"


@pytest.mark.slow
def test_every_move_of_every_slider_draws_the_figure_and_updates_the_margins(browser):
    drv, lab = browser
    t0 = time.monotonic()
    _open(drv, lab, LIVE)
    _run_all(drv)
    first = _figures(drv)
    assert not _blank(first), first
    results = [_move(drv, i, dx) for i, dx in MOVES]
    # a kernel restart, run all again, and the first move after it
    drv.execute_async_script(L.JS_RESTART)
    L.wait_for(lambda: drv.execute_script(L.JS_PANEL)["kernel"] == "idle", 120, "the restarted kernel")
    _run_all(drv)
    counts = [c["count"] for c in drv.execute_script(L.JS_CELLS)]
    assert counts == list(range(1, len(counts) + 1)), counts  # a fresh kernel ran them
    results.append(_move(drv, 1, 30))
    lat = [r["latency_ms"] for r in results if r["latency_ms"] == r["latency_ms"]]
    tab = [r["tables_ms"] for r in results if r["tables_ms"] == r["tables_ms"]]
    blank = [r for r in results if _blank(r["figures"])]
    print(f"\nbrowser: {len(results)} moves, figures drawn after {len(results) - len(blank)}, blank {len(blank)}; "
          f"margins changed after {sum(r['tables_changed'] for r in results)}; update latency (release to new "
          f"figure) median {statistics.median(lat):.0f} ms, max {max(lat):.0f} ms (tables: median "
          f"{statistics.median(tab):.0f} ms, max {max(tab):.0f} ms); {time.monotonic() - t0:.0f} s in all")
    for r in results:
        f = r["figures"]
        print(f"  {r['slider']}: {r['from']} -> {r['to']}, tables {r['tables_ms']:.0f} ms, "
              f"figure {r['latency_ms']:.0f} ms, "
              + ", ".join(f"{x['w']}x{x['h']} px, {x['drawn'] / (x['w'] * x['h']):.1%} drawn" for x in f))
    assert not blank, f"blank figures after {[(r['slider'], r['to']) for r in blank]}"
    assert all(len(r["figures"]) == 1 for r in results), [len(r["figures"]) for r in results]
    assert all(r["tables_changed"] for r in results), [r["slider"] for r in results if not r["tables_changed"]]
    assert [r["pm_shown"] for r in results] == [r["pm"] for r in results]  # the library's margins, shown
    assert len(lat) == len(results)
