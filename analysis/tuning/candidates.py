"""The designs a tuning has verified: each point checked once, remembered across every solve of that tuning.

A :class:`Candidate` is one point of the free parameters with its verified constraint values (the worst over the
scenario plants, :mod:`.scenarios`) and its stability by the margin finder. :class:`Candidates` keeps them for
one call of :func:`~.solve.tune`: a design verified to meet every constraint, wherever it was met (the main solve,
a drop-one solve of the infeasibility analysis, the start design), is never lost, and the verdicts drawn from it
are those of the verification path, never of the NLP's grid.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from .base import ConstraintValue
from .loop import Problem

__all__ = ["Candidate", "Candidates"]


@dataclass(frozen=True)
class Candidate:
    """One verified point.

    Attributes
    ----------
    x : ndarray
        The point (logarithms of the free parameters, as in the NLP).
    stable : bool
        Whether the loop is stable by the margin finder on every scenario plant.
    values : tuple of ConstraintValue
        Every constraint of the spec, verified (the worst over the scenario plants; empty when unstable).
    objective : float
        The objective at ``x`` (1 per term is the start design).
    """

    x: np.ndarray
    stable: bool
    values: tuple[ConstraintValue, ...]
    objective: float

    def value(self, name: str) -> float | None:
        """The verified value of the constraint ``name`` (None: unstable, or no such constraint)."""
        return next((v.value for v in self.values if v.name == name), None) if self.stable else None

    def meets(self, skip: str | None = None) -> bool:
        """Whether the loop is stable and every constraint but ``skip`` holds on the verification path."""
        return self.stable and all(v.holds for v in self.values if v.name != skip)

    def violated(self) -> tuple[ConstraintValue, ...]:
        """The constraints that do not hold (every one when unstable)."""
        return tuple(v for v in self.values if not v.holds)


class Candidates:
    """The points one tuning has verified (each verified once; :meth:`check`).

    Parameters
    ----------
    prob : Problem
        The tuning problem (its spec, plants and free parameters).
    objective : callable
        ``x -> float``: the objective at a point (the main NLP's).
    """

    def __init__(self, prob: Problem, objective: Callable[[np.ndarray], float]):
        self.prob = prob
        self._objective = objective
        self._by_point: dict[bytes, Candidate] = {}

    def check(self, x: np.ndarray) -> Candidate:
        """The verified candidate at ``x`` (computed on first sight, then remembered)."""
        from ..frequency import margins as exact_margins
        from .scenarios import on_plant, scenario_values, worst_values

        x = np.asarray(x, float)
        key = x.tobytes()
        if key not in self._by_point:
            prob = self.prob
            d = prob.design(x)
            stable = bool(np.all(np.isfinite(x))) and all(
                exact_margins(on_plant(d, p), ts=prob.spec.ts).stable for p in prob.plants)
            values = worst_values(scenario_values(d, prob.spec, prob.plants)) if stable else ()
            f = float(self._objective(x)) if stable else math.inf
            self._by_point[key] = Candidate(x.copy(), stable, values, f)
        return self._by_point[key]

    def __iter__(self) -> Iterator[Candidate]:
        return iter(self._by_point.values())

    def __len__(self) -> int:
        return len(self._by_point)

    def feasible(self) -> list[Candidate]:
        """The candidates that meet every constraint, the lowest objective first (ties: in the order seen)."""
        return sorted((c for c in self if c.meets()), key=lambda c: c.objective)
