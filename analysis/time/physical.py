"""The physical plant as CasADi and NumPy functions: any chain (N discs) with the non-ideal effects of §2.1, or
the linear model of any other kind with an input limit. The right-hand side is the plant's
:meth:`~eadrc.design.plants.PlantBase.physical_model` (its structure, written once over scalar operations, and its
values); this module builds the simulator's functions from it.

Chain (:class:`~eadrc.design.plants.Chain`; state ``x = [θ1 … θN, ω1 … ωN]``, commanded torque τ, load torques
``l = [l1 … lN]``, spring torques ``s_i = κ_i (θ_i − θ_{i+1}) + d_i (ω_i − ω_{i+1})``)::

    τ_a   = sat(τ, ±τ_max) · (1 + r·sin(n·θ1 + φ))                   limit, then commutation ripple
    J1 ω1' = τ_a − c1 ω1 − s1 − fc1·tanh(ω1/ω_s) − k_c sin(n·θ1 + φ) + l1
    Ji ωi' = −ci ωi + s_{i−1} − s_i − fci·tanh(ωi/ω_s) + li            (1 < i < N; the last disc has no s_N)

For the ECP 205a (N = 3, no spring damping) this is eq. (1) with the effects listed below, term by term the
arithmetic of the three-disc model this module held before (the tests compare its Exp1–Exp4 metrics).

Transfer function (:class:`~eadrc.design.plants.TfPlant`; state of its ``matrices()``, the observable canonical
form), zeros/poles/gain and state space (``ZpkPlant``, ``SsPlant``: state of their ``matrices()``); one load, an
input disturbance ``l1`` in the input's unit::

    x' = A x + B (sat(u, ±u_max) + l1),    y = C x

Coulomb friction is smoothed by ``tanh(ω/ω_s)`` with ``ω_s =`` :data:`COULOMB_SMOOTHING` (slope
``fc/ω_s`` at ω = 0). The ripple uses the cogging harmonic and phase. The right-hand side is written once,
over scalar operations, and evaluated both on CasADi symbols (the simulator) and on floats (the plain
reference loop of the benchmark and tests). The measured output (disc ``sensor`` of a chain, ``C x`` of a TF)
and its time derivatives up to the observer's plant order (:func:`output_derivatives`: the "true" total
disturbance of the error model needs them) are CasADi expressions of the state.

A measured frequency response (``kind = "frd"``) has no model to simulate: every function here refuses it
(``plant.require_model``).

:data:`ECP205A_PHYSICAL` (:mod:`eadrc.design.plants.ecp205a`: its plant file) is the plant the experiments
simulate by default. The paper gives no numbers for its physical effects: **the file's values are assumptions**,
chosen to be plausible for an ECP 205a.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ...caching import cached
from ...design import InputError
from ...design._validate import integer_at_least, positive
from ...design.plants import PlantBase, kinds
from ...design.plants.base import PhysicalModel, PlantStructure
from ...design.plants.chain import COULOMB_SMOOTHING
from ...design.plants.ecp205a import ECP205A_PHYSICAL

__all__ = [
    "COULOMB_SMOOTHING",
    "ECP205A_PHYSICAL",
    "ScalarOps",
    "CASADI_OPS",
    "FLOAT_OPS",
    "simulable",
    "n_states",
    "n_loads",
    "rhs",
    "dynamics_function",
    "PlantStructure",
    "structure_of",
    "structure_sizes",
    "parameter_values",
    "parametric_rhs",
    "parametric_dynamics_function",
    "parametric_output_derivatives",
    "parametric_rk4_function",
    "measured_output",
    "output_derivatives",
    "output_derivatives_function",
    "fastest_rate",
    "min_substeps",
    "rk4_function",
    "energy",
    "accel_numpy",
]

@dataclass(frozen=True)
class ScalarOps:
    """Scalar functions the right-hand side needs, for one back end."""

    sin: Callable
    tanh: Callable
    clip: Callable  # (value, lo, hi)


CASADI_OPS = ScalarOps(sin=ca.sin, tanh=ca.tanh, clip=lambda v, lo, hi: ca.fmin(ca.fmax(v, lo), hi))
FLOAT_OPS = ScalarOps(sin=math.sin, tanh=math.tanh, clip=lambda v, lo, hi: min(max(v, lo), hi))


def simulable(plant) -> PlantBase:
    """``plant`` when it has a model to simulate (any plant kind but a measured response), else
    :class:`InputError` (a measured frequency response: "simulate needs a plant model")."""
    if not isinstance(plant, PlantBase):
        raise InputError(f"plant must be a plant description with a model (kind {', '.join(kinds())}; not frd), "
                         f"got {type(plant).__name__}")
    plant.require_model("simulate")
    return plant


@cached(maxsize=64)
def _model(plant: PlantBase) -> PhysicalModel:
    """``plant.physical_model()`` (cached: the scalar right-hand side reads it per call)."""
    return simulable(plant).physical_model()


def n_states(plant) -> int:
    """Length of the physical state: 2N for a chain of N discs, the order of a linear model."""
    return _model(simulable(plant)).structure.sizes[0]


def n_loads(plant) -> int:
    """Number of load inputs: one torque per disc of a chain, one input disturbance of a linear model."""
    return _model(simulable(plant)).structure.sizes[1]


def structure_of(plant) -> PlantStructure:
    """The :class:`~eadrc.design.plants.base.PlantStructure` of a plant with a model."""
    return _model(simulable(plant)).structure


def parameter_values(plant) -> np.ndarray:
    """The values of :attr:`PlantStructure.names` of ``plant`` (the inputs of its parametric functions)."""
    return np.array(_model(simulable(plant)).values, dtype=float)


def _entries(p) -> list:
    """The entries of a CasADi SX vector ``p`` as a list of scalars."""
    return [p[i] for i in range(p.numel())]


def rhs(plant, x: Sequence, tau, load: Sequence, ops: ScalarOps) -> list:
    """Time derivative of the physical state (a list of :func:`n_states` scalars of the back end of ``ops``);
    ``load`` has :func:`n_loads` entries."""
    m = _model(simulable(plant))
    return m.structure.rhs(m.values, x, tau, load, ops)


def parametric_rhs(structure: PlantStructure, p, x: Sequence, tau, load: Sequence) -> list:
    """:func:`rhs` on CasADi symbols with the plant's parameters the entries of the SX vector ``p``
    (:attr:`PlantStructure.names`; :func:`parameter_values` gives a plant's)."""
    return structure.rhs(_entries(p), x, tau, load, CASADI_OPS)


def _sx_inputs(nx: int, nl: int, n_params: int = 0):
    return ca.SX.sym("x", nx), ca.SX.sym("tau"), ca.SX.sym("load", nl), ca.SX.sym("p", n_params)


def dynamics_function(plant) -> ca.Function:
    """CasADi ``f(x[nx], tau, load[nl]) -> xdot[nx]`` (SX; :func:`n_states`, :func:`n_loads`)."""
    x, tau, load, _ = _sx_inputs(n_states(plant), n_loads(plant))
    return ca.Function("plant_rhs", [x, tau, load], [ca.vertcat(*rhs(plant, x, tau, load, CASADI_OPS))],
                       ["x", "tau", "load"], ["xdot"])


def structure_sizes(structure: PlantStructure) -> tuple[int, int]:
    """(states, loads) of a plant of this structure (:func:`n_states`, :func:`n_loads`)."""
    return structure.sizes


def parametric_dynamics_function(structure: PlantStructure) -> ca.Function:
    """CasADi ``f(x, tau, load, p) -> xdot`` of every plant of ``structure`` (``p``: :func:`parameter_values`)."""
    nx, nl = structure_sizes(structure)
    x, tau, load, p = _sx_inputs(nx, nl, len(structure.names))
    return ca.Function("plant_rhs_p", [x, tau, load, p], [ca.vertcat(*parametric_rhs(structure, p, x, tau, load))],
                       ["x", "tau", "load", "p"], ["xdot"])


def measured_output(plant, x: Sequence):
    """The true measured output of the state ``x`` (before quantisation and noise): θ_sensor of a chain, ``C x``
    of a linear model."""
    m = _model(simulable(plant))
    return m.structure.output(m.values, x)


def _lie_derivatives(structure: PlantStructure, p: Sequence, x, f, order: int) -> list:
    integer_at_least("order", order, 0)
    out = [structure.output(p, x)]
    for k in range(1, order + 1):
        known = structure.known_derivative(x, f, k)
        out.append(ca.jtimes(out[-1], x, f) if known is None else known)
    return out


def output_derivatives(plant, x, tau, load, order: int) -> list:
    """``[y, y', …, y^(order)]`` of the measured output as CasADi SX expressions of ``x`` (SX vector), ``tau``
    and ``load`` (held constant): Lie derivatives along the physical right-hand side.

    A chain's y' and y'' are the sensor disc's ω and ω' themselves; every higher one (and every one of a TF) is
    the directional derivative ``∂y^(k−1)/∂x · f(x, τ, l)`` (``casadi.jtimes``), exact on the nonlinear model.
    Below the relative degree y^(k) does not depend on τ, so holding τ is exact there; y^(order) at the
    relative degree is where τ enters.
    """
    plant = simulable(plant)
    m = _model(plant)
    return _lie_derivatives(m.structure, m.values, x, dynamics_function(plant)(x, tau, load), order)


def parametric_output_derivatives(structure: PlantStructure, x, tau, load, p, order: int) -> list:
    """:func:`output_derivatives` of every plant of ``structure``, its parameters the SX vector ``p``."""
    return _lie_derivatives(structure, _entries(p), x, parametric_dynamics_function(structure)(x, tau, load, p), order)


def output_derivatives_function(plant, order: int) -> ca.Function:
    """CasADi ``g(x, tau, load) -> [y, y', …, y^(order)]`` (:func:`output_derivatives`)."""
    nx, nl = n_states(plant), n_loads(plant)
    x = ca.SX.sym("x", nx)
    tau = ca.SX.sym("tau")
    load = ca.SX.sym("load", nl)
    return ca.Function("output_derivatives", [x, tau, load],
                       [ca.vertcat(*output_derivatives(plant, x, tau, load, order))], ["x", "tau", "load"], ["y"])


def fastest_rate(plant) -> float:
    """The fastest rate of the plant's dynamics [1/s]: the largest |eigenvalue| of the linear model's A and the
    rates of the physical model's nonlinear terms (a chain: the smoothed Coulomb friction's slope ``fc/(ω_s·J)``
    of each disc)."""
    plant = simulable(plant)
    A = plant.matrices()[0]
    rates = [float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0]
    return max([*rates, *plant.nonlinear_rates()])


def min_substeps(plant, ts: float) -> int:
    """Fewest RK4 steps per sample that keep RK4 stable on ``plant`` at ``ts``.

    RK4 is stable for |h·λ| up to ~2.8 on the real axis; with the bound 2.5 on the fastest rate
    (:func:`fastest_rate`: the linear model's poles and the smoothed Coulomb friction's slope).
    """
    return max(1, math.ceil(ts * fastest_rate(plant) / 2.5))


def rk4_function(plant, ts: float, substeps: int = 4) -> ca.Function:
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
                         f"fastest dynamics of the plant, {fastest_rate(plant):.4g} 1/s), got {substeps}")
    f = dynamics_function(plant)
    return _rk4(lambda x, tau, load: f(x, tau, load), n_states(plant), n_loads(plant), 0, h, substeps,
                "plant_rk4")


def parametric_rk4_function(structure: PlantStructure, ts: float, substeps: int = 4) -> ca.Function:
    """:func:`rk4_function` of every plant of ``structure``: ``F(x, tau, load, p) -> x(t + ts)`` (``p``:
    :func:`parameter_values`). RK4 stability is the caller's to check (:func:`min_substeps` of each plant)."""
    integer_at_least("substeps", substeps, 1)
    ts = positive("ts", ts)
    f = parametric_dynamics_function(structure)
    nx, nl = structure_sizes(structure)
    return _rk4(f, nx, nl, len(structure.names), ts / substeps, substeps, "plant_rk4_p")


def _rk4(f: Callable, nx: int, nl: int, n_params: int, h: float, substeps: int, name: str) -> ca.Function:
    x, tau, load, p = _sx_inputs(nx, nl, n_params)
    args = (tau, load, p) if n_params else (tau, load)
    xk = x
    for _ in range(substeps):
        k1 = f(xk, *args)
        k2 = f(xk + h / 2 * k1, *args)
        k3 = f(xk + h / 2 * k2, *args)
        k4 = f(xk + h * k3, *args)
        xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    names = ["x", "tau", "load", "p"][: len(args) + 1]
    return ca.Function(name, [x, *args], [xk], names, ["xnext"])


def energy(plant, x: np.ndarray) -> np.ndarray:
    """Mechanical energy ``½ Σ J_i ω_i² + ½ Σ κ_i (θ_i − θ_{i+1})²`` of chain states (… × 2N) [J]
    (:meth:`~eadrc.design.plants.Chain.energy`; other kinds have none)."""
    return simulable(plant).energy(x)


def accel_numpy(plant, x: Sequence[float], tau: float, load: Sequence[float]) -> list[float]:
    """Float evaluation of :func:`rhs` (the same definition), for plain-Python loops."""
    return rhs(plant, x, tau, load, FLOAT_OPS)
