"""The tuner's driver: multi-start NLP solves, grid refinement, target tightening, verification; the grid search.

Sampled loop: when ``ts`` is given the NLP constrains the continuous loop and the result is verified on the
exact sampled loop (ZOH plant, discrete current-observer controller with the Francis law): margins from
:mod:`eadrc.analysis.frequency` at ``ts``, noise gain from the discrete frequency response. If a sampled value
misses its bound, the NLP's internal target is tightened by the measured gap
(:meth:`~.constraints.Constraint.tighten`) and the NLP solved again (at most ``max_refine`` times). The NLP's loop
carries no sampling delay: a delay of Ts in the continuous loop would be far too conservative (disk margin 0.31
against the exact sampled 0.46 at the paper's tuning), because the current observer with the Francis law
recovers most of the ZOH's half-sample delay.

Plants the tuner has never seen: when the exact check (:func:`~.verify.constraint_values`, the margin finder's
stability) still disagrees with the grid after the rounds above, the grid is refined where the exact check
found the trouble (:func:`verification_frequencies`: the disk-margin peak, every crossing, the noise-gain peak, the
plant's characteristic frequencies) and the NLP solved again, at most :data:`VERIFY_REFINEMENTS` times. Then, as
when no start ends feasible, the infeasibility analysis decides (:mod:`.infeasibility`): a design it verified to
meet every constraint is the result (polished by the main NLP), else :class:`~.spec.InfeasibleSpec` names the
binding constraint (or, when the analysis names none, the constraint that failed verification and its best
verified value). A bare :class:`~.spec.VerificationError` never reaches the caller.

The start design against the result (:class:`~.result.Verdict`): a start design that meets every constraint is
returned itself when no verified design has a lower objective; one that violates the spec is named, with the
constraints it violates and what the result costs against it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ...design import Design
from ...design._validate import InputError, integer_at_least
from ...design.limits import check
from ...errors import EadrcError
from .candidates import Candidates
from .constraints import constraints_of
from .infeasibility import analyse_infeasibility
from .loop import Problem, quantities
from .nlp import Nlp, build_nlp, nlp_constraints, starts
from .objectives import dense_grid, evaluate
from .resolve import resolve_spec
from .result import GridSearchResult, ParameterAtBound, ScenarioCheck, TuneResult, Verdict, baseline_label
from .scenarios import scenario_checks, scenario_values, worst_values
from .spec import InfeasibleSpec, TuneSpec, VerificationError, python_scalar
from .verify import constraint_values, verify

if TYPE_CHECKING:
    from ...design.plants import PlantBase

__all__ = ["tune", "grid_search", "peak_frequencies", "verification_frequencies", "parameters_at_bounds",
           "VERIFY_REFINEMENTS", "REFINE_SPAN", "REFINE_POINTS"]

VERIFY_REFINEMENTS = 3
"""How often :func:`tune` refines its grid where the exact check disagrees with it, before it reports the
constraint that failed verification as :class:`~.spec.InfeasibleSpec`."""
REFINE_SPAN = 0.05
"""Each verification refinement adds points within ±5 % of every frequency of :func:`verification_frequencies`."""
REFINE_POINTS = 41
"""… this many per frequency (log spaced; a 0.25 % spacing)."""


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


class _NotFound(EadrcError):
    """No verified design on the main path: the infeasibility analysis decides (``report``: the main path's own
    report, used when the analysis names no constraint)."""

    def __init__(self, report: InfeasibleSpec | None = None):
        super().__init__("no verified design")
        self.report = report


POLISH_STARTS = 3
"""The analysis's verified designs that the main NLP is solved from (the lowest objectives first)."""


def _from_analysis(prob: Problem, w0: np.ndarray, w: np.ndarray, norm: dict, targets: dict, candidates: Candidates,
                   say: Callable[[str], None], fallback: InfeasibleSpec | None) -> tuple[np.ndarray, float]:
    """No verified design on the main path: the infeasibility analysis (on the spec's grid ``w0``) raises the
    report, or its verified designs seed the main NLP (grid ``w``) once more; the best verified point and its
    objective."""
    say("no verified design: looking for the binding constraint")
    found = analyse_infeasibility(prob, w0, norm, candidates, say)
    if isinstance(found, InfeasibleSpec):
        raise fallback if fallback is not None and found.constraint == "unknown" else found
    say(f"the analysis found {len(found)} verified design(s) meeting every constraint: solving from them")
    nlp = build_nlp(prob, w, norm, targets=targets)
    best = found[0]
    for cand in found[:POLISH_STARTS]:
        xs, _, _ = nlp.solve(cand.x)
        if np.all(np.isfinite(xs)) and nlp.feasible(xs):
            polished = candidates.check(xs)
            if polished.meets() and polished.objective < best.objective:
                best = polished
    return best.x, best.objective


def _tighten(d: Design, spec: TuneSpec, targets: dict, plants: Sequence[PlantBase] = ()) -> list[str]:
    """Tighten the targets of the constraints whose verified values miss their bounds (on the worst scenario of
    ``plants``; none: ``d``'s own plant); their names."""
    by_name = {c.name: c for c in constraints_of(spec)}
    tightened = []
    for v in worst_values(scenario_values(d, spec, plants or (d.plant,))):
        if v.holds:
            continue
        new = by_name[v.name].tighten(targets[v.name], v.value)
        if new is not None:
            targets[v.name] = new
            tightened.append(v.name)
    return tightened


def _spec_and_design(spec, design) -> tuple[TuneSpec | None, Design | None]:
    """``(spec, design)`` of :func:`tune`'s first two arguments in either order (a Design first, as in
    ``margins(design)``); anything else is refused in one line naming ``spec`` or ``design=``."""
    if isinstance(spec, Design) and (design is None or isinstance(design, TuneSpec)):
        spec, design = design, spec
    if spec is not None and not isinstance(spec, TuneSpec):
        raise InputError(f"tune: spec must be a TuneSpec (or give the Design first: tune(design, spec)), got "
                         f"{type(spec).__name__}")
    if design is not None and not isinstance(design, Design):
        raise InputError(f"tune: design= must be a Design (the start design), got {type(design).__name__}")
    return spec, design


def tune(spec: TuneSpec | Design | None = None, design: Design | TuneSpec | None = None, *, n_starts: int = 4,
         verify_result: bool = True, progress: Callable[[str], None] | None = None,
         max_refine: int = 3, scenarios: Sequence[PlantBase] | None = None) -> TuneResult:
    """Tune ``design`` (default: the paper's hand tuning on the ECP 205a, which is also the baseline) under
    ``spec``.

    ``tune(design)`` and ``tune(design, spec)`` are accepted too, with the design first as in ``margins(design)``:
    the two types tell the arguments apart (:func:`_spec_and_design`).

    Parameters
    ----------
    spec : TuneSpec, optional
        Constraints, objective and settings (default :class:`TuneSpec()`); resolved against the start design's
        plant (:func:`~.resolve.resolve_spec`).
    design : Design, optional
        Start and fixed values of the parameters that are not free; the baseline the result is compared to. Its
        ``plant`` is the plant tuned for (any kind; a measured response: the frequency-domain constraints only).
    n_starts : int
        Multi-start runs, an integer in [1, 64] (the first from ``design``, the others spread over the ω_o range).
        The infeasibility analysis does not depend on it beyond its first start (:mod:`.infeasibility`).
    verify_result : bool
        Recheck every constraint with the exact margin finder and dense grids; a failed recheck refines the grid
        there (at most :data:`VERIFY_REFINEMENTS` times), then raises :class:`InfeasibleSpec`. False: no
        recheck, the NLP's design is returned as it is.
    progress : callable, optional
        Called with one line per start and stage.
    max_refine : int
        Grid refinements and target tightenings per round: the dense-grid worst frequencies are added to the NLP
        grid, or the internal targets tightened by the verified gap, and the NLP is solved again.
    scenarios : sequence of PlantBase, optional
        Scenario tuning: further plants (e.g. draws of :mod:`eadrc.design.uncertainty`) on which every constraint
        is imposed too, in the same NLP (:func:`~.nlp.make_nlp`); the start design's plant is always scenario 0
        (the nominal; a scenario equal to it, or to an earlier one, is left out). The objective stays the
        nominal plant's. Grid refinement, target tightening and verification work on every scenario (a target
        is tightened by the worst scenario's gap); the result lists each scenario's verified constraint values
        (:attr:`TuneResult.scenarios`). None or empty: plain tuning.

    Raises
    ------
    InfeasibleSpec
        No design meets the spec (names the binding constraint and its best reachable value), or the exact check
        still fails after :data:`VERIFY_REFINEMENTS` refinements (names the constraint and its best verified
        value).
    """
    spec, design = _spec_and_design(spec, design)
    user_start = design is not None
    base = design or Design()
    spec = resolve_spec(spec or TuneSpec(), base.plant, base)
    n_starts = int(check("n_starts", python_scalar(n_starts), "n_starts"))
    say = progress or (lambda _msg: None)
    prob = Problem(spec, base, tuple(scenarios or ()))
    if len(prob.plants) > 1:
        say(f"scenario tuning: {len(prob.plants)} plants (the nominal and {len(prob.plants) - 1} more)")
    t0 = time.perf_counter()
    norm = evaluate(base, spec).terms
    path = _MainPath(spec.grid(base.plant), starts(prob, n_starts),
                     {c.name: c.bound for c in nlp_constraints(spec, base.plant)})
    w0, targets0 = path.w, dict(path.targets)
    main0 = build_nlp(prob, w0, norm, targets=targets0)
    candidates = Candidates(prob, lambda x: float(main0.ffun(x)))  # every verified point of this tuning
    try:
        x, objective = _main_path(prob, path, norm, max_refine, verify_result, say)
    except _NotFound as exc:
        x, objective = _from_analysis(prob, w0, path.w, norm, path.targets, candidates, say, exc.report)
    tuned, verdict = prob.design(x), None
    if verify_result:
        tuned, objective, verdict = _against_start(candidates.check(prob.start()), base, tuned, objective, say)
    return _result(spec, base, tuned, objective, norm, n_starts, time.perf_counter() - t0, path.history,
                   verify_result, refinements=len(path.failures), grid_points=len(path.w), prob=prob,
                   label=baseline_label(base, user_start), verdict=verdict)


@dataclass
class _MainPath:
    """The state of :func:`tune`'s main path: the grid, the starts, the internal targets, the solves so far and
    the (design, verified constraint values) of each round that failed the exact check."""

    w: np.ndarray
    x0s: list[np.ndarray]
    targets: dict
    history: list[dict] = field(default_factory=list)
    failures: list[tuple[Design, tuple]] = field(default_factory=list)


def _main_path(prob: Problem, path: _MainPath, norm: dict, max_refine: int, verify_result: bool,
               say: Callable[[str], None]) -> tuple[np.ndarray, float]:
    """Rounds of solves (:func:`_rounds`), then the exact check; where it fails, the grid is refined there and
    the rounds run again (at most :data:`VERIFY_REFINEMENTS` times, then :class:`_NotFound`); the best point and
    its objective (``path`` updated in place)."""
    spec = prob.spec
    for refinement in range(VERIFY_REFINEMENTS + 1):
        best, path.w = _rounds(prob, path.w, norm, path.x0s, path.targets, path.history, max_refine, say)
        if not verify_result:
            break
        checked = _verified(prob.design(best.x), spec, prob.plants)
        if checked is None:
            break
        path.failures.append((prob.design(best.x), checked[1]))
        name = checked[0]
        if refinement == VERIFY_REFINEMENTS:
            raise _NotFound(_verification_failure(name, spec, path.failures, prob))
        extra = verification_frequencies(prob.design(best.x).replace(plant=prob.plants[checked[2]]), spec)
        path.w = np.union1d(path.w, extra)
        path.x0s = [best.x]
        say(f"verification: {name} fails on the exact check; grid refined around "
            f"{len(np.unique(np.round(extra, 6))) // REFINE_POINTS or 1} frequency(ies): {len(path.w)} points "
            f"(refinement {refinement + 1}/{VERIFY_REFINEMENTS})")
    return best.x, best.f


def _against_start(start, base: Design, tuned: Design, objective: float,
                   say: Callable[[str], None]) -> tuple[Design, float, Verdict]:
    """The start design (its verified candidate ``start``) against the result: the start itself when it meets
    every constraint and no verified design beats it; the design, its objective and the :class:`Verdict`."""
    if start.meets() and not objective < start.objective:
        say("no verified design beats the start design, which meets every constraint: the result is the start")
        tuned, objective = base, start.objective
    verdict = Verdict(start_violations=start.violated() if start.stable else (), start_stable=start.stable,
                      start_kept=tuned is base, objective=objective, start_objective=start.objective)
    return tuned, objective, verdict


def _rounds(prob: Problem, w: np.ndarray, norm: dict, x0s: list[np.ndarray], targets: dict, history: list[dict],
            max_refine: int, say: Callable[[str], None]) -> tuple[_Best, np.ndarray]:
    """Solve, refine the grid at missed dense-grid peaks, tighten missed targets (``targets`` updated in place);
    the best point and the grid."""
    spec = prob.spec
    for _refine in range(max_refine + 1):
        nlp = build_nlp(prob, w, norm, targets=targets)
        best = _solve_starts(nlp, x0s, history, say)
        if best.x is None:
            say("no feasible start")
            raise _NotFound()
        x0s = [best.x]  # later rounds start from the best point only
        d = prob.design(best.x)
        # 1. the NLP grid may miss a peak (on any scenario): add the dense-grid worst frequencies
        missed, extra = [], []
        for p in prob.plants:
            ds = d if p == d.plant else d.replace(plant=p)
            ev = evaluate(ds, spec)
            miss = [c.name.replace("_", " ") for c in constraints_of(spec) if c.misses_dense(ev, targets[c.name])]
            if miss:
                missed += [m for m in miss if m not in missed]
                extra.append(peak_frequencies(ds, spec))
        if missed:
            w = np.union1d(w, np.concatenate(extra))
            say(f"grid refined ({', '.join(missed)} peak between grid points): {len(w)} points")
            continue
        # 2. the sampled (or exact) values may miss a bound: tighten the internal target by the gap
        tightened = _tighten(d, spec, targets, prob.plants)
        if not tightened:
            break
        say(f"verified values miss their bounds ({', '.join(sorted(set(tightened)))}): targets tightened")
    return best, w


def _verified(d: Design, spec: TuneSpec, plants: Sequence[PlantBase] = ()) -> tuple[str, tuple, int] | None:
    """None when every constraint of ``d`` holds on the exact check (and the loop is stable) on every scenario
    plant (none: ``d``'s own), else the name of the first that fails (``"stability"``), the verified values (the
    worst over the scenarios) and the index of the first failing scenario."""
    plants = tuple(plants) or (d.plant,)
    all_cons = scenario_values(d, spec, plants)
    worst = worst_values(all_cons)
    for i, (p, cons) in enumerate(zip(plants, all_cons, strict=True)):
        ds = d if p == d.plant else d.replace(plant=p)
        try:
            verify(ds, spec, cons)
        except VerificationError:
            bad = [c.name for c in cons if not c.holds]
            return (bad[0] if bad else "stability"), worst, i
    return None


def _verification_failure(name: str, spec: TuneSpec, failures: list[tuple[Design, tuple]],
                          prob: Problem) -> InfeasibleSpec:
    """The report after the last refinement: ``name``'s best verified value over the refinements' designs that
    fail ``name`` (a design that failed another constraint and meets this one shows nothing about it: the
    reported best always misses the bound)."""
    from .result import constraint_unit

    unit = constraint_unit(name, prob.plant)
    unit = f" {unit}" if unit != "1" else ""
    if name == "stability":
        msg = (f"infeasible: the tuned design's closed loop is unstable on the exact check (margin finder) after "
               f"{VERIFY_REFINEMENTS} grid refinements over free {','.join(prob.free)}; widen the ranges or relax "
               "the constraints")
        return InfeasibleSpec("stability", math.nan, math.nan, msg, failures[-1][0])
    vals = [(cv, d) for d, cons in failures for cv in cons if cv.name == name and not cv.holds]
    if not vals:  # pragma: no cover - ``name`` is the constraint the last design failed
        vals = [(cv, d) for d, cons in failures for cv in cons if cv.name == name]
    sign = 1.0 if vals[0][0].kind == "min" else -1.0
    cv, d = max(vals, key=lambda p: sign * p[0].value)
    on = f" on the worst of {len(prob.plants)} scenario plants" if len(prob.plants) > 1 else ""
    msg = (f"infeasible: constraint {name} (bound {cv.bound:g}{unit}) fails verification{on} on the exact check after "
           f"{VERIFY_REFINEMENTS} grid refinements over free {','.join(prob.free)}; best verified {cv.value:.4g}{unit} "
           f"(wc={d.wc:.4g}, wo={d.wo:.4g}" + (f", wr={d.wr[0]:.4g}" if d.wr else "") + " rad/s); raise n_grid, "
           "relax the bound or widen the ranges")
    return InfeasibleSpec(name, cv.bound, cv.value, msg, d)


def _result(spec: TuneSpec, base: Design, tuned: Design, objective: float, norm: dict, n_starts: int,
            solve_time: float, history: list[dict], verify_result: bool, *, refinements: int = 0,
            grid_points: int = 0, prob: Problem | None = None, label: str = "start design",
            verdict: Verdict | None = None) -> TuneResult:
    """The result (verified by :func:`tune` before)."""
    from ..frequency import margins as exact_margins

    m_t = exact_margins(tuned, ts=spec.ts)
    m_b = exact_margins(base, ts=spec.ts)
    cons = constraint_values(tuned, spec, m_t)
    at = parameters_at_bounds(prob, tuned) if prob is not None else ()
    checks: tuple[ScenarioCheck, ...] = ()
    if prob is not None and len(prob.plants) > 1:
        checks = scenario_checks(tuned, spec, prob.plants, nominal=(cons, m_t))
    return TuneResult(design=tuned, spec=spec, objective=objective, constraints=cons, margins=m_t, baseline=base,
                      baseline_objective=float(len(norm)), baseline_constraints=constraint_values(base, spec, m_b),
                      baseline_margins=m_b, starts=n_starts, solve_time=solve_time, history=tuple(history),
                      refinements=refinements, grid_points=grid_points, at_bounds=at, baseline_label=label,
                      scenarios=checks, verdict=verdict)


def parameters_at_bounds(prob: Problem, d: Design, rtol: float = 1e-6) -> tuple[ParameterAtBound, ...]:
    """The free parameters of ``d`` that end at a bound of their range (within ``rtol``, relative): the range may
    hold a better design beyond it. ω_o's upper bound with ``ts`` is ``min(wo_range[1], max_wo_ts/ts)``."""
    lo, hi = prob.bounds()
    v = {"wo": d.wo, "wr": d.wr[0] if d.wr else math.nan, "wc": d.wc, "b0": d.b0}
    out = []
    for i, name in enumerate(prob.free):
        a, b, x = math.exp(lo[i]), math.exp(hi[i]), float(v[name])
        side = "lower" if x <= a * (1 + rtol) else "upper" if x >= b * (1 - rtol) else None
        if side is not None:
            out.append(ParameterAtBound(name, side, x, a, b))
    return tuple(out)


def verification_frequencies(d: Design, spec: TuneSpec) -> np.ndarray:
    """Where the exact check looks at ``d``: the disk-margin peak, every crossing of the margin finder, the
    dense-grid peaks (:func:`peak_frequencies`) and the plant's characteristic frequencies, each with
    :data:`REFINE_POINTS` points within ±:data:`REFINE_SPAN`, within the grid's band."""
    from ..frequency import margins as exact_margins

    lo, hi = spec.band(d.plant)
    m = exact_margins(d, ts=spec.ts)
    centres = [c.omega for c in m.crossings]
    if m.disk_omega is not None:
        centres.append(m.disk_omega)
    centres += list(peak_frequencies(d, spec))
    if d.plant.has_model:
        centres += list(d.plant.characteristic_frequencies())  # type: ignore[attr-defined]
    f = np.geomspace(1 - REFINE_SPAN, 1 + REFINE_SPAN, REFINE_POINTS)
    pts = np.concatenate([c * f for c in centres if math.isfinite(c) and c > 0] or [np.zeros(0)])
    return np.unique(pts[(pts >= lo) & (pts <= hi)])


def peak_frequencies(d: Design, spec: TuneSpec, n_dense: int = 20000) -> np.ndarray:
    """The dense-grid frequencies of the largest ``|S − T|`` and ``|Gn|`` (above the noise corner), ±0.1 %."""
    spec = resolve_spec(spec, d.plant, d)
    prob = Problem(spec.replace(free=("wo",)), d)
    v = prob.values([math.log(d.wo)])
    w = dense_grid(spec, n_dense, d.plant)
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
    spec = resolve_spec(spec, base.plant, base).replace(free=("wo", "wr"))
    prob = Problem(spec, base)
    nlp = build_nlp(prob, spec.grid(base.plant), evaluate(base, spec).terms)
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
