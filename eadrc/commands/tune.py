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
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from eadrc.analysis.tuning.spec import PARTS, Key, TuneSpec, keys
from eadrc.analysis.tuning.spec import markdown_table as spec_key_table
from eadrc.cli import CliError, InputError, Outputs, read_toml, warn, warn_unstable
from eadrc.commands.jobfile import plant_of, scenario_uncertainty, start_design
from eadrc.design._validate import not_text
from eadrc.design.limits import LIMITS
from eadrc.workflows.tune import C_NAME, OUT_OF_SAMPLE_SIZE, TuneJob

if TYPE_CHECKING:
    from eadrc.workflows.tune import TuneReport

DESIGN_KEYS = ("observer", "wc", "wo", "wr", "b0")
SPEC_KEYS: dict[str, Key] = {k: v for part in PARTS for k, v in keys(part).items() if v.section is not None}
"""The :class:`~eadrc.analysis.tuning.TuneSpec` fields a file or a flag sets: their keys (field metadata)."""
JOB_KEYS: dict[str, Key] = {
    "n_starts": Key("tune", "--starts", "n_starts", "multi-start runs"),
    "scenarios": Key("tune", "--scenarios", "scenarios", "scenario tuning on M plants: the nominal and draws 0 ... "
                                                         "M-2 of the TOML's [uncertainty]"),
    "check_samples": Key("tune", "--check-samples", "check_samples",
                         "with --scenarios: out-of-sample draws 0 ... N-1 with the uncertainty's seed + 1 (0: no "
                         "check)"),
}
"""The ``[tune]`` keys of the job rather than of the spec (:class:`TuneJob`), in the same form."""
JOB_DEFAULTS = {"n_starts": 4, "scenarios": "off (plain tuning)", "check_samples": 1000}
"""The defaults of :data:`JOB_KEYS`."""
COUNT_KEYS = ("scenarios", "check_samples")
"""The scenario-tuning counts of :data:`JOB_KEYS` (read into the job, not the spec)."""
CONSTRAINT_KEYS = tuple(k for k, v in SPEC_KEYS.items() if v.section == "constraints")
TUNE_KEYS = (*(k for k, v in SPEC_KEYS.items() if v.section == "tune"), *JOB_KEYS)
SECTIONS = {"design": DESIGN_KEYS, "constraints": CONSTRAINT_KEYS, "tune": TUNE_KEYS}
PLANT_SECTIONS = ("plant", "defaults", "uncertainty")
"""Sections checked by their own readers (the plant reader :func:`eadrc.plants.plant_from_document`, the
uncertainty :meth:`eadrc.design.uncertainty.Uncertainty.from_table`), not by key lists here."""
FLAG_KEYS = {k: v.flag for k, v in (*SPEC_KEYS.items(), *JOB_KEYS.items()) if v.flag}
"""TuneSpec field (or job key) -> the flag that sets it."""
_METAVARS = {"scenarios": "M", "check_samples": "N"}


def markdown_table() -> str:
    """The keys of ``eadrc tune`` (TOML and flags) as a Markdown table (the README shows this text)."""
    return spec_key_table({k: (v, str(JOB_DEFAULTS[k])) for k, v in JOB_KEYS.items()})


def _flag_help(name: str, key: Key) -> str:
    """A flag's help: its key's, with a number default of the spec's (``(0.45)``) or the job's range."""
    if name in JOB_KEYS:
        lim = LIMITS[key.limit]
        if name == "n_starts":
            return f"{key.help} (default {JOB_DEFAULTS[name]})"
        default = "" if name == "scenarios" else f" (default {JOB_DEFAULTS[name]})"
        return f"{key.help}, {_METAVARS[name]} in [{lim.lo}, {lim.hi}]{default}"
    default = TuneSpec.__dataclass_fields__[name].default
    return f"{key.help} ({default:g})" if isinstance(default, float) else key.help


def _add_key_flags(p) -> None:
    """The flags of :data:`FLAG_KEYS` (a constraint's takes a number; the others' text is parsed later)."""
    for name, key in (*SPEC_KEYS.items(), *JOB_KEYS.items()):
        if key.flag is None:
            continue
        kw = {"type": float} if key.section == "constraints" else {}
        if name in _METAVARS:
            kw["metavar"] = _METAVARS[name]
        p.add_argument(key.flag, default=None, help=_flag_help(name, key), **kw)


def register(sub) -> None:
    """Add the ``tune`` subcommand to ``sub``."""
    p = sub.add_parser("tune", help="tune wo, wr (optionally wc, b0) under margin, noise and decay constraints")
    p.add_argument("file", nargs="?", default=None, help="TOML specification (see the README, section Tuning)")
    from eadrc.cli import add_design_flags

    add_design_flags(p)  # --plant and the start design: --observer --wc --wo --wr --b0 (override [design])
    p.set_defaults(observer=None)  # not given: the file's [design] observer, else reso
    _add_key_flags(p)  # the spec's and the job's flags (FLAG_KEYS)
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


def read_spec_file(path: str) -> dict[str, dict]:
    """Read and check a TOML specification: only the known sections and keys."""
    data = read_toml(path)
    for section, body in data.items():
        if section not in SECTIONS and section not in PLANT_SECTIONS:
            raise CliError(f"unknown section [{section}] in {path} (allowed: "
                           f"{', '.join((*PLANT_SECTIONS, *SECTIONS))})")
        if not isinstance(body, dict):
            raise CliError(f"{section} must be a table in {path}")
        if section in PLANT_SECTIONS:
            continue
        for key in body:
            if key not in SECTIONS[section]:
                raise CliError(f"unknown key {section}.{key} in {path} (allowed: {', '.join(SECTIONS[section])})")
    return data


def _number(name: str, v: object) -> float:
    not_text(name, v, "a finite number")
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise CliError(f"{name} must be a finite number, got {v!r}")
    return float(v)


def _tune_value(key: str, v: object, name: str) -> object:
    """A [tune] value of the right type (a number is a TOML number, never a string) and, where its key has a limit
    (:data:`SPEC_KEYS`, :data:`JOB_KEYS`), within its range."""
    from eadrc.cli import toml_int, toml_number

    limit = (SPEC_KEYS.get(key) or JOB_KEYS[key]).limit
    if limit is not None:
        return (toml_int if LIMITS[limit].integer else toml_number)(name, v, limit)
    if key == "objective":
        if not isinstance(v, str):
            raise CliError(f"{name} must be a string, got {v!r}")
        return v
    if key == "free":
        if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
            raise CliError(f"{name} must be a non-empty list of names among wo, wr, wc, b0, got {v!r}")
        return tuple(v)
    if key.endswith("_range"):
        if not isinstance(v, list) or len(v) != 2:
            raise CliError(f"{name} must be two numbers [lo, hi] with 0 < lo < hi, got {v!r}")
        lo, hi = (_number(f"{name}[{i}]", x) for i, x in enumerate(v))
        if key != "b0_range":  # b0_range is factors of the plant's b0
            lo, hi = (toml_number(f"{name}[{i}]", x, "frequency") for i, x in enumerate((lo, hi)))
        if not 0 < lo < hi:
            raise CliError(f"{name} must be two numbers [lo, hi] with 0 < lo < hi, got {v!r}")
        return (lo, hi)
    raise CliError(f"unknown key {name}")  # pragma: no cover - read_spec_file refuses it first


def parse_count(name: str, value: object, key: str) -> int:
    """``scenarios`` or ``check_samples`` of a flag (its text): an integer in its range (the limits table);
    errors name ``name``."""
    from eadrc.cli import parse_int

    return parse_int(name, value, key)


def constraints_from_table(table: dict) -> tuple[dict, dict[str, str]]:
    """A ``[constraints]`` table as :class:`~eadrc.analysis.tuning.TuneSpec` keyword arguments.

    Parameters
    ----------
    table : dict
        The table: keys of :data:`CONSTRAINT_KEYS`, each a finite number or ``false`` (switches that constraint
        off: None).

    Returns
    -------
    kwargs : dict
        The TuneSpec fields.
    names : dict
        Each field's name in the file (``constraints.<key>``), for error messages.

    Raises
    ------
    CliError
        An unknown key, or a value that is neither a finite number nor ``false`` (one line naming it).
    """
    kw: dict = {}
    names: dict[str, str] = {}
    for key, val in table.items():
        if key not in CONSTRAINT_KEYS:
            raise CliError(f"unknown key constraints.{key} (allowed: {', '.join(CONSTRAINT_KEYS)})")
        names[key] = f"constraints.{key}"
        if val is False:  # false switches the constraint off
            kw[key] = None
        elif isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
            not_text(f"constraints.{key}", val, "a finite number, or false to switch it off")
            raise CliError(f"constraints.{key} must be a finite number, or false to switch it off, got {val!r}")
        else:
            kw[key] = float(val)
    return kw, names


def _file_values(data: dict, kw: dict, names: dict[str, str], counts: dict | None = None) -> int:
    """The [constraints] and [tune] values of the file into ``kw`` (``false`` switches a constraint off); the
    file's ``n_starts`` (default 4); ``scenarios`` and ``check_samples`` into ``counts``."""
    c_kw, c_names = constraints_from_table(data.get("constraints", {}))
    kw.update(c_kw)
    names.update(c_names)
    n_starts = 4
    for key, val in data.get("tune", {}).items():
        names[key] = f"tune.{key}"
        val = _tune_value(key, val, f"tune.{key}")
        if key == "n_starts":
            n_starts = val
        elif key in COUNT_KEYS:
            if counts is not None:
                counts[key] = val
        else:
            kw[key] = val
    return n_starts


def _flag_values(args, kw: dict, names: dict[str, str], n_starts: int) -> int:
    """The flags' values into ``kw`` (they override the file); ``n_starts`` from ``--starts``."""
    from eadrc.cli import parse_int, parse_number

    for key in (k for k in CONSTRAINT_KEYS if k in FLAG_KEYS):
        v = getattr(args, key)
        if v is not None:
            kw[key], names[key] = _number(FLAG_KEYS[key], v), FLAG_KEYS[key]
    if args.ts is not None:
        kw["ts"], names["ts"] = parse_number("--ts", args.ts, "ts"), "--ts"
    if args.objective is not None:
        kw["objective"], names["objective"] = args.objective, "--objective"
    if args.free is not None:
        kw["free"], names["free"] = tuple(p.strip() for p in args.free.split(",")), "--free"
    if args.starts is not None:
        n_starts, names["n_starts"] = parse_int("--starts", args.starts, "n_starts"), "--starts"
    return n_starts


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
    n_starts = _flag_values(args, kw, names, _file_values(data, kw, names, counts))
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


__all__ = ["register", "run", "build", "read_spec_file", "constraints_from_table", "CONSTRAINT_KEYS", "TUNE_KEYS",
           "SPEC_KEYS", "JOB_KEYS", "FLAG_KEYS", "markdown_table"]
