"""The plant descriptions' former module: every name now lives in :mod:`eadrc.design.plants` (kinds) and
:mod:`eadrc.design.plants.ecp205a` (the ECP 205a and the paper's symbolic model); re-exported here until the
modules still importing ``design.plant`` (analysis.frequency, analysis.tuning.spec, notebook 01) import them
from there."""

from __future__ import annotations

from . import plants as _plants
from .plants import (
    NO_DEFAULTS,
    Chain,
    FrdPlant,
    LinearPlant,
    Modes,
    PlantBase,
    PlantDefaults,
    TfPlant,
    as_plant,
    chain_symbols,
    chain_transfer_function,
    defaults_from_table,
    from_control,
    from_table,
)
from .plants import ecp205a as _ecp205a
from .plants.ecp205a import (
    Plant,
    _appendix_a,
    appendix_a_coefficients,
    reduced_disturbance,
    symbolic_matrices,
    symbolic_transfer_functions,
)

__all__ = ["Plant", "PlantBase", "LinearPlant", "Chain", "TfPlant", "FrdPlant", "PlantDefaults", "NO_DEFAULTS",
           "from_table", "defaults_from_table", "from_control", "as_plant", "chain_symbols", "chain_transfer_function",
           "Modes", "symbolic_matrices", "symbolic_transfer_functions", "appendix_a_coefficients",
           "reduced_disturbance", "_appendix_a"]


def __getattr__(name: str):
    """The ECP 205a module's lazy names (``ECP205A_DEFAULTS``, ``SYMBOLS``, the symbols) and the kinds' classes."""
    try:
        return getattr(_ecp205a, name)
    except AttributeError:
        return getattr(_plants, name)
