"""The tuner's results: :class:`TuneResult` (the tuned design and its evidence), the Exp1 comparison."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ...design import Design
from .constraints import ConstraintValue
from .spec import TuneSpec

if TYPE_CHECKING:
    from ...design.plants import PlantBase
    from ..frequency import MarginResult

__all__ = ["TuneResult", "GridSearchResult", "Exp1Comparison", "exp1_comparison", "EXP1_KEYS", "constraint_unit",
           "ParameterAtBound", "baseline_label", "is_default_design", "START_LABEL",
           "exp1_plant", "ScenarioCheck", "Verdict"]

START_LABEL = "start design"
"""The baseline's label unless it is the start design of its plant's defaults and they name it
(:attr:`~eadrc.design.plants.PlantDefaults.design_label`)."""


def is_default_design(design: Design) -> bool:
    """Whether ``design`` is the start design of its plant's defaults: RESO with the defaults' ωc, ωo and ωr, all
    observer poles at −ωo and b0 the plant's high-frequency gain (False when the defaults lack one of them or the
    plant has no model to give b0)."""
    d, p = design.plant.defaults, design.plant
    if d.wc is None or d.wo is None or d.wr is None or not p.has_model:
        return False
    return (design.observer.name == "reso" and design.poles is None and math.isclose(design.wc, d.wc)
            and math.isclose(design.wo, d.wo) and len(design.wr) == len(d.wr)
            and all(math.isclose(a, b) for a, b in zip(design.wr, d.wr, strict=True))
            and math.isclose(design.b0, p.b))


def baseline_label(design: Design, given: bool = True) -> str:
    """The baseline's label: the plant's defaults' ``design_label`` when ``design`` is their start design
    (:func:`is_default_design`; the ECP 205a's file calls it "hand tuning (paper)"), else :data:`START_LABEL`.
    ``given`` is whether the caller chose the start design; the label follows what the design is either way."""
    del given  # a start design the user gives that equals the defaults' is still theirs
    label = design.plant.defaults.design_label
    return label if label is not None and is_default_design(design) else START_LABEL


@dataclass(frozen=True)
class ParameterAtBound:
    """A free parameter that ends at a bound of its range (a better design may lie beyond it).

    Attributes
    ----------
    name : str
        ``wo``, ``wr``, ``wc`` or ``b0``.
    side : str
        ``"lower"`` or ``"upper"``.
    value : float
        Its tuned value (rad/s; b0 in its own unit).
    lo, hi : float
        The range (b0: in b0's unit, the factors times the plant's b0; ω_o's upper end with ``ts`` at most
        ``max_wo_ts/ts``).
    """

    name: str
    side: str
    value: float
    lo: float
    hi: float

    def to_dict(self) -> dict:
        """Plain dict for JSON: name, side, value, range [lo, hi]."""
        return {"name": self.name, "side": self.side, "value": self.value, "range": [self.lo, self.hi]}

    def sentence(self) -> str:
        """One line for the report, e.g. ``wo ends at its upper bound 600 (range 20 … 600)``."""
        return (f"{self.name} ends at its {self.side} bound {self.value:.6g} (range {self.lo:.6g} … {self.hi:.6g}): "
                "a better design may lie beyond it")


def _design_doc(d: Design, ts: float | None) -> dict:
    return {"observer": d.observer.name, "wc": d.wc, "wo": d.wo, "wr": list(d.wr), "b0": d.b0, "ts": ts}


def _settings_doc(spec: TuneSpec) -> dict:
    """The resolved fields that follow the plant (:data:`~.spec.PLANT_FIELDS`) and the objective."""
    from .spec import PLANT_FIELDS

    out: dict = {"objective": spec.objective, "free": list(spec.free), "n_grid": spec.n_grid}
    for key in PLANT_FIELDS:
        v = getattr(spec, key)
        out[key] = list(v) if isinstance(v, tuple) else v
    return out


def constraint_unit(name: str, plant: PlantBase | None = None) -> str:
    """The unit of a constraint's ``bound`` and ``value`` for ``plant`` (``"1"``: dimensionless, e.g. the disk
    margin α; without a plant a unit that follows it is in words).

    Examples
    --------
    >>> from eadrc.design.plants import TfPlant
    >>> constraint_unit("pm"), constraint_unit("noise_rms"), constraint_unit("disk_margin")
    ('deg', 'input unit', '1')
    >>> constraint_unit("noise_rms", TfPlant(num=(1.0,), den=(1.0, 1.0, 0.0), input_unit="V", output_unit="rad/s"))
    'V'
    """
    from .constraints import CONSTRAINTS

    cls = {c.name: c for c in CONSTRAINTS}.get(name)
    return (cls(0.0).unit_for(plant) if cls is not None else "") or "1"


def _constraint_docs(values: tuple[ConstraintValue, ...]) -> list[dict]:
    """Each constraint's dict with its ``unit`` (the plant's, from the value) and ``holds`` (whether the value
    meets the bound)."""
    return [{**c.to_dict(), "unit": c.unit or constraint_unit(c.name), "holds": bool(c.holds)} for c in values]


@dataclass(frozen=True)
class Exp1Comparison:
    """Exp1 (nominal, physical plant) metrics (:data:`EXP1_KEYS`) of the tuned and the baseline design, both at
    one reference frequency ``reference_hz`` [Hz] (the plant's ``reference_hz``, else ``spec.w_ref/2π``)."""

    tuned: dict
    baseline: dict
    reference_hz: float | None = None

    def to_dict(self) -> dict:
        """Plain dict for JSON: ``{"tuned": {...}, "baseline": {...}}``."""
        return {"tuned": dict(self.tuned), "baseline": dict(self.baseline)}


EXP1_KEYS = ("rms_error_ss", "max_error_ss", "ise", "control_rms", "control_noise_rms")
"""The Exp1 metrics of :func:`exp1_comparison`."""


@dataclass(frozen=True)
class ScenarioCheck:
    """One scenario plant of a scenario tuning, verified: the tuned controller on that plant.

    Attributes
    ----------
    index : int
        The scenario's index (0: the nominal plant).
    plant : PlantBase
        The scenario plant.
    constraints : tuple of ConstraintValue
        Every constraint of the spec on this plant, verified (:func:`~.verify.constraint_values`).
    margins : MarginResult
        The margin finder's result on this plant (at ``spec.ts``).
    """

    index: int
    plant: PlantBase
    constraints: tuple[ConstraintValue, ...]
    margins: MarginResult

    @property
    def holds(self) -> bool:
        """Whether the loop is stable (margin finder) and every constraint holds on this plant."""
        return bool(self.margins.stable and all(c.holds for c in self.constraints))

    def to_dict(self) -> dict:
        """Plain dict for JSON: index, stable, meets_spec, constraints (with units), margins."""
        return {"index": self.index, "stable": bool(self.margins.stable), "meets_spec": self.holds,
                "constraints": _constraint_docs(self.constraints), "margins": self.margins.to_dict()}


def _violation_text(v: ConstraintValue) -> str:
    """``disk_margin 0.08475 < 0.45 (short by 0.3653)``: a violated constraint, its bound and by how much."""
    unit = "" if v.unit in ("", "1") else f" {v.unit}"
    if math.isnan(v.value):
        return f"{v.name} not evaluated (bound {v.bound:.4g}{unit})"
    rel, gap = ("<", v.bound - v.value) if v.kind == "min" else (">", v.value - v.bound)
    return f"{v.name} {v.value:.4g}{unit} {rel} {v.bound:.4g}{unit} (by {gap:.4g}{unit})"


@dataclass(frozen=True)
class Verdict:
    """The tuned design against the start design: does the start meet the spec, and what does the result cost.

    Attributes
    ----------
    start_violations : tuple of ConstraintValue
        The constraints the start design does not meet (the worst over the scenario plants), empty when it meets
        every one (or is unstable: see ``start_stable``).
    start_stable : bool
        Whether the start design's loop is stable by the margin finder.
    start_kept : bool
        Whether the result is the start design itself (it meets every constraint and no verified design with a
        lower objective was found).
    objective, start_objective : float
        The result's and the start design's objective (1 per term is the start design).
    """

    start_violations: tuple[ConstraintValue, ...]
    start_stable: bool
    start_kept: bool
    objective: float
    start_objective: float

    @property
    def start_meets(self) -> bool:
        """Whether the start design is stable and meets every constraint."""
        return self.start_stable and not self.start_violations

    @property
    def ratio(self) -> float:
        """The result's objective over the start design's."""
        return self.objective / self.start_objective

    def sentence(self) -> str:
        """The report's first line: the start design's standing and what the result costs against it."""
        if self.start_kept:
            return (f"the start design meets every constraint and no verified design with a lower objective was "
                    f"found: the result is the start design itself (objective {self.start_objective:.4g})")
        if self.start_meets:
            return (f"the start design meets every constraint; the tuned design lowers the objective to "
                    f"{self.objective:.4g} from {self.start_objective:.4g} ({self.ratio:.3g} times the start's)")
        why = ("its closed loop is unstable" if not self.start_stable
               else ", ".join(_violation_text(v) for v in self.start_violations))
        cost = (f"costs {self.ratio:.3g} times the start's objective ({self.objective:.4g} against "
                f"{self.start_objective:.4g})" if self.objective > self.start_objective else
                f"also lowers the objective to {self.objective:.4g} from {self.start_objective:.4g}")
        return f"the start design violates the spec ({why}); the tuned design meets every constraint and {cost}"

    def to_dict(self) -> dict:
        """Plain dict for JSON: start_meets, start_stable, start_kept, start_violations (names), objective,
        start_objective, ratio (both objectives in units of one term of the start design) and the sentence."""
        return {"start_meets": self.start_meets, "start_stable": self.start_stable, "start_kept": self.start_kept,
                "start_violations": [v.name for v in self.start_violations], "objective": self.objective,
                "start_objective": self.start_objective, "ratio": self.ratio, "sentence": self.sentence()}


@dataclass(frozen=True)
class TuneResult:
    """The tuned design and its evidence.

    Attributes
    ----------
    design : Design
        The tuned continuous design (discretise it at ``spec.ts`` for the drive).
    spec : TuneSpec
    objective : float
        Objective value (1 per term = the start design, the baseline).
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
    refinements : int
        Grid refinements where the exact check disagreed with the grid (at most
        :data:`~.solve.VERIFY_REFINEMENTS`).
    grid_points : int
        Points of the NLP's final frequency grid.
    at_bounds : tuple of ParameterAtBound
        The free parameters that end at a bound of their range.
    baseline_label : str
        The plant's defaults' ``design_label`` or :data:`START_LABEL` (:func:`baseline_label`).
    scenarios : tuple of ScenarioCheck
        Scenario tuning: every scenario plant's verified constraint values (the nominal first; empty for plain
        tuning). ``constraints`` and ``margins`` above are the nominal plant's.
    verdict : Verdict or None
        The result against the start design (None without verification).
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
    refinements: int = 0
    grid_points: int = 0
    at_bounds: tuple[ParameterAtBound, ...] = ()
    baseline_label: str = START_LABEL
    scenarios: tuple[ScenarioCheck, ...] = ()
    verdict: Verdict | None = None

    def to_dict(self, exp1: Exp1Comparison | None = None) -> dict:
        """The result document for JSON (``eadrc tune --json``, ``build/demo/tune.json``).

        Keys: design, margins, objective, objective_terms (relative to the baseline's), constraints (each with its
        ``unit``, :func:`constraint_unit`), solve_time_s, starts, baseline (design, margins, objective,
        constraints); with ``exp1`` its metrics under ``exp1`` and ``baseline.exp1``. The command line adds the
        ``units`` of every field and the discrete controller (:func:`eadrc.export.tune_document`). Additions:
        ``refinements``, ``grid_points``, ``at_bounds`` (list of :meth:`ParameterAtBound.to_dict`), the spec's
        resolved ``tune_settings`` (ranges, frequencies), ``baseline.label``, each constraint's ``holds`` and
        ``baseline.violates`` (the names of the constraints the baseline does not meet); with scenario tuning
        ``scenarios`` (list of :meth:`ScenarioCheck.to_dict`) and ``objective_plant`` (``"nominal"``); with
        verification ``verdict`` (:meth:`Verdict.to_dict`)."""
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
            "refinements": self.refinements,
            "grid_points": self.grid_points,
            "at_bounds": [p.to_dict() for p in self.at_bounds],
            "tune_settings": _settings_doc(self.spec),
            "baseline": {
                "label": self.baseline_label,
                "design": _design_doc(self.baseline, self.spec.ts),
                "margins": self.baseline_margins.to_dict(),
                "objective": self.baseline_objective,
                "constraints": _constraint_docs(self.baseline_constraints),
                "violates": [c.name for c in self.baseline_constraints if not c.holds],
            },
        }
        if self.verdict is not None:
            out["verdict"] = self.verdict.to_dict()
        if self.scenarios:
            out["objective_plant"] = "nominal"
            out["scenarios"] = [c.to_dict() for c in self.scenarios]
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


def exp1_plant(plant: PlantBase) -> PlantBase:
    """The plant Exp1 simulates for a design of ``plant``: the ECP 205a's physical model
    (:data:`~eadrc.analysis.time.physical.ECP205A_PHYSICAL`) for the ECP 205a, else ``plant`` itself."""
    from ..time.physical import ECP205A_PHYSICAL

    return ECP205A_PHYSICAL if plant.builtin_name == "ecp205a" else plant


def exp1_comparison(res: TuneResult, amplitude: float | None = None) -> Exp1Comparison:
    """Exp1 (nominal, ``res.spec.ts`` or 1 ms) metrics of the tuned and the baseline design on the plant: the ECP
    205a's physical model (:data:`~eadrc.analysis.time.physical.ECP205A_PHYSICAL`) for the ECP 205a, else the tuned
    design's plant as described (a chain with its physical effects, a TF with its limit, quantisation and noise;
    a measured response is refused: it cannot be simulated). ``amplitude``: the reference's, in the output's unit
    (None: the plant's default ``reference_amplitude``, required for a plant without one).

    Both designs track one reference: the plant's ``reference_hz`` (the ECP 205a: 2.44 Hz), else the tuner's
    ``w_ref/2π`` (each design's own ω_r would make every RESO design look perfect at its own frequency)."""
    from ..time.experiments import run_experiment

    plant = res.design.plant
    plant.require_model("the Exp1 simulation")
    sim_plant = exp1_plant(plant)
    hz = sim_plant.defaults.reference_hz
    hz = float(hz) if hz is not None else res.spec.w_ref / (2.0 * math.pi)
    out = {}
    for label, d in (("tuned", res.design), ("baseline", res.baseline)):
        r = run_experiment("exp1", observer=d.observer.name, wc=d.wc, wo=d.wo, wr=d.wr[0] if d.wr else None,
                           b0=d.b0, ts=res.spec.ts or 1e-3, jit=True, progress=False, plant=sim_plant,
                           amplitude=amplitude, reference_hz=hz)
        m = r.runs[0].result.metrics.to_dict()
        out[label] = {k: m[k] for k in EXP1_KEYS}
    return Exp1Comparison(**out, reference_hz=hz)
