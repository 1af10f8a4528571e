"""Scenario tuning's checks: the tuned controller verified on each scenario plant, and the pass rate over samples.

A scenario design is the tuned design with another plant (:meth:`~eadrc.design.Design.replace`: the same
``wc``, ``wo``, ``wr`` and ``b0``, so the controller is the same and only the plant differs). Its constraints are
verified by :func:`~.verify.constraint_values`, as for the nominal plant; "meets the spec" is: stable by the
margin finder and every constraint holds (:attr:`~.result.ScenarioCheck.holds`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .base import ConstraintValue
from .constraints import constraints_of
from .result import ScenarioCheck
from .verify import constraint_values

if TYPE_CHECKING:
    from ...design import Design
    from ...design.plants import PlantBase
    from ...design.uncertainty import Uncertainty
    from ..frequency import MarginResult
    from .spec import TuneSpec

__all__ = ["on_plant", "scenario_values", "worst_values", "scenario_checks", "meets_spec", "PassRate", "OutOfSample",
           "out_of_sample", "fresh_uncertainty", "OUT_OF_SAMPLE_SEED_OFFSET", "OUT_OF_SAMPLE_SIZE"]


def on_plant(design: Design, plant: PlantBase) -> Design:
    """``design`` closed around ``plant`` (the same controller: its b0 is kept)."""
    return design if plant == design.plant else design.replace(plant=plant)


def scenario_values(design: Design, spec: TuneSpec,
                    plants: Sequence[PlantBase]) -> list[tuple[ConstraintValue, ...]]:
    """The verified constraint values of ``design`` on each plant of ``plants``."""
    return [constraint_values(on_plant(design, p), spec) for p in plants]


def worst_values(per_plant: Sequence[tuple[ConstraintValue, ...]]) -> tuple[ConstraintValue, ...]:
    """Each constraint's worst value over the plants (the smallest for ``"min"``, the largest for ``"max"``; a
    nan, an unevaluated or unstable value, is the worst)."""
    out = []
    for vals in zip(*per_plant, strict=True):
        def badness(c: ConstraintValue) -> float:
            return math.inf if math.isnan(c.value) else (-c.value if c.kind == "min" else c.value)

        out.append(max(vals, key=badness))
    return tuple(out)


def scenario_checks(design: Design, spec: TuneSpec, plants: Sequence[PlantBase],
                    nominal: tuple[tuple[ConstraintValue, ...], MarginResult] | None = None
                    ) -> tuple[ScenarioCheck, ...]:
    """A :class:`~.result.ScenarioCheck` per plant (``nominal``: the first plant's values and margins, when
    already computed)."""
    from ..frequency import margins as exact_margins

    out = []
    for i, p in enumerate(plants):
        if i == 0 and nominal is not None:
            cons, m = nominal
        else:
            d = on_plant(design, p)
            m = exact_margins(d, ts=spec.ts)
            cons = constraint_values(d, spec, m)
        out.append(ScenarioCheck(i, p, cons, m))
    return tuple(out)


def meets_spec(design: Design, spec: TuneSpec, plant: PlantBase) -> bool:
    """Whether ``design``'s controller on ``plant`` is stable and meets every constraint of ``spec``."""
    return scenario_checks(design, spec, [plant])[0].holds


OUT_OF_SAMPLE_SEED_OFFSET = 1
"""The out-of-sample check draws from the uncertainty with its seed plus this offset (draws ``0 … n − 1``): a
stream independent of the scenario draws, the same for every scenario count, and the samples that
``eadrc robust`` gives for the same table with ``seed + 1``."""
OUT_OF_SAMPLE_SIZE = 1000
"""The out-of-sample check's default number of draws."""


@dataclass(frozen=True)
class PassRate:
    """How often one design meets the spec over the out-of-sample draws.

    Attributes
    ----------
    label : str
        The design's name (``"nominal"``: the tuning without scenarios, ``"scenario"``: with them).
    samples : int
        Draws evaluated.
    passed : int
        Draws on which the loop is stable and every constraint holds.
    stable : int
        Draws with a stable closed loop (margin finder).
    failures : dict
        Per constraint name, the draws on which it fails (``"stability"``: unstable loops).
    worst : dict
        Per constraint name, its worst value over the draws (in the constraint's units; nan: an unstable draw).
    """

    label: str
    samples: int
    passed: int
    stable: int
    failures: dict
    worst: dict

    @property
    def rate(self) -> float:
        """``passed / samples`` [1]."""
        return self.passed / self.samples if self.samples else math.nan

    def to_dict(self) -> dict:
        """Plain dict for JSON (``pass_rate`` and ``stable_rate`` as fractions [1])."""
        return {"label": self.label, "samples": self.samples, "passed": self.passed, "pass_rate": self.rate,
                "stable": self.stable, "stable_rate": self.stable / self.samples if self.samples else math.nan,
                "failures": dict(self.failures),
                "worst": {k: (None if math.isnan(v) else v) for k, v in self.worst.items()}}


@dataclass(frozen=True)
class OutOfSample:
    """The pass rates of several designs on one fresh draw of the uncertainty.

    Attributes
    ----------
    seed : int
        The fresh draw's seed (the uncertainty's plus :data:`OUT_OF_SAMPLE_SEED_OFFSET`).
    samples : int
        The draws ``0 … samples − 1`` of that seed.
    rates : tuple of PassRate
        One per design, in the order given.
    path : str
        What evaluated the samples (``"eadrc.analysis.robust"``: the Monte Carlo path of ``eadrc robust``).
    """

    seed: int
    samples: int
    rates: tuple[PassRate, ...]
    path: str = "eadrc.analysis.robust"

    def rate(self, label: str) -> PassRate:
        """The :class:`PassRate` of ``label``."""
        return next(r for r in self.rates if r.label == label)

    def to_dict(self) -> dict:
        """Plain dict for JSON: the draws (``seed``, ``draws = [first, last]``), ``samples``, ``rates``."""
        return {"seed": self.seed, "draws": [0, self.samples - 1], "samples": self.samples, "path": self.path,
                "rates": [r.to_dict() for r in self.rates]}

    def table_lines(self) -> list[str]:
        """The pass-rate table as text lines (one row per design)."""
        lines = [f"out-of-sample check: {self.samples} fresh plants (draws 0 ... {self.samples - 1} with seed "
                 f"{self.seed}, as eadrc robust with that seed)",
                 f"{'tuning':12s}{'pass rate [%]':>15s}{'stable [%]':>12s}  failing constraints (draws)"]
        for r in self.rates:
            fails = ", ".join(f"{k} {v}" for k, v in r.failures.items() if v) or "none"
            lines.append(f"{r.label:12s}{100 * r.rate:15.1f}{100 * r.stable / max(r.samples, 1):12.1f}  {fails}")
        return lines


def _pass_rate(label: str, design: Design, spec: TuneSpec, uncertainty: Uncertainty, samples: int) -> PassRate:
    """Evaluate ``design``'s controller on draws ``0 … samples − 1`` of ``uncertainty`` by the Monte Carlo path
    (:func:`eadrc.analysis.robust.robust`, in this process), which applies the tuner's verification path."""
    from ..robust import robust

    res = robust(design, uncertainty, samples, ts=spec.ts, spec=spec)
    names = [c.name for c in constraints_of(spec)]
    failures = {"stability": 0, **{n: 0 for n in names}}
    for smp in res.samples:
        failures["stability"] += not smp.stable
        for c in smp.constraints:
            failures[c.name] += not c.holds
    per = [tuple(smp.constraints) for smp in res.samples]
    worst = {c.name: c.value for c in worst_values(per)} if per else {}
    passed = sum(bool(smp.meets_spec) for smp in res.samples)
    stable = sum(bool(smp.stable) for smp in res.samples)
    return PassRate(label, samples, passed, stable, failures, worst)


def fresh_uncertainty(uncertainty: Uncertainty, offset: int = OUT_OF_SAMPLE_SEED_OFFSET) -> Uncertainty:
    """``uncertainty`` with its seed moved by ``offset`` (the out-of-sample check's independent draw)."""
    return dataclasses.replace(uncertainty, seed=uncertainty.seed + int(offset))


def out_of_sample(designs: Mapping[str, Design], spec: TuneSpec, uncertainty: Uncertainty,
                  samples: int = OUT_OF_SAMPLE_SIZE, progress: Callable[[str], None] | None = None) -> OutOfSample:
    """The pass rate (stable and every constraint met) of each design on the same fresh draw.

    Parameters
    ----------
    designs : mapping of str to Design
        The designs by label (e.g. ``{"nominal": …, "scenario": …}``), each on the uncertainty's nominal plant.
    spec : TuneSpec
        The constraints (resolved for the nominal plant).
    uncertainty : Uncertainty
        The spread; the fresh draw is :func:`fresh_uncertainty` of it, draws ``0 … samples − 1``.
    samples : int
        Number of draws, >= 1.
    progress : callable, optional
        Called with one line per design.

    Returns
    -------
    OutOfSample
    """
    say = progress or (lambda _msg: None)
    fresh = fresh_uncertainty(uncertainty)
    rates: list[PassRate] = []
    done: list[tuple[Design, PassRate]] = []
    for label, d in designs.items():
        same = next((r for e, r in done if e == d), None)  # the same design: the same numbers
        if same is None:
            say(f"out-of-sample check of the {label} tuning on {samples} draws")
            same = _pass_rate(label, d, spec, fresh, samples)
            done.append((d, same))
        rates.append(dataclasses.replace(same, label=label))
    return OutOfSample(fresh.seed, samples, tuple(rates))
