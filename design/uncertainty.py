"""Plant uncertainty: the ``[uncertainty]`` table and reproducible draws of perturbed plants.

The table sits beside ``[plant]``; its keys name plant parameters with 1-based indices, exactly as
:meth:`Chain.with_parameters` and :meth:`TfPlant.with_parameters` take them::

    [uncertainty]
    seed = 1
    "inertias[1]" = { relative = 0.2 }          # uniform within ±20 % of the nominal value
    "stiffness[2]" = { uniform = [0.9, 1.5] }   # uniform between absolute bounds
    "damping[3]" = { normal = [0.0015, 0.0003] } # normal [mean, standard deviation]

A transfer-function plant is perturbed the same way through its coefficients, ``"num[1]"``, ``"den[2]"``, …
(descending powers, 1-based, the numerator without leading zeros). ``seed`` is an integer >= 0 (default 0).

Physical bounds
---------------
Each parameter has a physical range: a chain's ``inertias`` and ``stiffness`` must stay > 0, its ``damping``,
``coupling_damping`` and ``coulomb`` >= 0; a transfer function's leading coefficients ``num[1]`` and
``den[1]`` must not reach 0 (that would change the relative degree or the order), the other coefficients are
free. A ``relative`` or ``uniform`` entry whose range leaves the physical range is refused (one line naming the
key). A ``normal`` entry is truncated at the physical bound: its mean must lie inside the range, and values are
drawn from the normal distribution conditioned on the range, by inverse-CDF sampling (one uniform number per
parameter, ``x = μ + σ·Φ⁻¹(Φ(a) + u·(1 − Φ(a)))`` with ``a = (bound − μ)/σ``), so a draw never needs a retry and
stays deterministic. A value that rounds onto an open bound is moved to the next floating-point number inside.

Reproducibility
---------------
Sample ``i`` is drawn from ``numpy.random.default_rng([seed, i])`` only: one uniform number per table entry, in
the table's order. The same (seed, i) gives the same parameters bit for bit, whatever else is drawn, in which
order or on which process.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, ndtri

from ._validate import InputError, finite
from .limits import check
from .plants import PlantBase, kinds

__all__ = ["Distribution", "Uncertainty"]

_KEY = re.compile(r"^([a-z_]+)\[([1-9][0-9]*)\]$")
_KINDS = ("relative", "uniform", "normal")
_U_SCALE = 2.0 ** -53


def _range_text(bound: str | None) -> str:
    return {"positive": "> 0", "nonnegative": ">= 0", "nonzero": "!= 0"}.get(bound or "", "any real")


@dataclass(frozen=True)
class Distribution:
    """The distribution of one parameter.

    Attributes
    ----------
    key : str
        The parameter, as in the table (``"inertias[1]"``).
    kind : str
        ``"uniform"`` (also a ``relative`` entry, resolved against the nominal value) or ``"normal"``.
    a, b : float
        uniform: the bounds ``[a, b]``; normal: mean ``a`` and standard deviation ``b`` (before truncation).
    lower, upper : float
        The support after truncation at the physical bound (``-inf``/``inf`` when unbounded).
    open_lower, open_upper : bool
        Whether the bound itself is excluded (a parameter that must stay > 0 or != 0).
    entry : dict
        The table entry as written (``{"relative": 0.2}``), for reports.
    nominal : float
        The plant's nominal value of the parameter.
    """

    key: str
    kind: str
    a: float
    b: float
    lower: float
    upper: float
    open_lower: bool
    open_upper: bool
    entry: dict
    nominal: float

    def sample(self, u: float) -> float:
        """The value at the cumulative probability ``u`` in (0, 1) (inverse CDF)."""
        if self.kind == "uniform":
            return self.a + (self.b - self.a) * u
        mu, sd = self.a, self.b
        if sd == 0.0:
            return mu
        if math.isinf(self.lower) and math.isinf(self.upper):
            return mu + sd * float(ndtri(u))
        if math.isinf(self.upper):  # truncated below: x = mu + sd·Φ⁻¹(Φ(a) + u(1 − Φ(a)))
            pa = float(ndtr((self.lower - mu) / sd))
            x = mu + sd * float(ndtri(pa + u * (1.0 - pa)))
            lo = math.nextafter(self.lower, math.inf) if self.open_lower else self.lower
            return max(x, lo)
        pb = float(ndtr((mu - self.upper) / sd))  # truncated above: the mirror image
        x = mu - sd * float(ndtri(pb + u * (1.0 - pb)))
        hi = math.nextafter(self.upper, -math.inf) if self.open_upper else self.upper
        return min(x, hi)

    def mean(self) -> float:
        """The mean of the (truncated) distribution."""
        if self.kind == "uniform":
            return 0.5 * (self.a + self.b)
        mu, sd = self.a, self.b
        if sd == 0.0 or (math.isinf(self.lower) and math.isinf(self.upper)):
            return mu
        phi = math.exp(-0.5 * ((self.lower if math.isinf(self.upper) else self.upper) - mu) ** 2 / sd ** 2) \
            / math.sqrt(2.0 * math.pi)
        if math.isinf(self.upper):
            return mu + sd * phi / (1.0 - float(ndtr((self.lower - mu) / sd)))
        return mu - sd * phi / (1.0 - float(ndtr((mu - self.upper) / sd)))

    def to_dict(self) -> dict:
        """The entry, its resolution and its support (JSON)."""
        out = {"key": self.key, "entry": dict(self.entry), "distribution": self.kind, "nominal": self.nominal}
        if self.kind == "uniform":
            out.update(lower=self.a, upper=self.b)
        else:
            out.update(mean=self.a, std=self.b, truncated_lower=None if math.isinf(self.lower) else self.lower,
                       truncated_upper=None if math.isinf(self.upper) else self.upper)
        return out


def _pair(key: str, kind: str, v) -> tuple[float, float]:
    if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") or len(v) != 2:
        raise InputError(f"[uncertainty] {key!r}: {kind} must be a list of two numbers, got {v!r}")
    if any(isinstance(x, bool) for x in v):
        raise InputError(f"[uncertainty] {key!r}: {kind} must be a list of two numbers, got {v!r}")
    return (finite(f"[uncertainty] {key!r} {kind}[1]", v[0]), finite(f"[uncertainty] {key!r} {kind}[2]", v[1]))


def _distribution(key: str, entry, plant: PlantBase) -> Distribution:
    """Validate one table entry against ``plant`` and resolve it into a :class:`Distribution`."""
    fields = plant.UNCERTAIN_PARAMETERS
    if not fields:
        raise InputError(f"[uncertainty] a {plant.kind} plant has no parameters to vary (allowed kinds: "
                         f"{', '.join(k for k, c in kinds().items() if c.UNCERTAIN_PARAMETERS)})")
    m = _KEY.match(str(key))
    if m is None or m.group(1) not in fields:
        raise InputError(f"[uncertainty] unknown parameter {key!r} of a {plant.kind} plant (allowed: "
                         f"{', '.join(f + '[i]' for f in fields)}, i 1-based)")
    field, index = m.group(1), int(m.group(2))
    values = getattr(plant, field)
    if index > len(values):
        raise InputError(f"[uncertainty] {key!r}: index out of range, {field} has {len(values)} values (1-based)")
    nominal = float(values[index - 1])
    if not isinstance(entry, Mapping) or len(entry) != 1 or next(iter(entry)) not in _KINDS:
        raise InputError(f"[uncertainty] {key!r} must be a table with one of {', '.join(_KINDS)} (e.g. "
                         f"{{ relative = 0.2 }}), got {entry!r}")
    kind, v = next(iter(entry.items()))
    bound = plant.parameter_bound(field, index)
    where = f"[uncertainty] {key!r}"
    if kind == "relative":
        if isinstance(v, bool):
            raise InputError(f"{where}: relative must be a number >= 0, got {v!r}")
        r = finite(f"{where} relative", v)
        if r < 0.0:
            raise InputError(f"{where}: relative must be >= 0 (a spread), got {v!r}")
        if nominal == 0.0:
            raise InputError(f"{where}: relative spread of a nominal value 0 is no spread; use uniform or normal")
        lo, hi = sorted((nominal * (1.0 - r), nominal * (1.0 + r)))
    elif kind == "uniform":
        lo, hi = _pair(key, kind, v)
        if hi < lo:
            raise InputError(f"{where}: uniform = [lo, hi] needs lo <= hi (a negative spread), got {list(v)!r}")
    else:
        mu, sd = _pair(key, kind, v)
        if sd < 0.0:
            raise InputError(f"{where}: normal = [mean, std] needs std >= 0, got std {sd!r}")
        _inside(where, "the mean", mu, bound)
        for x in (mu, sd):
            check("plant_coefficient", x, f"{where} normal")
        lower, upper, open_lo, open_hi = -math.inf, math.inf, False, False
        if bound in ("positive", "nonnegative"):
            lower, open_lo = 0.0, bound == "positive"
        elif bound == "nonzero":
            if mu > 0.0:
                lower, open_lo = 0.0, True
            else:
                upper, open_hi = 0.0, True
        return Distribution(key, "normal", mu, sd, lower, upper, open_lo, open_hi, {kind: [mu, sd]}, nominal)
    for x, name in ((lo, "lower bound"), (hi, "upper bound")):
        check("plant_coefficient", x, f"{where} {name}")
    if bound == "nonzero":
        if lo <= 0.0 <= hi:
            raise InputError(f"{where}: the range [{lo:g}, {hi:g}] allows 0, but {key} must stay {_range_text(bound)} "
                             f"(it sets the plant's order and relative degree)")
    else:
        _inside(where, "the lower bound", lo, bound)
    shown = {kind: (r if kind == "relative" else [lo, hi])}
    return Distribution(key, "uniform", lo, hi, lo, hi, False, False, shown, nominal)


def _inside(where: str, what: str, x: float, bound: str | None) -> None:
    bad = ((bound == "positive" and x <= 0.0) or (bound == "nonnegative" and x < 0.0)
           or (bound == "nonzero" and x == 0.0))
    if bad:
        raise InputError(f"{where}: {what} {x:g} allows a non-physical value; the parameter must be "
                         f"{_range_text(bound)}")


@dataclass(frozen=True)
class Uncertainty:
    """Parameter uncertainty of a plant: a nominal plant, a seed and one distribution per parameter.

    Build it with :meth:`from_table`. Sample ``i`` depends on ``(seed, i)`` only (see the module notes).

    Attributes
    ----------
    nominal : PlantBase
        The nominal plant (a chain or a transfer function).
    seed : int
        The seed (>= 0).
    distributions : tuple of Distribution
        One per table entry, in the table's order.
    """

    nominal: PlantBase
    seed: int
    distributions: tuple[Distribution, ...]

    @classmethod
    def from_table(cls, table: Mapping | None, plant: PlantBase) -> Uncertainty:
        """Validate an ``[uncertainty]`` table against ``plant``.

        Parameters
        ----------
        table : mapping
            ``seed`` (integer >= 0, default 0) and ``"field[i]" = {relative = r}`` / ``{uniform = [lo, hi]}`` /
            ``{normal = [mean, std]}`` entries (at least one).
        plant : PlantBase
            The nominal plant (kind ``chain`` or ``tf``).

        Raises
        ------
        InputError
            One line naming the key: an unknown parameter, an index out of range, a negative spread, bounds
            that allow a non-physical value, a bad seed.
        """
        if not isinstance(table, Mapping):
            raise InputError(f"[uncertainty] must be a table, got {table!r}")
        seed = table.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise InputError(f"[uncertainty] seed must be an integer >= 0, got {seed!r}")
        entries = [(k, v) for k, v in table.items() if k != "seed"]
        if not entries:
            raise InputError("[uncertainty] names no parameter (e.g. \"inertias[1]\" = { relative = 0.2 })")
        dists = tuple(_distribution(k, v, plant) for k, v in entries)
        return cls(plant, seed, dists)

    @property
    def keys(self) -> tuple[str, ...]:
        """The parameter keys, in the table's order."""
        return tuple(d.key for d in self.distributions)

    def draw(self, i: int) -> dict[str, float]:
        """The parameters of sample ``i`` (>= 0), keyed as in the table; from ``(seed, i)`` only."""
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or i < 0:
            raise InputError(f"sample index must be an integer >= 0, got {i!r}")
        rng = np.random.default_rng([self.seed, int(i)])
        u = (rng.integers(0, 2 ** 53, size=len(self.distributions), dtype=np.int64) + 0.5) * _U_SCALE
        return {d.key: float(d.sample(float(ui))) for d, ui in zip(self.distributions, u, strict=True)}

    def plant(self, i: int) -> PlantBase:
        """The perturbed plant of sample ``i``: ``nominal.with_parameters(draw(i))``."""
        return self.nominal.with_parameters(self.draw(i))

    def plants(self, start: int, stop: int) -> list[PlantBase]:
        """The plants of samples ``start … stop − 1``."""
        return [self.plant(i) for i in range(start, stop)]

    def table(self) -> dict:
        """The ``[uncertainty]`` table as given (seed and entries)."""
        out: dict = {"seed": self.seed}
        out.update({d.key: dict(d.entry) for d in self.distributions})
        return out

    def to_dict(self) -> dict:
        """Seed and the resolved distributions (JSON)."""
        return {"seed": self.seed, "parameters": [d.to_dict() for d in self.distributions]}

