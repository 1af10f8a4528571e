"""Monte Carlo robustness over plant uncertainty: margins, tuner constraints and tracking of many perturbed plants.

One design (the controller is fixed: its ω_c, ω_o, ω_r and b_0 stay as designed) is closed around plants drawn
from an :class:`~eadrc.design.uncertainty.Uncertainty`. For every sample ``i`` the loop of
``design.replace(plant=uncertainty.plant(i))`` is analysed by the same functions the rest of the toolkit uses:

* stability and margins by :func:`~eadrc.analysis.frequency.margins` (continuous, or the sampled loop at ``ts``);
* every constraint of a tuner spec by the tuner's own verification path
  (:func:`~eadrc.analysis.tuning.verify.constraint_values`), the spec resolved once against the nominal design,
  so that its plant-dependent fields (noise corner, noise-RMS bound, …) do not move with the sample; ``meets_spec``
  is "stable and every constraint holds";
* with ``simulate=True`` the Exp1-style metrics (reference tracking on the perturbed plant with its physical
  effects, the controller discretised at ``ts`` or 1 ms), for the stable samples.

Execution
---------
Samples are cut into batches (``batch`` samples each); one task evaluates one batch. The tasks run on Dask:

* default: in this process, single-threaded (Dask's synchronous scheduler, no set-up);
* ``workers=K``: a ``distributed.LocalCluster`` of K worker processes (one thread each) started for the run and
  closed after it;
* ``scheduler=ADDRESS``: a ``distributed.Client`` connected to an existing cluster (``tcp://host:8786``); its
  workers need eadrc installed.

Each sample depends on ``(seed, i)`` only, so the numbers are the same bit for bit whatever the number of
workers or the batch size (on one machine: the same libraries doing the same arithmetic).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from ...design import Design, InputError
from ...design._validate import integer_at_least, positive
from ...design.uncertainty import Uncertainty
from ..tuning.resolve import resolve_spec
from ..tuning.spec import TuneSpec
from .distributed import WORKER_LOST, _distributed
from .envelope import SensitivityEnvelope, sensitivity_envelope
from .montecarlo import (
    DEFAULT_BATCH,
    MARGIN_KEYS,
    MAX_SAMPLES,
    PERCENTILES,
    Percentiles,
    RobustJob,
    RobustResult,
    RobustSample,
    RobustSummary,
    _Accumulator,
    _batches,
    run_batch,
    sample_seed,
    simulate_samples,
)
from .montecarlo import SIM_TS as SIM_TS

__all__ = ["RobustJob", "RobustSample", "RobustSummary", "RobustResult", "Percentiles", "run_batch", "robust",
           "MARGIN_KEYS", "PERCENTILES", "DEFAULT_BATCH", "MAX_SAMPLES", "simulate_samples", "sample_seed",
           "SensitivityEnvelope", "sensitivity_envelope", "WORKER_LOST"]


def robust(design: Design, uncertainty: Uncertainty, n_samples: int, *, ts: float | None = None,
           method: str = "zoh", spec: TuneSpec | None | str = "default", simulate: bool = False,
           duration: float = 20.0, batch: int = DEFAULT_BATCH, workers: int | None = None,
           scheduler: str | None = None, keep: int | None = None,
           progress: Callable[[int, int], None] | None = None,
           on_samples: Callable[[list[RobustSample]], None] | None = None,
           on_warning: Callable[[str], None] | None = None) -> RobustResult:
    """Monte Carlo over ``uncertainty``: ``n_samples`` perturbed plants under the controller ``design``.

    Parameters
    ----------
    design : Design
        The controller, designed on ``uncertainty.nominal`` (its plant is replaced by each sample's).
    uncertainty : Uncertainty
        The parameter spread and seed.
    n_samples : int
        Samples, in [1, :data:`MAX_SAMPLES`].
    ts : float or None
        Sampling time [s] of the analysed loop; None: the continuous loop.
    method : {"zoh", "euler"}
        Discretisation of the controller with ``ts``.
    spec : TuneSpec, None or "default"
        The tuner's constraints ("default": ``TuneSpec(ts=ts)``); resolved against ``design`` (the nominal plant);
        its ``ts`` must equal ``ts``. None: margins only (no constraint values, ``meets_spec`` None).
    simulate : bool
        Add the Exp1-style metrics of every stable sample (a chain or TF plant with its physical effects).
    duration : float
        Simulated run length [s], > 0.
    batch : int
        Samples per task, >= 1.
    workers : int or None
        Start a local cluster of this many worker processes (>= 1); None: in this process.
    scheduler : str or None
        Address of an existing Dask scheduler (``tcp://host:8786``); not with ``workers``.
    keep : int or None
        Samples kept in the result (the first ``keep``; None: all). The summary covers every sample.
    progress : callable or None
        Called as ``progress(done, total)`` after each batch, in index order.
    on_samples : callable or None
        Called with each batch's samples in index order as soon as they are known (streaming output).
    on_warning : callable or None
        Called with one line (:data:`WORKER_LOST`) for every worker of a cluster lost during the run (Dask
        re-runs its tasks; the result is the same); their count is ``timings["workers_lost"]``.

    Returns
    -------
    RobustResult

    Raises
    ------
    InputError
        A bad count, batch, worker count, a plant mismatch, a spec whose ``ts`` differs, an frd plant.
    """
    n_samples, batch, workers, keep = _counts(n_samples, batch, workers, scheduler, keep)
    job = _job(design, uncertainty, ts, method, spec, simulate, duration)
    acc = _Accumulator()
    kept: list[RobustSample] = []
    spans = _batches(n_samples, batch)
    done = 0

    def take(samples: list[RobustSample]) -> None:
        nonlocal done
        for s in samples:
            acc.add(s)
            if keep is None or len(kept) < keep:
                kept.append(s)
        done += len(samples)
        if on_samples is not None:
            on_samples(samples)
        if progress is not None:
            progress(done, n_samples)

    timings = {"batches": len(spans), "batch": batch, "workers": workers}
    if workers is None and scheduler is None:
        timings.update(_in_process(job, spans, take))
    else:
        timings.update(_distributed(job, spans, workers, scheduler, take, on_warning))
    return RobustResult(job, acc.summary(), tuple(kept), timings)


def _counts(n_samples: int, batch: int, workers: int | None, scheduler: str | None,
            keep: int | None) -> tuple[int, int, int | None, int | None]:
    """:func:`robust`'s ``n_samples``, ``batch``, ``workers`` and ``keep``, checked."""
    n_samples = integer_at_least("samples", n_samples, 1)
    if n_samples > MAX_SAMPLES:
        raise InputError(f"samples must be an integer in [1, {MAX_SAMPLES}], got {n_samples}")
    batch = integer_at_least("batch", batch, 1)
    if workers is not None:
        workers = integer_at_least("workers", workers, 1)
    if workers is not None and scheduler is not None:
        raise InputError("workers and scheduler exclude each other: start a local cluster or use an existing one")
    if keep is not None:
        keep = integer_at_least("keep", keep, 0)
    return n_samples, batch, workers, keep


def _job(design: Design, uncertainty: Uncertainty, ts: float | None, method: str, spec: TuneSpec | None | str,
         simulate: bool, duration: float) -> RobustJob:
    """The :class:`RobustJob` of :func:`robust`'s arguments, checked (the spec resolved against ``design``)."""
    if not isinstance(uncertainty, Uncertainty):
        raise InputError(f"uncertainty must be an Uncertainty, got {type(uncertainty).__name__}")
    if design.plant != uncertainty.nominal:
        raise InputError("the design's plant must be the uncertainty's nominal plant")
    duration = positive("duration", duration)
    if isinstance(spec, str):
        if spec != "default":
            raise InputError(f"spec must be a TuneSpec, None or 'default', got {spec!r}")
        spec = TuneSpec(ts=ts)
    if spec is not None:
        if spec.ts != ts:
            raise InputError(f"the spec's ts ({spec.ts!r} s) must equal the analysed loop's ts ({ts!r} s)")
        spec = resolve_spec(spec, design.plant, design)
    if ts is not None:
        design.discretize(ts, method=method)  # validates ts (Nyquist, wo·ts) before any work
    if simulate:
        from ..time.physical import simulable

        simulable(uncertainty.nominal)
        if design.observer.n_resonances and not design.wr:  # pragma: no cover - a Design always has its wr
            raise InputError("simulate needs the design's wr")
    return RobustJob(design, uncertainty, ts, method, spec, bool(simulate), duration)


def _in_process(job: RobustJob, spans: list[tuple[int, int]], take: Callable[[list[RobustSample]], None]) -> dict:
    """Run the batches in this process, in order (Dask's synchronous scheduler); hand each to ``take``."""
    import dask

    timings: dict = {"scheduler": "synchronous", "startup_s": 0.0}
    t0 = time.perf_counter()
    for a, b in spans:
        take(dask.compute(dask.delayed(run_batch, pure=False)(job, a, b), scheduler="synchronous")[0])
    timings["compute_s"] = time.perf_counter() - t0
    return timings
