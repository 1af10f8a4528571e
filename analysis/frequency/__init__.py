"""Frequency-domain analysis of the loop W = Gc·Gp: closed-loop poles, crossings, gain/phase/disk/delay margins.

The loop is cut at the plant input: ``W(s) = Gc(s)·Gp(s)`` with ``Gp = y/u`` the plant's transfer function from
its input u (torque, voltage, …) to the measured output y (the ECP 205a: θ1/τ, eq. 38) and ``Gc = u/E`` the
design's controller, ``e = r − y``. Any plant description serves (:class:`~eadrc.design.plants.Chain` of N discs
with any sensor, :class:`~eadrc.design.plants.TfPlant` of any order, :class:`~eadrc.design.plants.FrdPlant`). With
``ts`` the sampled loop is analysed instead: the discrete controller of the design stage
(``design.discretize(ts)``) with the ZOH-discretised plant.

Definitions (Tables 1–2 of the paper):

* every gain crossing ``|W(jω)| = 1`` and every phase crossing ``arg W(jω) = −180° (mod 360°)`` is found;
* ``w_gc`` is the gain crossing with the smallest phase margin; ``pm_deg`` is that margin;
* ``gm_upper_db`` is the gain margin at the first phase crossing above ``w_gc``;
* ``gm_lower_db`` is the gain margin at the last phase crossing below ``w_gc`` (negative dB);
* the balanced disk margin ``α = 2 / max_ω |S − T|`` and the gain and phase variations it guarantees;
* the delay margin: the smallest delay that brings a gain crossing to −180°.

Every value of a model's loop comes from the state spaces of its two parts, the plant (a chain's physical
realisation, a TF's observable form; with ``ts`` its ZOH form) and the controller: each balanced and reduced to
Hessenberg form once, then one solve per frequency (:class:`~.zpk.StateSpaceResponse`); W is their product.
Expanded polynomial coefficients are never evaluated, nor the roots found from them: a chain of six or more discs
has coefficients whose roots double precision cannot resolve, while its state space is well conditioned. The
zeros and poles of each part (eigenvalues; QZ on the system pencil, :func:`~.zpk.zeros_poles`, which records its
path) only shape the frequency grid, give the poles on the stability boundary and a branch for the continuous
phase of figures, corrected to the state-space phase. The margins path (:func:`margins`,
:func:`closed_loop_poles`, :func:`loop_response`, :func:`closed_loop_maps`) uses numpy and scipy only;
python-control is imported by :func:`loop`, which returns its systems.

For a plant with a model, stability is decided from the closed-loop poles (eigenvalues of the closed-loop state
matrix), never from the frequency grid. W has poles on the stability boundary (s = 0 and s = ±jω_r, or z = 1 and
z = e^{±jω_r Ts}), so the frequency axis is split at those poles and each piece is searched on its own; the grid
is refined across every lightly damped pole and zero of the loop (the plant's modes and antiresonances among
them), so it follows the plant.

A measured response (``kind = "frd"``) has no poles to compute. Its margins are found on the measured frequencies,
the plant's log-magnitude and unwrapped phase interpolated linearly in log ω between the points
(:meth:`~eadrc.design.plants.FrdPlant.frequency_response`) and the controller evaluated exactly; the verdict comes
from the Nyquist criterion (:func:`nyquist_count`) with the declared open-loop pole counts (the plant's
``integrators`` and ``unstable_poles``; the controller's poles, among them its integrators and ±jω_r, from its own
realisation). Nothing is extrapolated outside the measured band: the count assumes |W| > 1 below it (the loop's
integrators) and |W| < 1 above it, and :func:`margins` refuses a loop whose gain at a band edge is on the wrong side
of 0 dB (within 6 dB it says so in the result's ``note``: a :class:`MeasuredNote`, worded by :func:`describe`). With
``ts`` the measured response is taken as the continuous plant and the zero-order hold as ``(1 − e^{−jωTs})/(jωTs)``
(a half-sample delay times a sinc) in front of it, with the z-domain controller at ``z = e^{jωTs}``: the folding of
the plant's response above π/Ts (aliasing) is neglected, which is accurate when the plant rolls off there. The
result's ``method`` and ``note`` say which path was taken.

Modules, one job each (the names above are re-exported here):

* :mod:`~.zpk` — one realisation's state-space response; its zeros, poles and gain (:class:`ZeroPoleGain`, the
  path taken in :class:`ZpkPath`, a fallback warned by :class:`FrequencyWarning`);
* :mod:`~.response` — the :class:`LoopResponse` protocol (one vector API) and its implementations, a model's
  (``ModelResponse``) and a measurement's (``MeasuredResponse``); the search grid;
* :mod:`~.building` — the loop from a design and a plant (:func:`loop`: python-control systems);
* :mod:`~.margin` — :func:`margins`, :class:`MarginResult`, the crossings and the disk margin;
* :mod:`~.nyquist` — :func:`nyquist_count`; :mod:`~.notes` — what a measured plant's margins rest on, as data;
* :mod:`~.maps` — :func:`closed_loop_maps`, :func:`loop_response`, :func:`plant_response`, :func:`loop_modes`.

Examples
--------
>>> from eadrc.design import as_design
>>> r = margins(as_design("reso", wc=10, wo=160, wr=(16.0,)))
>>> r.stable, round(r.pm_deg, 1)  # doctest: +SKIP
(True, 43.9)
"""

from .building import Loop, loop
from .maps import ClosedLoopMaps, LoopModes, closed_loop_maps, loop_modes, loop_response, plant_response
from .margin import ROW_KEYS, Crossing, MarginResult, closed_loop_poles, is_stable, margins
from .notes import MeasuredNote, NoteWarning, describe
from .nyquist import NyquistCount, NyquistCurve, nyquist_count, nyquist_curve
from .response import LoopResponse
from .zpk import FrequencyWarning, ZeroPoleGain, ZpkPath

__all__ = [
    "Crossing",
    "Loop",
    "MarginResult",
    "loop",
    "loop_response",
    "plant_response",
    "margins",
    "closed_loop_poles",
    "ROW_KEYS",
    "ClosedLoopMaps",
    "closed_loop_maps",
    "is_stable",
    "nyquist_count",
    "NyquistCount",
    "NyquistCurve",
    "nyquist_curve",
    "LoopModes",
    "loop_modes",
    "LoopResponse",
    "MeasuredNote",
    "NoteWarning",
    "describe",
    "FrequencyWarning",
    "ZeroPoleGain",
    "ZpkPath",
]
