"""The Monte Carlo job and its samples: what one task evaluates (:func:`run_batch`: margins, the tuner's
constraints and the simulated metrics of each perturbed plant) and how the samples add up to a summary
(:class:`RobustSummary`, :class:`RobustResult`); :func:`eadrc.analysis.robust.robust` runs the tasks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ...caching import cached
from ...design import Design
from ...design.uncertainty import Uncertainty
from ..frequency import margins
from ..tuning.spec import TuneSpec
from ..tuning.verify import constraint_values

__all__ = ["RobustJob", "RobustSample", "RobustSummary", "RobustResult", "Percentiles", "run_batch",
           "MARGIN_KEYS", "PERCENTILES", "DEFAULT_BATCH", "MAX_SAMPLES", "SIM_TS", "simulate_samples", "sample_seed"]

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


@cached(maxsize=4, key=lambda job: (job.uncertainty.nominal, job.design.wr, job.ts))
def _exp1_setup(job: RobustJob):
    """The Exp1 reference and noise corner of the nominal plant, built once per process and nominal plant."""
    from ..time.experiments import experiment_setup

    d = job.design
    return experiment_setup("exp1", job.uncertainty.nominal, d.wr[0] if d.wr else None,
                            ts=job.ts if job.ts is not None else SIM_TS)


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
