"""The README's Python code blocks run as written, in order, in a scratch directory, and print what they say.

Each block is taken from the README text (so an edited example is the one tested); the numbers are checked against
independent values: the hand tuning's margins from the command line's table in the README, the step command
from the discrete matrices, the tuned design against the README's demo table, the FRD margins against the
model's.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parent.parent / "README.md"


def python_blocks(text: str) -> list[str]:
    """The bodies of the README's fenced ``python`` blocks, in order."""
    return re.findall(r"^```python\n(.*?)^```", text, re.S | re.M)


def section(text: str, title: str) -> str:
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end]


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    """Every block of the README's "Python" section run in one namespace, with its printed lines."""
    import contextlib
    import io

    blocks = python_blocks(section(README.read_text(encoding="utf-8"), "Python"))
    scratch = tmp_path_factory.mktemp("readme")
    here = os.getcwd()
    out = []
    os.chdir(scratch)
    try:
        spaces = []
        for code in blocks:
            ns: dict = {}
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                exec(compile(code, str(README), "exec"), ns)
            spaces.append(ns)
            out.append(buf.getvalue().splitlines())
    finally:
        os.chdir(here)
    return blocks, spaces, out, scratch


def test_the_python_section_has_the_calls_a_newcomer_looks_for(ran):
    blocks = ran[0]
    text = "\n".join(blocks)
    assert len(blocks) == 4
    for call in ("margins(", "simulate(", "tune(d,", "robust(", "emit(", "write(", "from_control(frd,", "TuneJob("):
        assert call in text, call


def test_design_block_prints_the_step_command(ran):
    _, spaces, out, _ = ran
    ns = spaces[0]
    dd, st = ns["dd"], ns["st"]
    # independent of step(): the current-observer formulas of the README's "Export" paragraph, from rest
    x = np.zeros(dd.Ad.shape[0])
    e = 0.01
    nu = e - x[0]
    xh = x + np.asarray(dd.Lc).ravel() * nu
    u = float(np.clip(dd.kx * e + np.asarray(dd.Kw).ravel() @ xh, dd.u_min, dd.u_max))
    assert float(out[0][0]) == pytest.approx(u, rel=1e-9)
    assert st.u == pytest.approx(u, rel=1e-9)


def test_analysis_block_numbers(ran):
    _, spaces, out, scratch = ran
    ns, lines = spaces[1], out[1]
    m = ns["m"]
    # the hand tuning's sampled-loop margins of the README's demo table (0.463, 26.2 deg, 2.99 ms)
    assert m.disk_margin == pytest.approx(0.463, abs=6e-4)
    assert m.pm_deg == pytest.approx(26.2, abs=0.06)
    assert m.delay_margin_s == pytest.approx(2.99e-3, abs=6e-6)
    assert lines[0] == f"disk margin {m.disk_margin:.3f}, PM {m.pm_deg:.1f} deg, delay margin " \
                       f"{1e3 * m.delay_margin_s:.2f} ms"
    # two seconds of Exp1: the error settles to well below the 0.5 rad reference, the command within ±2 N m
    sim = ns["sim"]
    assert 0 < sim.metrics.rms_error_ss < 5e-3 and np.max(np.abs(sim.u)) <= 2.0
    # tune(design, spec) is the design the README's demo table reports (8, 169.53, 15.394)
    res = ns["res"]
    assert res.design.wo == pytest.approx(169.53, rel=2e-3)
    assert res.design.wr[0] == pytest.approx(15.394, rel=2e-3)
    assert res.design.wc == 8.0
    rob = ns["rob"].summary
    assert rob.n_samples == 8 and rob.fraction_stable == 1.0 and 0 <= rob.fraction_meeting_spec <= 1
    written = sorted(p.name for p in (scratch / "build" / "ctl").iterdir())
    assert written == ["ctl.c", "ctl.h", "ctl.mk", "ctl_example.c"]
    assert "float" in (scratch / "build" / "ctl" / "ctl.h").read_text()


def test_frd_block_matches_the_model(ran):
    _, spaces, out, _ = ran
    ns = spaces[2]
    from eadrc.analysis import margins
    from eadrc.design import Design

    model = margins(Design(wc=8, wo=150, wr=15.331, b0=1 / 0.0037))
    # 2000 log-spaced points interpolated linearly in log w: the disk margin within 1e-4 of the model's
    assert ns["m"].disk_margin == pytest.approx(model.disk_margin, abs=1e-4)
    assert ns["m"].stable
    assert out[2] == [f"disk margin {ns['m'].disk_margin:.3f} from the measurement"]


def test_tune_workflow_block_is_the_analysis_blocks_tuning_with_its_document_and_files(ran):
    import scipy.io

    _, spaces, out, scratch = ran
    ns, lines = spaces[3], out[3]
    report, doc, res = ns["report"], ns["doc"], spaces[1]["res"]
    # the same job as the analysis block's tune(d, TuneSpec(ts=1e-3), n_starts=1): the same design
    tuned = report.result.design
    assert (tuned.wc, tuned.b0) == (res.design.wc, res.design.b0)
    assert tuned.wo == pytest.approx(res.design.wo, rel=1e-9)
    assert tuned.wr[0] == pytest.approx(res.design.wr[0], rel=1e-9)
    assert doc["design"]["wo"] == tuned.wo and "exp1" not in doc and report.exp1 is None
    # the emitted controller: the ECP 205a's physical limit ±2 N m, the arrays of the design discretised at 1 ms
    dd = tuned.discretize(1e-3, u_min=-2.0, u_max=2.0)
    assert (doc["discrete"]["u_min"], doc["discrete"]["u_max"]) == (-2.0, 2.0)
    np.testing.assert_allclose(doc["discrete"]["Ad"], dd.Ad, rtol=1e-12, atol=0)
    assert lines == [f"tuned wo {tuned.wo:.2f} rad/s, command limit 2 N m"]
    assert sorted(ns["files"]) == ["eadrc_tuned.c", "eadrc_tuned.h", "eadrc_tuned.mk", "eadrc_tuned_example.c"]
    assert "double" in ns["files"]["eadrc_tuned.h"]
    mat = scipy.io.loadmat(scratch / "build" / "tuned.mat")
    np.testing.assert_allclose(mat["Ad"], dd.Ad, rtol=1e-12, atol=0)
    assert float(mat["u_max"][0, 0]) == 2.0


def test_design_refuses_a_bare_frequency_response_naming_from_control():
    import control
    from eadrc.design import Design, InputError, Plant

    frd = control.frd(Plant().state_space(), np.logspace(-1, 3, 50))
    with pytest.raises(InputError, match=r"from_control\(frd, relative_degree=\.\.\., integrators=\.\.\.\)") as exc:
        Design(plant=frd)
    assert "\n" not in str(exc.value)


def test_tune_takes_the_design_first_or_as_design():
    from eadrc.analysis import TuneSpec, tune
    from eadrc.analysis.tuning.solve import _spec_and_design
    from eadrc.design import Design, InputError

    d, spec = Design(wc=8, wo=150), TuneSpec(ts=1e-3)
    assert _spec_and_design(d, None) == (None, d)
    assert _spec_and_design(d, spec) == (spec, d)
    assert _spec_and_design(spec, d) == (spec, d)
    assert _spec_and_design(None, d) == (None, d)
    with pytest.raises(InputError, match=r"^tune: design= must be a Design"):
        tune(spec, spec)
    with pytest.raises(InputError, match=r"^tune: spec must be a TuneSpec"):
        tune("reso")
