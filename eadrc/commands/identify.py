"""``eadrc identify``: dominant frequency of a signal by Welch PSD (Fig. 9)."""

from __future__ import annotations

import json
import math
import sys

from eadrc.cli import CliError


def register(sub) -> None:
    """Add the ``identify`` subcommand to ``sub``."""
    p = sub.add_parser("identify", help="dominant frequency of a CSV column (or a simulated open-loop run) by PSD")
    p.add_argument("file", nargs="?", default=None,
                   help="CSV file with a header row (omit to analyse a simulated open-loop run of the plant)")
    p.add_argument("--column", default=None, help="column to analyse (required with FILE)")
    p.add_argument("--fs", type=float, default=None, help="sampling frequency [Hz] (required with FILE)")
    p.add_argument("--nperseg", type=int, default=None, help="Welch segment length (default half the record)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    """Estimate the dominant frequency of a signal by Welch's PSD; returns the exit code."""
    from eadrc.analysis.psd import open_loop_run, read_csv_column, welch_psd

    if args.file is None:
        x = open_loop_run().theta1
        fs = 1000.0
        source = "simulated open-loop run (theta1, 2.44 Hz torque)"
    else:
        if args.column is None or args.fs is None:
            raise CliError("identify: FILE needs --column NAME and --fs HZ")
        if not (math.isfinite(args.fs) and args.fs > 0):
            raise CliError(f"--fs must be > 0 Hz, got {args.fs!r}")
        try:
            x = read_csv_column(args.file, args.column)
        except OSError as exc:
            raise CliError(f"cannot read {args.file}: {exc.strerror}") from None
        fs = args.fs
        source = f"{args.file}:{args.column}"
    res = welch_psd(x, fs, args.nperseg)
    if args.json:
        json.dump({"source": source, **res.as_dict()}, sys.stdout, indent=2)
        print()
    else:
        print(f"{source}: dominant {res.dominant_hz:.4g} Hz ({2 * math.pi * res.dominant_hz:.4g} rad/s), "
              f"resolution {res.resolution_hz:.3g} Hz")
    return 0
