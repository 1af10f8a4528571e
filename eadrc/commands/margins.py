"""``eadrc margins``: stability verdict, crossings and margins of W = Gc·Gp over a grid of designs."""

from __future__ import annotations

import json
import sys

from eadrc.analysis.frequency import format_table, margins
from eadrc.cli import CliError, add_design_flags, designs_from_args, parse_float_list, parse_one


def register(sub) -> None:
    """Add the ``margins`` subcommand to ``sub``."""
    p = sub.add_parser("margins", help="gain/phase/disk/delay margins of the loop Gc·Gp (Tables 1–2)")
    add_design_flags(p, lists=True)
    p.add_argument("--ts", default=None, help="sampling time [s]: analyse the sampled loop (default continuous)")
    p.add_argument("--json", action="store_true", help="print {\"rows\": [...]} as JSON")
    p.add_argument("--plot", default=None, metavar="FILE", help="write |Ge|, |Gd|, |Gn| of the designs to FILE")
    p.set_defaults(func=run)


def run(args) -> int:
    """Compute and print the margins of every design of the grid; returns the exit code."""
    if args.observer == "gpio" and args.wr is not None:
        parse_float_list("--wr", args.wr)  # still validated, then ignored
    designs = designs_from_args(args, lists=True)
    ts = None
    if args.ts is not None:
        ts = parse_one("--ts", args.ts)
    for d in designs:
        if d.wo <= d.wc:
            print(f"eadrc: warning: wo = {d.wo:g} <= wc = {d.wc:g}: the observer is not faster than the loop",
                  file=sys.stderr)
    results = [margins(d, ts=ts) for d in designs]
    if args.plot:
        _plot(designs, ts, args.plot)
    if args.json:
        print(json.dumps({"rows": [r.to_row() for r in results]}, indent=1))
    else:
        print(format_table(results))
    return 0


def _plot(designs, ts, path: str) -> None:
    from eadrc.analysis import plot_frequency as pf

    fig, axes = pf.plt.subplots(3, 1, figsize=(7, 10), sharex=True)
    for ax, which in zip(axes, ("Ge", "Gd", "Gn"), strict=True):
        pf.sensitivity_plot(designs, which, ts=ts, ax=ax)
    fig.tight_layout()
    try:
        fig.savefig(path)
    except (OSError, ValueError) as exc:
        raise CliError(f"--plot: cannot write {path!r}: {exc}") from None
    finally:
        pf.plt.close(fig)
