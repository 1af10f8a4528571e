"""What the margins of a measured plant rest on, as data (:class:`MeasuredNote`), and its wording (:func:`describe`).

The numeric result (:class:`~eadrc.analysis.frequency.MarginResult`) holds the structured note; the one sentence
that tables, JSON rows and figures print is made by :func:`describe` where they are written.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

__all__ = ["EDGE_DB", "MeasuredNote", "NoteWarning", "describe"]

EDGE_DB = 6.0
"""|W| at the band edges must be beyond 0 dB by this much for the Nyquist count to be trusted without a warning."""


class NoteWarning(enum.Enum):
    """Why the Nyquist count of a measured plant may not be trusted."""

    LOW_EDGE = "low_edge"
    """|W| is less than :data:`EDGE_DB` above 0 dB at the bottom of the band (with integrators in the loop)."""
    HIGH_EDGE = "high_edge"
    """|W| is less than :data:`EDGE_DB` below 0 dB at the top of the band."""
    NEGATIVE_COUNT = "negative_count"
    """The count is negative: the declared unstable poles cannot be right; no verdict."""
    UNRELIABLE_WINDING = "unreliable_winding"
    """The winding number is more than 0.05 from an integer (the response is too coarse near −1)."""


@dataclass(frozen=True)
class MeasuredNote:
    """What the margins of a measured (frd) plant rest on.

    Attributes
    ----------
    points : int
        Measured points in the band.
    band : tuple of float
        The band (lo, hi) [rad/s] (with ``ts`` cut below π/Ts).
    plant_integrators, plant_unstable_poles : int
        The plant's declared open-loop pole counts at s = 0 and in the unstable region.
    open_loop_unstable, loop_integrators : int
        The loop's (plant and controller) open-loop unstable poles and integrators.
    ts : float or None
        Sampling time: the hold in front of the measurement, aliasing above π/Ts neglected.
    edge_gain_db : tuple of float
        20·log10 |W| at the band's edges.
    count : int
        The Nyquist count (closed-loop poles in the unstable region; negative: no verdict).
    winding : float
        Δarg(1 + W)/π over the half contour.
    warnings : tuple of NoteWarning
        Why the count may not be trusted (empty: no doubt).
    """

    points: int
    band: tuple[float, float]
    plant_integrators: int
    plant_unstable_poles: int
    open_loop_unstable: int
    loop_integrators: int
    ts: float | None
    edge_gain_db: tuple[float, float]
    count: int
    winding: float
    warnings: tuple[NoteWarning, ...] = ()


def describe(note: MeasuredNote | None) -> str | None:
    """The note as one sentence (parts joined by ``; ``), as tables and JSON rows print it; None for None."""
    if note is None:
        return None
    lo, hi = note.band
    parts = [f"measured response ({note.points} points in {lo:.4g}..{hi:.4g} rad/s), interpolated linearly in "
             "log w (log-magnitude and unwrapped phase) between the points; nothing outside the band is "
             f"extrapolated; stability by the Nyquist count with {note.plant_integrators} plant integrator(s) and "
             f"{note.plant_unstable_poles} unstable plant pole(s) as declared, {note.open_loop_unstable} open-loop "
             f"unstable and {note.loop_integrators} integrator(s) in the loop"]
    if note.ts is not None:
        parts.append(f"sampled loop: the z-domain controller with the hold (1 - exp(-jwTs))/(jwTs) in front of "
                     f"the measured (continuous) response, aliasing above pi/Ts = {math.pi / note.ts:.4g} rad/s "
                     "neglected")
    lo_db, hi_db = note.edge_gain_db
    words = {
        NoteWarning.LOW_EDGE: f"|W| is only {lo_db:.1f} dB at the bottom of the band (the count assumes |W| > 1 "
                              "below it)",
        NoteWarning.HIGH_EDGE: f"|W| is still {hi_db:.1f} dB at the top of the band (the count assumes |W| < 1 above "
                               "it)",
        NoteWarning.NEGATIVE_COUNT: f"the count is {note.count} (negative): the declared unstable_poles = "
                                    f"{note.plant_unstable_poles} cannot be right for this response; no verdict",
        NoteWarning.UNRELIABLE_WINDING: f"the winding {note.winding:.3f} is not near an integer: the count is not "
                                        "reliable (the response is too coarse near -1)",
    }
    parts += [f"WARNING: {words[w]}" for w in note.warnings]
    return "; ".join(parts)
