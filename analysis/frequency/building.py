"""Building the loop W = Gc·Gp from a design and a plant: its parts, its responses, its python-control systems.

* :func:`plant_part`, :func:`controller_part` — one factor of the loop (:class:`Part`): realisation, response,
  zeros, poles and gain;
* :func:`factored` — a model's loop as a :class:`~eadrc.analysis.frequency.response.ModelResponse` with its series
  realisation (:class:`FactoredLoop`: the closed-loop poles); :func:`measured` — a measured plant's loop
  (:class:`~eadrc.analysis.frequency.response.MeasuredResponse`) on its band;
* :func:`loop` — the python-control systems of the loop and its closed-loop maps (:class:`Loop`).

Every question the frequency analysis asks about the kind of plant is :func:`is_measured`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...caching import cached
from ...design import Design, InputError
from ...design._validate import choice, instance_of, positive
from ...design.plants import FrdPlant, LinearPlant, PlantBase
from .response import MeasuredResponse, ModelResponse, boundary_frequencies, snap
from .zpk import StateSpaceResponse, ZeroPoleGain, zeros_poles

if TYPE_CHECKING:  # python-control is imported where its objects are built (loop()): it costs seconds at start-up
    import control

__all__ = ["FactoredLoop", "Loop", "Part", "checked", "controller_part", "factored", "is_measured", "loop",
           "measured", "measured_band", "plant_part"]


def is_measured(plant: PlantBase) -> bool:
    """True for a measured response (no model: no poles, values on its band only). The frequency analysis's one
    question about the kind of a plant."""
    return not plant.has_model


def checked(design: Design, plant: PlantBase | None, ts: float | None, method: str) -> tuple[PlantBase, float | None]:
    """The checked arguments every entry point takes: the plant (default ``design.plant``) and ``ts`` as float."""
    instance_of("design", design, Design, "an eadrc.design.Design")
    ts = None if ts is None else positive("ts", ts)
    choice("method", method, ("zoh", "euler"))
    if plant is None:
        plant = design.plant
    elif not isinstance(plant, PlantBase):
        from ...design.plants import as_plant

        plant = as_plant(plant)
    return plant, ts


@dataclass(frozen=True, eq=False)
class Part:
    """One factor of the loop (plant or controller): its realisation (A, B, C, D), response, zeros, poles, gain.

    The zeros, poles and gain (:attr:`zpk`, with the path that found them) shape the frequency grid, give the
    poles on the stability boundary and the branch of the phase; the values come from :attr:`response` alone."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    response: StateSpaceResponse
    zpk: ZeroPoleGain

    @classmethod
    def of(cls, A, B, C, D, ts: float | None, integrators: int) -> Part:
        """The part of the realisation ``(A, B, C, D)`` with ``integrators`` poles at s = 0 (z = 1)."""
        A = np.array(A, dtype=float)
        n = A.shape[0]
        B, C = np.array(B, dtype=float).reshape(n, 1), np.array(C, dtype=float).reshape(1, n)
        D = np.array(D, dtype=float).reshape(1, 1)
        resp = StateSpaceResponse.of(A, B, C, D, ts)
        return cls(A, B, C, D, resp, zeros_poles(A, B, C, D, ts, integrators, resp))

    def factored(self, ts: float | None, boundary: tuple[float, ...] = ()) -> ModelResponse:
        """This part alone as a :class:`ModelResponse` (its poles snapped onto the boundary; no cuts unless
        ``boundary``)."""
        return ModelResponse(zeros=self.zpk.zeros, poles=snap(self.zpk.poles, ts), gain=self.zpk.gain, ts=ts,
                             boundary=boundary, parts=(self.response,))


def plant_part(plant: PlantBase, ts: float | None, what: str = "the loop") -> Part:
    """The plant's :class:`Part` (:func:`_plant_part_cached`; a plant that cannot be hashed is computed each
    time)."""
    plant.require_model(what)
    try:
        hash(plant)
    except TypeError:
        return _plant_part_cached.__wrapped__(plant, ts)
    return _plant_part_cached(plant, ts)


@cached(maxsize=32)
def _plant_part_cached(plant: LinearPlant, ts: float | None) -> Part:
    """y/u from the plant's state space (with ``ts`` its ZOH form, :func:`~eadrc.design.discrete.zoh`). Cached per
    plant."""
    from ...design.discrete import zoh

    A, B, C = plant.matrices()  # the measured output: C picks it, D = 0
    if ts is not None:
        A, b = zoh(np.asarray(A, float), np.asarray(B, float).reshape(-1), ts)
        B = b.reshape(-1, 1)
    return Part.of(A, B, C, 0.0, ts, plant.integrators)


def controller_part(design: Design, ts: float | None, method: str = "zoh") -> Part:
    """The controller's :class:`Part` (its m integrators: the observer's polynomial states)."""
    m = design.controller_matrices() if ts is None else design.discretize(ts, method=method).controller_matrices()
    Ac, Bc, Cc, Dc = (np.array(x, dtype=float) for x in m)
    n = Ac.shape[0]
    return Part.of(Ac, Bc.reshape(n, 1), Cc.reshape(1, n), Dc.reshape(1, 1), ts, design.observer.m)


@dataclass(frozen=True, eq=False)
class FactoredLoop:
    """The loop W in factored form (``zpk``) and as a series state-space realisation (A, B, C; D = 0)."""

    zpk: ModelResponse
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    def closed_loop_poles(self, gain: complex = 1.0) -> np.ndarray:
        """Eigenvalues of ``A − gain·B·C``: the poles of the loop closed around ``gain·W``."""
        return np.linalg.eigvals(self.A - gain * (self.B @ self.C))


def factored(design: Design, plant: PlantBase, ts: float | None, method: str = "zoh",
             what: str = "the closed-loop poles") -> FactoredLoop:
    """The loop W = Gc·Gp, factored and realised (the controller first: state ``x = [xc, xp]``)."""
    pp = plant_part(plant, ts, what)
    pc = controller_part(design, ts, method)
    zeros = np.concatenate([pc.zpk.zeros, pp.zpk.zeros])
    poles = snap(np.concatenate([pc.zpk.poles, pp.zpk.poles]), ts)
    fac = ModelResponse(zeros=zeros, poles=poles, gain=pc.zpk.gain * pp.zpk.gain, ts=ts,
                        boundary=boundary_frequencies(poles, ts), parts=(pc.response, pp.response))
    nc, npl = pc.A.shape[0], pp.A.shape[0]
    A = np.block([[pc.A, np.zeros((nc, npl))], [pp.B @ pc.C, pp.A]])
    B = np.vstack([pc.B, pp.B @ pc.D])
    C = np.hstack([np.zeros((1, nc)), pp.C])
    return FactoredLoop(fac, A, B, C)


def measured_band(plant: FrdPlant, ts: float | None) -> tuple[float, float]:
    """The band (lo, hi) [rad/s] of a measured plant, with ``ts`` cut below π/Ts."""
    lo = float(plant.w[0])
    hi = float(plant.w[-1]) if ts is None else min(float(plant.w[-1]), math.pi / ts * (1.0 - 1e-9))
    return lo, hi


def measured(design: Design, plant: FrdPlant, ts: float | None, method: str) -> MeasuredResponse:
    """The loop of a measured plant on its band (the controller's poles snapped onto the boundary).

    Raises
    ------
    InputError
        The band is empty below π/Ts, or a boundary pole of the controller (ω_r) lies outside it.
    """
    ctrl = controller_part(design, ts, method)  # its integrators put exactly at s = 0 (z = 1)
    pc = snap(ctrl.zpk.poles, ts)
    bw = boundary_frequencies(pc, ts)
    lo, hi = measured_band(plant, ts)
    if hi <= lo * (1 + 1e-9):
        raise InputError(f"ts = {ts:g} s: the Nyquist frequency pi/ts = {math.pi / ts:g} rad/s is below the measured "
                         f"band [{lo:g}, {float(plant.w[-1]):g}] rad/s of the frd plant")
    for wr in bw:
        if not lo < wr < hi:
            raise InputError(f"the controller's pole on the stability boundary at {wr:g} rad/s (omega_r) lies outside "
                             f"the measured band [{lo:g}, {hi:g}] rad/s of the frd plant: the Nyquist count needs the "
                             "plant's response there")
    w = np.array(plant.w)
    return MeasuredResponse(ctrl=ctrl.factored(ts, bw), lw=np.log(w), lmag=np.log(np.array(plant.mag)),
                            phase_p=np.deg2rad(np.array(plant.phase_deg)), ts=ts, boundary=bw, lo=lo, hi=hi)


@dataclass(frozen=True, eq=False)
class Loop:
    """The loop and its closed-loop transfer functions (python-control systems, discrete when ``ts`` is set).

    Attributes
    ----------
    W : control.StateSpace
        Loop ``Gc·Gp`` (cut at the plant input), e → y.
    S, T : control.StateSpace
        Sensitivity ``1/(1+W)`` and complementary sensitivity ``W/(1+W)``.
    Ge : control.StateSpace
        Reference → tracking error, eq. (40) (equals S).
    Gd : control.StateSpace
        Load at the plant input (a chain: torque on disc 1) → y, eq. (41): ``Gp/(1+W)``.
    Gn : control.StateSpace
        Measurement noise → u, eq. (42): ``Gc/(1+W)`` (the paper's sign).
    Gc, Gp : control.StateSpace
        Controller and plant used.
    ts : float or None
        Sampling time (None: continuous).

    Every system names its signals with the plant's names (:meth:`~eadrc.design.plants.LinearPlant.state_space`:
    input ``tau``, output ``theta<sensor>`` of a chain or ``y``): W e → y, S (= Ge) r → e, T r → y, Gd d → y,
    Gn n → tau, Gc e → tau, Gp tau → y.
    """

    W: control.StateSpace
    S: control.StateSpace
    T: control.StateSpace
    Ge: control.StateSpace
    Gd: control.StateSpace
    Gn: control.StateSpace
    Gc: control.StateSpace
    Gp: control.StateSpace
    ts: float | None = None


def loop(design: Design, plant: PlantBase | None = None, ts: float | None = None, method: str = "zoh") -> Loop:
    """The loop W = Gc·Gp and the closed-loop maps S, T, Ge (40), Gd (41), Gn (42).

    Parameters
    ----------
    design : Design
        The controller design (its own plant is the default ``plant``).
    plant : PlantBase, optional
        The plant the loop is closed around (default ``design.plant``); it needs a model (not ``frd``).
    ts : float, optional
        Sampling time [s]: the discrete controller with the ZOH plant (dt = ts); None for the continuous loop.
    method : {"zoh", "euler"}
        Discretisation of the controller (``design.discretize(ts, method=method)``); the plant is always ZOH.

    Returns
    -------
    Loop
    """
    import control

    plant, ts = checked(design, plant, ts, method)
    pp = plant_part(plant, ts, "loop() (python-control systems of the loop)")
    labels = plant.state_space()
    u, y = labels.input_labels[0], labels.output_labels[0]
    dt = {} if ts is None else {"dt": ts}
    Gp = control.ss(pp.A, pp.B, pp.C, 0.0, inputs=u, outputs=y, name="Gp", **dt)
    Gc = design.controller_ss() if ts is None else design.discretize(ts, method=method).controller_ss()
    W = control.series(Gc, Gp)
    one = control.ss([], [], [], [[1.0]], **dt)

    def named(sys, name: str, inp: str, out: str):  # python-control's interconnections drop the signal names
        return control.ss(sys, inputs=inp, outputs=out, name=name)

    S = named(control.feedback(one, W), "S", "r", "e")
    return Loop(W=named(W, "W", "e", y), S=S, T=named(control.feedback(W, one), "T", "r", y), Ge=S,
                Gd=named(control.feedback(Gp, Gc), "Gd", "d", y),
                Gn=named(control.feedback(Gc, Gp), "Gn", "n", u), Gc=Gc, Gp=Gp, ts=ts)

