"""The Monte Carlo job: a controller over a plant's parameter spread, its document and the units of every field.

:class:`MonteCarloJob` is what ``eadrc robust`` runs (the analysis's :class:`~eadrc.analysis.robust.RobustJob`, the
sample count and where the batches run); :meth:`MonteCarloJob.run` returns a :class:`RobustReport`, whose
:meth:`~RobustReport.to_dict` is the document ``eadrc robust --json`` prints. :meth:`MonteCarloJob.header` is the
first line of a sample stream (``--out``), written before the samples come in. Nothing here prints or writes; the
figure is :func:`eadrc.analysis.plots.robust.robust_plot` of the result and :meth:`RobustReport.envelope`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..analysis.robust import RobustJob, RobustResult, RobustSample, SensitivityEnvelope
    from ..analysis.tuning import TuneSpec
    from ..design import Design
    from ..design.uncertainty import Uncertainty

__all__ = ["MonteCarloJob", "RobustReport", "robust_units", "MAX_JSON_SAMPLES"]

MAX_JSON_SAMPLES = 10_000
"""The document carries at most this many samples (the summary covers them all)."""


@dataclass(frozen=True)
class MonteCarloJob:
    """A whole Monte Carlo job.

    Attributes
    ----------
    job : RobustJob
        The controller, the spread, the analysed loop and the constraints (resolved against the nominal design).
    samples : int
        Perturbed plants, in [1, :data:`eadrc.analysis.robust.MAX_SAMPLES`].
    batch : int or None
        Samples per task (None: :data:`eadrc.analysis.robust.DEFAULT_BATCH`).
    workers : int or None
        Processes of a local Dask cluster (None: in this process, or on ``scheduler``).
    scheduler : str or None
        Address of an existing Dask scheduler.
    """

    job: RobustJob
    samples: int
    batch: int | None = None
    workers: int | None = None
    scheduler: str | None = None

    @classmethod
    def of(cls, design: Design, uncertainty: Uncertainty, samples: int, *, ts: float | None = None,
           spec: TuneSpec | None = None, simulate: bool = False, duration: float = 20.0,
           batch: int | None = None, workers: int | None = None, scheduler: str | None = None) -> MonteCarloJob:
        """The job of ``design`` over ``uncertainty``: ``spec`` (None: margins only) resolved against ``design``,
        the loop sampled at ``ts`` (None: continuous) with a ZOH controller."""
        from ..analysis.robust import RobustJob
        from ..analysis.tuning.resolve import resolve_spec

        resolved = None if spec is None else resolve_spec(spec, design.plant, design)
        return cls(RobustJob(design, uncertainty, ts, "zoh", resolved, simulate, duration), samples, batch,
                   workers, scheduler)

    def units(self) -> dict[str, str]:
        """The units of every number of the document and the stream's rows (:func:`robust_units`)."""
        return robust_units(self.job)

    def header(self) -> dict:
        """The first line of a sample stream: the design, the spread, ``ts``, the sample count and the units (in
        the plant's units, with its table: :func:`eadrc.export.with_plant`)."""
        from ..export import with_plant

        d = self.job.design
        return with_plant({"header": True, "design": {"observer": d.observer.name, "wc": d.wc, "wo": d.wo,
                                                      "wr": list(d.wr), "b0": d.b0},
                           "uncertainty": self.job.uncertainty.to_dict(), "ts": self.job.ts,
                           "n_samples": self.samples, "units": self.units()}, d.plant, d.observer.n)

    def run(self, keep: int | None = None, progress: Callable[[int, int], None] | None = None,
            on_samples: Callable[[list[RobustSample]], None] | None = None,
            on_warning: Callable[[str], None] | None = None) -> RobustReport:
        """Run the samples (:func:`eadrc.analysis.robust.robust`); ``keep`` samples are kept in the result (None:
        all), ``progress(done, total)``, ``on_samples(batch)`` and ``on_warning(note)`` are called as batches
        finish and workers are lost."""
        from ..analysis.robust import DEFAULT_BATCH, robust

        j = self.job
        res = robust(j.design, j.uncertainty, self.samples, ts=j.ts, spec=j.spec, simulate=j.simulate,
                     duration=j.duration, batch=DEFAULT_BATCH if self.batch is None else self.batch,
                     workers=self.workers, scheduler=self.scheduler, keep=keep, progress=progress,
                     on_samples=on_samples, on_warning=on_warning)
        return RobustReport(self, res)


@dataclass(frozen=True)
class RobustReport:
    """The results of a :class:`MonteCarloJob`.

    Attributes
    ----------
    job : MonteCarloJob
        The job that ran.
    result : RobustResult
        The summary, the kept samples and the timings.
    """

    job: MonteCarloJob
    result: RobustResult

    def units(self) -> dict[str, str]:
        """The units of the document's fields, in the plant's units."""
        from ..export import with_plant

        d = self.job.job.design
        return with_plant({"units": self.job.units()}, d.plant, d.observer.n)["units"]

    def to_dict(self, max_samples: int = MAX_JSON_SAMPLES) -> dict:
        """The document: :meth:`RobustResult.to_dict` (at most ``max_samples`` samples) with the ``timings``,
        the ``units`` and the plant's table."""
        from ..export import with_plant

        d = self.job.job.design
        doc = self.result.to_dict(max_samples=max_samples)
        doc["timings"] = self.result.timings
        doc["units"] = self.job.units()
        return with_plant(doc, d.plant, d.observer.n)

    def envelope(self, count: int = 500) -> SensitivityEnvelope:
        """The envelope of |S| over the first ``count`` kept samples (the figure's lower panel)."""
        from ..analysis.robust import sensitivity_envelope

        return sensitivity_envelope(self.result.job, [s.index for s in self.result.samples[:count]])


def robust_units(job: RobustJob) -> dict[str, str]:
    """The units of every number of the Monte Carlo document and the stream's rows (in the ECP 205a's words;
    :func:`eadrc.export.with_plant` rewrites them into the plant's)."""
    from ..analysis.robust import MARGIN_KEYS, PERCENTILES
    from ..analysis.tuning.constraints import constraints_of
    from ..export import MARGINS_UNITS, METRIC_UNITS

    margin = {k: MARGINS_UNITS[k] for k in MARGIN_KEYS}
    plant = job.design.plant
    cons = {c.name: (c.unit_for(plant) or "1") for c in constraints_of(job.spec)} if job.spec is not None else {}
    params = {d.key: _param_unit(job.uncertainty.nominal, d.key) for d in job.uncertainty.distributions}
    named = {**margin, **{f"constraint.{k}": u for k, u in cons.items()},
             **({f"metric.{k}": u for k, u in METRIC_UNITS.items()} if job.simulate else {})}
    out = {"design.wc": "rad/s", "design.wo": "rad/s", "design.wr": "rad/s", "design.b0": "{b0}", "ts": "s",
           "uncertainty.seed": "1 (integer)", "uncertainty.parameters[]": "the unit of the parameter (params.<key>)",
           "summary.n_samples": "1 (count)", "summary.fraction_stable": "1", "summary.fraction_meeting_spec": "1",
           "summary.percentiles.<name>.count": "1 (count of samples that define it)"}
    out.update({f"summary.percentiles.{k}.p{int(p)}": u for k, u in named.items() for p in PERCENTILES})
    for prefix in ("samples[].", "summary.worst."):
        out.update({f"{prefix}index": "1 (sample index)", f"{prefix}unstable_count": "1 (count)"})
        out.update({f"{prefix}params.{k}": u for k, u in params.items()})
        out.update({f"{prefix}{k}": u for k, u in margin.items()})
        for k, u in cons.items():
            out.update({f"{prefix}constraints.{k}.value": u, f"{prefix}constraints.{k}.bound": u})
        if job.simulate:
            out.update({f"{prefix}metrics.{k}": u for k, u in METRIC_UNITS.items()})
    if job.spec is not None:
        from ..analysis.tuning.spec import spec_units

        out.update({f"spec.{k}": u for k, u in spec_units(plant).items()})
        out["spec.noise_corner"] = "rad/s"
    out["timings"] = ("s (startup_s, warmup_s, compute_s); batches, batch, workers, workers_lost (workers of the "
                      "cluster lost during the run, their tasks re-run): counts")
    return out


def _param_unit(plant, key: str) -> str:
    return plant.parameter_unit(key.split("[", 1)[0])
