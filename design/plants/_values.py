"""The values every plant kind shares: the :class:`PlantDefaults` of a plant file, the common ``[plant]`` keys and
the validators of the kinds' numbers (no plant class here: the table reader and the kinds both import it)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .._validate import InputError, finite, nonnegative, positive
from ..limits import check

__all__ = ["COMMON_KEYS", "UNIT_KEYS", "PlantDefaults", "NO_DEFAULTS", "floats", "coefficient", "positive_coefficient",
           "physical", "nonnegative_coefficient", "unit", "trim", "with_parameters"]

COMMON_KEYS = ("input_limit", "encoder_counts", "noise_std", "measuring_range")
"""The ``[plant]`` keys of every kind (limit, quantisation, noise, plausibility bound)."""
UNIT_KEYS = ("input_unit", "output_unit")
"""The unit keys of a kind whose units are the user's."""


@dataclass(frozen=True)
class PlantDefaults:
    """What a plant's description says about the designs and experiments made for it (all optional).

    A built-in plant file carries these in its ``[defaults]`` table; for a plant without them every value the
    commands need is required or follows the plant by a documented rule, never an ECP 205a number.

    Attributes
    ----------
    wc, wo : float or None
        Start design bandwidths [rad/s].
    wr : tuple of float or None
        Identified resonant frequencies [rad/s] (the RESO's ω̂_r).
    reference_amplitude : float or None
        Amplitude of the experiments' sinusoidal reference, in the output's unit.
    reference_hz : float or None
        Its frequency [Hz] (None: ω_r/2π of the design).
    load : float or None
        The experiments' load step (Exp3: on every disc in turn), in the input's unit.
    tune : tuple of (str, object) pairs
        Defaults of the tuner's fields (``wo_range``, ``w_d``, ``noise_corner``, …) for this plant.
    design_label : str or None
        What the start design of these defaults is called in reports and figures (the ECP 205a: "hand tuning
        (paper)"); None: it is just the "start design".
    """

    wc: float | None = None
    wo: float | None = None
    wr: tuple[float, ...] | None = None
    reference_amplitude: float | None = None
    reference_hz: float | None = None
    load: float | None = None
    tune: tuple[tuple[str, object], ...] = ()
    design_label: str | None = None

    def tune_value(self, key: str, fallback: object = None) -> object:
        """The tuner default ``key`` of this plant, else ``fallback``."""
        return dict(self.tune).get(key, fallback)


NO_DEFAULTS = PlantDefaults()


# -- validators shared by the kinds ---------------------------------------------------------------------------
def floats(name: str, values, n: int | None, check_value) -> tuple[float, ...]:
    """``values`` as a tuple of checked floats (``n`` of them when given)."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise InputError(f"{name} must be a list of numbers, got {values!r}")
    vals = tuple(values)
    if n is not None and len(vals) != n:
        raise InputError(f"{name} must have {n} values, got {len(vals)}")
    return tuple(check_value(f"{name}[{i + 1}]", v) for i, v in enumerate(vals))


def coefficient(name: str, v) -> float:
    """A finite number within ``LIMITS["plant_coefficient"]``."""
    return float(check("plant_coefficient", finite(name, v) if not isinstance(v, bool) else v, name))


def positive_coefficient(name: str, v) -> float:
    """A positive :func:`coefficient`."""
    return coefficient(name, positive(name, v) if not isinstance(v, bool) else v)


def physical(name: str, v) -> float:
    """A positive physical parameter within ``LIMITS["plant_parameter"]`` (inertia, stiffness, limit)."""
    return float(check("plant_parameter", positive(name, v) if not isinstance(v, bool) else v, name))


def nonnegative_coefficient(name: str, v) -> float:
    """A nonnegative :func:`coefficient`."""
    return coefficient(name, nonnegative(name, v) if not isinstance(v, bool) else v)


def unit(name: str, v: str) -> str:
    """A short unit name (1-16 printable characters, no ``*/``: it goes into C comments)."""
    if not isinstance(v, str) or not v or len(v) > 16 or not v.isprintable() or "*/" in v:
        raise InputError(f"{name} must be a short unit name (1-16 printable characters), got {v!r}")
    return v


def trim(c: np.ndarray) -> np.ndarray:
    """Polynomial coefficients without leading exact zeros (at least one entry)."""
    nz = np.flatnonzero(c != 0.0)
    return c[nz[0]:] if nz.size else c[-1:]


def with_parameters(plant, values: Mapping[str, float], fields: Sequence[str]):
    """``plant`` with the entries ``"field[i]"`` (1-based) of ``values`` replaced (validated again)."""
    lists = {f: list(getattr(plant, f)) for f in fields}
    for key, v in values.items():
        name, _, rest = str(key).partition("[")
        if name not in lists or not rest.endswith("]") or not rest[:-1].isdigit():
            raise InputError(f"unknown parameter {key!r} of a {plant.kind} plant (allowed: "
                             f"{', '.join(f + '[i]' for f in fields)})")
        i = int(rest[:-1])
        if not 1 <= i <= len(lists[name]):
            raise InputError(f"parameter {key!r}: index out of range, {name} has {len(lists[name])} values "
                             f"(1-based)")
        lists[name][i - 1] = v
    return dataclasses.replace(plant, **{f: tuple(v) for f, v in lists.items()})
