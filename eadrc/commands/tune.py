"""``eadrc tune``: the tuning optimiser (a thin layer over :func:`eadrc.analysis.tuning.tune`).

A TOML file (optional) gives the plant, the start design, the constraints and the tuner settings; flags override
it. Schema (every key optional; an unknown key is an error naming it)::

    [plant]        the plant (a plant file's table: kind = "chain" | "tf" | "frd", ...; see the README)
    [defaults]     the plant's defaults (as in a plant file: wc, wo, wr, ..., [defaults.tune])
    [design]       observer = "reso" | "gpio", wc, wo, wr, b0         # start point and fixed values
    [constraints]  min_disk_margin, min_gm_db, max_gm_lower_db, min_pm_deg, noise_std, max_noise_rms,
                   max_noise_gain_db, noise_corner, min_decay, max_wo_ts
    [tune]         ts, free = ["wo", "wr"] (["wo"] for gpio), objective, w_ref, w_d, w_lf,
                   wo_range = [lo, hi], wr_range, wc_range, b0_range, n_grid, n_starts,
                   scenarios = M, check_samples = N
    [uncertainty]  the plant's parameter spread (seed, "inertias[1]" = { relative = 0.2 }, ...;
                   :mod:`eadrc.design.uncertainty`), used by scenarios

Scenario tuning (``--scenarios M`` or ``[tune] scenarios = M``, M an integer in [1, 64]; it needs the
``[uncertainty]`` table): every constraint is imposed at once on M plants, scenario 0 the nominal plant and
scenarios 1 … M − 1 the uncertainty's draws 0 … M − 2 (M = 1: the nominal plant alone, the plain tuning); the
objective stays the nominal plant's. Then the plain (nominal) tuning and the scenario tuning are both checked on
the same fresh draw by the Monte Carlo path of ``eadrc robust``: draws 0 … N − 1 of the uncertainty with its
``seed + 1`` (``--check-samples N``, default 1000, an integer in [0, 100000]; 0 skips the check), independent of
the scenario draws; the report prints the pass rate (stable and every
constraint met, by the tuner's verification path) of each, ``--json`` adds ``scenarios`` (each scenario's
verified constraint values) and ``out_of_sample``. An ``[uncertainty]`` table without scenarios is not used
(plain tuning, with a note).

The plant is the file's ``[plant]`` table or ``--plant NAME|FILE.toml`` (not both: an error), else the ECP 205a.
``[design]`` values the plant has no default for are required; the tuner's ranges and frequencies follow the plant
(:func:`eadrc.analysis.tuning.resolve_spec`). Constraint keys set to ``false`` switch that constraint off
(e.g. ``max_noise_gain_db = false``).

``--emit-c DIR`` writes the controller that the Exp1 comparison simulates: the tuned design discretised at
``ts`` (default 1 ms) with the plant's command limits (its ``input_limit``; the ECP 205a: ±2 N m of its physical
model), and names the ``eadrc codegen`` command that regenerates exactly these files. ``--json`` carries the same
controller's matrices and gains under ``discrete`` (with ``units``) and the plant's table under ``plant``
(:func:`eadrc.export.with_plant`); ``--mat FILE`` writes them for MATLAB.
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from eadrc.analysis.tuning.spec import TuneSpec
from eadrc.cli import CliError, InputError, Outputs, warn, warn_unstable
from eadrc.commands.jobfile import plant_of, scenario_uncertainty, start_design
from eadrc.commands.tunekeys import (
    COUNT_KEYS,
    FLAG_KEYS,
    add_key_flags,
    file_values,
    flag_values,
    parse_count,
    read_spec_file,
)
from eadrc.workflows.tune import C_NAME, OUT_OF_SAMPLE_SIZE, TuneJob

if TYPE_CHECKING:
    from eadrc.workflows.tune import TuneReport

def register(sub) -> None:
    """Add the ``tune`` subcommand to ``sub``."""
    p = sub.add_parser("tune", help="tune wo, wr (optionally wc, b0) under margin, noise and decay constraints")
    p.add_argument("file", nargs="?", default=None, help="TOML specification (see the README, section Tuning)")
    from eadrc.cli import add_design_flags

    add_design_flags(p)  # --plant and the start design: --observer --wc --wo --wr --b0 (override [design])
    p.set_defaults(observer=None)  # not given: the file's [design] observer, else reso
    add_key_flags(p)  # the spec's and the job's flags (FLAG_KEYS)
    p.add_argument("--no-simulate", action="store_true", help="skip the simulated Exp1 comparison")
    p.add_argument("--amplitude", default=None,
                   help="reference amplitude of the Exp1 comparison, in the plant's output unit (default: the plant "
                        "file's [defaults] reference_amplitude, 0.5 rad for the ECP 205a; required for the comparison "
                        "on a plant without one)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--emit-c", default=None, metavar="DIR", help="write the tuned controller's C code to DIR")
    p.add_argument("--plot", default=None, metavar="FILE", help="write the tuning figure (PNG/PDF/SVG)")
    p.add_argument("--mat", default=None, metavar="FILE",
                   help="write the discrete controller (Ad, Bd, Lc, Kw, kx, limits, gains L and k) as a MATLAB .mat "
                        "file")
    p.set_defaults(func=run)


def build(args) -> TuneJob:
    """The tuning job from the file and the flags (flags override the file).

    Every value is checked (type, limits) before the tuner runs; an error names the flag (``--ts``) or the key
    (``tune.ts``). The spec is resolved against the start design's plant (:func:`~eadrc.analysis.tuning.resolve_spec`).

    Raises
    ------
    CliError, InputError
        A value of the wrong type or out of range, named by its flag or key.
    """
    from eadrc.analysis.tuning import resolve_spec
    from eadrc.analysis.tuning.spec import check_spec_values

    data = read_spec_file(args.file) if args.file else {}
    kw: dict = {}
    names: dict[str, str] = {}
    counts: dict = {}
    n_starts = flag_values(args, kw, names, file_values(data, kw, names, counts))
    for key in COUNT_KEYS:
        v = getattr(args, key, None)
        if v is not None:
            counts[key], names[key] = parse_count(FLAG_KEYS[key], v, key), FLAG_KEYS[key]
    plant = plant_of(args, data)
    design = start_design(dict(data.get("design", {})), kw, names, plant, args)
    uncertainty = scenario_uncertainty(data, design.plant, counts, names)
    try:
        check_spec_values(kw, design.plant)  # the messages in the plant's units
        spec = resolve_spec(TuneSpec(**kw), design.plant, design)
    except InputError as exc:  # name the flag or the key the value came from
        msg = str(exc)
        key = msg.split(" ", 1)[0]
        if key in names and names[key] != key:
            msg = names[key] + msg[len(key):]
        raise CliError(msg) from None
    if uncertainty is None:
        return TuneJob(spec=spec, design=design, n_starts=n_starts)
    return TuneJob(spec=spec, design=design, n_starts=n_starts, scenarios=counts["scenarios"],
                   uncertainty=uncertainty, check_samples=counts.get("check_samples", OUT_OF_SAMPLE_SIZE))


def _mat_path(args, plot: Path | None) -> Path | None:
    """The checked ``--mat`` file (a ``.mat`` name, not the ``--plot`` file), or None."""
    if getattr(args, "mat", None) is None:
        return None
    mat = Outputs.file("--mat", args.mat)
    if mat.suffix.lower() != ".mat":
        raise CliError(f"--mat: the file name must end in .mat, got {args.mat!r}")
    if plot is not None and mat.resolve() == plot.resolve():
        raise CliError("--mat and --plot name the same file")
    return mat


def run(args) -> int:
    """Run the tuning job (:meth:`eadrc.workflows.tune.TuneJob.run`) and print the report or the document
    (:meth:`~eadrc.workflows.tune.TuneReport.to_dict`); write the C code, the figure and the ``.mat`` file asked
    for. Returns the exit code."""
    from eadrc.analysis.tuning import InfeasibleSpec, VerificationError
    from eadrc.reports import tune_report_lines

    amplitude = _amplitude(args)
    job = replace(build(args), amplitude=amplitude, simulate=not args.no_simulate)
    if amplitude is not None and not job.design.plant.has_model:
        raise CliError("--amplitude: a measured frequency response cannot be simulated (no Exp1 comparison to give "
                       "it to)")
    c_names = tuple(f"{C_NAME}{x}" for x in (".h", ".c", "_example.c", ".mk"))
    emit_dir = Outputs.directory("--emit-c", args.emit_c, names=c_names) if args.emit_c is not None else None
    plot = Outputs.file("--plot", args.plot, plot=True) if args.plot is not None else None
    mat = _mat_path(args, plot)
    progress = (lambda msg: print(f"tune: {msg}", file=sys.stderr)) if sys.stderr.isatty() else None
    try:
        report = job.run(progress)
    except InfeasibleSpec as exc:
        raise CliError(str(exc)) from None
    except VerificationError as exc:  # tune() reports InfeasibleSpec instead; kept as a last guard, no document
        print(f"eadrc: tune: verification failed: {exc}", file=sys.stderr)
        return 1
    if report.exp1_skipped is not None:
        warn(f"no Exp1 comparison: {report.exp1_skipped}")
    files = command = None
    with Outputs() as staged:
        if emit_dir is not None:
            files, command = _emit(args, report, staged, emit_dir)
        if plot is not None:
            from eadrc.analysis.plots.tuning import plot_tuning

            plot_tuning(report.result, staged.stage(plot))
        if mat is not None:
            report.write_mat(staged.stage(mat))
    doc = report.to_dict(files, command)
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print("\n".join(tune_report_lines(doc) + (report.check.table_lines() if report.check is not None else [])))
    return 0


def _emit(args, report: TuneReport, staged: Outputs, emit_dir: Path) -> tuple[dict[str, str], str | None]:
    """``--emit-c``: the controller's C files staged in ``emit_dir``, with the ``eadrc codegen`` command line that
    regenerates them (None: none does); a warning when its sampled loop is unstable."""
    from eadrc.cli import codegen_command_line

    dd = report.controller()
    warn_unstable(dd)
    command = codegen_command_line(dd, C_NAME, "double", out_dir=args.emit_c, plant_file=getattr(args, "plant", None))
    files = report.c_files(command)
    Outputs.directory("--emit-c", args.emit_c, names=tuple(files))
    for fname, text in files.items():
        staged.stage(emit_dir / fname).write_text(text, encoding="utf-8", newline="\n")
    return files, command


def _amplitude(args) -> float | None:
    """``--amplitude`` [output unit] checked (nonzero, finite, in the plant-coefficient range), else None."""
    from eadrc.cli import parse_number

    if args.amplitude is None:
        return None
    if args.no_simulate:
        raise CliError("--amplitude sets the reference of the Exp1 comparison, which --no-simulate skips")
    amplitude = parse_number("--amplitude", args.amplitude, "plant_coefficient")
    if amplitude == 0:
        raise CliError("--amplitude must be nonzero (a number in the plant's output unit), got 0")
    return amplitude


__all__ = ["register", "run", "build"]
