"""What every plant kind gives: the abstract :class:`PlantBase`, the models' :class:`LinearPlant`, the
:class:`PlantDefaults` a plant file carries, and the validators the kinds share.

A kind is one class in one module of :mod:`eadrc.design.plants`: it sets :attr:`PlantBase.kind` (its ``kind``
string in a ``[plant]`` table), :attr:`PlantBase.TABLE_KEYS` and :attr:`PlantBase.REQUIRED`, and implements
:meth:`PlantBase.from_table`, :meth:`PlantBase.table`, :meth:`PlantBase.linear`,
:meth:`PlantBase.frequency_response` and :meth:`PlantBase.description`; a kind with a model derives from
:class:`LinearPlant` and gives :meth:`LinearPlant.matrices` (and :meth:`LinearPlant.tf_coefficients`).
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from .._validate import InputError, integer_at_least, nonnegative
from ..limits import LIMITS, check
from ._values import (  # noqa: F401 - the kinds'
    COMMON_KEYS,
    NO_DEFAULTS,
    UNIT_KEYS,
    PlantDefaults,
    coefficient,
    floats,
    nonnegative_coefficient,
    physical,
    positive_coefficient,
    trim,
    unit,
    with_parameters,
)

if TYPE_CHECKING:  # python-control is imported where it is used: it costs seconds at start-up
    import control

__all__ = ["PlantBase", "LinearPlant", "SignalLabels", "PlantDefaults", "NO_DEFAULTS", "PlantStructure",
           "PhysicalModel", "LinearStructure", "physical_values", "dot", "COMMON_KEYS"]

def dot(coeffs: Sequence, xs: Sequence):
    """``Σ coeffs[j]·xs[j]`` over the coefficients that are not the float 0 (a coefficient 1.0 adds ``xs[j]``
    itself; a symbol always counts); 0.0 if none."""
    out = None
    for c, x in zip(coeffs, xs, strict=True):
        if isinstance(c, (int, float)) and c == 0.0:
            continue
        term = x if isinstance(c, float) and c == 1.0 else c * x
        out = term if out is None else out + term
    return 0.0 if out is None else out


@dataclass(frozen=True)
class PlantStructure(ABC):
    """What a simulation graph of a plant fixes, apart from its parameter values: the size and which physical
    effects are present (their terms are in the graph or not). Plants of one structure share one parametric step
    function; :class:`PhysicalModel` pairs a structure with a plant's values.

    The right-hand side is written over scalar operations (``ops``: ``sin``, ``tanh``, ``clip``) and parameter
    entries that are floats or symbols (CasADi), so one definition serves the simulator's graph and plain floats.

    Attributes
    ----------
    n : int
        The size (discs of a chain, order of a linear model).
    limited, quantised : bool
        An input limit (the parameter ``input_limit``) and an encoder (``quantum``) are present.
    """

    n: int
    limited: bool = False
    quantised: bool = False

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the parameter entries, in order (1-based indices, as the plant's keys)."""
        return (*self.model_names(), *(("input_limit",) if self.limited else ()),
                *(("quantum",) if self.quantised else ()))

    def describe(self) -> str:
        """One phrase for error messages."""
        extras = [k for k, v in (("input limit", self.limited), ("encoder", self.quantised)) if v]
        return self.what() + "".join(f", {k}" for k in extras)

    def rhs(self, p: Sequence, x: Sequence, tau, load: Sequence, ops) -> list:
        """The state's time derivative for the parameter entries ``p`` (:attr:`names` order)."""
        m = len(self.model_names())
        lim = p[m] if self.limited else None
        u = tau if lim is None else ops.clip(tau, -lim, lim)
        return self.model_rhs(list(p[:m]), x, u, load, ops)

    @property
    @abstractmethod
    def sizes(self) -> tuple[int, int]:
        """(states, load inputs)."""

    @abstractmethod
    def model_names(self) -> tuple[str, ...]:
        """Names of the model's own parameter entries (before the limit and the quantum)."""

    @abstractmethod
    def what(self) -> str:
        """The model in a phrase (``tf of order 2``, ``3-disc chain, sensor 1, …``)."""

    @abstractmethod
    def model_rhs(self, p: list, x: Sequence, u, load: Sequence, ops) -> list:
        """The derivative with the limited input ``u`` and the model entries ``p``."""

    @abstractmethod
    def output(self, p: Sequence, x: Sequence):
        """The true measured output of the state ``x``."""

    def known_derivative(self, x: Sequence, f: Sequence, k: int):
        """y^(k) when it is a state or a derivative entry itself (a chain's ω and ω'), else None."""
        return None

    def traces(self, x: np.ndarray, y: np.ndarray, y_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The traces a simulation result keeps of the states ``x`` (M × states): the output and its rate (M × 1
        each; a chain: every disc's angle and speed)."""
        return y[:, None].copy(), y_dot[:, None].copy()

    def trace_names(self, n: int) -> tuple[str, ...]:
        """Names of the :meth:`traces` columns in a result's document (``n`` columns each)."""
        return ("y", "y_d1")


@dataclass(frozen=True)
class PhysicalModel:
    """A plant's model for simulation: its :class:`PlantStructure` and its parameter values (names order)."""

    structure: PlantStructure
    values: tuple[float, ...]


def physical_values(plant, model: Sequence[float]) -> tuple[float, ...]:
    """``model`` followed by the plant's input limit and quantum (2π/encoder_counts) when present."""
    lim = () if plant.input_limit is None else (plant.input_limit,)
    q = () if plant.encoder_counts is None else (2.0 * math.pi / plant.encoder_counts,)
    return (*model, *lim, *q)


@dataclass(frozen=True)
class LinearStructure(PlantStructure):
    """x' = A x + B (sat(u) + l1), y = C x with every entry of A, B, C a parameter (zpk, ss: one input disturbance).

    ``label`` names the kind in :meth:`describe`."""

    label: str = "ss"

    @property
    def sizes(self) -> tuple[int, int]:
        """(n, 1)."""
        return self.n, 1

    def model_names(self) -> tuple[str, ...]:
        """``A[i][j]``, ``B[i]``, ``C[j]`` (1-based)."""
        n = range(1, self.n + 1)
        return (*(f"A[{i}][{j}]" for i in n for j in n), *(f"B[{i}]" for i in n), *(f"C[{j}]" for j in n))

    def what(self) -> str:
        """``<label> of order n``."""
        return f"{self.label} of order {self.n}"

    def model_rhs(self, p: list, x: Sequence, u, load: Sequence, ops) -> list:
        """Row by row ``A[i]·x + B[i]·(u + l1)``."""
        n = self.n
        xs = [x[i] for i in range(n)]
        v = u + load[0]
        return [dot([*p[i * n:(i + 1) * n], p[n * n + i]], [*xs, v]) for i in range(n)]

    def output(self, p: Sequence, x: Sequence):
        """C x."""
        n = self.n
        return dot(list(p[n * n + n:n * n + 2 * n]), [x[i] for i in range(n)])


@dataclass(frozen=True)
class SignalLabels:
    """How figures name a plant's signals.

    Attributes
    ----------
    output, input : str
        The measured output's and the input's symbols (``y``, ``u``; a chain ``θk``, ``τ``).
    input_unit : str
        The input's unit as printed (a chain's ``N·m``).
    quantity : str
        The output axis' label with its unit (``output [rad/s]``; a chain ``angle [rad]``).
    traces : tuple of str
        Labels of the simulated output traces (``y``; a chain ``θ1 … θN``).
    tex_output, tex_input : str
        The symbols in TeX (``$y$``, ``$u$``; a chain ``$\\theta_k$``, ``$\\tau$``).
    """

    output: str
    input: str
    input_unit: str
    quantity: str
    traces: tuple[str, ...]
    tex_output: str
    tex_input: str


class PlantBase(ABC):
    """What every plant kind gives (:class:`~eadrc.design.plants.chain.Chain`, ``TfPlant``, ``FrdPlant``, …).

    Fields common to all (each kind is a frozen dataclass): ``input_limit`` (|u| bound in the input's unit, or
    None), ``encoder_counts``, ``noise_std``, ``measuring_range``, ``input_unit``, ``output_unit``, ``defaults``;
    properties :attr:`relative_degree`, :attr:`b` (the high-frequency gain, None without a model),
    :attr:`has_model`, :attr:`output_name`, :attr:`input_name`, :attr:`n_inputs`.

    A kind declares its ``[plant]`` table: :attr:`kind`, :attr:`TABLE_KEYS` (every key it takes),
    :attr:`REQUIRED`, :attr:`DATA_FILE` (True when ``file`` names a measured response the reader loads) and
    :meth:`from_table`.
    """

    kind: ClassVar[str] = ""
    TABLE_KEYS: ClassVar[tuple[str, ...]] = ()
    REQUIRED: ClassVar[tuple[str, ...]] = ()
    DATA_FILE: ClassVar[bool] = False
    has_model: ClassVar[bool] = True

    input_limit: float | None
    encoder_counts: int | None
    noise_std: float
    measuring_range: float | None
    input_unit: str
    output_unit: str
    defaults: PlantDefaults

    # -- the [plant] table -----------------------------------------------------------------------------------
    @classmethod
    def from_table(cls, args: dict, *, defaults: PlantDefaults = NO_DEFAULTS, response: tuple | None = None,
                   source: str = "") -> PlantBase:
        """The plant of a ``[plant]`` table's entries ``args`` (without ``kind``; lists already tuples, keys
        checked against :attr:`TABLE_KEYS`; ``response`` the measured data of a :attr:`DATA_FILE` kind)."""
        return cls(defaults=defaults, **args)

    @abstractmethod
    def table(self) -> dict:
        """The ``[plant]`` table that describes this plant (JSON outputs carry it as ``plant``)."""

    @abstractmethod
    def linear(self) -> PlantBase:
        """The same plant without the effects its linear model leaves out (limit, quantisation, noise, friction)."""

    @abstractmethod
    def description(self) -> list[str]:
        """Phrases describing the plant with its numbers (the C header's and the reports' plant lines)."""

    @abstractmethod
    def frequency_response(self, w) -> np.ndarray:
        """G(jω) at the frequencies ``w`` [rad/s] (complex array)."""

    def summary(self) -> str:
        """One line: what the plant is (the margins command's plant line)."""
        return f"{self.kind}, relative degree {self.relative_degree}"

    def derivation(self) -> dict:
        """The plant's transfer function as plain data (``eadrc derive``): ``kind``, ``name`` (``y/u``; a chain
        ``theta_k/tau``), the symbolic ``num_symbolic`` and ``den_symbolic`` (SymPy; None when not derived), ``num``
        and ``den`` with the plant's numbers (floats, highest power of s first; None without a model), ``values``
        (the symbols' numbers) and a ``note`` on how it was obtained."""
        return {"kind": self.kind, "name": "y/u", "num_symbolic": None, "den_symbolic": None, "num": None,
                "den": None, "values": {}, "note": ""}

    # -- signals ---------------------------------------------------------------------------------------------
    @property
    def output_name(self) -> str:
        """Name of the measured output signal (a chain: ``theta<sensor>``)."""
        return "y"

    @property
    def input_name(self) -> str:
        """Name of the input signal in generated code and figures (a chain: ``tau``)."""
        return "u"

    @property
    def signal_labels(self) -> SignalLabels:
        """How figures name the signals (:class:`SignalLabels`): ``y`` and ``u`` in the plant's units."""
        return SignalLabels("y", "u", self.input_unit, f"output [{self.output_unit}]", ("y",), "$y$", "$u$")

    @property
    def n_inputs(self) -> int:
        """Load points of the physical model (a chain: one torque per disc; else one input disturbance)."""
        return 1

    UNCERTAIN_PARAMETERS: ClassVar[dict[str, str | None]] = {}
    """The indexed parameters an ``[uncertainty]`` table may vary (:meth:`with_parameters`) and their physical
    range: "positive" (> 0), "nonnegative" (>= 0), "nonzero" (keeps its sign) or None (any real number)."""

    def parameter_bound(self, field: str, index: int) -> str | None:
        """The physical range of ``field[index]`` (1-based; :attr:`UNCERTAIN_PARAMETERS`)."""
        return self.UNCERTAIN_PARAMETERS[field]

    def parameter_unit(self, field: str) -> str:
        """The unit of an uncertain parameter ``field`` (:attr:`UNCERTAIN_PARAMETERS`), in words for reports."""
        raise InputError(f"a {self.kind} plant has no parameters to vary")

    input_disturbance: ClassVar[bool] = True
    """True when the model's one load enters at the input (an input disturbance); a chain has a load per disc."""

    def load_points_text(self) -> str:
        """What a load index may be, for error messages."""
        return f"1 (the input disturbance) for a {self.kind} plant"

    def load_name(self, point: int) -> str:
        """The name of load point ``point`` in reports (``input``; a chain: ``bottom``, ``top``, …)."""
        return "input"

    def load_points(self, given: Sequence[int] | None) -> tuple[int, ...]:
        """The load points of an experiment: ``given`` checked (None: every point, the last first)."""
        if given is not None and tuple(given) != (1,):
            raise InputError(f"load_discs must be (1,) for a {self.kind} plant (the input disturbance), got "
                             f"{list(given)!r}")
        return (1,)

    @property
    def relative_degree(self) -> int:
        """Denominator degree minus numerator degree of the measured output's transfer function."""
        raise NotImplementedError

    @property
    def b(self) -> float | None:
        """High-frequency gain (None: a measurement has no model)."""
        return None

    def margin_grid_frequencies(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(characteristic frequencies, measured frequencies) [rad/s] the tuner's margin grid refines around."""
        return (), ()

    def polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """The transfer function's numerator and denominator (highest power first, no leading zeros); empty arrays
        without a model."""
        return np.zeros(0), np.zeros(0)

    @property
    def builtin_name(self) -> str | None:
        """The built-in plant file (``ecp205a``, ``two-mass``, …) whose plant this is, its physical effects aside
        (``Plant()`` is ``ecp205a``); None for any other plant."""
        from ._builtin import builtin_name

        return builtin_name(self)

    # -- common behaviour ------------------------------------------------------------------------------------
    @property
    def torque_limit(self) -> float | None:
        """The actuator limit (:attr:`input_limit`; the name of the chain's torque)."""
        return self.input_limit

    def replace(self, **changes) -> PlantBase:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]

    def require_model(self, what: str) -> None:
        """Raise :class:`InputError` when the plant has no model (a measured response): ``what`` needs one."""
        if not self.has_model:
            from ._table import kinds

            models = ", ".join(repr(k) for k, c in kinds().items() if c.has_model)
            raise InputError(f"{what} needs a plant model; plant kind {self.kind!r} is a measured frequency "
                             f"response (give a plant with a model: kind {models})")

    def physical_model(self) -> PhysicalModel:
        """The model the simulator integrates (:class:`PhysicalModel`); a measurement has none (InputError)."""
        self.require_model("simulate")
        raise NotImplementedError

    def nonlinear_rates(self) -> tuple[float, ...]:
        """Rates [1/s] of the physical model's nonlinear terms the integrator must resolve (a chain: the smoothed
        Coulomb friction's slopes); none for a linear model."""
        return ()

    def energy(self, x: np.ndarray) -> np.ndarray:
        """Mechanical energy of states ``x`` (a chain's; other kinds have none: InputError)."""
        raise InputError(f"energy is defined for a chain plant, got kind {self.kind!r}")

    def _common_table(self) -> dict:
        out: dict = {}
        for key in ("input_limit", "encoder_counts"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        if self.noise_std:
            out["noise_std"] = self.noise_std
        if self.measuring_range is not None:
            out["measuring_range"] = self.measuring_range
        return out

    def _check_common(self) -> None:
        if self.input_limit is not None:
            object.__setattr__(self, "input_limit", physical("input_limit", self.input_limit))
        if self.encoder_counts is not None:
            integer_at_least("encoder_counts", self.encoder_counts, 1)
        object.__setattr__(self, "noise_std", nonnegative("noise_std", self.noise_std))
        if self.measuring_range is not None:
            object.__setattr__(self, "measuring_range",
                               float(check("e_max", self.measuring_range, "measuring_range")))
        if not isinstance(self.defaults, PlantDefaults):
            raise InputError(f"defaults must be a PlantDefaults, got {self.defaults!r}")

    def _check_units(self) -> None:
        object.__setattr__(self, "input_unit", unit("input_unit", self.input_unit))
        object.__setattr__(self, "output_unit", unit("output_unit", self.output_unit))

    @property
    def e_max(self) -> float:
        """Default plausibility bound of the controller's input e: :attr:`measuring_range`, else the largest value of
        the limits table (no bound beyond finiteness)."""
        mr = self.measuring_range
        return float(mr) if mr is not None else float(LIMITS["e_max"].hi)


class LinearPlant(PlantBase):
    """A plant with a linear model: state space, transfer function, poles (chain, tf, zpk, ss)."""

    @abstractmethod
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Numeric (A, B, C) of the linear model from the input to the measured output (D = 0)."""

    @abstractmethod
    def tf_coefficients(self, output: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Numerator (padded to deg den) and denominator coefficients, highest power first."""

    def frequency_response(self, w) -> np.ndarray:
        """G(jω) at the frequencies ``w`` [rad/s] (complex array) from the polynomial coefficients."""
        num, den = self.tf_coefficients()
        s = 1j * np.asarray(w, dtype=float)
        return np.polyval(num, s) / np.polyval(den, s)

    @property
    def relative_degree(self) -> int:
        """Denominator degree minus numerator degree of the measured output's transfer function."""
        num, den = self.tf_coefficients()
        return len(trim(den)) - len(trim(num))

    @property
    def b(self) -> float:
        """High-frequency gain: the ratio of the leading coefficients of G(s) (1/J1 for a collocated chain)."""
        num, den = self.tf_coefficients()
        return float(trim(num)[0] / trim(den)[0])

    @property
    def poles(self) -> np.ndarray:
        """Open-loop poles (roots of the denominator; exact zeros kept as 0)."""
        _, den = self.tf_coefficients()
        den = trim(den)
        k = self.integrators
        rest = den[: len(den) - k]
        return np.concatenate([np.roots(rest), np.zeros(k)]) if len(rest) > 1 else np.zeros(k, complex)

    @property
    def zeros(self) -> np.ndarray:
        """Open-loop zeros of the measured output's transfer function."""
        num, _ = self.tf_coefficients()
        num = trim(num)
        return np.roots(num) if len(num) > 1 else np.zeros(0)

    @property
    def integrators(self) -> int:
        """Open-loop poles at s = 0 (exact zeros of the denominator's trailing coefficients)."""
        _, den = self.tf_coefficients()
        den = trim(den)
        k = 0
        while k < len(den) - 1 and den[len(den) - 1 - k] == 0.0:
            k += 1
        return k

    @property
    def unstable_poles(self) -> int:
        """Open-loop poles with a positive real part."""
        p = self.poles
        return int(np.sum(np.real(p) > 1e-12 * max(1.0, float(np.max(np.abs(p), initial=0.0)))))

    def characteristic_frequencies(self) -> tuple[float, ...]:
        """|p| and |z| of the nonzero open-loop poles and zeros [rad/s], ascending, without repeats (grids
        refine around them)."""
        vals = np.abs(np.concatenate([self.poles, self.zeros]))
        vals = np.unique(np.round(vals[vals > 0], 12))
        return tuple(float(v) for v in vals)

    DERIVATION_NOTE: ClassVar[str] = "the transfer function expanded from the plant file's model (its numbers)"
    """How :meth:`derivation` obtained the transfer function."""

    def derivation(self) -> dict:
        """:meth:`PlantBase.derivation` with the numbers of :meth:`tf_coefficients`."""
        out = super().derivation()
        num, den = self.tf_coefficients()
        nz = next(i for i, v in enumerate(num) if v != 0.0)
        out["num"], out["den"] = [float(v) for v in num[nz:]], [float(v) for v in den]
        out["note"] = self.DERIVATION_NOTE
        return out

    def polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`tf_coefficients` without leading zeros (a zero numerator keeps its last entry)."""
        num, den = self.tf_coefficients()
        num, den = np.asarray(num, float), np.asarray(den, float)
        return np.trim_zeros(num, "f") if np.any(num) else num[-1:], np.trim_zeros(den, "f")

    def margin_grid_frequencies(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The poles' and zeros' magnitudes (:meth:`characteristic_frequencies`), no measured points."""
        return self.characteristic_frequencies(), ()

    def summary(self) -> str:
        """One line: kind, order and relative degree."""
        return f"{self.kind} of order {self.matrices()[0].shape[0]}, relative degree {self.relative_degree}"

    def physical_model(self) -> PhysicalModel:
        """``x' = A x + B (sat(u) + l1)``, ``y = C x`` of :meth:`matrices` (:class:`LinearStructure`)."""
        A, B, C = self.matrices()
        s = LinearStructure(A.shape[0], self.input_limit is not None, self.encoder_counts is not None, self.kind)
        return PhysicalModel(s, physical_values(self, [float(v) for v in (*A.ravel(), *B[:, 0], *C[0])]))

    def state_space(self, output: int | None = None) -> control.StateSpace:
        """The linear model as a python-control ``StateSpace`` from the input ``tau`` to ``y`` (a chain: the
        disc ``output``, default the sensor's; signal ``theta<k>``)."""
        import control

        A, B, C = self.matrices() if output is None else self._matrices_for(output)
        return control.ss(A, B, C, 0.0, inputs="tau", outputs=self._output_name(output), name="Gp")

    def transfer_function(self, output: int | None = None) -> control.TransferFunction:
        """The measured output's (or disc ``output``'s) transfer function as a python-control object."""
        import control

        num, den = self.tf_coefficients(output)
        return control.tf(trim(num), trim(den), inputs="tau", outputs=self._output_name(output), name="Gp")

    def _matrices_for(self, output: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if output != 1:
            raise InputError(f"output must be 1 for a {self.kind} plant, got {output!r}")
        return self.matrices()

    def _output_name(self, output: int | None) -> str:
        return "y"
