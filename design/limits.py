"""The limits of every input whose size drives time or memory, or whose magnitude breaks the numerics.

One table for the whole toolkit (library, command line, TOML files): each entry gives the allowed range and its
unit, and :func:`check` validates a value against it with one line that names the parameter and the range. The
README prints this table (``markdown_table``), so the documented and the enforced limits are the same.

Examples
--------
>>> check("frequency", 150.0, "--wo")
150.0
>>> check("frequency", 1e308, "--wo")
Traceback (most recent call last):
...
eadrc.errors.InputError: --wo must be in (0, 1e+06] rad/s, got 1e+308
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ._validate import InputError, not_text

__all__ = ["Limit", "LIMITS", "check", "markdown_table"]


@dataclass(frozen=True)
class Limit:
    """An allowed range ``lo … hi`` (either end excluded when ``open_lo``, ``open_hi``), its unit and why it is
    there.

    Attributes
    ----------
    lo, hi : float
        Bounds.
    unit : str
        Unit of the value ("" for counts).
    integer : bool
        Only integers (``bool`` refused).
    open_lo, open_hi : bool
        ``lo`` (``hi``) itself is not allowed.
    why : str
        What the bound protects (shown in the README's table).
    """

    lo: float
    hi: float
    unit: str = ""
    integer: bool = False
    open_lo: bool = False
    open_hi: bool = False
    why: str = ""

    def describe(self, unit: str | None = None) -> str:
        """The range as text, e.g. ``in (0, 1e+06] rad/s`` or ``an integer in [1, 8]`` (``unit``: another text for
        the unit)."""
        unit = self.unit if unit is None else unit
        if self.integer:
            return f"an integer in [{int(self.lo)}, {int(self.hi)}]" + (f" {unit}" if unit else "")
        left, right = "(" if self.open_lo else "[", ")" if self.open_hi else "]"
        return f"in {left}{self.lo:g}, {self.hi:g}{right}" + (f" {unit}" if unit else "")

    def contains(self, v: float) -> bool:
        """Whether the finite number ``v`` lies in the range."""
        return (self.lo < v if self.open_lo else self.lo <= v) and (v < self.hi if self.open_hi else v <= self.hi)


LIMITS: dict[str, Limit] = {
    "frequency": Limit(0.0, 1e6, "rad/s", open_lo=True,
                       why="wc, wo, wr and every frequency of a specification; beyond it the gains overflow"),
    "ts": Limit(1e-7, 10.0, "s", why="sampling time; beyond the range matrix exponentials lose every digit"),
    "b0": Limit(1e-6, 1e15, "output/(s^n input)",
                why="input-gain estimate (1/J1 for a chain; a buck-fed motor reaches 1e13); beyond the range the gains "
                    "overflow"),
    "command": Limit(-1e9, 1e9, "(input unit)", why="command limits umin, umax (N m for a chain)"),
    "e_max": Limit(0.0, 1e9, "(output unit)", open_lo=True,
                   why="plausibility bound of the measured error (rad for a chain)"),
    "plant_order": Limit(1, 8, integer=True, why="symbolic derivation time grows steeply with the order"),
    "poly_order": Limit(1, 8, integer=True, why="polynomial extended states; same reason"),
    "harmonics": Limit(0, 8, integer=True, why="resonant frequencies of one observer; same reason"),
    "n_grid": Limit(50, 10_000, integer=True, why="frequency-grid points of the tuner (memory: 8 kB per point)"),
    "n_starts": Limit(1, 64, integer=True, why="multi-start runs of the tuner (time)"),
    "samples": Limit(2, 10_000_000, integer=True, why="samples of one simulated run (memory: about 100 B each)"),
    "csv_rows": Limit(16, 10_000_000, integer=True, why="rows of a CSV signal file"),
    "seed": Limit(0, 2**32 - 1, integer=True, why="noise seed"),
    "derive_order": Limit(1, 10, integer=True,
                          why="states n + m + 2K of one `eadrc derive` (about 10 s at 10, minutes at 12)"),
    "eso_order": Limit(2, 6, integer=True,
                       why="states n + m of one `eadrc derive --observer eso` (output-based: slower, 10 s at 6)"),
    "grid": Limit(1, 1000, integer=True, why="designs of one `eadrc margins` grid (time)"),
    "discs": Limit(1, 12, integer=True, why="inertias of one chain plant (the model has 2N states)"),
    "plant_states": Limit(1, 24, integer=True, why="order of a transfer-function plant (denominator degree)"),
    "plant_parameter": Limit(1e-12, 1e15, why="inertias, stiffnesses, input limit and reference/load amplitudes "
                             "(SI units); beyond the range the model's poles over- or underflow"),
    "plant_coefficient": Limit(-1e15, 1e15, why="plant parameters and TF coefficients; beyond it products overflow"),
    "frd_points": Limit(8, 100_000, integer=True, why="rows of a measured frequency response"),
    "scenarios": Limit(1, 64, integer=True, why="scenario plants of one tuning (NLP size and time grow with it)"),
    "check_samples": Limit(0, 100_000, integer=True,
                           why="draws of the out-of-sample check of scenario tuning (about 40 ms per draw and design)"),
    "fs": Limit(0.0, 1e9, "Hz", open_lo=True, why="sampling frequency of a CSV signal (`eadrc identify --fs`)"),
    "disk_margin": Limit(0.0, 2.0, open_lo=True, open_hi=True,
                         why="the tuner's balanced disk margin minimum (α = 2: every gain and phase)"),
    "gm_db": Limit(0.01, 100.0, "dB", why="the tuner's +GM minimum"),
    "gm_lower_db": Limit(-100.0, -0.01, "dB", why="the tuner's −GM maximum"),
    "pm_deg": Limit(0.01, 90.0, "deg", open_hi=True, why="the tuner's PM minimum"),
    "noise_std": Limit(0.0, 1e3, "output unit", open_lo=True, why="the tuner's sensor-noise std"),
    "noise_rms": Limit(0.0, 1e9, "input unit", open_lo=True, why="the tuner's control-noise RMS bound"),
    "noise_gain_db": Limit(-200.0, 200.0, "dB re 1 input unit per output unit",
                           why="the tuner's bound on the noise gain |Gc S| above the noise corner"),
    "decay": Limit(0.0, 1e6, "1/s", open_lo=True, why="the tuner's closed-loop pole-decay margin"),
    "wo_ts": Limit(0.0, 3.0, open_lo=True, why="the tuner's bound on wo·Ts"),
    "ipopt_iterations": Limit(1, 100_000, integer=True, why="IPOPT iterations of one tuner solve (time)"),
    "ipopt_tol": Limit(0.0, 1.0, open_lo=True, why="IPOPT's tolerances in the tuner"),
}
"""The table of limits, by key."""


def check(key: str, value: object, name: str | None = None, unit: str | None = None) -> float | int:
    """Return ``value`` if it lies within ``LIMITS[key]``, else raise :class:`InputError` naming ``name``.

    Parameters
    ----------
    key : str
        A key of :data:`LIMITS`.
    value : object
        The value to check (numbers only; ``bool`` is refused).
    name : str, optional
        The parameter, flag or TOML key named in the message (default ``key``).
    unit : str, optional
        The unit as the message gives it (default the limit's).

    Returns
    -------
    float or int
        ``value`` as float (or int for integer limits).
    """
    lim = LIMITS[key]
    name = key if name is None else name
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (lim.integer and not isinstance(value, int)):
        kind = "an integer" if lim.integer else "a number"
        expected = f"{kind} {lim.describe(unit).removeprefix('an integer ')}"
        not_text(name, value, expected)  # a string is never converted here: the caller converts a flag's text
        raise InputError(f"{name} must be {expected}, got {value!r}")
    v = value if lim.integer else float(value) if abs(value) < 1e300 else math.inf  # float(10**400) overflows
    if not (math.isfinite(v) and lim.contains(v)):
        raise InputError(f"{name} must be {lim.describe(unit)}, got {value!r}")
    return v


def markdown_table() -> str:
    """The limits as a Markdown table (the README shows this text)."""
    rows = ["| limit | allowed | what it protects |", "|---|---|---|"]
    for key, lim in LIMITS.items():
        rows.append(f"| `{key}` | {lim.describe().removeprefix('in ')} | {lim.why} |")
    return "\n".join(rows)
