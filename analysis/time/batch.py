"""Runs of one design on many plants of one structure (:func:`simulate_batch`): one parametric CasADi function
for every plant, ``group`` plants side by side per call; each run bit for bit what
:func:`~eadrc.analysis.time.simulation.simulate` gives for that plant alone.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ...design import DiscreteDesign, InputError
from ...design._validate import integer_at_least, positive
from .chunks import _chunk_functions, _evaluate
from .metrics import NOISE_CORNER_HZ, Metrics
from .physical import PlantStructure, min_substeps, parameter_values, simulable, structure_of
from .run import Load, SimResult, _inputs, _result, _samples_count
from .step_graph import initial_z

__all__ = ["BatchResult", "BATCH_GROUP", "simulate_batch"]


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
    plants, structure = _plants_of_one_structure(plants)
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
    steps = _substeps_of(dd, plants, substeps)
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


def _plants_of_one_structure(plants: Sequence) -> tuple[list, PlantStructure]:
    """The simulable ``plants`` of :func:`simulate_batch` and their structure (an error unless a non-empty list or
    tuple of plants of one structure)."""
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
    return plants, structure


def _substeps_of(dd: DiscreteDesign, plants: list, substeps: int | None) -> list[int]:
    """The RK4 steps per sample of each plant (:func:`simulate_batch`'s ``substeps``)."""
    S = len(plants)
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
    return steps
