"""Computation behind the interactive tuning view (notebook 09): one design's loop, sensitivities, margins, Exp1.

:func:`evaluate` takes the four tuning knobs of the paper (ω_c, ω_o, ω̂_r, b_0) and returns everything the view
shows, computed by the public functions of the analysis stage: the margins of the continuous and of the
sampled loop (:func:`~eadrc.analysis.frequency.margins`), the closed-loop maps on a frequency grid
(:func:`~eadrc.analysis.frequency.closed_loop_maps`) and a short Exp1 run
(:func:`~eadrc.analysis.time.experiments.run_experiment`). No figure is drawn here (the notebook's presentation
module :mod:`eadrc.widgets` does that).

Examples
--------
>>> v = evaluate(8.0, 150.0, simulate=False)
>>> v.margins.stable, v.rows[0].quantity
(True, 'stable')
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..design import Design, as_design
from .frequency import ClosedLoopMaps, MarginResult, closed_loop_maps, margins
from .time.experiments import ExperimentResult, run_experiment

__all__ = ["DEFAULT_OMEGA", "EXP1_KEYS", "MarginRow", "TuningView", "evaluate", "margin_rows", "rows_markdown"]

DEFAULT_OMEGA = np.geomspace(0.1, 3e3, 1500)
"""Frequency grid [rad/s] of the view's |S| and |Gc·S| (continuous loop)."""

EXP1_KEYS = ("rms_error", "max_error", "rms_error_ss", "control_rms", "control_noise_rms")
"""Exp1 metrics the view lists (keys of ``Metrics.to_dict``)."""


@dataclass(frozen=True)
class MarginRow:
    """One line of the margins table: the quantity, its unit, the value on the continuous and the sampled loop."""

    quantity: str
    unit: str
    continuous: float | bool | None
    sampled: float | bool | None


@dataclass(frozen=True, eq=False)
class TuningView:
    """Everything the interactive view shows for one design.

    Attributes
    ----------
    design : Design
        The design the knobs define.
    ts : float
        Sampling time [s] of the sampled loop and of the Exp1 run.
    margins, margins_sampled : MarginResult
        ``margins(design)`` and ``margins(design, ts=ts)``.
    maps : ClosedLoopMaps
        ``closed_loop_maps(design, omega)`` of the continuous loop (S = Ge, Gc·S = Gn).
    rows : tuple of MarginRow
        :func:`margin_rows` of the two margin results.
    exp1 : ExperimentResult or None
        The Exp1 run (None with ``simulate=False``).
    """

    design: Design
    ts: float
    margins: MarginResult
    margins_sampled: MarginResult
    maps: ClosedLoopMaps
    rows: tuple[MarginRow, ...]
    exp1: ExperimentResult | None

    @property
    def exp1_metrics(self) -> dict[str, float]:
        """The :data:`EXP1_KEYS` metrics of the Exp1 run (empty without a run)."""
        if self.exp1 is None:
            return {}
        m = self.exp1.runs[0].result.metrics.to_dict()
        return {k: float(m[k]) for k in EXP1_KEYS}


def margin_rows(cont: MarginResult, sampled: MarginResult) -> tuple[MarginRow, ...]:
    """The margins table: stability, ±GM, PM, ω_gc, disk margin (and its guaranteed gain/phase), delay margin."""

    def both(f):
        return f(cont), f(sampled)

    def field(name, scale=1.0):
        return lambda r: None if getattr(r, name) is None else float(getattr(r, name)) * scale

    def disk_gain(i):
        return lambda r: None if r.disk_gain_interval_db is None else float(r.disk_gain_interval_db[i])

    spec = [
        ("stable", "", lambda r: bool(r.stable)),
        ("+GM", "dB", field("gm_upper_db")),
        ("−GM", "dB", field("gm_lower_db")),
        ("PM", "deg", field("pm_deg")),
        ("ω_gc", "rad/s", field("w_gc")),
        ("disk margin α", "", field("disk_margin")),
        ("disk gain low", "dB", disk_gain(0)),
        ("disk gain high", "dB", disk_gain(1)),
        ("disk phase ±", "deg", field("disk_phase_deg")),
        ("delay margin", "ms", field("delay_margin_s", 1e3)),
    ]
    return tuple(MarginRow(q, u, *both(f)) for q, u, f in spec)


def _cell(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "**no**"
    if not math.isfinite(v):
        return "∞" if v > 0 else "−∞"
    return f"{v:.4g}"


def rows_markdown(rows: tuple[MarginRow, ...], ts: float) -> str:
    """The margins table as a Markdown table (values to 4 significant digits)."""
    lines = [f"| quantity | unit | continuous | sampled, Ts = {ts * 1e3:g} ms |", "|---|---|---:|---:|"]
    lines += [f"| {r.quantity} | {r.unit} | {_cell(r.continuous)} | {_cell(r.sampled)} |" for r in rows]
    return "\n".join(lines)


def evaluate(wc: float | None = None, wo: float | None = None, wr: float | None = None, b0: float | None = None, *,
             observer: str = "reso", ts: float = 1e-3, duration: float = 5.0, seed: int = 0, omega=None,
             simulate: bool = True, plant=None) -> TuningView:
    """The view of the design (``observer``, ω_c, ω_o, ω̂_r, b_0): margins, closed-loop maps, a short Exp1 run.

    Parameters
    ----------
    wc, wo, wr : float, optional
        Controller and observer bandwidths, resonant frequency of the observer [rad/s] (``wr`` ignored by GPIO);
        None: the plant's defaults (the ECP 205a: 8, 150, 2π·2.44), required for a plant without them.
    b0 : float, optional
        Input-gain estimate (default: the plant's high-frequency gain, 1/J1 of a collocated chain).
    plant : PlantBase, optional
        The plant (default the ECP 205a; Exp1 then runs on its physical model, another plant as described).
    observer : {"reso", "gpio"}
    ts : float
        Sampling time [s] of the sampled loop's margins and of the Exp1 run.
    duration : float
        Length [s] of the Exp1 run (physical plant, noise ``seed``).
    omega : array_like, optional
        Frequencies [rad/s] of the closed-loop maps (default :data:`DEFAULT_OMEGA`).
    simulate : bool
        Run Exp1 (False: ``exp1`` is None).
    """
    kw = {} if plant is None else {"plant": plant}
    design = as_design(observer, wc=wc, wo=wo, wr=None if wr is None else (wr,), b0=b0, **kw)
    omega = DEFAULT_OMEGA if omega is None else np.asarray(omega, dtype=float)
    cont, samp = margins(design), margins(design, ts=ts)
    exp1 = None
    if simulate:
        from .tuning.result import exp1_plant

        exp1 = run_experiment("exp1", observer=observer, wc=design.wc, wo=design.wo,
                              wr=design.wr[0] if design.wr else None, b0=design.b0, duration=duration, seed=seed,
                              ts=ts, plant=exp1_plant(design.plant))
    return TuningView(design=design, ts=ts, margins=cont, margins_sampled=samp,
                      maps=closed_loop_maps(design, omega), rows=margin_rows(cont, samp), exp1=exp1)
