"""The tuner's driver: multi-start NLP solves, grid refinement, target tightening, verification; the grid search.

Sampled loop: when ``ts`` is given the NLP constrains the continuous loop and the result is verified on the
exact sampled loop (ZOH plant, discrete current-observer controller with the Francis law): margins from
:mod:`eadrc.analysis.frequency` at ``ts``, noise gain from the discrete frequency response. If a sampled value
misses its bound, the NLP's internal target is tightened by the measured gap
(:meth:`~.constraints.Constraint.tighten`) and the NLP solved again (at most ``max_refine`` times). The NLP's loop
carries no sampling delay: a delay of Ts in the continuous loop would be far too conservative (disk margin 0.31
against the exact sampled 0.46 at the paper's tuning), because the current observer with the Francis law
recovers most of the ZOH's half-sample delay.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...design import Design
from ...design._validate import integer_at_least
from ...design.limits import check
from .infeasibility import analyse_infeasibility
from .loop import Problem, quantities
from .nlp import Nlp, build_nlp, nlp_constraints, starts
from .objectives import dense_grid, evaluate
from .result import GridSearchResult, TuneResult
from .spec import InfeasibleSpec, TuneSpec, python_scalar
from .verify import constraint_values, verify

__all__ = ["tune", "grid_search", "peak_frequencies"]


@dataclass(frozen=True)
class _Best:
    """The outcome of one round of solves."""

    x: np.ndarray | None
    f: float
    least: np.ndarray | None  # the least-infeasible point (the analysis's first start)


def _solve_starts(nlp: Nlp, x0s: list[np.ndarray], history: list[dict], say: Callable[[str], None]) -> _Best:
    """Solve from every start; the best feasible point and the least-infeasible one."""
    best_x, best_f, least = None, math.inf, None
    for i, x0 in enumerate(x0s):
        xs, f, stats = nlp.solve(x0)
        ok = nlp.feasible(xs)
        viol = nlp.violation(nlp.g(xs))
        if least is None or viol < least[0]:
            least = (viol, xs)
        history.append({"start": i, "x": [math.exp(a) for a in xs], "objective": f, "feasible": ok,
                        "status": stats.get("return_status"), "iterations": stats.get("iter_count")})
        say(f"start {i + 1}/{len(x0s)}: {stats.get('return_status')}, objective {f:.4g}"
            f"{'' if ok else ' (infeasible)'}")
        if ok and f < best_f:
            best_x, best_f = xs, f
    return _Best(best_x, best_f, None if least is None else least[1])


def _from_analysis(prob: Problem, w: np.ndarray, norm: dict, best: _Best, targets: dict, nlp: Nlp,
                   say: Callable[[str], None]) -> _Best:
    """No feasible start: the infeasibility analysis raises the report, or its designs seed the NLP again."""
    say("no feasible start: looking for the binding constraint")
    found = analyse_infeasibility(prob, w, norm, best.least, targets, nlp, say)
    if isinstance(found, InfeasibleSpec):
        raise found
    say(f"the analysis found {len(found)} design(s) meeting every constraint: solving from them")
    best_x, best_f = None, math.inf
    for x0 in found:  # each meets every constraint itself: the solve from it can only improve
        xs, _, _ = nlp.solve(x0)
        for cand in (xs, x0):
            f = float(nlp.ffun(cand))
            if nlp.feasible(cand) and f < best_f:
                best_x, best_f = cand, f
    return _Best(best_x, best_f, best.least)


def _tighten(d: Design, spec: TuneSpec, targets: dict) -> list[str]:
    """Tighten the targets of the constraints whose verified values miss their bounds; their names."""
    by_name = {c.name: c for c in spec.constraints()}
    tightened = []
    for v in constraint_values(d, spec):
        if v.holds:
            continue
        new = by_name[v.name].tighten(targets[v.name], v.value)
        if new is not None:
            targets[v.name] = new
            tightened.append(v.name)
    return tightened


def tune(spec: TuneSpec | None = None, design: Design | None = None, *, n_starts: int = 4,
         verify_result: bool = True, progress: Callable[[str], None] | None = None,
         max_refine: int = 3) -> TuneResult:
    """Tune ``design`` (default: the paper's hand tuning, which is also the baseline) under ``spec``.

    Parameters
    ----------
    spec : TuneSpec, optional
        Constraints, objective and settings (default :class:`TuneSpec()`).
    design : Design, optional
        Start and fixed values of the parameters that are not free; the baseline the result is compared to.
    n_starts : int
        Multi-start runs, an integer in [1, 64] (the first from ``design``, the others spread over the ω_o range).
        The infeasibility analysis does not depend on it beyond its first start (:mod:`.infeasibility`).
    verify_result : bool
        Recheck every constraint with the exact margin finder and dense grids (raises
        :class:`VerificationError` if one fails).
    progress : callable, optional
        Called with one line per start and stage.
    max_refine : int
        Grid refinements: the dense-grid worst frequencies are added to the NLP grid and the NLP is solved again.

    Raises
    ------
    InfeasibleSpec
        No design meets the spec (names the binding constraint and its best reachable value).
    VerificationError
        The result fails a recheck.
    """
    spec = spec or TuneSpec()
    base = design or Design()
    n_starts = int(check("n_starts", python_scalar(n_starts), "n_starts"))
    say = progress or (lambda _msg: None)
    prob = Problem(spec, base)
    t0 = time.perf_counter()
    norm = evaluate(base, spec).terms
    w = spec.grid()
    x0s = starts(prob, n_starts)
    targets = {c.name: c.bound for c in nlp_constraints(spec)}
    history: list[dict] = []
    for _refine in range(max_refine + 1):
        nlp = build_nlp(prob, w, norm, targets=targets)
        best = _solve_starts(nlp, x0s, history, say)
        if best.x is None:
            best = _from_analysis(prob, w, norm, best, targets, nlp, say)
        x0s = [best.x]  # later rounds start from the best point only
        d = prob.design(best.x)
        # 1. the NLP grid may miss a peak: add the dense-grid worst frequencies
        ev = evaluate(d, spec)
        missed = [c.name.replace("_", " ") for c in spec.constraints() if c.misses_dense(ev, targets[c.name])]
        if missed:
            w = np.union1d(w, peak_frequencies(d, spec))
            say(f"grid refined ({', '.join(missed)} peak between grid points): {len(w)} points")
            continue
        # 2. the sampled (or exact) values may miss a bound: tighten the internal target by the gap
        tightened = _tighten(d, spec, targets)
        if not tightened:
            break
        say(f"verified values miss their bounds ({', '.join(sorted(set(tightened)))}): targets tightened")
    return _result(spec, base, prob.design(best.x), best.f, norm, n_starts, time.perf_counter() - t0, history,
                   verify_result)


def _result(spec: TuneSpec, base: Design, tuned: Design, objective: float, norm: dict, n_starts: int,
            solve_time: float, history: list[dict], verify_result: bool) -> TuneResult:
    """The verified result (raises :class:`VerificationError` when ``verify_result`` and a check fails)."""
    from ..frequency import margins as exact_margins

    m_t = exact_margins(tuned, ts=spec.ts)
    m_b = exact_margins(base, ts=spec.ts)
    cons = constraint_values(tuned, spec, m_t)
    if verify_result:
        verify(tuned, spec, cons)
    return TuneResult(design=tuned, spec=spec, objective=objective, constraints=cons, margins=m_t, baseline=base,
                      baseline_objective=float(len(norm)), baseline_constraints=constraint_values(base, spec, m_b),
                      baseline_margins=m_b, starts=n_starts, solve_time=solve_time, history=tuple(history))


def peak_frequencies(d: Design, spec: TuneSpec, n_dense: int = 20000) -> np.ndarray:
    """The dense-grid frequencies of the largest ``|S − T|`` and ``|Gn|`` (above the noise corner), ±0.1 %."""
    prob = Problem(spec.replace(free=("wo",)), d)
    v = prob.values([math.log(d.wo)])
    w = dense_grid(spec, n_dense)
    q = quantities(prob, v, w)
    corner = spec.noise_corner if spec.noise_corner is not None else math.inf
    i, j = int(np.argmax(q.st)), int(np.argmax(np.where(w >= corner, q.gn, -np.inf)))
    pts = [w[i], w[j]]
    return np.array(sorted({float(p) * f for p in pts for f in (0.999, 1.0, 1.001)}))


def grid_search(spec: TuneSpec, design: Design | None = None, n: int = 50) -> GridSearchResult:
    """Brute force over an ``n × n`` log grid of (ω_o, ω_r) with the same constraints, on the NLP's grid.

    Parameters
    ----------
    spec : TuneSpec
        Constraints and objective (``free`` is replaced by ``("wo", "wr")``).
    design : Design, optional
        Fixed values of ω_c, b_0 and the normalisation (default: the paper's hand tuning).
    n : int
        Points per axis, >= 2.

    Returns
    -------
    GridSearchResult
        The best feasible point (for the benchmark against :func:`tune`).
    """
    n = integer_at_least("n", python_scalar(n), 2)
    base = design or Design()
    spec = spec.replace(free=("wo", "wr"))
    prob = Problem(spec, base)
    nlp = build_nlp(prob, spec.grid(), evaluate(base, spec).terms)
    lo, hi = prob.bounds()
    best, best_f, count = None, math.inf, 0
    for a in np.linspace(lo[0], hi[0], n):
        for b in np.linspace(lo[1], hi[1], n):
            x = np.array([a, b])
            if nlp.feasible(x):
                count += 1
                f = float(nlp.ffun(x))
                if f < best_f:
                    best, best_f = x, f
    return GridSearchResult(design=None if best is None else prob.design(best), objective=best_f, n_feasible=count)
