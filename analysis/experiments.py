"""The paper's experiments Exp1–Exp4 (§6) as named simulation scenarios.

All runs track the harmonic reference (:func:`~eadrc.analysis.references.harmonic`, 0.5 rad at 2.44 Hz) at
Ts = 1 ms on :data:`~eadrc.analysis.physical.ECP205A_PHYSICAL` (assumed physical effects), for 20 s by
default; the design's plant is the same, so the command limits of the controller match the drive's.

The reference fades in over the first :data:`FADE_IN` seconds (the loop starts at rest).

* ``exp1`` — nominal: the chosen observer at (ω_c, ω_o, ω̂_r);
* ``exp2`` — ω̂_r at 90 / 110 % (RESO only) and b_0 at 75 / 125 % of 1/J1, with the nominal run;
* ``exp3`` — an extra load torque step (:data:`EXP3_LOAD` N·m at a quarter of the run) on the top, middle
  or bottom disc, with the unloaded run;
* ``exp4`` — GPIO and RESO at ω_o scaled by 0.66 / 1 / 1.33 (conservative / moderate / aggressive).

Examples
--------
>>> out = run_experiment("exp1", duration=1.0)
>>> out.runs[0].label
'reso nominal'
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..design import PAPER_WR, Design, DiscreteDesign, Plant, as_design
from ..design._validate import choice, positive
from .physical import ECP205A_PHYSICAL
from .references import harmonic
from .simulation import Load, SimResult, simulate, step_load

__all__ = ["EXPERIMENTS", "EXP3_LOAD", "EXP4_SCALES", "Run", "ExperimentResult", "run_experiment",
           "DEFAULT_DURATION", "FADE_IN"]

FADE_IN = 1.0
"""Fade-in of the harmonic reference [s]."""
DEFAULT_DURATION = 20.0
"""Default run length [s]."""
EXP3_LOAD = 0.2
"""Exp3 load-torque step [N·m] (an assumption: the paper does not give its size)."""
EXP4_SCALES = {"conservative": 0.66, "moderate": 1.0, "aggressive": 4.0 / 3.0}
"""Exp4 observer-bandwidth scales (ω_o = 99 / 150 / 200 rad/s at the nominal 150)."""


@dataclass(frozen=True, eq=False)
class Run:
    """One simulated run of an experiment."""

    label: str
    design: Design
    dd: DiscreteDesign
    result: SimResult
    loads: tuple[Load, ...] = ()

    def to_dict(self) -> dict:
        """Plain data (JSON): the label, the design's observer, ``wc``, ``wo``, ``wr`` (the first resonant
        frequency, None for GPIO), ``b0`` and the run's :meth:`Metrics.to_dict`; no signals."""
        d = self.design
        return {"label": self.label, "observer": d.observer.name, "wc": d.wc, "wo": d.wo,
                "wr": d.wr[0] if d.wr else None, "b0": d.b0, "metrics": self.result.metrics.to_dict()}


@dataclass(frozen=True, eq=False)
class ExperimentResult:
    """The runs of one experiment."""

    name: str
    description: str
    runs: tuple[Run, ...]

    def to_dict(self) -> dict:
        """Plain data (JSON; the document of ``eadrc simulate --json``): ``{"experiment": name, "runs": [...]}``
        with each run's :meth:`Run.to_dict`."""
        return {"experiment": self.name, "runs": [r.to_dict() for r in self.runs]}


@dataclass(frozen=True)
class _Spec:
    label: str
    observer: str
    wc: float
    wo: float
    wr: float | None
    b0: float | None
    loads: tuple[Load, ...] = ()


def _exp1(obs, wc, wo, wr, b0, plant, duration):
    return [_Spec(f"{obs} nominal", obs, wc, wo, wr, b0)]


def _exp2(obs, wc, wo, wr, b0, plant, duration):
    b0n = plant.b if b0 is None else b0
    out = [_Spec(f"{obs} nominal", obs, wc, wo, wr, b0)]
    if obs == "reso":
        out += [_Spec(f"reso wr {int(p * 100)}%", obs, wc, wo, wr * p, b0) for p in (0.9, 1.1)]
    out += [_Spec(f"{obs} b0 {int(p * 100)}%", obs, wc, wo, wr, b0n * p) for p in (0.75, 1.25)]
    return out


def _exp3(obs, wc, wo, wr, b0, plant, duration):
    t_on = duration / 4
    out = [_Spec(f"{obs} no load", obs, wc, wo, wr, b0)]
    for disc, name in ((3, "top"), (2, "middle"), (1, "bottom")):
        out.append(_Spec(f"{obs} load {name}", obs, wc, wo, wr, b0, (step_load(disc, EXP3_LOAD, t_on),)))
    return out


def _exp4(obs, wc, wo, wr, b0, plant, duration):
    return [_Spec(f"{o} {name} (wo={wo * k:.0f})", o, wc, wo * k, wr, b0)
            for o in ("gpio", "reso") for name, k in EXP4_SCALES.items()]


EXPERIMENTS: dict[str, tuple[str, Callable]] = {
    "exp1": ("nominal performance", _exp1),
    "exp2": ("robustness to the choice of wr and b0", _exp2),
    "exp3": ("robustness to a load torque on the top, middle and bottom disc", _exp3),
    "exp4": ("GPIO vs RESO at conservative / moderate / aggressive wo", _exp4),
}
"""Experiment name -> (description, run-list builder)."""


def run_experiment(name: str, observer: str = "reso", wc: float = 8.0, wo: float = 150.0,
                   wr: float | None = None, duration: float | None = None, seed: int = 0, *,
                   b0: float | None = None, plant: Plant | None = None, ts: float = 1e-3, method: str = "zoh",
                   law: str | None = None,
                   progress: Callable[[float], None] | None = None, jit: bool = False) -> ExperimentResult:
    """Run experiment ``name`` (``exp1`` … ``exp4``) and return its runs.

    ``method`` and ``law`` are the discretisation (see the design stage; ``law`` None = its default). ``wr``
    defaults to the paper's 2π·2.44 rad/s (ignored by GPIO), ``b0`` to 1/J1, ``plant`` to :data:`ECP205A_PHYSICAL`,
    ``duration`` to :data:`DEFAULT_DURATION`. Every run uses the same noise ``seed``. ``progress`` is passed to
    :func:`~eadrc.analysis.simulation.simulate` for every run (the fraction of that run done; 1.0 ends a run).
    """
    choice("experiment", name, EXPERIMENTS)
    choice("observer", observer, ("reso", "gpio"))
    plant = ECP205A_PHYSICAL if plant is None else plant
    duration = DEFAULT_DURATION if duration is None else positive("duration", duration)
    wr = PAPER_WR if wr is None else float(wr)
    desc, build = EXPERIMENTS[name]
    specs = build(observer, float(wc), float(wo), wr, b0, plant, duration)
    designs = []
    for sp in specs:  # validate every design before the first (long) run
        d = as_design(sp.observer, wc=sp.wc, wo=sp.wo, wr=(sp.wr,) if sp.observer == "reso" else (), b0=sp.b0,
                      plant=plant)
        dd = d.discretize(ts, method=method, law=law)
        designs.append((d, dd))
    runs = []
    for sp, (d, dd) in zip(specs, designs, strict=True):
        res = simulate(dd, plant, harmonic(fade_in=FADE_IN), duration, seed=seed, loads=sp.loads,
                       progress=progress, jit=jit)
        runs.append(Run(sp.label, d, dd, res, sp.loads))
    return ExperimentResult(name, desc, tuple(runs))
