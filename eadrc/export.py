"""The edge of the command line: the JSON documents it prints or writes, their ``units``, and MATLAB ``.mat`` files.

Every JSON document of a command carries a ``units`` object: field path → unit. A path names a field of the
document (``design.wc``), ``[]`` an item of a list (``crossings[].value``); the margins document keys its units
by the fields of one row (every row has the same fields). ``"1"`` is a dimensionless number; JSON ``null`` for a
command limit means unlimited. The unit tables below are templates in the plant's units (``{y}`` the output's,
``{u}`` the input's, ``{b0}``, ``{F}``, …: :meth:`eadrc.design.units.PlantUnits.render`), which :func:`with_plant`
fills in for the document's plant.

The discrete controller (:func:`discrete_document`) is exported with the arrays that the step definition
(:func:`eadrc.design.step`) runs on, so that a MATLAB or C user can reproduce the Python step::

    nu   = e - xbar(1)                    innovation
    xhat = xbar + Lc*nu                   correction
    u    = min(max(kx*e + Kw*xhat, u_min), u_max)
    xbar = Ad*xhat + Bd*u + Lp*nu         prediction with the applied command

:func:`write_mat` writes the same arrays with :func:`scipy.io.savemat` (column vectors ``Bd``, ``Lc``, ``Lp``,
``L``; row vectors ``Kw``, ``k``; ``Inf`` for an unlimited command; the units as the struct ``units``, in the
plant's units as in the JSON: :func:`discrete_units`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from eadrc.design.units import PlantUnits

if TYPE_CHECKING:
    from eadrc.design import DiscreteDesign

__all__ = ["MARGINS_UNITS", "METRIC_UNITS", "EXP1_METRICS", "SIMULATE_UNITS", "DESIGN_UNITS", "DISCRETE_UNITS",
           "TUNE_UNITS", "LMI_UNITS", "DERIVE_UNITS", "crossing_unit", "margins_document", "simulate_document",
           "discrete_document", "tune_document", "lmi_document", "derive_document", "mat_arrays", "write_mat",
           "MAT_KEYS", "units_for", "with_plant", "ADAPTIVE_UNITS", "EXP5_UNITS", "FROZEN_MARGINS_UNITS",
           "exp5_document", "frozen_margins_document", "discrete_units"]

DESIGN_UNITS: dict[str, str] = {"wc": "rad/s", "wo": "rad/s", "wr": "rad/s", "b0": "{b0}", "ts": "s"}
"""A design's fields (``ts`` null: continuous)."""

MARGINS_UNITS: dict[str, str] = {
    "wc": "rad/s", "wo": "rad/s", "wr": "rad/s",
    "gm_upper_db": "dB", "gm_lower_db": "dB", "pm_deg": "deg", "w_gc": "rad/s",
    "disk_margin": "1", "delay_margin_s": "s", "gain_interval_db": "dB",
    "crossings[].omega": "rad/s",
    "crossings[].value": "dB (gain margin) or deg (phase margin), see crossings[].kind and crossings[].unit",
    "ts": "s",
    "unstable_poles": "[re, im] in rad/s (s-plane), or 1 (z-plane) when ts is set",
    "unstable_count": "1 (count of closed-loop poles outside the stability region, by the Nyquist count)",
}
"""One row of ``eadrc margins --json`` (also the ``margins`` of a tuning document)."""

METRIC_UNITS: dict[str, str] = {
    "rms_error": "{y}", "max_error": "{y}", "rms_error_ss": "{y}", "max_error_ss": "{y}", "iae": "{y} s",
    "ise": "{y2} s", "control_rms": "{u}", "control_noise_rms": "{u}", "energy": "{u2} s",
    "est_error_rms": "{y}", "disturbance_error_rms": "{F}", "saturated_fraction": "1",
}
"""The metrics of one simulated run (:class:`eadrc.analysis.time.simulation.Metrics`)."""

EXP1_METRICS = ("rms_error_ss", "max_error_ss", "ise", "control_rms", "control_noise_rms")
"""The Exp1 metrics of a tuning document (:data:`eadrc.analysis.tuning.EXP1_KEYS`, which a test checks)."""

SIMULATE_UNITS: dict[str, str] = {
    "runs[].wc": "rad/s", "runs[].wo": "rad/s", "runs[].wr": "rad/s", "runs[].b0": "{b0}",
    **{f"runs[].metrics.{k}": u for k, u in METRIC_UNITS.items()},
}
"""``eadrc simulate --json``."""

ADAPTIVE_UNITS: dict[str, str] = {
    "wr_min": "rad/s", "wr_max": "rad/s", "rate": "rad/s^2", "freeze_amplitude": "{F}",
    "update_period": "samples", "gain": "1/s",
}
"""The ``[adaptive]`` settings of the frequency-adaptive RESO (:class:`eadrc.design.adaptive.AdaptiveSettings`;
``freeze_amplitude`` in the unit of the disturbance estimate F̂)."""

EXP5_UNITS: dict[str, str] = {
    "design.wc": "rad/s", "design.wo": "rad/s", "design.wr0": "rad/s (start value of the estimate)", "design.ts": "s",
    **{f"{part}[].{k}": u for part in ("runs", "drift") for k, u in (
        ("wr_final", "rad/s (estimate at the end of the run; adaptive run only)"),
        ("wr_settle_s", "s (after the switch or the end of the drift until the estimate stays within 2 % of the "
                        "final frequency; null: never)"),
        ("wr_settled_at_s", "s (time from which on the estimate stays within 2 % of the reference frequency f(t), "
                            "over the whole run; null: never)"))},
    **{f"{part}[].metrics.{k}": u for part in ("runs", "drift") for k, u in METRIC_UNITS.items()},
    **{f"adaptive.{k}": u for k, u in ADAPTIVE_UNITS.items()},
}
"""``eadrc simulate --experiment exp5 --json`` (:meth:`eadrc.analysis.time.adaptive.Exp5Result.to_dict`)."""

FROZEN_MARGINS_UNITS: dict[str, str] = {
    "wr": "rad/s", "radius": "1 (largest closed-loop |z|)", "pm_deg": "deg", "gm_upper_db": "dB",
    "gm_lower_db": "dB", "disk_margin": "1", "delay_margin_s": "s", "w_gc": "rad/s",
}
"""The frozen-ω_r margins over [wr_min, wr_max] (:meth:`eadrc.analysis.time.adaptive.FrozenMargins.to_dict`: one list
per field, one entry per grid point; null where a margin does not exist)."""

DISCRETE_UNITS: dict[str, str] = {
    "ts": "s",
    "u_min": "{u} (null: unlimited)", "u_max": "{u} (null: unlimited)", "e_max": "{y}",
    "kx": "{gain}",
    "Ad": "unit of states[i] / unit of states[j] (transition over one sample)",
    "Bd": "unit of states[i] / ({input})",
    "Lc": "unit of states[i] / {y}",
    "Lp": "unit of states[i] / {y}",
    "Kw": "{u} / unit of states[i]",
    "L": "unit of states[i] / ({y} s) (continuous observer gains: all poles at -wo)",
    "k": "1/s^(n-i) for i = 0..n-1 (controller gains, k[0] = wc^n)",
    "states": "{states}",
    "wc": "rad/s", "wo": "rad/s", "wr": "rad/s", "b0": "{b0}",
}
"""The discrete controller (:func:`discrete_document`)."""

MAT_KEYS = ("Ad", "Bd", "Lc", "Lp", "Kw", "kx", "u_min", "u_max", "e_max", "ts", "L", "k", "wc", "wo", "wr", "b0")
"""The numeric arrays of a discrete controller, as named in the JSON ``discrete`` object and in a ``.mat`` file."""


def _prefixed(prefix: str, units: Mapping[str, str]) -> dict[str, str]:
    return {f"{prefix}.{k}": u for k, u in units.items()}


def _tune_units() -> dict[str, str]:
    part = {
        **_prefixed("design", DESIGN_UNITS),
        **_prefixed("margins", MARGINS_UNITS),
        "objective": "1 (sum of terms, each relative to the baseline's: the baseline scores one per term)",
        "objective_terms": "1 (relative to the baseline's)",
        "constraints[].bound": "see constraints[].unit", "constraints[].value": "see constraints[].unit",
        **_prefixed("exp1", {k: METRIC_UNITS[k] for k in EXP1_METRICS}),
    }
    out = dict(part)
    out.update(_prefixed("baseline", {k: v for k, v in part.items() if k != "objective_terms"}))
    out.update({"solve_time_s": "s", "starts": "1 (count)"})
    out.update(_prefixed("verdict", {"objective": out["objective"], "start_objective": out["objective"],
                                     "ratio": "1 (objective over the start design's)"}))
    out.update(_prefixed("discrete", DISCRETE_UNITS))
    return out


TUNE_UNITS: dict[str, str] = _tune_units()
"""``eadrc tune --json`` and ``build/demo/tune.json``."""

LMI_UNITS: dict[str, str] = {
    "gains": "unit of state i / (rad s) (observer gains L, state order)",
    "poles": "[re, im] in rad/s (eigenvalues of A - L C)",
    "comparison[].hinf_noise_to_f": "({F})/{y_div} (H-inf norm sensor noise -> F - F_hat)",
    "comparison[].noise_rms": "{u} (control noise for 1e-4 {y} white sensor noise)",
    "comparison[].noise_gain_db": "dB re 1 {gain}",
    "comparison[].s_ref": "1 (mean |S|^2 near w_ref)",
    "comparison[].disk_margin": "1",
}
"""``build/demo/lmi.json``."""

DERIVE_UNITS: dict[str, str] = {
    "A": "symbolic (s-domain error model)", "gains": "symbolic, in the symbols omega_o, omega_r, ...",
    "symbols": "omega_* in rad/s",
    **_prefixed("discrete", DISCRETE_UNITS),
}
"""``eadrc derive --format json``."""


def units_for(units: Mapping[str, str], plant, n: int = 2) -> dict[str, str]:
    """The unit templates ``units`` (:meth:`~eadrc.design.units.PlantUnits.render`) in the units of ``plant`` with an
    observer of plant order ``n`` (``plant`` None: the plants' default units, ``N m`` and ``rad``).

    Examples
    --------
    >>> from eadrc.design.plants import TfPlant
    >>> p = TfPlant(num=(1.0,), den=(1.0, 2.0, 3.0, 0.0), input_unit="V", output_unit="rad")
    >>> units_for({"b0": "{b0}", "control_rms": "{u}", "iae": "{y} s", "wc": "rad/s"}, p, 3)
    {'b0': 'rad/(s^3 V)', 'control_rms': 'V', 'iae': 'rad s', 'wc': 'rad/s'}
    """
    return PlantUnits.of(plant, n).render_all(units)


def with_plant(doc: Mapping, plant, n: int = 2) -> dict:
    """``doc`` with the ``plant`` table (:meth:`~eadrc.design.plants.Chain.table`; None without a plant) added and its
    ``units`` in the plant's units (:func:`units_for`); every command's JSON document goes through it."""
    out = dict(doc)
    out["plant"] = None if plant is None else plant.table()
    if "units" in out:
        out["units"] = units_for(out["units"], plant, n)
    return out


def crossing_unit(kind: str) -> str:
    """The unit of a crossing's ``value``: ``"dB"`` (gain margin) at a phase crossing, ``"deg"`` (phase margin) at a
    gain crossing.

    Examples
    --------
    >>> crossing_unit("phase"), crossing_unit("gain")
    ('dB', 'deg')
    """
    return {"phase": "dB", "gain": "deg"}[kind]


def margins_document(rows: Iterable[Mapping]) -> dict:
    """The document of ``eadrc margins --json``: ``{"rows": [...], "units": MARGINS_UNITS}``.

    Each crossing gets its ``unit`` (``value`` is a gain margin in dB at a phase crossing, a phase margin in deg
    at a gain crossing) and the value under a named key as well: ``gm_db`` or ``pm_deg``.

    Parameters
    ----------
    rows : iterable of mapping
        :meth:`eadrc.analysis.frequency.MarginResult.to_dict` rows.

    Returns
    -------
    dict
    """
    out = []
    for r in rows:
        r = dict(r)
        if r.get("crossings") is not None:
            r["crossings"] = [_crossing(c) for c in r["crossings"]]
        out.append(r)
    return {"rows": out, "units": dict(MARGINS_UNITS)}


def _crossing(c: Mapping) -> dict:
    c = dict(c)
    unit = crossing_unit(c["kind"])
    c["unit"] = unit
    c["gm_db" if unit == "dB" else "pm_deg"] = c["value"]
    return c


def _with_crossing_units(margins_row: Mapping) -> dict:
    return margins_document([margins_row])["rows"][0]


def simulate_document(doc: Mapping) -> dict:
    """``eadrc simulate --json``: :meth:`ExperimentResult.to_dict` with ``units``."""
    return {**doc, "units": dict(SIMULATE_UNITS)}


def exp5_document(doc: Mapping, design: Mapping | None = None, units: PlantUnits | None = None) -> dict:
    """``eadrc simulate --experiment exp5 --json``: :meth:`Exp5Result.to_dict` (and the ``design`` values: wc,
    wo, wr0, ts) with ``units`` (:data:`EXP5_UNITS` in ``units``, the plant's; None: the default units)."""
    out = dict(doc)
    if design is not None:
        out["design"] = dict(design)
    return {**out, "units": (units or PlantUnits()).render_all(EXP5_UNITS)}


def frozen_margins_document(doc: Mapping) -> dict:
    """:meth:`FrozenMargins.to_dict` with the units of :data:`FROZEN_MARGINS_UNITS` (the table's columns)."""
    out = {k: v for k, v in doc.items() if k != "units"}
    return {**out, "units": dict(FROZEN_MARGINS_UNITS)}


def _limit(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def discrete_document(dd: DiscreteDesign) -> dict:
    """The discrete controller as plain data: the arrays of the step, the gains and the design.

    Parameters
    ----------
    dd : DiscreteDesign

    Returns
    -------
    dict
        ``Ad`` (N × N, nested lists), ``Bd``, ``Lc``, ``Lp``, ``Kw`` (N), ``kx``, ``u_min``, ``u_max`` (None when
        unlimited), ``e_max``, ``ts``, ``method``, ``law``, ``states``, ``L`` (continuous observer gains), ``k``
        (controller gains) and the design's ``observer``, ``wc``, ``wo``, ``wr``, ``b0``.
    """
    d = dd.design
    return {
        "observer": d.observer.name, "wc": d.wc, "wo": d.wo, "wr": list(d.wr), "b0": d.b0,
        "ts": dd.ts, "method": dd.method, "law": dd.law,
        "states": list(d.observer.state_names),
        "Ad": np.asarray(dd.Ad, float).tolist(), "Bd": np.asarray(dd.Bd, float).tolist(),
        "Lc": np.asarray(dd.Lc, float).tolist(), "Lp": np.asarray(dd.Lp, float).tolist(),
        "Kw": np.asarray(dd.Kw, float).tolist(), "kx": float(dd.kx),
        "u_min": _limit(dd.u_min), "u_max": _limit(dd.u_max), "e_max": float(dd.e_max),
        "L": np.asarray(d.observer_gains, float).tolist(), "k": np.asarray(d.controller_gains, float).tolist(),
    }


def tune_document(doc: Mapping, dd: DiscreteDesign | None = None) -> dict:
    """The tuning document (:meth:`TuneResult.to_dict`) with units, units per crossing and, with ``dd``, the
    discrete controller under ``discrete``."""
    out = dict(doc)
    out["margins"] = _with_crossing_units(doc["margins"])
    out["baseline"] = {**doc["baseline"], "margins": _with_crossing_units(doc["baseline"]["margins"])}
    if dd is not None:
        out["discrete"] = discrete_document(dd)
    out["units"] = dict(TUNE_UNITS)
    return out


def lmi_document(doc: Mapping, units: PlantUnits | None = None) -> dict:
    """``build/demo/lmi.json`` with units (:data:`LMI_UNITS` in ``units``, the plant's; None: the default units)."""
    return {**doc, "units": (units or PlantUnits()).render_all(LMI_UNITS)}


def derive_document(doc: Mapping, dd: DiscreteDesign | None, which: str) -> dict:
    """``eadrc derive --format json``: the symbolic derivation, the numeric discrete controller of the flags'
    design (``discrete``, None when the structure has no numeric design) and ``discrete_design``, a sentence
    saying which design (or why there is none)."""
    return {**doc, "discrete": None if dd is None else discrete_document(dd), "discrete_design": which,
            "units": dict(DERIVE_UNITS)}


def discrete_units(plant, n: int = 2) -> dict[str, str]:
    """The units of a :func:`discrete_document` on ``plant`` with an observer of plant order ``n``: the JSON
    ``discrete.*`` units (:func:`with_plant`) and the ``.mat`` file's ``units`` (:func:`write_mat`) both come from
    here, through :func:`units_for`.

    Examples
    --------
    >>> from eadrc.design.plants import TfPlant
    >>> p = TfPlant(num=(1.0,), den=(1.0, 2.0, 0.0, 0.0, 0.0), input_unit="V", output_unit="rad/s")
    >>> u = discrete_units(p, 4)
    >>> u["b0"], u["u_max"], u["kx"]
    ('(rad/s)/(s^4 V)', 'V (null: unlimited)', 'V/(rad/s)')
    """
    return units_for(DISCRETE_UNITS, plant, n)


def mat_arrays(discrete: Mapping, units: Mapping[str, str]) -> dict:
    """The ``.mat`` variables of a :func:`discrete_document`: float arrays, column vectors ``Bd``, ``Lc``, ``Lp``,
    ``L``, ``wr``, row vectors ``Kw``, ``k``; ``u_min``/``u_max`` -Inf/Inf when unlimited; ``states``,
    ``observer``, ``method``, ``law`` strings; ``units`` a struct: ``units`` (the plant's, :func:`discrete_units`)
    with the limits' "null: unlimited" said as the ``-Inf``/``Inf`` the file stores."""
    col = ("Bd", "Lc", "Lp", "L", "wr")
    row = ("Kw", "k")
    out: dict = {}
    for key in MAT_KEYS:
        v = discrete[key]
        if key in ("u_min", "u_max") and v is None:
            v = -math.inf if key == "u_min" else math.inf
        a = np.asarray(v, dtype=float)
        if key in col:
            a = a.reshape(-1, 1)
        elif key in row:
            a = a.reshape(1, -1)
        elif key == "Ad":
            a = a.reshape(len(discrete["states"]), -1)
        else:
            a = a.reshape(1, 1)
        out[key] = a
    out["states"] = np.array(list(discrete["states"]), dtype=object)
    for key in ("observer", "method", "law"):
        out[key] = str(discrete[key])
    out["units"] = {k: v.replace("(null: unlimited)", f"({'-' if k == 'u_min' else ''}Inf: unlimited)")
                    for k, v in units.items()}
    return out


def write_mat(path: str | Path, discrete: Mapping, units: Mapping[str, str]) -> None:
    """Write :func:`mat_arrays` of ``discrete`` to ``path`` (:func:`scipy.io.savemat`, MATLAB 5 format).

    Parameters
    ----------
    path : str or Path
        The file (written as given: the command passes the temporary name of :class:`eadrc.cli.Outputs`).
    discrete : mapping
        A :func:`discrete_document`.
    units : mapping
        Its units in the plant's words (:func:`discrete_units`: the same as the JSON document's).
    """
    import scipy.io

    with open(path, "wb") as fh:
        scipy.io.savemat(fh, mat_arrays(discrete, units), do_compression=False, oned_as="column")
