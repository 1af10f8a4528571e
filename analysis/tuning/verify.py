"""Verification: every constraint of a spec rechecked for a design on the paths of :mod:`.verified`.

A violated constraint raises :class:`~.spec.VerificationError` (internal: :func:`~.solve.tune` refines its grid,
then reports :class:`~.spec.InfeasibleSpec`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from .base import ConstraintValue
from .constraints import constraints_of
from .resolve import resolve_spec
from .spec import TuneSpec, VerificationError
from .verified import VerifiedLoop

if TYPE_CHECKING:
    from ...design import Design
    from ..frequency import MarginResult

__all__ = ["VerifiedLoop", "constraint_values", "verify"]


def constraint_values(design: Design, spec: TuneSpec, margins_result: MarginResult | None = None,
                      tol_active: float = 0.02) -> tuple[ConstraintValue, ...]:
    """Every constraint of ``spec`` evaluated for ``design`` by paths independent of the NLP (:class:`VerifiedLoop`).

    A spec with fields that follow the plant is resolved against ``design`` (:func:`~.resolve.resolve_spec`).

    Parameters
    ----------
    design : Design
        The design to check (the controller is discretised at ``spec.ts`` when given).
    spec : TuneSpec
        The constraints.
    margins_result : MarginResult, optional
        The margin finder's result for ``design`` at ``spec.ts`` (computed when omitted).
    tol_active : float
        A constraint is *active* when its value is within this relative distance of its bound.

    Returns
    -------
    tuple of ConstraintValue
        One per constraint of the spec, in the order disk margin, GM/PM, noise, decay, ω_o·Ts.
    """
    vl = VerifiedLoop(design, resolve_spec(spec, design.plant, design), margins_result)
    return tuple(c.value(vl, tol_active) for c in constraints_of(vl.spec))


def verify(design: Design, spec: TuneSpec, constraints: Sequence[ConstraintValue] | None = None) -> None:
    """Raise :class:`~.spec.VerificationError` unless every constraint holds when rechecked by the independent
    paths of :func:`constraint_values` (and the loop is stable by the margin finder)."""
    from ..frequency import margins as exact_margins

    spec = resolve_spec(spec, design.plant, design)
    cons = constraints if constraints is not None else constraint_values(design, spec)
    bad = [c for c in cons if not c.holds]
    if bad:
        c = bad[0]
        raise VerificationError(f"constraint {c.name} fails verification: value {c.value:.6g}, bound {c.bound:.6g}")
    if not exact_margins(design, ts=spec.ts).stable:
        raise VerificationError("closed loop is unstable by the margin finder")
