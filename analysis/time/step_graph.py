"""One sample of the sampled closed loop as a CasADi graph: the design's step program on SX symbols and the
physical plant's RK4 step (:func:`step_function`), its parametric twin (:func:`parametric_step_function`: the
plant's numbers an input), blocks of samples unrolled (:func:`block_function`) and the whole run as one graph
(:func:`loop_function`). The layout of ``z``, ``w`` and ``y`` is that of :mod:`eadrc.analysis.time.simulation`.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence

import casadi as ca
import numpy as np

from ...design import DiscreteDesign, StepOps, reset, step_program
from ...design._validate import integer_at_least
from ...design.program import STATUS_SATURATED
from .physical import (
    PlantStructure,
    measured_output,
    n_loads,
    n_states,
    output_derivatives,
    parametric_output_derivatives,
    parametric_rk4_function,
    rk4_function,
    simulable,
    structure_sizes,
)

__all__ = ["CASADI_STEP_OPS", "BLOCK", "step_function", "parametric_step_function", "initial_z", "loop_function",
           "block_function", "parametric_block_function"]


def _casadi_sat(_name: str, v, lo: float, hi: float):
    u = ca.fmin(ca.fmax(v, lo), hi)
    return u, ca.if_else(u != v, STATUS_SATURATED, 0)


def _casadi_branch(cond, then, orelse, _names):
    """Both sides evaluated, each output selected (``if_else``); equal constants are kept as they are."""
    const = (int, float)
    return tuple(a if isinstance(a, const) and isinstance(b, const) and a == b else ca.if_else(cond, a, b)
                 for a, b in zip(then(), orelse(), strict=True))


_REAL_MAX = sys.float_info.max
CASADI_STEP_OPS = StepOps(let=lambda _n, v: v, sat=_casadi_sat, within=lambda v, b: ca.logic_and(v >= -b, v <= b),
                          finite=lambda v: ca.logic_and(v >= -_REAL_MAX, v <= _REAL_MAX), branch=_casadi_branch)
"""The operations of :func:`~eadrc.design.program.step_program` on CasADi SX symbols."""


def _quantum(plant) -> float | None:
    return None if plant.encoder_counts is None else 2.0 * math.pi / plant.encoder_counts


def _sizes(dd: DiscreteDesign, plant) -> tuple[int, int, int, int]:
    """(nx, nl, n, N): plant states and loads, the observer's plant order and state count."""
    return n_states(plant), n_loads(plant), dd.design.observer.n, dd.order


def _true_disturbance(des, rs: Sequence, ys: Sequence, u):
    """``F = (r^(n) − y^(n)) + Σ_{j=n−1…1} k_{j+1} (r^(j) − y^(j)) + b_0 u`` of the error model (n = 2:
    ``(r̈ − ÿ) + k_2 (ṙ − ẏ) + b_0 u``)."""
    n = des.observer.n
    gains = des.controller_gains
    F = rs[n] - ys[n]
    for j in range(n - 1, 0, -1):
        F = F + float(gains[j]) * (rs[j] - ys[j])
    return F + des.b0 * u


def _step_outputs(dd: DiscreteDesign, nx: int, z, w, xp, y_true, q, rk4, derivs):
    """``(z⁺, y)`` of one sample (the module docstring), given the plant's pieces: its measured output
    ``y_true``, encoder quantum ``q`` (None: ideal), ``rk4(u, load)`` and ``derivs(u, load, order)``."""
    n, N = dd.design.observer.n, dd.order
    xc, u_last = z[nx:nx + N], z[nx + N]
    rs, noise, load = [w[i] for i in range(n + 1)], w[n + 1], w[n + 2:]
    ym = q * ca.floor(y_true / q + 0.5) if q is not None else y_true
    e_m = rs[0] - (ym + noise)
    out = step_program(dd, [xc[i] for i in range(N)], u_last, e_m, CASADI_STEP_OPS)
    u = out.u
    xnext = rk4(u, load)
    des = dd.design
    ys = derivs(u, load, max(n, 1))
    F_true = _true_disturbance(des, rs, ys, u)
    iF = des.observer.disturbance_index
    sat = ca.if_else(out.status == STATUS_SATURATED, 1.0, 0.0)
    y = ca.vertcat(xp, e_m, u, F_true, out.xhat[iF], out.xhat[0], sat, y_true, ys[1])
    # merge the subexpressions the RK4 stages repeat (e.g. the limited torque): ~5 % fewer VM instructions
    return ca.cse([ca.vertcat(xnext, *out.x, u), y])


def step_function(dd: DiscreteDesign, plant, substeps: int = 4) -> ca.Function:
    """CasADi ``f(z, w) -> (z⁺, y)`` of one sample; ``z = [x_plant(nx); x̄(N); u_last]`` (:func:`initial_z`),
    ``w = [r, r', …, r^(n), noise, l_1 … l_nl]``, ``y = [x_plant(nx), e_m, u, F, F̂, ê, saturated, y, y']`` (see
    the module docstring; the ECP 205a: ``w = [r, ṙ, r̈, noise, l1, l2, l3]``, ``y`` starting with θ1..3, ω1..3).

    The plant's numbers are constants of the graph; :func:`parametric_step_function` is the same arithmetic with
    them as an input (what :func:`simulate` and :func:`simulate_batch` evaluate; the tests compare the two)."""
    plant = simulable(plant)
    nx, nl, n, N = _sizes(dd, plant)
    rk4 = rk4_function(plant, dd.ts, substeps)
    z = ca.SX.sym("z", nx + N + 1)
    w = ca.SX.sym("w", n + 2 + nl)
    xp = z[:nx]
    outs = _step_outputs(dd, nx, z, w, xp, measured_output(plant, xp), _quantum(plant),
                         lambda u, load: rk4(xp, u, load),
                         lambda u, load, order: output_derivatives(plant, xp, u, load, order))
    return ca.Function("loop_step", [z, w], outs, ["z", "w"], ["z_next", "y"])


def parametric_step_function(dd: DiscreteDesign, structure: PlantStructure, substeps: int = 4) -> ca.Function:
    """:func:`step_function` of every plant of ``structure``: ``f(z, w, p) -> (z⁺, y)`` with the plant's
    parameters ``p`` (:func:`~eadrc.analysis.time.physical.parameter_values`) an input of the graph. Evaluated with a
    plant's ``p`` it gives the results of :func:`step_function` of that plant bit for bit (the same operations
    on the same numbers; a zero parameter multiplies instead of being left out, which changes nothing but the
    sign of an exact zero)."""
    nx, nl = structure_sizes(structure)
    n, N = dd.design.observer.n, dd.order
    z = ca.SX.sym("z", nx + N + 1)
    w = ca.SX.sym("w", n + 2 + nl)
    p = ca.SX.sym("p", len(structure.names))
    rk4 = parametric_rk4_function(structure, dd.ts, substeps)
    xp = z[:nx]
    ys0 = parametric_output_derivatives(structure, xp, 0.0, ca.SX.zeros(nl), p, 0)[0]
    q = p[-1] if structure.quantised else None
    outs = _step_outputs(dd, nx, z, w, xp, ys0, q, lambda u, load: rk4(xp, u, load, p),
                         lambda u, load, order: parametric_output_derivatives(structure, xp, u, load, p, order))
    return ca.Function("loop_step_p", [z, w, p], outs, ["z", "w", "p"], ["z_next", "y"])


def initial_z(dd: DiscreteDesign, e0: float, plant=None) -> np.ndarray:
    """The loop state of :func:`step_function` at rest: plant at zero, the controller's bumpless start for the
    first measured error ``e0`` and a zero command (``[0]*nx + x̄ + [u]``; ``plant`` default: the design's)."""
    st = reset(dd, e0, 0.0)
    nx = n_states(dd.design.plant if plant is None else plant)
    return np.concatenate([np.zeros(nx), st.x, [st.u]])


def loop_function(dd: DiscreteDesign, plant, n_steps: int, substeps: int = 4) -> ca.Function:
    """The whole run as one CasADi Function ``F(z0, W[nw × n]) -> (Z[nz × n], Y[ny × n])`` (mapaccum; the sizes
    of :func:`step_function`)."""
    return step_function(dd, plant, substeps).mapaccum("loop", int(n_steps))


BLOCK = 10
"""Samples per evaluation of the interpreted step block (see :func:`block_function`)."""


def block_function(dd: DiscreteDesign, plant, substeps: int = 4, block: int = BLOCK) -> ca.Function:
    """``block`` samples of :func:`step_function` unrolled into one SX function ``g(z, w[nw·block]) -> (z⁺,
    y[ny·block])`` (samples stacked one after the other).

    Each sample is the same arithmetic as :func:`step_function` (the results are identical bit for bit); the
    SX virtual machine then runs ``block`` samples per call, which divides the per-call cost of the
    ``mapaccum`` around it by ``block``."""
    integer_at_least("block", block, 1)
    f = step_function(dd, plant, substeps)
    nw = f.size1_in(1)
    z = ca.SX.sym("z", f.size1_in(0))
    w = ca.SX.sym("w", nw * block)
    zk, ys = z, []
    for k in range(block):
        zk, y = f(zk, w[nw * k:nw * k + nw])
        ys.append(y)
    return ca.Function("loop_block", [z, w], [zk, ca.vertcat(*ys)], ["z", "w"], ["z_next", "y"])


def parametric_block_function(dd: DiscreteDesign, structure: PlantStructure, substeps: int = 4,
                              block: int = BLOCK) -> ca.Function:
    """:func:`block_function` of every plant of ``structure``: ``g(zp, w[nw·block]) -> (zp⁺, y[ny·block])`` with
    ``zp = [z; p]``, the loop state followed by the plant's parameters (:func:`parametric_step_function`), which
    the block passes through unchanged (so that a ``mapaccum`` over blocks carries them)."""
    integer_at_least("block", block, 1)
    f = parametric_step_function(dd, structure, substeps)
    nz, nw, n_p = f.size1_in(0), f.size1_in(1), f.size1_in(2)
    zp = ca.SX.sym("zp", nz + n_p)
    w = ca.SX.sym("w", nw * block)
    zk, p, ys = zp[:nz], zp[nz:], []
    for k in range(block):
        zk, y = f(zk, w[nw * k:nw * k + nw], p)
        ys.append(y)
    return ca.Function("loop_block_p", [zp, w], [ca.vertcat(zk, p), ca.vertcat(*ys)], ["zp", "w"],
                       ["zp_next", "y"])
