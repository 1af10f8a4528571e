"""The built-in plant files (``eadrc/plantfiles/*.toml``, package data): read once, by name."""

from __future__ import annotations

import tomllib
from importlib import resources
from typing import TYPE_CHECKING

from ...caching import cached
from ._table import defaults_from_table, from_table

if TYPE_CHECKING:
    from .base import PlantBase

__all__ = ["BUILTIN_FILES", "builtin_names", "builtin_text", "builtin_plant", "builtin_name"]

BUILTIN_FILES = {"ecp205a": "ecp205a.toml", "two-mass": "two_mass.toml", "buck-dc-motor": "buck_dc_motor.toml"}
"""The built-in plants: name → file in the package's ``plantfiles`` folder."""


def _file(name: str):
    return resources.files("eadrc") / "plantfiles" / BUILTIN_FILES[name]


def builtin_names() -> tuple[str, ...]:
    """The built-in names whose files are installed."""
    return tuple(n for n in BUILTIN_FILES if _file(n).is_file())


def builtin_text(name: str) -> str:
    """The text of the built-in plant file ``name``."""
    return _file(name).read_text(encoding="utf-8")


@cached(maxsize=len(BUILTIN_FILES))
def builtin_plant(name: str) -> PlantBase:
    """The plant of the built-in file ``name`` (its ``[plant]`` and ``[defaults]`` tables)."""
    doc = tomllib.loads(builtin_text(name))
    return from_table(doc["plant"], defaults=defaults_from_table(doc.get("defaults")), where="[plant]")


def builtin_name(plant: PlantBase) -> str | None:
    """The built-in name of ``plant`` when its linear model is one of them (equal in every field once the physical
    effects are removed: ``Plant()`` is the ``ecp205a`` file without its assumed friction and limits), else None."""
    lin = plant.linear()
    return next((n for n in builtin_names() if builtin_plant(n) == plant or builtin_plant(n).linear() == lin), None)
