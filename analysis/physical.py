"""The physical three-disc plant: eq. (1) plus the non-ideal effects of §2.1, as CasADi and NumPy functions.

Model (state ``x = [θ1, θ2, θ3, ω1, ω2, ω3]``, commanded torque τ, load torques ``l = [l1, l2, l3]``)::

    τ_a  = sat(τ, ±τ_max) · (1 + r·sin(n·θ1 + φ))                    limit, then commutation ripple
    J1 ω1' = τ_a − c1 ω1 − κ1 (θ1 − θ2) − fc1·tanh(ω1/ω_s) − k_c sin(n·θ1 + φ) + l1
    J2 ω2' = −c2 ω2 + κ1 (θ1 − θ2) − κ2 (θ2 − θ3) − fc2·tanh(ω2/ω_s) + l2
    J3 ω3' = −c3 ω3 + κ2 (θ2 − θ3) − fc3·tanh(ω3/ω_s) + l3

Coulomb friction is smoothed by ``tanh(ω/ω_s)`` with ``ω_s =`` :data:`COULOMB_SMOOTHING` (slope
``fc/ω_s`` at ω = 0). The ripple uses the cogging harmonic and phase. The right-hand side is written once,
over scalar operations, and evaluated both on CasADi symbols (the simulator) and on floats (the plain
reference loop of the benchmark and tests).

:data:`ECP205A_PHYSICAL` holds the physical parameters used by the experiments. The paper gives no numbers
for them: **these values are assumptions**, chosen to be plausible for an ECP 205a (16000-count encoder as on
the ECP 205; ripple within the quoted 13 %; friction and cogging small against the ~0.5-1 N·m needed to
track the paper's 2.44 Hz reference).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..design import InputError, Plant
from ..design._validate import integer_at_least, positive

__all__ = [
    "COULOMB_SMOOTHING",
    "ECP205A_PHYSICAL",
    "ScalarOps",
    "CASADI_OPS",
    "FLOAT_OPS",
    "rhs",
    "dynamics_function",
    "min_substeps",
    "rk4_function",
    "energy",
    "accel_numpy",
]

COULOMB_SMOOTHING = 0.01
"""ω_s [rad/s] of the smooth Coulomb friction ``fc·tanh(ω/ω_s)``."""

ECP205A_PHYSICAL = Plant(
    coulomb=(0.010, 0.004, 0.004),  # assumed Coulomb torques [N·m] (bottom, middle, top)
    cogging_amplitude=0.004,  # assumed cogging amplitude k_c [N·m], n = 6 (paper: 2 × 3)
    cogging_harmonic=6,
    cogging_phase=0.0,
    ripple_fraction=0.05,  # assumed 5 % ripple (paper: up to 13 %)
    torque_limit=2.0,  # assumed drive limit [N·m]
    encoder_counts=16000,  # ECP 205 encoder: 16000 counts/rev
    noise_std=2e-5,  # assumed white sensor noise [rad] on top of quantisation (q/√12 ≈ 1.1e-4 rad)
)
"""ECP 205a nominal parameters (Appendix A) with assumed physical effects (see the module docstring)."""


@dataclass(frozen=True)
class ScalarOps:
    """Scalar functions the right-hand side needs, for one back end."""

    sin: Callable
    tanh: Callable
    clip: Callable  # (value, lo, hi)


CASADI_OPS = ScalarOps(sin=ca.sin, tanh=ca.tanh, clip=lambda v, lo, hi: ca.fmin(ca.fmax(v, lo), hi))
FLOAT_OPS = ScalarOps(sin=math.sin, tanh=math.tanh, clip=lambda v, lo, hi: min(max(v, lo), hi))


def rhs(plant: Plant, x: Sequence, tau, load: Sequence, ops: ScalarOps) -> list:
    """Time derivative of the physical state (a list of 6 scalars of the back end of ``ops``)."""
    th1, th2, th3, w1, w2, w3 = (x[i] for i in range(6))
    p = plant
    ws = COULOMB_SMOOTHING
    t = tau
    if p.torque_limit is not None:
        t = ops.clip(t, -p.torque_limit, p.torque_limit)
    sin_angle = ops.sin(p.cogging_harmonic * th1 + p.cogging_phase) if (
        p.ripple_fraction or p.cogging_amplitude) else 0.0
    if p.ripple_fraction:
        t = t * (1.0 + p.ripple_fraction * sin_angle)
    fc1, fc2, fc3 = p.coulomb
    s1 = p.kappa1 * (th1 - th2)
    s2 = p.kappa2 * (th2 - th3)
    m1 = t - p.c1 * w1 - s1 + load[0]
    m2 = -p.c2 * w2 + s1 - s2 + load[1]
    m3 = -p.c3 * w3 + s2 + load[2]
    if fc1:
        m1 = m1 - fc1 * ops.tanh(w1 / ws)
    if fc2:
        m2 = m2 - fc2 * ops.tanh(w2 / ws)
    if fc3:
        m3 = m3 - fc3 * ops.tanh(w3 / ws)
    if p.cogging_amplitude:
        m1 = m1 - p.cogging_amplitude * sin_angle
    return [w1, w2, w3, m1 / p.J1, m2 / p.J2, m3 / p.J3]


def dynamics_function(plant: Plant) -> ca.Function:
    """CasADi ``f(x[6], tau, load[3]) -> xdot[6]`` (SX)."""
    x = ca.SX.sym("x", 6)
    tau = ca.SX.sym("tau")
    load = ca.SX.sym("load", 3)
    return ca.Function("plant_rhs", [x, tau, load], [ca.vertcat(*rhs(plant, x, tau, load, CASADI_OPS))],
                       ["x", "tau", "load"], ["xdot"])


def min_substeps(plant: Plant, ts: float) -> int:
    """Fewest RK4 steps per sample that keep RK4 stable on ``plant`` at ``ts``.

    RK4 is stable for |h·λ| up to ~2.8 on the real axis; with the bound 2.5 on the fastest rate: the smoothed
    Coulomb friction's λ = fc/(ω_s·J) and the highest mode frequency.
    """
    lam = max([fc / (COULOMB_SMOOTHING * J) for fc, J in zip(plant.coulomb, (plant.J1, plant.J2, plant.J3),
                                                           strict=True)] + [max(plant.modes().frequencies)])
    return max(1, math.ceil(ts * lam / 2.5))


def rk4_function(plant: Plant, ts: float, substeps: int = 4) -> ca.Function:
    """CasADi ``F(x, tau, load) -> x(t + ts)``: classical RK4 with ``substeps`` equal steps, τ and loads held.

    Hand-written rather than CasADi's ``integrator`` so that the whole sampled loop stays one SX expression
    graph (``mapaccum`` over samples, no solver call per step). Its global error is O(h⁴) with
    ``h = ts/substeps`` on smooth dynamics. Measured at 1 ms / 4 substeps: the linear closed loop agrees with
    the exact ZOH sampled loop to ~2e-12 relative over 3 s; on the physical plant (tanh friction, limit) θ
    agrees with a 16-substep run to ~1e-5 relative over 5 s (the friction and limit kinks reduce the order).
    """
    integer_at_least("substeps", substeps, 1)
    ts = positive("ts", ts)
    h = ts / substeps
    need = min_substeps(plant, ts)
    if substeps < need:
        raise InputError(f"substeps must be >= {need} for this plant at ts={ts:g} s (RK4 stability with the "
                         f"friction slope and modes of the plant), got {substeps}")
    f = dynamics_function(plant)
    x = ca.SX.sym("x", 6)
    tau = ca.SX.sym("tau")
    load = ca.SX.sym("load", 3)
    xk = x
    for _ in range(substeps):
        k1 = f(xk, tau, load)
        k2 = f(xk + h / 2 * k1, tau, load)
        k3 = f(xk + h / 2 * k2, tau, load)
        k4 = f(xk + h * k3, tau, load)
        xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("plant_rk4", [x, tau, load], [xk], ["x", "tau", "load"], ["xnext"])


def energy(plant: Plant, x: np.ndarray) -> np.ndarray:
    """Mechanical energy ``½ Σ J_i ω_i² + ½ κ1 (θ1−θ2)² + ½ κ2 (θ2−θ3)²`` of states (… × 6) [J]."""
    x = np.asarray(x, dtype=float)
    th1, th2, th3, w1, w2, w3 = np.moveaxis(x, -1, 0)
    return 0.5 * (plant.J1 * w1**2 + plant.J2 * w2**2 + plant.J3 * w3**2
                  + plant.kappa1 * (th1 - th2) ** 2 + plant.kappa2 * (th2 - th3) ** 2)


def accel_numpy(plant: Plant, x: Sequence[float], tau: float, load: Sequence[float]) -> list[float]:
    """Float evaluation of :func:`rhs` (the same definition), for plain-Python loops."""
    return rhs(plant, x, tau, load, FLOAT_OPS)
