"""Any strictly proper single-input single-output LTI plant as a state space x' = A x + B u, y = C x
(``kind = "ss"``).

The model is the realisation as given: margins, simulation and code generation read ``A``, ``B``, ``C``;
:meth:`SsPlant.frequency_response` solves ``(jωI − A) X = B`` per frequency; the relative degree and the
high-frequency gain come from the Markov parameters ``C A^k B``, the zeros from the Rosenbrock pencil. No expanded
polynomial enters unless asked for (:meth:`SsPlant.tf_coefficients`).

Examples
--------
>>> p = SsPlant(A=((0.0, 1.0), (0.0, -50.0)), B=((0.0,), (2500.0,)), C=((1.0, 0.0),))
>>> p.relative_degree, p.b, p.integrators
(2, 2500.0, 1)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._validate import InputError
from ..limits import check
from .base import COMMON_KEYS, NO_DEFAULTS, UNIT_KEYS, LinearPlant, PlantDefaults, coefficient

__all__ = ["SsPlant"]

_TINY = 1e-12
"""Relative size below which a Markov parameter or an eigenvalue counts as zero (rounding of the realisation)."""


def _matrix(name: str, value, rows: int | None, cols: int | None, shape: str) -> tuple[tuple[float, ...], ...]:
    """``value`` as a checked nested tuple of ``rows`` × ``cols`` floats (None: any count, at least 1)."""
    bad = InputError(f"{name} must be a nested list of {shape}, got {value!r}")
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or not len(value):
        raise bad
    if rows is not None and len(value) != rows:
        raise InputError(f"{name} must have {rows} row(s) ({shape}), got {len(value)}")
    out = []
    for i, row in enumerate(value):
        if isinstance(row, (str, bytes)) or not hasattr(row, "__len__"):
            raise bad
        want = len(value) if cols is None else cols
        if len(row) != want:
            raise InputError(f"{name} must be {shape}: row {i + 1} has {len(row)} value(s), expected {want}")
        out.append(tuple(coefficient(f"{name}[{i + 1}][{j + 1}]", v) for j, v in enumerate(row)))
    return tuple(out)


@dataclass(frozen=True)
class SsPlant(LinearPlant):
    """x' = A x + B u, y = C x (+ D u with D = 0): one input, one output, strictly proper; ``kind = "ss"``.

    Parameters
    ----------
    A : nested sequence of float
        n × n (1 <= n <= 24).
    B : nested sequence of float
        n × 1 (a column: ``[[b1], …, [bn]]``).
    C : nested sequence of float
        1 × n (a row: ``[[c1, …, cn]]``).
    D : nested sequence of float
        1 × 1, must be ``[[0]]`` (the observer needs a strictly proper plant).
    input_limit, encoder_counts, noise_std, measuring_range, input_unit, output_unit, defaults : see ``TfPlant``
    """

    A: tuple[tuple[float, ...], ...] = ((0.0, 1.0), (0.0, 0.0))
    B: tuple[tuple[float, ...], ...] = ((0.0,), (1.0,))
    C: tuple[tuple[float, ...], ...] = ((1.0, 0.0),)
    D: tuple[tuple[float, ...], ...] = ((0.0,),)
    input_limit: float | None = None
    encoder_counts: int | None = None
    noise_std: float = 0.0
    measuring_range: float | None = None
    input_unit: str = "N m"
    output_unit: str = "rad"
    defaults: PlantDefaults = NO_DEFAULTS

    kind: ClassVar[str] = "ss"
    TABLE_KEYS: ClassVar[tuple[str, ...]] = ("A", "B", "C", "D", *COMMON_KEYS, *UNIT_KEYS)
    REQUIRED: ClassVar[tuple[str, ...]] = ("A", "B", "C")

    def __post_init__(self) -> None:
        A = _matrix("A", self.A, None, None, "n × n (square)")
        n = len(A)
        check("plant_states", n, "the number of states (rows of A)")
        B = _matrix("B", self.B, n, 1, f"{n} × 1 (one input: [[b1], …, [b{n}]])")
        C = _matrix("C", self.C, 1, n, f"1 × {n} (one output: [[c1, …, c{n}]])")
        D = _matrix("D", self.D, 1, 1, "1 × 1")
        if D[0][0] != 0.0:
            raise InputError(f"D must be [[0]] (the observer needs a strictly proper plant, relative degree >= 1), "
                             f"got [[{D[0][0]:g}]]")
        for key, v in (("A", A), ("B", B), ("C", C), ("D", D)):
            object.__setattr__(self, key, v)
        self._markov()  # a zero transfer function is refused here
        self._check_units()
        self._check_common()

    def _markov(self) -> tuple[int, float]:
        """(relative degree r, C A^(r−1) B): the first Markov parameter above its rounding bound.

        The bound is the componentwise one of the product, ``8·n·r·ε·|C| |A|^(r−1) |B|`` (ε the float64 epsilon):
        a parameter below it cannot be told from an exact zero of the realisation."""
        A, B, C = self.matrices()
        n = A.shape[0]
        v, bound = B, np.abs(B)
        for r in range(1, n + 1):
            m = float((C @ v)[0, 0])
            if abs(m) > 8.0 * n * r * np.finfo(float).eps * float((np.abs(C) @ bound)[0, 0]):
                return r, m
            v, bound = A @ v, np.abs(A) @ bound
        raise InputError("the plant's transfer function C (sI − A)⁻¹ B is zero (no Markov parameter C A^k B is "
                         "nonzero): check B and C")

    def table(self) -> dict:
        """The ``[plant]`` table that describes this plant."""
        out: dict = {"kind": "ss", "A": [list(r) for r in self.A], "B": [list(r) for r in self.B],
                     "C": [list(r) for r in self.C], "D": [list(r) for r in self.D]}
        out.update(self._common_table())
        out.update(input_unit=self.input_unit, output_unit=self.output_unit)
        return out

    def linear(self) -> SsPlant:
        """The same plant without limit, quantisation and noise."""
        return dataclasses.replace(self, input_limit=None, encoder_counts=None, noise_std=0.0)

    def description(self) -> list[list[str]]:
        """The C header's plant lines: A, B, C row by row and the units."""
        rows = lambda m: "[" + ", ".join("[" + ", ".join(repr(v) for v in r) + "]" for r in m) + "]"  # noqa: E731
        return [[f"ss of order {len(self.A)}: A = {rows(self.A)}", f"B = {rows(self.B)}", f"C = {rows(self.C)}",
                 f"{self.input_unit} to {self.output_unit}"]]

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) as given (new arrays), D = 0."""
        return np.array(self.A, dtype=float), np.array(self.B, dtype=float), np.array(self.C, dtype=float)

    def frequency_response(self, w) -> np.ndarray:
        """G(jω) = C (jωI − A)⁻¹ B, one linear solve per frequency."""
        A, B, C = self.matrices()
        w = np.asarray(w, dtype=float)
        M = 1j * w.reshape(-1, 1, 1) * np.eye(A.shape[0]) - A
        X = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (M.shape[0], *B.shape)))
        return (C @ X)[:, 0, 0].reshape(w.shape)

    @property
    def relative_degree(self) -> int:
        """The index of the first nonzero Markov parameter C A^(r−1) B."""
        return self._markov()[0]

    @property
    def b(self) -> float:
        """High-frequency gain C A^(r−1) B."""
        return self._markov()[1]

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of A (those within rounding of 0 set to 0)."""
        A = self.matrices()[0]
        lam = np.linalg.eigvals(A).astype(complex)
        lam[np.abs(lam) <= _TINY * A.shape[0] * max(float(np.max(np.abs(A))), 1.0)] = 0.0
        return lam

    @property
    def zeros(self) -> np.ndarray:
        """Invariant zeros: the finite generalised eigenvalues of the pencil ([[A, B], [C, 0]], diag(I, 0))."""
        from scipy.linalg import eigvals

        A, B, C = self.matrices()
        n = A.shape[0]
        M = np.block([[A, B], [C, np.zeros((1, 1))]])
        N = np.zeros((n + 1, n + 1))
        N[:n, :n] = np.eye(n)
        lam = eigvals(M, N)
        lam = lam[np.isfinite(lam)]
        return lam[np.abs(lam) < 1e12 * max(float(np.max(np.abs(A))), 1.0)]

    @property
    def integrators(self) -> int:
        """Eigenvalues of A at 0 (within rounding)."""
        return int(np.sum(self.poles == 0.0))

    def tf_coefficients(self, output: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Expanded numerator (padded to deg den) and denominator from the poles, zeros and gain, highest power
        first (for the symbolic views and the tuner's polynomials; the model itself is :meth:`matrices`)."""
        if output not in (None, 1):
            raise InputError(f"output must be 1 for an ss plant, got {output!r}")
        den = np.real(np.poly(self.poles))
        z = self.zeros
        num = self.b * (np.real(np.poly(z)) if z.size else np.array([1.0]))
        full = np.zeros(len(den) - 1)
        full[len(full) - len(num):] = num
        return full, den
