"""The tuner's specification: constraints, objective and solver options, bundled as :class:`TuneSpec`.

:class:`TuneSpec`'s field names are the TOML and command-line keys. It is the user-facing bundle of three
parts: the constraint fields (:data:`CONSTRAINT_FIELDS`, turned into constraint objects by
:meth:`TuneSpec.constraints`), the objective (``objective``, ``w_ref``, ``w_d``, ``w_lf``: :data:`OBJECTIVE_FIELDS`)
and the solver options (free parameters, their ranges, the grid, ``ts``: :data:`SOLVER_FIELDS`). Each part is
validated on its own (one-line :class:`~eadrc.design.InputError` naming the field and its range).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...design import InputError
from ...design._validate import choice
from ...design.discrete import ZOH_MAX_WO_TS
from ...design.limits import LIMITS, check
from ...design.units import PlantUnits

if TYPE_CHECKING:
    from ...design import Design
    from ...design.plant import PlantBase

__all__ = ["TuneSpec", "InfeasibleSpec", "VerificationError", "FREE_NAMES", "OBJECTIVES", "SPEC_LIMITS",
           "CONSTRAINT_FIELDS", "OBJECTIVE_FIELDS", "SOLVER_FIELDS", "PLANT_FIELDS", "FROM_PLANT", "RULES",
           "NOISE_GAIN_HEADROOM_DB", "DECAY_FRACTION", "python_scalar", "spec_units", "check_spec_values"]

FREE_NAMES = ("wo", "wr", "wc", "b0")
OBJECTIVES = ("rejection", "tracking", "ise")


class InfeasibleSpec(InputError):
    """No design meets the specification; names the binding constraint and its best reachable value.

    Attributes
    ----------
    constraint : str
        The binding constraint's name, or ``"unknown"`` when no drop-one solve of the analysis converged to a design
        that shows one (bound and best are then nan).
    bound : float
        Its bound.
    best : float
        The best value reached for it with the other constraints imposed (nan if none).
    design : Design or None
        The design that reaches ``best``.
    """

    def __init__(self, constraint: str, bound: float, best: float, message: str, design: Design | None = None):
        super().__init__(message)
        self.constraint = constraint
        self.bound = bound
        self.best = best
        self.design = design


class VerificationError(RuntimeError):
    """The optimiser's result violates a constraint when rechecked (internal: :func:`~.solve.tune` refines its
    grid and reports :class:`InfeasibleSpec` instead; never a result)."""


class _FromPlant:
    """The type of :data:`FROM_PLANT` (one instance)."""

    _instance: _FromPlant | None = None

    def __new__(cls) -> _FromPlant:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "FROM_PLANT"

    def __reduce__(self) -> str:
        return "FROM_PLANT"

    def __copy__(self) -> _FromPlant:
        return self

    def __deepcopy__(self, memo) -> _FromPlant:
        return self


FROM_PLANT = _FromPlant()
"""Default of the :data:`PLANT_FIELDS`: the value follows the plant (:meth:`TuneSpec.resolved`)."""

PLANT_FIELDS = ("wo_range", "wr_range", "wc_range", "b0_range", "w_ref", "w_d", "w_lf", "noise_corner",
                "max_noise_rms", "max_noise_gain_db", "min_decay")
"""The :class:`TuneSpec` fields whose default follows the plant (:meth:`TuneSpec.resolved`)."""

RANGE_FACTOR = {"wo_range": 8.0, "wr_range": 3.0, "wc_range": 4.0}
"""A plant without tuner defaults: each frequency range is ``[x/f, f·x]`` around the start design's ``x`` (ω_o,
ω_r, ω_c) with this factor ``f``."""
B0_FACTORS = (0.5, 2.0)
"""``b0_range`` of a plant without its own: factors of the plant's b0 (the start design's ``b0`` for an frd
plant)."""
W_D_FRACTION = 0.5
"""``w_d`` of a plant without one: this fraction of the start design's ω_c (a load disturbance inside the loop's
bandwidth)."""
W_LF_FRACTION = 0.2
"""``w_lf`` of a plant without one: this fraction of ``w_d`` (the ECP 205a: 0.2·5 = 1 rad/s)."""
NOISE_CORNER_FRACTION = 0.5
"""``noise_corner`` of a plant without one: this fraction of the start design's ω_o (the noise-gain peak near ω_o
lies above it)."""
NOISE_RMS_FRACTION = 0.025
"""``max_noise_rms`` of a plant without one: this fraction of the plant's ``input_limit`` (the ECP 205a: 0.05 N m
of 2 N m); off for a plant without an input limit."""

NOISE_GAIN_HEADROOM_DB = 6.0
"""``max_noise_gain_db`` of a plant without one: the start design's verified peak noise gain above
``noise_corner`` plus this many dB (a factor 2 on ``|Gn|``; the ECP 205a's hand tuning: 47.9 dB, its file gives
50)."""
DECAY_FRACTION = 0.5
"""``min_decay`` of a plant without one: this fraction of the start design's verified decay (its slowest
closed-loop pole; the ECP 205a's hand tuning: 0.57 1/s, its file gives 0.2); an unstable start design: None
(stability only)."""

RULES = {
    "wo_range": "[wo/8, 8 wo] of the start design",
    "wr_range": "[wr/3, 3 wr] of the start design's first wr (w_ref without one)",
    "wc_range": "[wc/4, 4 wc] of the start design",
    "b0_range": "[0.5, 2] (factors of the plant's b0)",
    "w_ref": "the start design's first wr (required for an observer without one)",
    "w_d": "0.5 wc of the start design",
    "w_lf": "0.2 w_d",
    "noise_corner": "0.5 wo of the start design",
    "max_noise_rms": "0.025 input_limit of the plant (off without an input limit)",
    "max_noise_gain_db": "the start design's peak noise gain above noise_corner + 6 dB (off without noise_corner)",
    "min_decay": "0.5 times the start design's decay (None, stability only, for an unstable start design or an "
                 "frd plant)",
}
"""How :meth:`TuneSpec.resolved` fills each of the :data:`PLANT_FIELDS` for a plant whose defaults do not give it
(``plant.defaults.tune_value(key)``)."""


_START_RULES: list = []
"""The start-design rules of ``max_noise_gain_db`` and ``min_decay`` (:func:`.verify.start_rules`): they need the
verified loop, whose module imports this one, so it registers them here (:func:`register_start_rules`) and this
module imports nothing of it."""


def register_start_rules(rules) -> None:
    """Register ``rules(spec, start, keys) -> TuneSpec`` (called once by :mod:`.verify`, which the package imports
    with this module)."""
    _START_RULES[:] = [rules]


def python_scalar(v: object) -> object:
    """A numpy scalar as the Python number it holds (the limits table takes Python numbers), else ``v``."""
    return v.item() if isinstance(v, np.generic) else v


def _is_number(v: object) -> bool:
    """An int or float (numpy scalars included), not a bool."""
    v = python_scalar(v)
    return isinstance(v, (int, float)) and not isinstance(v, bool)


_ECP_WORDS = {"{output}": "output unit (rad for the ECP 205a)", "{input}": "input unit (N m for the ECP 205a)",
              "dB re 1 {input} per {output}": "dB re 1 input unit per output unit (N m/rad for the ECP 205a)"}
"""A unit template in words as error messages give it without a plant: with the ECP 205a's in parentheses."""


def _unit_text(unit: str, plant: PlantBase | None) -> str:
    """A :data:`SPEC_LIMITS` unit as an error message gives it: in ``plant``'s units, or in words without a plant."""
    return _ECP_WORDS.get(unit, unit) if plant is None else PlantUnits.of(plant).render(unit)


def check_spec_values(values: Mapping[str, object], plant: PlantBase) -> None:
    """Range-check the :data:`SPEC_LIMITS` fields among ``values`` (the keyword arguments of a :class:`TuneSpec`)
    as :class:`TuneSpec` does, with ``plant``'s units in the message instead of words.

    Raises
    ------
    InputError
        A value out of its range, e.g. ``noise_std must be in (0, 1000] rad/s, got -1.0`` for a speed output.
    """
    for name, (lo, hi, unit, open_lo, open_hi) in SPEC_LIMITS.items():
        if name in values and values[name] is not FROM_PLANT:
            _in_range(name, values[name], lo, hi, _unit_text(unit, plant), open_lo, open_hi)


def _in_range(name: str, v: object, lo: float, hi: float, unit: str, open_lo: bool = False,
              open_hi: bool = False) -> float | None:
    """``v`` as a float if it lies in the interval ``lo … hi`` (None passes), else a one-line InputError naming
    ``name`` and the interval in ``unit`` (so a huge finite value is refused here, never an OverflowError later).

    The tuner's own ranges (:data:`SPEC_LIMITS`) may exclude their upper end (α < 2, PM < 90 deg), which a
    :class:`eadrc.design.limits.Limit` cannot express; everything else goes through :func:`~eadrc.design.limits.check`.
    """
    if v is None:
        return None
    form = f"{'(' if open_lo else '['}{lo:g}, {hi:g}{')' if open_hi else ']'}{' ' + unit if unit else ''}"
    if not _is_number(v):
        raise InputError(f"{name} must be a number in {form}, got {v!r}")
    x = float(v)
    if not (math.isfinite(x) and (lo < x if open_lo else lo <= x) and (x < hi if open_hi else x <= hi)):
        raise InputError(f"{name} must be in {form}, got {v!r}")
    return x


SPEC_LIMITS: dict[str, tuple[float, float, str, bool, bool]] = {
    "min_disk_margin": (0.0, 2.0, "", True, True),
    "min_gm_db": (0.01, 100.0, "dB", False, False),
    "max_gm_lower_db": (-100.0, -0.01, "dB", False, False),
    "min_pm_deg": (0.01, 90.0, "deg", False, True),
    "noise_std": (0.0, 1e3, "{output}", True, False),
    "max_noise_rms": (0.0, 1e9, "{input}", True, False),
    "max_noise_gain_db": (-200.0, 200.0, "dB re 1 {input} per {output}", False, False),
    "min_decay": (0.0, 1e6, "1/s", True, False),
    "max_wo_ts": (0.0, 3.0, "", True, False),
}
"""Allowed ranges of the tuner's own constraint fields: ``(lo, hi, unit, lo excluded, hi excluded)`` (the
frequencies, ``ts``, ``n_grid`` and ``n_starts`` use :data:`eadrc.design.limits.LIMITS`). A unit that follows the
plant is a template (``"{output}"``, ``"{input}"``: :meth:`eadrc.design.units.PlantUnits.render`; :func:`spec_units`
gives a plant's)."""


def spec_units(plant: PlantBase) -> dict[str, str]:
    """The unit of each :data:`SPEC_LIMITS` field for ``plant`` (``"1"``: dimensionless).

    Examples
    --------
    >>> from eadrc.design.plant import TfPlant
    >>> u = spec_units(TfPlant(num=(1.0,), den=(1.0, 1.0, 0.0), input_unit="V", output_unit="rad/s"))
    >>> u["noise_std"], u["max_noise_rms"], u["max_noise_gain_db"]
    ('rad/s', 'V', 'dB re 1 V per rad/s')
    """
    units = PlantUnits.of(plant)
    return {k: units.render(v[2]) or "1" for k, v in SPEC_LIMITS.items()}

CONSTRAINT_FIELDS = ("min_disk_margin", "min_gm_db", "max_gm_lower_db", "min_pm_deg", "noise_std", "max_noise_rms",
                     "max_noise_gain_db", "noise_corner", "min_decay", "max_wo_ts")
"""The constraint fields of :class:`TuneSpec`; ``None`` switches the constraint they belong to off."""
OBJECTIVE_FIELDS = ("objective", "w_ref", "w_d", "w_lf")
"""The objective's fields of :class:`TuneSpec` (:mod:`.objectives`)."""
SOLVER_FIELDS = ("ts", "free", "wo_range", "wr_range", "wc_range", "b0_range", "n_grid")
"""The solver options of :class:`TuneSpec`: the loop's sampling time, the free parameters, their ranges, the grid."""


def _range(name: str, val: object) -> tuple[float, float]:
    """A free parameter's range ``(lo, hi)``: two finite numbers, ``0 < lo < hi`` (frequencies within the limit)."""
    form = "two numbers [lo, hi] with 0 < lo < hi"
    top = math.inf if name == "b0_range" else LIMITS["frequency"].hi
    if name != "b0_range":
        form += f" <= {top:g} rad/s"
    if isinstance(val, str) or not isinstance(val, (list, tuple)) or len(val) != 2 or not all(map(_is_number, val)):
        raise InputError(f"{name} must be {form}, got {val!r}")
    lo, hi = float(val[0]), float(val[1])
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi <= top):
        raise InputError(f"{name} must be {form}, got {val!r}")
    return lo, hi


@dataclass(frozen=True)
class TuneSpec:
    """What the tuner must meet and what it optimises.

    Every constraint field (:data:`CONSTRAINT_FIELDS`) accepts ``None``, which switches the constraint it belongs
    to off: it is then neither in the NLP nor in the verification (``TuneResult.constraints`` has no entry for it).
    Nominal closed-loop stability is always imposed and verified (with ``min_decay=None`` as a decay margin of 0).

    The fields :data:`PLANT_FIELDS` default to :data:`FROM_PLANT`: :meth:`resolved` fills them for a plant and a
    start design, from the plant's own tuner defaults (``plant.defaults.tune_value(key)``; the ECP 205a's
    ``wo_range = (20, 1000)``, ``wr_range = (5, 40)``, ``wc_range = (2, 30)`` rad/s, ``w_ref = 2π·2.44`` rad/s,
    ``w_d = 5`` rad/s, ``noise_corner = 100`` rad/s, ``max_noise_rms = 0.05`` N m, ``max_noise_gain_db = 50``
    dB, ``min_decay = 0.2`` 1/s), else by the rule of :data:`RULES`, which follows the plant and the start design
    (values ``x`` of the start design; "verified": by the tuner's verification path at ``ts``):

    ==================  ===============================================================================
    ``wo_range``        ``[ω_o/8, 8 ω_o]``; ``wc_range``: ``[ω_c/4, 4 ω_c]``; ``wr_range``: ``[ω_r/3, 3 ω_r]``
    ``b0_range``        ``[0.5, 2]`` (always factors of the plant's b0)
    ``w_ref``           the start design's ω_r (an observer without one: required, :class:`InputError`)
    ``w_d``             ``0.5 ω_c``;  ``w_lf``: ``0.2 w_d`` (the ECP 205a: 1 rad/s from its w_d = 5)
    ``noise_corner``    ``0.5 ω_o``
    ``max_noise_rms``   ``0.025·input_limit`` (the ECP 205a's 0.05 of 2 N m); off without an input limit
    ``max_noise_gain``  ``_db``: the start design's verified peak of ``20 log10 |Gn|`` above ``noise_corner``
                        plus 6 dB (:data:`NOISE_GAIN_HEADROOM_DB`); None when ``noise_corner`` is None; an
                        unstable start design: required (:class:`InputError`)
    ``min_decay``       ``0.5·`` the start design's verified decay (:data:`DECAY_FRACTION`; its slowest
                        closed-loop pole); None (stability only) for an unstable start design or an frd plant
    ==================  ===============================================================================

    The start design therefore meets the noise-gain and decay bounds of a plant without defaults; the ECP
    205a's 50 dB and 0.2 1/s are its plant file's (``[defaults.tune]``), not a rule.

    :func:`~.solve.tune` resolves its spec against its start design; its result holds the resolved spec.

    Parameters
    ----------
    min_disk_margin : float or None
        Balanced disk margin α_min in (0, 2) (:func:`disk_gm_db` gives the GM and PM it guarantees). Default 0.45.
        None: no ``disk_margin`` constraint.
    min_gm_db : float or None
        +GM minimum [dB] in [0.01, 100]; None: no ``gm_upper`` constraint (the default).
    max_gm_lower_db : float or None
        −GM maximum [dB] in [−100, −0.01] (the loop must tolerate a gain reduction down to this); None: no
        ``gm_lower`` constraint (the default).
    min_pm_deg : float or None
        PM minimum [deg] in [0.01, 90); None: no ``pm`` constraint (the default).
    noise_std : float or None
        Sensor-noise std [output unit, rad for the ECP 205a] in (0, 1000] (white, sampled at ``ts`` or 1 ms);
        with ``max_noise_rms`` a control-noise RMS bound. None (the default): no ``noise_rms`` constraint. Needs a
        plant model (refused for an frd plant).
    max_noise_rms : float or None or FROM_PLANT
        Control-noise RMS bound [input unit, N m for the ECP 205a] in (0, 1e9], used when ``noise_std`` is given;
        None: no ``noise_rms`` constraint.
    max_noise_gain_db : float or None or FROM_PLANT
        Bound on ``20 log10 |Gn(jω)|`` [dB re 1 input unit per output unit; N m/rad for the ECP 205a] in
        [−200, 200] for ω >= ``noise_corner``. Default: the plant's (the ECP 205a: 50 dB), else the start
        design's peak + 6 dB. None: no ``noise_gain`` constraint.
    noise_corner : float or None or FROM_PLANT
        Noise corner [rad/s] in (0, 1e6]; None: no ``noise_gain`` constraint.
    min_decay : float or None or FROM_PLANT
        Closed-loop pole-decay margin [1/s] in (0, 1e6]; None: no ``decay`` constraint (stability only). Default:
        the plant's (the ECP 205a: 0.2 1/s), else half the start design's decay; it needs a plant model: for an
        frd plant the default is None and a value is refused.
    ts : float or None
        Sampling time [s] in [1e-7, 10]; None tunes the continuous loop. With ``ts``, ``max_wo_ts/ts`` must exceed
        ``wo_range[0]`` (else no ω_o is allowed; checked when the range is known).
    max_wo_ts : float or None
        Bound on ω_o·Ts (with ``ts``), in (0, 3]. None: no ``wo_ts`` constraint; ω_o·Ts is then bounded only by
        the discrete design's validity limit :data:`eadrc.design.discrete.ZOH_MAX_WO_TS` (a variable bound).
    free : sequence of str
        Free parameters, a subset of ``("wo", "wr", "wc", "b0")`` (``wr`` only for observers with resonances:
        :func:`tune` refuses it for an observer without one); a list or tuple of names, not a single string.
    objective : str
        One of :data:`OBJECTIVES`.
    w_ref, w_d, w_lf : float or FROM_PLANT
        Reference, load-disturbance and low-frequency-band frequencies [rad/s], each in (0, 1e6].
    wo_range, wr_range, wc_range, b0_range : tuple of float or FROM_PLANT
        Bounds ``(lo, hi)`` of the free parameters, two finite numbers with ``0 < lo < hi``; the frequency ranges
        within (0, 1e6] rad/s, ``b0_range`` as factors of the plant's b0 (the high-frequency gain; the start
        design's b0 for an frd plant), the resulting b0 within the limit ``"b0"`` of
        :data:`eadrc.design.limits.LIMITS`.
    n_grid : int
        Frequency-grid points (log spaced), an integer in [50, 10000].

    Raises
    ------
    InputError
        One line naming the field and its allowed range or form (a ValueError).
    """

    min_disk_margin: float | None = 0.45
    min_gm_db: float | None = None
    max_gm_lower_db: float | None = None
    min_pm_deg: float | None = None
    noise_std: float | None = None
    max_noise_rms: float | None = FROM_PLANT  # type: ignore[assignment]
    max_noise_gain_db: float | None = FROM_PLANT  # type: ignore[assignment]
    noise_corner: float | None = FROM_PLANT  # type: ignore[assignment]
    min_decay: float | None = FROM_PLANT  # type: ignore[assignment]
    ts: float | None = None
    max_wo_ts: float | None = 0.6
    free: tuple[str, ...] = ("wo", "wr")
    objective: str = "rejection"
    w_ref: float = FROM_PLANT  # type: ignore[assignment]
    w_d: float = FROM_PLANT  # type: ignore[assignment]
    w_lf: float = FROM_PLANT  # type: ignore[assignment]
    wo_range: tuple[float, float] = FROM_PLANT  # type: ignore[assignment]
    wr_range: tuple[float, float] = FROM_PLANT  # type: ignore[assignment]
    wc_range: tuple[float, float] = FROM_PLANT  # type: ignore[assignment]
    b0_range: tuple[float, float] = FROM_PLANT  # type: ignore[assignment]
    n_grid: int = 300

    def __post_init__(self) -> None:
        self._check_constraints()
        self._check_objective()
        self._check_solver()

    def _set(self, name: str, value: object) -> None:
        object.__setattr__(self, name, value)

    def _known(self, name: str) -> bool:
        return getattr(self, name) is not FROM_PLANT

    def _check_constraints(self) -> None:
        for name, (lo, hi, unit, open_lo, open_hi) in SPEC_LIMITS.items():
            if self._known(name):
                self._set(name, _in_range(name, getattr(self, name), lo, hi, _unit_text(unit, None), open_lo,
                                          open_hi))
        if self.noise_corner is not None and self._known("noise_corner"):
            self._set("noise_corner", float(check("frequency", python_scalar(self.noise_corner), "noise_corner")))

    def _check_objective(self) -> None:
        for name in ("w_ref", "w_d", "w_lf"):
            if self._known(name):
                self._set(name, float(check("frequency", python_scalar(getattr(self, name)), name)))
        choice("objective", self.objective, OBJECTIVES)

    def _check_solver(self) -> None:
        if self.ts is not None:
            self._set("ts", float(check("ts", python_scalar(self.ts), "ts")))
        form = f"a list of distinct names among {', '.join(FREE_NAMES)} (e.g. [\"wo\", \"wr\"])"
        if isinstance(self.free, str) or not isinstance(self.free, (list, tuple)):
            raise InputError(f"free must be {form}, got {self.free!r}")
        free = tuple(self.free)
        if any(f not in FREE_NAMES for f in free) or not free or len(set(free)) != len(free):
            raise InputError(f"free must be {form}, got {list(free)!r}")
        self._set("free", free)
        for name in ("wo_range", "wr_range", "wc_range", "b0_range"):
            if self._known(name):
                self._set(name, _range(name, getattr(self, name)))
        self._set("n_grid", check("n_grid", python_scalar(self.n_grid), "n_grid"))
        if self.ts is not None and self._known("wo_range"):
            m = self.wo_ts_limit()
            if not m / self.ts > self.wo_range[0]:
                what = "max_wo_ts" if self.max_wo_ts is not None else "ZOH_MAX_WO_TS"
                raise InputError(f"ts={self.ts:g} s allows wo <= {what}/ts = {m / self.ts:.4g} rad/s, "
                                 f"not above wo_range[0] = {self.wo_range[0]:g} rad/s: ts must be < "
                                 f"{what}/wo_range[0] = {m / self.wo_range[0]:.4g} s")

    @property
    def is_resolved(self) -> bool:
        """Whether every field holds a value (none is :data:`FROM_PLANT`)."""
        return all(self._known(f) for f in PLANT_FIELDS)

    def _require_resolved(self, what: str) -> None:
        if not self.is_resolved:
            left = [f for f in PLANT_FIELDS if not self._known(f)]
            raise InputError(f"{what} needs the fields that follow the plant ({', '.join(left)}): use "
                             "spec.resolved(plant, start_design) first")

    def resolved(self, plant: PlantBase, start: Design) -> TuneSpec:
        """This spec with every :data:`FROM_PLANT` field filled for ``plant`` and the start design ``start``.

        A field given here stays as it is; else the plant's tuner default (``plant.defaults.tune_value(key)``),
        else the rule of :data:`RULES` (see the class docstring). For an frd plant (no model) ``min_decay``
        defaults to None, and the constraints and objectives that need a model are refused by name.

        Parameters
        ----------
        plant : PlantBase
            The plant the loop is closed around.
        start : Design
            The start design (its ω_c, ω_o, ω_r, b_0 set the rules' scale).

        Returns
        -------
        TuneSpec
            A spec with :attr:`is_resolved` true (``self`` when it already is).

        Raises
        ------
        InputError
            A required value the rules cannot give (``w_ref`` for an observer without ω_r on a plant without
            defaults), a plant default that is not a tuner field, a constraint or objective that needs a model on
            an frd plant, or ``ts`` too long for the resolved ``wo_range``.
        """
        tune = dict(plant.defaults.tune)
        unknown = [k for k in tune if k not in PLANT_FIELDS]
        if unknown:
            raise InputError(f"plant defaults tune: unknown key {unknown[0]!r} (allowed: {', '.join(PLANT_FIELDS)})")
        wr0 = start.wr[0] if start.wr else None
        changes: dict = {}

        def value(key: str, rule):
            if self._known(key):
                return getattr(self, key)
            if key in tune:
                return tune[key]
            return rule()

        def around(x: float, key: str) -> tuple[float, float]:
            f = RANGE_FACTOR[key]
            return (x / f, x * f)

        def w_ref_rule() -> float:
            if wr0 is None:
                raise InputError(f"w_ref must be given (rad/s): the plant has no default w_ref and the "
                                 f"{start.observer.name} start design has no resonant frequency to take it from")
            return wr0

        w_ref = value("w_ref", w_ref_rule)
        w_d = value("w_d", lambda: W_D_FRACTION * start.wc)
        changes.update(
            w_ref=w_ref, w_d=w_d, w_lf=value("w_lf", lambda: W_LF_FRACTION * float(w_d)),
            wo_range=value("wo_range", lambda: around(start.wo, "wo_range")),
            wc_range=value("wc_range", lambda: around(start.wc, "wc_range")),
            wr_range=value("wr_range", lambda: around(wr0 if wr0 is not None else float(w_ref), "wr_range")),
            b0_range=value("b0_range", lambda: B0_FACTORS),
            noise_corner=value("noise_corner", lambda: NOISE_CORNER_FRACTION * start.wo),
            max_noise_rms=value("max_noise_rms", lambda: None if plant.input_limit is None
                                else NOISE_RMS_FRACTION * plant.input_limit),
        )
        ruled = [k for k in ("max_noise_gain_db", "min_decay") if not self._known(k) and k not in tune]
        for k in ("max_noise_gain_db", "min_decay"):
            changes[k] = getattr(self, k) if self._known(k) else tune.get(k)  # a rule's None until below
        changes = {k: python_scalar(v) for k, v in changes.items()}
        for key in ("wo_range", "wr_range", "wc_range", "b0_range"):
            if isinstance(changes[key], list):
                changes[key] = tuple(changes[key])
        out = self if all(getattr(self, k) == v for k, v in changes.items()) else self.replace(**changes)
        if ruled:
            out = _START_RULES[0](out, start, ruled)
        if not plant.has_model:
            out._refuse_model_needs(plant)
        return out

    def _refuse_model_needs(self, plant: PlantBase) -> None:
        """An frd plant: refuse by name what needs a model; the objective's frequencies within the measured band."""
        need = [("min_decay", "the closed-loop pole decay"), ("noise_std", "the control-noise RMS over the Nyquist "
                                                                          "band")]
        for key, what in need:
            if getattr(self, key) is not None:
                raise InputError(f"{key} needs a plant model ({what}); plant kind {plant.kind!r} is a measured "
                                 f"frequency response: switch it off ({key} = false, or None)")
        if self.objective == "ise":
            raise InputError(f"objective 'ise' needs a plant model (a time-domain simulation); plant kind "
                             f"{plant.kind!r} is a measured frequency response: use rejection or tracking")
        lo, hi = plant.w[0], plant.w[-1]  # type: ignore[attr-defined]
        bands = {"w_ref": (0.9 * self.w_ref, 1.1 * self.w_ref), "w_d": (self.w_d, self.w_d)}
        if self.objective == "rejection":
            bands["w_lf"] = (self.w_lf / 10, self.w_lf)
        else:
            bands.pop("w_d")
        for key, (a, b) in bands.items():
            if a < lo * (1 - 1e-12) or b > hi * (1 + 1e-12):
                raise InputError(f"{key} = {getattr(self, key):g} rad/s: the objective needs the plant's response on "
                                 f"[{a:g}, {b:g}] rad/s, outside the measured band [{lo:g}, {hi:g}] rad/s of the frd "
                                 "plant")

    def constraints(self) -> tuple:
        """The constraint objects this spec imposes, in report order (:data:`~.constraints.CONSTRAINTS`)."""
        from .constraints import CONSTRAINTS

        self._require_resolved("TuneSpec.constraints")
        return tuple(c for c in (k.from_spec(self) for k in CONSTRAINTS) if c is not None)

    def wo_ts_limit(self) -> float:
        """The bound on ω_o·Ts: ``max_wo_ts``, or the discrete design's validity limit when it is None."""
        return self.max_wo_ts if self.max_wo_ts is not None else ZOH_MAX_WO_TS

    def noise_gain_on(self) -> bool:
        """Whether the ``noise_gain`` constraint is imposed (``max_noise_gain_db`` and ``noise_corner`` set)."""
        return self.max_noise_gain_db is not None and self.noise_corner is not None

    def noise_rms_on(self) -> bool:
        """Whether the ``noise_rms`` constraint is imposed (``noise_std`` and ``max_noise_rms`` set)."""
        return self.noise_std is not None and self.max_noise_rms is not None

    def replace(self, **changes) -> TuneSpec:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def required_disk_margin(self) -> tuple[float, str] | None:
        """The disk margin the spec imposes and its constraint name (``None``: no disk-margin constraint).

        +GM, −GM and PM minima are separate, exact constraints (:meth:`margin_rays`), not disk margins."""
        return None if self.min_disk_margin is None else (self.min_disk_margin, "disk_margin")

    def margin_rays(self) -> dict[str, float]:
        """The ray start ``c`` of each GM/PM constraint in the ``Z = S − T`` plane (:mod:`.constraints`)."""
        from .constraints import ray_start

        return {n: ray_start(n, b) for n, b in (("gm_upper", self.min_gm_db), ("gm_lower", self.max_gm_lower_db),
                                               ("pm", self.min_pm_deg)) if b is not None}

    def band(self, plant: PlantBase | None = None) -> tuple[float, float]:
        """The frequency band of the grids [rad/s]: from 0.1·min(ω_lf/10, ω_d) to the Nyquist frequency (the
        continuous loop: ``10·wo_range[1]``, 1e4 for the ECP 205a); for an frd ``plant`` within its measured
        band."""
        self._require_resolved("TuneSpec.grid")
        hi = math.pi / self.ts if self.ts else 10.0 * self.wo_range[1]
        lo = 0.1 * min(self.w_lf / 10, self.w_d)
        if plant is not None and not plant.has_model:
            lo, hi = max(lo, plant.w[0]), min(hi, plant.w[-1])  # type: ignore[attr-defined]
            if not lo < hi:
                raise InputError(f"the tuner's band and the measured band [{plant.w[0]:g}, "  # type: ignore[attr-defined]
                                 f"{plant.w[-1]:g}] rad/s of the frd plant do not overlap")  # type: ignore[attr-defined]
        return lo, hi

    def grid(self, plant: PlantBase | None = None) -> np.ndarray:
        """The frequency grid [rad/s]: ``n_grid`` log-spaced points over :meth:`band`."""
        lo, hi = self.band(plant)
        return np.logspace(math.log10(lo), math.log10(hi), int(self.n_grid))
