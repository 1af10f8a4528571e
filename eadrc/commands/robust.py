"""``eadrc robust``: Monte Carlo over plant uncertainty (a thin layer over :func:`eadrc.analysis.robust.robust`).

The TOML file gives the spread and, optionally, the plant, the design and the constraints; flags override it::

    [plant]        the plant (a plant file's table; or --plant NAME|FILE.toml, not both; default the ECP 205a)
    [defaults]     the plant's defaults (with [plant])
    [uncertainty]  seed = 1, "inertias[1]" = { relative = 0.2 }, "stiffness[2]" = { uniform = [0.9, 1.5] },
                   "damping[3]" = { normal = [0.0015, 0.0003] }            (required; see eadrc.design.uncertainty)
    [design]       observer = "reso" | "gpio", wc, wo, wr, b0              (the design flags override it)
    [constraints]  the tuner's constraint keys (as in `eadrc tune`; false switches one off)
    [tune]         ts: the default of --ts (the loop the tuning was verified on); the other keys are the
                   tuner's and are not read here (the same file serves `eadrc tune`)

Output: a text summary (fractions, the 5/50/95 % percentiles with units, the worst sample); ``--json`` the
summary document with the samples (at most 10⁴ of them); ``--out FILE.jsonl`` one line per sample, streamed as the
batches finish (the first line is a header with the units, the plant and the design; every other line is a
sample row); ``--plot FILE`` histograms of the margins and the envelope of |S|.

Execution on Dask: in this process by default; ``--workers K`` a local cluster of K processes; ``--scheduler
ADDRESS`` (or the ``DASK_SCHEDULER_ADDRESS`` environment variable) an existing cluster. A worker of the cluster that
is lost during the run is said in one warning line (Dask re-runs its tasks on the others; the result does not
change). On a terminal a progress line on stderr shows the samples done and the time left, and ends with the total
time.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

from eadrc.cli import (
    CliError,
    InputError,
    Outputs,
    add_design_flags,
    designs_from_args,
    parse_number,
    read_toml,
    toml_design_text,
    toml_number,
    warn,
)

__all__ = ["register", "run", "robust_units", "SECTIONS", "PROGRESS_AFTER_S", "ProgressLine"]

SECTIONS = ("plant", "defaults", "uncertainty", "design", "constraints", "tune")
DESIGN_KEYS = ("observer", "wc", "wo", "wr", "b0")
MAX_WORKERS = 256
MAX_BATCH = 100_000
MAX_JSON_SAMPLES = 10_000
"""``--json`` carries at most this many samples (the summary covers them all)."""
PROGRESS_AFTER_S = 2.0
"""The progress bar appears once a run has taken this long (on a terminal, on stderr)."""


def register(sub) -> None:
    """Add the ``robust`` subcommand to ``sub``."""
    from eadrc.analysis.robust import DEFAULT_BATCH, MAX_SAMPLES
    from eadrc.cli import COMMANDS

    p = sub.add_parser("robust", help=COMMANDS["robust"])
    p.add_argument("file", nargs="?", default=None, metavar="FILE.toml",
                   help="TOML file with [uncertainty] and optionally [plant], [design], [constraints], [tune] ts")
    add_design_flags(p)
    p.set_defaults(observer=None)  # reso unless --observer or [design] observer says otherwise
    p.add_argument("--samples", default="1000", help=f"number of perturbed plants, in [1, {MAX_SAMPLES}] (default "
                                                     "1000)")
    p.add_argument("--ts", default=None, help="sampling time [s]: analyse the sampled loop (default [tune] ts of "
                                              "FILE, else the continuous loop)")
    p.add_argument("--simulate", action="store_true", help="also simulate Exp1-style reference tracking on every "
                                                           "stable sample (slow)")
    p.add_argument("--duration", default=None, help="simulated run length [s] with --simulate (default 20)")
    p.add_argument("--json", action="store_true", help="print the summary and the samples (at most 10^4) as JSON")
    p.add_argument("--plot", default=None, metavar="FILE", help="figure: histograms of the margins and the envelope "
                                                               "of |S|")
    p.add_argument("--out", default=None, metavar="FILE.jsonl", help="stream one JSON line per sample to FILE "
                                                                     "(header line first)")
    p.add_argument("--workers", default=None, help=f"start a local Dask cluster of K worker processes, in [1, "
                                                   f"{MAX_WORKERS}] (default: in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of an existing Dask scheduler, e.g. tcp://host:8786 (default: the "
                        "DASK_SCHEDULER_ADDRESS environment variable, else in this process)")
    p.add_argument("--batch", default=None, help=f"samples per task, in [1, {MAX_BATCH}] (default {DEFAULT_BATCH})")
    p.set_defaults(func=run)


def _read(path: str) -> dict:
    data = read_toml(path)
    for section, body in data.items():
        if section not in SECTIONS:
            raise CliError(f"unknown section [{section}] in {path} (allowed: {', '.join(SECTIONS)})")
        if not isinstance(body, dict):
            raise CliError(f"{section} must be a table in {path}")
    for key in data.get("design", {}):
        if key not in DESIGN_KEYS:
            raise CliError(f"unknown key design.{key} in {path} (allowed: {', '.join(DESIGN_KEYS)})")
    return data


def _int(name: str, text: str, lo: int, hi: int) -> int:
    try:
        v = int(str(text).strip())
    except ValueError:
        raise CliError(f"{name} must be an integer in [{lo}, {hi}], got {text!r}") from None
    if not lo <= v <= hi:
        raise CliError(f"{name} must be an integer in [{lo}, {hi}], got {text!r}")
    return v


def _plant(args, data: dict):
    from eadrc.cli import plant_from_args

    if "plant" not in data:
        if "defaults" in data:
            raise CliError(f"[defaults] in {args.file} needs a [plant] table (the defaults belong to that plant)")
        return plant_from_args(args)
    if args.plant is not None:
        raise CliError(f"the plant is given twice: --plant {args.plant} and the [plant] table of {args.file}; "
                       "give one of them")
    from eadrc.plants import plant_from_document

    try:
        return plant_from_document(data, Path(args.file).parent)
    except OSError as exc:
        raise CliError(f"[plant] file: {exc.strerror or exc}: {exc.filename}") from None


def _design(args, data: dict, plant):
    """The design flags over the file's [design] values (a flag wins); errors name the flag or the key."""
    des = data.get("design", {})
    names = {}
    ns = argparse.Namespace(observer=args.observer, wc=args.wc, wo=args.wo, wr=args.wr, b0=args.b0)
    ns.observer = args.observer or "reso"
    if "observer" in des and args.observer is None:
        if not isinstance(des["observer"], str) or des["observer"] not in ("reso", "gpio"):
            raise CliError(f"design.observer must be \"reso\" or \"gpio\", got {des['observer']!r}")
        ns.observer = des["observer"]
        names["observer"] = "design.observer"
    for key in ("wc", "wo", "wr", "b0"):
        if getattr(args, key) is not None or key not in des:
            continue
        setattr(ns, key, toml_design_text(f"design.{key}", des[key], key))
        names[key] = f"design.{key}"
    return designs_from_args(ns, plant=plant, names=names)


def _spec(data: dict, ts: float | None):
    """The tuner's spec from [constraints] (the tune command's parser), at the analysed loop's ``ts``."""
    from eadrc.analysis.tuning import TuneSpec

    kw: dict = {}
    names: dict[str, str] = {}
    if "constraints" in data:
        from eadrc.commands.tune import constraints_from_table

        kw, names = constraints_from_table(data["constraints"])
    try:
        return TuneSpec(**kw, ts=ts)
    except InputError as exc:
        msg = str(exc)
        key = msg.split(" ", 1)[0]
        raise CliError(names.get(key, key) + msg[len(key):]) from None


def robust_units(job) -> dict[str, str]:
    """The units of every number of the ``--json`` document and the ``--out`` rows (templates;
    :func:`eadrc.export.with_plant` fills in the plant's units)."""
    from eadrc.analysis.robust import MARGIN_KEYS, PERCENTILES
    from eadrc.export import MARGINS_UNITS, METRIC_UNITS

    margin = {k: MARGINS_UNITS[k] for k in MARGIN_KEYS}
    plant = job.design.plant
    cons = {c.name: (c.unit_for(plant) or "1") for c in job.spec.constraints()} if job.spec is not None else {}
    params = {d.key: _param_unit(job.uncertainty.nominal, d.key) for d in job.uncertainty.distributions}
    named = {**margin, **{f"constraint.{k}": u for k, u in cons.items()},
             **({f"metric.{k}": u for k, u in METRIC_UNITS.items()} if job.simulate else {})}
    out = {"design.wc": "rad/s", "design.wo": "rad/s", "design.wr": "rad/s", "design.b0": "{b0}", "ts": "s",
           "uncertainty.seed": "1 (integer)", "uncertainty.parameters[]": "the unit of the parameter (params.<key>)",
           "summary.n_samples": "1 (count)", "summary.fraction_stable": "1", "summary.fraction_meeting_spec": "1",
           "summary.percentiles.<name>.count": "1 (count of samples that define it)"}
    out.update({f"summary.percentiles.{k}.p{int(p)}": u for k, u in named.items() for p in PERCENTILES})
    for prefix in ("samples[].", "summary.worst."):
        out.update({f"{prefix}index": "1 (sample index)", f"{prefix}unstable_count": "1 (count)"})
        out.update({f"{prefix}params.{k}": u for k, u in params.items()})
        out.update({f"{prefix}{k}": u for k, u in margin.items()})
        for k, u in cons.items():
            out.update({f"{prefix}constraints.{k}.value": u, f"{prefix}constraints.{k}.bound": u})
        if job.simulate:
            out.update({f"{prefix}metrics.{k}": u for k, u in METRIC_UNITS.items()})
    if job.spec is not None:
        from eadrc.analysis.tuning.spec import spec_units

        out.update({f"spec.{k}": u for k, u in spec_units(plant).items()})
        out["spec.noise_corner"] = "rad/s"
    out["timings"] = ("s (startup_s, warmup_s, compute_s); batches, batch, workers, workers_lost (workers of the "
                      "cluster lost during the run, their tasks re-run): counts")
    return out


def _param_unit(plant, key: str) -> str:
    field = key.split("[", 1)[0]
    if plant.kind == "chain":
        return {"inertias": "kg m^2", "stiffness": "N m/rad", "damping": "N m s/rad",
                "coupling_damping": "N m s/rad", "coulomb": "N m"}[field]
    return ("coefficient of s^k in the numerator of y/u (unit: output/input times s^k)" if field == "num"
            else "coefficient of s^k in the denominator (unit: s^k)")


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


def _terminal() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def run(args) -> int:
    """Run the Monte Carlo the file and the flags describe; returns the exit code."""
    from eadrc.analysis.robust import DEFAULT_BATCH, MAX_SAMPLES
    from eadrc.design.uncertainty import Uncertainty

    if args.file is None:
        raise CliError("robust needs FILE.toml with an [uncertainty] table (e.g. \"inertias[1]\" = "
                       "{ relative = 0.2 })")
    data = _read(args.file)
    n = _int("--samples", args.samples, 1, MAX_SAMPLES)
    batch = _int("--batch", args.batch, 1, MAX_BATCH) if args.batch is not None else DEFAULT_BATCH
    workers = _int("--workers", args.workers, 1, MAX_WORKERS) if args.workers is not None else None
    scheduler = args.scheduler
    if scheduler is not None and (not scheduler.strip() or any(c.isspace() for c in scheduler)):
        raise CliError(f"--scheduler must be a scheduler address such as tcp://host:8786, got {scheduler!r}")
    if scheduler is None and workers is None:
        env = os.environ.get("DASK_SCHEDULER_ADDRESS", "").strip()
        scheduler = env or None
    if workers is not None and args.scheduler is not None:
        raise CliError("--workers and --scheduler exclude each other (a local cluster or an existing one)")
    if args.ts is not None:
        ts = parse_number("--ts", args.ts, "ts")
    elif "ts" in data.get("tune", {}):
        ts = toml_number("tune.ts", data["tune"]["ts"], "ts")
    else:
        ts = None
    if args.duration is not None and not args.simulate:
        raise CliError("--duration needs --simulate")
    from eadrc.analysis.robust import SIM_TS
    from eadrc.commands.simulate import _duration  # the simulate command's rule (> 0, at most MAX_SAMPLES samples)

    duration = _duration(args.duration, ts if ts is not None else SIM_TS) if args.simulate else 20.0
    plot = Outputs.file("--plot", args.plot, plot=True) if args.plot is not None else None
    out_path = Outputs.file("--out", args.out) if args.out is not None else None
    if out_path is not None and out_path.suffix.lower() != ".jsonl":
        raise CliError(f"--out: the file name must end in .jsonl, got {args.out!r}")
    if "uncertainty" not in data:
        raise CliError(f"{args.file} has no [uncertainty] table (e.g. \"inertias[1]\" = {{ relative = 0.2 }})")
    plant = _plant(args, data)
    unc = Uncertainty.from_table(data["uncertainty"], plant)
    design = _design(args, data, plant)
    spec = _spec(data, ts)
    if ts is not None:
        design.discretize(ts)  # --ts against the design (Nyquist, wo*ts) before any work
    return _execute(args, design, unc, n, ts, spec, duration, batch, workers, scheduler, plot, out_path)


def _execute(args, design, unc, n, ts, spec, duration, batch, workers, scheduler, plot, out_path) -> int:
    from eadrc.analysis.robust import RobustJob, robust
    from eadrc.export import with_plant

    nord = design.observer.n
    job = RobustJob(design, unc, ts, "zoh", spec.resolved(design.plant, design), args.simulate, duration)
    units = robust_units(job)
    keep = MAX_JSON_SAMPLES if args.json else (min(n, 2000) if plot is not None else 0)
    with Outputs() as outputs:
        stream = None
        if out_path is not None:
            stream = outputs.stage(out_path).open("w", encoding="utf-8")
            header = with_plant({"header": True, "design": {"observer": design.observer.name, "wc": design.wc,
                                                            "wo": design.wo, "wr": list(design.wr),
                                                            "b0": design.b0},
                                 "uncertainty": unc.to_dict(), "ts": ts, "n_samples": n, "units": units},
                                design.plant, nord)
            stream.write(json.dumps(header) + "\n")

        def write(samples) -> None:
            if stream is not None:
                stream.write("".join(json.dumps(s.to_dict()) + "\n" for s in samples))

        bar = ProgressLine(time.perf_counter()) if _terminal() else None

        def lost_worker(note: str) -> None:  # a line of its own, the bar drawn again below it
            if bar is not None:
                bar.clear()
            warn(note)
            if bar is not None:
                bar.redraw()

        try:
            res = robust(design, unc, n, ts=ts, spec=job.spec, simulate=args.simulate, duration=duration,
                         batch=batch, workers=workers, scheduler=scheduler, keep=keep, progress=bar,
                         on_samples=write, on_warning=lost_worker)
        finally:
            if stream is not None:
                stream.close()
        if plot is not None:
            from eadrc.analysis.plots.robust import robust_plot
            from eadrc.analysis.robust import sensitivity_envelope

            env = sensitivity_envelope(res.job, [s.index for s in res.samples[:500]])
            robust_plot(res, env, str(outputs.stage(plot)))
    if args.json:
        doc = res.to_dict(max_samples=MAX_JSON_SAMPLES)
        doc["timings"] = res.timings
        doc["units"] = units
        print(json.dumps(with_plant(doc, design.plant, nord), indent=1))
    else:
        print(summary_text(res, with_plant({"units": units}, design.plant, nord)["units"]))
    return 0


def summary_text(res, units: dict) -> str:
    """The text summary: fractions, percentiles with units, the worst sample."""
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

