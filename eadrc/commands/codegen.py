"""``eadrc codegen``: C99 source of the discrete controller step (``NAME.h``, ``NAME.c``, example, Makefile).

Flags given on the command line override the values of ``--config FILE.toml``, whose keys are the flag
names without dashes (``observer``, ``wc``, ``wo``, ``wr``, ``b0``, ``ts``, ``method``, ``law``, ``umax``,
``umin``, ``precision``, ``name``, ``out``), at the top level or in a ``[design]`` table (the design keys, as in
``eadrc tune``'s files) or a ``[codegen]`` table; an unknown key or table is an error.
"""

from __future__ import annotations

import argparse
import tomllib

from eadrc.cli import CliError, add_design_flags, designs_from_args

DEFAULTS = {"observer": "reso", "wc": "8", "wo": "150", "wr": None, "b0": None, "ts": 1e-3, "method": "zoh",
            "law": None, "umax": None, "umin": None, "precision": "double", "name": "eadrc_ctrl", "out": "."}


def register(sub) -> None:
    """Add the ``codegen`` subcommand to ``sub``."""
    p = sub.add_parser("codegen", help="C99 code of the discrete controller step")
    add_design_flags(p)
    p.add_argument("--ts", type=float, default=None, help="sampling time [s] (default 0.001)")
    p.add_argument("--method", choices=("zoh", "euler"), default=None, help="discretisation (default zoh)")
    p.add_argument("--law", choices=("francis", "naive"), default=None,
                   help="discrete control law (default francis for zoh)")
    p.add_argument("--umax", type=float, default=None, help="upper command limit [N m] (default unlimited)")
    p.add_argument("--umin", type=float, default=None, help="lower command limit [N m] (default -umax)")
    p.add_argument("--precision", choices=("double", "float"), default=None, help="C type (default double)")
    p.add_argument("--name", default=None, help="C identifier prefix (default eadrc_ctrl)")
    p.add_argument("--out", default=None, help="output directory (default .)")
    p.add_argument("--config", default=None, metavar="FILE.toml", help="read the values above from a TOML file")
    # design flags default to None here so that a config file can supply them
    p.set_defaults(func=run, observer=None, wc=None, wo=None)


def _config(path: str) -> dict:
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise CliError(f"--config: cannot read {path!r}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise CliError(f"--config: {path!r} is not valid TOML: {exc}") from None
    flat = {k: v for k, v in data.items() if k not in ("design", "codegen")}
    for table, allowed in (("design", ("observer", "wc", "wo", "wr", "b0")), ("codegen", tuple(DEFAULTS))):
        sub = data.get(table, {})
        if not isinstance(sub, dict):
            raise CliError(f"--config: {table} must be a table, got {sub!r}")
        for key, v in sub.items():
            if key not in allowed:
                raise CliError(f"--config: unknown key {table}.{key!r} (allowed: {', '.join(allowed)})")
            if key in flat:
                raise CliError(f"--config: {key!r} is given twice (top level and [{table}])")
            flat[key] = v
    data = flat
    for key in data:
        if key not in DEFAULTS:
            raise CliError(f"--config: unknown key {key!r} (allowed: {', '.join(DEFAULTS)})")
    out = {}
    for key, v in data.items():
        if key in ("wc", "wo", "b0", "wr"):
            v = ",".join(str(x) for x in v) if isinstance(v, list) else str(v)
        elif key in ("ts", "umax", "umin"):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise CliError(f"--config: {key} must be a number, got {v!r}")
            v = float(v)
        elif not isinstance(v, str):
            raise CliError(f"--config: {key} must be a string, got {v!r}")
        out[key] = v
    if out.get("observer", "reso") not in ("reso", "gpio"):
        raise CliError(f"--config: observer must be reso or gpio, got {out['observer']!r}")
    return out


def settings(args: argparse.Namespace) -> dict:
    """The merged settings: command-line flag, else config value, else default."""
    cfg = _config(args.config) if args.config else {}
    return {k: (getattr(args, k) if getattr(args, k) is not None else cfg.get(k, d)) for k, d in DEFAULTS.items()}


def run(args) -> int:
    """Emit and write the C files; returns the exit code."""
    from eadrc.codegen import default_command, emit, write

    s = settings(args)
    design = designs_from_args(argparse.Namespace(**{k: s[k] for k in ("observer", "wc", "wo", "wr", "b0")}))
    dd = design.discretize(ts=s["ts"], method=s["method"], law=s["law"], u_min=s["umin"], u_max=s["umax"])
    command = default_command(dd, s["name"], s["precision"], out_dir=s["out"])
    files = emit(dd, name=s["name"], precision=s["precision"], command=command)
    for path in write(files, s["out"]):
        print(path)
    return 0
