"""The physical plant: any chain (N discs) with the non-ideal effects of §2.1, or a transfer function's linear
model with an input limit, as CasADi and NumPy functions.

Chain (:class:`~eadrc.design.plants.Chain`; state ``x = [θ1 … θN, ω1 … ωN]``, commanded torque τ, load torques
``l = [l1 … lN]``, spring torques ``s_i = κ_i (θ_i − θ_{i+1}) + d_i (ω_i − ω_{i+1})``)::

    τ_a   = sat(τ, ±τ_max) · (1 + r·sin(n·θ1 + φ))                   limit, then commutation ripple
    J1 ω1' = τ_a − c1 ω1 − s1 − fc1·tanh(ω1/ω_s) − k_c sin(n·θ1 + φ) + l1
    Ji ωi' = −ci ωi + s_{i−1} − s_i − fci·tanh(ωi/ω_s) + li            (1 < i < N; the last disc has no s_N)

For the ECP 205a (N = 3, no spring damping) this is eq. (1) with the effects listed below, term by term the
arithmetic of the three-disc model this module held before (the tests compare its Exp1–Exp4 metrics).

Transfer function (:class:`~eadrc.design.plants.TfPlant`; state of its ``matrices()``, the observable canonical
form, one load: an input disturbance ``l1`` in the input's unit)::

    x' = A x + B (sat(u, ±u_max) + l1),    y = C x

Coulomb friction is smoothed by ``tanh(ω/ω_s)`` with ``ω_s =`` :data:`COULOMB_SMOOTHING` (slope
``fc/ω_s`` at ω = 0). The ripple uses the cogging harmonic and phase. The right-hand side is written once,
over scalar operations, and evaluated both on CasADi symbols (the simulator) and on floats (the plain
reference loop of the benchmark and tests). The measured output (disc ``sensor`` of a chain, ``C x`` of a TF)
and its time derivatives up to the observer's plant order (:func:`output_derivatives`: the "true" total
disturbance of the error model needs them) are CasADi expressions of the state.

A measured frequency response (``kind = "frd"``) has no model to simulate: every function here refuses it
(``plant.require_model``).

:data:`ECP205A_PHYSICAL` holds the physical parameters used by the experiments. The paper gives no numbers
for them: **these values are assumptions**, chosen to be plausible for an ECP 205a (16000-count encoder as on
the ECP 205; ripple within the quoted 13 %; friction and cogging small against the ~0.5-1 N·m needed to
track the paper's 2.44 Hz reference).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ...design import Chain, InputError, Plant, TfPlant
from ...design._validate import integer_at_least, positive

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


def simulable(plant) -> Chain | TfPlant:
    """``plant`` when it has a model to simulate (a chain or a transfer function), else :class:`InputError`
    (a measured frequency response: "simulate needs a plant model")."""
    require = getattr(plant, "require_model", None)
    if require is None:
        raise InputError(f"plant must be a Chain or a TfPlant, got {type(plant).__name__}")
    require("simulate")
    if not isinstance(plant, (Chain, TfPlant)):
        raise InputError(f"plant must be a Chain or a TfPlant, got {type(plant).__name__}")
    return plant


def n_states(plant) -> int:
    """Length of the physical state: 2N for a chain of N discs, the denominator degree for a TF."""
    plant = simulable(plant)
    return 2 * plant.n_discs if isinstance(plant, Chain) else len(plant.den) - 1


def n_loads(plant) -> int:
    """Number of load inputs: one torque per disc of a chain, one input disturbance of a TF."""
    plant = simulable(plant)
    return plant.n_discs if isinstance(plant, Chain) else 1


@lru_cache(maxsize=64)
def _tf_matrices(plant: TfPlant) -> tuple[tuple[tuple[float, ...], ...], tuple[float, ...], tuple[float, ...]]:
    """``plant.matrices()`` as nested tuples of floats (the scalar right-hand side reads them per call)."""
    A, B, C = plant.matrices()
    return tuple(tuple(float(v) for v in row) for row in A), tuple(float(v) for v in B[:, 0]), tuple(
        float(v) for v in C[0])


def _dot(coeffs: Sequence[float], xs: Sequence):
    """``Σ coeffs[j]·xs[j]`` over the nonzero coefficients (a coefficient 1 adds ``xs[j]`` itself); 0.0 if none."""
    out = None
    for c, x in zip(coeffs, xs, strict=True):
        if _is_zero(c):
            continue
        term = x if isinstance(c, float) and c == 1.0 else c * x
        out = term if out is None else out + term
    return 0.0 if out is None else out


def _limited(limit, tau, ops: ScalarOps):
    return tau if limit is None else ops.clip(tau, -limit, limit)


def _is_zero(c) -> bool:
    """A float coefficient equal to 0 (a symbol never is: its value varies)."""
    return isinstance(c, (int, float)) and c == 0.0


@dataclass(frozen=True)
class PlantStructure:
    """What a simulation graph of a plant fixes, apart from its parameter values: the kind, the size, the sensor
    and which physical effects are present (their terms are in the graph or not). Plants of one structure share
    one parametric step function (:func:`parametric_rhs`, :func:`structure_of`, :func:`parameter_values`).

    ``n`` is the number of discs of a chain or the order of a TF; ``coupling`` and ``coulomb`` flag the nonzero
    spring dampings and Coulomb frictions of a chain, ``cogging`` and ``ripple`` its nonzero cogging amplitude
    and ripple fraction; ``limited`` and ``quantised`` an input limit and an encoder.
    """

    kind: str
    n: int
    sensor: int = 1
    limited: bool = False
    quantised: bool = False
    coupling: tuple[bool, ...] = ()
    coulomb: tuple[bool, ...] = ()
    cogging: bool = False
    ripple: bool = False

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the entries of :func:`parameter_values`, in order (1-based indices, as the plant's keys;
        a TF's ``a[i]``, ``b[i]`` are the first column of A and B of its ``matrices()``)."""
        n = self.n
        if self.kind == "chain":
            out = [f"inertias[{i + 1}]" for i in range(n)] + [f"stiffness[{i + 1}]" for i in range(n - 1)]
            out += [f"damping[{i + 1}]" for i in range(n)]
            out += [f"coupling_damping[{i + 1}]" for i in range(n - 1) if self.coupling[i]]
            out += [f"coulomb[{i + 1}]" for i in range(n) if self.coulomb[i]]
            if self.cogging:
                out.append("cogging_amplitude")
            if self.ripple:
                out.append("ripple_fraction")
            if self.cogging or self.ripple:
                out += ["cogging_harmonic", "cogging_phase"]
        else:
            out = [f"a[{i + 1}]" for i in range(n)] + [f"b[{i + 1}]" for i in range(n)]
        if self.limited:
            out.append("input_limit")
        if self.quantised:
            out.append("quantum")
        return tuple(out)

    def describe(self) -> str:
        """One phrase for error messages."""
        if self.kind == "tf":
            what = f"tf of order {self.n}"
        else:
            effects = [f"coupling {list(map(int, self.coupling))}", f"coulomb {list(map(int, self.coulomb))}"]
            effects += [k for k, v in (("cogging", self.cogging), ("ripple", self.ripple)) if v]
            what = f"{self.n}-disc chain, sensor {self.sensor}, {', '.join(effects)}"
        extras = [k for k, v in (("input limit", self.limited), ("encoder", self.quantised)) if v]
        return what + "".join(f", {k}" for k in extras)


def structure_of(plant) -> PlantStructure:
    """The :class:`PlantStructure` of a chain or TF plant."""
    plant = simulable(plant)
    common = dict(limited=plant.input_limit is not None, quantised=plant.encoder_counts is not None)
    if isinstance(plant, TfPlant):
        return PlantStructure("tf", len(plant.den) - 1, **common)
    return PlantStructure("chain", plant.n_discs, plant.sensor, coupling=tuple(c != 0.0 for c in
                          plant.coupling_damping), coulomb=tuple(c != 0.0 for c in plant.coulomb),
                          cogging=plant.cogging_amplitude != 0.0, ripple=plant.ripple_fraction != 0.0, **common)


@dataclass(frozen=True)
class _Fields:
    """The numbers (floats, or CasADi symbols of a parametric graph) the right-hand side reads."""

    inertias: tuple = ()
    stiffness: tuple = ()
    damping: tuple = ()
    coupling_damping: tuple = ()
    coulomb: tuple = ()
    cogging_amplitude: object = 0.0
    ripple_fraction: object = 0.0
    cogging_harmonic: object = 6
    cogging_phase: object = 0.0
    a: tuple = ()
    b: tuple = ()
    input_limit: object = None
    quantum: object = None


def _plant_fields(plant) -> _Fields:
    q = None if plant.encoder_counts is None else 2.0 * math.pi / plant.encoder_counts
    if isinstance(plant, TfPlant):
        A, B, _ = _tf_matrices(plant)
        return _Fields(a=tuple(row[0] for row in A), b=B, input_limit=plant.input_limit, quantum=q)
    return _Fields(plant.inertias, plant.stiffness, plant.damping, plant.coupling_damping, plant.coulomb,
                   plant.cogging_amplitude, plant.ripple_fraction, plant.cogging_harmonic, plant.cogging_phase,
                   input_limit=plant.input_limit, quantum=q)


def parameter_values(plant) -> np.ndarray:
    """The values of :attr:`PlantStructure.names` of ``plant`` (the inputs of its parametric functions)."""
    s, f = structure_of(plant), _plant_fields(plant)
    if s.kind == "chain":
        vals = [*f.inertias, *f.stiffness, *f.damping]
        vals += [c for c, on in zip(f.coupling_damping, s.coupling, strict=True) if on]
        vals += [c for c, on in zip(f.coulomb, s.coulomb, strict=True) if on]
        vals += [f.cogging_amplitude] if s.cogging else []
        vals += [f.ripple_fraction] if s.ripple else []
        vals += [float(f.cogging_harmonic), f.cogging_phase] if (s.cogging or s.ripple) else []
    else:
        vals = [*f.a, *f.b]
    vals += [f.input_limit] if s.limited else []
    vals += [f.quantum] if s.quantised else []
    return np.array(vals, dtype=float)


def _symbolic_fields(s: PlantStructure, p) -> _Fields:
    """:class:`_Fields` of the entries of the symbol vector ``p`` (:attr:`PlantStructure.names`); absent effects
    are the float 0 (their terms are left out, as for a plant without them)."""
    it = iter(p[i] for i in range(p.numel()))
    take = lambda k: tuple(next(it) for _ in range(k))  # noqa: E731
    masked = lambda mask: tuple(next(it) if on else 0.0 for on in mask)  # noqa: E731
    if s.kind == "chain":
        J, K, C = take(s.n), take(s.n - 1), take(s.n)
        Cc, Fc = masked(s.coupling), masked(s.coulomb)
        kc = next(it) if s.cogging else 0.0
        rf = next(it) if s.ripple else 0.0
        h, ph = take(2) if (s.cogging or s.ripple) else (6, 0.0)
        f = _Fields(J, K, C, Cc, Fc, kc, rf, h, ph)
    else:
        f = _Fields(a=take(s.n), b=take(s.n))
    lim = next(it) if s.limited else None
    q = next(it) if s.quantised else None
    return dataclasses.replace(f, input_limit=lim, quantum=q)


def _rhs(s: PlantStructure, p: _Fields, x: Sequence, tau, load: Sequence, ops: ScalarOps) -> list:
    """The right-hand side of the module docstring over the numbers of ``p`` (floats or symbols)."""
    if s.kind == "tf":
        n = s.n
        xs = [x[i] for i in range(n)]
        u = _limited(p.input_limit, tau, ops) + load[0]
        rows = [[p.a[i]] + [1.0 if j == i + 1 else 0.0 for j in range(1, n)] + [p.b[i]] for i in range(n)]
        return [_dot(rows[i], xs + [u]) for i in range(n)]
    n = s.n
    th = [x[i] for i in range(n)]
    w = [x[n + i] for i in range(n)]
    ws = COULOMB_SMOOTHING
    t = _limited(p.input_limit, tau, ops)
    sin_angle = ops.sin(p.cogging_harmonic * th[0] + p.cogging_phase) if (s.ripple or s.cogging) else 0.0
    if s.ripple:
        t = t * (1.0 + p.ripple_fraction * sin_angle)
    springs = []
    for i in range(n - 1):
        sp = p.stiffness[i] * (th[i] - th[i + 1])
        if s.coupling[i]:
            sp = sp + p.coupling_damping[i] * (w[i] - w[i + 1])
        springs.append(sp)
    out = []
    for i in range(n):
        m = t - p.damping[0] * w[0] if i == 0 else (-p.damping[i]) * w[i]
        if i > 0:
            m = m + springs[i - 1]
        if i < n - 1:
            m = m - springs[i]
        m = m + load[i]
        if s.coulomb[i]:
            m = m - p.coulomb[i] * ops.tanh(w[i] / ws)
        if i == 0 and s.cogging:
            m = m - p.cogging_amplitude * sin_angle
        out.append(m / p.inertias[i])
    return w + out


def rhs(plant, x: Sequence, tau, load: Sequence, ops: ScalarOps) -> list:
    """Time derivative of the physical state (a list of :func:`n_states` scalars of the back end of ``ops``);
    ``load`` has :func:`n_loads` entries."""
    plant = simulable(plant)
    return _rhs(structure_of(plant), _plant_fields(plant), x, tau, load, ops)


def parametric_rhs(structure: PlantStructure, p, x: Sequence, tau, load: Sequence) -> list:
    """:func:`rhs` on CasADi symbols with the plant's parameters the entries of the SX vector ``p``
    (:attr:`PlantStructure.names`; :func:`parameter_values` gives a plant's)."""
    return _rhs(structure, _symbolic_fields(structure, p), x, tau, load, CASADI_OPS)


def _sx_inputs(nx: int, nl: int, n_params: int = 0):
    return ca.SX.sym("x", nx), ca.SX.sym("tau"), ca.SX.sym("load", nl), ca.SX.sym("p", n_params)


def dynamics_function(plant) -> ca.Function:
    """CasADi ``f(x[nx], tau, load[nl]) -> xdot[nx]`` (SX; :func:`n_states`, :func:`n_loads`)."""
    x, tau, load, _ = _sx_inputs(n_states(plant), n_loads(plant))
    return ca.Function("plant_rhs", [x, tau, load], [ca.vertcat(*rhs(plant, x, tau, load, CASADI_OPS))],
                       ["x", "tau", "load"], ["xdot"])


def structure_sizes(structure: PlantStructure) -> tuple[int, int]:
    """(states, loads) of a plant of this structure (:func:`n_states`, :func:`n_loads`)."""
    return (2 * structure.n, structure.n) if structure.kind == "chain" else (structure.n, 1)


def parametric_dynamics_function(structure: PlantStructure) -> ca.Function:
    """CasADi ``f(x, tau, load, p) -> xdot`` of every plant of ``structure`` (``p``: :func:`parameter_values`)."""
    nx, nl = structure_sizes(structure)
    x, tau, load, p = _sx_inputs(nx, nl, len(structure.names))
    return ca.Function("plant_rhs_p", [x, tau, load, p], [ca.vertcat(*parametric_rhs(structure, p, x, tau, load))],
                       ["x", "tau", "load", "p"], ["xdot"])


def measured_output(plant, x: Sequence):
    """The true measured output of the state ``x`` (before quantisation and noise): θ_sensor of a chain, ``C x``
    of a TF."""
    plant = simulable(plant)
    if isinstance(plant, Chain):
        return x[plant.sensor - 1]
    C = _tf_matrices(plant)[2]
    return _dot(C, [x[i] for i in range(len(C))])


def _lie_derivatives(structure: PlantStructure, x, f, order: int) -> list:
    integer_at_least("order", order, 0)
    chain = structure.kind == "chain"
    out = [x[structure.sensor - 1] if chain else x[0]]  # a TF's C is e_1ᵀ (the observable canonical form)
    for k in range(1, order + 1):
        if chain and k <= 2:
            i = structure.n + structure.sensor - 1
            out.append(x[i] if k == 1 else f[i])
        else:
            out.append(ca.jtimes(out[-1], x, f))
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
    return _lie_derivatives(structure_of(plant), x, dynamics_function(plant)(x, tau, load), order)


def parametric_output_derivatives(structure: PlantStructure, x, tau, load, p, order: int) -> list:
    """:func:`output_derivatives` of every plant of ``structure``, its parameters the SX vector ``p``."""
    return _lie_derivatives(structure, x, parametric_dynamics_function(structure)(x, tau, load, p), order)


def output_derivatives_function(plant, order: int) -> ca.Function:
    """CasADi ``g(x, tau, load) -> [y, y', …, y^(order)]`` (:func:`output_derivatives`)."""
    nx, nl = n_states(plant), n_loads(plant)
    x = ca.SX.sym("x", nx)
    tau = ca.SX.sym("tau")
    load = ca.SX.sym("load", nl)
    return ca.Function("output_derivatives", [x, tau, load],
                       [ca.vertcat(*output_derivatives(plant, x, tau, load, order))], ["x", "tau", "load"], ["y"])


def fastest_rate(plant) -> float:
    """The fastest rate of the plant's dynamics [1/s]: the largest |eigenvalue| of the linear model's A and, for
    a chain, the smoothed Coulomb friction's slope ``fc/(ω_s·J)`` of each disc."""
    plant = simulable(plant)
    A = plant.matrices()[0]
    rates = [float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0]
    if isinstance(plant, Chain):
        rates += [fc / (COULOMB_SMOOTHING * J) for fc, J in zip(plant.coulomb, plant.inertias, strict=True)]
    return max(rates)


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


def energy(plant: Chain, x: np.ndarray) -> np.ndarray:
    """Mechanical energy ``½ Σ J_i ω_i² + ½ Σ κ_i (θ_i − θ_{i+1})²`` of chain states (… × 2N) [J]."""
    if not isinstance(plant, Chain):
        raise InputError(f"energy is defined for a chain plant, got kind {getattr(plant, 'kind', '?')!r}")
    x = np.asarray(x, dtype=float)
    n = plant.n_discs
    if x.shape[-1] != 2 * n:
        raise InputError(f"x must have {2 * n} states per row for a {n}-disc chain, got {x.shape[-1]}")
    th, w = np.moveaxis(x[..., :n], -1, 0), np.moveaxis(x[..., n:], -1, 0)
    kin = sum(J * wi**2 for J, wi in zip(plant.inertias, w, strict=True))
    pot = sum(k * (th[i] - th[i + 1]) ** 2 for i, k in enumerate(plant.stiffness))
    return 0.5 * (kin + pot)


def accel_numpy(plant, x: Sequence[float], tau: float, load: Sequence[float]) -> list[float]:
    """Float evaluation of :func:`rhs` (the same definition), for plain-Python loops."""
    return rhs(plant, x, tau, load, FLOAT_OPS)
