"""``eadrc margins``: stability verdict, crossings and margins of W = Gc·Gp over a grid of designs."""

from __future__ import annotations

import json

from eadrc.cli import CliError, Outputs, add_design_flags, designs_from_args, parse_float_list, parse_one, warn


def register(sub) -> None:
    """Add the ``margins`` subcommand to ``sub``."""
    p = sub.add_parser("margins", help="gain/phase/disk/delay margins of the loop Gc·Gp (Tables 1–2)")
    add_design_flags(p, lists=True)
    p.add_argument("--ts", default=None, help="sampling time [s]: analyse the sampled loop (default continuous)")
    p.add_argument("--method", choices=("zoh", "euler"), default=None,
                   help="discretisation of the controller with --ts (default zoh)")
    p.add_argument("--json", action="store_true", help="print {\"rows\": [...]} as JSON")
    p.add_argument("--plot", default=None, metavar="FILE", help="write |Ge|, |Gd|, |Gn| of the designs to FILE")
    p.set_defaults(func=run)


def run(args) -> int:
    """Compute and print the margins of every design of the grid; returns the exit code."""
    from eadrc.analysis.frequency import format_table, margins

    if args.observer == "gpio" and args.wr is not None:
        parse_float_list("--wr", args.wr, key="frequency")  # still validated, then ignored
    designs = designs_from_args(args, lists=True)
    ts = None
    if args.ts is not None:
        ts = parse_one("--ts", args.ts, key="ts")
    if args.method is not None and ts is None:
        raise CliError("--method needs --ts (the continuous loop has no discretisation)")
    method = args.method or "zoh"
    plot = Outputs.file("--plot", args.plot, plot=True) if args.plot is not None else None
    if ts is not None:
        for d in designs:  # Nyquist, wo*ts and the Euler stability check, before any work
            d.discretize(ts, method=method)
    for d in designs:
        if d.wo <= d.wc:
            warn(f"wo = {d.wo:g} <= wc = {d.wc:g}: the observer is not faster than the loop")
    results = [margins(d, ts=ts, method=method) for d in designs]
    if plot is not None:
        with Outputs() as out:
            _plot(designs, ts, method, out.stage(plot))
    if args.json:
        print(json.dumps({"rows": [r.to_dict() for r in results]}, indent=1))
    else:
        print(format_table(results))
    return 0


def _plot(designs, ts, method: str, path) -> None:
    import numpy as np

    from eadrc.analysis import plot_frequency as pf
    from eadrc.analysis.frequency import closed_loop_maps

    fig, axes = pf.plt.subplots(3, 1, figsize=(7, 10), sharex=True)
    try:
        if method == "zoh":
            for ax, which in zip(axes, ("Ge", "Gd", "Gn"), strict=True):
                pf.sensitivity_plot(designs, which, ts=ts, ax=ax)
        else:  # the same figure with the Euler controller
            omega = np.geomspace(0.1, 1e3, 3000)
            maps = [closed_loop_maps(d, omega, ts=ts, method=method) for d in designs]
            for ax, which in zip(axes, ("Ge", "Gd", "Gn"), strict=True):
                for d, m in zip(designs, maps, strict=True):
                    mag = np.abs(getattr(m, which))
                    ax.semilogx(omega, 20 * np.log10(np.maximum(mag, 1e-300)), label=pf._label(d))
                ax.set_ylabel("magnitude [dB]")
                ax.set_title(pf._TITLES[which])
                ax.grid(True, which="both", alpha=0.3)
                ax.legend(fontsize=7)
            axes[-1].set_xlabel("ω [rad/s]")
        fig.tight_layout()
        fig.savefig(path)
    finally:
        pf.plt.close(fig)
