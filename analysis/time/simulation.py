"""Sampled closed loop: the design's discrete controller on the physical plant, as one CasADi graph.

The plant is any chain or transfer function (:mod:`eadrc.analysis.time.physical`: a chain's physical model, a TF's
linear model with its input limit); ``y`` is its measured output (θ_sensor of a chain). Per sample ``k``
(``t_k = k·Ts``)::

    y_m  = q·round(y/q) + n_k             encoder quantisation (q = 2π/counts, if set) and seeded white noise
    e_m  = r_k − y_m
    u_k  = step_program(dd, x̄, u_{k−1}, e_m)   the design stage's one step definition, on CasADi symbols
    x(t_{k+1}) = RK4(x(t_k), u_k, l_k)     physical plant (limit, ripple, friction, cogging, loads) over Ts

The step function is ``mapaccum``-ed over the samples: :func:`loop_function` is the whole run as one CasADi
graph (differentiable); :func:`simulate` evaluates the same arithmetic (bit-identical) with :data:`BLOCK`
samples unrolled per SX function (:func:`block_function`, run by CasADi's SX virtual machine; no compiler
needed), in chunks of samples, carrying the state (cheaper to build than one long graph, and the caller can
follow the progress: ``progress=callback``). Arrays go in and out through CasADi's buffer interface, without conversion.
Load torques are sampled at ``t_k`` and held over the sample. The step's checks run too (a sample beyond
``e_max`` is rejected, a non-finite state reset; :mod:`eadrc.design.program`): the state ``z`` carries the last
command, which such a sample holds, as the Python reference and the C code do.

Metrics (:class:`Metrics`) use the true error ``e = r − y`` (not the measured one). The steady-state window
is the second half of the run unless ``ss_start`` is given; the control-noise RMS is the RMS, over the
steady-state window, of τ high-passed above ``noise_corner_hz`` (default :data:`NOISE_CORNER_HZ`; 4th-order
Butterworth, zero-phase).

Layout of one sample (plant of ``nx`` states and ``nl`` loads, observer of plant order n and N states):
``z = [x_plant(nx); x̄(N); u_last]``, inputs ``w = [r, r', …, r^(n), noise, l_1 … l_nl]``, outputs ``y =
[x_plant(nx), e_m, u, F, F̂, ê, saturated, y, y']`` (for the ECP 205a: 7 inputs and the first 12 outputs as
before, plus y and y').
"""

from __future__ import annotations

import math
import sys
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.integrate
import scipy.signal

from ...caching import cached
from ...design import Chain, DiscreteDesign, InputError, StepOps, reset, step, step_program
from ...design._validate import finite, instance_of, integer_at_least, positive
from ...design.program import STATUS_SATURATED
from .physical import (
    PlantStructure,
    accel_numpy,
    measured_output,
    min_substeps,
    n_loads,
    n_states,
    output_derivatives,
    output_derivatives_function,
    parameter_values,
    parametric_output_derivatives,
    parametric_rk4_function,
    rk4_function,
    simulable,
    structure_of,
    structure_sizes,
)
from .references import Reference, samples

__all__ = [
    "NOISE_CORNER_HZ",
    "Load",
    "step_load",
    "Metrics",
    "SimResult",
    "BLOCK",
    "MAX_KEYS_PER_DESIGN",
    "MAX_CHUNK_FUNCTIONS",
    "step_function",
    "block_function",
    "loop_function",
    "initial_z",
    "chunk_calls",
    "cached_lengths",
    "clear_cache",
    "simulate",
    "simulate_batch",
    "BatchResult",
    "BATCH_GROUP",
    "MAX_DESIGNS",
    "parametric_step_function",
    "parametric_block_function",
    "simulate_plain",
    "compute_metrics",
]

NOISE_CORNER_HZ = 50.0
"""Default corner [Hz] above which τ counts as control noise (the ECP 205a: 20× its 2.44 Hz reference, below the
observer poles); :func:`simulate` takes another (the experiments use max(50 Hz, 20× the reference frequency))."""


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


@dataclass(frozen=True)
class Load:
    """A load on one disc of a chain (``disc`` 1 is the driven one; a torque in N·m) or, with ``disc`` 1, the
    input disturbance of a TF plant (in its input's unit): ``fn(t) -> value``. :func:`simulate` checks ``disc``
    against the plant (1 … N for a chain of N discs, 1 for a TF)."""

    disc: int
    fn: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    name: str = "load"

    def __post_init__(self) -> None:
        integer_at_least("disc", self.disc, 1)


def step_load(disc: int, torque: float, t_on: float, t_off: float = math.inf, unit: str = "N·m") -> Load:
    """A load ``torque`` (in ``unit``, the plant's input unit) on ``disc`` for ``t_on <= t < t_off``."""
    integer_at_least("disc", disc, 1)
    torque, t_on, t_off = finite("torque", torque), finite("t_on", t_on), float(t_off)
    if not t_off > t_on:
        raise InputError(f"t_off must be > t_on, got t_on={t_on!r}, t_off={t_off!r}")
    return Load(disc, lambda t: np.where((t >= t_on) & (t < t_off), torque, 0.0),
                f"{torque:g} {unit} step on disc {disc} at {t_on:g} s")


@dataclass(frozen=True)
class Metrics:
    """Scalar figures of one run (true error e = r − y, command τ = u). Units for the ECP 205a (output rad, input
    N·m, order n = 2); another plant's follow its output and input units and its order (:func:`eadrc.export.units_for`).

    Attributes
    ----------
    rms_error, max_error : float
        RMS and max |e| over the whole run [rad].
    rms_error_ss, max_error_ss : float
        The same over the steady-state window [rad].
    iae, ise : float
        ∫|e| dt [rad·s], ∫e² dt [rad²·s] over the whole run.
    control_rms : float
        RMS of τ over the whole run [N·m].
    control_noise_rms : float
        RMS over the steady-state window of τ high-passed above the noise corner [N·m].
    energy : float
        ∫τ² dt over the whole run [N²·m²·s].
    est_error_rms : float
        RMS of the estimation error e − ê over the steady-state window [rad].
    disturbance_error_rms : float
        RMS of F − F̂ over the steady-state window [rad/s^n].
    saturated_fraction : float
        Fraction of samples where the command was saturated.
    """

    rms_error: float
    max_error: float
    rms_error_ss: float
    max_error_ss: float
    iae: float
    ise: float
    control_rms: float
    control_noise_rms: float
    energy: float
    est_error_rms: float
    disturbance_error_rms: float
    saturated_fraction: float

    def to_dict(self) -> dict[str, float | None]:
        """Plain dict (JSON); a metric that is not defined (NaN, e.g. the control noise when the sampling is
        too slow to separate it above the corner) is None."""
        return {k: (float(v) if math.isfinite(v) else None) for k, v in self.__dict__.items()}


@dataclass(frozen=True, eq=False)
class SimResult:
    """One closed-loop run, sampled at ``t_k`` (arrays of length M).

    ``theta``/``omega`` are M × N (a chain of N discs: every disc's angle and speed; a TF: M × 1, its output y
    and y'); ``x`` the plant state (M × nx), ``y`` the true measured output. ``e`` is the true error r − y,
    ``e_meas`` the one the controller saw; ``u`` the (saturated) command; ``F_true`` the total disturbance of the
    error model ``e^(n) + k_n e^(n−1) + … + k_2 ė = −b_0 τ + F`` evaluated on the plant, ``F_hat`` and ``e_hat``
    the observer's corrected estimates x̂. ``kind`` is the plant's (``chain`` or ``tf``).
    """

    t: np.ndarray
    r: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    e: np.ndarray
    e_meas: np.ndarray
    u: np.ndarray
    F_true: np.ndarray
    F_hat: np.ndarray
    e_hat: np.ndarray
    metrics: Metrics
    ts: float
    ss_start: float
    x: np.ndarray | None = None
    y: np.ndarray | None = None
    kind: str = "chain"

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the plant signals of :meth:`to_dict`: ``theta1 … thetaN, omega1 … omegaN`` of a chain, ``y,
        y_d1`` of a TF."""
        if self.kind == "chain":
            n = self.theta.shape[1]
            return tuple(f"{k}{i + 1}" for k in ("theta", "omega") for i in range(n))
        return ("y", "y_d1")

    def to_dict(self) -> dict:
        """Plain data (JSON, CSV): ``ts``, ``ss_start``, ``metrics`` (:meth:`Metrics.to_dict`) and ``signals``,
        each a list of floats: t, r, the plant signals (:attr:`output_names`), e, e_meas, u, F_true, F_hat,
        e_hat."""
        cols = [self.theta[:, i] for i in range(self.theta.shape[1])] + [self.omega[:, i]
                                                                         for i in range(self.omega.shape[1])]
        per_disc = dict(zip(self.output_names, cols, strict=True))
        arrays = {"t": self.t, "r": self.r, **per_disc, "e": self.e, "e_meas": self.e_meas, "u": self.u,
                  "F_true": self.F_true, "F_hat": self.F_hat, "e_hat": self.e_hat}
        return {"ts": self.ts, "ss_start": self.ss_start, "metrics": self.metrics.to_dict(),
                "signals": {k: v.tolist() for k, v in arrays.items()}}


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
MAX_KEYS_PER_DESIGN = 8
"""Most (plant structure, substeps, jit) entries :func:`simulate` keeps built per design (least recently used
dropped)."""
MAX_CHUNK_FUNCTIONS = 16
"""Most ``mapaccum`` lengths :func:`simulate` keeps built per entry (least recently used dropped)."""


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


@dataclass(frozen=True, eq=False)
class _ChunkFunctions:
    """The parametric block function of one (design, plant structure, substeps, jit), ``size`` samples per call,
    and its ``mapaccum`` per length in blocks (at most :data:`MAX_CHUNK_FUNCTIONS`, least recently used dropped
    first), and the ``map`` over samples of those (:func:`simulate_batch`)."""

    block: ca.Function
    size: int
    maps: OrderedDict = field(default_factory=OrderedDict)
    batch: OrderedDict = field(default_factory=OrderedDict)

    def mapaccum(self, blocks: int) -> ca.Function:
        """The ``mapaccum`` of ``blocks`` calls of the block function (built on first use)."""
        if blocks in self.maps:
            self.maps.move_to_end(blocks)
        else:
            self.maps[blocks] = self.block.mapaccum("loop", blocks, 1, {"base": 2})
            while len(self.maps) > MAX_CHUNK_FUNCTIONS:
                self.maps.popitem(last=False)
        return self.maps[blocks]

    def batch_map(self, blocks: int, samples: int) -> ca.Function:
        """:meth:`mapaccum` of ``blocks`` mapped over ``samples`` plants side by side (CasADi ``map``, serial:
        each sample is the same arithmetic as alone)."""
        key = (blocks, samples)
        if key in self.batch:
            self.batch.move_to_end(key)
        else:
            self.batch[key] = self.mapaccum(blocks).map(samples, "serial")
            while len(self.batch) > MAX_CHUNK_FUNCTIONS:
                self.batch.popitem(last=False)
        return self.batch[key]


MAX_DESIGNS = 16
"""Most designs :func:`simulate` and :func:`simulate_batch` keep built functions for (least recently used
dropped)."""


@cached(maxsize=MAX_DESIGNS)
def _design_entries(dd: DiscreteDesign) -> OrderedDict[tuple, _ChunkFunctions]:
    """The built functions of one design, by (plant structure, substeps, jit), least recently used first; kept
    under the design's value, so that equal designs (e.g. the copies a distributed run sends to a worker with
    each task) share them."""
    return OrderedDict()


def _chunk_functions(dd: DiscreteDesign, structure: PlantStructure, substeps: int, jit: bool) -> _ChunkFunctions:
    """Parametric block function and its ``mapaccum`` per length, built (and JIT-compiled) once per design and
    plant structure.

    The plant's numbers are an input, so every plant of one structure (a sweep over parameters) reuses the
    functions, as does a sweep over seeds, references or loads. The cache is keyed by the design's value and
    bounded: at most :data:`MAX_DESIGNS` designs, :data:`MAX_KEYS_PER_DESIGN` (structure, substeps, jit) entries
    per design and :data:`MAX_CHUNK_FUNCTIONS` mapaccum lengths per entry, least recently used dropped first."""
    per_dd = _design_entries(dd)
    key = (structure, int(substeps), bool(jit))
    if key in per_dd:
        per_dd.move_to_end(key)
        return per_dd[key]
    if jit:
        # compile one sample: the C compiler's time grows with the code, the compiled call overhead is small
        f = parametric_block_function(dd, structure, substeps, 1)
        f = ca.Function("loop_block_jit", f.sx_in(), f.call(f.sx_in()),
                        {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O1"], "verbose": False}})
        entry = _ChunkFunctions(f, 1)
    else:
        entry = _ChunkFunctions(parametric_block_function(dd, structure, substeps, BLOCK), BLOCK)
    per_dd[key] = entry
    while len(per_dd) > MAX_KEYS_PER_DESIGN:
        per_dd.popitem(last=False)
    return entry


def clear_cache() -> None:
    """Drop every function :func:`simulate` and :func:`simulate_batch` keep built (the next run builds again)."""
    _design_entries.cache_clear()


def cached_lengths(dd: DiscreteDesign) -> list[int]:
    """What :func:`simulate` keeps built for ``dd``: per (plant structure, substeps, jit) entry, least recently used
    first, the number of ``mapaccum`` lengths (at most :data:`MAX_KEYS_PER_DESIGN` entries of at most
    :data:`MAX_CHUNK_FUNCTIONS` each; empty when nothing is cached)."""
    return [len(entry.maps) for entry in (_design_entries.lookup(dd) or {}).values()]


def chunk_calls(n_blocks: int, chunk_blocks: int) -> list[int]:
    """Lengths (in blocks) of the successive ``mapaccum`` calls of one run of ``n_blocks`` blocks: full chunks
    of ``chunk_blocks``, then the rest in decreasing powers of two (so that any run length needs at most
    1 + log2(chunk_blocks) distinct mapaccum functions)."""
    sizes = [chunk_blocks] * (n_blocks // chunk_blocks)
    rest = n_blocks % chunk_blocks
    while rest:
        p = 1 << (rest.bit_length() - 1)
        sizes.append(p)
        rest -= p
    return sizes


def _samples_count(duration: float, ts: float) -> int:
    duration = positive("duration", duration)
    n = int(round(duration / ts))
    if n < 2:
        raise InputError(f"duration must cover at least 2 samples of ts={ts:g} s, got {duration!r}")
    return n


def _as_reference(reference) -> Reference:
    if isinstance(reference, Reference):
        return reference
    arr = np.asarray(reference, dtype=float)
    if arr.ndim == 2 and arr.shape[0] == 2:
        return samples(arr[0], arr[1])
    raise InputError("reference must be a Reference or a 2 × M array of (t, r) samples")


def _inputs(dd, plant, reference, loads, n, seed):
    nx, nl, order, _ = _sizes(dd, plant)
    t = np.arange(n) * dd.ts
    rs = _as_reference(reference).derivatives(t, max(order, 2))[: order + 1]
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, plant.noise_std, n) if plant.noise_std > 0 else np.zeros(n)
    L = np.zeros((nl, n))
    for ld in loads or ():
        instance_of("loads", ld, Load, "Load objects (see step_load)")
        if ld.disc > nl:
            what = f"a disc index in [1, {nl}] for this {nl}-disc chain" if isinstance(plant, Chain) else (
                "1 (the input disturbance) for a tf plant")
            raise InputError(f"load disc must be {what}, got {ld.disc}")
        L[ld.disc - 1] += np.broadcast_to(np.asarray(ld.fn(t), dtype=float), (n,))
    return t, np.vstack([*rs, noise, L])


def simulate(dd: DiscreteDesign, plant, reference, duration: float, *, seed: int = 0,
             loads: Sequence[Load] | None = None, substeps: int | None = None, ss_start: float | None = None,
             progress: Callable[[float], None] | None = None, chunk: int = 2000, jit: bool = False,
             noise_corner_hz: float = NOISE_CORNER_HZ) -> SimResult:
    """Simulate the sampled closed loop of ``dd`` on the physical ``plant`` for ``duration`` seconds.

    Parameters
    ----------
    dd : DiscreteDesign
        The controller (its ``design.b0`` may differ from the plant's high-frequency gain: that is the b_0
        mismatch).
    plant : Chain or TfPlant
        The simulated plant with its physical effects (e.g. :data:`~eadrc.analysis.time.physical.ECP205A_PHYSICAL`;
        a TF: its linear model with input limit, quantisation and noise). A measured response (frd) is refused.
    reference : Reference or array (2 × M of t, r)
        y*(t), in the output's unit; it must give derivatives up to the observer's plant order n.
    duration : float
        Run length [s], > 0.
    seed : int
        Seed of the sensor noise (``numpy.random.default_rng``); runs are reproducible bit for bit.
    loads : sequence of Load
        Load torques on the discs of a chain, the input disturbance (disc 1) of a TF (e.g. :func:`step_load`).
    substeps : int or None
        RK4 steps per sample; None: 4, or more when RK4 stability on ``plant`` at this Ts needs more
        (:func:`~eadrc.analysis.time.physical.min_substeps`).
    ss_start : float or None
        Start of the steady-state window [s] (default: half the run).
    progress : callable or None
        Called after each chunk with the fraction of the run done, in (0, 1]; the last call is with 1.0.
        The library prints nothing (the command line prints the fraction when stderr is a terminal).
    chunk : int
        Samples per ``mapaccum`` call (rounded down to a multiple of :data:`BLOCK`). The run is evaluated
        chunk by chunk, carrying the state (the same arithmetic as the single graph of :func:`loop_function`,
        bit for bit; building one 20000-sample graph costs more than evaluating it, and fewer calls measured
        no faster). The built functions are cached per (design, plant), bounded (:func:`cached_lengths`).
    jit : bool
        Compile the step function to C first (CasADi's JIT through the system C compiler, ~0.3 s once per
        design and plant; the evaluation is then ~2-3x faster). Needs a C compiler; the default does not.
    noise_corner_hz : float
        Corner [Hz] of the control-noise metric (:class:`Metrics`).
    """
    plant = simulable(plant)
    noise_corner_hz = positive("noise_corner_hz", noise_corner_hz)
    n = _samples_count(duration, dd.ts)
    if substeps is None:
        substeps = max(4, min_substeps(plant, dd.ts))
    if ss_start is not None and not 0 <= float(ss_start) < (n - 1) * dd.ts:
        raise InputError(f"ss_start must be in [0, {(n - 1) * dd.ts:g}) s, got {ss_start!r}")
    t, W = _inputs(dd, plant, reference, loads, n, seed)
    z0 = np.concatenate([initial_z(dd, W[0, 0], plant), parameter_values(plant)])
    chunk = integer_at_least("chunk", chunk, 1)
    entry = _chunk_functions(dd, structure_of(plant), substeps, jit)
    Y = _evaluate(entry, z0[None, :], W[None], chunk, progress or None)[0]
    return _result(dd, plant, t, W[0], Y, ss_start, noise_corner_hz)


def _evaluate(entry: _ChunkFunctions, Z0: np.ndarray, W: np.ndarray, chunk: int,
              progress: Callable[[float], None] | None) -> np.ndarray:
    """The outputs ``Y`` (S × ny × n) of S runs side by side with inputs ``W`` (S × nw × n) from the states ``Z0``
    (S × nzp: each run's loop state and plant parameters), chunk by chunk. One run is the ``mapaccum`` over
    blocks; several are its CasADi ``map`` over the runs (each run the same arithmetic as alone)."""
    S, nw, n = W.shape
    K = entry.size
    ny = entry.block.size1_out(1) // K
    nzp = Z0.shape[1]
    n_blocks = -(-n // K)
    # column-major flat buffers: the samples of a chunk are one contiguous slice of W and of Y per run, passed
    # to CasADi's buffer interface without conversion (the last block is padded with copies of the last sample)
    Wf = np.empty((S, nw * n_blocks * K))
    Wf[:, :nw * n] = W.transpose(0, 2, 1).reshape(S, nw * n)
    Wf[:, nw * n:] = np.tile(W[:, :, -1], (1, n_blocks * K - n))
    Yf = np.empty((S, ny * n_blocks * K))
    z = np.array(Z0, dtype=float, order="C")
    done = 0
    for m in chunk_calls(n_blocks, max(1, chunk // K)):
        F = entry.mapaccum(m) if S == 1 else entry.batch_map(m, S)
        Zbuf = np.empty((S, nzp * m))
        w_lo, w_hi, y_lo, y_hi = nw * K * done, nw * K * (done + m), ny * K * done, ny * K * (done + m)
        Wc = Wf[0, w_lo:w_hi] if S == 1 else np.ascontiguousarray(Wf[:, w_lo:w_hi])
        Yc = Yf[0, y_lo:y_hi] if S == 1 else np.empty((S, y_hi - y_lo))
        buf, evaluate = F.buffer()
        buf.set_arg(0, memoryview(z.reshape(-1)))
        buf.set_arg(1, memoryview(Wc.reshape(-1)))
        buf.set_res(0, memoryview(Zbuf.reshape(-1)))
        buf.set_res(1, memoryview(Yc.reshape(-1)))
        evaluate()
        if S > 1:
            Yf[:, y_lo:y_hi] = Yc
        z = Zbuf[:, -nzp:].copy()
        done += m
        if progress is not None:
            progress(min(done * K, n) / n)
    return Yf.reshape(S, -1, ny).transpose(0, 2, 1)[:, :, :n]


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Runs of one design on many plants of one structure (:func:`simulate_batch`), in the order of the plants.

    ``metrics[i]`` are sample i's :class:`Metrics`; ``results[i]`` its whole :class:`SimResult` when the signals
    were kept (``signals=True``), else ``results`` is None; ``substeps[i]`` the RK4 steps per sample it ran with.
    """

    metrics: tuple[Metrics, ...]
    results: tuple[SimResult, ...] | None
    substeps: tuple[int, ...]
    ts: float
    ss_start: float
    structure: PlantStructure

    def __len__(self) -> int:
        return len(self.metrics)

    def to_dict(self) -> dict:
        """Plain data (JSON): ``ts`` [s], ``ss_start`` [s], ``substeps`` and ``metrics`` (one
        :meth:`Metrics.to_dict` per sample)."""
        return {"ts": self.ts, "ss_start": self.ss_start, "substeps": list(self.substeps),
                "metrics": [m.to_dict() for m in self.metrics]}


BATCH_GROUP = 16
"""Default number of plants :func:`simulate_batch` runs side by side per ``map`` call (their signals are held in
memory together: about 3 MB per plant for 20 s of the ECP 205a at 1 kHz)."""


def simulate_batch(dd: DiscreteDesign, plants: Sequence, reference, duration: float, *,
                   seeds: Sequence | None = None, loads: Sequence[Load] | None = None, substeps: int | None = None,
                   ss_start: float | None = None, signals: bool = False, group: int = BATCH_GROUP,
                   progress: Callable[[float], None] | None = None, chunk: int = 2000, jit: bool = False,
                   noise_corner_hz: float = NOISE_CORNER_HZ) -> BatchResult:
    """Simulate the sampled closed loop of ``dd`` on each of ``plants`` (one structure, different parameters).

    One parametric CasADi function (:func:`parametric_block_function`: the plant's parameters are inputs)
    serves every plant of the structure; ``group`` plants run side by side per call (CasADi ``map`` over the
    plants of the ``mapaccum`` over time). The function is built once per design, structure and substeps and
    kept (:func:`simulate` shares it), so further batches, e.g. the tasks of a distributed run on one worker,
    reuse it. Sample i gives exactly (bit for bit) what ``simulate(dd, plants[i], reference, duration,
    seed=seeds[i], …)`` gives: the result does not depend on the other plants, the batch size or ``group``.

    Parameters
    ----------
    dd : DiscreteDesign
        The controller, the same for every plant (the nominal design on the spread of plants).
    plants : sequence of Chain or TfPlant
        At least one; all of the structure of the first (:func:`~eadrc.analysis.time.physical.structure_of`: kind,
        number of discs or TF order, sensor, input limit and encoder present or not, which physical effects a
        chain has), e.g. built with ``plant.with_parameters``. Another structure is refused.
    reference, duration, loads, ss_start, chunk, jit, noise_corner_hz
        As for :func:`simulate` (the same for every plant).
    seeds : sequence or None
        Seed of each plant's sensor noise (``numpy.random.default_rng(seeds[i])``: an int or a sequence of
        ints, e.g. ``(seed, i)``), as many as plants. None: plant i gets seed i.
    substeps : int or None
        RK4 steps per sample for every plant (refused if fewer than one plant's RK4 stability needs); None:
        each plant's own rule, as :func:`simulate` (4, or more on fast dynamics). Plants that need different
        counts run in separate groups, each with its function.
    signals : bool
        Keep every run's :class:`SimResult` (``BatchResult.results``; about 3 MB per 20 s run at 1 kHz of the
        ECP 205a) instead of its metrics only.
    group : int
        Plants per ``map`` call, >= 1 (memory: their signals at once; it does not change any number).
    progress : callable or None
        Called with the fraction of the batch done, in (0, 1]; the last call is with 1.0.
    """
    plants = list(plants) if isinstance(plants, (list, tuple)) else None
    if not plants:
        raise InputError("plants must be a non-empty list of Chain or TfPlant plants of one structure")
    plants = [simulable(p) for p in plants]
    structure = structure_of(plants[0])
    for i, p in enumerate(plants[1:], start=2):
        other = structure_of(p)
        if other != structure:
            raise InputError(f"plants must share one structure: plant 1 is a {structure.describe()}, plant {i} a "
                             f"{other.describe()}")
    S = len(plants)
    if seeds is None:
        seeds = list(range(S))
    elif not isinstance(seeds, (list, tuple, np.ndarray)) or len(seeds) != S:
        raise InputError(f"seeds must be a sequence of {S} seeds (one per plant), got {seeds!r:.60}")
    noise_corner_hz = positive("noise_corner_hz", noise_corner_hz)
    group = integer_at_least("group", group, 1)
    chunk = integer_at_least("chunk", chunk, 1)
    n = _samples_count(duration, dd.ts)
    if ss_start is not None and not 0 <= float(ss_start) < (n - 1) * dd.ts:
        raise InputError(f"ss_start must be in [0, {(n - 1) * dd.ts:g}) s, got {ss_start!r}")
    need = [min_substeps(p, dd.ts) for p in plants]
    if substeps is None:
        steps = [max(4, k) for k in need]
    else:
        substeps = integer_at_least("substeps", substeps, 1)
        worst = int(np.argmax(need))
        if substeps < need[worst]:
            raise InputError(f"substeps must be >= {need[worst]} for these plants at ts={dd.ts:g} s (RK4 stability "
                             f"of plant {worst + 1}), got {substeps}")
        steps = [substeps] * S
    metrics: list = [None] * S
    results: list | None = [None] * S if signals else None
    done = 0
    for k in sorted(set(steps)):
        entry = _chunk_functions(dd, structure, k, jit)
        idx = [i for i in range(S) if steps[i] == k]
        for g0 in range(0, len(idx), group):
            part = idx[g0:g0 + group]
            runs = [_inputs(dd, plants[i], reference, loads, n, seeds[i]) for i in part]
            t = runs[0][0]
            W = np.stack([w for _, w in runs])
            Z0 = np.stack([np.concatenate([initial_z(dd, W[j, 0, 0], plants[i]), parameter_values(plants[i])])
                           for j, i in enumerate(part)])
            size = len(part)
            report = None if progress is None else (
                lambda f, d=done, m=size: progress(min(1.0, (d + f * m) / S)))
            Y = _evaluate(entry, Z0, W, chunk, report)
            for j, i in enumerate(part):
                res = _result(dd, plants[i], t, W[j, 0], Y[j], ss_start, noise_corner_hz)
                metrics[i], t_ss = res.metrics, res.ss_start
                if results is not None:
                    results[i] = res
            done += len(part)
    return BatchResult(tuple(metrics), None if results is None else tuple(results), tuple(steps), dd.ts, t_ss,
                       structure)


def _result(dd, plant, t, r, Y, ss_start, noise_corner_hz: float = NOISE_CORNER_HZ) -> SimResult:
    nx = n_states(plant)
    X = Y[0:nx].T.copy()
    y_true, y_dot = Y[nx + 6].copy(), Y[nx + 7].copy()
    if isinstance(plant, Chain):
        nd = plant.n_discs
        theta, omega = X[:, :nd].copy(), X[:, nd:].copy()
    else:
        theta, omega = y_true[:, None].copy(), y_dot[:, None].copy()
    e = r - y_true
    duration = t[-1] + dd.ts
    t_ss = duration / 2 if ss_start is None else float(ss_start)
    if not 0 <= t_ss < t[-1]:
        raise InputError(f"ss_start must be in [0, {t[-1]:g}) s, got {ss_start!r}")
    res = dict(t=t, r=r, theta=theta, omega=omega, e=e, e_meas=Y[nx].copy(), u=Y[nx + 1].copy(),
               F_true=Y[nx + 2].copy(), F_hat=Y[nx + 3].copy(), e_hat=Y[nx + 4].copy())
    m = compute_metrics(t, e, res["u"], res["e_hat"], res["F_true"], res["F_hat"], Y[nx + 5], dd.ts, t_ss,
                        noise_corner_hz)
    return SimResult(metrics=m, ts=dd.ts, ss_start=t_ss, x=X, y=y_true, kind=plant.kind, **res)


def compute_metrics(t, e, u, e_hat, F_true, F_hat, saturated, ts: float, t_ss: float,
                    noise_corner_hz: float = NOISE_CORNER_HZ) -> Metrics:
    """:class:`Metrics` of sampled signals (see the module docstring for the windows and the noise corner)."""
    ss = t >= t_ss
    rms = lambda x: float(np.sqrt(np.mean(np.square(x))))  # noqa: E731
    fs = 1.0 / ts
    if noise_corner_hz < 0.5 * fs * 0.95:
        sos = scipy.signal.butter(4, noise_corner_hz, btype="highpass", fs=fs, output="sos")
        u_hp = scipy.signal.sosfiltfilt(sos, u) if u.size > 30 else u - np.mean(u)
        noise = rms(u_hp[ss])
    else:
        noise = float("nan")  # sampling too slow to separate noise above the corner
    return Metrics(
        rms_error=rms(e), max_error=float(np.max(np.abs(e))), rms_error_ss=rms(e[ss]),
        max_error_ss=float(np.max(np.abs(e[ss]))), iae=float(np.sum(np.abs(e)) * ts),
        ise=float(np.sum(e**2) * ts), control_rms=rms(u), control_noise_rms=noise,
        energy=float(np.sum(u**2) * ts), est_error_rms=rms((e - e_hat)[ss]),
        disturbance_error_rms=rms((F_true - F_hat)[ss]), saturated_fraction=float(np.mean(saturated)),
    )


def simulate_plain(dd: DiscreteDesign, plant, reference, duration: float, *, seed: int = 0,
                   loads: Sequence[Load] | None = None, rtol: float = 1e-8, atol: float = 1e-10,
                   ss_start: float | None = None) -> SimResult:
    """The same loop as :func:`simulate` written as a plain Python loop: the reference ``step`` per sample and
    ``scipy.integrate.solve_ivp`` (RK45) between samples on the float right-hand side
    (:func:`~eadrc.analysis.time.physical.accel_numpy`). Slow; the benchmark baseline and a cross-check."""
    plant = simulable(plant)
    n = _samples_count(duration, dd.ts)
    nx, nl, order, _ = _sizes(dd, plant)
    t, W = _inputs(dd, plant, reference, loads, n, seed)
    q = _quantum(plant)
    st = reset(dd, W[0, 0], 0.0)
    x = np.zeros(nx)
    des = dd.design
    iF = des.observer.disturbance_index
    derivs = output_derivatives_function(plant, max(order, 1))
    Y = np.zeros((nx + 8, n))
    for k in range(n):
        rs, nz = W[: order + 1, k], W[order + 1, k]
        load = tuple(W[order + 2:, k])
        ys = np.asarray(derivs(x, 0.0, load)).ravel()
        ym = q * math.floor(ys[0] / q + 0.5) if q is not None else ys[0]
        e_m = rs[0] - (ym + nz)
        st = step(dd, st, e_m)
        u = st.u
        ys = np.asarray(derivs(x, u, load)).ravel()
        Y[:nx, k] = x
        Y[nx, k], Y[nx + 1, k] = e_m, u
        Y[nx + 2, k] = _true_disturbance(des, rs, ys, u)
        Y[nx + 3, k] = st.xhat[iF]
        Y[nx + 4, k] = st.xhat[0]
        Y[nx + 5, k] = float(st.status & STATUS_SATURATED != 0)
        Y[nx + 6, k], Y[nx + 7, k] = ys[0], ys[1]
        sol = scipy.integrate.solve_ivp(lambda _t, xx, u=u, load=load: accel_numpy(plant, xx, u, load),
                                        (0.0, dd.ts), x, rtol=rtol, atol=atol)
        x = sol.y[:, -1]
    return _result(dd, plant, t, W[0], Y, ss_start)
