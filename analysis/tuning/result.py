"""The tuner's results: :class:`TuneResult` (the tuned design and its evidence), the Exp1 comparison."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ...design import Design
from .constraints import ConstraintValue
from .spec import TuneSpec

if TYPE_CHECKING:
    from ..frequency import MarginResult

__all__ = ["TuneResult", "GridSearchResult", "Exp1Comparison", "exp1_comparison", "EXP1_KEYS", "constraint_unit"]


def _design_doc(d: Design, ts: float | None) -> dict:
    return {"observer": d.observer.name, "wc": d.wc, "wo": d.wo, "wr": list(d.wr), "b0": d.b0, "ts": ts}


def constraint_unit(name: str) -> str:
    """The unit of a constraint's ``bound`` and ``value`` (``"1"``: dimensionless, e.g. the disk margin α).

    Examples
    --------
    >>> constraint_unit("pm"), constraint_unit("noise_rms"), constraint_unit("disk_margin")
    ('deg', 'N m', '1')
    """
    from .constraints import CONSTRAINTS

    units = {c.name: c.unit for c in CONSTRAINTS}
    return units.get(name) or "1"


def _constraint_docs(values: tuple[ConstraintValue, ...]) -> list[dict]:
    return [{**c.to_dict(), "unit": constraint_unit(c.name)} for c in values]


@dataclass(frozen=True)
class Exp1Comparison:
    """Exp1 (nominal, physical plant) metrics (:data:`EXP1_KEYS`) of the tuned and the baseline design."""

    tuned: dict
    baseline: dict

    def to_dict(self) -> dict:
        """Plain dict for JSON: ``{"tuned": {...}, "baseline": {...}}``."""
        return {"tuned": dict(self.tuned), "baseline": dict(self.baseline)}


EXP1_KEYS = ("rms_error_ss", "max_error_ss", "ise", "control_rms", "control_noise_rms")
"""The Exp1 metrics of :func:`exp1_comparison`."""


@dataclass(frozen=True)
class TuneResult:
    """The tuned design and its evidence.

    Attributes
    ----------
    design : Design
        The tuned continuous design (discretise it at ``spec.ts`` for the drive).
    spec : TuneSpec
    objective : float
        Objective value (1 per term = the paper's hand tuning).
    constraints : tuple of ConstraintValue
        Every constraint, verified (margins from the exact margin finder).
    margins : MarginResult
        The margin finder's result for the design.
    baseline : Design
    baseline_objective : float
    baseline_constraints : tuple of ConstraintValue
    baseline_margins : MarginResult
    starts : int
        Number of multi-start runs; ``solve_time`` the optimiser wall time [s].
    """

    design: Design
    spec: TuneSpec
    objective: float
    constraints: tuple[ConstraintValue, ...]
    margins: MarginResult
    baseline: Design
    baseline_objective: float
    baseline_constraints: tuple[ConstraintValue, ...]
    baseline_margins: MarginResult
    starts: int
    solve_time: float
    history: tuple[dict, ...] = field(default=())

    def to_dict(self, exp1: Exp1Comparison | None = None) -> dict:
        """The result document for JSON (``eadrc tune --json``, ``build/demo/tune.json``).

        Keys: design, margins, objective, objective_terms (relative to the baseline's), constraints (each with its
        ``unit``, :func:`constraint_unit`), solve_time_s, starts, baseline (design, margins, objective,
        constraints); with ``exp1`` its metrics under ``exp1`` and ``baseline.exp1``. The command line adds the
        ``units`` of every field and the discrete controller (:func:`eadrc.export.tune_document`)."""
        from .objectives import evaluate

        ev_t, ev_b = evaluate(self.design, self.spec), evaluate(self.baseline, self.spec)
        out = {
            "design": _design_doc(self.design, self.spec.ts),
            "margins": self.margins.to_dict(),
            "objective": self.objective,
            "objective_terms": {k: v / ev_b.terms[k] for k, v in ev_t.terms.items()},
            "constraints": _constraint_docs(self.constraints),
            "solve_time_s": self.solve_time,
            "starts": self.starts,
            "baseline": {
                "design": _design_doc(self.baseline, self.spec.ts),
                "margins": self.baseline_margins.to_dict(),
                "objective": self.baseline_objective,
                "constraints": _constraint_docs(self.baseline_constraints),
            },
        }
        if exp1 is not None:
            out["exp1"] = dict(exp1.tuned)
            out["baseline"]["exp1"] = dict(exp1.baseline)
        return out


@dataclass(frozen=True)
class GridSearchResult:
    """Best point of :func:`~.solve.grid_search`.

    Attributes
    ----------
    design : Design or None
        The best feasible grid design (None: no grid point is feasible).
    objective : float
        Its objective (inf when none is feasible).
    n_feasible : int
        Feasible grid points.
    """

    design: Design | None
    objective: float
    n_feasible: int


def exp1_comparison(res: TuneResult) -> Exp1Comparison:
    """Exp1 (nominal, physical plant, ``res.spec.ts`` or 1 ms) metrics of the tuned and the baseline design."""
    from ..experiments import run_experiment

    out = {}
    for label, d in (("tuned", res.design), ("baseline", res.baseline)):
        r = run_experiment("exp1", observer=d.observer.name, wc=d.wc, wo=d.wo, wr=d.wr[0] if d.wr else None,
                           b0=d.b0, ts=res.spec.ts or 1e-3, jit=True, progress=False)
        m = r.runs[0].result.metrics.to_dict()
        out[label] = {k: m[k] for k in EXP1_KEYS}
    return Exp1Comparison(**out)
