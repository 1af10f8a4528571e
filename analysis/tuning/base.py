"""The constraint protocol: :class:`Constraint` (name, unit, sense, bound; NLP rows, verified value, tightening,
push) and the records it works with (:class:`Rows`, :class:`Push`, :class:`ConstraintValue`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

if TYPE_CHECKING:
    from ...design.plants import PlantBase
    from .nlp_loop import NlpLoop
    from .objectives import Evaluation
    from .spec import TuneSpec
    from .verified import VerifiedLoop

__all__ = ["Constraint", "Rows", "Push", "ConstraintValue"]


@dataclass(frozen=True)
class Rows:
    """NLP rows ``lo <= expr <= hi`` (CasADi vector, bounds per row)."""

    expr: Any
    lo: float
    hi: float


@dataclass(frozen=True)
class Push:
    """How the infeasibility analysis pushes a dropped constraint: a variable ``t`` with the rows ``slack``.

    Attributes
    ----------
    slack : Rows
        The rows that tie ``t`` to the loop.
    sign : float
        The NLP minimises ``sign·t`` (+1: the best ``t`` is the smallest; −1: the largest).
    t_bounds : tuple of float
        Bounds of ``t``.
    direct : bool
        The slack is ``value − t <= 0``: the best ``t`` at a point is its value (else found by bisection).
    """

    slack: Rows
    sign: float
    t_bounds: tuple[float, float]
    direct: bool


@dataclass(frozen=True)
class ConstraintValue:
    """One constraint of the spec evaluated for a design (``value`` in the constraint's own units)."""

    name: str
    bound: float
    value: float
    kind: str  # "min" (value >= bound) or "max" (value <= bound)
    active: bool
    unit: str = ""
    """The unit of ``bound`` and ``value`` in the plant's units ("": dimensionless)."""

    @property
    def holds(self) -> bool:
        """Whether the constraint is met (with a relative tolerance of 1e-6)."""
        tol = 1e-6 * max(1.0, abs(self.bound))
        return self.value >= self.bound - tol if self.kind == "min" else self.value <= self.bound + tol

    def to_dict(self) -> dict:
        """Plain dict for JSON: name, bound, value, kind, active."""
        return {"name": self.name, "bound": self.bound, "value": self.value, "kind": self.kind,
                "active": self.active}


@dataclass(frozen=True)
class Constraint:
    """The protocol of a constraint (the base class; see the module docstring for each one).

    Attributes
    ----------
    name, unit, sense : str
        Class attributes: the name used everywhere (reports, targets, NLP groups), the unit (in words for a
        unit that follows the plant, e.g. ``"input unit"``: :meth:`unit_for` gives the plant's) and ``"min"``
        or ``"max"``.
    bound : float
        The spec's bound.
    """

    name: ClassVar[str]
    unit: ClassVar[str] = ""
    sense: ClassVar[str] = "min"
    field: ClassVar[str | None] = None
    """The :class:`~.spec.TuneSpec` field of the bound (None switches the constraint off)."""
    bound: float

    @classmethod
    def from_spec(cls, spec: TuneSpec) -> Constraint | None:
        """The constraint that ``spec`` imposes, or None when it is off."""
        b = getattr(spec, cls.field)
        return None if b is None else cls(float(b))

    def unit_for(self, plant: PlantBase | None) -> str:
        """The unit of the bound and the value for ``plant`` (its input or output unit where the constraint's
        follows the plant; None: the unit in words)."""
        return self.unit

    def nlp(self, loop: NlpLoop, target: float) -> Rows | None:
        """The NLP rows at the internal ``target`` (None: nothing to impose on this grid)."""
        return None

    def verified(self, vl: VerifiedLoop) -> float | None:
        """The value by the independent verification path (None: not evaluated)."""
        raise NotImplementedError

    def misses_dense(self, ev: Evaluation, target: float) -> bool:
        """Whether the dense-grid evaluation misses the ``target`` (a peak between NLP grid points)."""
        return False

    def tighten(self, target: float, value: float) -> float | None:
        """The next internal target when the verified ``value`` misses the bound (None: cannot tighten)."""
        return None

    pushable: ClassVar[bool] = True
    """Whether the infeasibility analysis pushes it (:meth:`push`)."""

    def push(self, loop: NlpLoop, t) -> Push | None:
        """The infeasibility analysis's rows in the variable ``t``."""
        return None

    def shortfall(self, reach: float) -> float:
        """How far (relatively) ``reach`` falls short of the bound (<= 0: met)."""
        return (self.bound - reach) / self.bound

    def note(self, spec: TuneSpec) -> str:
        """What the reported best value is (appended to the infeasibility message)."""
        return ""

    def value(self, vl: VerifiedLoop, tol_active: float) -> ConstraintValue:
        """The :class:`ConstraintValue` of ``design`` (*active* within ``tol_active`` of the bound)."""
        v = self.verified(vl)
        value = math.nan if v is None else float(v)
        rel = abs(value - self.bound) / max(abs(self.bound), 1e-12)
        return ConstraintValue(self.name, float(self.bound), value, self.sense, bool(rel < tol_active),
                               self.unit_for(vl.design.plant))
