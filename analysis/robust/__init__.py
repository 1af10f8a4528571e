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

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ...design import Design, InputError
from ...design._validate import integer_at_least, positive
from ...design.uncertainty import Uncertainty
from ..frequency import margins
from ..tuning.resolve import resolve_spec
from ..tuning.spec import TuneSpec
from ..tuning.verify import constraint_values

__all__ = ["RobustJob", "RobustSample", "RobustSummary", "RobustResult", "Percentiles", "run_batch", "robust",
           "MARGIN_KEYS", "PERCENTILES", "DEFAULT_BATCH", "MAX_SAMPLES", "simulate_samples", "sample_seed",
           "SensitivityEnvelope", "sensitivity_envelope", "WORKER_LOST"]

MARGIN_KEYS = ("gm_upper_db", "gm_lower_db", "pm_deg", "disk_margin", "delay_margin_s")
"""The margins of every sample (fields of :class:`~eadrc.analysis.frequency.MarginResult`)."""
PERCENTILES = (5.0, 50.0, 95.0)
"""The summary's percentiles [%] (``numpy.percentile``, linear interpolation)."""
DEFAULT_BATCH = 50
"""Samples per task by default."""
MAX_SAMPLES = 10_000_000
"""Largest number of samples of one run."""
SIM_TS = 1e-3
"""Sampling time [s] of the simulated controller when the run has no ``ts``."""


def sample_seed(seed: int, i: int) -> int:
    """The sensor-noise seed of sample ``i``'s simulation, from ``(seed, i)`` only."""
    return int(np.random.SeedSequence([seed, i, 1]).generate_state(1, np.uint64)[0] >> np.uint64(1))


@dataclass(frozen=True)
class RobustJob:
    """Everything one batch needs (sent to the workers once per task).

    Attributes
    ----------
    design : Design
        The controller, designed on the nominal plant.
    uncertainty : Uncertainty
        The plant's parameter spread (its nominal plant is the one the samples perturb).
    ts : float or None
        Sampling time [s] of the analysed loop (None: continuous).
    method : str
        Discretisation of the controller with ``ts`` (``zoh`` or ``euler``).
    spec : TuneSpec or None
        The tuner's constraints, resolved against the nominal design; None: margins only.
    simulate : bool
        Whether to run the Exp1-style simulation of every stable sample.
    duration : float
        Simulated run length [s].
    """

    design: Design
    uncertainty: Uncertainty
    ts: float | None = None
    method: str = "zoh"
    spec: TuneSpec | None = None
    simulate: bool = False
    duration: float = 20.0


@dataclass(frozen=True)
class RobustSample:
    """The results of one perturbed plant.

    Attributes
    ----------
    index : int
        Sample index i (its parameters come from ``(seed, i)``).
    params : dict
        The drawn parameter values, keyed as in ``[uncertainty]`` (``"inertias[1]"``).
    stable : bool
        Closed-loop stability (margin finder).
    unstable_count : int
        Closed-loop poles in the unstable region.
    gm_upper_db, gm_lower_db, pm_deg, disk_margin, delay_margin_s : float or None
        The margins (None when unstable or when there is no such crossing).
    constraints : tuple of ConstraintValue
        Every constraint of the spec, by the tuner's verification path (empty without a spec).
    meets_spec : bool or None
        Stable and every constraint holds (None without a spec).
    metrics : dict or None
        The Exp1-style metrics (``Metrics.to_dict``) with ``simulate``; None otherwise or when unstable.
    """

    index: int
    params: dict
    stable: bool
    unstable_count: int
    gm_upper_db: float | None
    gm_lower_db: float | None
    pm_deg: float | None
    disk_margin: float | None
    delay_margin_s: float | None
    constraints: tuple = ()
    meets_spec: bool | None = None
    metrics: dict | None = None

    def to_dict(self) -> dict:
        """One JSON row: index, params, stable, unstable_count, the margins (None when not finite), constraints
        (name → value, bound, kind, holds), meets_spec and, with a simulation, metrics."""
        fin = lambda x: None if x is None or not math.isfinite(x) else float(x)  # noqa: E731
        out = {"index": self.index, "params": dict(self.params), "stable": self.stable,
               "unstable_count": self.unstable_count}
        out.update({k: fin(getattr(self, k)) for k in MARGIN_KEYS})
        out["constraints"] = {c.name: {"value": fin(c.value), "bound": c.bound, "kind": c.kind, "holds": c.holds}
                              for c in self.constraints}
        out["meets_spec"] = self.meets_spec
        if self.metrics is not None:
            out["metrics"] = dict(self.metrics)
        return out

    def values(self) -> dict[str, float]:
        """Every summarised number of the sample (margins, ``constraint.<name>``, ``metric.<name>``); NaN when
        undefined."""
        nan = math.nan
        out = {k: (nan if getattr(self, k) is None else float(getattr(self, k))) for k in MARGIN_KEYS}
        out.update({f"constraint.{c.name}": float(c.value) for c in self.constraints})
        for k, v in (self.metrics or {}).items():
            out[f"metric.{k}"] = nan if v is None else float(v)
        return out


def _sample(job: RobustJob, i: int) -> tuple[RobustSample, object]:
    """Sample ``i`` of ``job`` without its simulation; also its design (for the simulation)."""
    params = job.uncertainty.draw(i)
    design = job.design.replace(plant=job.uncertainty.nominal.with_parameters(params))
    m = margins(design, ts=job.ts, method=job.method)
    cons: tuple = ()
    meets = None
    if job.spec is not None:
        cons = constraint_values(design, job.spec, m)
        meets = bool(m.stable and all(c.holds for c in cons))
    s = RobustSample(index=i, params=params, stable=bool(m.stable), unstable_count=int(m.unstable_count),
                     gm_upper_db=m.gm_upper_db, gm_lower_db=m.gm_lower_db, pm_deg=m.pm_deg,
                     disk_margin=m.disk_margin, delay_margin_s=m.delay_margin_s, constraints=tuple(cons),
                     meets_spec=meets)
    return s, design


_SETUP_CACHE: dict = {}


def _exp1_setup(job: RobustJob):
    """The Exp1 reference and noise corner of the nominal plant, built once per process and job."""
    from ..time.experiments import experiment_setup

    key = id(job)
    if key not in _SETUP_CACHE:
        _SETUP_CACHE.clear()
        d = job.design
        _SETUP_CACHE[key] = (job, experiment_setup("exp1", job.uncertainty.nominal, d.wr[0] if d.wr else None,
                                                    ts=job.ts if job.ts is not None else SIM_TS))
    return _SETUP_CACHE[key][1]


def simulate_samples(job: RobustJob, designs: Sequence[Design], seeds: Sequence[int]) -> list[dict]:
    """The Exp1-style metrics of each design (on its own perturbed plant), in order: the one place that calls the
    simulator (the batched one, ``simulate_batch``, when the simulation module has it)."""
    from ..time import simulation

    if not designs:
        return []
    setup = _exp1_setup(job)
    ts = job.ts if job.ts is not None else SIM_TS
    dds = [d.discretize(ts, method=job.method) for d in designs]
    batch = getattr(simulation, "simulate_batch", None)
    if batch is not None:  # one parametric function for every plant of the structure (bit for bit = simulate)
        res = batch(dds[0], [d.plant for d in designs], setup.reference, job.duration, seeds=list(seeds),
                    noise_corner_hz=setup.noise_corner_hz)
        return [m.to_dict() for m in res.metrics]
    results = [simulation.simulate(dd, d.plant, setup.reference, job.duration, seed=s,
                                   noise_corner_hz=setup.noise_corner_hz)
               for dd, d, s in zip(dds, designs, seeds, strict=True)]
    return [r.metrics.to_dict() for r in results]


def run_batch(job: RobustJob, start: int, stop: int) -> list[RobustSample]:
    """Samples ``start … stop − 1`` of ``job`` (one task)."""
    pairs = [_sample(job, i) for i in range(start, stop)]
    if not job.simulate:
        return [s for s, _ in pairs]
    stable = [(s, d) for s, d in pairs if s.stable]
    metrics = simulate_samples(job, [d for _, d in stable],
                               [sample_seed(job.uncertainty.seed, s.index) for s, _ in stable])
    by_index = {s.index: m for (s, _), m in zip(stable, metrics, strict=True)}
    return [_with_metrics(s, by_index.get(s.index)) for s, _ in pairs]


def _with_metrics(s: RobustSample, metrics: dict | None) -> RobustSample:
    from dataclasses import replace

    return replace(s, metrics=metrics)


@dataclass(frozen=True)
class Percentiles:
    """Percentiles of one number over the samples where it is defined and finite.

    Attributes
    ----------
    p5, p50, p95 : float or None
        The 5, 50 and 95 % percentiles (None when no sample defines the number).
    count : int
        Samples that define it.
    """

    p5: float | None
    p50: float | None
    p95: float | None
    count: int

    def to_dict(self) -> dict:
        """``{"p5", "p50", "p95", "count"}``."""
        return {"p5": self.p5, "p50": self.p50, "p95": self.p95, "count": self.count}


@dataclass(frozen=True)
class RobustSummary:
    """What the samples show together.

    Attributes
    ----------
    n_samples : int
    fraction_stable : float
    fraction_meeting_spec : float or None
        None without a spec.
    percentiles : dict of str to Percentiles
        Each margin (:data:`MARGIN_KEYS`), each constraint's value (``constraint.<name>``) and each simulated
        metric (``metric.<name>``).
    worst : RobustSample
        The worst sample by disk margin: the unstable one of lowest index if any, else the smallest disk margin
        (lowest index on a tie).
    """

    n_samples: int
    fraction_stable: float
    fraction_meeting_spec: float | None
    percentiles: dict
    worst: RobustSample

    def to_dict(self) -> dict:
        """JSON: counts, fractions, ``percentiles`` (name → :meth:`Percentiles.to_dict`) and ``worst`` (a row)."""
        return {"n_samples": self.n_samples, "fraction_stable": self.fraction_stable,
                "fraction_meeting_spec": self.fraction_meeting_spec,
                "percentiles": {k: p.to_dict() for k, p in self.percentiles.items()},
                "worst": self.worst.to_dict()}


class _Accumulator:
    """The summary's numbers, collected sample by sample in index order (the samples themselves need not stay)."""

    def __init__(self) -> None:
        self.n = self.stable = self.meets = 0
        self.has_spec = False
        self.values: dict[str, list[float]] = {}
        self.worst: RobustSample | None = None

    def add(self, s: RobustSample) -> None:
        self.n += 1
        self.stable += s.stable
        if s.meets_spec is not None:
            self.has_spec = True
            self.meets += s.meets_spec
        for k, v in s.values().items():
            self.values.setdefault(k, []).append(v)
        if self.worst is None or _worse(s, self.worst):
            self.worst = s

    def summary(self) -> RobustSummary:
        pct = {}
        for k, vals in self.values.items():
            a = np.asarray(vals, float)
            a = a[np.isfinite(a)]
            if a.size:
                p = np.percentile(a, PERCENTILES)
                pct[k] = Percentiles(float(p[0]), float(p[1]), float(p[2]), int(a.size))
            else:
                pct[k] = Percentiles(None, None, None, 0)
        assert self.worst is not None
        return RobustSummary(self.n, self.stable / self.n, self.meets / self.n if self.has_spec else None, pct,
                             self.worst)


def _worse(a: RobustSample, b: RobustSample) -> bool:
    """Whether sample ``a`` (the later one) is worse than ``b`` by disk margin (ties keep the earlier)."""
    key = lambda s: -math.inf if not s.stable else (math.inf if s.disk_margin is None else s.disk_margin)  # noqa: E731
    return key(a) < key(b)


@dataclass(frozen=True)
class RobustResult:
    """A Monte Carlo run.

    Attributes
    ----------
    job : RobustJob
    summary : RobustSummary
    samples : tuple of RobustSample
        The first ``keep`` samples in index order (all by default).
    timings : dict
        ``startup_s`` (cluster start or connection), ``warmup_s`` (one sample on every worker: imports and caches;
        distributed runs only), ``compute_s`` (the tasks), ``batches``, ``batch``,
        ``workers`` (None in-process), ``scheduler`` (``synchronous``, ``local-cluster`` or the address).
    """

    job: RobustJob
    summary: RobustSummary
    samples: tuple
    timings: dict = field(default_factory=dict)

    def to_dict(self, max_samples: int = 10_000) -> dict:
        """JSON: ``design`` (the controller), ``uncertainty``, ``ts``, ``spec`` (the constraint bounds),
        ``summary`` and ``samples`` (the first ``max_samples`` rows; ``samples_truncated`` says whether any are
        left out)."""
        j = self.job
        d = j.design
        spec = None
        if j.spec is not None:
            from ..tuning.spec import CONSTRAINT_FIELDS

            spec = {k: getattr(j.spec, k) for k in CONSTRAINT_FIELDS}
        rows = [s.to_dict() for s in self.samples[:max_samples]]
        return {"design": {"observer": d.observer.name, "wc": d.wc, "wo": d.wo, "wr": list(d.wr), "b0": d.b0},
                "uncertainty": j.uncertainty.to_dict(), "ts": j.ts, "method": j.method, "simulate": j.simulate,
                "spec": spec, "summary": self.summary.to_dict(), "samples": rows,
                "samples_truncated": len(rows) < self.summary.n_samples}


def _batches(n: int, batch: int) -> list[tuple[int, int]]:
    return [(a, min(a + batch, n)) for a in range(0, n, batch)]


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
    job = RobustJob(design, uncertainty, ts, method, spec, bool(simulate), duration)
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
        import dask

        timings.update(scheduler="synchronous", startup_s=0.0)
        t0 = time.perf_counter()
        for a, b in spans:
            take(dask.compute(dask.delayed(run_batch, pure=False)(job, a, b), scheduler="synchronous")[0])
        timings["compute_s"] = time.perf_counter() - t0
    else:
        timings.update(_distributed(job, spans, workers, scheduler, take, on_warning))
    return RobustResult(job, acc.summary(), tuple(kept), timings)


WORKER_LOST = ("Dask worker {address} was lost during the run: its tasks are re-run on the other workers (the "
               "result does not change)")
"""The ``on_warning`` line of :func:`robust` for a worker of the cluster that left during the run."""


class _WorkerWatch:
    """The cluster's workers (``Client.nthreads``, one cheap call) every ``every`` seconds and at the end: one that
    has left is said through ``on_warning``; one that joins (a restarted one) is watched too. (The scheduler's event
    topic "all" is not used: its replication event cannot be serialised to a subscriber, distributed 2026.11.)"""

    def __init__(self, client, on_warning: Callable[[str], None] | None, every: float = 1.0) -> None:
        self.client, self.on_warning, self.every = client, on_warning, every
        self.known = set(client.nthreads())
        self.lost: list[str] = []
        self.last = time.perf_counter()

    def look(self, force: bool = False) -> None:
        if not force and time.perf_counter() - self.last < self.every:
            return
        self.last = time.perf_counter()
        now = set(self.client.nthreads())
        for address in sorted(self.known - now):
            self.lost.append(address)
            if self.on_warning is not None:
                self.on_warning(WORKER_LOST.format(address=address))
        self.known = now


def _distributed(job: RobustJob, spans: list[tuple[int, int]], workers: int | None, scheduler: str | None,
                 take: Callable[[list[RobustSample]], None],
                 on_warning: Callable[[str], None] | None = None) -> dict:
    """Run the batches on a local cluster (``workers``) or an existing scheduler; hand them to ``take`` in order;
    a worker lost meanwhile is said through ``on_warning`` (Dask re-runs its tasks)."""
    from distributed import Client, LocalCluster, as_completed

    t0 = time.perf_counter()
    cluster = None
    try:
        if workers is not None:
            cluster = LocalCluster(n_workers=workers, processes=True, threads_per_worker=1, host="127.0.0.1",
                                   dashboard_address=None)
            client = Client(cluster)
            where = "local-cluster"
        else:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise InputError(f"scheduler {scheduler!r}: cannot connect ({exc})") from None
            where = scheduler
        try:
            watch = _WorkerWatch(client, on_warning)
            startup = time.perf_counter() - t0
            t1 = time.perf_counter()
            job_f = client.scatter(job, broadcast=True)
            client.run(_warm, job)  # imports and per-structure caches on every worker, before the clock of the tasks
            warm = time.perf_counter() - t1
            t1 = time.perf_counter()
            futures = [client.submit(run_batch, job_f, a, b, pure=False) for a, b in spans]
            order = {f.key: k for k, f in enumerate(futures)}
            ready: dict[int, list] = {}
            nxt = 0
            for fut in as_completed(futures):
                watch.look()
                ready[order[fut.key]] = fut.result()
                fut.release()
                while nxt in ready:
                    take(ready.pop(nxt))
                    nxt += 1
            compute = time.perf_counter() - t1
            watch.look(force=True)
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()
    return {"scheduler": where, "startup_s": startup, "warmup_s": warm, "compute_s": compute,
            "workers_lost": len(watch.lost)}


def _warm(job: RobustJob) -> None:
    """One sample's analysis on a worker (its result is discarded): the imports and caches a batch would build."""
    _sample(job, 0)


@dataclass(frozen=True)
class SensitivityEnvelope:
    """|S| = |1/(1 + W)| of the stable samples on a frequency grid: the nominal loop and the spread.

    Attributes
    ----------
    w : numpy.ndarray
        Frequencies [rad/s].
    nominal : numpy.ndarray
        |S| of the nominal plant.
    lower, median, upper : numpy.ndarray
        Pointwise minimum, median and maximum of |S| over the samples.
    count : int
        Stable samples in the envelope.
    """

    w: np.ndarray
    nominal: np.ndarray
    lower: np.ndarray
    median: np.ndarray
    upper: np.ndarray
    count: int


def sensitivity_envelope(job: RobustJob, indices: Sequence[int], w: np.ndarray | None = None) -> SensitivityEnvelope:
    """The envelope of |S| over the stable samples ``indices`` of ``job`` (``frequency.loop``'s sensitivity,
    continuous or sampled at ``job.ts``; ``w`` default: 400 log points from 0.1 rad/s to 10 ω_o, below the
    Nyquist frequency when sampled)."""
    from ..frequency import loop

    d = job.design
    if w is None:
        hi = 10.0 * d.wo if job.ts is None else min(10.0 * d.wo, 0.999 * math.pi / job.ts)
        w = np.logspace(-1.0, math.log10(hi), 400)
    w = np.asarray(w, float)
    arg = 1j * w if job.ts is None else np.exp(1j * w * job.ts)

    def mag(design: Design) -> np.ndarray:
        return np.abs(np.ravel(loop(design, ts=job.ts, method=job.method).S(arg)))

    rows = []
    for i in indices:
        s, di = _sample(RobustJob(d, job.uncertainty, job.ts, job.method), int(i))
        if s.stable:
            rows.append(mag(di))
    a = np.array(rows) if rows else np.full((1, w.size), np.nan)
    return SensitivityEnvelope(w, mag(d), a.min(axis=0), np.median(a, axis=0), a.max(axis=0), len(rows))
