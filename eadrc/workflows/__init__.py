"""Whole jobs of the library: what a command runs, callable from Python, returning a named report.

A workflow combines the stages (design, analysis, the C code, the documents of :mod:`eadrc.export`) into one job
and returns its report; the command line only reads the job from its flags and files, calls it and formats the
report. Nothing here parses flags, prints, or draws: figures and files are the caller's (each report names the
plot function of its result).

- :class:`~eadrc.workflows.tune.TuneJob` → :class:`~eadrc.workflows.tune.TuneReport` (``eadrc tune``)
- :class:`~eadrc.workflows.robust.MonteCarloJob` → :class:`~eadrc.workflows.robust.RobustReport` (``eadrc robust``)
- :class:`~eadrc.workflows.simulate.SimulateJob` → :class:`~eadrc.workflows.simulate.SimulateReport`
  (``eadrc simulate``)
"""

from __future__ import annotations

from .robust import MonteCarloJob, RobustReport
from .simulate import SimulateJob, SimulateReport
from .tune import TuneJob, TuneReport

__all__ = ["TuneJob", "TuneReport", "MonteCarloJob", "RobustReport", "SimulateJob", "SimulateReport"]
