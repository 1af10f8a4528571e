"""The tuning job: nominal or scenario tuning, the out-of-sample check, the Exp1 comparison, the document, the C code.

:class:`TuneJob` is what ``eadrc tune`` runs (the command reads it from the flags and the TOML file); a notebook builds
one directly. :meth:`TuneJob.run` returns a :class:`TuneReport`: its :meth:`~TuneReport.to_dict` is the document that
``eadrc tune --json`` prints, :meth:`~TuneReport.controller` the discrete controller that Exp1 simulates and
:meth:`~TuneReport.c_files` its C code (``--emit-c``), :meth:`~TuneReport.write_mat` the ``.mat`` file (``--mat``).
Nothing here prints; the figure is :func:`eadrc.analysis.plots.tuning.plot_tuning` of :attr:`TuneReport.result`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..analysis.tuning import TuneResult, TuneSpec
    from ..analysis.tuning.result import Exp1Comparison
    from ..analysis.tuning.scenarios import OutOfSample
    from ..design import Design, DiscreteDesign
    from ..design.plants import PlantBase
    from ..design.uncertainty import Uncertainty

__all__ = ["TuneJob", "TuneReport", "emitted_controller", "no_exp1_reason", "C_NAME", "OUT_OF_SAMPLE_SIZE"]

C_NAME = "eadrc_tuned"
"""C identifier prefix of the emitted files."""

OUT_OF_SAMPLE_SIZE = 1000
"""Default out-of-sample draws of a scenario tuning (``--check-samples``)."""


@dataclass(frozen=True)
class TuneJob:
    """A whole tuning job.

    Attributes
    ----------
    spec : TuneSpec
        Constraints, objective and tuner settings (resolved against the start design's plant).
    design : Design
        Start point, fixed values and baseline.
    n_starts : int
        Multi-start runs.
    scenarios : int
        Scenario plants M of one tuning (1: the nominal plant alone, the plain tuning).
    uncertainty : Uncertainty or None
        The plants' spread that the scenarios and the out-of-sample check draw from (None: plain tuning).
    check_samples : int
        Draws of the out-of-sample check (0: no check).
    amplitude : float or None
        Reference amplitude of the Exp1 comparison, in the plant's output unit (None: the plant's default).
    simulate : bool
        Whether to run the Exp1 comparison (tuned and baseline, simulated).
    """

    spec: TuneSpec
    design: Design
    n_starts: int = 4
    scenarios: int = 1
    uncertainty: Uncertainty | None = None
    check_samples: int = 0
    amplitude: float | None = None
    simulate: bool = True

    def scenario_plants(self) -> list:
        """The scenario plants after the nominal: the uncertainty's draws ``0 … scenarios − 2``."""
        return [] if self.uncertainty is None else self.uncertainty.plants(0, self.scenarios - 1)

    def run(self, progress: Callable[[str], None] | None = None) -> TuneReport:
        """Tune, check out of sample (with an uncertainty and ``check_samples``) and simulate Exp1.

        Parameters
        ----------
        progress : callable, optional
            Called with a short message at each stage (the tuner's starts, the check, the simulation).

        Returns
        -------
        TuneReport
            The results; ``exp1_skipped`` says why there is no Exp1 comparison when one was asked for but cannot
            run.

        Raises
        ------
        InfeasibleSpec
            No design meets the constraints.
        VerificationError
            The tuned design fails the independent check (a last guard: the tuner reports InfeasibleSpec instead).
        """
        from ..analysis.tuning import exp1_comparison, tune

        res = tune(self.spec, self.design, n_starts=self.n_starts, progress=progress,
                   scenarios=self.scenario_plants())
        nominal = None
        if self.uncertainty is not None and self.check_samples and self.scenarios > 1:
            nominal = tune(self.spec, self.design, n_starts=self.n_starts, progress=progress)
        check = None
        if self.uncertainty is not None and self.check_samples:
            from ..analysis.tuning.scenarios import out_of_sample

            designs = {"nominal": (nominal or res).design, "scenario": res.design}
            check = out_of_sample(designs, res.spec, self.uncertainty, self.check_samples, progress=progress)
        skip = no_exp1_reason(self.design.plant, self.amplitude) if self.simulate else None
        exp1 = None
        if self.simulate and skip is None:
            if progress is not None:
                progress("simulating Exp1 (tuned and baseline)")
            exp1 = exp1_comparison(res, self.amplitude)
        return TuneReport(self, res, nominal, check, exp1, skip)


@dataclass(frozen=True)
class TuneReport:
    """The results of a :class:`TuneJob`.

    Attributes
    ----------
    job : TuneJob
        The job that ran.
    result : TuneResult
        The tuning (the scenario tuning when the job has scenarios).
    nominal : TuneResult or None
        The plain tuning that the out-of-sample check compares with a scenario tuning (None: not run).
    check : OutOfSample or None
        The out-of-sample pass rates (None: no check).
    exp1 : Exp1Comparison or None
        The simulated Exp1 comparison (None: not asked for, or not possible).
    exp1_skipped : str or None
        Why the Exp1 comparison asked for cannot run (None: it ran, or was not asked for).
    """

    job: TuneJob
    result: TuneResult
    nominal: TuneResult | None = None
    check: OutOfSample | None = None
    exp1: Exp1Comparison | None = None
    exp1_skipped: str | None = None

    def controller(self) -> DiscreteDesign:
        """The discrete controller that the Exp1 comparison simulates (:func:`emitted_controller`)."""
        return emitted_controller(self.result)

    def c_files(self, command: str | None = None) -> dict[str, str]:
        """The C code of :meth:`controller` (:func:`eadrc.codegen.emit`, prefix :data:`C_NAME`): file name → text;
        ``command`` is the command line named in the files' header (None: none)."""
        from ..codegen import emit

        return emit(self.controller(), name=C_NAME, command=command)

    def to_dict(self, emitted: Mapping[str, str] | None = None, command: str | None = None) -> dict:
        """The tuning document (``eadrc tune --json``).

        :meth:`TuneResult.to_dict` with the ``units`` of its fields, under ``discrete`` the controller of
        :meth:`controller` (``Ad``, ``Bd``, ``Lc``, ``Lp``, ``Kw``, ``kx``, the limits, ``ts``, the gains ``L`` and
        ``k``: :func:`eadrc.export.discrete_document`) and under ``plant`` the plant's table
        (:func:`eadrc.export.with_plant`); with an uncertainty the scenarios and the out-of-sample check; with
        ``emitted`` (the files of :meth:`c_files`) their names and ``command`` under ``emitted`` and
        ``emit_command``.
        """
        from ..export import tune_document, with_plant

        res, design = self.result, self.job.design
        doc = with_plant(tune_document(res.to_dict(self.exp1), self.controller()), design.plant,
                         design.observer.n)
        if self.job.uncertainty is not None:
            doc["scenario_count"] = self.job.scenarios
            doc["uncertainty"] = self.job.uncertainty.to_dict()
            doc.setdefault("scenarios", [c.to_dict() for c in res.scenarios])
            if self.check is not None:
                doc["out_of_sample"] = self.check.to_dict()
                if self.nominal is not None:
                    d = self.nominal.design
                    doc["out_of_sample"]["nominal_design"] = {"wc": d.wc, "wo": d.wo, "wr": list(d.wr), "b0": d.b0}
        if emitted is not None:
            doc["emitted"] = sorted(emitted)
            doc["emit_command"] = command
        return doc

    def write_mat(self, path: str | Path) -> None:
        """Write the discrete controller of the document (its ``discrete`` arrays, in the plant's units) as a
        MATLAB ``.mat`` file (:func:`eadrc.export.write_mat`)."""
        from ..export import discrete_document, discrete_units, write_mat

        design = self.job.design
        write_mat(path, discrete_document(self.controller()), discrete_units(design.plant, design.observer.n))


def emitted_controller(res: TuneResult) -> DiscreteDesign:
    """The discrete controller of a tuning: the one the Exp1 comparison simulates.

    The tuned design at ``spec.ts`` (default 1 ms), ZOH and Francis law, with the command limits of the plant
    that Exp1 simulates (:func:`eadrc.analysis.tuning.result.exp1_plant`: the plant's ``input_limit``; unlimited
    without one; the ECP 205a's linear model: its physical model's ±2 N m). The observer and law use only the
    ``b0``, so it has an ``eadrc codegen`` command line (:func:`eadrc.cli.codegen_command_line`).
    """
    from ..analysis.tuning.result import exp1_plant

    lim = exp1_plant(res.design.plant).input_limit
    ts = res.spec.ts or 1e-3
    return res.design.discretize(ts) if lim is None else res.design.discretize(ts, u_min=-lim, u_max=lim)


def no_exp1_reason(plant: PlantBase, amplitude: float | None = None) -> str | None:
    """Why the Exp1 comparison cannot run on ``plant`` with the reference ``amplitude`` (None: it can)."""
    from ..analysis.tuning.result import exp1_plant

    if not plant.has_model:
        return "a measured frequency response cannot be simulated (it needs a plant model)"
    if amplitude is None and exp1_plant(plant).defaults.reference_amplitude is None:
        return (f"the plant has no default reference amplitude: give --amplitude ({plant.output_unit}) or "
                "[defaults] reference_amplitude in its plant file, or --no-simulate")
    return None
