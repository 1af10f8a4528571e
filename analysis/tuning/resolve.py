"""The fields of a :class:`~.spec.TuneSpec` that follow the plant, filled for a plant and a start design.

:func:`resolve_spec` takes each :data:`~.spec.PLANT_FIELDS` value from the spec itself when given, else from the
plant's tuner defaults (``plant.defaults.tune_value(key)``), else by the rule of :data:`RULES`, which follows the
plant and the start design (values ``x`` of the start design; "verified": by the tuner's verification path at
``ts``, :class:`~.verified.VerifiedLoop`):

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

The start design therefore meets the noise-gain and decay bounds of a plant without defaults; the ECP 205a's
50 dB and 0.2 1/s are its plant file's (``[defaults.tune]``), not a rule.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ...design import InputError
from ...design.limits import LIMITS
from .spec import PLANT_FIELDS, TuneSpec, python_scalar
from .verified import VerifiedLoop

if TYPE_CHECKING:
    from ...design import Design
    from ...design.plants import PlantBase

__all__ = ["resolve_spec", "RULES", "RANGE_FACTOR", "B0_FACTORS", "W_D_FRACTION", "W_LF_FRACTION",
           "NOISE_CORNER_FRACTION", "NOISE_RMS_FRACTION", "NOISE_GAIN_HEADROOM_DB", "DECAY_FRACTION"]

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
"""How :func:`resolve_spec` fills each of the :data:`~.spec.PLANT_FIELDS` for a plant whose defaults do not give
it (``plant.defaults.tune_value(key)``)."""

_VERIFIED_RULES = ("max_noise_gain_db", "min_decay")
"""The rules that need the start design's verified loop (:func:`_start_rules`)."""


def resolve_spec(spec: TuneSpec, plant: PlantBase, start: Design) -> TuneSpec:
    """``spec`` with every :data:`~.spec.FROM_PLANT` field filled for ``plant`` and the start design ``start``.

    A field given in ``spec`` stays as it is; else the plant's tuner default (``plant.defaults.tune_value(key)``),
    else the rule of :data:`RULES` (see the module docstring). For an frd plant (no model) ``min_decay`` defaults
    to None, and the constraints and objectives that need a model are refused by name.

    Parameters
    ----------
    spec : TuneSpec
        The specification (fields given or :data:`~.spec.FROM_PLANT`).
    plant : PlantBase
        The plant the loop is closed around.
    start : Design
        The start design (its ω_c, ω_o, ω_r, b_0 set the rules' scale).

    Returns
    -------
    TuneSpec
        A spec with :attr:`~.spec.TuneSpec.is_resolved` true (``spec`` when it already is).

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
    changes = _plant_values(spec, plant, start, tune)
    ruled = [k for k in _VERIFIED_RULES if not spec._known(k) and k not in tune]
    for k in _VERIFIED_RULES:
        changes[k] = getattr(spec, k) if spec._known(k) else tune.get(k)  # a rule's None until below
    changes = {k: python_scalar(v) for k, v in changes.items()}
    for key in ("wo_range", "wr_range", "wc_range", "b0_range"):
        if isinstance(changes[key], list):
            changes[key] = tuple(changes[key])
    out = spec if all(getattr(spec, k) == v for k, v in changes.items()) else spec.replace(**changes)
    if not plant.has_model:
        _refuse_model_needs(out, plant)
    return _start_rules(out, start, ruled) if ruled else out


def _plant_values(spec: TuneSpec, plant: PlantBase, start: Design, tune: dict) -> dict:
    """The plant-following fields that need no verification: given, the plant's default, else the rule."""
    wr0 = start.wr[0] if start.wr else None

    def value(key: str, rule):
        if spec._known(key):
            return getattr(spec, key)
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
    return dict(
        w_ref=w_ref, w_d=w_d, w_lf=value("w_lf", lambda: W_LF_FRACTION * float(w_d)),
        wo_range=value("wo_range", lambda: around(start.wo, "wo_range")),
        wc_range=value("wc_range", lambda: around(start.wc, "wc_range")),
        wr_range=value("wr_range", lambda: around(wr0 if wr0 is not None else float(w_ref), "wr_range")),
        b0_range=value("b0_range", lambda: B0_FACTORS),
        noise_corner=value("noise_corner", lambda: NOISE_CORNER_FRACTION * start.wo),
        max_noise_rms=value("max_noise_rms", lambda: None if plant.input_limit is None
                            else NOISE_RMS_FRACTION * plant.input_limit),
    )


def _start_rules(spec: TuneSpec, start: Design, keys: list[str]) -> TuneSpec:
    """``spec`` (resolved but for ``keys``, which hold None) with ``max_noise_gain_db`` and ``min_decay`` from the
    start design's verified loop (:data:`NOISE_GAIN_HEADROOM_DB`, :data:`DECAY_FRACTION`)."""
    vl = VerifiedLoop(start, spec)
    stable = (vl.decay > 0) if start.plant.has_model else bool(vl.margins.stable)
    changes: dict = {}
    if "min_decay" in keys and start.plant.has_model and stable:
        changes["min_decay"] = min(DECAY_FRACTION * vl.decay, LIMITS["decay"].hi)
    if "max_noise_gain_db" in keys and spec.noise_corner is not None:
        if not stable:
            from .spec import spec_units

            raise InputError(f"max_noise_gain_db must be given ({spec_units(start.plant)['max_noise_gain_db']}), or "
                             "false: the plant has no default and the start design's closed loop is unstable, so its "
                             "noise gain gives no rule")
        peak = vl.noise_gain_db(spec.noise_corner)
        lim = LIMITS["noise_gain_db"]
        changes["max_noise_gain_db"] = (None if not math.isfinite(peak)
                                        else min(max(peak + NOISE_GAIN_HEADROOM_DB, lim.lo), lim.hi))
    return spec.replace(**changes) if changes else spec


def _refuse_model_needs(spec: TuneSpec, plant: PlantBase) -> None:
    """An frd plant: refuse by name what needs a model; the objective's frequencies within the measured band."""
    need = [("min_decay", "the closed-loop pole decay"), ("noise_std", "the control-noise RMS over the Nyquist band")]
    for key, what in need:
        if getattr(spec, key) is not None:
            raise InputError(f"{key} needs a plant model ({what}); plant kind {plant.kind!r} is a measured "
                             f"frequency response: switch it off ({key} = false, or None)")
    if spec.objective == "ise":
        raise InputError(f"objective 'ise' needs a plant model (a time-domain simulation); plant kind "
                         f"{plant.kind!r} is a measured frequency response: use rejection or tracking")
    lo, hi = plant.w[0], plant.w[-1]  # type: ignore[attr-defined]
    bands = {"w_ref": (0.9 * spec.w_ref, 1.1 * spec.w_ref), "w_d": (spec.w_d, spec.w_d)}
    if spec.objective == "rejection":
        bands["w_lf"] = (spec.w_lf / 10, spec.w_lf)
    else:
        bands.pop("w_d")
    for key, (a, b) in bands.items():
        if a < lo * (1 - 1e-12) or b > hi * (1 + 1e-12):
            raise InputError(f"{key} = {getattr(spec, key):g} rad/s: the objective needs the plant's response on "
                             f"[{a:g}, {b:g}] rad/s, outside the measured band [{lo:g}, {hi:g}] rad/s of the frd "
                             "plant")
