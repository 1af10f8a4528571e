"""Frequency responses of the loop and its closed-loop maps on a given grid (for figures and tables).

:func:`loop_response` (W), :func:`plant_response` (Gp), :func:`closed_loop_maps` (W, S, T, Ge, Gd, Gn, Gc, Gp:
:class:`ClosedLoopMaps`) and the natural frequencies that shape a figure's grid (:func:`loop_modes`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...design import Design, InputError
from ...design._validate import positive
from ...design.plants import FrdPlant, PlantBase
from .building import checked, controller_part, factored, is_measured, measured, measured_band, plant_part
from .response import mode_freqs

__all__ = ["ClosedLoopMaps", "LoopModes", "closed_loop_maps", "loop_modes", "loop_response", "plant_response"]


@dataclass(frozen=True)
class LoopModes:
    """Natural frequencies and damping ratios of the loop's poles and zeros, for frequency grids and figures.

    Attributes
    ----------
    plant : tuple of (float, float)
        ``(ω_n [rad/s], ζ)`` of every pole and zero of the plant with ω_n > 0 (of its ZOH form, mapped back by
        ``ln z / Ts``, with ``ts``); empty for a measured plant.
    controller : tuple of (float, float)
        The same for the controller (its integrators and ±jω_r have ζ = 0).
    band : tuple of float or None
        The measured band ``(lo, hi)`` [rad/s] of a measured plant (with ``ts`` cut below π/Ts), None for a model.
    """

    plant: tuple[tuple[float, float], ...]
    controller: tuple[tuple[float, float], ...]
    band: tuple[float, float] | None = None


def loop_modes(design: Design, plant: PlantBase | None = None, ts: float | None = None,
               method: str = "zoh") -> LoopModes:
    """The :class:`LoopModes` of the loop W = Gc·Gp (``method``: the controller's discretisation with ``ts``)."""
    plant, ts = checked(design, plant, ts, method)
    ctrl = controller_part(design, ts, method).factored(ts)
    if is_measured(plant):
        return LoopModes(plant=(), controller=tuple(mode_freqs(ctrl).modes), band=measured_band(plant, ts))
    fp = plant_part(plant, ts, "loop_modes").factored(ts)
    return LoopModes(plant=tuple(mode_freqs(fp).modes), controller=tuple(mode_freqs(ctrl).modes))


def loop_response(design: Design, omega, plant: PlantBase | None = None, ts: float | None = None,
                  method: str = "zoh") -> np.ndarray:
    """W(jω) (or W(e^{jωTs})) on ``omega`` [rad/s], from the factored loop (``method``: the controller's).

    For a measured (frd) plant the interpolated response within its band (an InputError outside), with ``ts`` the
    hold approximation of :mod:`eadrc.analysis.frequency`.
    """
    plant, ts = checked(design, plant, ts, method)
    omega = np.asarray(omega, dtype=float)
    if is_measured(plant):
        gp, gc = measured_maps(design, plant, omega, ts, method)
        return gp * gc
    return factored(design, plant, ts, method, "loop_response").zpk.value(omega)


def plant_response(plant: PlantBase, omega, ts: float | None = None) -> np.ndarray:
    """Gp(jω) (with ``ts`` the ZOH plant's Gp(e^{jωTs})) on ``omega`` [rad/s] from the plant's state space (one
    Hessenberg solve per frequency, never its polynomial coefficients); a measured plant: its interpolated
    response (continuous only)."""
    omega = np.asarray(omega, dtype=float)
    if is_measured(plant) and ts is None:
        return plant.frequency_response(omega)
    with np.errstate(divide="ignore", invalid="ignore"):
        return plant_part(plant, None if ts is None else positive("ts", ts), "plant_response").response(omega)


@dataclass(frozen=True, eq=False)
class ClosedLoopMaps:
    """Frequency responses on ``omega`` [rad/s] (complex arrays): W, S, T, Ge (40), Gd (41), Gn (42), Gc, Gp.

    ``W_phase`` is the continuous (unwrapped between boundary poles) phase of W [rad].
    """

    omega: np.ndarray
    W: np.ndarray
    W_phase: np.ndarray
    S: np.ndarray
    T: np.ndarray
    Ge: np.ndarray
    Gd: np.ndarray
    Gn: np.ndarray
    Gc: np.ndarray
    Gp: np.ndarray


def closed_loop_maps(design: Design, omega, plant: PlantBase | None = None, ts: float | None = None,
                     method: str = "zoh") -> ClosedLoopMaps:
    """Evaluate the loop's closed-loop maps at ``omega`` from the factored controller and plant.

    ``method`` is the controller's discretisation with ``ts`` (default zoh).
    """
    plant, ts = checked(design, plant, ts, method)
    omega = np.asarray(omega, dtype=float)
    if np.any(~np.isfinite(omega)) or np.any(omega < 0):
        raise InputError("omega must contain finite frequencies >= 0 [rad/s]")
    if is_measured(plant):
        gp, gc = measured_maps(design, plant, omega, ts, method)
        ph = measured(design, plant, ts, method).phase(omega) if omega.size else np.zeros(0)
    else:
        fp = plant_part(plant, ts, "closed_loop_maps").factored(ts)
        fc = controller_part(design, ts, method).factored(ts)
        with np.errstate(divide="ignore", invalid="ignore"):
            gp, gc = fp.value(omega), fc.value(omega)
            ph = fp.phase(omega) + fc.phase(omega)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = gp * gc
        s = 1.0 / (1.0 + w)
    return ClosedLoopMaps(omega=omega, W=w, W_phase=ph, S=s, T=w * s, Ge=s, Gd=gp * s, Gn=gc * s, Gc=gc, Gp=gp)


def measured_maps(design: Design, plant: FrdPlant, omega: np.ndarray, ts: float | None,
                  method: str) -> tuple[np.ndarray, np.ndarray]:
    """(Gp, Gc) of a measured plant on ``omega`` (within the band; with ``ts`` Gp includes the hold)."""
    gp = plant.frequency_response(omega)
    if ts is not None:
        if omega.size and np.max(omega) >= math.pi / ts:
            raise InputError(f"omega must be below the Nyquist frequency pi/ts = {math.pi / ts:g} rad/s")
        x = omega * ts / 2
        gp = gp * np.sinc(x / math.pi) * np.exp(-1j * x)
    with np.errstate(divide="ignore", invalid="ignore"):
        return gp, controller_part(design, ts, method).response(omega)
