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
(:meth:`eadrc.analysis.tuning.TuneSpec.resolved`). Constraint keys set to ``false`` switch that constraint off
(e.g. ``max_noise_gain_db = false``).

``--emit-c DIR`` writes the controller that the Exp1 comparison simulates: the tuned design discretised at
``ts`` (default 1 ms) with the plant's command limits (its ``input_limit``; the ECP 205a: ±2 N m of its physical
model), and names the ``eadrc codegen`` command that regenerates exactly these files. ``--json`` carries the same
controller's matrices and gains under ``discrete`` (with ``units``) and the plant's table under ``plant``
(:func:`eadrc.export.with_plant`); ``--mat FILE`` writes them for MATLAB.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from eadrc.cli import CliError, InputError, Outputs, read_toml, warn, warn_unstable
from eadrc.design._validate import not_text

if TYPE_CHECKING:
    from eadrc.analysis.tuning import TuneResult, TuneSpec
    from eadrc.design import Design, DiscreteDesign
    from eadrc.design.uncertainty import Uncertainty

DESIGN_KEYS = ("observer", "wc", "wo", "wr", "b0")
CONSTRAINT_KEYS = ("min_disk_margin", "min_gm_db", "max_gm_lower_db", "min_pm_deg", "noise_std", "max_noise_rms",
                   "max_noise_gain_db", "noise_corner", "min_decay", "max_wo_ts")
TUNE_KEYS = ("ts", "free", "objective", "w_ref", "w_d", "w_lf", "wo_range", "wr_range", "wc_range", "b0_range",
             "n_grid", "n_starts", "scenarios", "check_samples")
SECTIONS = {"design": DESIGN_KEYS, "constraints": CONSTRAINT_KEYS, "tune": TUNE_KEYS}
PLANT_SECTIONS = ("plant", "defaults", "uncertainty")
"""Sections checked by their own readers (the plant reader :func:`eadrc.plants.plant_from_document`, the
uncertainty :meth:`eadrc.design.uncertainty.Uncertainty.from_table`), not by key lists here."""

COUNT_LIMITS = {"scenarios": (1, 64, "scenario plants of one tuning (NLP size and time grow with it)"),
                "check_samples": (0, 100_000, "draws of the out-of-sample check (time: about 40 ms per draw and "
                                              "design)")}
"""``scenarios`` and ``check_samples``: integer ranges (lo, hi, why), used until the limits table has the key."""


C_NAME = "eadrc_tuned"
"""C identifier prefix of the ``--emit-c`` files."""


@dataclass(frozen=True)
class TuneJob:
    """What ``eadrc tune`` runs, from the TOML file and the flags.

    Attributes
    ----------
    spec : TuneSpec
        Constraints, objective and tuner settings.
    design : Design
        Start point, fixed values and baseline.
    n_starts : int
        Multi-start runs.
    """

    spec: TuneSpec
    design: Design
    n_starts: int
    scenarios: int = 1
    uncertainty: Uncertainty | None = None
    check_samples: int = 0

    def scenario_plants(self) -> list:
        """The scenario plants after the nominal: the uncertainty's draws ``0 … scenarios − 2``."""
        return [] if self.uncertainty is None else self.uncertainty.plants(0, self.scenarios - 1)


def register(sub) -> None:
    """Add the ``tune`` subcommand to ``sub``."""
    p = sub.add_parser("tune", help="tune wo, wr (optionally wc, b0) under margin, noise and decay constraints")
    p.add_argument("file", nargs="?", default=None, help="TOML specification (see the README, section Tuning)")
    from eadrc.cli import add_design_flags

    add_design_flags(p)  # --plant and the start design: --observer --wc --wo --wr --b0 (override [design])
    p.set_defaults(observer=None)  # not given: the file's [design] observer, else reso
    p.add_argument("--min-disk-margin", type=float, default=None, help="balanced disk margin minimum (0.45)")
    p.add_argument("--min-gm-db", type=float, default=None, help="+GM minimum [dB]: stable for gains up to X dB")
    p.add_argument("--max-gm-lower-db", type=float, default=None,
                   help="-GM maximum [dB] (< 0): stable for gains down to Y dB")
    p.add_argument("--min-pm-deg", type=float, default=None, help="PM minimum [deg] at every gain crossing")
    p.add_argument("--noise-std", type=float, default=None,
                   help="sensor-noise std [output unit; rad for the ECP 205a] (with --max-noise-rms: a "
                        "control-noise RMS bound)")
    p.add_argument("--max-noise-rms", type=float, default=None,
                   help="control-noise RMS bound [input unit] (default: the plant's; the ECP 205a: 0.05 N m; "
                        "else 0.025 input_limit)")
    p.add_argument("--max-noise-gain-db", type=float, default=None,
                   help="|Gn| bound above the noise corner [dB re 1 input unit per output unit] (default: the "
                        "plant's; the ECP 205a: 50 dB re 1 N m/rad; else the start design's peak + 6 dB)")
    p.add_argument("--min-decay", type=float, default=None,
                   help="closed-loop pole-decay margin [1/s] (default: the plant's; the ECP 205a: 0.2; else half "
                        "the start design's decay)")
    p.add_argument("--ts", default=None, help="sampling time [s]: verify on the sampled loop")
    p.add_argument("--free", default=None,
                   help="free parameters, comma list of wo,wr,wc,b0 (default wo,wr; wo for gpio)")
    p.add_argument("--objective", default=None, help="rejection (default), tracking or ise")
    p.add_argument("--starts", default=None, help="multi-start runs (default 4)")
    p.add_argument("--scenarios", default=None, metavar="M",
                   help="scenario tuning on M plants in [1, 64]: the nominal and draws 0 ... M-2 of the TOML's "
                        "[uncertainty]")
    p.add_argument("--check-samples", default=None, metavar="N",
                   help="with --scenarios: out-of-sample draws 0 ... N-1 with the uncertainty's seed + 1, N in "
                        "[0, 100000] (default 1000; 0: no check)")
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


FLAG_KEYS = {"min_disk_margin": "--min-disk-margin", "min_gm_db": "--min-gm-db",
             "max_gm_lower_db": "--max-gm-lower-db", "min_pm_deg": "--min-pm-deg", "noise_std": "--noise-std",
             "max_noise_rms": "--max-noise-rms", "max_noise_gain_db": "--max-noise-gain-db",
             "min_decay": "--min-decay", "ts": "--ts", "objective": "--objective", "free": "--free",
             "n_starts": "--starts", "scenarios": "--scenarios", "check_samples": "--check-samples"}
"""TuneSpec field (or n_starts) -> the flag that sets it."""


def _number(name: str, v: object) -> float:
    not_text(name, v, "a finite number")
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise CliError(f"{name} must be a finite number, got {v!r}")
    return float(v)


def _tune_value(key: str, v: object, name: str) -> object:
    """A [tune] value of the right type (a number is a TOML number, never a string) and, where the limits table
    has one, within its range."""
    from eadrc.cli import toml_int, toml_number

    if key == "ts":
        return toml_number(name, v, "ts")
    if key in ("n_grid", "n_starts", *COUNT_LIMITS):
        return toml_int(name, v, key)
    if key in ("w_ref", "w_d", "w_lf"):
        return toml_number(name, v, "frequency")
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
        elif key in COUNT_LIMITS:
            if counts is not None:
                counts[key] = val
        else:
            kw[key] = val
    return n_starts


def _flag_values(args, kw: dict, names: dict[str, str], n_starts: int) -> int:
    """The flags' values into ``kw`` (they override the file); ``n_starts`` from ``--starts``."""
    from eadrc.cli import parse_int, parse_number

    for key in ("min_disk_margin", "min_gm_db", "max_gm_lower_db", "min_pm_deg", "noise_std", "max_noise_rms",
                "max_noise_gain_db", "min_decay"):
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


def _plant(args, data: dict):
    """The plant: the file's ``[plant]`` table or ``--plant`` (not both), else the ECP 205a."""
    from eadrc.cli import plant_from_args

    if "plant" not in data:
        if "defaults" in data:
            raise CliError(f"[defaults] in {args.file} needs a [plant] table (the defaults belong to that plant)")
        return plant_from_args(args)
    if getattr(args, "plant", None) is not None:
        raise CliError(f"the plant is given twice: --plant {args.plant} and the [plant] table of {args.file}; "
                       "give one of them")
    from eadrc.plants import plant_from_document

    try:
        return plant_from_document(data, Path(args.file).parent)
    except OSError as exc:
        raise CliError(f"[plant] file: {exc.strerror or exc}: {exc.filename}") from None


def _start_design(des: dict, kw: dict, names: dict[str, str], plant, args=None) -> Design:
    """The [design] section, overridden by the design flags of ``args`` (``--observer --wc --wo --wr --b0``), as
    the start design on ``plant`` (GPIO: the default free parameters are wo alone); a value the plant has no
    default for is required. Errors name the flag or the key the value came from."""
    from eadrc.cli import designs_from_args, toml_design_text

    flag = {k: getattr(args, k, None) for k in DESIGN_KEYS}
    observer = flag["observer"] if flag["observer"] is not None else des.get("observer", "reso")
    where = "--observer" if flag["observer"] is not None else "design.observer"
    if not isinstance(observer, str) or observer not in ("reso", "gpio"):
        raise CliError(f"{where} must be \"reso\" or \"gpio\", got {observer!r}")
    if observer == "gpio":
        if "wr" in kw.setdefault("free", ("wo",)):  # the default: the free parameters that GPIO has
            raise CliError(f"{names.get('free', 'free')} must not contain wr for observer gpio (it has no resonant "
                           "frequency); e.g. --free wo")
    text: dict[str, str] = {}
    where_key = {"observer": where}
    for key in ("wc", "wo", "wr", "b0"):
        if flag[key] is not None:  # a flag overrides the file
            text[key], where_key[key] = flag[key], f"--{key}"
            continue
        where_key[key] = f"design.{key}"
        v = des.get(key)
        if v is None:
            where_key[key] = f"design.{key} (or --{key})" if des else f"--{key} (or [design] {key})"
            continue
        text[key] = toml_design_text(f"design.{key}", v, key)
    ns = argparse.Namespace(observer=observer, wc=text.get("wc"), wo=text.get("wo"), wr=text.get("wr"),
                            b0=text.get("b0"))
    return designs_from_args(ns, prefix="design.", plant=plant, names=where_key)


def build(args) -> TuneJob:
    """The tuning job from the file and the flags (flags override the file).

    Every value is checked (type, limits) before the tuner runs; an error names the flag (``--ts``) or the key
    (``tune.ts``). The spec is resolved against the start design's plant (:meth:`TuneSpec.resolved`).

    Raises
    ------
    CliError, InputError
        A value of the wrong type or out of range, named by its flag or key.
    """
    from eadrc.analysis.tuning import TuneSpec
    from eadrc.analysis.tuning.spec import check_spec_values

    data = read_spec_file(args.file) if args.file else {}
    kw: dict = {}
    names: dict[str, str] = {}
    counts: dict = {}
    n_starts = _flag_values(args, kw, names, _file_values(data, kw, names, counts))
    for key in COUNT_LIMITS:
        v = getattr(args, key, None)
        if v is not None:
            counts[key], names[key] = parse_count(FLAG_KEYS[key], v, key), FLAG_KEYS[key]
    plant = _plant(args, data)
    design = _start_design(dict(data.get("design", {})), kw, names, plant, args)
    uncertainty = _uncertainty(data, design.plant, counts, names)
    try:
        check_spec_values(kw, design.plant)  # the messages in the plant's units
        spec = TuneSpec(**kw).resolved(design.plant, design)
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


OUT_OF_SAMPLE_SIZE = 1000
"""Default out-of-sample draws (``--check-samples``)."""


def _uncertainty(data: dict, plant, counts: dict, names: dict[str, str]) -> Uncertainty | None:
    """The ``[uncertainty]`` table when scenarios are asked for (None: plain tuning); a scenario count or
    ``check_samples`` without the table is an error naming it."""
    has = "uncertainty" in data
    if "scenarios" not in counts:
        if "check_samples" in counts:
            raise CliError(f"{names.get('check_samples', 'check_samples')} needs scenario tuning (--scenarios M or "
                           "[tune] scenarios = M)")
        if has:
            print("eadrc: tune: note: the [uncertainty] table is used by scenario tuning only (--scenarios M); "
                  "plain tuning", file=sys.stderr)
        return None
    if not has:
        raise CliError(f"{names.get('scenarios', 'scenarios')} needs an [uncertainty] table in the TOML file (the "
                       "plants' spread, e.g. \"inertias[1]\" = { relative = 0.2 })")
    from eadrc.design.uncertainty import Uncertainty

    return Uncertainty.from_table(data["uncertainty"], plant)


def emitted_controller(res: TuneResult) -> DiscreteDesign:
    """The discrete controller that ``--emit-c`` writes: the one the Exp1 comparison simulates.

    The tuned design at ``spec.ts`` (default 1 ms), ZOH and Francis law, with the command limits of the plant
    that Exp1 simulates (:func:`eadrc.analysis.tuning.result.exp1_plant`: the plant's ``input_limit``; unlimited
    without one; the ECP 205a's linear model: its physical model's ±2 N m). The observer and law use only the
    ``b0``, so it has an ``eadrc codegen`` command line (:func:`eadrc.cli.codegen_command_line`).
    """
    from eadrc.analysis.tuning.result import exp1_plant

    lim = exp1_plant(res.design.plant).input_limit
    ts = res.spec.ts or 1e-3
    return res.design.discretize(ts) if lim is None else res.design.discretize(ts, u_min=-lim, u_max=lim)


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
    """Run the tuning job and print the report (or JSON); returns the exit code.

    The document (``--json``) is :meth:`TuneResult.to_dict` with the ``units`` of its fields and, under
    ``discrete``, the controller that ``--emit-c`` writes (:func:`emitted_controller`): ``Ad``, ``Bd``, ``Lc``,
    ``Lp``, ``Kw``, ``kx``, the limits, ``ts`` and the gains ``L`` and ``k`` (:func:`eadrc.export.discrete_document`);
    ``--mat`` writes the same arrays for MATLAB.
    """
    from eadrc.analysis.tuning import InfeasibleSpec, VerificationError, exp1_comparison, tune
    from eadrc.export import with_plant
    from eadrc.reports import tune_report_lines

    amplitude = _amplitude(args)
    job = build(args)
    spec, design, n_starts = job.spec, job.design, job.n_starts
    if amplitude is not None and not design.plant.has_model:
        raise CliError("--amplitude: a measured frequency response cannot be simulated (no Exp1 comparison to give "
                       "it to)")
    c_names = tuple(f"{C_NAME}{x}" for x in (".h", ".c", "_example.c", ".mk"))
    emit_dir = Outputs.directory("--emit-c", args.emit_c, names=c_names) if args.emit_c is not None else None
    plot = Outputs.file("--plot", args.plot, plot=True) if args.plot is not None else None
    mat = _mat_path(args, plot)
    tty = sys.stderr.isatty()
    progress = (lambda msg: print(f"tune: {msg}", file=sys.stderr)) if tty else None
    try:
        res = tune(spec, design, n_starts=n_starts, progress=progress, scenarios=job.scenario_plants())
        nominal = None
        if job.uncertainty is not None and job.check_samples and job.scenarios > 1:
            nominal = tune(spec, design, n_starts=n_starts, progress=progress)
    except InfeasibleSpec as exc:
        raise CliError(str(exc)) from None
    except VerificationError as exc:  # tune() reports InfeasibleSpec instead; kept as a last guard, no document
        print(f"eadrc: tune: verification failed: {exc}", file=sys.stderr)
        return 1
    check = None
    if job.uncertainty is not None and job.check_samples:
        from eadrc.analysis.tuning.scenarios import out_of_sample

        designs = {"nominal": (nominal or res).design, "scenario": res.design}
        check = out_of_sample(designs, res.spec, job.uncertainty, job.check_samples, progress=progress)
    exp1 = None
    skip = _no_exp1_reason(design.plant, amplitude)
    if not args.no_simulate and skip is None:
        if tty:
            print("tune: simulating Exp1 (tuned and baseline)", file=sys.stderr)
        exp1 = exp1_comparison(res, amplitude)
    elif not args.no_simulate:
        warn(f"no Exp1 comparison: {skip}")
    from eadrc.export import discrete_units, tune_document, write_mat

    doc = with_plant(tune_document(res.to_dict(exp1), emitted_controller(res)), design.plant, design.observer.n)
    if job.uncertainty is not None:
        doc["scenario_count"] = job.scenarios
        doc["uncertainty"] = job.uncertainty.to_dict()
        doc.setdefault("scenarios", [c.to_dict() for c in res.scenarios])
        if check is not None:
            doc["out_of_sample"] = check.to_dict()
            if nominal is not None:
                doc["out_of_sample"]["nominal_design"] = {"wc": nominal.design.wc, "wo": nominal.design.wo,
                                                          "wr": list(nominal.design.wr), "b0": nominal.design.b0}
    with Outputs() as staged:
        if emit_dir is not None:
            from eadrc.cli import codegen_command_line
            from eadrc.codegen import emit

            dd = emitted_controller(res)
            warn_unstable(dd)
            command = codegen_command_line(dd, C_NAME, "double", out_dir=args.emit_c,
                                           plant_file=getattr(args, "plant", None))
            files = emit(dd, name=C_NAME, command=command)
            Outputs.directory("--emit-c", args.emit_c, names=tuple(files))
            for fname, text in files.items():
                staged.stage(emit_dir / fname).write_text(text, encoding="utf-8", newline="\n")
            doc["emitted"] = sorted(files)
            doc["emit_command"] = command
        if plot is not None:
            from eadrc.analysis.plots.tuning import plot_tuning

            plot_tuning(res, staged.stage(plot))
        if mat is not None:
            write_mat(staged.stage(mat), doc["discrete"], discrete_units(design.plant, design.observer.n))
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        lines = tune_report_lines(doc)
        if check is not None:
            lines += check.table_lines()
        print("\n".join(lines))
    return 0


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


def _no_exp1_reason(plant, amplitude: float | None = None) -> str | None:
    """Why the Exp1 comparison cannot run on ``plant`` with the reference ``amplitude`` (None: it can)."""
    from eadrc.analysis.tuning.result import exp1_plant

    if not plant.has_model:
        return "a measured frequency response cannot be simulated (it needs a plant model)"
    if amplitude is None and exp1_plant(plant).defaults.reference_amplitude is None:
        return (f"the plant has no default reference amplitude: give --amplitude ({plant.output_unit}) or "
                "[defaults] reference_amplitude in its plant file, or --no-simulate")
    return None


def result_lines(doc: dict) -> list[str]:
    """Nothing: the baseline's label, the grid, the scenarios and the range-bound notes are part of
    :func:`eadrc.reports.tune_report_lines` (kept so that a caller adding its lines prints nothing twice)."""
    del doc
    return []


__all__ = ["register", "run", "build", "TuneJob", "read_spec_file", "emitted_controller", "result_lines", "C_NAME",
           "constraints_from_table", "CONSTRAINT_KEYS"]
