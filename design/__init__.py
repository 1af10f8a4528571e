"""eadrc.design — plant, observer family, control law, numeric and discrete designs (symbolic first).

The stage's public objects::

    Chain, TfPlant,       plant kinds (package ``plants``, one module each): N-disc chains (Plant() is the
    ZpkPlant, SsPlant,    ECP 205a, module ``plants.ecp205a``), transfer functions, zeros/poles/gain, state
    FrdPlant              spaces, measured frequency responses (from_control, as_plant)
    ObserverStructure     the family (n, m, resonances); reso(), gpio(), eso()
    Design                frozen numeric design; .discretize(ts) -> DiscreteDesign
    step / step_program   the single discrete step definition (module ``program``)

The names below are loaded on first use (as in :mod:`eadrc.analysis`), so ``import eadrc.design`` costs
nothing: the numeric design and the command line never import SymPy (only the symbolic derivations of
:mod:`~eadrc.design.observer`, :mod:`~eadrc.design.controller` and :mod:`~eadrc.design.plants` do, when called).
"""

from __future__ import annotations

import importlib

from ._validate import InputError

_EXPORTS = {
    "controller": ("ControllerTF", "controller_tf_symbolic", "controller_state_space_symbolic", "theorem1_Hq"),
    "discrete": ("DiscreteDesign",),
    "numeric": ("PAPER_WR", "Design", "as_design"),
    "observer": ("ObserverStructure", "controller_gains", "eso", "gpio", "reso"),
    "plants": ("Modes", "PlantBase", "LinearPlant", "Chain", "TfPlant", "FrdPlant", "PlantDefaults",
               "from_control", "as_plant", "ZpkPlant", "SsPlant"),
    "plants.ecp205a": ("Plant",),
    "program": ("ControllerState", "StepOps", "initial_state", "reset", "step", "step_program"),
}
_WHERE = {name: mod for mod, names in _EXPORTS.items() for name in names}
_MODULES = ("controller", "discrete", "limits", "numeric", "observer", "plants", "program")


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    if name in _MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "InputError",
    "Plant",
    "PlantBase",
    "LinearPlant",
    "Chain",
    "TfPlant",
    "FrdPlant",
    "ZpkPlant",
    "SsPlant",
    "PlantDefaults",
    "from_control",
    "as_plant",
    "Modes",
    "ObserverStructure",
    "reso",
    "gpio",
    "eso",
    "controller_gains",
    "ControllerTF",
    "controller_tf_symbolic",
    "controller_state_space_symbolic",
    "theorem1_Hq",
    "Design",
    "as_design",
    "PAPER_WR",
    "DiscreteDesign",
    "ControllerState",
    "StepOps",
    "initial_state",
    "reset",
    "step",
    "step_program",
]
