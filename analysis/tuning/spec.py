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
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...design import PAPER_WR, InputError
from ...design._validate import choice
from ...design.discrete import ZOH_MAX_WO_TS
from ...design.limits import LIMITS, check

if TYPE_CHECKING:
    from ...design import Design

__all__ = ["TuneSpec", "InfeasibleSpec", "VerificationError", "FREE_NAMES", "OBJECTIVES", "SPEC_LIMITS",
           "CONSTRAINT_FIELDS", "OBJECTIVE_FIELDS", "SOLVER_FIELDS", "python_scalar"]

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
    """The optimiser's result violates a constraint when rechecked (a bug, never a result)."""


def python_scalar(v: object) -> object:
    """A numpy scalar as the Python number it holds (the limits table takes Python numbers), else ``v``."""
    return v.item() if isinstance(v, np.generic) else v


def _is_number(v: object) -> bool:
    """An int or float (numpy scalars included), not a bool."""
    v = python_scalar(v)
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _in_range(name: str, v: object, lo: float, hi: float, unit: str, open_lo: bool = False,
              open_hi: bool = False) -> float | None:
    """``v`` as a float if it lies in the interval ``lo … hi`` (None passes), else a one-line InputError naming
    ``name`` and the interval (so a huge finite value is refused here, never an OverflowError later).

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
    "noise_std": (0.0, 1e3, "rad", True, False),
    "max_noise_rms": (0.0, 1e9, "N m", True, False),
    "max_noise_gain_db": (-200.0, 200.0, "dB", False, False),
    "min_decay": (0.0, 1e6, "1/s", True, False),
    "max_wo_ts": (0.0, 3.0, "", True, False),
}
"""Allowed ranges of the tuner's own constraint fields: ``(lo, hi, unit, lo excluded, hi excluded)`` (the
frequencies, ``ts``, ``n_grid`` and ``n_starts`` use :data:`eadrc.design.limits.LIMITS`)."""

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
        Sensor-noise std [rad] in (0, 1000] (white, sampled at ``ts`` or 1 ms); with ``max_noise_rms`` a
        control-noise RMS bound. None (the default): no ``noise_rms`` constraint.
    max_noise_rms : float or None
        Control-noise RMS bound [N m] in (0, 1e9], used when ``noise_std`` is given; None: no ``noise_rms``
        constraint.
    max_noise_gain_db : float or None
        Bound on ``20 log10 |Gn(jω)|`` [dB re 1 N m/rad] in [−200, 200] for ω >= ``noise_corner``. Default 50 dB.
        None: no ``noise_gain`` constraint.
    noise_corner : float or None
        Noise corner [rad/s] in (0, 1e6]; None: no ``noise_gain`` constraint.
    min_decay : float or None
        Closed-loop pole-decay margin [1/s] in (0, 1e6]; None: no ``decay`` constraint (stability only).
    ts : float or None
        Sampling time [s] in [1e-7, 10]; None tunes the continuous loop. With ``ts``, ``max_wo_ts/ts`` must exceed
        ``wo_range[0]`` (else no ω_o is allowed).
    max_wo_ts : float or None
        Bound on ω_o·Ts (with ``ts``), in (0, 3]. None: no ``wo_ts`` constraint; ω_o·Ts is then bounded only by
        the discrete design's validity limit :data:`eadrc.design.discrete.ZOH_MAX_WO_TS` (a variable bound).
    free : sequence of str
        Free parameters, a subset of ``("wo", "wr", "wc", "b0")`` (``wr`` only for observers with resonances:
        :func:`tune` refuses it for an observer without one); a list or tuple of names, not a single string.
    objective : str
        One of :data:`OBJECTIVES`.
    w_ref, w_d, w_lf : float
        Reference, load-disturbance and low-frequency-band frequencies [rad/s], each in (0, 1e6].
    wo_range, wr_range, wc_range, b0_range : tuple of float
        Bounds ``(lo, hi)`` of the free parameters, two finite numbers with ``0 < lo < hi``; the frequency ranges
        within (0, 1e6] rad/s, ``b0_range`` as factors of the nominal 1/J1 (the resulting b0 within the limit
        ``"b0"`` of :data:`eadrc.design.limits.LIMITS`).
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
    max_noise_rms: float | None = 0.05
    max_noise_gain_db: float | None = 50.0
    noise_corner: float | None = 100.0
    min_decay: float | None = 0.2
    ts: float | None = None
    max_wo_ts: float | None = 0.6
    free: tuple[str, ...] = ("wo", "wr")
    objective: str = "rejection"
    w_ref: float = PAPER_WR
    w_d: float = 5.0
    w_lf: float = 1.0
    wo_range: tuple[float, float] = (20.0, 1000.0)
    wr_range: tuple[float, float] = (5.0, 40.0)
    wc_range: tuple[float, float] = (2.0, 30.0)
    b0_range: tuple[float, float] = (0.5, 2.0)
    n_grid: int = 300

    def __post_init__(self) -> None:
        self._check_constraints()
        self._check_objective()
        self._check_solver()

    def _set(self, name: str, value: object) -> None:
        object.__setattr__(self, name, value)

    def _check_constraints(self) -> None:
        for name, (lo, hi, unit, open_lo, open_hi) in SPEC_LIMITS.items():
            self._set(name, _in_range(name, getattr(self, name), lo, hi, unit, open_lo, open_hi))
        if self.noise_corner is not None:
            self._set("noise_corner", float(check("frequency", python_scalar(self.noise_corner), "noise_corner")))

    def _check_objective(self) -> None:
        for name in ("w_ref", "w_d", "w_lf"):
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
            self._set(name, _range(name, getattr(self, name)))
        self._set("n_grid", check("n_grid", python_scalar(self.n_grid), "n_grid"))
        if self.ts is not None:
            m = self.wo_ts_limit()
            if not m / self.ts > self.wo_range[0]:
                what = "max_wo_ts" if self.max_wo_ts is not None else "ZOH_MAX_WO_TS"
                raise InputError(f"ts={self.ts:g} s allows wo <= {what}/ts = {m / self.ts:.4g} rad/s, "
                                 f"not above wo_range[0] = {self.wo_range[0]:g} rad/s: ts must be < "
                                 f"{what}/wo_range[0] = {m / self.wo_range[0]:.4g} s")

    def constraints(self) -> tuple:
        """The constraint objects this spec imposes, in report order (:data:`~.constraints.CONSTRAINTS`)."""
        from .constraints import CONSTRAINTS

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

    def grid(self) -> np.ndarray:
        """The frequency grid [rad/s]: log spaced from 0.1·min(ω_lf, ω_d) to the Nyquist frequency (or 1e4)."""
        hi = math.pi / self.ts if self.ts else 1e4
        lo = 0.1 * min(self.w_lf / 10, self.w_d)
        return np.logspace(math.log10(lo), math.log10(hi), int(self.n_grid))


