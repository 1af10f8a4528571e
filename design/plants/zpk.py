"""Any strictly proper LTI plant by its zeros, poles and gain, G(s) = k·Π(s − z)/Π(s − p) (``kind = "zpk"``).

Its linear model never goes through expanded polynomials: :meth:`ZpkPlant.matrices` is a cascade of first- and
second-order sections (each complex pole pair with the nearest zero pair) and :meth:`ZpkPlant.frequency_response`
the product of the factors, so a plant of order 10 with modes at 300-1500 rad/s (expanded coefficients ~1e28) is
as accurate as one of order 2.

In a ``[plant]`` table ``zeros`` and ``poles`` are lists of ``[re, im]`` pairs: a complex pair given once with
im > 0 (its conjugate implied), a real root with im = 0; ``gain`` is k.

Examples
--------
>>> p = ZpkPlant.from_table({"zeros": (), "poles": ([0.0, 0.0], [-50.0, 0.0]), "gain": 2500.0})
>>> p.relative_degree, p.b, p.integrators
(2, 2500.0, 1)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import reduce
from typing import ClassVar

import numpy as np

from .._validate import InputError
from ..limits import check
from .base import COMMON_KEYS, NO_DEFAULTS, UNIT_KEYS, LinearPlant, PlantDefaults, coefficient

__all__ = ["ZpkPlant"]


def _pairs(name: str, values) -> tuple[complex, ...]:
    """The roots of a list of ``[re, im]`` pairs, conjugates added (im > 0 given once; im = 0 a real root)."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise InputError(f"{name} must be a list of [re, im] pairs, got {values!r}")
    out: list[complex] = []
    for i, pair in enumerate(values):
        where = f"{name}[{i + 1}]"
        if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
            raise InputError(f"{where} must be a pair [re, im], got {pair!r}")
        re, im = coefficient(f"{where} re", pair[0]), coefficient(f"{where} im", pair[1])
        if im < 0.0:
            raise InputError(f"{where} = [{re:g}, {im:g}]: give a complex pair once, with im > 0 (its conjugate is "
                             f"implied), got im = {im:g}")
        out += [complex(re, im), complex(re, -im)] if im > 0.0 else [complex(re, 0.0)]
    return tuple(out)


def _upper(roots: tuple[complex, ...]) -> list[list[float]]:
    """``[re, im]`` pairs of the roots with im >= 0 (the table's form)."""
    return [[r.real, r.imag] for r in roots if r.imag >= 0.0]


def _conjugate_closed(name: str, roots: tuple[complex, ...]) -> tuple[complex, ...]:
    """``roots`` as complex numbers, checked to come in conjugate pairs (a real plant)."""
    vals = tuple(complex(r) for r in roots)
    for r in vals:
        if not (np.isfinite(r.real) and np.isfinite(r.imag)):
            raise InputError(f"{name} must be finite complex numbers, got {r!r}")
        if r.imag != 0.0 and sum(v == r for v in vals) != sum(v == r.conjugate() for v in vals):
            raise InputError(f"{name} must come in conjugate pairs (a real plant): {r!r} has no conjugate")
    return vals


def _factors(roots: tuple[complex, ...]) -> list[np.ndarray]:
    """Real monic factors of degree 2 (a complex pair, or two real roots) and 1, ascending by |root|."""
    cplx = sorted((r for r in roots if r.imag > 0.0), key=abs)
    real = sorted((r.real for r in roots if r.imag == 0.0), key=abs)
    out = [np.array([1.0, -2.0 * r.real, abs(r) ** 2]) for r in cplx]
    out += [np.array([1.0, -(a + b), a * b]) for a, b in zip(real[::2], real[1::2], strict=False)]
    out += [np.array([1.0, -real[-1]])] if len(real) % 2 else []
    return sorted(out, key=lambda f: abs(f[-1]) ** (1.0 / (len(f) - 1)))


def _section(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(A, B, C, D) of ``num/den`` (den monic of degree 1 or 2, deg num <= deg den), controllable canonical form."""
    m = len(den) - 1
    num = np.concatenate([np.zeros(m + 1 - len(num)), num])
    d = float(num[0])
    rest = num[1:] - d * den[1:]
    A = np.zeros((m, m))
    A[-1, :] = -den[1:][::-1]
    if m == 2:
        A[0, 1] = 1.0
    B = np.zeros((m, 1))
    B[-1, 0] = 1.0
    return A, B, rest[::-1].reshape(1, m).copy(), d


def cascade(zeros: tuple[complex, ...], poles: tuple[complex, ...], gain: float) -> tuple[np.ndarray, ...]:
    """(A, B, C) of k·Π(s − z)/Π(s − p) as a series of first- and second-order sections (D = 0: strictly proper).

    Each numerator factor goes to the section of nearest frequency with room for it, so that each section is
    well scaled; the gain multiplies the output row.
    """
    dens = _factors(poles)
    nums: list[list[np.ndarray]] = [[] for _ in dens]
    room = [len(d) - 1 for d in dens]
    freq = lambda f: abs(f[-1]) ** (1.0 / (len(f) - 1)) or 1e-300  # noqa: E731 - a factor's |root|
    # second-order factors first: then a first-order one always finds room (the plant is strictly proper)
    for f in sorted(_factors(zeros), key=len, reverse=True):
        fits = [i for i in range(len(dens)) if room[i] >= len(f) - 1]
        i = min(fits, key=lambda i: abs(np.log(freq(dens[i]) / freq(f))))
        nums[i].append(f)
        room[i] -= len(f) - 1
    # strictly proper sections first: the feedthrough of the cascade is the product of the sections' D (0)
    secs = [_section(reduce(np.polymul, n, np.array([1.0])), d) for n, d in zip(nums, dens, strict=True)]
    secs.sort(key=lambda s: s[3] != 0.0)
    A, B, C, D = secs[0]
    for A2, B2, C2, D2 in secs[1:]:
        n1, n2 = A.shape[0], A2.shape[0]
        A = np.block([[A, np.zeros((n1, n2))], [B2 @ C, A2]])
        B = np.vstack([B * 1.0, B2 * D])
        C = np.hstack([D2 * C, C2])
        D = D2 * D
    A[A == 0.0] = 0.0
    return A, B, gain * C


@dataclass(frozen=True)
class ZpkPlant(LinearPlant):
    """G(s) = k·Π(s − z_i)/Π(s − p_j), strictly proper; ``kind = "zpk"``.

    Parameters
    ----------
    z, p : sequence of complex
        Zeros and poles (complex ones in conjugate pairs; 1 <= len(p) <= 24, len(z) < len(p)).
    k : float
        The gain (the high-frequency gain b of the plant), nonzero.
    input_limit, encoder_counts, noise_std, measuring_range, input_unit, output_unit, defaults : see ``TfPlant``
    """

    z: tuple[complex, ...] = ()
    p: tuple[complex, ...] = (0.0, 0.0)
    k: float = 1.0
    input_limit: float | None = None
    encoder_counts: int | None = None
    noise_std: float = 0.0
    measuring_range: float | None = None
    input_unit: str = "N m"
    output_unit: str = "rad"
    defaults: PlantDefaults = NO_DEFAULTS

    kind: ClassVar[str] = "zpk"
    TABLE_KEYS: ClassVar[tuple[str, ...]] = ("zeros", "poles", "gain", *COMMON_KEYS, *UNIT_KEYS)
    REQUIRED: ClassVar[tuple[str, ...]] = ("poles", "gain")

    @classmethod
    def from_table(cls, args: dict, *, defaults: PlantDefaults = NO_DEFAULTS, response: tuple | None = None,
                   source: str = "") -> ZpkPlant:
        """The plant of a ``[plant]`` table: ``zeros`` and ``poles`` as ``[re, im]`` pairs, ``gain``."""
        args = dict(args)
        z = _pairs("zeros", args.pop("zeros", ()))
        p = _pairs("poles", args.pop("poles"))
        return cls(z=z, p=p, k=args.pop("gain"), defaults=defaults, **args)

    def __post_init__(self) -> None:
        z, p = _conjugate_closed("zeros", self.z), _conjugate_closed("poles", self.p)
        for name, roots in (("zeros", z), ("poles", p)):
            for r in roots:
                coefficient(f"{name} re", r.real), coefficient(f"{name} im", r.imag)
        if not p:
            raise InputError("poles must have at least one entry")
        check("plant_states", len(p), "the number of poles")
        if len(z) >= len(p):
            raise InputError(f"the plant must be strictly proper: {len(z)} zeros >= {len(p)} poles (the observer "
                             "needs relative degree >= 1)")
        k = coefficient("gain", self.k)
        if k == 0.0:
            raise InputError("gain must be nonzero, got 0")
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "p", p)
        object.__setattr__(self, "k", k)
        self._check_units()
        self._check_common()

    def table(self) -> dict:
        """The ``[plant]`` table that describes this plant."""
        out: dict = {"kind": "zpk", "zeros": _upper(self.z), "poles": _upper(self.p), "gain": self.k}
        out.update(self._common_table())
        out.update(input_unit=self.input_unit, output_unit=self.output_unit)
        return out

    def linear(self) -> ZpkPlant:
        """The same plant without limit, quantisation and noise."""
        return dataclasses.replace(self, input_limit=None, encoder_counts=None, noise_std=0.0)

    def description(self) -> list[list[str]]:
        """The C header's plant lines: zeros, poles ([re, im], conjugates implied), gain and units."""
        fmt = lambda roots: "[" + ", ".join(f"[{a!r}, {b!r}]" for a, b in _upper(roots)) + "]"  # noqa: E731
        return [[f"zpk: zeros = {fmt(self.z)}", f"poles = {fmt(self.p)} (conjugates implied)",
                 f"gain = {self.k!r}, {self.input_unit} to {self.output_unit}"]]

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) of a cascade of first- and second-order sections (no expanded polynomial), D = 0."""
        return cascade(self.z, self.p, self.k)

    def tf_coefficients(self, output: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Expanded numerator (padded to deg den) and denominator, highest power first (for the symbolic views and
        the tuner's polynomials; the model itself is :meth:`matrices`)."""
        if output not in (None, 1):
            raise InputError(f"output must be 1 for a zpk plant, got {output!r}")
        den = np.real(np.poly(np.array(self.p)))
        num = self.k * np.real(np.poly(np.array(self.z))) if self.z else np.array([self.k])
        full = np.zeros(len(den) - 1)
        full[len(full) - len(num):] = num
        return full, den

    def frequency_response(self, w) -> np.ndarray:
        """G(jω) = k·Π(jω − z)/Π(jω − p), factor by factor."""
        s = 1j * np.asarray(w, dtype=float)[..., None]
        return self.k * np.prod(s - np.array(self.z), axis=-1) / np.prod(s - np.array(self.p), axis=-1)

    @property
    def relative_degree(self) -> int:
        """Poles minus zeros."""
        return len(self.p) - len(self.z)

    @property
    def b(self) -> float:
        """The gain k (the high-frequency gain)."""
        return self.k

    @property
    def poles(self) -> np.ndarray:
        """The poles as given (conjugates included)."""
        return np.array(self.p, dtype=complex)

    @property
    def zeros(self) -> np.ndarray:
        """The zeros as given (conjugates included)."""
        return np.array(self.z, dtype=complex)

    @property
    def integrators(self) -> int:
        """Poles exactly at s = 0."""
        return sum(1 for r in self.p if r == 0.0)
