"""A measured frequency response of the drive, a sine sweep (``kind = "frd"``): margins and the frequency-domain
constraints only, no model."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._validate import InputError, integer_at_least
from ..limits import check
from .base import (
    COMMON_KEYS,
    NO_DEFAULTS,
    UNIT_KEYS,
    PlantBase,
    PlantDefaults,
    coefficient,
    floats,
    positive_coefficient,
)

__all__ = ["FrdPlant"]


@dataclass(frozen=True)
class FrdPlant(PlantBase):
    """A measured frequency response of the drive (sine sweep); ``kind = "frd"``. No model: margins and the
    frequency-domain constraints only.

    Parameters
    ----------
    w : sequence of float
        Frequencies [rad/s], strictly increasing, > 0 (8 … 100000 points).
    mag : sequence of float
        |G(jω)| (absolute, in output unit per input unit), > 0.
    phase_deg : sequence of float
        arg G(jω) [deg], wrapped or not (unwrapped on construction).
    relative_degree : int
        The plant's relative degree (the observer's plant order n), >= 1; required.
    integrators : int
        Open-loop plant poles at s = 0 (for the Nyquist count), >= 0.
    unstable_poles : int
        Open-loop plant poles in the right half plane, >= 0.
    input_limit, encoder_counts, noise_std, measuring_range, input_unit, output_unit, defaults : see :class:`TfPlant`
    source : str
        Where the response came from (the CSV file's name), for reports.
    """

    w: tuple[float, ...] = ()
    mag: tuple[float, ...] = ()
    phase_deg: tuple[float, ...] = ()
    relative_degree: int | None = None
    integrators: int = 0
    unstable_poles: int = 0
    input_limit: float | None = None
    encoder_counts: int | None = None
    noise_std: float = 0.0
    measuring_range: float | None = None
    input_unit: str = "N m"
    output_unit: str = "rad"
    defaults: PlantDefaults = NO_DEFAULTS
    source: str = ""

    kind: ClassVar[str] = "frd"
    TABLE_KEYS: ClassVar[tuple[str, ...]] = ("file", "relative_degree", "integrators", "unstable_poles", *COMMON_KEYS,
                                             *UNIT_KEYS)
    REQUIRED: ClassVar[tuple[str, ...]] = ("file", "relative_degree")
    DATA_FILE: ClassVar[bool] = True
    has_model: ClassVar[bool] = False

    @classmethod
    def from_table(cls, args: dict, *, defaults: PlantDefaults = NO_DEFAULTS, response: tuple | None = None,
                   source: str = "") -> FrdPlant:
        """The plant of a ``[plant]`` table whose ``file`` the reader has read into ``response`` (w, mag,
        phase_deg)."""
        if response is None:
            raise InputError("file: the measured response was not read")
        w, mag, ph = response
        return cls(w=tuple(w), mag=tuple(mag), phase_deg=tuple(ph), defaults=defaults, source=source, **args)

    def __post_init__(self) -> None:
        w = floats("w", self.w, None, positive_coefficient)
        check("frd_points", len(w), "the number of frequency-response points")
        mag = floats("mag", self.mag, len(w), positive_coefficient)
        ph = floats("phase_deg", self.phase_deg, len(w), coefficient)
        if any(b <= a for a, b in zip(w, w[1:], strict=False)):
            i = next(i for i in range(len(w) - 1) if w[i + 1] <= w[i])
            raise InputError(f"w must be strictly increasing, got w[{i + 1}] = {w[i]!r} and w[{i + 2}] = {w[i + 1]!r}")
        if self.relative_degree is None:
            raise InputError("relative_degree must be given for a measured response (the observer's plant order n: "
                             "a measurement does not show it)")
        for key in ("relative_degree", "integrators", "unstable_poles"):
            v = getattr(self, key)
            integer_at_least(key, v, 1 if key == "relative_degree" else 0)
        check("plant_order", self.relative_degree, "relative_degree")
        check("plant_order", max(self.integrators, 1), "integrators")
        check("plant_states", max(self.unstable_poles, 1), "unstable_poles")
        unwrapped = np.rad2deg(np.unwrap(np.deg2rad(np.array(ph))))
        object.__setattr__(self, "w", w)
        object.__setattr__(self, "mag", mag)
        object.__setattr__(self, "phase_deg", tuple(float(v) for v in unwrapped))
        self._check_units()
        self._check_common()

    @property
    def b(self) -> None:
        """A measurement has no model: b0 must be given."""
        return None

    def table(self) -> dict:
        """The ``[plant]`` table that describes this plant (``file`` names the source)."""
        out: dict = {"kind": "frd", "file": self.source, "relative_degree": self.relative_degree,
                     "integrators": self.integrators, "unstable_poles": self.unstable_poles}
        out.update(self._common_table())
        out.update(input_unit=self.input_unit, output_unit=self.output_unit)
        return out

    def description(self) -> list[list[str]]:
        """The C header's plant lines: the measurement's source, band and declared pole counts."""
        w = self.w
        return [[f"frd: measured response {self.source or '(no file)'!s}", f"{len(w)} points in [{w[0]!r}, {w[-1]!r}] "
                 "rad/s", f"relative degree {self.relative_degree}", f"integrators {self.integrators}",
                 f"unstable poles {self.unstable_poles}, {self.input_unit} to {self.output_unit} (no model)"]]

    def summary(self) -> str:
        """One line: the measurement's source, band, relative degree and declared pole counts."""
        return (f"frd {self.source or '(measured response)'}: {len(self.w)} points in {self.w[0]:.4g}.."
                f"{self.w[-1]:.4g} rad/s, relative degree {self.relative_degree}, {self.integrators} "
                f"integrator(s), {self.unstable_poles} unstable pole(s) declared")

    def derivation(self) -> dict:
        """No transfer function: the note says so."""
        out = super().derivation()
        out["note"] = (f"measured frequency response ({len(self.w)} points, relative degree {self.relative_degree}): "
                       "no transfer function")
        return out

    def margin_grid_frequencies(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """No model: the measured frequencies themselves."""
        return (), tuple(float(x) for x in self.w)

    @property
    def builtin_name(self) -> None:
        """A measurement is never one of the built-in plants."""
        return None

    def linear(self) -> FrdPlant:
        """The measurement itself (it already holds whatever the drive did; nothing to take away)."""
        return self

    @property
    def response(self) -> np.ndarray:
        """G(jω) at the measured frequencies (complex)."""
        return np.array(self.mag) * np.exp(1j * np.deg2rad(np.array(self.phase_deg)))

    def frequency_response(self, w) -> np.ndarray:
        """G(jω) interpolated between the measured points: log|G| and the unwrapped phase linear in log ω.

        Raises
        ------
        InputError
            A frequency outside the measured band [w[1], w[-1]].
        """
        w = np.asarray(w, dtype=float)
        lo, hi = self.w[0], self.w[-1]
        if w.size and (np.min(w) < lo * (1 - 1e-12) or np.max(w) > hi * (1 + 1e-12)):
            raise InputError(f"frequency {float(np.min(w) if np.min(w) < lo else np.max(w)):g} rad/s is outside the "
                             f"measured band [{lo:g}, {hi:g}] rad/s of the frd plant")
        lw = np.log(np.clip(w, lo, hi))
        xs = np.log(np.array(self.w))
        lm = np.interp(lw, xs, np.log(np.array(self.mag)))
        ph = np.interp(lw, xs, np.deg2rad(np.array(self.phase_deg)))
        return np.exp(lm + 1j * ph)
