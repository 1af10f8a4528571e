"""``eadrc codegen``: C99 source of the discrete controller step (``NAME.h``, ``NAME.c``, example, Makefile).

Flags given on the command line override the values of ``--config FILE.toml``, whose keys are the flag
names without dashes (``plant``, ``observer``, ``wc``, ``wo``, ``wr``, ``b0``, ``ts``, ``method``, ``law``,
``umax``, ``umin``, ``precision``, ``name``, ``out``; ``e_max`` for ``--e-max``), at the top level or in a
``[design]`` table (the design keys, as in ``eadrc tune``'s files) or a ``[codegen]`` table; an unknown key or table
is an error. A ``plant`` file named in the config is read relative to the config file.

The plant (``--plant``, default the ECP 205a) gives the defaults: ``wc``, ``wo``, ``wr`` from its plant file
(required for a plant without them), ``b0`` its high-frequency gain, the observer's plant order its relative degree,
the command limits ± its ``input_limit`` (unlimited without one), ``e_max`` its measuring range. A measured (frd)
plant has no model, so the sampled loop's stability cannot be checked here: the code is refused unless
``--allow-unstable`` is given (then written with a warning line); ``eadrc margins`` checks that loop by the
Nyquist criterion.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from eadrc.cli import (
    CliError,
    Outputs,
    add_design_flags,
    codegen_command_line,
    designs_from_args,
    parse_float_list,
    parse_number,
    plant_from_args,
    slow_observer_note,
    toml_design_text,
    toml_number,
    unstable_note,
    warn,
)
from eadrc.commands import adaptive
from eadrc.design import DiscreteDesign

DEFAULTS = {"plant": None, "observer": "reso", "wc": None, "wo": None, "wr": None, "b0": None, "ts": 1e-3,
            "method": "zoh", "law": None, "umax": None, "umin": None, "precision": "double", "name": "eadrc_ctrl",
            "out": ".", "e_max": None, "adaptive": False}
"""The settings and their defaults (None: the plant's, see the module docstring)."""


def register(sub) -> None:
    """Add the ``codegen`` subcommand to ``sub``."""
    p = sub.add_parser("codegen", help="C99 code of the discrete controller step")
    add_design_flags(p)
    p.add_argument("--ts", default=None, help="sampling time [s] (default 0.001)")
    p.add_argument("--method", choices=("zoh", "euler"), default=None, help="discretisation (default zoh)")
    p.add_argument("--law", choices=("francis", "naive"), default=None,
                   help="discrete control law (default francis for zoh)")
    p.add_argument("--umax", default=None, help="upper command limit, in the plant's input unit (default: the "
                   "plant's input_limit, 2 N m for the ECP 205a; unlimited for a plant without one)")
    p.add_argument("--umin", default=None, help="lower command limit, in the plant's input unit (default -umax)")
    p.add_argument("--e-max", dest="e_max", default=None,
                   help="plausibility bound of e, in the plant's output unit: a sample beyond it holds the command "
                        "(default: the plant's measuring_range, 20*pi rad for the ECP 205a; 1e9 without one)")
    p.add_argument("--precision", choices=("double", "float"), default=None, help="C type (default double)")
    p.add_argument("--name", default=None, help="C identifier prefix (default eadrc_ctrl)")
    p.add_argument("--out", default=None, help="output directory (default .)")
    p.add_argument("--config", default=None, metavar="FILE.toml", help="read the values above from a TOML file")
    p.add_argument("--allow-unstable", action="store_true",
                   help="write the code even when the sampled loop with the nominal plant is unstable, or cannot be "
                        "checked (an frd plant has no model)")
    p.add_argument("--adaptive", action="store_true", default=None,
                   help="the frequency-adaptive RESO step (online wr estimate; settings: the flags below or an "
                        "[adaptive] table)")
    adaptive.add_flags(p)
    # design flags default to None here so that a config file can supply them
    p.set_defaults(func=run, observer=None, wc=None, wo=None)


CHOICES = {"observer": ("reso", "gpio"), "method": ("zoh", "euler"), "law": ("francis", "naive"),
           "precision": ("double", "float")}
"""Keys whose value is one of a few words."""


def _config(path: str) -> tuple[dict, dict]:
    """The values of a TOML file, checked for type (numbers within the limits); and each key's name there."""
    from eadrc.inputs import read_toml

    data = read_toml("--config", path)
    data["__adaptive__"] = adaptive.split_table(data)
    flat = {k: v for k, v in data.items() if k not in ("design", "codegen", "__adaptive__")}
    where = {k: k for k in flat}
    for table, allowed in (("design", ("plant", "observer", "wc", "wo", "wr", "b0")), ("codegen", tuple(DEFAULTS))):
        sub = data.get(table, {})
        if not isinstance(sub, dict):
            raise CliError(f"--config: {table} must be a table, got {sub!r}")
        for key, v in sub.items():
            if key not in allowed:
                raise CliError(f"--config: unknown key {table}.{key!r} (allowed: {', '.join(allowed)})")
            if key in flat:
                raise CliError(f"--config: {key!r} is given twice (top level and [{table}])")
            flat[key] = v
            where[key] = f"{table}.{key}"
    table = data["__adaptive__"]
    data = flat
    for key in data:
        if key not in DEFAULTS:
            raise CliError(f"--config: unknown key {key!r} (allowed: {', '.join(DEFAULTS)})")
    out = {}
    for key, v in data.items():
        name = f"--config: {where[key]}"
        if key == "adaptive" and not isinstance(v, bool):
            raise CliError(f"{name} must be true or false, got {v!r}")
        if key in ("wc", "wo", "b0", "wr"):
            v = toml_design_text(name, v, key)
        elif key in ("ts", "umax", "umin", "e_max"):
            v = toml_number(name, v, key if key in ("ts", "e_max") else "command")
        elif key in CHOICES or key in ("name", "out", "plant"):
            if not isinstance(v, str):
                raise CliError(f"{name} must be a string, got {v!r}")
            if key in CHOICES and v not in CHOICES[key]:
                raise CliError(f"{name} must be one of {', '.join(CHOICES[key])}, got {v!r}")
        if key == "plant" and v.endswith(".toml") and not Path(v).is_absolute():
            v = str(Path(path).parent / v)  # a plant file named in the config: relative to the config file
        out[key] = v
    out["__adaptive__"] = table
    return out, where


def _settings(args: argparse.Namespace) -> tuple[dict, dict]:
    """The merged settings and, for each, the name an error shows (``--ts`` or ``--config: codegen.ts``)."""
    cfg, where = _config(args.config) if args.config else ({}, {})
    values, names = {}, {}
    for k, d in DEFAULTS.items():
        flag = getattr(args, k, None)
        if flag is not None:
            values[k], names[k] = flag, "--" + k.replace("_", "-")
        else:
            values[k] = cfg.get(k, d)
            names[k] = f"--config: {where[k]}" if k in cfg else "--" + k.replace("_", "-")
    values["__adaptive__"] = cfg.get("__adaptive__", {})
    return values, names


def unchecked_note(plant) -> str:
    """The words for a plant whose sampled loop cannot be checked (a measured response has no model)."""
    return (f"the sampled loop's stability is not checked: plant kind {plant.kind!r} is a measured response without "
            "a model (eadrc margins checks that loop by the Nyquist criterion)")


def run(args) -> int:
    """Emit and write the C files; returns the exit code."""
    from eadrc.codegen import emit

    s, names = _settings(args)
    for key in ("ts", "umax", "umin", "e_max"):
        if s[key] is not None:
            s[key] = parse_number(names[key], s[key], key if key in ("ts", "e_max") else "command")
    out_dir = Outputs.directory(names["out"], s["out"])
    if s["wr"] is not None:  # checked for GPIO too, which does not use it
        parse_float_list(names["wr"], s["wr"], key="frequency")
    ns = argparse.Namespace(**{k: s[k] for k in ("plant", "observer", "wc", "wo", "wr", "b0")})
    design = designs_from_args(ns, names=names, plant=plant_from_args(ns, names["plant"]))
    dd = DiscreteDesign.from_design(design, ts=s["ts"], method=s["method"], law=s["law"], u_min=s["umin"],
                                    u_max=s["umax"], e_max=s["e_max"])
    unstable = unstable_note(dd) if design.plant.has_model else unchecked_note(design.plant)
    if unstable is not None and not args.allow_unstable:
        raise CliError(f"{unstable}; --allow-unstable writes it anyway")
    lim = design.plant.input_limit
    beyond = None
    if lim is not None and max(abs(dd.u_min), abs(dd.u_max)) > lim:
        beyond = (f"the command limits [{dd.u_min:g}, {dd.u_max:g}] {design.plant.input_unit} exceed the plant's "
                  f"input_limit {lim:g} {design.plant.input_unit}")
    notes = [n for n in (slow_observer_note(design), unstable and f"{unstable}; written because of --allow-unstable",
                         beyond) if n]  # one warning line, every reason, once nothing can fail any more
    command = codegen_command_line(dd, s["name"], s["precision"], out_dir=s["out"], plant_file=s["plant"])
    if s["adaptive"]:
        if s["method"] != "zoh" or s["law"] not in (None, "francis"):
            raise CliError("--adaptive needs the zoh current observer with the francis law (--method, --law)")
        files = adaptive.codegen_files(design, dd, s, names, s["__adaptive__"], args, command)
    else:
        given = [adaptive.flag(k) for k in adaptive.KEYS if getattr(args, k) is not None] + [
            f"--config: adaptive.{k}" for k in s["__adaptive__"]]
        if given:
            raise CliError(f"{given[0]} needs --adaptive (or adaptive = true in [codegen])")
        files = emit(dd, name=s["name"], precision=s["precision"], command=command)
    Outputs.directory(names["out"], s["out"], names=tuple(files))
    with Outputs() as staged:
        for fname, text in files.items():
            staged.stage(out_dir / fname).write_text(text, encoding="utf-8", newline="\n")
    if notes:
        warn("; ".join(notes))
    for fname in files:
        print(Path(s["out"]) / fname)
    return 0
