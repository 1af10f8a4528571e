"""The keys of ``eadrc tune``: its flags and TOML tables, derived from the fields of the tuner's specification.

Every constraint, objective and solver field of :class:`~eadrc.analysis.tuning.spec.TuneSpec` carries a
:class:`~eadrc.analysis.tuning.spec.Key` (TOML section, flag, limit, help); the tables here, the flags of
:func:`add_key_flags`, the TOML readers and the README's key table (:func:`markdown_table`) are made from them,
so a field is declared once. The job's own keys (``n_starts``, ``scenarios``, ``check_samples``) are
:data:`JOB_KEYS`.
"""

from __future__ import annotations

import math

from eadrc.analysis.tuning.spec import PARTS, Key, TuneSpec, keys
from eadrc.analysis.tuning.spec import markdown_table as spec_key_table
from eadrc.cli import CliError, read_toml
from eadrc.design._validate import not_text
from eadrc.design.limits import LIMITS

__all__ = ["SPEC_KEYS", "JOB_KEYS", "CONSTRAINT_KEYS", "TUNE_KEYS", "SECTIONS", "FLAG_KEYS", "COUNT_KEYS",
           "markdown_table", "add_key_flags", "read_spec_file", "parse_count", "constraints_from_table", "file_values",
           "flag_values"]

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


def add_key_flags(p) -> None:
    """The flags of :data:`FLAG_KEYS` (a constraint's takes a number; the others' text is parsed later)."""
    for name, key in (*SPEC_KEYS.items(), *JOB_KEYS.items()):
        if key.flag is None:
            continue
        kw = {"type": float} if key.section == "constraints" else {}
        if name in _METAVARS:
            kw["metavar"] = _METAVARS[name]
        p.add_argument(key.flag, default=None, help=_flag_help(name, key), **kw)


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


def file_values(data: dict, kw: dict, names: dict[str, str], counts: dict | None = None) -> int:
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


def flag_values(args, kw: dict, names: dict[str, str], n_starts: int) -> int:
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
