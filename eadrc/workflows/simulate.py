"""The simulation job: an experiment's runs, their document and their sampled signals.

:class:`SimulateJob` is what ``eadrc simulate`` runs (an :class:`~eadrc.analysis.time.experiments.ExperimentPlan`,
every design built and checked, and the noise seed); :meth:`SimulateJob.run` returns a :class:`SimulateReport`, whose
:meth:`~SimulateReport.to_dict` is the document ``eadrc simulate --json`` prints and :meth:`~SimulateReport.csv_rows`
the rows of ``--csv``. Nothing here prints or writes; the figure is
:func:`eadrc.analysis.plots.time.plot_experiment` of :attr:`SimulateReport.result`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..analysis.time.experiments import ExperimentPlan, ExperimentResult
    from ..design.plants import PlantBase

__all__ = ["SimulateJob", "SimulateReport", "SETUP_UNITS"]

SETUP_UNITS = {"setup.amplitude": "{y}", "setup.reference_hz": "Hz", "setup.load": "{u}", "setup.load_discs": "1",
               "setup.noise_corner_hz": "Hz", "setup.fade_in": "s"}
"""Units of the ``setup`` object of the document (templates: :func:`eadrc.export.units_for` fills in the
plant's units)."""


@dataclass(frozen=True)
class SimulateJob:
    """An experiment to simulate.

    Attributes
    ----------
    plan : ExperimentPlan
        The runs, each design built and discretised (:func:`eadrc.analysis.time.experiments.plan_experiment`).
    plant : PlantBase
        The plant as given (the document's ``plant`` table and units; the plan simulates its physical model).
    seed : int
        Sensor-noise seed.
    """

    plan: ExperimentPlan
    plant: PlantBase
    seed: int = 0

    def run(self, progress: Callable[[float], None] | None = None) -> SimulateReport:
        """Simulate every run; ``progress(fraction)`` is called as each run advances."""
        return SimulateReport(self, self.plan.run(self.seed, progress=progress))


@dataclass(frozen=True)
class SimulateReport:
    """The runs of a :class:`SimulateJob`.

    Attributes
    ----------
    job : SimulateJob
        The job that ran.
    result : ExperimentResult
        The runs, with their signals and metrics.
    """

    job: SimulateJob
    result: ExperimentResult

    @property
    def order(self) -> int:
        """The plant order n of the observers (the unit of b0 depends on it)."""
        return self.job.plan.runs[0][1].observer.n

    def to_dict(self) -> dict:
        """The document: :meth:`ExperimentResult.to_dict` with the ``units`` of its fields and the plant's table
        (:func:`eadrc.export.with_plant`)."""
        from ..export import simulate_document, units_for, with_plant

        plant, n = self.job.plant, self.order
        doc = with_plant(simulate_document(self.result.to_dict()), plant, n)
        doc["units"].update(units_for(SETUP_UNITS, plant, n))
        return doc

    def csv_rows(self) -> Iterator[tuple]:
        """The sampled signals of every run (:meth:`SimResult.to_dict`), the header first, then one row per
        sample: run, t, r, the plant's angles (``theta1 … thetaN`` of a chain, ``y`` of a tf plant), e, e_meas,
        u, F_true, F_hat, e_hat (t with 6 decimals, the signals with 17 digits)."""
        first = self.result.runs[0].result
        angles = tuple(c for c in first.output_names if c.startswith("theta")) or ("y",)
        cols = ("t", "r", *angles, "e", "e_meas", "u", "F_true", "F_hat", "e_hat")
        yield ("run",) + cols
        for run in self.result.runs:
            signals = run.result.to_dict()["signals"]
            for t, *values in zip(*(signals[c] for c in cols), strict=True):
                yield (run.label, f"{t:.6f}", *(f"{v:.17g}" for v in values))
