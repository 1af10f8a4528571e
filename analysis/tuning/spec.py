"""The tuner's specification: :class:`ConstraintBounds`, :class:`ObjectiveOptions` and :class:`SolverOptions`,
bundled as :class:`TuneSpec`.

Each field is declared once, here, with its :class:`Key` (field metadata): the TOML table it is read from, its
command-line flag, its limit (a key of :data:`eadrc.design.limits.LIMITS`), its help text and whether its default
follows the plant. The command line's flags and TOML keys, the limits and the README's table of tuner keys
(:func:`markdown_table`) are derived from these fields. Each part is validated on its own (one-line
:class:`~eadrc.design.InputError` naming the field and its range).

This module is the bottom of the tuning package: it imports nothing of it (the constraint objects are
:func:`~.constraints.constraints_of` a spec, the plant-following values :func:`~.resolve.resolve_spec`), and nothing
heavy, so ``from eadrc.analysis.tuning import TuneSpec`` loads neither CasADi nor SymPy.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ...design._validate import InputError, choice
from ...design.limits import LIMITS, check
from ...design.units import PlantUnits
from ...errors import InfeasibleSpec, VerificationError

if TYPE_CHECKING:
    import numpy as np

    from ...design.plants import PlantBase

__all__ = ["TuneSpec", "ConstraintBounds", "ObjectiveOptions", "SolverOptions", "Key", "InfeasibleSpec",
           "VerificationError", "FREE_NAMES", "OBJECTIVES", "CONSTRAINT_FIELDS", "OBJECTIVE_FIELDS", "SOLVER_FIELDS",
           "PLANT_FIELDS", "PARTS", "FROM_PLANT", "python_scalar", "spec_units", "keys", "markdown_table",
           "check_spec_values"]

FREE_NAMES = ("wo", "wr", "wc", "b0")
OBJECTIVES = ("rejection", "tracking", "ise")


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
"""Default of the :data:`PLANT_FIELDS`: the value follows the plant (:func:`~.resolve.resolve_spec`)."""


@dataclass(frozen=True)
class Key:
    """How a :class:`TuneSpec` field is given (its field metadata, the one declaration of the key).

    Attributes
    ----------
    section : str or None
        The TOML table it is read from (``"constraints"`` or ``"tune"``); None: the library's only.
    flag : str or None
        Its ``eadrc tune`` flag, if it has one.
    limit : str or None
        Its key of :data:`eadrc.design.limits.LIMITS` (None: a form of its own, e.g. a range or a list of names).
    help : str
        What it is (the README's table and the flag's help).
    follows_plant : bool
        Its default is :data:`FROM_PLANT` (:data:`PLANT_FIELDS`).
    """

    section: str | None
    flag: str | None = None
    limit: str | None = None
    help: str = ""
    follows_plant: bool = False


def _key(default: object, section: str | None, *, flag: str | None = None, limit: str | None = None,
         help: str = "", plant: bool = False):
    """A field with its :class:`Key` (``plant``: the default follows the plant, :data:`FROM_PLANT`)."""
    return field(default=FROM_PLANT if plant else default,
                 metadata={"key": Key(section, flag, limit, help, plant)})


def python_scalar(v: object) -> object:
    """A numpy scalar as the Python number it holds (the limits table takes Python numbers), else ``v``."""
    np = sys.modules.get("numpy")  # not loaded: ``v`` is no numpy scalar
    return v.item() if np is not None and isinstance(v, np.generic) else v


def _is_number(v: object) -> bool:
    """An int or float (numpy scalars included), not a bool."""
    v = python_scalar(v)
    return isinstance(v, (int, float)) and not isinstance(v, bool)


_ECP_WORDS = {"output unit": "output unit (rad for the ECP 205a)", "input unit": "input unit (N m for the ECP 205a)",
              "dB re 1 input unit per output unit": "dB re 1 input unit per output unit (N m/rad for the ECP 205a)"}
"""A unit in words as error messages give it without a plant: with the ECP 205a's in parentheses."""
_TEMPLATES = {"output unit": "{output}", "input unit": "{input}",
              "dB re 1 input unit per output unit": "dB re 1 {input} per {output}"}
"""The plant-following units of :data:`~eadrc.design.limits.LIMITS` as :class:`~eadrc.design.units.PlantUnits`
templates (:func:`spec_units` renders them for a plant)."""


class _Part:
    """What the three parts share: their fields' keys and the check of a field against its limit."""

    def _set(self, name: str, value: object) -> None:
        object.__setattr__(self, name, value)

    def _known(self, name: str) -> bool:
        return getattr(self, name) is not FROM_PLANT

    def _check_limits(self, part: type) -> None:
        """Every field of ``part`` with a limit, known and not None, as the number the limit allows."""
        for f in dataclasses.fields(part):
            lim = f.metadata["key"].limit
            v = getattr(self, f.name)
            if lim is not None and v is not None and v is not FROM_PLANT:
                unit = LIMITS[lim].unit
                self._set(f.name, check(lim, python_scalar(v), f.name, unit=_ECP_WORDS.get(unit, unit)))


@dataclass(frozen=True)
class ConstraintBounds(_Part):
    """The bounds the tuned design must meet; ``None`` switches the constraint a field belongs to off.

    Parameters
    ----------
    min_disk_margin : float or None
        Balanced disk margin α_min in (0, 2) (:func:`~.constraints.disk_gm_db` gives the GM and PM it guarantees).
        Default 0.45. None: no ``disk_margin`` constraint.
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
    noise_corner : float or None or FROM_PLANT
        Noise corner [rad/s] in (0, 1e6]; None: no ``noise_gain`` constraint.
    max_noise_rms : float or None or FROM_PLANT
        Control-noise RMS bound [input unit, N m for the ECP 205a] in (0, 1e9], used when ``noise_std`` is given;
        None: no ``noise_rms`` constraint.
    max_noise_gain_db : float or None or FROM_PLANT
        Bound on ``20 log10 |Gn(jω)|`` [dB re 1 input unit per output unit; N m/rad for the ECP 205a] in
        [−200, 200] for ω >= ``noise_corner``. Default: the plant's (the ECP 205a: 50 dB), else the start
        design's peak + 6 dB. None: no ``noise_gain`` constraint.
    min_decay : float or None or FROM_PLANT
        Closed-loop pole-decay margin [1/s] in (0, 1e6]; None: no ``decay`` constraint (stability only). Default:
        the plant's (the ECP 205a: 0.2 1/s), else half the start design's decay; it needs a plant model: for an
        frd plant the default is None and a value is refused.
    max_wo_ts : float or None
        Bound on ω_o·Ts (with ``ts``), in (0, 3]. None: no ``wo_ts`` constraint; ω_o·Ts is then bounded only by
        the discrete design's validity limit :data:`eadrc.design.discrete.ZOH_MAX_WO_TS` (a variable bound).
    """

    min_disk_margin: float | None = _key(0.45, "constraints", flag="--min-disk-margin", limit="disk_margin",
                                         help="balanced disk margin minimum")
    min_gm_db: float | None = _key(None, "constraints", flag="--min-gm-db", limit="gm_db",
                                   help="+GM minimum [dB]: stable for gains up to X dB")
    max_gm_lower_db: float | None = _key(None, "constraints", flag="--max-gm-lower-db", limit="gm_lower_db",
                                         help="-GM maximum [dB] (< 0): stable for gains down to Y dB")
    min_pm_deg: float | None = _key(None, "constraints", flag="--min-pm-deg", limit="pm_deg",
                                    help="PM minimum [deg] at every gain crossing")
    noise_std: float | None = _key(None, "constraints", flag="--noise-std", limit="noise_std",
                                   help="sensor-noise std [output unit; rad for the ECP 205a] (with --max-noise-rms: "
                                        "a control-noise RMS bound)")
    noise_corner: float | None = _key(None, "constraints", limit="frequency", plant=True,
                                      help="noise corner [rad/s]: the noise-gain bound holds above it")
    max_noise_rms: float | None = _key(None, "constraints", flag="--max-noise-rms", limit="noise_rms", plant=True,
                                       help="control-noise RMS bound [input unit] (default: the plant's; the ECP "
                                            "205a: 0.05 N m; else 0.025 input_limit)")
    max_noise_gain_db: float | None = _key(None, "constraints", flag="--max-noise-gain-db", limit="noise_gain_db",
                                           plant=True,
                                           help="|Gn| bound above the noise corner [dB re 1 input unit per output "
                                                "unit] (default: the plant's; the ECP 205a: 50 dB re 1 N m/rad; else "
                                                "the start design's peak + 6 dB)")
    min_decay: float | None = _key(None, "constraints", flag="--min-decay", limit="decay", plant=True,
                                   help="closed-loop pole-decay margin [1/s] (default: the plant's; the ECP 205a: "
                                        "0.2; else half the start design's decay)")
    max_wo_ts: float | None = _key(0.6, "constraints", limit="wo_ts", help="bound on wo·Ts (with ts)")

    def __post_init__(self) -> None:
        self._check_limits(ConstraintBounds)

    def noise_gain_on(self) -> bool:
        """Whether the ``noise_gain`` constraint is imposed (``max_noise_gain_db`` and ``noise_corner`` set)."""
        return self.max_noise_gain_db is not None and self.noise_corner is not None

    def noise_rms_on(self) -> bool:
        """Whether the ``noise_rms`` constraint is imposed (``noise_std`` and ``max_noise_rms`` set)."""
        return self.noise_std is not None and self.max_noise_rms is not None

    def required_disk_margin(self) -> tuple[float, str] | None:
        """The disk margin the spec imposes and its constraint name (``None``: no disk-margin constraint).

        +GM, −GM and PM minima are separate, exact constraints (:mod:`.rays`), not disk margins."""
        return None if self.min_disk_margin is None else (self.min_disk_margin, "disk_margin")


@dataclass(frozen=True)
class ObjectiveOptions(_Part):
    """What the tuner minimises (:mod:`.objectives`).

    Parameters
    ----------
    objective : str
        One of :data:`OBJECTIVES`.
    w_ref, w_d, w_lf : float or FROM_PLANT
        Reference, load-disturbance and low-frequency-band frequencies [rad/s], each in (0, 1e6].
    """

    objective: str = _key("rejection", "tune", flag="--objective", help="rejection (default), tracking or ise")
    w_ref: float = _key(None, "tune", limit="frequency", plant=True, help="reference frequency [rad/s]")
    w_d: float = _key(None, "tune", limit="frequency", plant=True, help="load-disturbance frequency [rad/s]")
    w_lf: float = _key(None, "tune", limit="frequency", plant=True, help="low-frequency band [w_lf/10, w_lf] [rad/s]")

    def __post_init__(self) -> None:
        self._check_objective()

    def _check_objective(self) -> None:
        self._check_limits(ObjectiveOptions)
        choice("objective", self.objective, OBJECTIVES)


def _range(name: str, val: object) -> tuple[float, float]:
    """A free parameter's range ``(lo, hi)``: two finite numbers, ``0 < lo < hi`` (frequencies within the limit)."""
    form = "two numbers [lo, hi] with 0 < lo < hi"
    top = math.inf if name == "b0_range" else LIMITS["frequency"].hi
    if name != "b0_range":
        form += f" <= {top:g} rad/s"
    if isinstance(val, str) or not isinstance(val, (list, tuple)) or len(val) != 2 or not all(map(_is_number, val)):
        raise InputError(f"{name} must be {form}, got {val!r}")
    lo, hi = float(python_scalar(val[0])), float(python_scalar(val[1]))
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi <= top):
        raise InputError(f"{name} must be {form}, got {val!r}")
    return lo, hi


@dataclass(frozen=True)
class SolverOptions(_Part):
    """How the tuner searches: the loop's sampling time, the free parameters and their ranges, the grid, IPOPT.

    Parameters
    ----------
    ts : float or None
        Sampling time [s] in [1e-7, 10]; None tunes the continuous loop. With ``ts``, ``max_wo_ts/ts`` must exceed
        ``wo_range[0]`` (else no ω_o is allowed; checked when the range is known).
    free : sequence of str
        Free parameters, a subset of ``("wo", "wr", "wc", "b0")`` (``wr`` only for observers with resonances:
        :func:`~.solve.tune` refuses it for an observer without one); a list or tuple of names, not a single string.
    wo_range, wr_range, wc_range, b0_range : tuple of float or FROM_PLANT
        Bounds ``(lo, hi)`` of the free parameters, two finite numbers with ``0 < lo < hi``; the frequency ranges
        within (0, 1e6] rad/s, ``b0_range`` as factors of the plant's b0 (the high-frequency gain; the start
        design's b0 for an frd plant), the resulting b0 within the limit ``"b0"`` of
        :data:`eadrc.design.limits.LIMITS`.
    n_grid : int
        Frequency-grid points (log spaced), an integer in [50, 10000].
    ipopt_max_iter : int
        IPOPT's iteration limit per solve, an integer in [1, 100000] (300).
    ipopt_tol, ipopt_acceptable_tol : float
        IPOPT's convergence and acceptable tolerances, in (0, 1] (1e-8, 1e-6).
    """

    ts: float | None = _key(None, "tune", flag="--ts", limit="ts", help="sampling time [s]: verify on the sampled "
                                                                        "loop")
    free: tuple[str, ...] = _key(("wo", "wr"), "tune", flag="--free",
                                 help="free parameters, comma list of wo,wr,wc,b0 (default wo,wr; wo for gpio)")
    wo_range: tuple[float, float] = _key(None, "tune", plant=True, help="[lo, hi] of wo [rad/s]")
    wr_range: tuple[float, float] = _key(None, "tune", plant=True, help="[lo, hi] of wr [rad/s]")
    wc_range: tuple[float, float] = _key(None, "tune", plant=True, help="[lo, hi] of wc [rad/s]")
    b0_range: tuple[float, float] = _key(None, "tune", plant=True, help="[lo, hi] of b0, factors of the plant's b0")
    n_grid: int = _key(300, "tune", limit="n_grid", help="frequency-grid points (log spaced)")
    ipopt_max_iter: int = _key(300, None, limit="ipopt_iterations", help="IPOPT's iteration limit per solve")
    ipopt_tol: float = _key(1e-8, None, limit="ipopt_tol", help="IPOPT's convergence tolerance")
    ipopt_acceptable_tol: float = _key(1e-6, None, limit="ipopt_tol", help="IPOPT's acceptable tolerance")

    def __post_init__(self) -> None:
        self._check_solver()

    def _check_solver(self) -> None:
        self._check_limits(SolverOptions)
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

    def ipopt_options(self) -> dict[str, object]:
        """The options of :func:`casadi.nlpsol` that these fields set (``ipopt.max_iter``, ``ipopt.tol``,
        ``ipopt.acceptable_tol``)."""
        return {"ipopt.max_iter": self.ipopt_max_iter, "ipopt.tol": self.ipopt_tol,
                "ipopt.acceptable_tol": self.ipopt_acceptable_tol}


@dataclass(frozen=True)
class TuneSpec(ConstraintBounds, ObjectiveOptions, SolverOptions):
    """What the tuner must meet and what it optimises: :class:`ConstraintBounds`, :class:`ObjectiveOptions` and
    :class:`SolverOptions` in one frozen object (their fields, flat: ``TuneSpec(ts=1e-3, min_decay=0.5)``).

    Every constraint field (:data:`CONSTRAINT_FIELDS`) accepts ``None``, which switches the constraint it belongs
    to off: it is then neither in the NLP nor in the verification (``TuneResult.constraints`` has no entry for it).
    Nominal closed-loop stability is always imposed and verified (with ``min_decay=None`` as a decay margin of 0).

    The fields :data:`PLANT_FIELDS` default to :data:`FROM_PLANT`: :func:`~.resolve.resolve_spec` fills them for a
    plant and a start design, from the plant's own tuner defaults (``plant.defaults.tune_value(key)``; the ECP
    205a's ``wo_range = (20, 1000)``, ``wr_range = (5, 40)``, ``wc_range = (2, 30)`` rad/s, ``w_ref = 2π·2.44``
    rad/s, ``w_d = 5`` rad/s, ``noise_corner = 100`` rad/s, ``max_noise_rms = 0.05`` N m, ``max_noise_gain_db =
    50`` dB, ``min_decay = 0.2`` 1/s), else by the rules of :data:`~.resolve.RULES`, which follow the plant and
    the start design. :func:`~.solve.tune` resolves its spec against its start design; its result holds the
    resolved spec.

    Parameters are those of the three parts (see each); every field is a keyword.

    Raises
    ------
    InputError
        One line naming the field and its allowed range or form (a ValueError).
    """

    def __post_init__(self) -> None:
        self._check_limits(ConstraintBounds)
        self._check_objective()
        self._check_solver()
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

    def require_resolved(self, what: str) -> None:
        """Raise :class:`InputError` naming ``what`` unless :attr:`is_resolved`."""
        if not self.is_resolved:
            left = [f for f in PLANT_FIELDS if not self._known(f)]
            raise InputError(f"{what} needs the fields that follow the plant ({', '.join(left)}): use "
                             "resolve_spec(spec, plant, start_design) first")

    def wo_ts_limit(self) -> float:
        """The bound on ω_o·Ts: ``max_wo_ts``, or the discrete design's validity limit when it is None."""
        if self.max_wo_ts is not None:
            return self.max_wo_ts
        from ...design.discrete import ZOH_MAX_WO_TS

        return ZOH_MAX_WO_TS

    def replace(self, **changes) -> TuneSpec:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def band(self, plant: PlantBase | None = None) -> tuple[float, float]:
        """The frequency band of the grids [rad/s]: from 0.1·min(ω_lf/10, ω_d) to the Nyquist frequency (the
        continuous loop: ``10·wo_range[1]``, 1e4 for the ECP 205a); for an frd ``plant`` within its measured
        band."""
        self.require_resolved("TuneSpec.grid")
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
        import numpy as np

        lo, hi = self.band(plant)
        return np.logspace(math.log10(lo), math.log10(hi), int(self.n_grid))


def _parameters(part: type) -> str:
    """The entries of the ``Parameters`` section of ``part``'s docstring."""
    return part.__doc__.split("----------\n", 1)[1].rstrip() + "\n"


if TuneSpec.__doc__:  # None under python -OO
    TuneSpec.__doc__ = TuneSpec.__doc__.replace(
        "    Parameters are those of the three parts (see each); every field is a keyword.\n",
        "    Parameters\n    ----------\n"
        + "".join(map(_parameters, (ConstraintBounds, SolverOptions, ObjectiveOptions))))


def keys(part: type = TuneSpec) -> dict[str, Key]:
    """Each field of ``part`` (a part class or :class:`TuneSpec`) and its :class:`Key`, in declaration order."""
    return {f.name: f.metadata["key"] for f in dataclasses.fields(part)}


PARTS = (ConstraintBounds, SolverOptions, ObjectiveOptions)
"""The parts of :class:`TuneSpec`, in the order the command line and the README list their keys."""
CONSTRAINT_FIELDS = tuple(keys(ConstraintBounds))
"""The constraint fields of :class:`TuneSpec`; ``None`` switches the constraint they belong to off."""
OBJECTIVE_FIELDS = tuple(keys(ObjectiveOptions))
"""The objective's fields of :class:`TuneSpec` (:mod:`.objectives`)."""
SOLVER_FIELDS = tuple(keys(SolverOptions))
"""The solver options of :class:`TuneSpec`: the loop's sampling time, the free parameters, their ranges, the grid,
IPOPT's options."""
PLANT_FIELDS = tuple(k for k, v in keys().items() if v.follows_plant)
"""The :class:`TuneSpec` fields whose default follows the plant (:func:`~.resolve.resolve_spec`)."""


def spec_units(plant: PlantBase) -> dict[str, str]:
    """The unit of each constraint field with a limit of the tuner's own for ``plant`` (``"1"``: dimensionless).

    Examples
    --------
    >>> from eadrc.design.plants import TfPlant
    >>> u = spec_units(TfPlant(num=(1.0,), den=(1.0, 1.0, 0.0), input_unit="V", output_unit="rad/s"))
    >>> u["noise_std"], u["max_noise_rms"], u["max_noise_gain_db"]
    ('rad/s', 'V', 'dB re 1 V per rad/s')
    """
    units = PlantUnits.of(plant)
    return {name: units.render(_TEMPLATES.get(LIMITS[key.limit].unit, LIMITS[key.limit].unit)) or "1"
            for name, key in keys(ConstraintBounds).items() if key.limit != "frequency"}


def check_spec_values(values: Mapping[str, object], plant: PlantBase) -> None:
    """Range-check the constraint fields among ``values`` (the keyword arguments of a :class:`TuneSpec`) as
    :class:`TuneSpec` does, with ``plant``'s units in the message instead of words.

    Raises
    ------
    InputError
        A value out of its range, e.g. ``noise_std must be in (0, 1000] rad/s, got -1.0`` for a speed output.
    """
    units = spec_units(plant)
    for name, key in keys(ConstraintBounds).items():
        v = values.get(name)
        if key.limit is not None and key.limit != "frequency" and v is not None and v is not FROM_PLANT:
            check(key.limit, python_scalar(v), name, unit="" if units[name] == "1" else units[name])


def _default_text(name: str, key: Key) -> str:
    if key.follows_plant:
        return "the plant's"
    v = next(f.default for f in dataclasses.fields(TuneSpec) if f.name == name)
    if isinstance(v, tuple):
        return ", ".join(map(str, v))
    return "off" if v is None else f"{v:g}" if isinstance(v, float) else str(v)


def markdown_table(extra: Mapping[str, tuple[Key, str]] | None = None) -> str:
    """The tuner's TOML keys and flags as a Markdown table: the constraints, the solver options, the objective,
    then ``extra`` (more keys and their defaults' text, e.g. the command line's job settings)."""
    rows = ["| key | flag | allowed | default | what it is |", "|---|---|---|---|---|"]
    items = [(n, k, _default_text(n, k)) for part in PARTS for n, k in keys(part).items()]
    items += [(n, k, d) for n, (k, d) in (extra or {}).items()]
    for name, key, default in items:
        if key.section is None:
            continue
        allowed = LIMITS[key.limit].describe().removeprefix("in ") if key.limit else (
            "[lo, hi], 0 < lo < hi" if name.endswith("_range") else
            "names among " + ", ".join(FREE_NAMES) if name == "free" else " \\| ".join(OBJECTIVES))
        flag = f"`{key.flag}`" if key.flag else ""
        what = key.help.replace("|", "\\|")
        rows.append(f"| `{key.section}.{name}` | {flag} | {allowed} | {default} | {what} |")
    return "\n".join(rows)
