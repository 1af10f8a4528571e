"""The built functions of the simulator and their chunked evaluation: per (design, plant structure, substeps,
jit) the parametric block function and its ``mapaccum`` per length, kept in a bounded cache keyed by the design's
value (:func:`cached_lengths`, :func:`clear_cache`), and the evaluation of one or several runs chunk by chunk,
carrying the state (:func:`chunk_calls` gives the lengths of the calls).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ...caching import cached
from ...design import DiscreteDesign
from .physical import PlantStructure
from .step_graph import BLOCK, parametric_block_function

__all__ = ["MAX_KEYS_PER_DESIGN", "MAX_CHUNK_FUNCTIONS", "MAX_DESIGNS", "clear_cache", "cached_lengths",
           "chunk_calls"]

MAX_KEYS_PER_DESIGN = 8
"""Most (plant structure, substeps, jit) entries :func:`simulate` keeps built per design (least recently used
dropped)."""
MAX_CHUNK_FUNCTIONS = 16
"""Most ``mapaccum`` lengths :func:`simulate` keeps built per entry (least recently used dropped)."""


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
