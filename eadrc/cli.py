"""The ``eadrc`` command line: a thin layer over the library.

Each subcommand lives in :mod:`eadrc.commands` as a module with ``register(subparsers)`` that adds its
parser and sets ``func``. Only the module of the command being run is imported (:data:`COMMANDS` holds the
names and the one-line help that ``eadrc --help`` lists), so ``--help``, ``--version`` and a command's start-up
pay for nothing else; the numeric path (``margins``, ``simulate``, ``codegen``) never imports SymPy. Every
option's help shows its default. Bad input (:class:`eadrc.InputError`, and unreadable or unwritable files) and an
infeasible specification (:class:`eadrc.InfeasibleSpec`) are reported as one line on stderr with exit code 2, never
a traceback. Any other exception is a bug: one line ``eadrc: internal error: …`` and exit code 1 (the traceback with
``--debug``). A warning of the toolkit (:class:`eadrc.EadrcWarning`) is one line ``eadrc: warning: …``; warnings
of numpy, scipy and CasADi are not shown (``--debug`` shows them).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import math
import os
import re
import shlex
import sys
import traceback
import warnings
from collections.abc import Callable, Iterable, Sequence
from typing import TYPE_CHECKING

from eadrc import __version__
from eadrc.design._validate import not_text
from eadrc.design.limits import LIMITS, check
from eadrc.errors import CliError, EadrcWarning, InfeasibleSpec, InputError
from eadrc.outputs import Outputs

if TYPE_CHECKING:
    from eadrc.design import Design, DiscreteDesign

__all__ = ["main", "CliError", "InputError", "parse_float_list", "parse_one", "parse_number", "parse_int",
           "add_design_flags", "designs_from_args", "codegen_command_line", "Outputs", "warn", "warn_unstable",
           "unstable_note", "slow_observer_note", "missing_design_values", "required_message", "toml_number",
           "toml_int", "toml_design_text", "read_toml"]

COMMANDS: dict[str, str] = {
    "derive": "symbolic observer matrices, char. polynomial and gains",
    "margins": "gain/phase/disk/delay margins of the loop Gc·Gp (Tables 1–2)",
    "simulate": "closed-loop simulation of the paper's experiments",
    "identify": "dominant frequency of a CSV column (or a simulated open-loop run) by PSD",
    "codegen": "C99 code of the discrete controller step",
    "tune": "tune wo, wr (optionally wc, b0) under margin, noise and decay constraints",
    "robust": "margins, stability and the tuner's constraints over plant uncertainty (Monte Carlo, on Dask)",
    "demo": "tune the default plant (ECP 205a) at Ts = 1 ms and write build/demo/",
}
"""Subcommand → its one-line help, in the order ``--help`` lists them; each is the module
``eadrc.commands.<name>``, imported only when that command runs (a test checks that the help equals the one
the module registers)."""

DEFAULTS_EPILOG = ("--plant NAME or FILE.toml selects the plant (built-in: ecp205a, the default; two-mass; "
                   "buck-dc-motor; `eadrc --list-plants`). Defaults of the design flags follow the plant: for the "
                   "ECP 205a --observer reso, --wc 8 rad/s, --wo 150 rad/s (all observer poles at -wo), --wr 2π·2.44 = "
                   "15.33 rad/s, --b0 1/J1 = 270.3; for a plant without defaults --wc, --wo and --wr are required and "
                   "--b0 is its high-frequency gain. Sampled commands: --ts 0.001 s, ZOH, Francis law. "
                   "`eadrc COMMAND --help` shows every option with its default.")
"""The top-level ``--help`` epilog (a test compares the numbers with :class:`eadrc.design.Design`)."""


class _HelpFormatter(argparse.HelpFormatter):
    """Appends ``(default: X)`` to an option's help unless the help already names its default, or the default
    is None or False (a flag, or a value the help describes)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (not action.option_strings or action.default in (None, False, argparse.SUPPRESS)
                or "default" in text.lower() or getattr(action, "required", False)):
            return text
        return (text + " " if text else "") + "(default: %(default)s)"


class _ListPlants(argparse.Action):
    """``--list-plants``: the built-in plant names, one line each with what the file says it is."""

    def __init__(self, option_strings, dest, **kwargs) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        from eadrc.plants import builtin_description, builtin_names

        for name in builtin_names():
            print(f"{name:14s} {builtin_description(name)}")
        parser.exit(0)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)
        # a value such as -1e-3, -inf or -nan is a (bad) value of the flag before it, not an unknown option: the
        # error then names the flag and its range instead of "expected one argument"
        self._negative_number_matcher = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)

    def error(self, message: str) -> None:  # one line, exit 2 (argparse prints usage too by default)
        sub = self.prog.removeprefix("eadrc").strip()
        raise CliError(f"{sub}: {message}" if sub else message)


def _range_text(key: str) -> str:
    return LIMITS[key].describe().removeprefix("in ")


def parse_float_list(name: str, text: str, *, positive: bool = True, key: str | None = None,
                     max_len: int | None = None) -> list[float]:
    """Parse a comma-separated list of finite numbers; ``name`` is the flag named by every error.

    ``positive`` refuses values ``<= 0``; ``key`` checks each value against :data:`eadrc.design.limits.LIMITS`
    (the message names the flag and the range); ``max_len`` bounds the number of values.
    """
    parts = [p.strip() for p in str(text).split(",")]
    if not parts or any(p == "" for p in parts):
        raise CliError(f"{name} must be a non-empty comma-separated list of numbers, got {text!r}")
    if max_len is not None and len(parts) > max_len:
        raise CliError(f"{name} takes at most {max_len} values, got {len(parts)}")
    rng = f" (allowed: {_range_text(key)})" if key else ""
    out = []
    for p in parts:
        try:
            v = float(p)
        except ValueError:
            raise CliError(f"{name} must contain numbers{rng}, got {p!r}") from None
        if not math.isfinite(v):
            raise CliError(f"{name} must contain finite numbers{rng}, got {p!r}")
        if positive and v <= 0:
            raise CliError(f"{name} values must be > 0{rng}, got {p!r}")
        if key is not None:
            check(key, v, name)
        out.append(v)
    return out


def parse_one(name: str, text: str, *, positive: bool = True, key: str | None = None) -> float:
    """Parse exactly one finite number (``> 0`` when ``positive``, within ``LIMITS[key]``); ``name`` is the flag."""
    values = parse_float_list(name, text, positive=positive, key=key)
    if len(values) != 1:
        raise CliError(f"{name} takes one value here, got {len(values)}: {text!r}")
    return values[0]


def parse_number(name: str, value: object, key: str) -> float:
    """One number of a flag (its text, or a number) checked against ``LIMITS[key]``; errors name ``name``.

    A flag's text is converted here; a TOML value is not text: read it with :func:`toml_number`, which refuses
    a string.
    """
    if isinstance(value, str):
        try:
            value = float(value.strip())
        except ValueError:
            raise CliError(f"{name} must be a number {LIMITS[key].describe()}, got {value!r}") from None
    return toml_number(name, value, key)


def parse_int(name: str, value: object, key: str) -> int:
    """One integer of a flag (its text, or an integer) checked against ``LIMITS[key]``; errors name ``name``
    (a TOML value: :func:`toml_int`)."""
    if isinstance(value, str):
        try:
            value = int(value.strip())
        except ValueError:
            raise CliError(f"{name} must be {LIMITS[key].describe()}, got {value!r}") from None
    return toml_int(name, value, key)


# -- TOML values: one rule for every file (design, tune, robust, codegen --config; plant files and
# [uncertainty] follow the same rule in the design stage): a number is a TOML number, never a string. The
# readers below check the type and the range (LIMITS) and name the key; nothing is converted from text.
def toml_number(name: str, value: object, key: str) -> float:
    """A TOML number checked against ``LIMITS[key]``; a string (``ts = "1e-3"``), a boolean or any other type is
    refused in one line naming ``name``.

    Examples
    --------
    >>> toml_number("tune.ts", 1e-3, "ts")
    0.001
    >>> toml_number("tune.ts", "1e-3", "ts")
    Traceback (most recent call last):
    ...
    eadrc.errors.InputError: tune.ts must be a number in [1e-07, 10] s, got the string '1e-3' (write numbers without quotes)
    """  # noqa: E501 - a doctest's output is one line
    return float(check(key, value, name))


def toml_int(name: str, value: object, key: str) -> int:
    """A TOML integer checked against ``LIMITS[key]`` (a string, a boolean or a float is refused, naming ``name``)."""
    return int(check(key, value, name))


def toml_design_text(name: str, value: object, key: str) -> str:
    """A ``[design]`` value of a TOML file as the text of its flag (``wc``, ``wo``, ``b0``: one number; ``wr``:
    a number or a list of numbers), each number checked against its limit (``b0``, else ``frequency``);
    errors name ``name``. The text then goes the way of the flag's (:func:`designs_from_args`)."""
    items = value if key == "wr" and isinstance(value, list) else [value]
    form = "a number or a list of numbers [rad/s]" if key == "wr" else "a number"
    if not items:
        raise CliError(f"{name} must be {form}, got {value!r}")
    limit = "b0" if key == "b0" else "frequency"
    out = []
    for x in items:
        not_text(name, x, form if key == "wr" else f"a number {LIMITS[limit].describe()}")
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise CliError(f"{name} must be {form}, got {value!r}")
        out.append(repr(toml_number(name, x, limit)))
    return ",".join(out)


def warn(message: str) -> None:
    """One warning line on stderr (the input is valid but suspicious)."""
    print(f"eadrc: warning: {message}", file=sys.stderr)


def unstable_note(dd) -> str | None:
    """The words for a discrete design whose sampled loop with its nominal plant is unstable, else None."""
    if dd.pole_radius >= 1.0:
        return f"the sampled loop with the nominal plant is unstable (largest |z| = {dd.pole_radius:.4g})"
    return None


def slow_observer_note(design) -> str | None:
    """The words for a design whose observer is not faster than the loop (ω_o ≤ ω_c), else None."""
    if design.wo <= design.wc:
        return f"wo = {design.wo:g} <= wc = {design.wc:g}: the observer is not faster than the loop"
    return None


def warn_unstable(dd) -> bool:
    """Warn (one line) when the sampled loop of ``dd`` with its nominal plant is unstable; True if it is."""
    note = unstable_note(dd)
    if note is not None:
        warn(note)
    return note is not None


def add_design_flags(p: argparse.ArgumentParser, *, lists: bool = False) -> None:
    """The design flags shared by every command: ``--observer --wc --wo --wr --b0``.

    With ``lists=True`` ``--wc`` and ``--wo`` accept comma lists (grids); ``--wr`` is always a comma list
    (several resonances, or a grid of single resonances when ``lists``).
    """
    add_plant_flag(p)
    p.add_argument("--observer", default="reso", choices=("reso", "gpio"),
                   help="observer (default reso), of plant order n = the plant's relative degree")
    p.add_argument("--wc", default=None, help="controller bandwidth ω_c [rad/s]" + (", comma list" if lists else "")
                   + " (default: the plant's, 8 for the ECP 205a; required for a plant without one)")
    p.add_argument("--wo", default=None, help="observer bandwidth ω_o [rad/s], all observer poles at -ω_o"
                   + (", comma list" if lists else "") + " (default: the plant's, 150 for the ECP 205a; required "
                   "for a plant without one)")
    p.add_argument("--wr", default=None, help="resonant frequency ω_r [rad/s], comma list (default: the plant's "
                   "identified one, 2π·2.44 = 15.33 for the ECP 205a; required for a plant without one; not used by "
                   "GPIO)")
    p.add_argument("--b0", default=None, type=str, help="input gain b_0 (default: the plant's high-frequency gain, "
                   "1/J1 = 270.3 for the ECP 205a; required for an frd plant)")


def read_toml(path: str) -> dict:
    """The TOML document of the command's FILE argument; a missing, unreadable or invalid file is a one-line
    error naming ``FILE`` (``tune`` and ``robust`` read their FILE through it; :func:`eadrc.inputs.read_toml`)."""
    from eadrc.inputs import read_toml as read

    return read("FILE", path)


def add_plant_flag(p: argparse.ArgumentParser) -> None:
    """``--plant NAME|FILE.toml`` (default ecp205a)."""
    p.add_argument("--plant", default=None, metavar="NAME|FILE.toml",
                   help="the plant: a built-in name (ecp205a, two-mass, buck-dc-motor; `eadrc --list-plants`) or a "
                        "plant file with a [plant] table (default ecp205a)")


def plant_from_args(args: argparse.Namespace, name: str = "--plant"):
    """The plant of ``--plant`` (built-in name or file), the ECP 205a when not given."""
    from eadrc.plants import DEFAULT_PLANT, load_plant

    spec = getattr(args, "plant", None)
    return load_plant(DEFAULT_PLANT if spec is None else spec, name)


def missing_design_values(args: argparse.Namespace, plant, nm: Callable[[str], str] = lambda k: "--" + k
                          ) -> list[str]:
    """The names (``nm(key)``: ``--wc`` or ``design.wc``) of ω_c, ω_o and (RESO) ω_r that neither ``args`` nor the
    plant's ``[defaults]`` give, in that order."""
    known = plant.defaults
    keys = ("wc", "wo", "wr") if args.observer == "reso" else ("wc", "wo")
    return [nm(k) for k in keys if getattr(args, k) is None and getattr(known, k) is None]


def required_message(missing: Sequence[str]) -> str:
    """One line naming every value a plant without ``[defaults]`` needs (``missing``, in flag or key names)."""
    verb = "is" if len(missing) == 1 else "are"
    return (f"{', '.join(missing)} {verb} required for this plant (its plant file has no [defaults] "
            f"value{'s' if len(missing) > 1 else ''} for {'them' if len(missing) > 1 else 'it'})")


def designs_from_args(args: argparse.Namespace, *, lists: bool = False, plant=None, prefix: str = "--",
                      names: dict[str, str] | None = None) -> Design | list[Design]:
    """Build the design(s) the flags describe (a list when ``lists``, else one design).

    Every value is checked against the limits (``frequency`` for wc, wo, wr; ``b0``) before a design is built;
    errors name ``names[key]``, else ``prefix + key`` (``--wo``, or ``design.wo`` for a TOML file). A grid has at
    most ``LIMITS["grid"]`` designs.
    """
    from eadrc.design import as_design

    def nm(key: str) -> str:
        return (names or {}).get(key, prefix + key)

    if args.observer not in ("reso", "gpio"):
        raise CliError(f"{nm('observer')} must be reso or gpio, got {args.observer!r}")
    plant = plant if plant is not None else plant_from_args(args)
    known = plant.defaults

    missing = missing_design_values(args, plant, nm)
    if missing:
        raise CliError(required_message(missing))

    def values(key: str, default) -> list[float]:
        text = getattr(args, key)
        if text is not None:
            return parse_float_list(nm(key), text, key="frequency")
        return list(default) if isinstance(default, tuple) else [default]

    wcs = values("wc", known.wc)
    wos = values("wo", known.wo)
    if args.observer == "reso":
        wrs = values("wr", known.wr)
    else:  # GPIO has no resonance: a --wr is still validated, then not used
        if args.wr is not None:
            parse_float_list(nm("wr"), args.wr, key="frequency")
        wrs = []
    b0 = None
    if args.b0 is not None:
        b0 = parse_one(nm("b0"), args.b0, key="b0")
    if not lists:
        for name, vals in ((nm("wc"), wcs), (nm("wo"), wos)):
            if len(vals) != 1:
                raise CliError(f"{name} takes one value here, got {len(vals)}")
        wr = tuple(wrs) if args.observer == "reso" else ()
        if args.observer == "reso" and len(wr) != 1:
            raise CliError(f"{nm('wr')} must have 1 value for reso, got {len(wr)}")
        return as_design(args.observer, wc=wcs[0], wo=wos[0], wr=wr, b0=b0, plant=plant)
    n = len(wcs) * len(wos) * (len(wrs) if args.observer == "reso" else 1)
    check("grid", n, f"the grid {nm('wc')} x {nm('wo')} x {nm('wr')} (designs)")
    out = []
    for wc in wcs:
        for wo in wos:
            for wr in (wrs if args.observer == "reso" else [None]):
                out.append(as_design(args.observer, wc=wc, wo=wo, wr=None if wr is None else (wr,), b0=b0,
                                     plant=plant))
    return out


def codegen_command_line(dd: DiscreteDesign, name: str, precision: str, out_dir: str = ".",
                         plant_file: str | None = None) -> str | None:
    """The ``eadrc codegen`` command line that regenerates ``dd``, or None when no flags describe it.

    The CLI covers a built-in plant, or the plant file ``plant_file`` (the ``--plant FILE.toml`` the design's
    plant was read from, named as given), the RESO (one resonance) and GPIO members with all observer poles
    at ``-ω_o``; other designs are regenerated from Python with :func:`eadrc.codegen.emit`. The ``codegen``
    and ``tune`` commands pass it to :func:`~eadrc.codegen.emit` for the header of the files they write.

    Examples
    --------
    >>> from eadrc.design import Design
    >>> line = codegen_command_line(Design().discretize(1e-3, u_max=2.0), "ctl", "float")
    >>> line.split(" --b0")[0]
    'eadrc codegen --observer reso --wc 8.0 --wo 150.0 --wr 15.33097214951819'
    >>> line.split(" --umax ")[1]
    '2.0 --precision float --name ctl --out .'
    """
    from eadrc.plants import DEFAULT_PLANT

    d = dd.design
    plant = d.plant.builtin_name
    if plant is None and plant_file is not None and str(plant_file).endswith(".toml"):
        plant = shlex.quote(str(plant_file))
    o = d.observer  # --observer reso|gpio is the member (n, 1, 1) or (n, 3, 0) at the plant's relative degree n
    flag = {(1, 1): "reso", (3, 0): "gpio"}.get((o.m, o.n_resonances))
    if plant is None or d.poles is not None or flag is None or o.kind != "error" or o.n != d.plant.relative_degree:
        return None
    parts = ["eadrc codegen"] + ([f"--plant {plant}"] if plant != DEFAULT_PLANT else [])
    parts += [f"--observer {flag}", f"--wc {d.wc!r}", f"--wo {d.wo!r}"]
    if flag == "reso":
        parts.append("--wr " + ",".join(repr(w) for w in d.wr))
    parts += [f"--b0 {d.b0!r}", f"--ts {dd.ts!r}", f"--method {dd.method}", f"--law {dd.law}"]
    if math.isfinite(dd.u_max):
        parts.append(f"--umax {dd.u_max!r}")
    if math.isfinite(dd.u_min) and not (math.isfinite(dd.u_max) and dd.u_min == -dd.u_max):
        parts.append(f"--umin {dd.u_min!r}")
    if dd.e_max != d.plant.e_max:
        parts.append(f"--e-max {dd.e_max!r}")
    parts += [f"--precision {precision}", f"--name {name}", f"--out {shlex.quote(str(out_dir))}"]
    return " ".join(parts)


def build_parser(commands: Iterable[str] | None = None) -> argparse.ArgumentParser:
    """The top-level parser; the subcommands in ``commands`` (default: all) registered with their options.

    Every other subcommand gets a placeholder with its :data:`COMMANDS` help only, so that ``--help`` lists it
    without importing its module. :func:`main` registers just the command on its command line.
    """
    full = set(COMMANDS) if commands is None else set(commands)
    parser = _Parser(prog="eadrc", description="Error-based ADRC with a resonant ESO: design, analysis, C code.",
                     epilog=DEFAULTS_EPILOG)
    parser.add_argument("--version", action="version", version=f"eadrc {__version__}")
    parser.add_argument("--list-plants", action=_ListPlants, help="list the built-in plants (--plant NAME) and exit")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an internal error and the warnings of numpy, scipy and CasADi")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, text in COMMANDS.items():
        if importlib.util.find_spec(f"eadrc.commands.{name}") is None:
            continue  # a command whose module is not part of this build
        if name in full:
            importlib.import_module(f"eadrc.commands.{name}").register(sub)
        else:
            sub.add_parser(name, help=text)
    return parser


def _command_of(argv: Sequence[str]) -> str | None:
    """The subcommand on a command line: the first argument that is not an option (the top-level options take
    no value), when it names one."""
    for a in argv:
        if not a.startswith("-"):
            return a if a in COMMANDS else None
    return None


USER_ERRORS = (InputError, InfeasibleSpec)  # the caller's, not the toolkit's: "eadrc: error: …", exit code 2


def _show_warnings(debug: bool) -> None:
    """Inside ``warnings.catch_warnings()``: each distinct :class:`~eadrc.errors.EadrcWarning` as one line
    ``eadrc: warning: …``; other warnings only with ``--debug`` (in Python's own form)."""
    if not debug:
        warnings.simplefilter("ignore")
    warnings.simplefilter("default", EadrcWarning)
    shown = warnings.showwarning

    def show(message, category, *where) -> None:
        if not issubclass(category, EadrcWarning):
            return shown(message, category, *where)
        warn((str(message).splitlines() or [""])[0])

    warnings.showwarning = show


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``eadrc`` console script; returns the exit code.

    0 success, 1 a failure of the toolkit itself (a bug, or a verification that did not pass), 2 bad input, an
    infeasible specification or a file that cannot be read or written, 130 interrupted.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    os.environ.setdefault("MPLBACKEND", "Agg")  # the command line only writes figures to files: no window
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    try:
        with warnings.catch_warnings():
            _show_warnings(debug)
            command = _command_of(argv)
            args = build_parser(() if command is None else (command,)).parse_args(argv)
            return int(args.func(args) or 0)
    except USER_ERRORS as exc:
        print(f"eadrc: error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}", file=sys.stderr)
        return 2
    except OSError as exc:
        if isinstance(exc, BrokenPipeError):  # output piped into e.g. `head`: not an error of ours
            sys.stderr.close()
            return 0
        print(f"eadrc: error: {exc.strerror or exc}{f': {exc.filename}' if exc.filename else ''}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("eadrc: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the last line of defence: a bug is reported, not a traceback
        if debug:
            traceback.print_exc()
        print(f"eadrc: internal error: {type(exc).__name__}: {(str(exc).splitlines() or [''])[0]} (rerun with "
              "--debug for the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
