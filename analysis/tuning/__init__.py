"""Tuning optimiser: choose ω_o, ω_r (optionally ω_c, b_0) under robustness, noise and stability limits.

The problem is a CasADi NLP solved by IPOPT with CasADi's exact derivatives, in the logarithms of the free
parameters, over the *symbolic* controller transfer function with the closed-form gains (:mod:`.loop`). The
package, one topic per module:

``spec``
    :class:`TuneSpec`: :class:`ConstraintBounds`, :class:`ObjectiveOptions` and :class:`SolverOptions` (IPOPT's
    options among them); each field declared once with its TOML key, flag, limit and help (:class:`Key`).
``resolve``
    :func:`resolve_spec`: the fields that follow the plant, filled for a plant and a start design (:data:`RULES`).
``constraints``
    One class per constraint behind one protocol (:class:`~.constraints.Constraint`): ``disk_margin``,
    ``gm_upper``, ``gm_lower``, ``pm``, ``noise_gain``, ``noise_rms``, ``decay``, ``wo_ts`` — each with its NLP
    rows, its verified value, its tightening and how far the infeasibility analysis can push it.
``objectives``
    ``rejection`` (default), ``tracking`` and ``ise``, each 1 per term for the start design;
    :func:`evaluate` on a dense grid.
``ops``, ``loop``, ``nlp_loop``
    The numpy/CasADi operations (:data:`NUMPY`, :data:`CASADI`), the loop's formulas written over them, and the
    loop's CasADi expressions in the NLP's variables.
``nlp``
    The NLP assembled from a list of constraints and an objective.
``verified``, ``verify``
    Every constraint rechecked by independent paths (exact margin finder, python-control state spaces, a
    refined peak search); a violated constraint raises :class:`VerificationError` — never a result.
``infeasibility``
    When no start ends feasible: each constraint dropped and pushed in turn; :class:`InfeasibleSpec` names the
    binding constraint and the best value reachable for it.
``candidates``
    :class:`Candidates`: every point one tuning verified, remembered across its solves.
``solve``, ``result``
    :func:`tune` (multi-start, grid refinement, target tightening on the sampled loop, refinement where the exact
    check disagrees with the grid), :func:`grid_search`; :class:`TuneResult` (``to_dict()``, the free parameters
    that end at a range bound, the :class:`Verdict` against the start design) and the Exp1 comparison
    (:func:`exp1_comparison`).

The names below are loaded on first use (each from its module): ``from eadrc.analysis.tuning import TuneSpec``
imports :mod:`.spec` alone, no CasADi, SymPy, python-control or matplotlib.

Every constraint field of :class:`TuneSpec` accepts ``None`` (off); nominal stability is always imposed. The
ranges and frequencies that depend on the plant follow it (:func:`resolve_spec`, :data:`RULES`): the tuner
serves any plant of :mod:`eadrc.design.plants` (a measured response: the frequency-domain constraints only).

Examples
--------
>>> from eadrc.analysis.tuning import TuneSpec, constraint_values
>>> from eadrc.design import Design
>>> [c.name for c in constraint_values(Design(), TuneSpec())]
['disk_margin', 'noise_gain', 'decay']
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "spec": ("TuneSpec", "ConstraintBounds", "ObjectiveOptions", "SolverOptions", "Key", "InfeasibleSpec",
             "VerificationError", "FREE_NAMES", "OBJECTIVES", "CONSTRAINT_FIELDS", "PLANT_FIELDS", "FROM_PLANT",
             "spec_units"),
    "resolve": ("resolve_spec", "RULES", "NOISE_GAIN_HEADROOM_DB", "DECAY_FRACTION"),
    "candidates": ("Candidate", "Candidates"),
    "constraints": ("CONSTRAINTS", "RAY_KAPPA", "Constraint", "ConstraintValue", "Decay", "DiskGuarantee",
                    "DiskMargin", "GmLower", "GmUpper", "NoiseGain", "NoiseRms", "Pm", "Stability", "WoTs",
                    "constraints_of", "disk_gm_db", "ray_gap", "ray_start", "ray_value"),
    "loop": ("Problem", "char_poly", "margin_grid", "plant_response", "quantities", "routh_first_column",
             "shift_scale_matrix", "z_plane"),
    "nlp": ("Nlp", "build_nlp", "make_nlp"),
    "objectives": ("ISE_AMPLITUDE", "ISE_DOUBLINGS", "ISE_DT", "OBJECTIVE_TYPES", "Evaluation", "evaluate", "ise"),
    "ops": ("CASADI", "NUMPY", "ArrayOps"),
    "result": ("EXP1_KEYS", "Exp1Comparison", "GridSearchResult", "ParameterAtBound", "TuneResult", "Verdict",
               "baseline_label", "constraint_unit", "exp1_comparison", "is_default_design"),
    "solve": ("VERIFY_REFINEMENTS", "grid_search", "tune", "verification_frequencies"),
    "verified": ("peak_abs",),
    "verify": ("constraint_values",),
}
"""Each module and the names it gives the package."""
_WHERE = {name: mod for mod, names in _EXPORTS.items() for name in names}
_WHERE["PAPER_WR"] = "...design"
__all__ = [*_WHERE]


def __getattr__(name: str):
    mod = _WHERE.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{mod}" if mod[0] != "." else mod, __name__), name)
