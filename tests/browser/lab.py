"""JupyterLab in headless Chromium for the browser tests: a server on a free port, a Selenium driver, page probes.

The server runs on copies of the notebooks in a temporary folder, with autosave off (a test never rewrites a
notebook), no news or update checks, and the application object exposed as ``window.jupyterapp`` (the tests
run JupyterLab's own commands with it). Chromium is Debian's (``chromium``, ``chromium-driver``); nothing is
downloaded.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path

TOKEN = "eadrc-browser-test"
CHROMIUM = ("chromium", "chromium-browser", "google-chrome")
DRIVER = ("chromedriver",)


class BrowserUnavailable(RuntimeError):
    """Chromium, its driver or Selenium is missing (the message names what to install)."""


def find_browser() -> tuple[str, str]:
    """Paths of Chromium and of its driver, or :class:`BrowserUnavailable` naming the Debian packages."""
    browser = next((p for p in map(shutil.which, CHROMIUM) if p), None)
    driver = next((p for p in map(shutil.which, DRIVER) if p), None)
    if browser is None or driver is None:
        raise BrowserUnavailable("browser tests need Chromium and its driver: apt-get install chromium "
                                 "chromium-driver")
    try:
        import selenium  # noqa: F401
    except ImportError as exc:
        raise BrowserUnavailable("browser tests need selenium (the test extra: pip install -e '.[test]')") from exc
    return browser, driver


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Lab:
    """A running JupyterLab server (``url`` with its token) on ``root``; :meth:`stop` ends it."""

    process: subprocess.Popen
    root: Path
    port: int
    log: Path

    def url(self, path: str = "") -> str:
        return f"http://127.0.0.1:{self.port}/{path}?token={TOKEN}"

    def stop(self) -> None:
        self.process.terminate()
        try:
            self.process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


SETTINGS = {
    "@jupyterlab/docmanager-extension/plugin.jupyterlab-settings": {"autosave": False},
    "@jupyterlab/apputils-extension/notification.jupyterlab-settings": {"fetchNews": "false",
                                                                       "checkForUpdates": False},
    # every cell rendered (no windowing), so that the page holds every output the test looks for
    "@jupyterlab/notebook-extension/tracker.jupyterlab-settings": {"windowingMode": "none"},
}


def start_lab(root: Path, work: Path, timeout: float = 90.0) -> Lab:
    """Start ``jupyter lab`` on ``root`` (a folder of notebook copies), its settings and state under ``work``."""
    settings = work / "settings"
    for name, value in SETTINGS.items():
        (settings / name).parent.mkdir(parents=True, exist_ok=True)
        (settings / name).write_text(json.dumps(value), encoding="utf-8")
    (work / "workspaces").mkdir(exist_ok=True)
    env = dict(os.environ, JUPYTERLAB_SETTINGS_DIR=str(settings), JUPYTERLAB_WORKSPACES_DIR=str(work / "workspaces"),
               JUPYTER_RUNTIME_DIR=str(work / "runtime"), MPLBACKEND="module://matplotlib_inline.backend_inline")
    env.pop("EADRC_NOTEBOOK_TEST", None)
    port = free_port()
    cmd = [sys.executable, "-m", "jupyterlab", str(root), "--no-browser", f"--port={port}",
           f"--ServerApp.token={TOKEN}", "--ServerApp.ip=127.0.0.1", "--ServerApp.port_retries=0",
           "--LabApp.expose_app_in_browser=True", "--LabApp.news_url=None",
           "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        cmd.append("--allow-root")
    log = work / "lab.log"
    with open(log, "wb") as fh:
        proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env, cwd=root)
    lab = Lab(proc, root, port, log)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise RuntimeError(f"jupyter lab exited ({proc.returncode}):\n{log.read_text()[-3000:]}")
        try:
            with urllib.request.urlopen(lab.url("api/status"), timeout=2) as r:
                if r.status == 200:
                    return lab
        except OSError:
            time.sleep(0.3)
    lab.stop()
    raise RuntimeError(f"jupyter lab did not answer within {timeout:g} s:\n{log.read_text()[-3000:]}")


def start_driver(browser: str, driver: str, width: int = 1400, height: int = 1000):
    """A headless Chromium driven by Selenium (Debian's binaries)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = browser
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
              f"--window-size={width},{height}", "--force-device-scale-factor=1"):
        opts.add_argument(a)
    return webdriver.Chrome(options=opts, service=Service(driver))


def wait_for(fn, timeout: float, what: str, poll: float = 0.05):
    """Call ``fn`` until it returns a true value (returned) or ``timeout`` seconds pass (AssertionError)."""
    end = time.monotonic() + timeout
    while True:
        v = fn()
        if v:
            return v
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(poll)


# -- page probes (JavaScript run in the page) -----------------------------------------------------------------
JS_PANEL = """
const app = window.jupyterapp; if (!app) return null;
const w = app.shell.currentWidget;
if (!w || !w.context || !w.sessionContext) return null;
const s = w.sessionContext.session;
return {path: w.context.path, dirty: w.context.model.dirty, ready: w.context.isReady,
        kernel: s && s.kernel ? s.kernel.status : null, busy: w.sessionContext.kernelDisplayStatus};
"""

JS_CELLS = """
const w = window.jupyterapp.shell.currentWidget;
return Array.from(w.content.widgets).filter(c => c.model.type === 'code').map(
  c => ({count: c.model.executionCount, state: c.model.executionState || null, outputs: c.model.outputs.length}));
"""

JS_RESTART = """
const done = arguments[arguments.length - 1];
window.jupyterapp.shell.currentWidget.sessionContext.restartKernel().then(() => done(true));
"""

JS_COMMAND = "window.jupyterapp.commands.execute(arguments[0], arguments[1] || {}); return true;"

JS_PIXELS = """
// every <img> in the notebook's last code cell output: natural size and its non-background pixel count,
// read by drawing the image onto a canvas (data:, blob: and canvas figures alike)
const done = arguments[arguments.length - 1];
const cells = document.querySelectorAll('.jp-Notebook .jp-CodeCell');
const last = cells[cells.length - 1];
const imgs = last ? Array.from(last.querySelectorAll('.jp-OutputArea img')) : [];
Promise.all(imgs.map(async (img) => {
  try { await img.decode(); } catch (e) { return {src: img.src.slice(0, 40), w: 0, h: 0, drawn: 0}; }
  const c = document.createElement('canvas');
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext('2d'); g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  const r0 = d[0], g0 = d[1], b0 = d[2];  // the background: the top-left pixel
  let n = 0;
  for (let i = 0; i < d.length; i += 4) {
    if (d[i + 3] > 0 && (Math.abs(d[i] - r0) + Math.abs(d[i + 1] - g0) + Math.abs(d[i + 2] - b0)) > 24) n++;
  }
  return {src: img.src.slice(0, 40), w: c.width, h: c.height, drawn: n};
})).then(done);
"""

JS_WATCH = """
// before a move: remember the ui cell's tables text and figure sources, then time (performance.now, ms) the
// pointer release and the first moment both the tables and the figure have changed
const cells = document.querySelectorAll('.jp-Notebook .jp-CodeCell');
const area = cells[cells.length - 1].querySelector('.jp-OutputArea');
const tables = () => Array.from(area.querySelectorAll('table')).map(t => t.innerText).join('\\n');
const srcs = () => Array.from(area.querySelectorAll('img')).map(i => i.src).join(' ');
const p = {tables0: tables(), srcs0: srcs(), up: null, tablesAt: null, figureAt: null};
window.__eadrcProbe = p;
document.addEventListener('pointerup', () => { if (p.up === null) p.up = performance.now(); },
                          {capture: true, once: true});
const obs = new MutationObserver(() => {
  const t = performance.now();
  if (p.tablesAt === null && tables() !== p.tables0) p.tablesAt = t;
  if (p.figureAt === null && srcs() !== p.srcs0 && srcs() !== '') p.figureAt = t;
  if (p.tablesAt !== null && p.figureAt !== null) obs.disconnect();
});
obs.observe(area, {subtree: true, childList: true, attributes: true, characterData: true});
return p.tables0;
"""

JS_PROBE = "const p = window.__eadrcProbe; return {up: p.up, tablesAt: p.tablesAt, figureAt: p.figureAt};"

JS_TABLES = """
const cells = document.querySelectorAll('.jp-Notebook .jp-CodeCell');
const area = cells[cells.length - 1].querySelector('.jp-OutputArea');
return Array.from(area.querySelectorAll('table')).map(t => t.innerText).join('\\n');
"""

JS_SLIDERS = """
const cells = document.querySelectorAll('.jp-Notebook .jp-CodeCell');
const area = cells[cells.length - 1].querySelector('.jp-OutputArea');
return Array.from(area.querySelectorAll('.widget-slider')).map(s => ({
  label: s.querySelector('.widget-label').innerText, value: s.querySelector('.widget-readout').innerText}));
"""
