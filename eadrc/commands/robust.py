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
import os
import time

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
from eadrc.commands.jobfile import plant_of
from eadrc.reports import ProgressLine, robust_summary_text, stderr_is_terminal

__all__ = ["register", "run", "SECTIONS"]

SECTIONS = ("plant", "defaults", "uncertainty", "design", "constraints", "tune")
DESIGN_KEYS = ("observer", "wc", "wo", "wr", "b0")
MAX_WORKERS = 256
MAX_BATCH = 100_000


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
        from eadrc.commands.tunekeys import constraints_from_table

        kw, names = constraints_from_table(data["constraints"])
    try:
        return TuneSpec(**kw, ts=ts)
    except InputError as exc:
        msg = str(exc)
        key = msg.split(" ", 1)[0]
        raise CliError(names.get(key, key) + msg[len(key):]) from None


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
    plant = plant_of(args, data)
    unc = Uncertainty.from_table(data["uncertainty"], plant)
    design = _design(args, data, plant)
    spec = _spec(data, ts)
    if ts is not None:
        design.discretize(ts)  # --ts against the design (Nyquist, wo*ts) before any work
    return _execute(args, design, unc, n, ts, spec, duration, batch, workers, scheduler, plot, out_path)


def _execute(args, design, unc, n, ts, spec, duration, batch, workers, scheduler, plot, out_path) -> int:
    from eadrc.workflows.robust import MAX_JSON_SAMPLES, MonteCarloJob

    job = MonteCarloJob.of(design, unc, n, ts=ts, spec=spec, simulate=args.simulate, duration=duration, batch=batch,
                           workers=workers, scheduler=scheduler)
    keep = MAX_JSON_SAMPLES if args.json else (min(n, 2000) if plot is not None else 0)
    with Outputs() as outputs:
        stream = None
        if out_path is not None:
            stream = outputs.stage(out_path).open("w", encoding="utf-8")
            stream.write(json.dumps(job.header()) + "\n")

        def write(samples) -> None:
            if stream is not None:
                stream.write("".join(json.dumps(s.to_dict()) + "\n" for s in samples))

        bar = ProgressLine(time.perf_counter()) if stderr_is_terminal() else None

        def lost_worker(note: str) -> None:  # a line of its own, the bar drawn again below it
            if bar is not None:
                bar.clear()
            warn(note)
            if bar is not None:
                bar.redraw()

        try:
            report = job.run(keep=keep, progress=bar, on_samples=write, on_warning=lost_worker)
        finally:
            if stream is not None:
                stream.close()
        if plot is not None:
            from eadrc.analysis.plots.robust import robust_plot

            robust_plot(report.result, report.envelope(), str(outputs.stage(plot)))
    if args.json:
        print(json.dumps(report.to_dict(max_samples=MAX_JSON_SAMPLES), indent=1))
    else:
        print(robust_summary_text(report.result, report.units()))
    return 0
