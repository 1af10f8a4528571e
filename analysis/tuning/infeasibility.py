"""Infeasibility analysis: which constraint binds, and the best value reachable for it.

When no verified design is found (no start of the main NLP ends feasible, or the exact check keeps failing),
each constraint in turn is dropped and pushed as far as the others allow (:meth:`~.constraints.Constraint.push`).
The search for one constraint depends on nothing that its own bound changes: the others at their bounds, the
spec's grid, a deterministic start set over the free parameters (the same whatever ``n_starts``), and the
other constraints' targets tightened by their verified gaps. Every point it meets is verified
(:class:`~.candidates.Candidates`, shared with the main solve), and its best reachable value is the verified value
of a point that meets every other constraint on the verification path. Hence the verdicts are monotone in a
bound: the same search runs for every bound, so asking for a bound at or below a reported best reachable value
finds that very point, which then meets every constraint. A verified point that meets every constraint,
wherever it was met, ends the analysis (the main solve polishes it). Only a search in which a solve converged
can name its constraint: a failed one is "unknown", never evidence of a conflict; of the named ones the
furthest (relatively) from its bound is reported.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...design import Design
from .candidates import Candidate, Candidates
from .constraints import Constraint, constraints_of
from .loop import Problem
from .nlp import Nlp, build_nlp, nlp_constraints, starts
from .spec import InfeasibleSpec

__all__ = ["analyse_infeasibility", "analysis_points", "drop_one", "slack_value", "DropOne", "CONVERGED",
           "ANALYSIS_POINTS", "ANALYSIS_GRID_STARTS", "TIGHTEN_ROUNDS", "reach_text"]

CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""IPOPT return statuses that count as a converged solve (anything else is "unknown")."""
ANALYSIS_POINTS = 64
"""Size of the deterministic start set of the infeasibility analysis: a full grid over the free parameters' log
box with ``max(3, round(ANALYSIS_POINTS ** (1/n_free)))`` cell centres per axis (plus the start design)."""
ANALYSIS_GRID_STARTS = 3
"""Drop-one solves started from the deterministic set: its best points for the dropped constraint among those
that meet all the others."""


def analysis_points(prob: Problem) -> list[np.ndarray]:
    """The analysis's deterministic start set (independent of ``n_starts``): the start design, then a full grid
    of cell centres over the free parameters' log box (:data:`ANALYSIS_POINTS`)."""
    lo, hi = prob.bounds()
    k = max(3, round(ANALYSIS_POINTS ** (1 / len(lo))))
    axes = [lo[i] + (hi[i] - lo[i]) * (np.arange(k) + 0.5) / k for i in range(len(lo))]
    return [starts(prob, 1)[0], *(np.array(p) for p in itertools.product(*axes))]


def slack_value(nlp: Nlp, x: np.ndarray) -> tuple[float | None, float]:
    """For a drop-one NLP at ``x``: the best value ``t`` of the dropped constraint's variable for which the slack
    constraint holds (None: none within its bounds), slightly backed off into the interior, and the violation of
    the remaining constraints (which do not depend on ``t``)."""
    sign, direct = nlp.push.sign, nlp.push.direct
    sl = dict(nlp.groups)["slack"]
    lo_t, hi_t = float(nlp.lbx[-1]), float(nlp.ubx[-1])

    def g(t: float) -> np.ndarray:
        return nlp.g(np.append(x, t))

    if direct:  # the slack is value − t <= 0
        gv = g(0.0)
        viol = nlp.violation(gv, skip="slack")
        t = float(np.max(gv[sl])) if np.all(np.isfinite(gv[sl])) else math.nan
        if not (math.isfinite(t) and t <= hi_t):
            return None, viol
        return max(t + 1e-6 * (1 + abs(t)), lo_t), viol

    def ok(gv):  # feasible for t <= t* (sign −1) or t >= t* (sign +1): bisection
        return bool(np.all(np.isfinite(gv[sl])) and np.all(gv[sl] >= nlp.lbg[sl]))

    good, bad = (lo_t, hi_t) if sign < 0 else (hi_t, lo_t)
    g0 = g(good)
    viol = nlp.violation(g0, skip="slack")
    if not ok(g0):
        return None, viol
    if ok(g(bad)):
        return bad, viol
    for _ in range(40):
        mid = 0.5 * (good + bad)
        if ok(g(mid)):
            good = mid
        else:
            bad = mid
    back = 1e-3 * (1 + abs(good))
    return (max(good - back, lo_t) if sign < 0 else min(good + back, hi_t)), viol


@dataclass(frozen=True)
class DropOne:
    """The outcome of :func:`drop_one`.

    Attributes
    ----------
    constraint : Constraint
        The dropped and pushed constraint.
    pool : tuple of Candidate
        Every point of the search, verified: the start design, the starts taken from the deterministic set, each
        solve's point (converged or not).
    statuses : tuple of str
        The IPOPT statuses of the solves.
    """

    constraint: Constraint
    pool: tuple[Candidate, ...]
    statuses: tuple[str, ...]

    @property
    def converged(self) -> bool:
        """Whether a solve converged (only then can the constraint be named binding)."""
        return any(s in CONVERGED for s in self.statuses)

    @property
    def best(self) -> Candidate | None:
        """The pool's candidate with the best verified value of the constraint among those that meet every
        other one (None: none does); ties: the first seen."""
        c = self.constraint
        ok = [p for p in self.pool if p.meets(skip=c.name) and p.value(c.name) is not None
              and not math.isnan(p.value(c.name))]
        return min(ok, key=lambda p: _shortfall(c, p.value(c.name)), default=None)


def _drop_one_starts(nlp: Nlp, seeds: list[np.ndarray], grid: list[np.ndarray]) -> list[tuple[np.ndarray, float]]:
    """The seeds that meet the others, then the best grid points (or the one nearest to meeting them)."""
    sign = nlp.push.sign
    out: list[tuple[np.ndarray, float]] = []

    def known(x):
        return any(float(np.max(np.abs(x - y))) < 1e-6 for y, _ in out)

    for x in seeds:
        t, viol = slack_value(nlp, x)
        if t is not None and viol <= 1e-6 and not known(x):
            out.append((x, t))
    ranked, fallback = [], []
    for i, x in enumerate(grid):
        t, viol = slack_value(nlp, x)
        if t is not None and viol <= 1e-6:
            ranked.append((sign * t, i, x, t))
        else:
            lenient = float(nlp.lbx[-1] if sign < 0 else nlp.ubx[-1]) if t is None else t
            fallback.append((viol, i, x, lenient))
    if ranked or out:
        pool, limit = sorted(ranked, key=lambda r: r[:2]), ANALYSIS_GRID_STARTS
    else:  # no known point meets the others: one solve from the grid point nearest to meeting them
        pool, limit = sorted(fallback, key=lambda r: r[:2]), 1
    n_grid_starts = 0
    for _, _, x, t in pool:
        if n_grid_starts == limit:
            break
        if not known(x):
            out.append((x, t))
            n_grid_starts += 1
    return out


TIGHTEN_ROUNDS = 3
"""Per start of a drop-one search: how often the other constraints' targets are tightened by the gap that
verification measured at the solve's point, and the solve repeated from it."""


def drop_one(prob: Problem, w: np.ndarray, norm: dict, c: Constraint, grid: list[np.ndarray],
             candidates: Candidates) -> DropOne:
    """Drop ``c`` and push it as far as the other constraints allow.

    Nothing here depends on ``c``'s own bound: the NLP (the others at their bounds), the starts and the target
    tightening (the others' verified gaps, at most :data:`TIGHTEN_ROUNDS` per start). Every point of ``grid`` is
    verified; the starts are its best :data:`ANALYSIS_GRID_STARTS` points for ``c`` among those verified to meet
    the others, then its best ones on the NLP among those that meet the others there (when none does, the one
    nearest to meeting them). Every point met is verified (``candidates``): the best value of ``c`` is that of a
    point verified to meet every other constraint, so a bound at or below it is met by that point.
    """
    by_name = {k.name: k for k in nlp_constraints(prob.spec, prob.plant)}
    targets = {k: v.bound for k, v in by_name.items()}
    nlp = build_nlp(prob, w, norm, drop=c.name, maximise=c.name, targets=targets)
    pool = [candidates.check(x) for x in grid]  # the deterministic set, verified (its first point: the start)
    ranked = sorted((p for p in pool if p.meets(skip=c.name) and p.value(c.name) is not None
                     and not math.isnan(p.value(c.name))), key=lambda p: _shortfall(c, p.value(c.name)))
    seeds = [p.x for p in ranked[:ANALYSIS_GRID_STARTS]]
    seeded = [(x, t) for x in seeds if (t := slack_value(nlp, x)[0]) is not None]
    statuses = []
    seeded += [(x, t) for x, t in _drop_one_starts(nlp, [], grid)
               if not any(float(np.max(np.abs(x - y))) < 1e-6 for y in seeds)]
    for x0, t0 in seeded:
        pool.append(candidates.check(x0))
        x = np.append(x0, t0)
        for _ in range(TIGHTEN_ROUNDS + 1):
            xs, _, stats = nlp.solve(x)
            statuses.append(str(stats.get("return_status")))
            if not np.all(np.isfinite(xs)):
                break
            cand = candidates.check(xs[:-1])
            pool.append(cand)
            if not cand.stable or cand.meets(skip=c.name):
                break
            changed = False
            for v in cand.violated():
                new = by_name[v.name].tighten(targets[v.name], v.value) if v.name != c.name else None
                if new is not None and math.isfinite(new):
                    targets[v.name], changed = new, True
            if not changed:
                break
            nlp = build_nlp(prob, w, norm, drop=c.name, maximise=c.name, targets=targets)
            t, _ = slack_value(nlp, xs[:-1])
            x = np.append(xs[:-1], xs[-1] if t is None else t)
    return DropOne(c, tuple(pool), tuple(statuses))


def analyse_infeasibility(prob: Problem, w: np.ndarray, norm: dict, candidates: Candidates,
                          say: Callable[[str], None] | None = None) -> InfeasibleSpec | list[Candidate]:
    """Find the binding constraint: for each one, the best value reachable with the others imposed.

    Each constraint in turn is dropped and pushed (:func:`drop_one`) on the grid ``w`` (the spec's own, not one
    refined by a main solve) from the deterministic set (:func:`analysis_points`), so a constraint's best value
    depends neither on ``n_starts`` nor on its own bound, and every value reported is a verified one: asking for a
    bound at or below a reported best reachable value is met by the design that reached it. A constraint is named
    only when a solve of its search converged; the one furthest (relatively) from its bound is named.

    Returns
    -------
    InfeasibleSpec or list of Candidate
        The report, or the verified designs that meet every constraint, the lowest objective first (any point
        of ``candidates``, wherever it was verified).
    """
    say = say or (lambda _msg: None)
    pushed = [c for c in constraints_of(prob.spec) if c.pushable]
    grid = analysis_points(prob)
    searches = []
    for c in pushed:
        res = drop_one(prob, w, norm, c, grid, candidates)
        searches.append(res)
        best = res.best
        if best is None:
            say(f"{c.name} dropped: no verified point meets the others ({', '.join(res.statuses) or 'no start'})")
        else:
            say(f"{c.name} dropped: best reachable {best.value(c.name):.4g}{_unit(c, prob)} (bound {c.bound:g})")
    feasible = candidates.feasible()
    if feasible:
        return feasible
    failing: list[tuple[float, InfeasibleSpec]] = []  # (relative shortfall, exception)
    unknown: list[str] = []
    for res in searches:
        c, best = res.constraint, res.best
        if best is None or not res.converged:
            unknown.append(c.name)
            continue
        reach = best.value(c.name)
        failing.append((_shortfall(c, reach), _infeasible(c, prob, reach, prob.design(best.x))))
    if failing:
        return _binding(failing, unknown)
    return InfeasibleSpec("unknown", math.nan, math.nan,
                          f"infeasible: no design found over free {','.join(prob.free)} that meets every constraint, "
                          "and no single one is shown to be binding (with each of "
                          f"{', '.join(c.name for c in pushed)} dropped in turn, no solve converged to a design "
                          "meeting the others); relax several constraints or widen the ranges")


def _shortfall(c: Constraint, reach: float) -> float:
    """:meth:`~.constraints.Constraint.shortfall`, inf for a nan reach (an unstable design)."""
    s = c.shortfall(reach)
    return math.inf if math.isnan(s) else s


def _binding(failing: list[tuple[float, InfeasibleSpec]], unknown: list[str]) -> InfeasibleSpec:
    """The binding constraint's report: the one furthest (relatively) from its bound with the others imposed."""
    failing = sorted(failing, key=lambda p: -p[0])
    exc = failing[0][1]
    others = [f[1].constraint for f in failing[1:]]
    if others:
        exc.args = (exc.args[0] + f"; also not reachable with the others imposed: {', '.join(others)}",)
    if unknown:
        exc.args = (exc.args[0] + f" (analysis inconclusive for {', '.join(unknown)})",)
    return exc


def _unit(c: Constraint, prob: Problem) -> str:
    unit = c.unit_for(prob.plant)
    return f" {unit}" if unit else ""


def reach_text(value: float, sense: str, digits: int = 4) -> str:
    """``value`` with ``digits`` significant digits, rounded toward the side that meets it: down for a ``"min"``
    constraint, up for a ``"max"`` one (``0.251786`` → ``"0.2517"``), so that a bound typed as printed is met by
    the design that reached ``value``; the nearest rounding where it already is on that side (Python's
    ``format(value, ".4g")``)."""
    from decimal import ROUND_CEILING, ROUND_FLOOR, Decimal

    text = f"{value:.{digits}g}"
    if not math.isfinite(value) or (float(text) <= value if sense == "min" else float(text) >= value):
        return text
    d = Decimal(repr(float(value)))
    q = d.quantize(Decimal(1).scaleb(d.adjusted() - digits + 1),
                   rounding=ROUND_FLOOR if sense == "min" else ROUND_CEILING)
    return f"{float(q):.{digits}g}"


def _infeasible(c: Constraint, prob: Problem, reach: float, design: Design) -> InfeasibleSpec:
    unit = _unit(c, prob)
    on = f" on every one of {len(prob.plants)} scenario plants" if len(prob.plants) > 1 else ""
    msg = (f"infeasible: constraint {c.name} (bound {c.bound:g}{unit}) cannot be met over free {','.join(prob.free)}"
           f"{on} with the other constraints imposed; best reachable {reach_text(reach, c.sense)}{unit}"
           f"{c.note(prob.spec)}" + (" on the worst scenario" if on else ""))
    return InfeasibleSpec(c.name, c.bound, float(reach), msg, design)
