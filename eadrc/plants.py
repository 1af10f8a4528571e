"""Plant files: the built-in plants by name and the user's ``[plant]`` tables (file I/O of the plant input).

A plant file is TOML with a ``[plant]`` table (:data:`eadrc.design.plants.TABLE_KEYS`) and an optional
``[defaults]`` table (:data:`eadrc.design.plants.DEFAULTS_KEYS`). ``--plant`` takes a built-in name
(:func:`builtin_names`) or the path of such a file; the ``tune`` command also reads ``[plant]`` inside its own
TOML file. A kind whose ``file`` names measured data (``frd``) has its CSV file (header exactly
``w,mag,phase_deg``) read relative to the TOML.

Examples
--------
>>> p = load_plant("ecp205a")
>>> p.kind, p.n_discs, p.input_limit
('chain', 3, 2.0)
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from pathlib import Path

from .design import InputError
from .design.limits import LIMITS
from .design.plants import PlantBase, defaults_from_table, from_table, kind_class
from .design.plants._builtin import BUILTIN_FILES, builtin_names, builtin_plant, builtin_text
from .inputs import open_input, read_toml

__all__ = ["DEFAULT_PLANT", "builtin_names", "builtin_description", "load_plant", "plant_from_document",
           "read_frd_csv"]

DEFAULT_PLANT = "ecp205a"
"""The plant of every command when ``--plant`` is not given."""


def builtin_description(name: str) -> str:
    """The first comment line of a built-in plant file (what it is and where its numbers come from)."""
    text = builtin_text(name)
    return next((ln.lstrip("# ").strip() for ln in text.splitlines() if ln.startswith("#")), name)


def load_plant(spec: str | Path, name: str = "--plant") -> PlantBase:
    """The plant ``spec`` names: a built-in name or the path of a plant TOML file.

    Raises
    ------
    InputError
        An unknown name, a file that is not TOML, a missing or bad ``[plant]`` table (one line naming ``name``).
    OSError
        A file that cannot be read.
    """
    spec_s = str(spec)
    if spec_s in BUILTIN_FILES and spec_s in builtin_names():
        return builtin_plant(spec_s)
    path = Path(spec_s)
    if path.suffix != ".toml":
        raise InputError(f"{name} must be a built-in plant ({', '.join(builtin_names())}) or a .toml plant file, "
                         f"got {spec_s!r}")
    return _load_file(path, name)


def _load_file(path: Path, name: str) -> PlantBase:
    doc = read_toml(name, path)
    extra = [k for k in doc if k not in ("plant", "defaults")]
    if extra:
        raise InputError(f"{name}: {path.name}: unknown table {extra[0]!r} (a plant file has [plant] and "
                         "optionally [defaults])")
    if "plant" not in doc:
        raise InputError(f"{name}: {path.name} has no [plant] table")
    return plant_from_document(doc, path.parent, where="[plant]")


def plant_from_document(doc: Mapping, folder: Path, where: str = "[plant]") -> PlantBase:
    """The plant of a TOML document's ``[plant]`` (and ``[defaults]``) tables; an frd table's ``file`` is read
    relative to ``folder``."""
    table = doc["plant"]
    if not isinstance(table, Mapping):
        raise InputError(f"{where} must be a table, got {table!r}")
    defaults = defaults_from_table(doc.get("defaults"))
    response = None
    if kind_class(table.get("kind"), where).DATA_FILE:
        file = table.get("file")
        if not isinstance(file, str) or not file:
            raise InputError(f"{where} file must be the path of a CSV file (w,mag,phase_deg), got {file!r}")
        response = read_frd_csv(folder / file, f"{where} file")
    return from_table(table, response=response, defaults=defaults, where=where)


def read_frd_csv(path: Path, name: str = "file") -> tuple[list[float], list[float], list[float]]:
    """``w`` [rad/s], ``mag`` (absolute) and ``phase_deg`` [deg] columns of a measured response CSV.

    The header must be exactly ``w,mag,phase_deg``; every row three finite numbers; at most
    ``LIMITS["frd_points"]`` rows.
    """
    hi = int(LIMITS["frd_points"].hi)
    cols: tuple[list[float], list[float], list[float]] = ([], [], [])
    csv.field_size_limit(1 << 16)
    with open_input(name, path, "r", newline="", encoding="utf-8") as f:
        rows = csv.reader(f)
        try:
            header = next(rows, None)
            if header is None or [h.strip() for h in header] != ["w", "mag", "phase_deg"]:
                raise InputError(f"{name}: {path.name}: the header must be exactly w,mag,phase_deg, got "
                                 f"{','.join(header or [])!r}")
            for i, row in enumerate(rows, start=2):
                if not row:
                    continue
                if len(cols[0]) >= hi:
                    raise InputError(f"{name}: {path.name} has more than {hi} rows")
                if len(row) != 3:
                    raise InputError(f"{name}: {path.name} line {i}: expected 3 values, got {len(row)}")
                for col, head, text in zip(cols, ("w", "mag", "phase_deg"), row, strict=True):
                    try:
                        v = float(text)
                    except ValueError:
                        raise InputError(f"{name}: {path.name} line {i}, column {head!r}: {text!r} is not a "
                                         "number") from None
                    if not math.isfinite(v):
                        raise InputError(f"{name}: {path.name} line {i}, column {head!r}: {text!r} is not finite")
                    col.append(v)
        except csv.Error as exc:
            raise InputError(f"{name}: {path.name}: {exc}") from None
        except UnicodeDecodeError:
            raise InputError(f"{name}: {path.name} is not a UTF-8 text file") from None
    return cols
