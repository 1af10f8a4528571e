"""The NLP in log-variables, assembled from a list of constraints (:mod:`.constraints`) and an objective.

Its variables are the natural logarithms of the free parameters (the parameters span decades; logs keep IPOPT
well scaled); IPOPT solves it with CasADi's exact derivatives. Each constraint contributes its rows
(:meth:`~.constraints.Constraint.nlp`) at an internal target (the bound, tightened by the verification);
nominal stability is always imposed (:class:`~.constraints.Stability` when there is no decay margin). For the
infeasibility analysis one constraint is dropped and pushed instead (:meth:`~.constraints.Constraint.push`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ...caching import cached
from .constraints import RAY_KAPPA, Constraint, Push, Rows, Stability, constraints_of
from .loop import Problem
from .nlp_loop import NlpLoop
from .objectives import objective_of
from .ops import CASADI

__all__ = ["Nlp", "build_nlp", "make_nlp", "nlp_constraints", "starts", "NLP_CACHE_SIZE"]


@dataclass
class Nlp:
    """A built NLP: the IPOPT solver, the bounds, the constraint groups and CasADi functions of g and f."""

    solver: object
    lbg: np.ndarray
    ubg: np.ndarray
    groups: list  # (name, slice) of g
    lbx: np.ndarray
    ubx: np.ndarray
    gfun: object
    ffun: object
    push: Push | None = None
    """How the pushed constraint's variable ``t`` (the last of x) enters, when one is pushed."""

    def solve(self, x0: np.ndarray) -> tuple[np.ndarray, float, dict]:
        """One IPOPT solve from ``x0``: the solution, its objective and IPOPT's statistics."""
        sol = self.solver(x0=x0, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        return np.asarray(sol["x"]).ravel(), float(sol["f"]), self.solver.stats()

    def g(self, x: np.ndarray) -> np.ndarray:
        """The constraint values at ``x``."""
        return np.asarray(self.gfun(x)).ravel()

    def feasible(self, x: np.ndarray, tol: float = 1e-6) -> bool:
        """Whether every row holds at ``x`` within ``tol`` (and is finite)."""
        gv = self.g(x)
        if not np.all(np.isfinite(gv)):
            return False
        return bool(np.all(gv >= self.lbg - tol) and np.all(gv <= self.ubg + tol))

    def violation(self, gv: np.ndarray, skip: str | None = None) -> float:
        """Sum over the groups (except ``skip``) of each group's largest violation (inf if not finite)."""
        if not np.all(np.isfinite(gv)):
            return math.inf
        tot = 0.0
        for name, sl in self.groups:
            if name != skip:
                v = gv[sl]
                tot += float(np.max(np.maximum(self.lbg[sl] - v, v - self.ubg[sl]), initial=0.0))
        return tot


NLP_CACHE_SIZE = 16
"""NLPs kept by :func:`build_nlp` (building one costs 0.5–5 s; the same problem recurs across calls)."""


def _nlp_key(prob: Problem, w: np.ndarray, norm: dict, *, drop: str | None = None, maximise: str | None = None,
             verbose: bool = False, targets: dict | None = None) -> tuple:
    return prob.spec, prob.base, prob.plants, np.asarray(w, float), norm, drop, maximise, verbose, targets


@cached(maxsize=NLP_CACHE_SIZE, key=_nlp_key)
def build_nlp(prob: Problem, w: np.ndarray, norm: dict, *, drop: str | None = None, maximise: str | None = None,
              verbose: bool = False, targets: dict | None = None) -> Nlp:
    """The NLP of :func:`make_nlp`, kept for reuse.

    Built NLPs are kept (at most :data:`NLP_CACHE_SIZE`, the least recently used dropped first) under the value
    of everything they depend on: the spec, the start design, the scenario plants, the grid, the normalisation,
    ``drop``, ``maximise`` and the targets. An IPOPT solve keeps no state between calls, so a kept NLP gives the
    same solutions as a new one."""
    return make_nlp(prob, w, norm, drop=drop, maximise=maximise, verbose=verbose, targets=targets)


def nlp_constraints(spec, plant=None) -> tuple[Constraint, ...]:
    """The constraints of the NLP: the spec's, and :class:`~.constraints.Stability` without a decay margin (not
    for a ``plant`` without a model: its stability is verified by the Nyquist count of the margin finder)."""
    stab = Stability.from_spec(spec) if plant is None or plant.has_model else None
    return tuple(c for c in (*constraints_of(spec), stab) if c is not None)


class _Rows:
    """The NLP's g, its bounds and its named groups, as they are added."""

    def __init__(self):
        self.g, self.lbg, self.ubg, self.groups, self.n = [], [], [], [], 0

    def add(self, name: str, expr, lo: float, hi: float) -> None:
        m = int(expr.numel())
        self.g.append(expr)
        self.lbg.extend([lo] * m)
        self.ubg.extend([hi] * m)
        self.groups.append((name, slice(self.n, self.n + m)))
        self.n += m


def make_nlp(prob: Problem, w: np.ndarray, norm: dict, *, drop: str | None = None, maximise: str | None = None,
             verbose: bool = False, targets: dict | None = None) -> Nlp:
    """The NLP (uncached): every constraint of :func:`nlp_constraints` except ``drop`` at its target, on every
    scenario plant of ``prob`` (:attr:`~.loop.Problem.plants`; one plant: plain tuning).

    Scenarios: one set of variables; each constraint's rows are those of every scenario's loop (its grid
    quantities, its own margin grid, its Routh rows), stacked into one group at one target, so "the constraint
    holds" means "on every scenario". A pushed constraint's variable ``t`` is shared: the push finds the worst
    scenario's best value. The objective is the nominal plant's (scenario 0).

    Parameters
    ----------
    prob : Problem
    w : ndarray
        The frequency grid.
    norm : dict
        The objective terms of the baseline (each term is divided by its own).
    drop : str, optional
        A constraint left out.
    maximise : str, optional
        A constraint pushed instead of the objective (its variable ``t`` appended to x; the infeasibility
        analysis).
    targets : dict, optional
        Internal targets by constraint name (default: the bounds).
    """
    targets = targets or {}
    loop = NlpLoop(prob, w, RAY_KAPPA)
    loops = [loop] + [NlpLoop(q, w, RAY_KAPPA, x=loop.x) for q in prob.scenario_problems()[1:]]
    rows = _Rows()
    pushed, p = None, None
    for c in nlp_constraints(prob.spec, prob.plant):
        rs = [r for r in (c.nlp(lp, targets.get(c.name, c.bound)) for lp in loops) if r is not None]
        if rs and c.name != drop:
            rows.add(c.name, ca.vertcat(*[r.expr for r in rs]), rs[0].lo, rs[0].hi)
        if c.name == maximise:
            pushed = c
    terms = objective_of(prob.spec).terms(prob, loop.v, CASADI)
    x, f = loop.x, sum(terms[k] / norm[k] for k in terms)
    lbx, ubx = prob.bounds()
    if pushed is not None:
        t = ca.SX.sym("t")
        ps = [pushed.push(lp, t) for lp in loops]
        p = Push(Rows(ca.vertcat(*[q.slack.expr for q in ps]), ps[0].slack.lo, ps[0].slack.hi), ps[0].sign,
                 ps[0].t_bounds, ps[0].direct)
        x, f = ca.vertcat(x, t), p.sign * t
        rows.add("slack", p.slack.expr, p.slack.lo, p.slack.hi)
        lbx, ubx = np.append(lbx, p.t_bounds[0]), np.append(ubx, p.t_bounds[1])
    G = ca.vertcat(*rows.g)
    opts = {"ipopt.print_level": 5 if verbose else 0, "ipopt.sb": "yes", "print_time": False,
            **prob.spec.ipopt_options()}
    if prob.spec.objective == "ise":  # the doubling graph's exact Hessian costs more than it saves
        opts["ipopt.hessian_approximation"] = "limited-memory"
    solver = ca.nlpsol("tune", "ipopt", {"x": x, "f": f, "g": G}, opts)
    return Nlp(solver=solver, lbg=np.array(rows.lbg), ubg=np.array(rows.ubg), groups=rows.groups, lbx=lbx, ubx=ubx,
               gfun=ca.Function("g", [x], [G]), ffun=ca.Function("f", [x], [f]), push=p)


def starts(prob: Problem, n: int) -> list[np.ndarray]:
    """``n`` start points: the start design, then points spread over the ω_o range (deterministic)."""
    lo, hi = prob.bounds()
    out = [prob.start()]
    rng = np.random.default_rng(0)
    for i in range(1, n):
        frac = (i - 0.5) / (n - 1)
        x = lo + (hi - lo) * np.where(np.arange(len(lo)) == 0, frac, rng.uniform(0.2, 0.8, len(lo)))
        out.append(x)
    return out
