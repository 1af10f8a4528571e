"""``eadrc identify``: dominant frequency of a signal by Welch PSD (Fig. 9)."""

from __future__ import annotations

import json
import math
import sys

from eadrc.cli import CliError, parse_number
from eadrc.design.limits import LIMITS


def register(sub) -> None:
    """Add the ``identify`` subcommand to ``sub``."""
    p = sub.add_parser("identify", help="dominant frequency of a CSV column (or a simulated open-loop run) by PSD")
    p.add_argument("file", nargs="?", default=None,
                   help="CSV file with a header row (omit to analyse a simulated open-loop run of the plant)")
    p.add_argument("--column", default=None, help="column to analyse (required with FILE)")
    p.add_argument("--fs", default=None, help="sampling frequency [Hz] (required with FILE)")
    p.add_argument("--nperseg", default=None, help="Welch segment length >= 8 (default half the record)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    """Estimate the dominant frequency of a signal by Welch's PSD; returns the exit code."""
    from eadrc.analysis.psd import open_loop_run, read_csv_column, welch_psd

    nperseg = None
    if args.nperseg is not None:
        try:
            nperseg = int(args.nperseg)
        except ValueError:
            raise CliError(f"--nperseg must be an integer >= 8, got {args.nperseg!r}") from None
        if nperseg < 8:
            raise CliError(f"--nperseg must be an integer >= 8, got {nperseg}")
    if args.file is None:
        if args.column is not None or args.fs is not None:
            raise CliError("identify: --column and --fs need FILE (without FILE a simulated run is analysed)")
        x = open_loop_run().theta1
        fs = 1000.0
        source = "simulated open-loop run (theta1, 2.44 Hz torque)"
    else:
        if args.column is None or args.fs is None:
            raise CliError("identify: FILE needs --column NAME and --fs HZ")
        fs = parse_number("--fs", args.fs, "fs")
        try:
            x = read_csv_column(args.file, args.column)
        except OSError as exc:
            raise CliError(f"cannot read {args.file}: {exc.strerror}") from None
        if x.size < LIMITS["csv_rows"].lo:
            raise CliError(f"{args.file}: column {args.column!r} must have at least {LIMITS['csv_rows'].lo:g} "
                           f"samples, got {x.size}")
        source = f"{args.file}:{args.column}"
    if nperseg is not None and nperseg > x.size:
        raise CliError(f"--nperseg must be in [8, {x.size}] (the record's length), got {nperseg}")
    res = welch_psd(x, fs, nperseg)
    if args.json:
        json.dump({"source": source, **res.to_dict()}, sys.stdout, indent=2)
        print()
    else:
        print(f"{source}: dominant {res.dominant_hz:.4g} Hz ({2 * math.pi * res.dominant_hz:.4g} rad/s), "
              f"resolution {res.resolution_hz:.3g} Hz")
    return 0
