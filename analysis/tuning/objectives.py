"""The tuner's objectives (``objective=``; all normalised so that the start design scores 1 per term).

``rejection`` (default)
    ``m_ref + m_d + m_lf``: ``m_ref`` the mean of ``|S(jω)|²`` over ``[0.9, 1.1]·ω_ref`` (tracking at the
    reference frequency, robust to a ±10 % error in ω̂_r), ``m_d = |Gd(jω_d)|²`` with ``Gd = Gp S`` (input
    load to θ1), ``m_lf`` the mean of ``|S|²`` over ``[ω_lf/10, ω_lf]`` (low-frequency sensitivity).
``tracking``
    ``m_ref`` only.
``ise``
    ISE of the continuous linear closed loop (CasADi) for ``r = 0.5 sin(ω_ref t)`` from rest over 4.1 s
    (:func:`ise`), relative to the hand tuning.

Each objective is a class with ``terms(prob, v, ops)`` (numpy or CasADi, :mod:`.ops`); :func:`evaluate` is the
numpy evaluation of the spec's metrics and objective on a dense grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np
import sympy as sp

from ...caching import cached
from ...design import Design, InputError, ObserverStructure, controller_state_space_symbolic
from ...design.observer import b_0, omega_c, omega_o
from ...design.plants import LinearPlant
from .loop import Problem, char_poly, noise_weights, quantities
from .ops import NUMPY, ArrayOps
from .spec import TuneSpec

__all__ = ["Objective", "Rejection", "Tracking", "Ise", "OBJECTIVE_TYPES", "objective_of", "ise", "ISE_DT",
           "ISE_DOUBLINGS", "ISE_AMPLITUDE", "Evaluation", "evaluate"]


ISE_DT = 2.5e-4
"""RK4 step of the ISE objective [s]."""
ISE_DOUBLINGS = 14
"""The ISE horizon is ``2**ISE_DOUBLINGS`` RK4 steps (4.1 s)."""
ISE_AMPLITUDE = 0.5
"""Reference amplitude of the ISE objective [output unit] (the paper's 0.5 rad; the loop is linear, so it cancels
in the objective, which is relative to the start design's ISE)."""


@cached(maxsize=16)
def _ise_function(structure: ObserverStructure, plant: LinearPlant, w_ref: float) -> ca.Function:
    """ISE ∫_0^T e² dt of the continuous linear closed loop for ``r = A sin(ω_ref t)`` from rest, as a CasADi
    function of (ω_c, ω_o, ω_r…, b_0).

    The loop with the reference's exosystem is autonomous, ``z' = M z``, ``e = h z``. One RK4 step is the
    matrix ``Φ = Σ_{k<=4} (M dt)^k/k!``; the rectangle sum ``Σ_k (h Φ^k z_0)² dt`` over ``2^m`` steps is built
    by doubling (``Q ← Q + Φᵀ Q Φ``, ``Φ ← Φ²``), so the graph has m matrix products, not 16384 steps, and
    IPOPT gets its exact gradient. The controller states are scaled by ``ω_o^(1−i)`` (Theorem 1) so that the
    matrix entries stay within a few decades.
    """
    Ac, Bc, Cc, Dc = controller_state_space_symbolic(structure, structure.gains())
    N = structure.order
    args = (omega_c, omega_o, *structure.omega_r, b_0)
    f = sp.lambdify(args, list(Ac) + list(Bc) + list(Cc) + [Dc], modules=[{"sqrt": ca.sqrt}])
    sym = [ca.SX.sym(str(a)) for a in args]
    ent = [ca.SX(e) if not isinstance(e, ca.SX) else e for e in f(*sym)]
    A_c = ca.reshape(ca.vertcat(*ent[: N * N]), N, N).T
    B_c = ca.vertcat(*ent[N * N: N * N + N])
    C_c = ca.horzcat(*ent[N * N + N: N * N + 2 * N])
    D_c = ent[-1]
    scale = ca.vertcat(*[sym[1] ** (-i) for i in range(N)])  # x̃ = T x, T = diag(ω_o^(−i))
    A_c = (scale @ (1 / scale).T) * A_c  # T A T⁻¹ elementwise: A_ij · t_i / t_j
    B_c = scale * B_c
    C_c = C_c * (1 / scale).T
    Ap, Bp, Cp = plant.matrices()
    Cp = Cp.reshape(1, -1)
    n_p = Ap.shape[0]
    W = np.array([[0.0, w_ref], [-w_ref, 0.0]])
    ra = np.zeros((1, 2))
    ra[0, 0] = ISE_AMPLITUDE
    M = ca.vertcat(
        ca.horzcat(Ap - Bp @ Cp * D_c, Bp @ C_c, Bp @ ra * D_c),
        ca.horzcat(-B_c @ Cp, A_c, B_c @ ra),
        ca.horzcat(ca.DM.zeros(2, n_p + N), W),
    )
    h = ca.horzcat(-Cp, ca.DM.zeros(1, N), ra)
    n = n_p + N + 2
    X = M * ISE_DT
    X2 = X @ X
    Phi = ca.DM.eye(n) + X + X2 / 2 + X2 @ X / 6 + X2 @ X2 / 24
    Q = h.T @ h * ISE_DT
    for _ in range(ISE_DOUBLINGS):
        Q = Q + Phi.T @ Q @ Phi
        Phi = Phi @ Phi
    z0 = np.zeros(n)
    z0[-1] = 1.0  # w = (sin, cos)(ω t) at t = 0
    return ca.Function("ise", sym, [ca.bilin(Q, z0, z0)])


def ise(design: Design, w_ref: float | None = None) -> float:
    """The ISE objective's value for ``design`` (closed-form gains): ∫_0^T e² dt [output unit² s], T = 4.1 s.

    ``w_ref`` [rad/s]: the reference frequency (None: the tuner's default for the design's plant,
    :func:`~.resolve.resolve_spec`; the ECP 205a: 2π·2.44 rad/s)."""
    if design.poles is not None:
        raise InputError("design.poles must be None for ise (closed-form gains)")
    design.plant.require_model("the ISE objective")
    if w_ref is None:
        from .resolve import resolve_spec

        w_ref = resolve_spec(TuneSpec(), design.plant, design).w_ref
    fn = _ise_function(design.observer, design.plant, float(w_ref))
    return float(fn(design.wc, design.wo, *design.wr, design.b0))


class Objective:
    """The protocol of an objective: its terms at parameter values ``v`` (each divided by the hand tuning's)."""

    name: ClassVar[str]

    def __init__(self, spec: TuneSpec):
        self.spec = spec

    def terms(self, prob: Problem, v: dict, ops: ArrayOps = NUMPY) -> dict:
        """The objective's terms (floats with :data:`~.ops.NUMPY`, CasADi expressions with ``CASADI``)."""
        raise NotImplementedError


class Rejection(Objective):
    """``m_ref + m_d + m_lf`` (tracking at ω_ref, input-load rejection at ω_d, low-frequency sensitivity)."""

    name = "rejection"

    def terms(self, prob, v, ops=NUMPY):
        spec = self.spec
        ref = np.linspace(0.9 * spec.w_ref, 1.1 * spec.w_ref, 21)
        lf = np.logspace(math.log10(spec.w_lf / 10), math.log10(spec.w_lf), 11)
        return {"ref": ops.mean(quantities(prob, v, ref, ops).s),
                "d": ops.scalar(quantities(prob, v, np.array([spec.w_d]), ops).gd),
                "lf": ops.mean(quantities(prob, v, lf, ops).s)}


class Tracking(Rejection):
    """``m_ref`` only."""

    name = "tracking"

    def terms(self, prob, v, ops=NUMPY):
        return {"ref": super().terms(prob, v, ops)["ref"]}


class Ise(Objective):
    """ISE of the continuous closed loop for ``r = A sin(ω_ref t)`` (:func:`ise`)."""

    name = "ise"

    def terms(self, prob, v, ops=NUMPY):
        fn = _ise_function(prob.structure, prob.base.plant, float(self.spec.w_ref))
        wr = (v["wr"],) if prob.structure.n_resonances == 1 else tuple(prob.base.wr)
        return {"ise": ops.scalar(fn(v["wc"], v["wo"], *wr, v["b0"]))}


OBJECTIVE_TYPES: dict[str, type[Objective]] = {c.name: c for c in (Rejection, Tracking, Ise)}
"""The objectives by name (:data:`~.spec.OBJECTIVES`)."""


def objective_of(spec: TuneSpec) -> Objective:
    """The objective that ``spec`` names."""
    return OBJECTIVE_TYPES[spec.objective](spec)


@dataclass(frozen=True)
class Evaluation:
    """Frequency-domain metrics of one design under one spec (numpy, dense grid)."""

    disk_margin: float
    noise_gain_db: float
    noise_rms: float | None
    decay: float
    objective: float
    terms: dict


def dense_grid(spec: TuneSpec, n_dense: int = 20000, plant=None) -> np.ndarray:
    """``n_dense`` log points over :meth:`TuneSpec.band` (for an frd ``plant`` its measured points within the band
    as well)."""
    lo, hi = spec.band(plant)
    w = np.logspace(math.log10(lo), math.log10(hi), n_dense)
    if plant is not None and not plant.has_model:
        m = np.array(plant.w)
        w = np.union1d(w, m[(m >= lo) & (m <= hi)])
    return w


def evaluate(design: Design, spec: TuneSpec, n_dense: int = 20000) -> Evaluation:
    """The spec's metrics for ``design`` on a dense grid (numpy; same formulas as the NLP, independent grid).

    The formulas are those of the closed-form gains (all observer poles at −ω_o); a design with explicit
    ``poles`` is rejected (use :func:`~.verify.constraint_values`, which is numeric). A spec with fields that
    follow the plant is resolved against ``design`` (:func:`~.resolve.resolve_spec`). ``decay`` is nan for a plant
    without a model."""
    if design.poles is not None:
        raise InputError("design.poles must be None for evaluate (closed-form gains); use constraint_values")
    from .resolve import resolve_spec

    spec = resolve_spec(spec, design.plant, design)
    prob = Problem(spec.replace(free=("wo",)), design)
    v = prob.values([math.log(design.wo)])
    w = dense_grid(spec, n_dense, design.plant)
    q = quantities(prob, v, w)
    dm = 2.0 / math.sqrt(float(np.max(q.st)))
    hi = w >= (spec.noise_corner if spec.noise_corner is not None else math.inf)
    ng = 10 * math.log10(float(np.max(q.gn[hi]))) if np.any(hi) else -math.inf
    rms = None
    if spec.noise_std is not None:
        rms = spec.noise_std * math.sqrt(float(np.sum(noise_weights(spec, w) * q.gn)))
    decay = math.nan
    if design.plant.has_model:
        decay = float(-np.max(np.roots(np.array(char_poly(prob, v), float)).real))
    terms = objective_of(spec).terms(prob, v)
    return Evaluation(disk_margin=dm, noise_gain_db=ng, noise_rms=rms, decay=decay,
                      objective=float(sum(terms.values())), terms={k: float(x) for k, x in terms.items()})
