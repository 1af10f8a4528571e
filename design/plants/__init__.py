"""Plant kinds: one class per kind, one module per kind, found by the ``[plant]`` table reader.

Every kind derives from :class:`PlantBase` (a kind with a linear model from :class:`LinearPlant`) and lives in its own
module here: :mod:`.chain` (``Chain``: N inertias on springs), :mod:`.tf` (``TfPlant``: num/den), :mod:`.zpk`
(``ZpkPlant``: zeros, poles, gain), :mod:`.ss` (``SsPlant``: A, B, C, D), :mod:`.frd` (``FrdPlant``: a measured
response). :func:`kinds` finds them (every public module's :class:`PlantBase` subclass that sets ``kind``), so a
new kind is one new module. :func:`from_table` reads a ``[plant]`` table through them, :func:`from_control` a
python-control object. :mod:`.ecp205a` holds the ECP 205a (``Plant()``, its numbers read from its plant file)
and the paper's symbolic model.

Examples
--------
>>> sorted(kinds())
['chain', 'frd', 'ss', 'tf', 'zpk']
>>> from_table({"kind": "tf", "num": [2.0], "den": [1.0, 3.0, 0.0]}).b
2.0
"""

from __future__ import annotations

import numpy as np

from .._validate import InputError
from ._table import DEFAULTS_KEYS, TUNE_DEFAULT_KEYS, defaults_from_table, from_table, kind_class, kinds
from .base import NO_DEFAULTS, LinearPlant, PlantBase, PlantDefaults
from .chain import Chain, Modes, chain_symbols, chain_transfer_function
from .frd import FrdPlant
from .tf import TfPlant

__all__ = ["PlantBase", "LinearPlant", "Chain", "TfPlant", "FrdPlant", "Modes", "PlantDefaults", "NO_DEFAULTS",
           "kinds", "kind_class", "DEFAULTS_KEYS", "TUNE_DEFAULT_KEYS", "from_table", "defaults_from_table",
           "from_control", "as_plant", "chain_symbols", "chain_transfer_function"]


def __getattr__(name: str):
    """A kind's class by its name (``ZpkPlant``, ``SsPlant``: every kind module's class, found by :func:`kinds`)."""
    for cls in kinds().values():
        if cls.__name__ == name:
            return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def from_control(sys, **extras) -> PlantBase:
    """A plant from a python-control ``TransferFunction``, ``StateSpace`` (SISO, continuous) or
    ``FrequencyResponseData``; ``extras`` are the other fields (``input_limit``, ``relative_degree`` of an FRD, …)."""
    import control

    if isinstance(sys, control.FrequencyResponseData):
        if sys.ninputs != 1 or sys.noutputs != 1:
            raise InputError("the frequency response must be SISO")
        if extras.get("relative_degree") is None:  # a measurement does not show it: asked for, never guessed
            raise InputError("a FrequencyResponseData plant needs its relative degree: pass plant=from_control(frd, "
                             "relative_degree=..., integrators=...) (eadrc.design.from_control)")
        resp = np.asarray(sys.frdata[0, 0, :], complex)
        return FrdPlant(w=tuple(np.asarray(sys.omega, float)), mag=tuple(np.abs(resp)),
                        phase_deg=tuple(np.rad2deg(np.unwrap(np.angle(resp)))), **extras)
    if isinstance(sys, (control.TransferFunction, control.StateSpace)):
        if sys.ninputs != 1 or sys.noutputs != 1:
            raise InputError("the plant must be SISO (one input, one measured output)")
        if not sys.isctime(strict=True):
            raise InputError("the plant must be a continuous-time system (dt = 0)")
        tf = control.tf(sys) if isinstance(sys, control.StateSpace) else sys
        num = np.atleast_1d(np.asarray(tf.num[0][0], float))
        den = np.atleast_1d(np.asarray(tf.den[0][0], float))
        num[np.abs(num) < 1e-12 * np.max(np.abs(num))] = 0.0
        return TfPlant(num=tuple(num), den=tuple(den), **extras)
    names = ", ".join(c.__name__ for c in kinds().values())
    raise InputError(f"plant must be a plant description ({names}) or a python-control TransferFunction, StateSpace "
                     f"or FrequencyResponseData, got {type(sys).__name__}")


def as_plant(plant) -> PlantBase:
    """``plant`` itself when it is a plant description, else :func:`from_control` of it."""
    return plant if isinstance(plant, PlantBase) else from_control(plant)
