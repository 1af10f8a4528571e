"""Monte Carlo robustness: each sample's numbers against independent paths, the summary against numpy on the rows,
determinism over batch sizes, the CLI's JSON and JSONL, and a 2-worker local cluster bit for bit."""

import json
import math

import numpy as np
import pytest
from eadrc.analysis.frequency import margins
from eadrc.analysis.robust import MARGIN_KEYS, robust, sensitivity_envelope
from eadrc.analysis.time.physical import ECP205A_PHYSICAL
from eadrc.analysis.tuning import TuneSpec, resolve_spec
from eadrc.analysis.tuning.verify import constraint_values
from eadrc.design import as_design
from eadrc.design.uncertainty import Uncertainty

from eadrc.cli import main

TABLE = {"seed": 3, "inertias[1]": {"relative": 0.25}, "stiffness[1]": {"relative": 0.2},
         "damping[3]": {"normal": [0.0015, 0.0003]}}
# J1 down to 20 % of nominal: b0 five times too small, some loops unstable
WIDE = {"seed": 5, "inertias[1]": {"uniform": [0.0037 * 0.15, 0.0037 * 1.2]}}


@pytest.fixture(scope="module")
def setup():
    p = ECP205A_PHYSICAL
    d = as_design("reso", plant=p)
    unc = Uncertainty.from_table(TABLE, p)
    return p, d, unc


@pytest.fixture(scope="module")
def run12(setup):
    _, d, unc = setup
    return robust(d, unc, 12, batch=5)


def test_sample_equals_margins_and_constraints_of_the_perturbed_design(setup, run12):
    p, d, unc = setup
    spec = resolve_spec(TuneSpec(), p, d)
    for s in (run12.samples[0], run12.samples[7]):
        di = d.replace(plant=unc.plant(s.index))
        assert di.b0 == d.b0 and di.wo == d.wo  # the controller is the nominal one
        assert s.params == unc.draw(s.index)
        m = margins(di)
        assert s.stable == m.stable
        for k in MARGIN_KEYS:
            assert getattr(s, k) == getattr(m, k), k
        cv = constraint_values(di, spec)
        assert [c.value for c in s.constraints] == pytest.approx([c.value for c in cv], rel=1e-12)
        assert s.meets_spec == (m.stable and all(c.holds for c in cv))
    # the disk margin moves with the sample: the check above compares distinct loops
    assert len({s.disk_margin for s in run12.samples}) == 12


def test_sampled_loop_sample_equals_margins_with_ts(setup):
    _, d, unc = setup
    r = robust(d, unc, 3, ts=1e-3, spec=None)
    m = margins(d.replace(plant=unc.plant(2)), ts=1e-3)
    assert r.samples[2].disk_margin == m.disk_margin and r.samples[2].pm_deg == m.pm_deg
    assert r.samples[2].disk_margin != robust(d, unc, 3, spec=None).samples[2].disk_margin
    assert r.samples[2].meets_spec is None and r.summary.fraction_meeting_spec is None


def test_summary_percentiles_and_fractions_against_numpy(run12):
    s = run12.summary
    rows = [x.to_dict() for x in run12.samples]
    for k in MARGIN_KEYS:
        v = np.array([r[k] for r in rows if r[k] is not None], float)
        p = np.percentile(v, [5, 50, 95])
        assert (s.percentiles[k].p5, s.percentiles[k].p50, s.percentiles[k].p95) == tuple(p)
        assert s.percentiles[k].count == v.size
    dv = np.array([r["constraints"]["noise_gain"]["value"] for r in rows])
    assert s.percentiles["constraint.noise_gain"].p95 == np.percentile(dv, 95)
    assert s.fraction_meeting_spec == sum(r["meets_spec"] for r in rows) / len(rows)
    assert 0.0 < s.fraction_meeting_spec < 1.0  # both kinds of samples, so the flag is exercised
    assert s.worst.index == int(np.argmin([r["disk_margin"] for r in rows]))


def test_stable_fraction_and_worst_with_unstable_samples(setup):
    p, d, _ = setup
    unc = Uncertainty.from_table(WIDE, p)
    r = robust(d, unc, 40, batch=7, spec=None)
    stable = [margins(d.replace(plant=unc.plant(i))).stable for i in range(40)]
    assert 0 < sum(stable) < 40
    assert r.summary.fraction_stable == sum(stable) / 40
    first_bad = stable.index(False)
    assert r.summary.worst.index == first_bad and not r.summary.worst.stable
    bad = r.samples[first_bad]
    assert bad.disk_margin is None and bad.unstable_count > 0
    # the unstable ones are the low-J1 (high loop gain) ones
    j1 = np.array([s.params["inertias[1]"] for s in r.samples])
    assert j1[~np.array(stable)].max() < j1[np.array(stable)].min()
    assert r.summary.percentiles["disk_margin"].count == sum(stable)


def test_batch_size_does_not_change_any_number(setup, run12):
    _, d, unc = setup
    other = robust(d, unc, 12, batch=1)
    assert [s.to_dict() for s in other.samples] == [s.to_dict() for s in run12.samples]
    assert other.summary.to_dict() == run12.summary.to_dict()
    part = robust(d, unc, 5, batch=3, keep=2)
    assert len(part.samples) == 2 and part.summary.n_samples == 5
    assert part.samples[1].to_dict() == run12.samples[1].to_dict()


def test_progress_and_streaming_in_index_order(setup):
    _, d, unc = setup
    seen, calls = [], []
    robust(d, unc, 7, batch=3, spec=None, progress=lambda a, b: calls.append((a, b)),
           on_samples=lambda ss: seen.extend(s.index for s in ss))
    assert seen == list(range(7)) and calls == [(3, 7), (6, 7), (7, 7)]


def test_envelope_brackets_the_samples(setup):
    _, d, unc = setup
    r = robust(d, unc, 4, spec=None)
    w = np.logspace(0, 3, 50)
    env = sensitivity_envelope(r.job, range(4), w)
    from eadrc.analysis.frequency import loop

    s2 = np.abs(np.ravel(loop(d.replace(plant=unc.plant(2))).S(1j * w)))
    assert env.count == 4 and np.all(env.lower <= s2) and np.all(s2 <= env.upper)
    assert np.max(env.upper - env.lower) > 0.01 * np.max(env.upper)


def test_bad_arguments(setup):
    p, d, unc = setup
    from eadrc.design import InputError

    with pytest.raises(InputError, match="samples must be an integer >= 1"):
        robust(d, unc, 0)
    with pytest.raises(InputError, match="batch must be an integer >= 1"):
        robust(d, unc, 3, batch=0)
    with pytest.raises(InputError, match="workers and scheduler exclude each other"):
        robust(d, unc, 3, workers=2, scheduler="tcp://127.0.0.1:1")
    with pytest.raises(InputError, match="nominal plant"):
        robust(d, Uncertainty.from_table(TABLE, p.replace(J2=0.002)), 3)
    with pytest.raises(InputError, match="spec's ts"):
        robust(d, unc, 3, ts=1e-3, spec=TuneSpec())


def _toml(tmp_path, text):
    f = tmp_path / "u.toml"
    f.write_text(text)
    return f


UNC_TOML = """
[uncertainty]
seed = 3
"inertias[1]" = { relative = 0.25 }
"stiffness[1]" = { relative = 0.2 }
"damping[3]" = { normal = [0.0015, 0.0003] }
"""


def test_cli_json_matches_the_library_and_carries_units(tmp_path, capsys, run12):
    f = _toml(tmp_path, UNC_TOML)
    assert main(["robust", str(f), "--samples", "12", "--batch", "4", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["samples"] == json.loads(json.dumps([s.to_dict() for s in run12.samples]))
    assert doc["summary"]["fraction_meeting_spec"] == run12.summary.fraction_meeting_spec
    assert doc["plant"]["kind"] == "chain" and doc["units"]["samples[].params.inertias[1]"] == "kg m^2"
    units = doc["units"]
    for k in MARGIN_KEYS:
        assert f"samples[].{k}" in units and f"summary.percentiles.{k}.p95" in units
    for name in doc["samples"][0]["constraints"]:
        assert f"samples[].constraints.{name}.value" in units


def test_the_monte_carlo_workflow_gives_the_commands_document(setup, tmp_path, capsys):
    from eadrc.workflows import MonteCarloJob

    _, d, unc = setup
    assert main(["robust", str(_toml(tmp_path, UNC_TOML)), "--samples", "6", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    report = MonteCarloJob.of(d, unc, 6, spec=TuneSpec()).run()
    doc = json.loads(json.dumps(report.to_dict()))
    assert cli.pop("timings").keys() == doc.pop("timings").keys()  # the times differ from run to run
    assert doc == cli and report.units() == cli["units"]
    assert capsys.readouterr() == ("", "")  # the workflow prints nothing


def test_cli_constraints_table_changes_the_verdict(tmp_path, capsys):
    f = _toml(tmp_path, UNC_TOML + "\n[constraints]\nmin_disk_margin = 0.3\nmax_noise_gain_db = false\n"
                                   "min_pm_deg = 20\n")
    assert main(["robust", str(f), "--samples", "6", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["summary"]["fraction_meeting_spec"] == 1.0
    names = set(doc["samples"][0]["constraints"])
    assert "noise_gain" not in names and "pm" in names and "disk_margin" in names
    assert doc["samples"][0]["constraints"]["disk_margin"]["bound"] == 0.3


def test_cli_jsonl_rows_equal_the_json_samples(tmp_path, capsys):
    f = _toml(tmp_path, UNC_TOML)
    out = tmp_path / "rows.jsonl"
    assert main(["robust", str(f), "--samples", "5", "--batch", "2", "--ts", "0.001", "--out", str(out),
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    lines = out.read_text().splitlines()
    assert len(lines) == 6
    header = json.loads(lines[0])
    assert header["header"] is True and header["n_samples"] == 5 and header["units"]["samples[].pm_deg"] == "deg"
    rows = [json.loads(x) for x in lines[1:]]
    assert rows == doc["samples"] and [r["index"] for r in rows] == list(range(5))
    assert doc["ts"] == 0.001 and "wo_ts" in rows[0]["constraints"]


def test_cli_text_and_plot(tmp_path, capsys):
    f = _toml(tmp_path, UNC_TOML)
    png = tmp_path / "r.png"
    assert main(["robust", str(f), "--samples", "4", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "4 samples:" in out and "disk_margin [1]" in out and "worst sample" in out
    assert png.stat().st_size > 10_000


def test_cli_design_table_and_flags(tmp_path, capsys):
    f = _toml(tmp_path, UNC_TOML + "\n[design]\nwo = 120\n")
    assert main(["robust", str(f), "--samples", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["design"]["wo"] == 120.0
    assert main(["robust", str(f), "--samples", "2", "--json", "--wo", "140"]) == 0
    assert json.loads(capsys.readouterr().out)["design"]["wo"] == 140.0


def _screen(text: str) -> list[str]:
    """The lines a terminal shows for ``text``: ``\\r`` returns to the start of the line, characters overwrite."""
    lines, cur, col = [], [], 0
    for ch in text:
        if ch == "\r":
            col = 0
        elif ch == "\n":
            lines.append("".join(cur).rstrip())
            cur, col = [], 0
        else:
            cur[col:col + 1] = [ch]
            col += 1
    return lines + (["".join(cur).rstrip()] if cur else [])


def test_progress_bar_only_after_a_couple_of_seconds():
    import io

    from eadrc.reports import PROGRESS_AFTER_S, ProgressLine

    now = [0.5 * PROGRESS_AFTER_S]
    quiet = io.StringIO()
    show = ProgressLine(0.0, quiet, clock=lambda: now[0])
    show(1, 10)
    show(10, 10)  # a short run: no bar at all
    assert quiet.getvalue() == "" and PROGRESS_AFTER_S >= 1.0
    buf = io.StringIO()
    show = ProgressLine(0.0, buf, clock=lambda: now[0])
    for t, done in ((3.0, 4), (30.0, 100), (34.0, 399), (34.2, 400)):  # the text shrinks from line to line
        now[0] = t
        show(done, 400)
    text = buf.getvalue()
    assert text.endswith("\n") and text.count("\n") == 1 and "~90 s left" in text
    # on the terminal: one line, the last text and nothing of the longer ones before it; the total time, no estimate
    assert _screen(text) == ["robust: [" + "#" * 30 + "] 400/400 samples in 34.2 s"]


def test_progress_bar_makes_room_for_a_warning_line():
    import io

    from eadrc.reports import ProgressLine

    now = [10.0]
    buf = io.StringIO()
    show = ProgressLine(0.0, buf, clock=lambda: now[0])
    show(100, 400)
    show.clear()
    print("eadrc: warning: Dask worker tcp://127.0.0.1:1 was lost during the run", file=buf)
    show.redraw()
    now[0] = 40.0
    show(400, 400)
    assert _screen(buf.getvalue()) == ["eadrc: warning: Dask worker tcp://127.0.0.1:1 was lost during the run",
                                       "robust: [" + "#" * 30 + "] 400/400 samples in 40.0 s"]


@pytest.mark.slow
def test_two_worker_local_cluster_is_bit_for_bit_the_in_process_run(setup, run12, capsys, tmp_path):
    from distributed import LocalCluster

    _, d, unc = setup
    cluster = LocalCluster(n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1",
                           dashboard_address=None)
    try:
        r = robust(d, unc, 12, batch=3, scheduler=cluster.scheduler_address)
    finally:
        cluster.close()
    assert r.timings["scheduler"] == cluster.scheduler_address
    a, b = r.to_dict(), run12.to_dict()
    assert json.dumps(a) == json.dumps(b)
    for x, y in zip(r.samples, run12.samples, strict=True):
        assert np.array_equal(np.array([x.values()[k] for k in MARGIN_KEYS]),
                              np.array([y.values()[k] for k in MARGIN_KEYS]), equal_nan=True)
    # the command line's --workers starts (and closes) its own cluster
    f = _toml(tmp_path, UNC_TOML)
    assert main(["robust", str(f), "--samples", "12", "--batch", "5", "--workers", "2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["timings"]["scheduler"] == "local-cluster" and doc["timings"]["workers"] == 2
    assert doc["samples"] == json.loads(json.dumps(b["samples"]))
    assert not math.isnan(doc["timings"]["startup_s"])


def test_simulated_metrics_equal_a_direct_simulation_of_the_sample(setup):
    from eadrc.analysis.robust import sample_seed
    from eadrc.analysis.time import simulation
    from eadrc.analysis.time.experiments import experiment_setup

    p, d, _ = setup
    unc = Uncertainty.from_table(WIDE, p)
    r = robust(d, unc, 11, simulate=True, spec=None, duration=0.5, batch=4)  # sample 10 is unstable
    st = experiment_setup("exp1", p, d.wr[0])
    stable = [s for s in r.samples if s.stable]
    assert stable and len(stable) < 11  # the unstable ones are not simulated
    assert all(s.metrics is None for s in r.samples if not s.stable)
    s = stable[-1]
    ref = simulation.simulate(d.discretize(1e-3), unc.plant(s.index), st.reference, 0.5,
                              seed=sample_seed(unc.seed, s.index), noise_corner_hz=st.noise_corner_hz)
    assert s.metrics == ref.metrics.to_dict()
    assert r.summary.percentiles["metric.rms_error"].count == len(stable)
    assert len({x.metrics["rms_error"] for x in stable}) == len(stable)  # each sample its own plant and noise


def test_cli_simulate_json_has_metric_units(tmp_path, capsys):
    f = _toml(tmp_path, UNC_TOML)
    assert main(["robust", str(f), "--samples", "2", "--simulate", "--duration", "0.5", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    m = doc["samples"][0]["metrics"]
    assert m["rms_error"] > 0 and doc["units"]["samples[].metrics.rms_error"] == "rad"
    assert doc["units"]["summary.percentiles.metric.control_rms.p50"] == "N m"


@pytest.mark.slow
def test_a_lost_worker_is_said_once_and_the_result_is_the_in_process_one(run12, tmp_path, capsys, monkeypatch):
    import os
    import signal

    from distributed import Client, LocalCluster

    import eadrc.commands.robust as robust_cmd

    cluster = LocalCluster(n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1",
                           dashboard_address=None)
    try:
        with Client(cluster) as c:
            pids = c.run(os.getpid)
        victim = [sorted(pids.values())[0]]

        class KillOnce:  # the progress bar of a terminal run: when the first batch is in, one worker is killed
            def __init__(self, *args, **kwargs) -> None:
                pass

            def __call__(self, done: int, total: int) -> None:
                if victim:
                    os.kill(victim.pop(), signal.SIGKILL)

            def clear(self) -> None: ...

            def redraw(self) -> None: ...

        monkeypatch.setattr(robust_cmd, "ProgressLine", KillOnce)
        monkeypatch.setattr(robust_cmd, "stderr_is_terminal", lambda: True)
        f = _toml(tmp_path, UNC_TOML)
        assert main(["robust", str(f), "--samples", "12", "--batch", "2", "--json", "--scheduler",
                     cluster.scheduler_address]) == 0
    finally:
        cluster.close()
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    lines = captured.err.splitlines()
    assert not victim and len(lines) == 1, captured.err
    assert lines[0].startswith("eadrc: warning: Dask worker tcp://127.0.0.1:") and "re-run" in lines[0]
    assert doc["timings"]["workers_lost"] == 1
    want = json.loads(json.dumps(run12.to_dict()))  # the in-process run (batches of 5)
    assert doc["samples"] == want["samples"] and doc["summary"] == want["summary"]
