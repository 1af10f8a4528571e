"""Settings of the frequency-adaptive RESO (:class:`AdaptiveSettings`, the ``[adaptive]`` table, with the allowed
range of each) and the back-end operations of its step (:class:`AdaptiveOps`: those of the fixed step plus a
clamp); see :mod:`eadrc.design.adaptive`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validate import InputError, finite
from .program import FLOAT_OPS, StepOps

__all__ = ["AdaptiveSettings", "DEFAULT_SETTINGS", "SETTING_RANGES", "AdaptiveOps", "ADAPTIVE_FLOAT_OPS"]


@dataclass(frozen=True)
class _Range:
    lo: float
    hi: float
    unit: str
    integer: bool = False

    def text(self) -> str:
        return f"in (0, {self.hi:g}] {self.unit}" if self.lo == 0 else f"in [{self.lo:g}, {self.hi:g}] {self.unit}"


SETTING_RANGES = {
    "wr_min": _Range(0.0, 1e6, "rad/s"),
    "wr_max": _Range(0.0, 1e6, "rad/s"),
    "rate": _Range(0.0, 1e6, "rad/s^2"),
    "freeze_amplitude": _Range(0.0, 1e9, "rad/s^2"),
    "update_period": _Range(1, 1000, "samples", integer=True),
    "gain": _Range(0.0, 1e3, "1/s"),
}
"""Allowed range of every ``[adaptive]`` setting (lower bounds are exclusive for the reals)."""


@dataclass(frozen=True)
class AdaptiveSettings:
    """The estimator's settings (the ``[adaptive]`` TOML table and the flags of the same names).

    Parameters
    ----------
    wr_min, wr_max : float
        Range ω̂_r is clamped to [rad/s]; 0 < wr_min < wr_max. Default 2π·1.2 and 2π·4 (the ECP 205a's
        2.44 Hz with room on both sides; its frozen loop is stable over it).
    rate : float
        Largest |dω̂_r/dt| [rad/s²] (rate limit). Default 20.
    freeze_amplitude : float
        Amplitude of F̂'s oscillating part [rad/s², the unit of F̂] below which ω̂_r is frozen. Default 5
        (the 2.44 Hz, 0.5 rad reference gives ~100; the sensor noise in F̂ is ~1).
    update_period : int
        Samples per estimator update and rescheduling (decimation), 1 … 1000. Default 10 (100 Hz at 1 kHz).
    gain : float
        FLL gain γ [1/s]: the frequency error decays like exp(−γ·t/…) (first order after the normalisation);
        default 2 (settles a 2.44 → 1.8 Hz step within 2 % in about 1 s). At most 0.2/(update_period·Ts).
    """

    wr_min: float = 2.0 * math.pi * 1.2
    wr_max: float = 2.0 * math.pi * 4.0
    rate: float = 20.0
    freeze_amplitude: float = 5.0
    update_period: int = 10
    gain: float = 2.0

    def __post_init__(self) -> None:
        for key, rng in SETTING_RANGES.items():
            v = getattr(self, key)
            if rng.integer:
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not rng.lo <= v <= rng.hi:
                    raise InputError(f"{key} must be an integer {rng.text()}, got {v!r}")
                object.__setattr__(self, key, int(v))
            else:
                x = finite(key, v)
                if not rng.lo < x <= rng.hi:
                    raise InputError(f"{key} must be {rng.text()}, got {v!r}")
                object.__setattr__(self, key, x)
        if not self.wr_min < self.wr_max:
            raise InputError(f"wr_min must be < wr_max, got wr_min={self.wr_min!r}, wr_max={self.wr_max!r} rad/s")

    def to_dict(self) -> dict[str, float | int]:
        """Plain data (JSON)."""
        return {k: getattr(self, k) for k in SETTING_RANGES}


DEFAULT_SETTINGS = AdaptiveSettings()


# -- back-end operations -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class AdaptiveOps:
    """:class:`~eadrc.design.program.StepOps` plus the clamp the estimator needs.

    Attributes
    ----------
    step : StepOps
        The operations of the fixed step.
    clamp : callable ``(name, value, lo, hi) -> value``
        ``min(max(value, lo), hi)`` with constant limits (an infinite side is left out); a NaN stays NaN (the C
        ternaries and Python's ``min``/``max`` agree there).
    """

    step: StepOps
    clamp: Callable[[str, Any, float, float], Any]


def _clamp_float(_name: str, v, lo: float, hi: float):
    if not math.isinf(lo):
        v = max(v, lo)
    if not math.isinf(hi):
        v = min(v, hi)
    return v


ADAPTIVE_FLOAT_OPS = AdaptiveOps(step=FLOAT_OPS, clamp=_clamp_float)
"""The operations on Python floats (and on NumPy float32 scalars, with float32 limits)."""
