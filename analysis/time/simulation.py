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
from collections.abc import Callable, Sequence

import numpy as np
import scipy.integrate

from ...design import DiscreteDesign, InputError, reset, step
from ...design._validate import integer_at_least, positive
from ...design.program import STATUS_SATURATED
from .batch import BATCH_GROUP, BatchResult, simulate_batch
from .chunks import (
    MAX_CHUNK_FUNCTIONS,
    MAX_DESIGNS,
    MAX_KEYS_PER_DESIGN,
    _chunk_functions,
    _evaluate,
    cached_lengths,
    chunk_calls,
    clear_cache,
)
from .metrics import NOISE_CORNER_HZ, Metrics, compute_metrics
from .physical import (
    accel_numpy,
    min_substeps,
    output_derivatives_function,
    parameter_values,
    simulable,
    structure_of,
)
from .run import Load, SimResult, _inputs, _result, _samples_count, step_load
from .step_graph import (
    BLOCK,
    _quantum,
    _sizes,
    _true_disturbance,
    block_function,
    initial_z,
    loop_function,
    parametric_block_function,
    parametric_step_function,
    step_function,
)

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
