"""Frequency-domain analysis of the loop W = Gc·Gp: closed-loop poles, crossings, gain/phase/disk/delay margins.

The loop is cut at the plant input: ``W(s) = Gc(s)·Gp(s)`` with ``Gp = y/u`` the plant's transfer function from
its input u (torque, voltage, …) to the measured output y (the ECP 205a: θ1/τ, eq. 38) and ``Gc = u/E`` the
design's controller, ``e = r − y``. Any plant description serves (:class:`~eadrc.design.plant.Chain` of N discs
with any sensor, :class:`~eadrc.design.plant.TfPlant` of any order, :class:`~eadrc.design.plant.FrdPlant`). With
``ts`` the sampled loop is analysed instead: the discrete controller of the design stage
(``design.discretize(ts)``) with the ZOH-discretised plant.

Definitions (Tables 1–2 of the paper):

* every gain crossing ``|W(jω)| = 1`` and every phase crossing ``arg W(jω) = −180° (mod 360°)`` is found;
* ``w_gc`` is the gain crossing with the smallest phase margin; ``pm_deg`` is that margin;
* ``gm_upper_db`` is the gain margin at the first phase crossing above ``w_gc``;
* ``gm_lower_db`` is the gain margin at the last phase crossing below ``w_gc`` (negative dB);
* the balanced disk margin ``α = 2 / max_ω |S − T|`` and the gain and phase variations it guarantees;
* the delay margin: the smallest delay that brings a gain crossing to −180°.

Every value of a model's loop comes from the state spaces of its two parts, the plant (a chain's physical
realisation, a TF's observable form; with ``ts`` its ZOH form) and the controller: each balanced and reduced to
Hessenberg form once, then one solve per frequency (:class:`_Response`); W is their product. Expanded polynomial
coefficients are never evaluated, nor the roots found from them: a chain of six or more discs has coefficients
whose roots double precision cannot resolve, while its state space is well conditioned. The zeros and poles of
each part (eigenvalues; QZ on the system pencil) only shape the frequency grid, give the poles on the stability
boundary and a branch for the continuous phase of figures, corrected to the state-space phase. The margins path
(:func:`margins`, :func:`closed_loop_poles`, :func:`loop_response`, :func:`closed_loop_maps`) uses numpy and scipy
only; python-control is imported by :func:`loop`, which returns its systems.

For a plant with a model, stability is decided from the closed-loop poles (eigenvalues of the closed-loop state
matrix), never from the frequency grid. W has poles on the stability boundary (s = 0 and s = ±jω_r, or z = 1 and
z = e^{±jω_r Ts}), so the frequency axis is split at those poles and each piece is searched on its own; the grid
is refined across every lightly damped pole and zero of the loop (the plant's modes and antiresonances among
them), so it follows the plant.

A measured response (``kind = "frd"``) has no poles to compute. Its margins are found on the measured
frequencies, the plant's log-magnitude and unwrapped phase interpolated linearly in log ω between the points
(:meth:`~eadrc.design.plant.FrdPlant.frequency_response`) and the controller evaluated exactly; the verdict comes
from the Nyquist criterion (:func:`nyquist_count`) with the declared open-loop pole counts (the plant's
``integrators`` and ``unstable_poles``; the controller's poles, among them its integrators and ±jω_r, from its
own realisation). Nothing is extrapolated outside the measured band: the count assumes |W| > 1 below it (the
loop's integrators) and |W| < 1 above it, and :func:`margins` refuses a loop whose gain at a band edge is on the
wrong side of 0 dB (within 6 dB it says so in the result's ``note``). With ``ts`` the measured response is taken
as the continuous plant and the zero-order hold as ``(1 − e^{−jωTs})/(jωTs)`` (a half-sample delay times a sinc)
in front of it, with the z-domain controller at ``z = e^{jωTs}``: the folding of the plant's response above π/Ts
(aliasing) is neglected, which is accurate when the plant rolls off there. The result's ``method`` and ``note``
say which path was taken.

Examples
--------
>>> from eadrc.design import as_design
>>> r = margins(as_design("reso", wc=10, wo=160, wr=(16.0,)))
>>> r.stable, round(r.pm_deg, 1)  # doctest: +SKIP
(True, 43.9)
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy import optimize

from ...caching import cached
from ...design import Design, InputError
from ...design._validate import choice, instance_of, positive
from ...design.plant import FrdPlant, LinearPlant, PlantBase

if TYPE_CHECKING:  # python-control is imported where its objects are built (loop()): it costs seconds at start-up
    import control

__all__ = [
    "Crossing",
    "Loop",
    "MarginResult",
    "loop",
    "loop_response",
    "plant_response",
    "margins",
    "closed_loop_poles",
    "paper_grid",
    "ROW_KEYS",
    "ClosedLoopMaps",
    "closed_loop_maps",
    "is_stable",
    "nyquist_count",
    "NyquistCount",
    "LoopModes",
    "loop_modes",
]

ROW_KEYS = ("observer", "wc", "wo", "wr", "gm_upper_db", "gm_lower_db", "pm_deg", "w_gc", "disk_margin",
            "delay_margin_s", "stable", "crossings", "method", "note", "unstable_count")
"""Keys of :meth:`MarginResult.to_dict` (the JSON row of ``eadrc margins --json``)."""

# poles this close (relative) to the stability boundary are taken as lying on it (s = jω or |z| = 1): the
# design puts them there exactly (integrator, resonant model, rigid-body mode); eigen-solvers return ~1e-16 off.
_BOUNDARY_RTOL = 1e-9
# frequency grid: points per decade, and points across each lightly damped pole or zero
_PER_DECADE = 60
_PER_MODE = 41


# ---------------------------------------------------------------------------------------------------------------
# the loop as python-control systems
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

    Every system names its signals with the plant's names (:meth:`~eadrc.design.plant.LinearPlant.state_space`:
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


def _checked(design: Design, plant: PlantBase | None, ts: float | None, method: str) -> tuple[PlantBase, float | None]:
    """The checked arguments every entry point takes: the plant (default ``design.plant``) and ``ts`` as float."""
    instance_of("design", design, Design, "an eadrc.design.Design")
    ts = None if ts is None else positive("ts", ts)
    choice("method", method, ("zoh", "euler"))
    if plant is None:
        plant = design.plant
    elif not isinstance(plant, PlantBase):
        from ...design.plant import as_plant

        plant = as_plant(plant)
    return plant, ts


@dataclass(frozen=True, eq=False)
class _Response:
    """The frequency response ``C (xI − A)^-1 B + D`` of a SISO realisation at ``x = jω`` (``x = e^{jωTs}``).

    The realisation is balanced once (scipy's ``matrix_balance`` without permutation, so that states of very
    different scales, as in a high-order observer, do not spoil the solve). Continuous: reduced once to upper
    Hessenberg form ``H = Qᵀ A Q`` (``scipy.linalg.hessenberg``), then one LU solve of ``(jωI − H) y = Qᵀ B`` per
    frequency (numpy's batched solve; partial pivoting on a Hessenberg matrix meets only its subdiagonal).
    python-control's ``frequency_response`` does the same with slycot's ``tb05ad``; without slycot (not a
    dependency here) it solves the unbalanced matrix point by point, and importing it costs seconds at start-up:
    hence these lines. Sampled: ``(x − 1) I − (A − I)`` with ``x − 1 = 2j·sin(ωTs/2)·e^{jωTs/2}``, on the balanced
    matrix itself (exactly the stored one, scaled by powers of two) and one step of iterative refinement with the
    residual in extended precision (``numpy.longdouble``): near z = 1 a fast-sampled observer's matrix is so badly
    conditioned that the Householder rounding of a Hessenberg reduction, or the LU alone, moves W by up to 5e-7
    (measured on the buck at 20 µs and GPIO at 240 µs against 50 digits; refined: 2e-10). No polynomial form
    (expanded coefficients, or the zeros and poles found as their roots) is ever evaluated.
    """

    H: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: float
    ts: float | None

    @classmethod
    def of(cls, A, B, C, D, ts: float | None) -> _Response:
        from scipy.linalg import hessenberg, matrix_balance

        A = np.asarray(A, dtype=float)
        n = A.shape[0]
        B, C = np.asarray(B, dtype=float).reshape(n), np.asarray(C, dtype=float).reshape(n)
        d = float(np.ravel(D)[0]) if np.size(D) else 0.0
        if n == 0:
            return cls(np.zeros((0, 0)), np.zeros(0), np.zeros(0), d, ts)
        _, (s, _) = matrix_balance(A, permute=False, separate=True)
        Ab, Bb, Cb = A / s[:, None] * s[None, :], B / s, C * s
        if ts is not None:
            return cls(Ab - np.eye(n), Bb, Cb, d, ts)
        H, Q = hessenberg(Ab, calc_q=True)
        return cls(H, Q.T @ Bb, Cb @ Q, d, ts)

    def delta(self, w) -> np.ndarray:
        """The solve's shift at ω: jω, or ``e^{jωTs} − 1``."""
        w = np.asarray(w, dtype=float)
        return 1j * w if self.ts is None else 2j * np.sin(w * self.ts / 2) * np.exp(0.5j * w * self.ts)

    def __call__(self, w) -> np.ndarray:
        return self.solve(self.delta(w))

    def solve(self, x: np.ndarray, chunk: int = 256) -> np.ndarray:
        """The response at shifts ``x`` (:meth:`delta`; any complex array); inf where ``xI − H`` is singular."""
        x = np.asarray(x, dtype=complex)
        n = self.H.shape[0]
        out = np.full(x.size, self.d, dtype=complex)
        if n == 0:
            return out.reshape(x.shape)
        xf, eye = x.ravel(), np.eye(n)
        for i in range(0, xf.size, chunk):
            xs = xf[i:i + chunk]
            M = xs[:, None, None] * eye - self.H
            y = _solve(M, self.b)
            if self.ts is not None:  # one refinement step, the residual of the stored matrix in extended precision
                Ml = xs.astype(np.clongdouble)[:, None, None] * eye - self.H.astype(np.longdouble)
                r = self.b - (Ml @ y.astype(np.clongdouble)[..., None])[..., 0]
                with np.errstate(invalid="ignore"):
                    y = y + _solve(M, r.astype(complex))
            out[i:i + chunk] += y @ self.c
        return out.reshape(x.shape)


def _solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``M[k] y[k] = b[k]`` for every k (``b``: one vector or one per k); inf where M[k] is singular. A single
    system by LAPACK's zgesv directly (the root finders' points: numpy's per-call checks cost more than the
    solve)."""
    b = np.broadcast_to(b, M.shape[:2]).astype(complex)
    if M.shape[0] == 1:
        from scipy.linalg.lapack import zgesv

        y, info = zgesv(M[0], b[0])[2:]
        return y[None, :] if info == 0 else np.full(b.shape, np.inf, dtype=complex)
    try:
        return np.linalg.solve(M, b[..., None])[..., 0]
    except np.linalg.LinAlgError:  # a point on a pole: each point alone
        return np.array([_solve_or_inf(m, v) for m, v in zip(M, b, strict=True)])


def _solve_or_inf(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(M, b)
    except np.linalg.LinAlgError:
        return np.full(b.shape, np.inf, dtype=complex)


@dataclass(frozen=True, eq=False)
class _Part:
    """One factor of the loop (plant or controller): its realisation (A, B, C, D), response, zeros, poles, gain.

    The zeros, poles and gain shape the frequency grid, give the poles on the stability boundary and the branch of
    the phase; the values come from :attr:`response` alone (see :func:`_zeros_poles`)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    response: _Response
    zeros: np.ndarray
    poles: np.ndarray
    gain: float

    @classmethod
    def of(cls, A, B, C, D, ts: float | None, integrators: int) -> _Part:
        A = np.array(A, dtype=float)
        n = A.shape[0]
        B, C = np.array(B, dtype=float).reshape(n, 1), np.array(C, dtype=float).reshape(1, n)
        D = np.array(D, dtype=float).reshape(1, 1)
        resp = _Response.of(A, B, C, D, ts)
        return cls(A, B, C, D, resp, *_zeros_poles(A, B, C, D, ts, integrators, resp))

    def factored(self, ts: float | None) -> _Factored:
        """This part alone as a :class:`_Factored` (no boundary cuts)."""
        return _Factored(zeros=self.zeros, poles=_snap(self.poles, ts), gain=self.gain, ts=ts, boundary=(),
                         parts=(self.response,))


def _zeros_poles(A, B, C, D, ts: float | None, integrators: int,
                 resp: _Response) -> tuple[np.ndarray, np.ndarray, float]:
    """Zeros, poles and gain of a SISO realisation: for the grid, the boundary poles and the phase's branch only.

    Poles: the eigenvalues of A, the ``integrators`` nearest s = 0 (z = 1) put there exactly (they are integrators
    by construction; a multiple one comes out of the eigen-solver split by ε^(1/m)). Zeros: the finite generalised
    eigenvalues of the system pencil ``([[A, B], [C, D]], diag(I, 0))`` (QZ, python-control's method without
    slycot). Gain: the state-space response at one point off the axis divided by the factors there. Near a
    cluster (the sampled observer's zeros near z = 1) the roots are only approximate; nothing but the grid's
    density and the branch (corrected by the state-space phase, :meth:`_Factored.phase`) depends on them.
    """
    from scipy.linalg import eigvals

    n = A.shape[0]
    o = 0.0 if ts is None else 1.0
    p = np.linalg.eigvals(A).astype(complex) if n else np.zeros(0, complex)
    if integrators:
        p[np.argsort(np.abs(p - o))[:integrators]] = o
    if n == 0:
        return np.zeros(0, complex), p, float(D[0, 0])
    pencil = np.block([[A, B], [C, D]])
    ab = eigvals(pencil, np.diag([1.0] * n + [0.0]), homogeneous_eigvals=True)
    scale = 1.0 + float(np.max(np.abs(p), initial=0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        z = ab[0] / ab[1]
    z = z[np.isfinite(z) & (np.abs(z) < 1e10 * scale)]
    x0 = (0.7 + 0.3j) if ts is not None else (0.61 + 1.3j) * scale
    h0 = complex(resp.solve(np.array([x0 - (0.0 if ts is None else 1.0)]))[0])
    return z, p, float((h0 * np.prod(x0 - p) / np.prod(x0 - z)).real)


def _plant_parts(plant: PlantBase, ts: float | None, what: str = "the loop") -> _Part:
    """The plant's :class:`_Part` (:func:`_plant_parts_cached`; a plant that cannot be hashed is computed each
    time)."""
    plant.require_model(what)
    try:
        hash(plant)
    except TypeError:
        return _plant_parts_cached.__wrapped__(plant, ts)
    return _plant_parts_cached(plant, ts)


@cached(maxsize=32)
def _plant_parts_cached(plant: LinearPlant, ts: float | None) -> _Part:
    """y/u from the plant's state space (with ``ts`` its ZOH form, :func:`~eadrc.design.discrete.zoh`). Cached per
    plant."""
    from ...design.discrete import zoh

    A, B, C = plant.matrices()  # the measured output: C picks it, D = 0
    if ts is not None:
        A, b = zoh(np.asarray(A, float), np.asarray(B, float).reshape(-1), ts)
        B = b.reshape(-1, 1)
    return _Part.of(A, B, C, 0.0, ts, plant.integrators)


def _controller_part(design: Design, ts: float | None, method: str = "zoh") -> _Part:
    """The controller's :class:`_Part` (its m integrators: the observer's polynomial states)."""
    return _Part.of(*_controller_matrices(design, ts, method), ts, design.observer.m)


def _controller_ss(design: Design, ts: float | None, method: str = "zoh") -> control.StateSpace:
    return design.controller_ss() if ts is None else design.discretize(ts, method=method).controller_ss()


def _controller_matrices(design: Design, ts: float | None,
                         method: str = "zoh") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(Ac, Bc, Cc, Dc)`` (2-D float arrays) of the controller :func:`_controller_ss` builds, without
    python-control."""
    m = design.controller_matrices() if ts is None else design.discretize(ts, method=method).controller_matrices()
    Ac, Bc, Cc, Dc = (np.array(x, dtype=float) for x in m)
    n = Ac.shape[0]
    return Ac, Bc.reshape(n, 1), Cc.reshape(1, n), Dc.reshape(1, 1)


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

    plant, ts = _checked(design, plant, ts, method)
    pp = _plant_parts(plant, ts, "loop() (python-control systems of the loop)")
    labels = plant.state_space()
    u, y = labels.input_labels[0], labels.output_labels[0]
    dt = {} if ts is None else {"dt": ts}
    Gp = control.ss(pp.A, pp.B, pp.C, 0.0, inputs=u, outputs=y, name="Gp", **dt)
    Gc = _controller_ss(design, ts, method)
    W = control.series(Gc, Gp)
    one = control.ss([], [], [], [[1.0]], **dt)

    def named(sys, name: str, inp: str, out: str):  # python-control's interconnections drop the signal names
        return control.ss(sys, inputs=inp, outputs=out, name=name)

    S = named(control.feedback(one, W), "S", "r", "e")
    return Loop(W=named(W, "W", "e", y), S=S, T=named(control.feedback(W, one), "T", "r", y), Ge=S,
                Gd=named(control.feedback(Gp, Gc), "Gd", "d", y),
                Gn=named(control.feedback(Gc, Gp), "Gn", "n", u), Gc=Gc, Gp=Gp, ts=ts)


# ---------------------------------------------------------------------------------------------------------------
# the loop in factored form: accurate magnitude and a continuous (unwrapped) phase between boundary poles
def _factor_angles(x: np.ndarray, roots: np.ndarray, ts: float | None) -> np.ndarray:
    """arg(x − r) for every root r (last axis), on a branch that is continuous in ω along the frequency axis
    (``x = jω``, or ``x = e^{jωTs}`` with ``0 < ωTs < π``) except where x passes through a root on it.

    The principal value jumps by 2π where ``x − r`` crosses the negative real axis away from r: for a root in the
    right half plane (continuous) or any root off the unit circle (discrete). Written with factors whose real
    part cannot change sign: ``jω − r = −(r − jω)`` for Re r > 0; ``x − r = x·(1 − r/x)`` for |r| < 1 and
    ``−r·(1 − x/r)`` for |r| > 1; on the unit circle ``e^{jθ} − e^{jθ_b} = 2j·sin((θ − θ_b)/2)·e^{j(θ + θ_b)/2}``.
    Equal to ``numpy.angle(x − r)`` modulo 2π; identical to it for the left-half-plane and imaginary-axis roots of
    the continuous loop.
    """
    x = np.asarray(x)[..., None]
    r = np.asarray(roots)
    if ts is None:
        rhp = r.real > 0
        if not np.any(rhp):
            return np.angle(x - r)
        return np.where(rhp, math.pi + np.angle(r - x), np.angle(x - r))
    th = np.angle(x)
    mag = np.abs(r)
    with np.errstate(divide="ignore", invalid="ignore"):
        inside = th + np.angle(1.0 - r / x)
        outside = np.angle(-r) + np.angle(1.0 - x / np.where(mag > 0, r, 1.0))
    thb = np.angle(r)
    on = (th + thb) / 2 + math.pi / 2 * np.sign(np.sin((th - thb) / 2))
    return np.where(_on_boundary(r, ts), on, np.where(mag < 1.0, inside, outside))


def _factor_angles1(x: complex, roots: list[complex], ts: float | None) -> float:
    """Scalar sum of :func:`_factor_angles` (plain Python: the root finders call it thousands of times)."""
    if ts is None:
        return sum((math.pi + cmath.phase(r - x)) if r.real > 0 else cmath.phase(x - r) for r in roots)
    th = cmath.phase(x)
    out = 0.0
    for r in roots:
        m = abs(r)
        if abs(m - 1.0) <= _BOUNDARY_RTOL:
            thb = cmath.phase(r)
            out += (th + thb) / 2 + math.pi / 2 * math.copysign(1.0, math.sin((th - thb) / 2))
        elif m < 1.0:
            out += th + cmath.phase(1.0 - r / x)
        else:
            out += cmath.phase(-r) + cmath.phase(1.0 - x / r)
    return out


@dataclass(frozen=True, eq=False)
class _Factored:
    """A loop (or one part of it): its values from the state spaces of its parts (:class:`_Response`, the product
    of their responses), its zeros and poles for the grid, the boundary poles and the branch of the phase."""

    zeros: np.ndarray
    poles: np.ndarray
    gain: float
    ts: float | None
    boundary: tuple[float, ...]  # frequencies [rad/s] > 0 of poles on the stability boundary
    parts: tuple[_Response, ...] = ()

    def point(self, w):
        w = np.asarray(w, dtype=float)
        return np.exp(1j * w * self.ts) if self.ts is not None else 1j * w

    def value(self, w):
        """W at ω (array): the product of the parts' state-space responses."""
        out = np.ones(np.shape(w), dtype=complex)
        for r in self.parts:
            out = out * r(w)
        return out

    def log_mag(self, w):
        """ln |W| at ω (array), a sum over the parts (no under- or overflow of the product)."""
        return self.polar(w)[0]

    def polar(self, w):
        """(ln |W|, arg W) at ω (arrays; the argument modulo 2π), sums over the parts."""
        lm, ang = np.zeros(np.shape(w)), np.zeros(np.shape(w))
        for r in self.parts:
            v = r(w)
            with np.errstate(divide="ignore"):
                lm = lm + np.log(np.abs(v))
            ang = ang + np.angle(v)
        return lm, ang

    def branch(self, w):
        """A continuous branch of arg W at ω [rad] (array): the sum of the factor angles (:func:`_factor_angles`),
        continuous except at boundary poles."""
        x = self.point(w)
        return ((0.0 if self.gain > 0 else math.pi) + np.sum(_factor_angles(x, self.zeros, self.ts), axis=-1)
                - np.sum(_factor_angles(x, self.poles, self.ts), axis=-1))

    def phase(self, w):
        """arg W at ω [rad] (array): the state-space phase on the branch of :meth:`branch` (which the zeros and
        poles give; the values never rest on them)."""
        br = self.branch(w)
        return br + np.angle(self.value(w) * np.exp(-1j * br))

    def value1(self, w: float) -> complex:
        """Scalar W at ω."""
        return complex(self.value(np.array([w]))[0])

    def polar1(self, w: float) -> tuple[float, float]:
        """Scalar (ln |W|, arg W) (plain Python around the solves: the root finders call it often)."""
        lm = ang = 0.0
        x = np.array([w])
        for r in self.parts:
            v = complex(r(x)[0])
            lm, ang = lm + (math.log(abs(v)) if v != 0 else -math.inf), ang + cmath.phase(v)
        return lm, ang

    def log_mag1(self, w: float) -> float:
        """Scalar ln |W|."""
        return self.polar1(w)[0]

    def phase1(self, w: float) -> float:
        """Scalar arg W [rad] on the branch of :meth:`phase` (the factor angles summed in plain Python)."""
        x = cmath.exp(1j * w * self.ts) if self.ts is not None else 1j * w
        br = ((0.0 if self.gain > 0 else math.pi) + _factor_angles1(x, self.zeros.tolist(), self.ts)
              - _factor_angles1(x, self.poles.tolist(), self.ts))
        return br + cmath.phase(self.value1(w) * cmath.exp(-1j * br))

    def w_max(self) -> float:
        return math.pi / self.ts if self.ts is not None else 1e3 * max(_mode_freqs(self).fastest, 1.0)

    def segments(self) -> list[np.ndarray]:
        """The search grids of the pieces between boundary poles (:func:`_segments`)."""
        return _segments(self)

    def multiplicity(self, w: float) -> int:
        """Number of poles (minus zeros) on the boundary at frequency ``w`` > 0."""
        x = complex(self.point(w))
        tol = 1e-7 * max(1.0, abs(x))
        return int(np.sum(np.abs(self.poles - x) <= tol) - np.sum(np.abs(self.zeros - x) <= tol))

    def integrators(self) -> int:
        """Poles at s = 0 (z = 1) minus zeros there."""
        o = 0.0 if self.ts is None else 1.0
        return int(np.sum(np.abs(self.poles - o) <= 1e-12) - np.sum(np.abs(self.zeros - o) <= 1e-12))

    def low_phase(self) -> float:
        """arg W on the real axis just right of s = 0 (outside z = 1): the start of the indentation there."""
        o = 0.0 if self.ts is None else 1.0
        keep_z = self.zeros[np.abs(self.zeros - o) > 1e-12]
        keep_p = self.poles[np.abs(self.poles - o) > 1e-12]
        v = self.gain * np.prod(o - keep_z) / np.prod(o - keep_p)
        return float(np.angle(v))


def _on_boundary(p: np.ndarray, ts: float | None) -> np.ndarray:
    """Mask of the poles within ``_BOUNDARY_RTOL`` of the stability boundary."""
    if ts is None:
        return np.abs(p.real) <= _BOUNDARY_RTOL * np.maximum(1.0, np.abs(p))
    return np.abs(np.abs(p) - 1.0) <= _BOUNDARY_RTOL


def _snap(p: np.ndarray, ts: float | None) -> np.ndarray:
    """Poles moved exactly onto the stability boundary when within ``_BOUNDARY_RTOL`` (:func:`_on_boundary`)."""
    p = np.array(p, dtype=complex)
    on = _on_boundary(p, ts)
    p[on] = 1j * p[on].imag if ts is None else np.exp(1j * np.angle(p[on]))
    return p


@dataclass(frozen=True, eq=False)
class _FactoredLoop:
    """The loop W in factored form (``zpk``) and as a series state-space realisation (A, B, C; D = 0)."""

    zpk: _Factored
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    def closed_loop_poles(self, gain: complex = 1.0) -> np.ndarray:
        """Eigenvalues of ``A − gain·B·C``: the poles of the loop closed around ``gain·W``."""
        return np.linalg.eigvals(self.A - gain * (self.B @ self.C))


def _factored(design: Design, plant: PlantBase, ts: float | None, method: str = "zoh",
              what: str = "the closed-loop poles") -> _FactoredLoop:
    """The loop W = Gc·Gp, factored and realised (the controller first: state ``x = [xc, xp]``)."""
    pp = _plant_parts(plant, ts, what)
    pc = _controller_part(design, ts, method)
    zeros = np.concatenate([pc.zeros, pp.zeros])
    raw = np.concatenate([pc.poles, pp.poles])
    poles, on = _snap(raw, ts), _on_boundary(raw, ts)
    wb = np.abs(poles[on].imag) if ts is None else np.abs(np.angle(poles[on])) / ts
    bw = sorted({float(w) for w in wb if w > 0.0})
    fac = _Factored(zeros=zeros, poles=poles, gain=pc.gain * pp.gain, ts=ts, boundary=tuple(bw),
                    parts=(pc.response, pp.response))
    nc, npl = pc.A.shape[0], pp.A.shape[0]
    A = np.block([[pc.A, np.zeros((nc, npl))], [pp.B @ pc.C, pp.A]])
    B = np.vstack([pc.B, pp.B @ pc.D])
    C = np.hstack([np.zeros((1, nc)), pp.C])
    return _FactoredLoop(fac, A, B, C)


@dataclass(frozen=True)
class _Modes:
    """Natural frequencies of the poles and zeros of a factored loop."""

    fastest: float  # largest nonzero natural frequency [rad/s] (1 if there is none)
    slowest: float  # smallest nonzero natural frequency [rad/s] (1 if there is none)
    modes: list[tuple[float, float]]  # (ω_n, ζ) of every pole and zero with ω_n > 0


def _mode_freqs(fac: _Factored) -> _Modes:
    """:class:`_Modes` of all poles and zeros of ``fac``."""
    out = []
    for r in np.concatenate([fac.zeros, fac.poles]):
        if fac.ts is None:
            wn, zeta = abs(r), (-r.real / abs(r) if abs(r) > 0 else 1.0)
        else:
            if abs(r) == 0:
                continue
            s = np.log(r) / fac.ts
            wn, zeta = abs(s), (-s.real / abs(s) if abs(s) > 0 else 1.0)
        if wn > 0 and math.isfinite(wn):
            out.append((float(wn), float(zeta)))
    wns = [w for w, _ in out] or [1.0]
    return _Modes(max(wns), min(wns), out)


def _mode_points(modes: list[tuple[float, float]]) -> list[np.ndarray]:
    """Grid points across each lightly damped mode: ``_PER_MODE`` points over ω_n·(1 ± 8ζ)."""
    pts = []
    for wn, zeta in modes:
        z = min(max(abs(zeta), 1e-6), 0.5)
        pts.append(wn * (1.0 + z * np.linspace(-8.0, 8.0, _PER_MODE)))
    return pts


def _segments(fac: _Factored) -> list[np.ndarray]:
    """Frequency grids of the pieces between boundary poles: log-spaced plus dense across light modes."""
    mf = _mode_freqs(fac)
    lo = 1e-3 * mf.slowest
    hi = fac.w_max() * (1.0 - 1e-9) if fac.ts is not None else 1e3 * mf.fastest
    n = max(int(_PER_DECADE * math.log10(hi / lo)), 50)
    return _split(np.concatenate([np.geomspace(lo, hi, n), *_mode_points(mf.modes)]), fac.boundary, lo, hi)


def _split(grid: np.ndarray, boundary: tuple[float, ...], lo: float, hi: float) -> list[np.ndarray]:
    """``grid`` within [lo, hi] cut at the ``boundary`` frequencies, each piece closed by a point at a relative
    distance 1e-6 from the boundary pole (pieces of fewer than two points dropped)."""
    grid = np.unique(grid)
    grid = grid[(grid >= lo) & (grid <= hi)]
    cuts = [0.0, *boundary, math.inf]
    segs = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        eps_a, eps_b = a * 1e-9, (b * 1e-9 if math.isfinite(b) else 0.0)
        g = grid[(grid > a + eps_a) & (grid < b - eps_b)]
        extra = [x for x in ((a + 1e3 * eps_a) if a > 0 else None, (b - 1e3 * eps_b) if math.isfinite(b) else None)
                 if x is not None and lo <= x <= hi]
        g = np.unique(np.concatenate([g, extra]))
        if g.size >= 2:
            segs.append(g)
    return segs


def _roots(f, grid: np.ndarray, values: np.ndarray) -> list[float]:
    """All sign changes of f on the grid, refined with Brent's method."""
    return [w for w, _ in _signed_roots(f, grid, values)]


def _signed_roots(f, grid: np.ndarray, values: np.ndarray) -> list[tuple[float, int]]:
    """All sign changes of f on the grid, refined with Brent's method, with the direction (+1: f increasing)."""
    out = []
    s = np.sign(values)
    for i in np.flatnonzero(s == 0):
        lo, hi = values[max(i - 1, 0)], values[min(i + 1, len(values) - 1)]
        out.append((float(grid[i]), 1 if hi > lo else -1))
    for i in np.flatnonzero(s[:-1] * s[1:] < 0):
        out.append((float(optimize.brentq(f, grid[i], grid[i + 1], xtol=1e-12 * grid[i], rtol=1e-15)),
                    1 if values[i + 1] > values[i] else -1))
    return out


def _phase_crossings(fac, g: np.ndarray, ang: np.ndarray | None = None) -> list[tuple[float, int]]:
    """The phase crossings ``arg W = −180° (mod 360°)`` on the grid ``g`` with their direction (+1: phase rising):
    the sign changes of sin(arg W) refined by Brent's method where cos(arg W) < 0 (W negative real; rising through
    −180° is sin going from + to −). Read off the values' arguments alone (no branch of the phase, no product that
    could underflow); ``ang``: arg W on ``g`` when known."""
    ang = fac.polar(g)[1] if ang is None else ang
    sn = np.sign(np.sin(ang))
    out = []

    def sin_arg(x: float) -> float:
        return math.sin(fac.polar1(x)[1])

    for i in np.flatnonzero(sn[:-1] * sn[1:] < 0):
        w = float(optimize.brentq(sin_arg, g[i], g[i + 1], xtol=1e-12 * g[i], rtol=1e-15))
        if math.cos(fac.polar1(w)[1]) < 0.0:
            out.append((w, 1 if sn[i] > 0 else -1))
    return out


def _segment_values(fac) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``(grid, ln |W|, arg W)`` of every search piece (:meth:`segments`), evaluated once per loop (the crossings
    and the disk margin share them); near-duplicate points dropped (a peak's bracket must be a real interval)."""
    memo = fac.__dict__.setdefault("_memo", {})
    if "segment_values" not in memo:
        out = []
        for g in fac.segments():
            g = g[np.concatenate([[True], np.diff(g) > 1e-9 * g[1:]])]
            out.append((g, *fac.polar(g)))
        memo["segment_values"] = out
    return memo["segment_values"]


def _crossings(fac: _Factored) -> list[Crossing]:
    """Every gain crossing (value: phase margin there, deg) and phase crossing (value: gain margin there, dB)."""
    out = []
    for g, lm, ang in _segment_values(fac):
        for w in _roots(fac.log_mag1, g, lm):
            pm = math.degrees((cmath.phase(fac.value1(w)) + math.pi) % (2 * math.pi))
            pm = pm - 360.0 if pm > 180.0 else pm
            out.append(Crossing("gain", w, pm))
        for w, _ in _phase_crossings(fac, g, ang):
            out.append(Crossing("phase", w, -20.0 * fac.log_mag1(w) / math.log(10.0)))
    out.sort(key=lambda c: (c.omega, c.kind))
    return out


def _disk(fac: _Factored) -> tuple[float, float]:
    """(max_ω |S − T|, ω at the max): the largest local grid maxima refined by a bounded search in log ω."""
    cands = []
    edges = []
    for g, lm, ang in _segment_values(fac):
        W = np.exp(lm + 1j * ang)
        v = np.abs((1.0 - W) / (1.0 + W))
        peaks = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])) + 1
        cands += [(float(v[i]), g[i - 1], g[i], g[i + 1]) for i in peaks]
        edges += [(float(v[0]), float(g[0])), (float(v[-1]), float(g[-1]))]
    if isinstance(fac, _FrdLoop):  # nothing is known outside the band: its largest value, the edges included
        best, wbest = max(edges)
    else:
        best, wbest = 1.0, math.inf  # |S − T| → 1 as ω → ∞ and at boundary poles

    def neg(lw: float) -> float:
        w = fac.value1(math.exp(lw))
        return -abs((1.0 - w) / (1.0 + w))

    # refine the two largest grid maxima and every other within 10 % of the largest: two nearly equal peaks of a
    # lightly damped mode can swap places on the grid
    cands.sort(key=lambda c: c[0])
    top = cands[-1][0] if cands else 0.0
    for v, a, wi, b in [c for i, c in enumerate(cands) if i >= len(cands) - 2 or c[0] >= 0.9 * top]:
        res = optimize.minimize_scalar(neg, bounds=(math.log(a), math.log(b)), method="bounded",
                                       options={"xatol": 1e-9})
        cand, wc = max((-float(res.fun), math.exp(res.x)), (v, float(wi)))
        if cand > best:
            best, wbest = cand, wc
    return best, wbest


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
    plant, ts = _checked(design, plant, ts, method)
    ctrl = _controller_part(design, ts, method).factored(ts)
    if isinstance(plant, FrdPlant):
        lo = float(plant.w[0])
        hi = float(plant.w[-1]) if ts is None else min(float(plant.w[-1]), math.pi / ts * (1.0 - 1e-9))
        return LoopModes(plant=(), controller=tuple(_mode_freqs(ctrl).modes), band=(lo, hi))
    fp = _plant_parts(plant, ts, "loop_modes").factored(ts)
    return LoopModes(plant=tuple(_mode_freqs(fp).modes), controller=tuple(_mode_freqs(ctrl).modes))


# ---------------------------------------------------------------------------------------------------------------
# a measured plant: the loop on the measured band, the Nyquist count
_EDGE_DB = 6.0
"""|W| at the band edges must be beyond 0 dB by this much for the Nyquist count to be trusted without a note."""
_ASYMPTOTE_DEG = 60.0
"""Largest distance [deg] of the measured phase at the band's lower edge from its integrators' asymptote: below
the band the count takes the plant's phase change as less than this (it must start below the first pole)."""


@dataclass(frozen=True, eq=False)
class _FrdLoop:
    """W = Gc·[ZOH]·G on the measured band: the controller factored (exact), the plant interpolated (log|G| and the
    unwrapped phase linear in log ω), with ``ts`` the hold ``(1 − e^{−jωTs})/(jωTs)``."""

    ctrl: _Factored
    lw: np.ndarray  # ln ω of the measured points
    lmag: np.ndarray  # ln |G|
    phase_p: np.ndarray  # arg G [rad], unwrapped
    ts: float | None
    boundary: tuple[float, ...]
    lo: float
    hi: float

    def _hold(self, w):
        """(ln |H|, arg H) of the zero-order hold (0, 0 for the continuous loop)."""
        if self.ts is None:
            return 0.0, 0.0
        x = np.asarray(w, dtype=float) * self.ts / 2
        return np.log(np.abs(np.sinc(x / math.pi))), -x

    def log_mag(self, w):
        w = np.asarray(w, dtype=float)
        return self.ctrl.log_mag(w) + np.interp(np.log(w), self.lw, self.lmag) + self._hold(w)[0]

    def phase(self, w):
        w = np.asarray(w, dtype=float)
        return self.ctrl.phase(w) + np.interp(np.log(w), self.lw, self.phase_p) + self._hold(w)[1]

    def value(self, w):
        return np.exp(self.log_mag(w) + 1j * self.phase(w))

    def polar(self, w):
        return self.log_mag(w), self.phase(w)

    def polar1(self, w: float) -> tuple[float, float]:
        return self.log_mag1(w), self.phase1(w)

    def log_mag1(self, w: float) -> float:
        return self.ctrl.log_mag1(w) + float(np.interp(math.log(w), self.lw, self.lmag)) + float(self._hold(w)[0])

    def phase1(self, w: float) -> float:
        return self.ctrl.phase1(w) + float(np.interp(math.log(w), self.lw, self.phase_p)) + float(self._hold(w)[1])

    def value1(self, w: float) -> complex:
        return cmath.exp(self.log_mag1(w) + 1j * self.phase1(w))

    def w_max(self) -> float:
        return self.hi

    def segments(self) -> list[np.ndarray]:
        """The measured points in the band plus dense points across the controller's modes, cut at its boundary
        poles."""
        modes = _mode_freqs(self.ctrl).modes
        return _split(np.concatenate([np.exp(self.lw), *_mode_points(modes)]), self.boundary, self.lo, self.hi)

    def multiplicity(self, w: float) -> int:
        return self.ctrl.multiplicity(w)


def _frd_loop(design: Design, plant: FrdPlant, ts: float | None, method: str) -> tuple[_FrdLoop, np.ndarray]:
    """The :class:`_FrdLoop` and the controller's poles (snapped onto the boundary)."""
    part = _controller_part(design, ts, method)  # its integrators put exactly at s = 0 (z = 1)
    pc = _snap(part.poles, ts)
    on = _on_boundary(pc, ts)
    wb = np.abs(pc[on].imag) if ts is None else np.abs(np.angle(pc[on])) / ts
    bw = tuple(sorted({float(w) for w in wb if w > 0.0}))
    ctrl = _Factored(zeros=part.zeros, poles=pc, gain=part.gain, ts=ts, boundary=bw, parts=(part.response,))
    w = np.array(plant.w)
    lo = float(w[0])
    hi = float(w[-1]) if ts is None else min(float(w[-1]), math.pi / ts * (1.0 - 1e-9))
    if hi <= lo * (1 + 1e-9):
        raise InputError(f"ts = {ts:g} s: the Nyquist frequency pi/ts = {math.pi / ts:g} rad/s is below the measured "
                         f"band [{lo:g}, {float(w[-1]):g}] rad/s of the frd plant")
    for wr in bw:
        if not lo < wr < hi:
            raise InputError(f"the controller's pole on the stability boundary at {wr:g} rad/s (omega_r) lies outside "
                             f"the measured band [{lo:g}, {hi:g}] rad/s of the frd plant: the Nyquist count needs the "
                             "plant's response there")
    fl = _FrdLoop(ctrl=ctrl, lw=np.log(w), lmag=np.log(np.array(plant.mag)),
                  phase_p=np.deg2rad(np.array(plant.phase_deg)), ts=ts, boundary=bw, lo=lo, hi=hi)
    return fl, pc


def _wrap(x: float, period: float = 2 * math.pi) -> float:
    """``x`` reduced to (−period/2, period/2]."""
    return -((-x + period / 2) % period - period / 2)


@dataclass(frozen=True)
class NyquistCount:
    """The Nyquist criterion's count for one loop: ``unstable = open_loop_unstable − Δarg(1+W)/π`` over the
    positive-frequency half of the indented contour.

    Attributes
    ----------
    unstable : int
        Closed-loop poles in the right half plane (outside the unit circle with ``ts``).
    open_loop_unstable : int
        Open-loop poles of W there: the plant's (declared or computed) plus the controller's.
    integrators : int
        Open-loop poles of W at s = 0 (z = 1): the plant's plus the controller's (indented, not counted above).
    winding : float
        Δarg(1 + W)/π over the half contour (an integer up to round-off; its distance to one is ``residual``).
    residual : float
        |winding − round(winding)|: larger than 0.05 means the count is not to be trusted.
    edge_gain_db : tuple of float
        20·log10 |W| at the first and the last grid point.
    """

    unstable: int
    open_loop_unstable: int
    integrators: int
    winding: float
    residual: float
    edge_gain_db: tuple[float, float]


def _count(fac, open_unstable: int, integrators: int, low_piece: float) -> NyquistCount:
    """Sum Δarg(1 + W) over the half contour: ``low_piece`` (from the real axis at s = 0+ to the first grid point,
    the integrators' quarter indentation included), each grid piece (principal values at its ends plus 2π per
    crossing of the ray (−∞, −1), by direction), each indentation at a boundary pole (|W| → ∞ there: arg W falls
    by π per pole, and arg(1 + 1/W) at its ends) and the tail to ω → ∞ (|W| < 1 beyond the grid: back to 0
    without crossing the ray)."""
    segs = fac.segments()
    total = low_piece
    for i, g in enumerate(segs):
        va, vb = fac.value1(float(g[0])), fac.value1(float(g[-1]))
        total += cmath.phase(1.0 + vb) - cmath.phase(1.0 + va)
        for w, direction in _phase_crossings(fac, g):
            if fac.log_mag1(w) > 0.0:  # a crossing of the ray left of −1
                total += 2 * math.pi * direction
        if i + 1 < len(segs):  # the indentation at the boundary pole between this piece and the next
            b0, b1 = float(g[-1]), float(segs[i + 1][0])
            m = fac.multiplicity(math.sqrt(b0 * b1))
            raw = fac.phase1(b1) - fac.phase1(b0)
            w0, w1 = fac.value1(b0), fac.value1(b1)
            total += -m * math.pi + _wrap(raw + m * math.pi) + cmath.phase(1.0 + 1.0 / w1) - cmath.phase(1.0 + 1.0 / w0)
    total += -cmath.phase(1.0 + fac.value1(float(segs[-1][-1])))
    winding = total / math.pi
    z = open_unstable - round(winding)
    edges = (20 * fac.log_mag1(float(segs[0][0])) / math.log(10), 20 * fac.log_mag1(float(segs[-1][-1])) / math.log(10))
    return NyquistCount(unstable=int(z), open_loop_unstable=int(open_unstable), integrators=int(integrators),
                        winding=float(winding), residual=float(abs(winding - round(winding))), edge_gain_db=edges)


def _unstable_count(p: np.ndarray, ts: float | None) -> int:
    """Poles strictly in the unstable region (the boundary's excluded)."""
    p = np.asarray(p, complex)
    off = ~_on_boundary(p, ts)
    return int(np.sum(off & ((np.abs(p) > 1.0) if ts is not None else (p.real > 0))))


def _low_piece(ctrl_like, k: int, first: float, value: complex, plant_phase: float | None = None,
               k_plant: int = 0) -> float:
    """Δarg(1 + W) from s = 0+ on the real axis to jω_first: the quarter indentation (−k·π/2) and the change of
    the other factors' angle (small: ω_first is below every mode), plus arg(1 + 1/W) at ω_first."""
    if plant_phase is None:  # a model: arg W on the real axis next to s = 0 is known
        d = -k * math.pi / 2 + _wrap(ctrl_like.phase1(first) - ctrl_like.low_phase() + k * math.pi / 2)
    else:  # a measurement: the plant's phase at the band edge against its integrators' asymptote ±180°·sign
        kc = k - k_plant
        d = (-kc * math.pi / 2 + _wrap(ctrl_like.phase1(first) - ctrl_like.low_phase() + kc * math.pi / 2)
             - k_plant * math.pi / 2 + _wrap(plant_phase + k_plant * math.pi / 2, math.pi))
    if k == 0:  # no indentation: W(0) is finite and real (taken at |W(jω_first)|), no crossing below ω_first
        w0 = value * cmath.exp(-1j * d)
        return _wrap(cmath.phase(1.0 + value) - cmath.phase(1.0 + w0))
    return d + cmath.phase(1.0 + 1.0 / value)


def nyquist_count(design: Design, plant: PlantBase | None = None, ts: float | None = None,
                  method: str = "zoh") -> NyquistCount:
    """The Nyquist criterion's count of closed-loop poles in the unstable region, from the frequency response.

    The half contour runs along the positive frequencies, round every open-loop pole on the stability boundary
    on a small indentation to its right (outside the unit circle with ``ts``) — the integrators at s = 0 (z = 1)
    of plant and controller and the controller's resonant poles ±jω_r — and closes through |s| → ∞ (ω = π/Ts),
    where W → 0. With ``unstable = P − Δarg(1 + W)/π``, P the open-loop poles in the unstable region: for a model
    computed from its poles, for a measured (``frd``) plant its declared ``unstable_poles`` and ``integrators``,
    plus the controller's, computed from its realisation. For a model this repeats the eigenvalue verdict of
    :func:`margins` by another path (the tests compare them); for a measured plant it is the verdict.

    Raises
    ------
    InputError
        For a measured plant: a boundary pole of the controller outside the band, or |W| at a band edge on the
        wrong side of 0 dB (above 0 dB at the top, below at the bottom: the count would need the response beyond
        the measurement).
    """
    plant, ts = _checked(design, plant, ts, method)
    if isinstance(plant, FrdPlant):
        fl, pc = _frd_loop(design, plant, ts, method)
        o = 0.0 if ts is None else 1.0
        kc = int(np.sum(pc == o)) - int(np.sum(np.abs(fl.ctrl.zeros - o) <= 1e-12))
        k = kc + plant.integrators
        p_open = plant.unstable_poles + _unstable_count(pc, ts)
        segs = fl.segments()
        first, last = float(segs[0][0]), float(segs[-1][-1])
        v0, v1 = fl.value1(first), fl.value1(last)
        if abs(v1) >= 1.0:
            raise InputError(f"|W| = {20 * math.log10(abs(v1)):.1f} dB >= 0 dB at the top of the measured band "
                             f"({last:g} rad/s): the loop crosses over beyond the measurement, the Nyquist count needs "
                             "a response that reaches above the crossover (measure to higher frequencies, or lower wc)")
        if k > 0 and abs(v0) <= 1.0:
            raise InputError(f"|W| = {20 * math.log10(abs(v0)):.1f} dB <= 0 dB at the bottom of the measured band "
                             f"({first:g} rad/s): the loop crosses over below the measurement, the Nyquist count needs "
                             "a response that starts below the crossover (measure to lower frequencies)")
        ph0 = float(np.interp(math.log(first), fl.lw, fl.phase_p)) + float(fl._hold(first)[1])
        dev = math.degrees(_wrap(ph0 + plant.integrators * math.pi / 2, math.pi))
        if abs(dev) > _ASYMPTOTE_DEG:
            raise InputError(f"integrators = {plant.integrators}: the measured phase at the bottom of the band "
                             f"({first:g} rad/s) is {dev:+.0f} deg away from the -90 deg x {plant.integrators} "
                             f"(+-180 deg) that the declared integrators give; check integrators, or measure "
                             f"from a lower frequency (the Nyquist count needs the plant near its asymptote "
                             f"there, within {_ASYMPTOTE_DEG:g} deg)")
        low = _low_piece(fl.ctrl, k, first, v0, plant_phase=ph0, k_plant=plant.integrators)
        return _count(fl, p_open, k, low)
    fl = _factored(design, plant, ts, method, "nyquist_count").zpk
    k = fl.integrators()
    segs = fl.segments()
    first = float(segs[0][0])
    low = _low_piece(fl, k, first, fl.value1(first))
    return _count(fl, _unstable_count(fl.poles, ts), k, low)


# ---------------------------------------------------------------------------------------------------------------
# results
@dataclass(frozen=True)
class Crossing:
    """One crossing of the loop's frequency response.

    Attributes
    ----------
    kind : {"gain", "phase"}
        ``gain``: ``|W| = 1``; ``phase``: ``arg W = −180° (mod 360°)``.
    omega : float
        Frequency [rad/s].
    value : float
        For a gain crossing the phase margin there [deg] in (−180, 180]; for a phase crossing the gain margin
        there [dB] (``−20 log10 |W|``; negative when |W| > 1).
    """

    kind: str
    omega: float
    value: float

    def to_dict(self) -> dict:
        return {"kind": self.kind, "omega": self.omega, "value": self.value}


@dataclass(frozen=True)
class MarginResult:
    """Stability verdict and margins of one loop; all margin fields are None when the loop is unstable.

    Attributes
    ----------
    observer : str
        Observer name of the design.
    wc, wo : float
        Design bandwidths [rad/s].
    wr : tuple of float
        Resonant frequencies [rad/s] (empty for GPIO).
    ts : float or None
        Sampling time of the analysed loop (None: continuous).
    stable : bool
        All closed-loop poles strictly inside the stability region.
    closed_loop_poles : tuple of complex
        Poles of 1/(1+W) (s-plane, or z-plane when ``ts`` is set).
    unstable_poles : tuple of complex
        Closed-loop poles on or outside the stability boundary.
    gm_upper_db, gm_lower_db : float or None
        +GM at the first phase crossing above ``w_gc``; −GM at the last one below (None when there is none).
    pm_deg : float or None
        Phase margin at ``w_gc`` [deg].
    w_gc : float or None
        The gain crossing with the smallest |phase margin| [rad/s].
    gain_interval_db : tuple of float or None
        The exact range (lo, hi) [dB] of a real loop-gain change that keeps the loop stable: the phase
        crossings nearest to 0 dB on either side. It differs from (``gm_lower_db``, ``gm_upper_db``) when a
        phase crossing other than the one the definitions pick is closer (several gain crossings).
    disk_margin : float or None
        Balanced (skew 0) disk margin α = 2 / max |S − T|.
    disk_gain_interval_db : tuple of float or None
        Gain variation (lo, hi) [dB] that α guarantees.
    disk_phase_deg : float or None
        Phase variation ± [deg] that α guarantees.
    disk_omega : float or None
        Frequency of max |S − T| [rad/s] (inf when the supremum is the high-frequency limit).
    delay_margin_s : float or None
        Smallest extra loop delay [s] that brings a gain crossing to −180°.
    crossings : tuple of Crossing
        Every gain and phase crossing, by frequency.
    method : {"model", "frd"}
        ``model``: the plant's model (verdict from the closed-loop eigenvalues); ``frd``: a measured response
        (crossings interpolated between the measured points, verdict from the Nyquist count).
    note : str or None
        What the numbers rest on when that is not the model (the band, the interpolation, the hold, a band edge
        too close to 0 dB); None for a model.
    unstable_count : int
        Closed-loop poles in the unstable region (``len(unstable_poles)`` for a model; the Nyquist count for a
        measured plant, whose poles are not known).
    """

    observer: str
    wc: float
    wo: float
    wr: tuple[float, ...]
    ts: float | None
    stable: bool
    closed_loop_poles: tuple[complex, ...]
    unstable_poles: tuple[complex, ...]
    gm_upper_db: float | None = None
    gm_lower_db: float | None = None
    pm_deg: float | None = None
    w_gc: float | None = None
    gain_interval_db: tuple[float, float] | None = None
    disk_margin: float | None = None
    disk_gain_interval_db: tuple[float, float] | None = None
    disk_phase_deg: float | None = None
    disk_omega: float | None = None
    delay_margin_s: float | None = None
    crossings: tuple[Crossing, ...] = field(default=())
    method: str = "model"
    note: str | None = None
    unstable_count: int = 0

    def to_dict(self) -> dict:
        """The plain-data row of ``eadrc margins --json`` (keys :data:`ROW_KEYS`, plus ts and unstable poles)."""
        fin = lambda x: None if x is None or not math.isfinite(x) else float(x)  # noqa: E731
        row = {
            "observer": self.observer,
            "wc": self.wc,
            "wo": self.wo,
            "wr": list(self.wr),
            "gm_upper_db": fin(self.gm_upper_db),
            "gm_lower_db": fin(self.gm_lower_db),
            "pm_deg": fin(self.pm_deg),
            "w_gc": fin(self.w_gc),
            "disk_margin": fin(self.disk_margin),
            "delay_margin_s": fin(self.delay_margin_s),
            "gain_interval_db": None if self.gain_interval_db is None else [fin(x) for x in self.gain_interval_db],
            "stable": self.stable,
            "crossings": [c.to_dict() for c in self.crossings] if self.stable else None,
            "ts": self.ts,
            "method": self.method,
            "note": self.note,
            "unstable_count": self.unstable_count,
        }
        if not self.stable:
            row["unstable_poles"] = [[p.real, p.imag] for p in self.unstable_poles]
        return row


def closed_loop_poles(design: Design, plant: PlantBase | None = None, ts: float | None = None,
                      gain: complex = 1.0, method: str = "zoh") -> np.ndarray:
    """Poles of the loop closed around ``gain·W`` (``gain`` may be complex: a pure phase rotation).

    Eigenvalues of ``A − gain·B·C`` of the series realisation of W (strictly proper, D = 0); ``method`` is the
    controller's discretisation (with ``ts``).
    """
    plant, ts = _checked(design, plant, ts, method)
    return _factored(design, plant, ts, method, "closed_loop_poles").closed_loop_poles(gain)


def is_stable(poles: np.ndarray, ts: float | None) -> bool:
    """Strictly inside the stability region: Re p < 0 (continuous) or |p| < 1 (discrete)."""
    poles = np.asarray(poles)
    return bool(np.all(np.abs(poles) < 1.0)) if ts is not None else bool(np.all(poles.real < 0.0))


def loop_response(design: Design, omega, plant: PlantBase | None = None, ts: float | None = None,
                  method: str = "zoh") -> np.ndarray:
    """W(jω) (or W(e^{jωTs})) on ``omega`` [rad/s], from the factored loop (``method``: the controller's).

    For a measured (frd) plant the interpolated response within its band (an InputError outside), with ``ts`` the
    hold approximation of the module docstring.
    """
    plant, ts = _checked(design, plant, ts, method)
    omega = np.asarray(omega, dtype=float)
    if isinstance(plant, FrdPlant):
        gp, gc = _frd_maps(design, plant, omega, ts, method)
        return gp * gc
    return _factored(design, plant, ts, method, "loop_response").zpk.value(omega)


def plant_response(plant: PlantBase, omega, ts: float | None = None) -> np.ndarray:
    """Gp(jω) (with ``ts`` the ZOH plant's Gp(e^{jωTs})) on ``omega`` [rad/s] from the plant's state space (one
    Hessenberg solve per frequency, never its polynomial coefficients); a measured plant: its interpolated
    response (continuous only)."""
    omega = np.asarray(omega, dtype=float)
    if isinstance(plant, FrdPlant) and ts is None:
        return plant.frequency_response(omega)
    with np.errstate(divide="ignore", invalid="ignore"):
        return _plant_parts(plant, None if ts is None else positive("ts", ts), "plant_response").response(omega)


def margins(design: Design, plant: PlantBase | None = None, ts: float | None = None,
            method: str = "zoh") -> MarginResult:
    """Closed-loop stability and all margins of W = Gc·Gp (see the module docstring for the definitions).

    Parameters
    ----------
    design : Design
        The controller design.
    plant : Plant, optional
        Plant the loop is closed around (default ``design.plant``).
    ts : float, optional
        Sampling time [s] of the sampled loop (discrete controller + ZOH plant); None: continuous.
    method : {"zoh", "euler"}
        Discretisation of the controller with ``ts`` (``design.discretize(ts, method=method)``; default zoh).

    Returns
    -------
    MarginResult
    """
    plant, ts = _checked(design, plant, ts, method)
    if isinstance(plant, FrdPlant):
        return _frd_margins(design, plant, ts, method)
    fl = _factored(design, plant, ts, method, "margins")
    cl = fl.closed_loop_poles()
    cl = cl[np.lexsort((cl.imag, cl.real))]
    stable = is_stable(cl, ts)
    bad = cl[np.abs(cl) >= 1.0] if ts is not None else cl[cl.real >= 0.0]
    base = dict(observer=design.observer.name, wc=float(design.wc), wo=float(design.wo),
                wr=tuple(float(w) for w in design.wr), ts=ts, stable=stable,
                closed_loop_poles=tuple(complex(p) for p in cl), unstable_poles=tuple(complex(p) for p in bad),
                unstable_count=int(bad.size))
    if not stable:
        return MarginResult(**base)
    cr = _crossings(fl.zpk)
    return MarginResult(**base, **_crossing_margins(cr), **_disk_margins(fl.zpk), crossings=tuple(cr))


def _frd_margins(design: Design, plant: FrdPlant, ts: float | None, method: str) -> MarginResult:
    """:func:`margins` of a measured plant: crossings on the interpolated band, verdict by :func:`nyquist_count`."""
    count = nyquist_count(design, plant, ts, method)
    fl, _ = _frd_loop(design, plant, ts, method)
    n_in = int(np.sum((np.array(plant.w) >= fl.lo) & (np.array(plant.w) <= fl.hi)))
    parts = [f"measured response ({n_in} points in {fl.lo:.4g}..{fl.hi:.4g} rad/s), interpolated linearly in "
             "log w (log-magnitude and unwrapped phase) between the points; nothing outside the band is "
             f"extrapolated; stability by the Nyquist count with {plant.integrators} plant integrator(s) and "
             f"{plant.unstable_poles} unstable plant pole(s) as declared, {count.open_loop_unstable} open-loop "
             f"unstable and {count.integrators} integrator(s) in the loop"]
    if ts is not None:
        parts.append(f"sampled loop: the z-domain controller with the hold (1 - exp(-jwTs))/(jwTs) in front of "
                     f"the measured (continuous) response, aliasing above pi/Ts = {math.pi / ts:.4g} rad/s neglected")
    lo_db, hi_db = count.edge_gain_db
    if lo_db < _EDGE_DB and count.integrators > 0:
        parts.append(f"WARNING: |W| is only {lo_db:.1f} dB at the bottom of the band (the count assumes |W| > 1 "
                     "below it)")
    if hi_db > -_EDGE_DB:
        parts.append(f"WARNING: |W| is still {hi_db:.1f} dB at the top of the band (the count assumes |W| < 1 above "
                     "it)")
    if count.unstable < 0:
        parts.append(f"WARNING: the count is {count.unstable} (negative): the declared unstable_poles = "
                     f"{plant.unstable_poles} cannot be right for this response; no verdict")
    if count.residual > 0.05:
        parts.append(f"WARNING: the winding {count.winding:.3f} is not near an integer: the count is not reliable "
                     "(the response is too coarse near -1)")
    note = "; ".join(parts)
    stable = count.unstable == 0
    base = dict(observer=design.observer.name, wc=float(design.wc), wo=float(design.wo),
                wr=tuple(float(w) for w in design.wr), ts=ts, stable=stable, closed_loop_poles=(),
                unstable_poles=(), method="frd", note=note, unstable_count=max(count.unstable, 0))
    if not stable:
        return MarginResult(**base)
    cr = _crossings(fl)
    return MarginResult(**base, **_crossing_margins(cr), **_disk_margins(fl), crossings=tuple(cr))


def _crossing_margins(cr: list[Crossing]) -> dict:
    """The :class:`MarginResult` fields read off the crossings: gain, phase and delay margins, stable gain range."""
    gains = [c for c in cr if c.kind == "gain"]
    phases = [c for c in cr if c.kind == "phase"]
    w_gc = pm = gm_up = gm_lo = None
    if gains:
        g = min(gains, key=lambda c: abs(c.value))
        w_gc, pm = g.omega, g.value
        delay = min(math.radians(c.value % 360.0) / c.omega for c in gains)
        above = [c for c in phases if c.omega > w_gc]
        below = [c for c in phases if c.omega < w_gc]
        gm_up = above[0].value if above else math.inf
        gm_lo = below[-1].value if below else -math.inf
    else:  # |W| never crosses 1: no phase margin, no delay can destabilise through a crossing
        delay = math.inf
    interval_k = (max((c.value for c in phases if c.value < 0), default=-math.inf),
                  min((c.value for c in phases if c.value > 0), default=math.inf))
    return dict(gm_upper_db=gm_up, gm_lower_db=gm_lo, pm_deg=pm, w_gc=w_gc, gain_interval_db=interval_k,
                delay_margin_s=delay)


def _disk_margins(fac: _Factored) -> dict:
    """The :class:`MarginResult` fields of the balanced disk margin: α and the gain and phase variations it
    guarantees."""
    peak, wpeak = _disk(fac)
    alpha = 2.0 / peak
    lo_hi = ((1 - alpha / 2) / (1 + alpha / 2), (1 + alpha / 2) / (1 - alpha / 2) if alpha < 2 else math.inf)
    interval = (20 * math.log10(lo_hi[0]) if lo_hi[0] > 0 else -math.inf,
                20 * math.log10(lo_hi[1]) if math.isfinite(lo_hi[1]) else math.inf)
    return dict(disk_margin=alpha, disk_gain_interval_db=interval,
                disk_phase_deg=math.degrees(2 * math.atan(alpha / 2)), disk_omega=wpeak)


def paper_grid(wc: float) -> list[Design]:
    """The designs of the paper's Table 1 (wc = 10) or Table 2 (wc = 20): GPIO and RESO ωr ∈ {4, 16, 32}, ωo ∈
    {8, 16, 24}·ωc (12 designs), ordered by ωo, then GPIO before RESO, then ωr."""
    from ...design import as_design

    out = []
    for f in (8, 16, 24):
        out.append(as_design("gpio", wc=wc, wo=f * wc))
        for wr in (4.0, 16.0, 32.0):
            out.append(as_design("reso", wc=wc, wo=f * wc, wr=(wr,)))
    return out


# ---------------------------------------------------------------------------------------------------------------
# frequency responses of the closed-loop maps (for figures and tables)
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
    plant, ts = _checked(design, plant, ts, method)
    omega = np.asarray(omega, dtype=float)
    if np.any(~np.isfinite(omega)) or np.any(omega < 0):
        raise InputError("omega must contain finite frequencies >= 0 [rad/s]")
    if isinstance(plant, FrdPlant):
        gp, gc = _frd_maps(design, plant, omega, ts, method)
        fl, _ = _frd_loop(design, plant, ts, method)
        ph = fl.phase(omega) if omega.size else np.zeros(0)
        with np.errstate(divide="ignore", invalid="ignore"):
            w = gp * gc
            s = 1.0 / (1.0 + w)
        return ClosedLoopMaps(omega=omega, W=w, W_phase=ph, S=s, T=w * s, Ge=s, Gd=gp * s, Gn=gc * s, Gc=gc, Gp=gp)
    fp = _plant_parts(plant, ts, "closed_loop_maps").factored(ts)
    fc = _controller_part(design, ts, method).factored(ts)
    with np.errstate(divide="ignore", invalid="ignore"):
        gp, gc = fp.value(omega), fc.value(omega)
        w = gp * gc
        s = 1.0 / (1.0 + w)
    return ClosedLoopMaps(omega=omega, W=w, W_phase=fp.phase(omega) + fc.phase(omega), S=s, T=w * s, Ge=s,
                          Gd=gp * s, Gn=gc * s, Gc=gc, Gp=gp)


def _frd_maps(design: Design, plant: FrdPlant, omega: np.ndarray, ts: float | None,
              method: str) -> tuple[np.ndarray, np.ndarray]:
    """(Gp, Gc) of a measured plant on ``omega`` (within the band; with ``ts`` Gp includes the hold)."""
    gp = plant.frequency_response(omega)
    if ts is not None:
        if omega.size and np.max(omega) >= math.pi / ts:
            raise InputError(f"omega must be below the Nyquist frequency pi/ts = {math.pi / ts:g} rad/s")
        x = omega * ts / 2
        gp = gp * np.sinc(x / math.pi) * np.exp(-1j * x)
    with np.errstate(divide="ignore", invalid="ignore"):
        return gp, _controller_part(design, ts, method).response(omega)
