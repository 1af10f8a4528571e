"""``eadrc simulate``: run one of the paper's experiments (Exp1–Exp4) in closed-loop simulation, on any plant with
a model (``--plant``; a measured frequency response is refused).

The reference and the Exp3 load come from the flags, else from the plant's ``[defaults]`` (the ECP 205a: 0.5 rad at
2.44 Hz, 0.2 N m on each disc); a plant without them needs ``--amplitude`` (and ``--reference-hz`` unless the
reference follows the design's ω_r: f = ω_r/2π) and, for exp3, ``--load``."""

from __future__ import annotations

import csv
import json
import math
import sys

from eadrc.cli import (
    CliError,
    InputError,
    Outputs,
    add_design_flags,
    designs_from_args,
    missing_design_values,
    parse_float_list,
    parse_int,
    parse_number,
    plant_from_args,
    required_message,
    slow_observer_note,
    unstable_note,
    warn,
)
from eadrc.commands import adaptive
from eadrc.design.limits import LIMITS

MAX_SAMPLES = LIMITS["samples"].hi
"""Longest run the command accepts, in samples (about 1 GB of recorded signals)."""

EXPERIMENT_NAMES = ("exp1", "exp2", "exp3", "exp4", "exp5")
DEFAULT_DURATION = 20.0
"""The experiments and their default run length (as :mod:`eadrc.analysis.time.experiments`, which a test checks; the
flags are validated before that module and CasADi are imported)."""


def register(sub) -> None:
    """Add the ``simulate`` subcommand to ``sub``."""
    p = sub.add_parser("simulate", help="closed-loop simulation of the paper's experiments")
    p.add_argument("--experiment", required=True, help="exp1 | exp2 | exp3 | exp4 | exp5 (frequency-adaptive RESO)")
    add_design_flags(p)
    p.add_argument("--ts", default="1e-3", help="sampling time [s] (default 0.001)")
    p.add_argument("--method", choices=("zoh", "euler"), default="zoh", help="observer discretisation")
    p.add_argument("--law", choices=("francis", "naive"), default=None,
                   help="discrete control law (default: the design stage's, francis for zoh)")
    p.add_argument("--duration", default=None, help="run length [s] (default 20)")
    p.add_argument("--seed", default="0", help="sensor-noise seed (default 0)")
    p.add_argument("--amplitude", default=None, help="reference amplitude, in the plant's output unit (default: the "
                   "plant's, 0.5 rad for the ECP 205a; required for a plant without one)")
    p.add_argument("--reference-hz", default=None, help="reference frequency [Hz] (default: the plant's, 2.44 for the "
                   "ECP 205a; else w_r/2π of the design; required for gpio on a plant without one)")
    p.add_argument("--load", default=None, help="exp3 load step, in the plant's input unit (default: the plant's, "
                   "0.2 N m for the ECP 205a; required for exp3 on a plant without one)")
    p.add_argument("--load-disc", default=None, metavar="K[,K...]", help="exp3: the discs loaded, one run each "
                   "(1-based; default every disc, top to bottom; a tf plant: its input, 1)")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--plot", metavar="FILE", default=None, help="write a time plot (PNG/PDF/SVG)")
    p.add_argument("--csv", metavar="FILE", default=None, help="write the sampled signals of every run")
    adaptive.add_flags(p)  # exp5: the [adaptive] settings
    p.set_defaults(func=run)


def run(args) -> int:
    """Run the experiment and print or write its metrics; returns the exit code."""
    if args.experiment not in EXPERIMENT_NAMES:
        raise CliError(f"--experiment must be one of {', '.join(EXPERIMENT_NAMES)}, got {args.experiment!r}")
    ts = parse_number("--ts", args.ts, "ts")
    duration = _duration(args.duration, ts)
    seed = parse_int("--seed", args.seed, "seed")
    csv_path = Outputs.file("--csv", args.csv) if args.csv is not None else None
    plot = Outputs.file("--plot", args.plot, plot=True) if args.plot is not None else None
    if csv_path is not None and plot is not None and csv_path.resolve() == plot.resolve():
        raise CliError("--csv and --plot name the same file")
    plant = plant_from_args(args)
    try:
        plant.require_model("simulate")
    except InputError as exc:
        raise CliError(f"--plant: {exc}") from None
    if args.experiment == "exp5":
        from eadrc.plants import builtin_name_of

        if builtin_name_of(plant) != "ecp205a":
            raise CliError("--experiment exp5 is defined on the ECP 205a (--plant ecp205a): its reference and "
                           "frequency switch are the paper's")
        design = designs_from_args(args, plant=plant)
        return adaptive.run_exp5(args, design, ts, None if args.duration is None else duration, seed, plot,
                                 csv_path)
    given = [adaptive.flag(k) for k in adaptive.KEYS if getattr(args, k) is not None]
    if given:
        raise CliError(f"{given[0]} is used by --experiment exp5 only")
    known = plant.defaults  # every value this plant has no default for, in one line
    missing = missing_design_values(args, plant) + [
        f for f, given, default in (("--amplitude", args.amplitude, known.reference_amplitude),
                                    ("--load", args.load if args.experiment == "exp3" else 0, known.load),
                                    ("--reference-hz", args.reference_hz if args.observer == "gpio"
                                     and args.experiment != "exp4" else 0, known.reference_hz))
        if given is None and default is None]
    if missing:
        raise CliError(required_message(missing))
    amplitude, reference_hz, load, load_discs = _scenario(args, plant)
    if reference_hz is not None and not reference_hz < 0.5 / ts:
        raise CliError(f"--reference-hz must be below the Nyquist frequency 1/(2 ts) = {0.5 / ts:.6g} Hz at ts = "
                       f"{ts:g} s, got {reference_hz:g}")
    design = designs_from_args(args, plant=plant)
    wr = design.wr[0] if design.wr else None
    if args.wr is not None and wr is None:  # gpio: --wr is still checked (and used by the RESO runs of exp4)
        parse_float_list("--wr", args.wr, key="frequency")
    if wr is None and args.experiment == "exp4":  # the RESO runs of exp4 need w_r even with --observer gpio
        if args.wr is not None:
            wr = parse_float_list("--wr", args.wr, key="frequency")[0]
        elif plant.defaults.wr:
            wr = plant.defaults.wr[0]
        else:
            raise CliError("--wr is required for exp4 on this plant (its RESO runs; the plant file gives no wr)")
    if reference_hz is None and plant.defaults.reference_hz is None and wr is None:
        raise CliError("--reference-hz is required for this plant (its plant file gives no reference_hz and gpio "
                       "has no w_r to follow)")
    dd = design.discretize(ts, method=args.method, law=args.law)  # Nyquist, wo*ts: before the long run
    b0 = None if args.b0 is None else design.b0
    from eadrc.analysis.time.experiments import plan_experiment

    # every run's design (exp2's 110 % wr, exp4's 133 % wo) is checked before any warning: an error comes alone
    plan = plan_experiment(args.experiment, observer=args.observer, wc=design.wc, wo=design.wo, wr=wr,
                           duration=duration, b0=b0, plant=plant, ts=ts, method=args.method, law=args.law,
                           amplitude=amplitude, reference_hz=reference_hz, load=load, load_discs=load_discs)
    notes = [n for n in (slow_observer_note(design), unstable_note(dd)) if n]  # one warning line, every reason
    if notes:
        warn("; ".join(notes))
    out = plan.run(seed, progress=_progress(duration) if _stderr_is_terminal() else None)
    if csv_path is not None or plot is not None:
        with Outputs() as files:
            if csv_path is not None:
                _write_csv(files.stage(csv_path), out)
            if plot is not None:
                from eadrc.analysis.plots.time import plot_experiment

                plot_experiment(out, str(files.stage(plot)))
    doc = out.to_dict()
    n = design.observer.n
    if args.json:
        from eadrc.export import simulate_document, units_for, with_plant

        doc = with_plant(simulate_document(doc), plant, n)
        doc["units"].update(units_for(SETUP_UNITS, plant, n))
        json.dump(doc, sys.stdout, indent=2)
        print()
    else:
        st = out.setup
        print(f"{out.name}: {out.description}")
        print(f"reference {st.amplitude:g} {plant.output_unit} at {st.reference_hz:g} Hz"
              + (f"; load {st.load:g} {plant.input_unit}" if args.experiment == "exp3" else ""))
        print(_table(doc["runs"], plant, n))
    return 0


SETUP_UNITS = {"setup.amplitude": "{y}", "setup.reference_hz": "Hz", "setup.load": "{u}", "setup.load_discs": "1",
               "setup.noise_corner_hz": "Hz", "setup.fade_in": "s"}
"""Units of the ``setup`` object of the JSON document (templates: :func:`eadrc.export.units_for` fills in the
plant's units)."""


def _scenario(args, plant) -> tuple[float | None, float | None, float | None, tuple[int, ...] | None]:
    """``--amplitude``, ``--reference-hz``, ``--load``, ``--load-disc`` parsed and checked against the plant
    (a value the plant's defaults cannot supply is required)."""
    from eadrc.design import Chain

    known = plant.defaults
    amplitude = None
    if args.amplitude is not None:
        amplitude = parse_number("--amplitude", args.amplitude, "plant_coefficient")
        if amplitude == 0:
            raise CliError("--amplitude must be nonzero (a number in the plant's output unit), got 0")
    elif known.reference_amplitude is None:
        raise CliError(f"--amplitude is required for this plant (its plant file gives no reference_amplitude; in "
                       f"{plant.output_unit})")
    reference_hz = None
    if args.reference_hz is not None:
        hi = LIMITS["frequency"].hi / (2 * math.pi)
        try:
            reference_hz = float(args.reference_hz)
        except ValueError:
            reference_hz = math.nan
        if not (math.isfinite(reference_hz) and 0 < reference_hz <= hi):
            raise CliError(f"--reference-hz must be a number in (0, {hi:.6g}] Hz, got {args.reference_hz!r}")
    load = None
    if args.load is not None:
        load = parse_number("--load", args.load, "plant_coefficient")
        if load == 0:
            raise CliError("--load must be nonzero (a number in the plant's input unit), got 0")
    elif args.experiment == "exp3" and known.load is None:
        raise CliError(f"--load is required for exp3 on this plant (its plant file gives no load; in "
                       f"{plant.input_unit})")
    discs = None
    if args.load_disc is not None:
        top = plant.n_discs if isinstance(plant, Chain) else 1
        what = f"a disc index in [1, {top}]" if isinstance(plant, Chain) else "1 (the input of a tf plant)"
        discs = []
        for part in args.load_disc.split(","):
            try:
                k = int(part)
            except ValueError:
                raise CliError(f"--load-disc must be {what} (comma list), got {args.load_disc!r}") from None
            if not 1 <= k <= top or k in discs:
                raise CliError(f"--load-disc must be {what}, each once (comma list), got {args.load_disc!r}")
            discs.append(k)
        discs = tuple(discs)
    return amplitude, reference_hz, load, discs


def _duration(text: str | None, ts: float) -> float:
    """The run length of ``--duration`` (default :data:`DEFAULT_DURATION`), at most :data:`MAX_SAMPLES` samples of
    ``ts``."""
    if text is not None:
        try:
            duration = float(text)
        except ValueError:
            raise CliError(f"--duration must be a number > 0 s, got {text!r}") from None
        if not (math.isfinite(duration) and duration > 0):
            raise CliError(f"--duration must be a finite number > 0 s, got {text!r}")
    else:
        duration = DEFAULT_DURATION
    samples = duration / ts
    if not samples <= MAX_SAMPLES:
        flag = "--duration" if text is not None else f"--ts (with the default --duration {duration:g} s)"
        raise CliError(f"{flag}: a run must have at most {MAX_SAMPLES:.0e} samples (duration/ts), got "
                       f"{samples:.3g}; --duration must be <= {MAX_SAMPLES * ts:g} s at --ts {ts:g}")
    if samples < LIMITS["samples"].lo:
        raise CliError(f"--duration must be at least {LIMITS['samples'].lo:g} samples (>= {2 * ts:g} s at --ts "
                       f"{ts:g}), got {duration:g}")
    return duration


def _stderr_is_terminal() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def _progress(duration: float):
    """The ``progress`` callback of :func:`~eadrc.analysis.time.simulation.simulate`: one updated stderr line per
    run, ended when the run is done."""

    def show(fraction: float) -> None:
        print(f"\rsimulate: {100 * fraction:5.1f} % ({fraction * duration:.1f} s)", end="", file=sys.stderr)
        if fraction >= 1.0:
            print(file=sys.stderr)

    return show


def _table(rows: list[dict], plant=None, n: int = 2) -> str:
    """The text table of the runs' main metrics (rows of :meth:`ExperimentResult.to_dict`); each column header
    names its unit (the plant's units)."""
    from eadrc.export import METRIC_UNITS, units_for

    units = units_for(METRIC_UNITS, plant, n)
    keys = ("rms_error", "max_error", "rms_error_ss", "iae", "control_rms", "control_noise_rms")
    lines = [f"{'run':32s} " + " ".join(f"{k + '[' + units[k] + ']':>22s}" for k in keys)]
    for row in rows:
        vals = (row["metrics"][k] for k in keys)
        lines.append(f"{row['label']:32s} " + " ".join("{:>22s}".format("-") if v is None else f"{v:22.4e}"
                                                       for v in vals))
    return "\n".join(lines)


def _write_csv(path: str, out) -> None:
    """The sampled signals of every run (:meth:`SimResult.to_dict`), one row per sample: t, r, the plant's angles
    (``theta1 … thetaN`` of a chain, ``y`` of a tf plant), e, e_meas, u, F_true, F_hat, e_hat."""
    first = out.runs[0].result
    angles = tuple(c for c in first.output_names if c.startswith("theta")) or ("y",)
    cols = ("t", "r", *angles, "e", "e_meas", "u", "F_true", "F_hat", "e_hat")
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("run",) + cols)
        for run in out.runs:
            signals = run.result.to_dict()["signals"]
            for t, *values in zip(*(signals[c] for c in cols), strict=True):
                w.writerow((run.label, f"{t:.6f}", *(f"{v:.17g}" for v in values)))
