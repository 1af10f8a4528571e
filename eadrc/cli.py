"""The ``eadrc`` command line: a thin layer over the library.

Each subcommand lives in :mod:`eadrc.commands` as a module with ``register(subparsers)`` that adds its
parser and sets ``func``. Bad input (:class:`eadrc.InputError`, and unreadable or unwritable files) is
reported as one line on stderr with exit code 2, never a traceback. Any other exception is a bug: one line
``eadrc: internal error: …`` and exit code 1 (the traceback with ``--debug``). Warnings of numpy, scipy and
CasADi are not shown (``--debug`` shows them).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import math
import sys
import traceback
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING

from eadrc.design._validate import InputError

if TYPE_CHECKING:
    from eadrc.design import Design

__all__ = ["main", "CliError", "InputError", "parse_float_list", "parse_one", "add_design_flags", "designs_from_args"]

# subcommand modules under eadrc.commands, in the order --help lists them
COMMANDS = ("derive", "margins", "simulate", "identify", "codegen", "tune", "demo")


class CliError(InputError):
    """A user error found by the command line itself: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (argparse prints usage too by default)
        sub = self.prog.removeprefix("eadrc").strip()
        raise CliError(f"{sub}: {message}" if sub else message)


def parse_float_list(name: str, text: str, *, positive: bool = True) -> list[float]:
    """Parse a comma-separated list of finite numbers (``> 0`` when ``positive``); ``name`` is the flag."""
    parts = [p.strip() for p in str(text).split(",")]
    if not parts or any(p == "" for p in parts):
        raise CliError(f"{name} must be a non-empty comma-separated list of numbers, got {text!r}")
    out = []
    for p in parts:
        try:
            v = float(p)
        except ValueError:
            raise CliError(f"{name} must contain numbers, got {p!r}") from None
        if not math.isfinite(v):
            raise CliError(f"{name} must contain finite numbers, got {p!r}")
        if positive and v <= 0:
            raise CliError(f"{name} values must be > 0, got {p!r}")
        out.append(v)
    return out


def parse_one(name: str, text: str, *, positive: bool = True) -> float:
    """Parse exactly one finite number (``> 0`` when ``positive``); ``name`` is the flag."""
    values = parse_float_list(name, text, positive=positive)
    if len(values) != 1:
        raise CliError(f"{name} takes one value here, got {len(values)}: {text!r}")
    return values[0]


def add_design_flags(p: argparse.ArgumentParser, *, lists: bool = False) -> None:
    """The design flags shared by every command: ``--observer --wc --wo --wr --b0``.

    With ``lists=True`` ``--wc`` and ``--wo`` accept comma lists (grids); ``--wr`` is always a comma list
    (several resonances, or a grid of single resonances when ``lists``).
    """
    p.add_argument("--observer", default="reso", choices=("reso", "gpio"), help="observer (default reso)")
    p.add_argument("--wc", default="8", help="controller bandwidth ω_c [rad/s]" + (" (comma list)" if lists else ""))
    p.add_argument("--wo", default="150", help="observer bandwidth ω_o [rad/s]" + (" (comma list)" if lists else ""))
    p.add_argument("--wr", default=None, help="resonant frequency ω_r [rad/s], comma list (default 2π·2.44; "
                   "not used by GPIO)")
    p.add_argument("--b0", default=None, type=str, help="input gain b_0 (default 1/J1 of the plant)")


def designs_from_args(args: argparse.Namespace, *, lists: bool = False, plant=None) -> Design | list[Design]:
    """Build the design(s) the flags describe (a list when ``lists``, else one design)."""
    from eadrc.design import PAPER_WR, Plant, as_design

    plant = plant or Plant()
    wcs = parse_float_list("--wc", args.wc)
    wos = parse_float_list("--wo", args.wo)
    wrs = parse_float_list("--wr", args.wr) if args.wr is not None else [PAPER_WR]
    b0 = None
    if args.b0 is not None:
        b0 = parse_one("--b0", args.b0)
    if not lists:
        for name, vals in (("--wc", wcs), ("--wo", wos)):
            if len(vals) != 1:
                raise CliError(f"{name} takes one value here, got {len(vals)}")
        wr = tuple(wrs) if args.observer == "reso" else ()
        if args.observer == "reso" and len(wr) != 1:
            raise CliError(f"--wr must have 1 value for reso, got {len(wr)}")
        return as_design(args.observer, wc=wcs[0], wo=wos[0], wr=wr, b0=b0, plant=plant)
    out = []
    for wc in wcs:
        for wo in wos:
            for wr in (wrs if args.observer == "reso" else [None]):
                out.append(as_design(args.observer, wc=wc, wo=wo, wr=None if wr is None else (wr,), b0=b0,
                                     plant=plant))
    return out


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every subcommand registered."""
    parser = _Parser(prog="eadrc", description="Error-based ADRC with a resonant ESO: design, analysis, C code.")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an internal error and the warnings of numpy, scipy and CasADi")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        if importlib.util.find_spec(f"eadrc.commands.{name}") is None:
            continue  # a command whose module is not part of this build
        importlib.import_module(f"eadrc.commands.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``eadrc`` console script; returns the exit code.

    0 success, 1 a failure of the toolkit itself (a bug, or a verification that did not pass), 2 bad input or a
    file that cannot be read or written, 130 interrupted.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    try:
        with warnings.catch_warnings():
            if not debug:
                warnings.simplefilter("ignore")
            parser = build_parser()
            args = parser.parse_args(argv)
            return int(args.func(args) or 0)
    except InputError as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"eadrc: error: {msg}", file=sys.stderr)
        return 2
    except OSError as exc:
        if isinstance(exc, BrokenPipeError):  # output piped into e.g. `head`: not an error of ours
            sys.stderr.close()
            return 0
        where = f": {exc.filename}" if exc.filename else ""
        print(f"eadrc: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("eadrc: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the last line of defence: a bug is reported, not a traceback
        if debug:
            traceback.print_exc()
        msg = (str(exc).splitlines() or [""])[0]
        print(f"eadrc: internal error: {type(exc).__name__}: {msg} (rerun with --debug for the traceback)",
              file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
