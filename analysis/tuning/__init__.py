"""Tuning optimiser: choose ω_o, ω_r (optionally ω_c, b_0) under robustness, noise and stability limits.

The problem is a CasADi NLP solved by IPOPT with CasADi's exact derivatives, in the logarithms of the free
parameters, over the *symbolic* controller transfer function with the closed-form gains (:mod:`.loop`). The
package, one topic per module:

``spec``
    :class:`TuneSpec`: constraints, objective and solver options (its field names are the TOML and CLI keys).
``constraints``
    One class per constraint behind one protocol (:class:`~.constraints.Constraint`): ``disk_margin``,
    ``gm_upper``, ``gm_lower``, ``pm``, ``noise_gain``, ``noise_rms``, ``decay``, ``wo_ts`` — each with its NLP
    rows, its verified value, its tightening and how far the infeasibility analysis can push it.
``objectives``
    ``rejection`` (default), ``tracking`` and ``ise``, each 1 per term for the start design;
    :func:`evaluate` on a dense grid.
``ops``, ``loop``
    The numpy/CasADi operations (:data:`NUMPY`, :data:`CASADI`) and the loop's formulas written over them.
``nlp``
    The NLP assembled from a list of constraints and an objective.
``verify``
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

Every constraint field of :class:`TuneSpec` accepts ``None`` (off); nominal stability is always imposed. The
ranges and frequencies that depend on the plant follow it (:meth:`TuneSpec.resolved`, :data:`RULES`): the tuner
serves any plant of :mod:`eadrc.design.plant` (a measured response: the frequency-domain constraints only).

Examples
--------
>>> from eadrc.analysis.tuning import TuneSpec, constraint_values
>>> from eadrc.design import Design
>>> [c.name for c in constraint_values(Design(), TuneSpec())]
['disk_margin', 'noise_gain', 'decay']
"""

from ...design import PAPER_WR
from .candidates import Candidate, Candidates
from .constraints import (
    CONSTRAINTS,
    RAY_KAPPA,
    Constraint,
    ConstraintValue,
    Decay,
    DiskGuarantee,
    DiskMargin,
    GmLower,
    GmUpper,
    NoiseGain,
    NoiseRms,
    Pm,
    Stability,
    WoTs,
    disk_gm_db,
    ray_gap,
    ray_start,
    ray_value,
)
from .loop import (
    Problem,
    char_poly,
    margin_grid,
    plant_response,
    quantities,
    routh_first_column,
    shift_scale_matrix,
    z_plane,
)
from .nlp import Nlp, build_nlp, make_nlp
from .objectives import ISE_AMPLITUDE, ISE_DOUBLINGS, ISE_DT, OBJECTIVE_TYPES, Evaluation, evaluate, ise
from .ops import CASADI, NUMPY, ArrayOps
from .result import (
    EXP1_KEYS,
    Exp1Comparison,
    GridSearchResult,
    ParameterAtBound,
    TuneResult,
    Verdict,
    baseline_label,
    constraint_unit,
    exp1_comparison,
    is_default_design,
)
from .solve import VERIFY_REFINEMENTS, grid_search, tune, verification_frequencies
from .spec import (
    CONSTRAINT_FIELDS,
    DECAY_FRACTION,
    FREE_NAMES,
    FROM_PLANT,
    NOISE_GAIN_HEADROOM_DB,
    OBJECTIVES,
    PLANT_FIELDS,
    RULES,
    InfeasibleSpec,
    TuneSpec,
    VerificationError,
    spec_units,
)
from .verify import constraint_values, peak_abs, verify

__all__ = [
    "TuneSpec",
    "ConstraintValue",
    "TuneResult",
    "Verdict",
    "Candidate",
    "Candidates",
    "Evaluation",
    "InfeasibleSpec",
    "VerificationError",
    "tune",
    "evaluate",
    "verify",
    "grid_search",
    "GridSearchResult",
    "disk_gm_db",
    "DiskGuarantee",
    "constraint_values",
    "ise",
    "exp1_comparison",
    "Exp1Comparison",
    "EXP1_KEYS",
    "FREE_NAMES",
    "OBJECTIVES",
    "OBJECTIVE_TYPES",
    "CONSTRAINT_FIELDS",
    "CONSTRAINTS",
    "Constraint",
    "DiskMargin",
    "GmUpper",
    "GmLower",
    "Pm",
    "NoiseGain",
    "NoiseRms",
    "Decay",
    "Stability",
    "WoTs",
    "RAY_KAPPA",
    "ray_start",
    "ray_value",
    "ray_gap",
    "margin_grid",
    "Problem",
    "quantities",
    "z_plane",
    "char_poly",
    "shift_scale_matrix",
    "routh_first_column",
    "peak_abs",
    "Nlp",
    "build_nlp",
    "make_nlp",
    "ArrayOps",
    "NUMPY",
    "CASADI",
    "ISE_DT",
    "ISE_DOUBLINGS",
    "ISE_AMPLITUDE",
    "PAPER_WR",
    "FROM_PLANT",
    "spec_units",
    "constraint_unit",
    "NOISE_GAIN_HEADROOM_DB",
    "DECAY_FRACTION",
    "PLANT_FIELDS",
    "RULES",
    "ParameterAtBound",
    "baseline_label",
    "is_default_design",
    "VERIFY_REFINEMENTS",
    "verification_frequencies",
    "plant_response",
]
