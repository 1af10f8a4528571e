"""The ``[plant]`` and ``[defaults]`` tables: the kinds found by module (:func:`kinds`), their reader."""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ...caching import cached
from .._validate import InputError, finite
from ..limits import check
from ._values import NO_DEFAULTS, PlantDefaults, coefficient, floats, physical, positive_coefficient

if TYPE_CHECKING:
    from .base import PlantBase

__all__ = ["kinds", "kind_class", "DEFAULTS_KEYS", "TUNE_DEFAULT_KEYS", "defaults_from_table", "from_table"]

_PACKAGE = __name__.rpartition(".")[0]


@cached(maxsize=1)
def kinds() -> dict[str, type[PlantBase]]:
    """Every plant kind: ``kind`` string → class, from the public modules of this package (sorted by name)."""
    out: dict[str, type[PlantBase]] = {}
    for info in sorted(pkgutil.iter_modules([str(Path(__file__).parent)]), key=lambda m: m.name):
        if info.name.startswith("_") or info.name == "base":
            continue
        module = importlib.import_module(f"{_PACKAGE}.{info.name}")
        for obj in vars(module).values():
            if isinstance(obj, type) and obj.__module__ == module.__name__ and "kind" in vars(obj):
                out[obj.kind] = obj
    return out


def kind_class(kind: object, where: str = "[plant]") -> type[PlantBase]:
    """The class of the plant kind ``kind`` (:func:`kinds`); an unknown kind is refused naming them all."""
    known = kinds()
    if not isinstance(kind, str) or kind not in known:
        raise InputError(f"{where} kind must be one of {', '.join(known)}, got {kind!r}")
    return known[kind]


DEFAULTS_KEYS = ("wc", "wo", "wr", "reference_amplitude", "reference_hz", "load", "tune", "design_label")
"""The keys of a plant file's optional ``[defaults]`` table (``tune`` is a table of tuner fields)."""
TUNE_DEFAULT_KEYS = ("wo_range", "wr_range", "wc_range", "b0_range", "w_ref", "w_d", "w_lf", "noise_corner",
                     "max_noise_rms", "max_noise_gain_db", "min_decay")
"""The tuner fields a plant file's ``[defaults.tune]`` may give (their ranges are the tuner's: :class:`TuneSpec`
checks the values again)."""


def _reject_unknown(table: Mapping, allowed: Sequence[str], where: str) -> None:
    for key in table:
        if key not in allowed:
            raise InputError(f"{where}: unknown key {key!r} (allowed: {', '.join(allowed)})")


def _label(name: str, v: object) -> str:
    if not isinstance(v, str) or not v or len(v) > 40 or not v.isprintable() or "*/" in v:
        raise InputError(f"{name} must be a short name (1-40 printable characters), got {v!r}")
    return v


def defaults_from_table(table: Mapping | None, where: str = "[defaults]") -> PlantDefaults:
    """A :class:`PlantDefaults` from a plant file's ``[defaults]`` table (None: no defaults)."""
    if table is None:
        return NO_DEFAULTS
    if not isinstance(table, Mapping):
        raise InputError(f"{where} must be a table, got {table!r}")
    _reject_unknown(table, DEFAULTS_KEYS, where)
    out: dict = {}
    for key in ("wc", "wo"):
        if key in table:
            out[key] = float(check("frequency", table[key], f"{where} {key}"))
    if "reference_hz" in table:
        out["reference_hz"] = float(check("fs", table["reference_hz"], f"{where} reference_hz"))
    if "wr" in table:
        wr = table["wr"]
        wr = [wr] if isinstance(wr, (int, float)) and not isinstance(wr, bool) else wr
        out["wr"] = tuple(float(check("frequency", v, f"{where} wr[{i + 1}]"))
                          for i, v in enumerate(floats(f"{where} wr", wr, None, finite)))
    for key in ("reference_amplitude", "load"):
        if key in table:
            out[key] = physical(f"{where} {key}", table[key])
    if "design_label" in table:
        out["design_label"] = _label(f"{where} design_label", table["design_label"])
    if "tune" in table:
        tune = table["tune"]
        if not isinstance(tune, Mapping):
            raise InputError(f"{where} tune must be a table of tuner fields, got {tune!r}")
        _reject_unknown(tune, TUNE_DEFAULT_KEYS, f"{where}.tune")
        items = []
        for k, v in tune.items():
            if k.endswith("_range"):
                vals = floats(f"{where}.tune {k}", v, 2, positive_coefficient)
                if not vals[0] < vals[1]:
                    raise InputError(f"{where}.tune {k} must be two numbers [lo, hi] with 0 < lo < hi, got {v!r}")
                items.append((k, vals))
            else:
                items.append((k, coefficient(f"{where}.tune {k}", v)))
        out["tune"] = tuple(items)
    return PlantDefaults(**out)


def from_table(table: Mapping, *, response: tuple | None = None, defaults: PlantDefaults = NO_DEFAULTS,
               where: str = "[plant]") -> PlantBase:
    """The plant a ``[plant]`` table describes (its kind's ``TABLE_KEYS``; SI units; unknown keys refused by name).

    Parameters
    ----------
    table : mapping
        The table (from TOML or a dict).
    response : tuple (w, mag, phase_deg) or None
        The measured response of a kind whose ``file`` names data (``DATA_FILE``: the caller reads it;
        :mod:`eadrc.plants`).
    defaults : PlantDefaults
        The plant file's ``[defaults]``.
    where : str
        How errors name the table.
    """
    if not isinstance(table, Mapping):
        raise InputError(f"{where} must be a table, got {table!r}")
    kind = table.get("kind")
    cls = kind_class(kind, where)
    _reject_unknown(table, ("kind", *cls.TABLE_KEYS), f"{where} (kind {kind!r})")
    for key in cls.REQUIRED:
        if key not in table:
            raise InputError(f"{where} (kind {kind!r}) needs the key {key!r}")
    args = {k: tuple(v) if isinstance(v, list) else v for k, v in table.items() if k not in ("kind", "file")}
    try:
        return cls.from_table(args, defaults=defaults, response=response, source=str(table.get("file", "")))
    except InputError as exc:
        raise InputError(f"{where} {exc}") from None
