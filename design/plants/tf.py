"""Any strictly proper LTI plant as a transfer function num/den in descending powers of s (``kind = "tf"``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._validate import InputError
from ..limits import check
from .base import (
    COMMON_KEYS,
    NO_DEFAULTS,
    UNIT_KEYS,
    LinearPlant,
    PhysicalModel,
    PlantDefaults,
    PlantStructure,
    coefficient,
    dot,
    floats,
    physical_values,
    trim,
    with_parameters,
)

__all__ = ["TfPlant", "CompanionStructure"]


def _numbers(values) -> str:
    return "(" + ", ".join(repr(float(v)) for v in values) + ")"


@dataclass(frozen=True)
class CompanionStructure(PlantStructure):
    """The simulation structure of a transfer function: the observable canonical form of :meth:`TfPlant.matrices`,
    ``x' = A x + B (sat(u) + l1)``, ``y = x1``, with ``A = [a | I]`` (its first column ``a[i]`` and ``B``'s entries
    ``b[i]`` the parameters)."""

    @property
    def sizes(self) -> tuple[int, int]:
        """(order, 1)."""
        return self.n, 1

    def model_names(self) -> tuple[str, ...]:
        """``a[i]``, ``b[i]``: the first column of A and B (1-based)."""
        n = self.n
        return (*(f"a[{i + 1}]" for i in range(n)), *(f"b[{i + 1}]" for i in range(n)))

    def what(self) -> str:
        """``tf of order n``."""
        return f"tf of order {self.n}"

    def model_rhs(self, p: list, x, u, load, ops) -> list:
        """Row i: ``a[i]·x1 + x_{i+1} + b[i]·(u + l1)``."""
        n = self.n
        a, b = p[:n], p[n:]
        xs = [x[i] for i in range(n)]
        v = u + load[0]
        rows = [[a[i]] + [1.0 if j == i + 1 else 0.0 for j in range(1, n)] + [b[i]] for i in range(n)]
        return [dot(rows[i], [*xs, v]) for i in range(n)]

    def output(self, p, x):
        """x1 (C = e1ᵀ)."""
        return x[0]


@dataclass(frozen=True)
class TfPlant(LinearPlant):
    """Any LTI plant as a transfer function from the input (torque, voltage, …) to the measured output; ``kind =
    "tf"``.

    Parameters
    ----------
    num, den : sequence of float
        Coefficients in descending powers of s; ``den[0] != 0``; strictly proper (deg num < deg den <= 24).
    input_limit, encoder_counts, noise_std, measuring_range : see :class:`Chain`
        (in the input's and the output's units; ``encoder_counts`` quantises the output in steps of 2π/counts).
    input_unit, output_unit : str
        Units of the input and the measured output (the C header's comments and the JSON tables).
    defaults : PlantDefaults
        Design and experiment defaults that belong to this plant.
    """

    num: tuple[float, ...] = (1.0,)
    den: tuple[float, ...] = (1.0, 0.0, 0.0)
    input_limit: float | None = None
    encoder_counts: int | None = None
    noise_std: float = 0.0
    measuring_range: float | None = None
    input_unit: str = "N m"
    output_unit: str = "rad"
    defaults: PlantDefaults = NO_DEFAULTS

    kind: ClassVar[str] = "tf"
    TABLE_KEYS: ClassVar[tuple[str, ...]] = ("num", "den", *COMMON_KEYS, *UNIT_KEYS)
    REQUIRED: ClassVar[tuple[str, ...]] = ("num", "den")
    UNCERTAIN_PARAMETERS: ClassVar[dict[str, str | None]] = {"num": None, "den": None}
    DERIVATION_NOTE: ClassVar[str] = "the plant file's transfer function"

    def parameter_unit(self, field: str) -> str:
        """The coefficients' units in words (they depend on the power of s)."""
        return ("coefficient of s^k in the numerator of y/u (unit: output/input times s^k)" if field == "num"
                else "coefficient of s^k in the denominator (unit: s^k)")

    def parameter_bound(self, field: str, index: int) -> str | None:
        """Any real number, but a leading coefficient keeps its sign (never 0)."""
        return "nonzero" if index == 1 else self.UNCERTAIN_PARAMETERS[field]

    def __post_init__(self) -> None:
        den = floats("den", self.den, None, coefficient)
        num = floats("num", self.num, None, coefficient)
        if not den:
            raise InputError("den must have at least one coefficient")
        if den[0] == 0.0:
            raise InputError(f"den[1] (the leading denominator coefficient) must not be 0, got {list(den)!r}")
        check("plant_states", max(len(den) - 1, 1), "the denominator degree (len(den) - 1)")
        num_t = trim(np.array(num or (0.0,)))
        if not np.any(num_t):
            raise InputError(f"num must have a nonzero coefficient, got {list(num)!r}")
        if len(num_t) > len(den):
            raise InputError(f"the transfer function is improper: numerator degree {len(num_t) - 1} > denominator "
                             f"degree {len(den) - 1} (num {list(num)!r}, den {list(den)!r})")
        if len(num_t) == len(den):
            raise InputError(f"the transfer function has relative degree 0 (num and den of degree {len(den) - 1}): "
                             "the observer needs a strictly proper plant (relative degree >= 1)")
        object.__setattr__(self, "num", tuple(float(v) for v in num_t))
        object.__setattr__(self, "den", den)
        self._check_units()
        self._check_common()

    def with_parameters(self, values: Mapping[str, float]) -> TfPlant:
        """A copy with indexed coefficients changed: keys ``"num[1]"``, ``"den[2]"`` (1-based, descending powers)."""
        return with_parameters(self, values, ("num", "den"))

    def table(self) -> dict:
        """The ``[plant]`` table that describes this plant."""
        out: dict = {"kind": "tf", "num": list(self.num), "den": list(self.den)}
        out.update(self._common_table())
        out.update(input_unit=self.input_unit, output_unit=self.output_unit)
        return out

    def description(self) -> list[list[str]]:
        """The C header's plant lines: numerator and denominator with the units."""
        return [[f"tf: num = {_numbers(self.num)}", f"den = {_numbers(self.den)} (descending powers of s), "
                 f"{self.input_unit} to {self.output_unit}"]]

    def summary(self) -> str:
        """One line: order and relative degree."""
        return f"tf of order {len(self.den) - 1}, relative degree {self.relative_degree}"

    def physical_model(self) -> PhysicalModel:
        """The observable canonical form (:class:`CompanionStructure`) with limit and encoder."""
        A, B, _ = self.matrices()
        s = CompanionStructure(A.shape[0], self.input_limit is not None, self.encoder_counts is not None)
        return PhysicalModel(s, physical_values(self, [float(v) for v in (*A[:, 0], *B[:, 0])]))

    def linear(self) -> TfPlant:
        """The same transfer function without limit, quantisation and noise."""
        return dataclasses.replace(self, input_limit=None, encoder_counts=None, noise_std=0.0)

    def tf_coefficients(self, output: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Numerator (padded to deg den) and denominator coefficients, highest power first."""
        if output not in (None, 1):
            raise InputError(f"output must be 1 for a tf plant, got {output!r}")
        den = np.array(self.den)
        num = np.zeros(len(den) - 1)
        num[len(num) - len(self.num):] = self.num
        return num, den

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) of the observable canonical form of ``num/den`` (scaled by ``den[0]``), D = 0.

        Written out (python-control's ``tf2ss`` needs slycot for a balanced form and is slow to import); the
        tests compare its frequency response with the transfer function's.
        """
        den = np.array(self.den) / self.den[0]
        num, _ = self.tf_coefficients()
        num = num / self.den[0]
        n = len(den) - 1
        A = np.zeros((n, n))
        A[:, 0] = -den[1:]
        A[:-1, 1:] = np.eye(n - 1)
        B = num.reshape(n, 1).copy()
        C = np.zeros((1, n))
        C[0, 0] = 1.0
        A[A == 0.0] = 0.0
        return A, B, C
