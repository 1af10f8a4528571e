"""The paper's experiments Exp1–Exp4 (§6) as named simulation scenarios, on any plant with a model.

Every run tracks a harmonic reference (:func:`~eadrc.analysis.time.references.plant_harmonic`) at the sampling time
``ts`` (1 ms by default) on the physical plant (by default :data:`~eadrc.analysis.time.physical.ECP205A_PHYSICAL`,
with its assumed physical effects), for 20 s by default; the designs are made for the same plant, so the
command limits of the controller match the drive's. Nothing of the ECP 205a is assumed for another plant:

* ω_c, ω_o and ω̂_r: given, else the plant's :class:`~eadrc.design.plants.PlantDefaults` (the ECP 205a: 8, 150
  and 2π·2.44 rad/s), else :class:`~eadrc.design.InputError`;
* the reference: amplitude (output unit) and frequency (Hz) given, else the plant's ``reference_amplitude`` and
  ``reference_hz`` (the ECP 205a: 0.5 rad at 2.44 Hz); without a ``reference_hz`` the frequency is the design's
  ω̂_r/2π (the RESO tracks the harmonic it is tuned to); without an amplitude: required;
* the Exp3 load: given, else the plant's ``load`` (the ECP 205a: 0.2 N·m), else required; it steps in at a
  quarter of the run on every disc of a chain in turn, top (disc N) to bottom (disc 1), or on the ``load_discs``
  given; a TF plant gets one input-disturbance step (its input's unit);
* the control-noise corner: max(a tenth of the Nyquist frequency, 0.05/Ts, and 20 × the reference frequency) —
  50 Hz for the ECP 205a at Ts = 1 ms (:data:`~eadrc.analysis.time.simulation.NOISE_CORNER_HZ`, the simulator's
  default).

The reference fades in over the first :data:`FADE_IN` seconds (the loop starts at rest).

* ``exp1`` — nominal: the chosen observer at (ω_c, ω_o, ω̂_r);
* ``exp2`` — ω̂_r at 90 / 110 % (RESO only) and b_0 at 75 / 125 % of the nominal b_0 (the plant's
  high-frequency gain unless given), with the nominal run;
* ``exp3`` — an extra load step at a quarter of the run (see above), with the unloaded run;
* ``exp4`` — GPIO and RESO at ω_o scaled by 0.66 / 1 / 1.33 (conservative / moderate / aggressive).

Examples
--------
>>> out = run_experiment("exp1", duration=1.0)
>>> out.runs[0].label
'reso nominal'
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ...design import Design, DiscreteDesign, InputError, as_design
from ...design._validate import choice, finite, positive
from .physical import ECP205A_PHYSICAL, simulable
from .references import Reference, plant_harmonic
from .simulation import Load, SimResult, simulate, step_load

__all__ = ["EXPERIMENTS", "EXP3_LOAD", "EXP4_SCALES", "Run", "ExperimentResult", "ExperimentSetup",
           "run_experiment", "experiment_setup", "DEFAULT_DURATION", "FADE_IN", "NOISE_CORNER_FACTOR",
           "ExperimentPlan", "plan_experiment"]

FADE_IN = 1.0
"""Fade-in of the harmonic reference [s]."""
DEFAULT_DURATION = 20.0
"""Default run length [s]."""
EXP3_LOAD = 0.2
"""The ECP 205a's Exp3 load-torque step [N·m] (an assumption: the paper does not give its size); its plant file's
``[defaults] load``."""
EXP4_SCALES = {"conservative": 0.66, "moderate": 1.0, "aggressive": 4.0 / 3.0}
"""Exp4 observer-bandwidth scales (ω_o = 99 / 150 / 200 rad/s at the nominal 150)."""
NOISE_CORNER_FACTOR = 20.0
"""The control-noise corner is at least this multiple of the reference frequency (and at least a tenth of the
Nyquist frequency, :data:`NOISE_CORNER_NYQUIST`)."""
NOISE_CORNER_NYQUIST = 0.1
"""The control-noise corner is at least this fraction of the Nyquist frequency 1/(2 Ts) (50 Hz at 1 ms)."""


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
        frequency, None for GPIO), ``b0``, ``loads`` (disc and description of each load) and the run's
        :meth:`Metrics.to_dict`; no signals."""
        d = self.design
        return {"label": self.label, "observer": d.observer.name, "wc": d.wc, "wo": d.wo,
                "wr": d.wr[0] if d.wr else None, "b0": d.b0, "metrics": self.result.metrics.to_dict(),
                "loads": [{"disc": ld.disc, "name": ld.name} for ld in self.loads]}


@dataclass(frozen=True)
class ExperimentSetup:
    """What an experiment runs on besides the designs: the reference, the load and the noise corner.

    Attributes
    ----------
    amplitude : float
        Reference amplitude, in the plant's output unit.
    reference_hz : float
        Reference frequency [Hz].
    load : float or None
        Exp3 load step, in the plant's input unit (None: not needed by this experiment).
    load_discs : tuple of int
        Discs of the Exp3 load steps, one run each (a TF: ``(1,)``, the input disturbance).
    noise_corner_hz : float
        Corner of the control-noise metric [Hz].
    reference : Reference
        The reference itself (with the fade-in).
    """

    amplitude: float
    reference_hz: float
    load: float | None
    load_discs: tuple[int, ...]
    noise_corner_hz: float
    reference: Reference

    def to_dict(self) -> dict:
        """Plain data (JSON): every field but the reference object."""
        return {"amplitude": self.amplitude, "reference_hz": self.reference_hz, "load": self.load,
                "load_discs": list(self.load_discs), "noise_corner_hz": self.noise_corner_hz,
                "fade_in": FADE_IN}


@dataclass(frozen=True, eq=False)
class ExperimentResult:
    """The runs of one experiment."""

    name: str
    description: str
    runs: tuple[Run, ...]
    setup: ExperimentSetup | None = None

    def to_dict(self) -> dict:
        """Plain data (JSON; the document of ``eadrc simulate --json``): ``{"experiment": name, "runs": [...],
        "setup": {...}}`` with each run's :meth:`Run.to_dict` and :meth:`ExperimentSetup.to_dict`."""
        out = {"experiment": self.name, "runs": [r.to_dict() for r in self.runs]}
        if self.setup is not None:
            out["setup"] = self.setup.to_dict()
        return out


@dataclass(frozen=True)
class _Spec:
    label: str
    observer: str
    wc: float
    wo: float
    wr: float | None
    b0: float | None
    loads: tuple[Load, ...] = ()


def _exp1(obs, wc, wo, wr, b0, plant, duration, setup):
    return [_Spec(f"{obs} nominal", obs, wc, wo, wr, b0)]


def _exp2(obs, wc, wo, wr, b0, plant, duration, setup):
    b0n = plant.b if b0 is None else b0
    out = [_Spec(f"{obs} nominal", obs, wc, wo, wr, b0)]
    if obs == "reso":
        out += [_Spec(f"reso wr {int(p * 100)}%", obs, wc, wo, wr * p, b0) for p in (0.9, 1.1)]
    out += [_Spec(f"{obs} b0 {int(p * 100)}%", obs, wc, wo, wr, b0n * p) for p in (0.75, 1.25)]
    return out


def _exp3(obs, wc, wo, wr, b0, plant, duration, setup):
    t_on = duration / 4
    out = [_Spec(f"{obs} no load", obs, wc, wo, wr, b0)]
    for disc in setup.load_discs:
        load = step_load(disc, setup.load, t_on, unit=plant.input_unit)
        if plant.input_disturbance:
            load = dataclasses.replace(load, name=f"{setup.load:g} {plant.input_unit} input-disturbance step at "
                                                  f"{t_on:g} s")
        out.append(_Spec(f"{obs} load {plant.load_name(disc)}", obs, wc, wo, wr, b0, (load,)))
    return out


def _exp4(obs, wc, wo, wr, b0, plant, duration, setup):
    return [_Spec(f"{o} {name} (wo={wo * k:.0f})", o, wc, wo * k, wr, b0)
            for o in ("gpio", "reso") for name, k in EXP4_SCALES.items()]


EXPERIMENTS: dict[str, tuple[str, Callable]] = {
    "exp1": ("nominal performance", _exp1),
    "exp2": ("robustness to the choice of wr and b0", _exp2),
    "exp3": ("robustness to a load step on each disc", _exp3),
    "exp4": ("GPIO vs RESO at conservative / moderate / aggressive wo", _exp4),
}
"""Experiment name -> (description, run-list builder); a tf plant's Exp3 says :data:`EXP3_TF` instead."""

EXP3_TF = "robustness to a step of the input disturbance"
"""Exp3's description on a plant without discs (a tf plant: one load, at its input)."""


def experiment_setup(name: str, plant, wr: float | None = None, *, amplitude: float | None = None,
                     reference_hz: float | None = None, load: float | None = None,
                     load_discs: Sequence[int] | None = None, ts: float = 1e-3) -> ExperimentSetup:
    """The reference, Exp3 load and noise corner of experiment ``name`` on ``plant`` (see the module docstring
    for where each comes from); ``wr`` [rad/s] is the design's resonant frequency (the reference frequency of a
    plant without ``reference_hz``); ``ts`` [s] the sampling time (the noise corner's floor)."""
    choice("experiment", name, EXPERIMENTS)
    ref = plant_harmonic(plant, amplitude, reference_hz, wr=wr, fade_in=FADE_IN)
    amp = plant.defaults.reference_amplitude if amplitude is None else finite("amplitude", amplitude)
    hz = reference_hz if reference_hz is not None else plant.defaults.reference_hz
    hz = positive("reference_hz", hz) if hz is not None else wr / (2.0 * math.pi)
    discs = plant.load_points(load_discs)
    if name == "exp3":
        if load is None:
            load = plant.defaults.load
            if load is None:
                raise InputError(f"load must be given ({plant.input_unit}): the plant has no default Exp3 load")
        load = finite("load", load)
    elif load is not None:
        load = finite("load", load)
    return ExperimentSetup(amplitude=float(amp), reference_hz=float(hz), load=load, load_discs=discs,
                           noise_corner_hz=max(NOISE_CORNER_NYQUIST * 0.5 / positive("ts", ts),
                                               NOISE_CORNER_FACTOR * float(hz)), reference=ref)


@dataclass(frozen=True, eq=False)
class ExperimentPlan:
    """An experiment whose every design is built and discretised, before any run is simulated
    (:func:`plan_experiment`): an invalid design fails here, before the first (long) run.

    Attributes
    ----------
    name, description : str
        The experiment (``exp1`` … ``exp4``) and what it tests.
    setup : ExperimentSetup
        Reference, load and noise corner.
    plant : PlantBase
        The simulated plant.
    duration : float
        Run length [s].
    runs : tuple of (label, Design, DiscreteDesign, loads)
        One entry per run, in order.
    """

    name: str
    description: str
    setup: ExperimentSetup
    plant: object
    duration: float
    runs: tuple[tuple[str, Design, DiscreteDesign, tuple[Load, ...]], ...]

    def run(self, seed: int = 0, *, progress: Callable[[float], None] | None = None,
            jit: bool = False) -> ExperimentResult:
        """Simulate every run with the noise ``seed`` (``progress``, ``jit``: as :func:`run_experiment`)."""
        runs = []
        for label, d, dd, loads in self.runs:
            res = simulate(dd, self.plant, self.setup.reference, self.duration, seed=seed, loads=loads,
                           progress=progress, jit=jit, noise_corner_hz=self.setup.noise_corner_hz)
            runs.append(Run(label, d, dd, res, loads))
        return ExperimentResult(self.name, self.description, tuple(runs), self.setup)


def plan_experiment(name: str, observer: str = "reso", wc: float | None = None, wo: float | None = None,
                    wr: float | None = None, duration: float | None = None, *, b0: float | None = None, plant=None,
                    ts: float = 1e-3, method: str = "zoh", law: str | None = None, amplitude: float | None = None,
                    reference_hz: float | None = None, load: float | None = None,
                    load_discs: Sequence[int] | None = None) -> ExperimentPlan:
    """The validated runs of experiment ``name`` (arguments as :func:`run_experiment`), none simulated yet.

    Raises
    ------
    InputError
        Any argument, or any run's design (e.g. the 110 % ω̂_r of ``exp2`` above the Nyquist frequency).
    """
    choice("experiment", name, EXPERIMENTS)
    choice("observer", observer, ("reso", "gpio"))
    plant = simulable(ECP205A_PHYSICAL if plant is None else plant)
    duration = DEFAULT_DURATION if duration is None else positive("duration", duration)
    known = plant.defaults
    for key, v in (("wc", wc), ("wo", wo)):
        if v is None and getattr(known, key) is None:
            raise InputError(f"{key} must be given (rad/s): the plant has no default {key}")
    wc = float(known.wc if wc is None else wc)
    wo = float(known.wo if wo is None else wo)
    if wr is None and known.wr:
        wr = known.wr[0]
    needs_wr = observer == "reso" or name == "exp4"
    if wr is None and needs_wr:
        raise InputError("wr must be given (rad/s): the plant has no identified resonant frequency (eadrc "
                         "identify estimates one)")
    wr = None if wr is None else float(wr)
    setup = experiment_setup(name, plant, wr, amplitude=amplitude, reference_hz=reference_hz, load=load, ts=ts,
                             load_discs=load_discs)
    desc, build = EXPERIMENTS[name]
    if name == "exp3" and plant.input_disturbance:
        desc = EXP3_TF
    runs = []
    for sp in build(observer, wc, wo, wr, b0, plant, duration, setup):
        d = as_design(sp.observer, wc=sp.wc, wo=sp.wo, wr=(sp.wr,) if sp.observer == "reso" else (), b0=sp.b0,
                      plant=plant)
        runs.append((sp.label, d, d.discretize(ts, method=method, law=law), sp.loads))
    return ExperimentPlan(name, desc, setup, plant, duration, tuple(runs))


def run_experiment(name: str, observer: str = "reso", wc: float | None = None, wo: float | None = None,
                   wr: float | None = None, duration: float | None = None, seed: int = 0, *,
                   b0: float | None = None, plant=None, ts: float = 1e-3, method: str = "zoh",
                   law: str | None = None, amplitude: float | None = None, reference_hz: float | None = None,
                   load: float | None = None, load_discs: Sequence[int] | None = None,
                   progress: Callable[[float], None] | None = None, jit: bool = False) -> ExperimentResult:
    """Run experiment ``name`` (``exp1`` … ``exp4``) on ``plant`` and return its runs.

    ``plant`` defaults to :data:`ECP205A_PHYSICAL` (a chain or a TF; a measured response is refused). ``wc``,
    ``wo`` and ``wr`` (ignored by GPIO) default to the plant's defaults, required otherwise; ``b0`` to the
    plant's high-frequency gain; ``amplitude``, ``reference_hz``, ``load`` and ``load_discs`` as in the module
    docstring; ``duration`` to :data:`DEFAULT_DURATION`. ``method`` and ``law`` are the discretisation (see the
    design stage; ``law`` None = its default). Every run uses the same noise ``seed``. ``progress`` is passed to
    :func:`~eadrc.analysis.time.simulation.simulate` for every run (the fraction of that run done; 1.0 ends a run).
    Every design is validated before the first run (:func:`plan_experiment`).
    """
    return plan_experiment(name, observer, wc, wo, wr, duration, b0=b0, plant=plant, ts=ts, method=method, law=law,
                           amplitude=amplitude, reference_hz=reference_hz, load=load,
                           load_discs=load_discs).run(seed, progress=progress, jit=jit)
