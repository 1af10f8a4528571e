"""Text reports shared by the commands (presentation only: they format library results, never compute them)."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence

from eadrc.design.units import PlantUnits

__all__ = ["tune_report_lines", "observer_comparison_lines", "robust_summary_text", "metrics_table", "ProgressLine",
           "simulation_progress", "stderr_is_terminal", "MARGIN_ROWS", "EXP1_UNITS", "PROGRESS_AFTER_S"]


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.4g}"


MARGIN_ROWS = (("disk_margin", "disk margin [1]"), ("gm_upper_db", "+GM [dB]"), ("gm_lower_db", "-GM [dB]"),
               ("pm_deg", "PM [deg]"), ("delay_margin_s", "delay margin [ms]"))
"""The margin rows of :func:`tune_report_lines`: document key, label with its unit (:data:`ROW_SCALE`)."""

ROW_SCALE = {"delay_margin_s": 1e3}
"""Factor from a margin's document unit to its row's (the delay margin in ms, as the margins table and the
README show it)."""

EXP1_UNITS = {"rms_error_ss": "{y}", "max_error_ss": "{y}", "ise": "{y2} s", "control_rms": "{u}",
              "control_noise_rms": "{u}"}
"""Units of the Exp1 metrics of a tuning document (templates in the plant's units:
:meth:`~eadrc.design.units.PlantUnits.render`)."""


def _unit(c: dict) -> str:
    u = c.get("unit", "")
    return "" if u in ("", "1") else f" {u}"


def _design_line(d: dict, b0_unit: str) -> str:
    return (f"wc={d['wc']:.4g} wo={d['wo']:.5g} wr={[round(x, 4) for x in d['wr']]} rad/s b0={d['b0']:.5g}"
            f" {b0_unit}")


def tune_report_lines(doc: dict) -> list[str]:
    """A short text report of a tuning result document (:meth:`eadrc.analysis.tuning.TuneResult.to_dict`).

    When the start design violates the spec, or is itself the result, the first line says so (the document's
    verdict: which constraints the start violates and by how much, what the result costs against it; a start
    that meets every constraint and is improved on needs no such line). The baseline's line
    names its label (``the hand tuning (paper)``, ``the start design``); a baseline value that
    violates its bound is marked ``*``; after the table: the grid and its refinements, the scenarios and the free
    parameters that end at a range bound. Every row of the table names its unit (``[1]``: dimensionless), from
    the document's ``units`` (the plant's units, :func:`eadrc.export.with_plant`) when it has them, else the
    plants' default units (:class:`~eadrc.design.units.PlantUnits`: ``N m``, ``rad``, order 2); a constraint row
    shows its bound with its unit.

    Parameters
    ----------
    doc : dict
        The tuning document (``eadrc tune --json``).

    Returns
    -------
    list of str
        The report's lines.
    """
    d, b = doc["design"], doc["baseline"]["design"]
    units = doc.get("units", {})
    default = PlantUnits()
    b0_unit = units.get("design.b0", default.b0)
    ts = "continuous" if d["ts"] is None else f"ts={d['ts']:g} s"
    label = doc["baseline"].get("label")
    verdict = doc.get("verdict")
    lines = [verdict["sentence"]] if verdict and (verdict["start_kept"] or not verdict["start_meets"]) else []
    lines += [f"tuned:    {_design_line(d, b0_unit)} {ts}",
             f"baseline: {_design_line(b, b0_unit)}" + (f" (the {label})" if label else ""),
             f"objective {doc['objective']:.4g} (baseline {doc['baseline']['objective']:.4g}; "
             f"terms relative to baseline: "
             + ", ".join(f"{k} {v:.3g}" for k, v in doc["objective_terms"].items()) + ")",
             f"{'quantity [unit]':24s}{'tuned':>12s}{'baseline':>12s}"]
    for key, label in MARGIN_ROWS:
        tuned, base = (None if v is None else v * ROW_SCALE.get(key, 1.0) for v in (doc["margins"][key],
                                                                                   doc["baseline"]["margins"][key]))
        lines.append(f"{label:24s}{_fmt(tuned):>12s}{_fmt(base):>12s}")
    violated = False
    for c, cb in zip(doc["constraints"], doc["baseline"]["constraints"], strict=True):
        rel = ">=" if c["kind"] == "min" else "<="
        bad = not cb.get("holds", True)
        violated |= bad
        lines.append(f"{c['name'] + ' ' + rel + ' ' + format(c['bound'], 'g') + _unit(c):24s}{c['value']:12.4g}"
                     f"{format(cb['value'], '.4g') + ('*' if bad else ' '):>13s}"
                     f"{'  active' if c['active'] else ''}".rstrip())
    if violated:
        lines.append("* the baseline violates this bound")
    if "exp1" in doc:
        for k in doc["exp1"]:
            unit = units.get(f"exp1.{k}", default.render(EXP1_UNITS.get(k, "")))
            label = f"exp1 {k}" + (f" [{unit}]" if unit else "")
            lines.append(f"{label:24s}{doc['exp1'][k]:12.4g}{doc['baseline']['exp1'][k]:12.4g}")
    lines.append(f"solved in {doc['solve_time_s']:.2f} s ({doc['starts']} starts)")
    return lines + _result_lines(doc)


def _result_lines(doc: dict) -> list[str]:
    """What the table does not show: the grid and its refinements, the scenarios, the free parameters that end
    at a range bound (each only when the document has it)."""
    lines = []
    if "grid_points" in doc:
        lines.append(f"grid: {doc['grid_points']} points, {doc.get('refinements', 0)} refinement(s) where the exact "
                     "check disagreed with it")
    if doc.get("scenarios"):
        sc = doc["scenarios"]
        lines.append(f"scenarios: {len(sc)} plants (the nominal and draws 0 ... {len(sc) - 2} of the uncertainty), "
                     f"objective on the nominal plant; {sum(bool(c['meets_spec']) for c in sc)}/{len(sc)} meet "
                     "every constraint (verified)")
    elif "scenario_count" in doc:
        lines.append("scenarios: 1 plant (the nominal alone: the plain tuning)")
    for p in doc.get("at_bounds", ()):
        lo, hi = p["range"]
        lines.append(f"note: {p['name']} ends at its {p['side']} bound {p['value']:.6g} (range {lo:.6g} ... "
                     f"{hi:.6g}): a better design may lie beyond it")
    return lines


def observer_comparison_lines(rows: Sequence, wo: float, units: PlantUnits | None = None) -> list[str]:
    """One line per :class:`eadrc.analysis.robust.lmi.ObserverComparison` at the observer bandwidth ``wo`` (the
    noise in ``units``, the plant's; None: the default units)."""
    u = units or PlantUnits()
    return [f"observer {r.label:9s} at wo={wo:.4g}: noise->F H-inf {r.hinf_noise_to_f:.4g}, "
            f"control-noise RMS {r.noise_rms:.3g} {u.input} (1e-4 {u.output} sensor noise), mean|S|^2 near w_ref "
            f"{r.s_ref:.3g}, disk margin {r.disk_margin:.3f}" for r in rows]


def robust_summary_text(res, units: dict) -> str:
    """The text summary of a Monte Carlo run (:class:`eadrc.analysis.robust.RobustResult`): fractions, percentiles
    with ``units`` (field path → unit, the document's), the worst sample."""
    s = res.summary
    lines = [f"{s.n_samples} samples: {100 * s.fraction_stable:.1f} % stable"
             + ("" if s.fraction_meeting_spec is None else f", {100 * s.fraction_meeting_spec:.1f} % meet the spec"),
             f"{'':28s} {'p5':>12s} {'p50':>12s} {'p95':>12s} {'count':>7s}"]
    for k, p in s.percentiles.items():
        u = units.get(f"summary.percentiles.{k}.p5", "")
        cells = ["-" if v is None else f"{v:.5g}" for v in (p.p5, p.p50, p.p95)]
        lines.append(f"{k + ' [' + u + ']':28s} " + " ".join(f"{c:>12s}" for c in cells) + f" {p.count:7d}")
    w = s.worst
    dm = "unstable" if not w.stable else ("-" if w.disk_margin is None else f"disk margin {w.disk_margin:.4g}")
    lines.append(f"worst sample (by disk margin): #{w.index}, {dm}, params "
                 + ", ".join(f"{k} = {v:.6g}" for k, v in w.params.items()))
    return "\n".join(lines)


def metrics_table(rows: list[dict], plant=None, n: int = 2) -> str:
    """The text table of an experiment's runs and their main metrics (rows of :meth:`ExperimentResult.to_dict`);
    each column header names its unit (the plant's units, :func:`eadrc.export.units_for`)."""
    from eadrc.export import METRIC_UNITS, units_for

    units = units_for(METRIC_UNITS, plant, n)
    keys = ("rms_error", "max_error", "rms_error_ss", "iae", "control_rms", "control_noise_rms")
    lines = [f"{'run':32s} " + " ".join(f"{k + '[' + units[k] + ']':>22s}" for k in keys)]
    for row in rows:
        vals = (row["metrics"][k] for k in keys)
        lines.append(f"{row['label']:32s} " + " ".join("{:>22s}".format("-") if v is None else f"{v:22.4e}"
                                                       for v in vals))
    return "\n".join(lines)


PROGRESS_AFTER_S = 2.0
"""The progress bar appears once a run has taken this long (on a terminal, on stderr)."""


class ProgressLine:
    """The progress bar of a run on a terminal: one stderr line redrawn in place (``\\r``), shown once the run has
    taken :data:`PROGRESS_AFTER_S`; the bar, the samples done, the time taken and the estimate of the time left.

    Every redraw covers the previous text in full (a shorter line leaves no stale characters), and the last one,
    when every sample is in, gives the total time instead of an estimate and ends the line. :meth:`clear` and
    :meth:`redraw` let a warning take a line of its own while the bar is shown.

    Parameters
    ----------
    start : float
        When the run started, on ``clock``.
    stream : file, optional
        Where the line goes (default ``sys.stderr``).
    clock : callable
        Seconds (default :func:`time.perf_counter`).
    """

    WIDTH = 30
    """Characters of the bar."""

    def __init__(self, start: float, stream=None, clock=time.perf_counter) -> None:
        self.start, self.clock = start, clock
        self.stream = sys.stderr if stream is None else stream
        self.text = ""  # the line on the screen now ("" while not shown, and once ended)
        self.last = ""

    def __call__(self, done: int, total: int) -> None:
        elapsed = self.clock() - self.start
        if not self.last and elapsed < PROGRESS_AFTER_S:
            return  # a short run shows no bar, not even its end
        bar = "#" * int(self.WIDTH * done / total)
        head = f"robust: [{bar:.<{self.WIDTH}}] {done}/{total} samples"
        if done < total:
            eta = elapsed * (total - done) / done if done else math.nan
            self._draw(f"{head}, {elapsed:.0f} s, ~{eta:.0f} s left")
        else:
            self._draw(f"{head} in {elapsed:.1f} s")
            print(file=self.stream, flush=True)
            self.text = ""

    def _draw(self, text: str) -> None:
        print("\r" + text.ljust(len(self.text)), end="", file=self.stream, flush=True)
        self.text = self.last = text

    def clear(self) -> None:
        """Blank the line (before another line is printed)."""
        if self.text:
            print("\r" + " " * len(self.text) + "\r", end="", file=self.stream, flush=True)

    def redraw(self) -> None:
        """Draw the line again (after another line was printed)."""
        if self.text:
            print("\r" + self.text, end="", file=self.stream, flush=True)


def stderr_is_terminal() -> bool:
    """Whether stderr is a terminal (progress lines are shown only there)."""
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def simulation_progress(duration: float):
    """The ``progress`` callback of :func:`~eadrc.analysis.time.simulation.simulate` for a run of ``duration``
    seconds: one updated stderr line per run, ended when the run is done."""

    def show(fraction: float) -> None:
        print(f"\rsimulate: {100 * fraction:5.1f} % ({fraction * duration:.1f} s)", end="", file=sys.stderr)
        if fraction >= 1.0:
            print(file=sys.stderr)

    return show
