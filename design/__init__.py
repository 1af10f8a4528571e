"""eadrc.design — plant, observer family, control law, numeric and discrete designs (symbolic first).

The stage's public objects::

    Plant                 ECP 205a parameters, linear model, TFs, modes
    ObserverStructure     the family (n, m, resonances); reso(), gpio(), eso()
    Design                frozen numeric design; .discretize(ts) -> DiscreteDesign
    step / step_program   the single discrete step definition (module ``program``)
"""

from . import controller, numeric, observer
from ._validate import InputError
from .controller import ControllerTF, controller_state_space_symbolic, controller_tf_symbolic, theorem1_Hq
from .discrete import DiscreteDesign
from .numeric import PAPER_WR, Design, as_design
from .observer import ObserverStructure, controller_gains, eso, gpio, reso
from .plant import Modes, Plant
from .program import ControllerState, StepOps, initial_state, reset, step, step_program


def clear_derivation_caches() -> None:
    """Forget the derivations cached per observer structure (symbolic matrices, cofactors, gains, controller
    transfer function, compiled numeric functions): the next use derives them again (benchmarks of cold runs)."""
    for f in (observer._matrices, observer._cofactors, observer._gains_in_alpha, controller.controller_tf_symbolic,
              numeric._numeric_functions):
        f.cache_clear()


__all__ = [
    "InputError",
    "Plant",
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
    "clear_derivation_caches",
]
