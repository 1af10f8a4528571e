"""eadrc.analysis — margins and sensitivities, closed-loop simulation, experiments, PSD, tuning, LMI gains.

Modules (import them directly; the names below are also reachable here, loaded on first use so that
``import eadrc.analysis`` stays cheap; no module shares its name with a function or class, so an
attribute of the package means one thing whatever has been imported)::

    frequency     loop(), margins(), closed-loop maps Ge/Gd/Gn/S/T, the Nyquist count
    time          the sampled loop in time: physical plant (friction, cogging, ripple), simulate(),
                  references, Exp1–Exp4 of the paper, the adaptive RESO's Exp5
    identify      Welch PSD identification (Fig. 9)
    tuning        tune(): the CasADi/IPOPT tuning optimiser
    robust        Monte Carlo robustness; cvxpy LMI observer gains (robust.lmi)
    interactive   the computation behind the interactive tuning view
    plots         figures (never imported by the computation modules)
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "frequency": ("loop", "margins", "Loop", "MarginResult", "Crossing", "closed_loop_maps"),
    "time.simulation": ("simulate", "SimResult", "Metrics", "Load", "step_load"),
    "time.references": ("Reference", "harmonic", "polynomial", "samples"),
    "time.experiments": ("run_experiment", "EXPERIMENTS", "ExperimentResult", "Run"),
    "identify.psd": ("welch_psd", "PSDResult"),
    "tuning": ("tune", "TuneSpec", "TuneResult", "InfeasibleSpec", "VerificationError"),
    "robust.lmi": ("lmi_observer", "LmiResult", "compare_observers"),
}
_WHERE = {name: mod for mod, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
