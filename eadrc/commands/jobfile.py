"""The parts of a job's TOML file read with the flags that override them: the plant (``eadrc tune``, ``eadrc
robust``), the start design and the scenario tuning's spread (``eadrc tune``).

Each reader raises :class:`~eadrc.cli.CliError` with one line naming the flag or the key (``design.wc``,
``--scenarios``) the bad value came from.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from eadrc.cli import CliError

if TYPE_CHECKING:
    from eadrc.design import Design
    from eadrc.design.uncertainty import Uncertainty

__all__ = ["plant_of", "start_design", "scenario_uncertainty"]


def plant_of(args, data: dict):
    """The plant of a job file and its flags: the file's ``[plant]`` table or ``--plant`` (not both), else the ECP
    205a."""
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


def start_design(des: dict, kw: dict, names: dict[str, str], plant, args=None) -> Design:
    """The [design] section, overridden by the design flags of ``args`` (``--observer --wc --wo --wr --b0``), as
    the start design on ``plant`` (GPIO: the default free parameters ``kw["free"]`` are wo alone); a value the plant
    has no default for is required. Errors name the flag or the key the value came from."""
    from eadrc.cli import designs_from_args, toml_design_text

    flag = {k: getattr(args, k, None) for k in ("observer", "wc", "wo", "wr", "b0")}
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


def scenario_uncertainty(data: dict, plant, counts: dict, names: dict[str, str]) -> Uncertainty | None:
    """The ``[uncertainty]`` table when scenarios are asked for (``counts["scenarios"]``; None: plain tuning, with a
    note when the table is there); a scenario count or ``check_samples`` without the table is an error naming it."""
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
