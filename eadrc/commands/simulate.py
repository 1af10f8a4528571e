"""``eadrc simulate``: run one of the paper's experiments (Exp1–Exp4) in closed-loop simulation."""

from __future__ import annotations

import csv
import json
import math
import sys

from eadrc.cli import CliError, add_design_flags, parse_one

MAX_SAMPLES = 10_000_000
"""Longest run the command accepts, in samples (about 1 GB of recorded signals)."""


def register(sub) -> None:
    """Add the ``simulate`` subcommand to ``sub``."""
    p = sub.add_parser("simulate", help="closed-loop simulation of the paper's experiments")
    p.add_argument("--experiment", required=True, help="exp1 | exp2 | exp3 | exp4")
    add_design_flags(p)
    p.add_argument("--ts", type=float, default=1e-3, help="sampling time [s] (default 0.001)")
    p.add_argument("--method", choices=("zoh", "euler"), default="zoh", help="observer discretisation")
    p.add_argument("--law", choices=("francis", "naive"), default=None,
                   help="discrete control law (default: the design stage's, francis for zoh)")
    p.add_argument("--duration", type=float, default=None, help="run length [s] (default 20)")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--plot", metavar="FILE", default=None, help="write a time plot (PNG/PDF/SVG)")
    p.add_argument("--csv", metavar="FILE", default=None, help="write the sampled signals of every run")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run the experiment and print or write its metrics; returns the exit code."""
    from eadrc.analysis.experiments import EXPERIMENTS, run_experiment

    if args.experiment not in EXPERIMENTS:
        raise CliError(f"--experiment must be one of {', '.join(EXPERIMENTS)}, got {args.experiment!r}")
    if not (math.isfinite(args.ts) and args.ts > 0):
        raise CliError(f"--ts must be > 0 s, got {args.ts!r}")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise CliError(f"--duration must be > 0 s, got {args.duration!r}")
    if args.duration is not None and args.duration / args.ts > MAX_SAMPLES:
        raise CliError(f"--duration must be <= {MAX_SAMPLES * args.ts:g} s at --ts {args.ts:g} "
                       f"({MAX_SAMPLES:.0e} samples), got {args.duration:g}")
    if args.seed < 0:
        raise CliError(f"--seed must be an integer >= 0, got {args.seed}")
    wc, wo = parse_one("--wc", args.wc), parse_one("--wo", args.wo)
    wr = parse_one("--wr", args.wr) if args.wr is not None else None
    b0 = parse_one("--b0", args.b0) if args.b0 is not None else None
    out = run_experiment(args.experiment, observer=args.observer, wc=wc, wo=wo, wr=wr, duration=args.duration,
                         seed=args.seed, b0=b0, ts=args.ts, method=args.method,
                         law=args.law)
    if args.csv:
        _write_csv(args.csv, out)
    if args.plot:
        from eadrc.analysis.plot_time import plot_experiment

        plot_experiment(out, args.plot)
    rows = [_row(r) for r in out.runs]
    if args.json:
        json.dump({"experiment": out.name, "runs": rows}, sys.stdout, indent=2)
        print()
    else:
        print(f"{out.name}: {out.description}")
        keys = ("rms_error", "max_error", "rms_error_ss", "iae", "control_rms", "control_noise_rms")
        print(f"{'run':32s} " + " ".join(f"{k:>17s}" for k in keys))
        for row in rows:
            vals = (row["metrics"][k] for k in keys)
            print(f"{row['label']:32s} " + " ".join("{:>17s}".format("-") if v is None else f"{v:17.4e}" for v in vals))
    return 0


def _row(run) -> dict:
    d = run.design
    return {"label": run.label, "observer": d.observer.name if hasattr(d.observer, "name") else str(d.observer),
            "wc": d.wc, "wo": d.wo, "wr": list(d.wr)[0] if len(d.wr) else None, "b0": d.b0,
            "metrics": run.result.metrics.as_dict()}


def _write_csv(path: str, out) -> None:
    cols = ("t", "r", "theta1", "theta2", "theta3", "e", "e_meas", "u", "F_true", "F_hat", "e_hat")
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("run",) + cols)
        for run in out.runs:
            s = run.result
            data = (s.r, s.theta[:, 0], s.theta[:, 1], s.theta[:, 2], s.e, s.e_meas, s.u, s.F_true, s.F_hat,
                    s.e_hat)
            for k in range(s.t.size):
                w.writerow((run.label, f"{s.t[k]:.6f}", *(f"{float(c[k]):.17g}" for c in data)))
