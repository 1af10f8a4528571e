"""``eadrc identify``: dominant frequency of a signal by Welch PSD (Fig. 9).

The sampling frequency comes from the file's time column (``--time-column``, default the column ``t`` or
``time`` [s]) or from ``--fs``, which overrides the default time column; ``--fs`` and ``--time-column`` exclude
each other (one source of fs, no silent choice between two that disagree). A time column must be increasing and
uniform: every sample interval within :data:`~eadrc.analysis.identify.psd.TIME_JITTER` (1 %) of the median, whose
inverse is fs. A multi-run file of ``eadrc simulate --csv`` (a ``run`` column) needs ``--run NAME`` unless it
holds one run.

Without FILE the signal is a simulated open-loop run of ``--plant`` (default the ECP 205a; any chain or TF with a
model, a measured response is refused): a harmonic input at ``--excitation-hz`` (default the plant's
``reference_hz``, 2.44 Hz for the ECP 205a) of ``--amplitude`` (default 15 % of the plant's input limit, 0.3 N m for
the ECP 205a), its measured output analysed. A plant without these needs the flags. The dominant frequency in
rad/s is the RESO's ω_r (``--wr`` of the other commands; ``wr`` in the JSON).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from eadrc.cli import CliError, InputError, Outputs, add_plant_flag, parse_number, plant_from_args, warn
from eadrc.design.limits import LIMITS

__all__ = ["register", "run", "SIGNAL_UNITS"]

SIGNAL_UNITS = {"r": "{y}", "theta1": "{y}", "theta2": "{y}", "theta3": "{y}", "omega1": "rad/s",
                "omega2": "rad/s", "omega3": "rad/s", "e": "{y}", "e_meas": "{y}", "e_hat": "{y}", "u": "{u}",
                "F_true": "{F}", "F_hat": "{F}"}
"""Units of the columns ``eadrc simulate --csv`` writes (templates in the plant's units,
:func:`eadrc.export.units_for`; any other column's unit is shown as ``unit``)."""


def _signal_unit(column: str, plant=None) -> str:
    """The unit of a ``--csv`` column in ``plant``'s units (None: the default units; ``unit`` if unknown)."""
    from eadrc.export import units_for

    return units_for({"c": SIGNAL_UNITS.get(column, "unit")}, plant, plant and plant.relative_degree or 2)["c"]


def register(sub) -> None:
    """Add the ``identify`` subcommand to ``sub``."""
    p = sub.add_parser("identify", help="dominant frequency of a CSV column (or a simulated open-loop run) by PSD")
    p.add_argument("file", nargs="?", default=None,
                   help="CSV file with a header row, delimited by commas, semicolons, tabs or spaces (omit to "
                        "analyse a simulated open-loop run of the plant)")
    p.add_argument("--column", default=None, help="column to analyse (required with FILE)")
    p.add_argument("--time-column", default=None, metavar="NAME",
                   help="time column [s] giving the sampling frequency (default the column t or time)")
    p.add_argument("--fs", default=None,
                   help="sampling frequency [Hz]: instead of a time column (required when the file has none)")
    p.add_argument("--run", default=None, metavar="NAME",
                   help="the run to analyse in a file with a run column (eadrc simulate --csv of several runs)")
    p.add_argument("--nperseg", default=None, help="Welch segment length >= 8 (default half the record)")
    p.add_argument("--plot", default=None, metavar="FILE", help="write the PSD (PNG/PDF/SVG) with the peak marked")
    p.add_argument("--json", action="store_true", help="print JSON (with a units object)")
    add_plant_flag(p)
    p.add_argument("--excitation-hz", default=None, metavar="HZ",
                   help="without FILE: frequency of the open-loop input [Hz] (default: the plant's reference_hz, "
                        "2.44 for the ECP 205a; required for a plant without one)")
    p.add_argument("--amplitude", default=None,
                   help="without FILE: amplitude of the open-loop input, in the plant's input unit (default: 15 %% "
                        "of its input_limit, 0.3 N m for the ECP 205a; required for a plant without a limit)")
    p.set_defaults(func=run)


def _simulated(args):
    """The simulated open-loop run of ``--plant``: signal, its unit, the source text and the plant."""
    from eadrc.analysis.identify.psd import EXCITATION_FRACTION, open_loop_run

    plant = plant_from_args(args)
    try:
        plant.require_model("identify (a simulated open-loop run)")
    except InputError as exc:
        raise CliError(f"--plant: {exc}; give FILE with a measured signal instead") from None
    hz = None
    if args.excitation_hz is not None:
        try:
            hz = float(args.excitation_hz)
        except ValueError:
            hz = math.nan
        hi = LIMITS["frequency"].hi / (2 * math.pi)
        if not (math.isfinite(hz) and 0 < hz <= hi):
            raise CliError(f"--excitation-hz must be a number in (0, {hi:.6g}] Hz, got {args.excitation_hz!r}")
    elif plant.defaults.reference_hz is None:
        raise CliError("--excitation-hz is required for this plant (its plant file gives no reference_hz)")
    amp = None
    if args.amplitude is not None:
        amp = parse_number("--amplitude", args.amplitude, "plant_coefficient")
        if amp == 0:
            raise CliError(f"--amplitude must be nonzero (in {plant.input_unit}), got 0")
    elif plant.input_limit is None:
        raise CliError(f"--amplitude is required for this plant (it has no input_limit to take "
                       f"{100 * EXCITATION_FRACTION:g} % of; in {plant.input_unit})")
    ol = open_loop_run(plant, freq_hz=hz, amplitude=amp)
    name = plant.output_name
    source = (f"simulated open-loop run ({name}, {ol.freq_hz:g} Hz input of {ol.amplitude:g} {plant.input_unit})")
    return ol.y, plant.output_unit, source, plant


def _nperseg(text: str | None) -> int | None:
    if text is None:
        return None
    try:
        n = int(text)
    except ValueError:
        raise CliError(f"--nperseg must be an integer >= 8, got {text!r}") from None
    if n < 8:
        raise CliError(f"--nperseg must be an integer >= 8, got {n}")
    return n


def _read(args):
    """The signal, fs [Hz], where fs came from, the source text, the signal's unit and the time column's measured
    jitter (None with ``--fs``), from FILE."""
    from eadrc.analysis.identify.psd import TIME_COLUMNS, read_csv_table, sample_rate, time_jitter

    if args.column is None:
        raise CliError("identify: FILE needs --column NAME")
    if args.fs is not None and args.time_column is not None:
        raise CliError("--fs and --time-column exclude each other: --fs HZ sets the sampling frequency, "
                       "--time-column NAME reads it from a time column")
    fs = parse_number("--fs", args.fs, "fs") if args.fs is not None else None
    optional = () if fs is not None else (args.time_column,) if args.time_column is not None else TIME_COLUMNS
    try:
        table = read_csv_table(args.file, [args.column], optional=optional, run=args.run, run_flag="--run")
    except OSError as exc:  # the words of every command's input file (eadrc.inputs)
        from eadrc.inputs import cannot_read

        raise cannot_read("FILE", args.file, exc) from None
    x = table.columns[args.column]
    source = f"{args.file}:{args.column}" + (f" (run {table.run!r})" if table.run is not None else "")
    if x.size < LIMITS["csv_rows"].lo:
        raise CliError(f"{source}: the column must have at least {LIMITS['csv_rows'].lo:g} samples, got {x.size}")
    if fs is not None:
        return x, fs, "--fs", source, _signal_unit(args.column), None
    if args.time_column is not None and args.time_column not in table.columns:
        shown = ", ".join(table.header)
        raise CliError(f"--time-column: column {args.time_column!r} not in {args.file} (columns: "
                       f"{shown if len(shown) <= 200 else shown[:200] + '...'})")
    tc = args.time_column or next((c for c in TIME_COLUMNS if c in table.columns), None)
    if tc is None:
        raise CliError(f"identify: {args.file} has no time column ({' or '.join(TIME_COLUMNS)}): name one with "
                       f"--time-column NAME or give --fs HZ")
    try:
        fs = sample_rate(table.columns[tc], tc)
    except InputError as exc:
        raise CliError(f"{args.file}: {exc}; name another with --time-column NAME or give --fs HZ") from None
    return (x, fs, f"column {tc!r}", source, _signal_unit(args.column),
            time_jitter(table.columns[tc]))


def run(args) -> int:
    """Estimate the dominant frequency of a signal by Welch's PSD; returns the exit code."""
    from eadrc.analysis.identify.psd import TIME_JITTER, welch_psd

    nperseg = _nperseg(args.nperseg)
    plot = Outputs.file("--plot", args.plot, plot=True) if args.plot is not None else None
    if args.file is None:
        given = [f for f, v in (("--column", args.column), ("--fs", args.fs), ("--time-column", args.time_column),
                                ("--run", args.run)) if v is not None]
        if given:
            raise CliError(f"identify: {', '.join(given)} need{'s' if len(given) == 1 else ''} FILE (without "
                           f"FILE a simulated run is analysed)")
        x, unit, source, plant = _simulated(args)
        fs, fs_from, jitter = 1000.0, "simulation", None
    else:
        given = [f for f, v in (("--excitation-hz", args.excitation_hz), ("--amplitude", args.amplitude))
                 if v is not None]
        if given:
            raise CliError(f"identify: {', '.join(given)} apply to the simulated run (without FILE)")
        if plot is not None and Path(args.file).resolve() == plot.resolve():
            raise CliError("--plot names the input FILE")
        plant = plant_from_args(args) if args.plant is not None else None
        x, fs, fs_from, source, unit, jitter = _read(args)
        if plant is not None and args.column in SIGNAL_UNITS:
            unit = _signal_unit(args.column, plant)
    if nperseg is not None and nperseg > x.size:
        raise CliError(f"--nperseg must be in [8, {x.size}] (the record's length), got {nperseg}")
    res = welch_psd(x, fs, nperseg)
    if res.dominant_hz < 2 * res.resolution_hz and args.file is None:
        # the simulated open-loop run of a plant with a free rigid-body mode drifts: the PSD's peak is that drift,
        # not a resonance, and reporting it as --wr would be a guess
        raise CliError(f"identify: the simulated run's peak {res.dominant_hz:.4g} Hz lies within 2 resolutions of "
                       f"0 Hz: the open-loop output drifts (a rigid-body mode or an integrator), so it shows no "
                       f"resonance; identify from a closed-loop record instead (eadrc simulate --csv, then "
                       f"eadrc identify FILE --column e)")
    if res.dominant_hz < 2 * res.resolution_hz:  # under 2 periods per segment: the 0 Hz lobe overlaps the peak
        warn(f"the peak {res.dominant_hz:.4g} Hz lies within 2 resolutions (2 fs/nperseg = "
             f"{2 * res.resolution_hz:.3g} Hz) of 0 Hz, where the detrended 0 Hz lobe biases it: record longer or "
             f"raise --nperseg (at most {res.samples})")
    if plot is not None:
        from eadrc.analysis.plots.time import plot_psd

        with Outputs() as out:
            plot_psd(res, str(out.stage(plot)), title=source, unit=unit)
    if args.json:
        doc = {"source": source, "fs_from": fs_from, **res.to_dict(unit)}
        doc["wr"] = doc["dominant_rad_s"]
        doc["units"]["wr"] = "rad/s (the RESO's resonant frequency: --wr)"
        if jitter is not None:  # measured, and the tolerance the file had to meet, apart
            doc["time_jitter"] = jitter
            doc["time_jitter_tolerance"] = TIME_JITTER
            doc["units"]["time_jitter"] = ("1 (measured: largest deviation of a sample interval from the median, as a "
                                           "fraction of the median)")
            doc["units"]["time_jitter_tolerance"] = "1 (allowed time_jitter, fraction of the median sample interval)"
        if plant is not None:
            doc["plant"] = plant.table()  # units stay the signal's (not rendered again for the plant)
        json.dump(doc, sys.stdout, indent=2)
        print()
    else:
        print(f"{source}: dominant {res.dominant_hz:.4f} Hz ({2 * math.pi * res.dominant_hz:.4f} rad/s); "
              f"resolution {res.resolution_hz:.3g} Hz (fs/nperseg, nperseg {res.nperseg}), peak interpolated on "
              f"{res.bin_hz:.3g} Hz bins (nfft {res.nfft}); fs {res.fs:.6g} Hz from {fs_from}, {res.samples} "
              f"samples ({res.samples / res.fs:.4g} s); peak PSD {res.peak_psd:.3g} {unit}^2/Hz")
        print(f"resonant frequency for the RESO: --wr {2 * math.pi * res.dominant_hz:.6g} (rad/s)")
    return 0
