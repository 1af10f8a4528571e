"""Plant descriptions: lumped torsional chains (the ECP 205a is one), transfer functions, measured responses.

Three kinds, one interface (:class:`PlantBase`): :class:`Chain` (N inertias on springs, disc 1 driven, any disc
measured, with the physical effects of the simulator), :class:`TfPlant` (any strictly proper LTI transfer
function) and :class:`FrdPlant` (a measured frequency response: margins only). :func:`from_table` reads the
``[plant]`` table of a plant file (:data:`TABLE_KEYS`), :func:`from_control` a python-control object; a plant
carries :class:`PlantDefaults` (the ECP 205a: :data:`ECP205A_DEFAULTS`), so no ECP 205a number becomes the
default of another plant. :func:`Plant` is the ECP 205a chain in the paper's parameter names.

The ECP 205a's linear model is eq. (1) of the paper with the viscous friction ``c_i`` of Appendix A:

    J1 θ1'' + c1 θ1' + κ1 (θ1 − θ2)             = τ
    J2 θ2'' + c2 θ2' − κ1 θ1 + (κ1+κ2) θ2 − κ2 θ3 = 0
    J3 θ3'' + c3 θ3' − κ2 (θ2 − θ3)             = 0

State order everywhere: ``[θ1, θ2, θ3, θ1', θ2', θ3']``; input τ; output θ1.

Appendix A as printed agrees with the derivation term by term once the stray commas inside ``a43``,
``a44`` and ``a45`` (typesetting artefacts: each coefficient is one sum) are read as ``+``; ``D(s)`` has no
constant term (rigid-body mode). :func:`appendix_a_coefficients` holds the printed form and
``tests/test_plant.py`` compares it with :func:`symbolic_transfer_functions` coefficient by coefficient.

Examples
--------
>>> p = Plant()
>>> [round(w, 1) for w in p.modes().frequencies]
[0.0, 26.0, 55.1]
>>> two = Chain(inertias=(0.0037, 0.0011), stiffness=(1.3,))
>>> two.relative_degree, round(two.b, 2)
(2, 270.27)
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from ._validate import InputError, finite, integer_at_least, nonnegative, positive
from .limits import LIMITS, check

if TYPE_CHECKING:  # python-control and SymPy are imported where they are used: they cost seconds at start-up
    import control
    import sympy as sp

__all__ = [
    "Plant",
    "PlantBase",
    "LinearPlant",
    "Chain",
    "TfPlant",
    "FrdPlant",
    "AnyPlant",
    "PlantDefaults",
    "NO_DEFAULTS",
    "ECP205A_DEFAULTS",
    "TABLE_KEYS",
    "DEFAULTS_KEYS",
    "from_table",
    "defaults_from_table",
    "from_control",
    "as_plant",
    "chain_symbols",
    "chain_transfer_function",
    "Modes",
    "SYMBOLS",  # noqa: F822 - module __getattr__
    "symbolic_matrices",
    "symbolic_transfer_functions",
    "appendix_a_coefficients",
    "reduced_disturbance",
]

_NAMES = ("J_1", "J_2", "J_3", "kappa_1", "kappa_2", "c_1", "c_2", "c_3")


@cache
def _symbols() -> tuple[sp.Symbol, ...]:
    """``s, J_1, J_2, J_3, kappa_1, kappa_2, c_1, c_2, c_3`` (SymPy imported on first use)."""
    import sympy as sp

    return (sp.Symbol("s"), *sp.symbols("J_1 J_2 J_3", positive=True), *sp.symbols("kappa_1 kappa_2", positive=True),
            *sp.symbols("c_1 c_2 c_3", nonnegative=True))


_MODULE_SYMBOLS = ("s", "J1", "J2", "J3", "K1", "K2", "C1", "C2", "C3")


def __getattr__(name: str):
    """``SYMBOLS`` (name → SymPy symbol of the plant's parameters) and the symbols ``s, J1, J2, J3, K1, K2, C1, C2,
    C3``, created when first asked for."""
    if name == "SYMBOLS":
        return dict(zip(_NAMES, _symbols()[1:], strict=True))
    if name in _MODULE_SYMBOLS:
        return _symbols()[_MODULE_SYMBOLS.index(name)]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class Modes:
    """Modal analysis of an undamped chain.

    Attributes
    ----------
    frequencies : tuple of float
        Natural frequencies [rad/s], ascending; the first is the rigid-body mode (0).
    shapes : numpy.ndarray
        Mode shapes as columns (N × N), each scaled so that its largest-magnitude entry is +1.
    antiresonances : tuple of float
        Antiresonance frequencies of θ_sensor/τ [rad/s], ascending (zeros of the undamped numerator).
    """

    frequencies: tuple[float, ...]
    shapes: np.ndarray
    antiresonances: tuple[float, ...]


@dataclass(frozen=True)
class PlantDefaults:
    """What a plant's description says about the designs and experiments made for it (all optional).

    A built-in plant file carries these in its ``[defaults]`` table; for a plant without them every value the
    commands need is required or follows the plant by a documented rule, never an ECP 205a number.

    Attributes
    ----------
    wc, wo : float or None
        Start design bandwidths [rad/s].
    wr : tuple of float or None
        Identified resonant frequencies [rad/s] (the RESO's ω̂_r).
    reference_amplitude : float or None
        Amplitude of the experiments' sinusoidal reference, in the output's unit.
    reference_hz : float or None
        Its frequency [Hz] (None: ω_r/2π of the design).
    load : float or None
        The experiments' load step (Exp3: on every disc in turn), in the input's unit.
    tune : tuple of (str, object) pairs
        Defaults of the tuner's fields (``wo_range``, ``w_d``, ``noise_corner``, …) for this plant.
    design_label : str or None
        What the start design of these defaults is called in reports and figures (the ECP 205a: "hand tuning
        (paper)"); None: it is just the "start design".
    """

    wc: float | None = None
    wo: float | None = None
    wr: tuple[float, ...] | None = None
    reference_amplitude: float | None = None
    reference_hz: float | None = None
    load: float | None = None
    tune: tuple[tuple[str, object], ...] = ()
    design_label: str | None = None

    def tune_value(self, key: str, fallback: object = None) -> object:
        """The tuner default ``key`` of this plant, else ``fallback``."""
        return dict(self.tune).get(key, fallback)


NO_DEFAULTS = PlantDefaults()


def _floats(name: str, values, n: int | None, check_value) -> tuple[float, ...]:
    """``values`` as a tuple of checked floats (``n`` of them when given)."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise InputError(f"{name} must be a list of numbers, got {values!r}")
    vals = tuple(values)
    if n is not None and len(vals) != n:
        raise InputError(f"{name} must have {n} values, got {len(vals)}")
    return tuple(check_value(f"{name}[{i + 1}]", v) for i, v in enumerate(vals))


def _coefficient(name: str, v) -> float:
    return float(check("plant_coefficient", finite(name, v) if not isinstance(v, bool) else v, name))


def _positive_coefficient(name: str, v) -> float:
    return _coefficient(name, positive(name, v) if not isinstance(v, bool) else v)


def _physical(name: str, v) -> float:
    """A positive physical parameter within ``LIMITS["plant_parameter"]`` (inertia, stiffness, limit)."""
    return float(check("plant_parameter", positive(name, v) if not isinstance(v, bool) else v, name))


def _nonnegative_coefficient(name: str, v) -> float:
    return _coefficient(name, nonnegative(name, v) if not isinstance(v, bool) else v)


def _unit(name: str, v: str) -> str:
    if not isinstance(v, str) or not v or len(v) > 16 or not v.isprintable() or "*/" in v:
        raise InputError(f"{name} must be a short unit name (1-16 printable characters), got {v!r}")
    return v


def _label(name: str, v: object) -> str:
    if not isinstance(v, str) or not v or len(v) > 40 or not v.isprintable() or "*/" in v:
        raise InputError(f"{name} must be a short name (1-40 printable characters), got {v!r}")
    return v


def _trim(c: np.ndarray) -> np.ndarray:
    """Polynomial coefficients without leading exact zeros (at least one entry)."""
    nz = np.flatnonzero(c != 0.0)
    return c[nz[0]:] if nz.size else c[-1:]


def _with_parameters(plant, values: Mapping[str, float], fields: Sequence[str]):
    """``plant`` with the entries ``"field[i]"`` (1-based) of ``values`` replaced (validated again)."""
    lists = {f: list(getattr(plant, f)) for f in fields}
    for key, v in values.items():
        name, _, rest = str(key).partition("[")
        if name not in lists or not rest.endswith("]") or not rest[:-1].isdigit():
            raise InputError(f"unknown parameter {key!r} of a {plant.kind} plant (allowed: "
                             f"{', '.join(f + '[i]' for f in fields)})")
        i = int(rest[:-1])
        if not 1 <= i <= len(lists[name]):
            raise InputError(f"parameter {key!r}: index out of range, {name} has {len(lists[name])} values "
                             f"(1-based)")
        lists[name][i - 1] = v
    return dataclasses.replace(plant, **{f: tuple(v) for f, v in lists.items()})


class PlantBase:
    """What every plant description offers (:class:`Chain`, :class:`TfPlant`, :class:`FrdPlant`).

    Attributes common to all: ``kind``, ``input_limit`` (|u| bound in the input's unit, or None), ``encoder_counts``,
    ``noise_std``, ``measuring_range``, ``input_unit``, ``output_unit``, ``defaults``; properties
    :attr:`relative_degree`, :attr:`b` (the high-frequency gain, None without a model), :attr:`has_model`.
    """

    kind: str = ""
    has_model: bool = True

    @property
    def torque_limit(self) -> float | None:
        """The actuator limit (:attr:`input_limit`; the name of the chain's torque)."""
        return self.input_limit  # type: ignore[attr-defined]

    def replace(self, **changes) -> PlantBase:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]

    def require_model(self, what: str) -> None:
        """Raise :class:`InputError` when the plant has no model (a measured response): ``what`` needs one."""
        if not self.has_model:
            raise InputError(f"{what} needs a plant model; plant kind {self.kind!r} is a measured frequency "
                             "response (give a kind 'chain' or 'tf' plant)")

    def frequency_response(self, w) -> np.ndarray:
        """G(jω) at the frequencies ``w`` [rad/s] (complex array)."""
        num, den = self.tf_coefficients()  # type: ignore[attr-defined]
        s = 1j * np.asarray(w, dtype=float)
        return np.polyval(num, s) / np.polyval(den, s)

    def _common_table(self) -> dict:
        out: dict = {}
        for key in ("input_limit", "encoder_counts"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        if self.noise_std:  # type: ignore[attr-defined]
            out["noise_std"] = self.noise_std  # type: ignore[attr-defined]
        if self.measuring_range is not None:  # type: ignore[attr-defined]
            out["measuring_range"] = self.measuring_range  # type: ignore[attr-defined]
        return out

    def _check_common(self) -> None:
        if self.input_limit is not None:  # type: ignore[attr-defined]
            object.__setattr__(self, "input_limit", _physical("input_limit", self.input_limit))
        if self.encoder_counts is not None:  # type: ignore[attr-defined]
            integer_at_least("encoder_counts", self.encoder_counts, 1)  # type: ignore[attr-defined]
        object.__setattr__(self, "noise_std", nonnegative("noise_std", self.noise_std))  # type: ignore[attr-defined]
        if self.measuring_range is not None:  # type: ignore[attr-defined]
            object.__setattr__(self, "measuring_range",
                               float(check("e_max", self.measuring_range, "measuring_range")))
        if not isinstance(self.defaults, PlantDefaults):  # type: ignore[attr-defined]
            raise InputError(f"defaults must be a PlantDefaults, got {self.defaults!r}")  # type: ignore[attr-defined]

    @property
    def e_max(self) -> float:
        """Default plausibility bound of the controller's input e: :attr:`measuring_range`, else the largest value of
        the limits table (no bound beyond finiteness)."""
        mr = self.measuring_range  # type: ignore[attr-defined]
        return float(mr) if mr is not None else float(LIMITS["e_max"].hi)


class LinearPlant(PlantBase):
    """A plant with a linear model (:class:`Chain`, :class:`TfPlant`): state space, transfer function, poles."""

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - abstract
        raise NotImplementedError

    def tf_coefficients(self, output: int | None = None) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    @property
    def relative_degree(self) -> int:
        """Denominator degree minus numerator degree of the measured output's transfer function."""
        num, den = self.tf_coefficients()
        return len(_trim(den)) - len(_trim(num))

    @property
    def b(self) -> float:
        """High-frequency gain: the ratio of the leading coefficients of G(s) (1/J1 for a collocated chain)."""
        num, den = self.tf_coefficients()
        return float(_trim(num)[0] / _trim(den)[0])

    @property
    def poles(self) -> np.ndarray:
        """Open-loop poles (roots of the denominator; exact zeros kept as 0)."""
        _, den = self.tf_coefficients()
        den = _trim(den)
        k = 0
        while k < len(den) - 1 and den[len(den) - 1 - k] == 0.0:
            k += 1
        rest = den[: len(den) - k]
        return np.concatenate([np.roots(rest), np.zeros(k)]) if len(rest) > 1 else np.zeros(k, complex)

    @property
    def integrators(self) -> int:
        """Open-loop poles at s = 0 (exact zeros of the denominator's trailing coefficients)."""
        _, den = self.tf_coefficients()
        den = _trim(den)
        k = 0
        while k < len(den) - 1 and den[len(den) - 1 - k] == 0.0:
            k += 1
        return k

    @property
    def unstable_poles(self) -> int:
        """Open-loop poles with a positive real part."""
        return int(np.sum(np.real(self.poles) > 1e-12 * max(1.0, float(np.max(np.abs(self.poles), initial=0.0)))))

    def characteristic_frequencies(self) -> tuple[float, ...]:
        """|p| and |z| of the nonzero open-loop poles and zeros [rad/s], ascending, without repeats (grids
        refine around them)."""
        num, _ = self.tf_coefficients()
        num = _trim(num)
        zeros = np.roots(num) if len(num) > 1 else np.zeros(0)
        vals = np.abs(np.concatenate([self.poles, zeros]))
        vals = np.unique(np.round(vals[vals > 0], 12))
        return tuple(float(v) for v in vals)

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
        return control.tf(_trim(num), _trim(den), inputs="tau", outputs=self._output_name(output), name="Gp")

    def _matrices_for(self, output: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if output != 1:
            raise InputError(f"output must be 1 for a {self.kind} plant, got {output!r}")
        return self.matrices()

    def _output_name(self, output: int | None) -> str:
        return "y"


@dataclass(frozen=True)
class Chain(LinearPlant):
    """N lumped inertias on torsional springs, disc 1 driven (the ECP 205a is N = 3); ``kind = "chain"``.

    Model (state ``[θ_1 … θ_N, θ_1' … θ_N']``, input τ on disc 1, output θ_sensor)::

        J θ'' + (C_g + C_k) θ' + K θ = e_1 τ

    with ``J = diag(inertias)``, ``C_g = diag(damping)`` (viscous friction of each disc to ground), ``K`` and
    ``C_k`` the tridiagonal stiffness and damping of the springs (``stiffness``, ``coupling_damping``).

    Parameters
    ----------
    inertias : sequence of float
        N inertias [kg·m²], each > 0 (1 <= N <= 12).
    stiffness : sequence of float
        N − 1 spring stiffnesses [N·m/rad], each > 0.
    damping : sequence of float or None
        N viscous frictions to ground [N·m·s/rad], >= 0 (None: zeros).
    coupling_damping : sequence of float or None
        N − 1 dampings inside the springs [N·m·s/rad], >= 0 (None: zeros).
    sensor : int
        1-based index of the measured disc (default 1, collocated).
    input_limit : float or None
        Actuator limit |τ| <= input_limit [N·m]; None = unlimited.
    coulomb : sequence of float or None
        Coulomb friction torque per disc [N·m], >= 0 (physical model only; None: zeros).
    cogging_amplitude, cogging_harmonic, cogging_phase : float, int, float
        Cogging torque ``k_c·sin(n·θ1 + φ)`` on disc 1 [N·m], n >= 1, φ [rad] (physical model only).
    ripple_fraction : float
        Torque-ripple fraction in [0, 1) (physical model only).
    encoder_counts : int or None
        Encoder counts per revolution of the measured disc (quantisation); None = ideal sensor.
    noise_std : float
        Standard deviation of white sensor noise [rad], >= 0.
    measuring_range : float or None
        Largest |e| [rad] a healthy measurement can show (the controller's default plausibility bound e_max); the
        ECP 205a: 20π rad, ten revolutions (see :func:`Plant`). None: no bound beyond finiteness.
    defaults : PlantDefaults
        Design and experiment defaults that belong to this plant (built-in plants).
    """

    inertias: tuple[float, ...] = (0.0037, 0.0011, 0.0011)
    stiffness: tuple[float, ...] = (1.3, 1.2)
    damping: tuple[float, ...] | None = None
    coupling_damping: tuple[float, ...] | None = None
    sensor: int = 1
    input_limit: float | None = None
    coulomb: tuple[float, ...] | None = None
    cogging_amplitude: float = 0.0
    cogging_harmonic: int = 6
    cogging_phase: float = 0.0
    ripple_fraction: float = 0.0
    encoder_counts: int | None = None
    noise_std: float = 0.0
    measuring_range: float | None = 20.0 * math.pi
    defaults: PlantDefaults = NO_DEFAULTS

    kind = "chain"

    def __post_init__(self) -> None:
        J = _floats("inertias", self.inertias, None, _physical)
        n = len(J)
        check("discs", n, "the number of inertias")
        set_ = object.__setattr__
        set_(self, "inertias", J)
        set_(self, "stiffness", _floats("stiffness", self.stiffness, n - 1, _physical))
        zeros = (0.0,) * n
        set_(self, "damping", _floats("damping", zeros if self.damping is None else self.damping, n,
                                      _nonnegative_coefficient))
        set_(self, "coupling_damping", _floats("coupling_damping", zeros[1:] if self.coupling_damping is None
                                               else self.coupling_damping, n - 1, _nonnegative_coefficient))
        set_(self, "coulomb", _floats("coulomb", zeros if self.coulomb is None else self.coulomb, n,
                                      _nonnegative_coefficient))
        if isinstance(self.sensor, bool) or not isinstance(self.sensor, int) or not 1 <= self.sensor <= n:
            raise InputError(f"sensor must be a disc index in [1, {n}] (1-based), got {self.sensor!r}")
        set_(self, "cogging_amplitude", _nonnegative_coefficient("cogging_amplitude", self.cogging_amplitude))
        integer_at_least("cogging_harmonic", self.cogging_harmonic, 1)
        set_(self, "cogging_phase", finite("cogging_phase", self.cogging_phase))
        r = finite("ripple_fraction", self.ripple_fraction)
        if not 0.0 <= r < 1.0:
            raise InputError(f"ripple_fraction must be in [0, 1), got {self.ripple_fraction!r}")
        set_(self, "ripple_fraction", r)
        self._check_common()

    # -- the paper's parameter names (J1, kappa1, c1, torque_limit) ------------------------------------------
    _PAPER_NAMES = {"J": "inertias", "kappa": "stiffness", "c": "damping"}

    def __getattr__(self, name: str):
        """``J<i>``, ``kappa<i>``, ``c<i>`` (1-based): the paper's names of inertias, stiffness and damping."""
        field_ = self._paper_field(name)
        if field_ is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        key, i = field_
        vals = object.__getattribute__(self, key)
        if not 1 <= i <= len(vals):
            raise AttributeError(f"chain of {len(self.inertias)} discs has no {name}")
        return vals[i - 1]

    @classmethod
    def _paper_field(cls, name: str) -> tuple[str, int] | None:
        for prefix, key in cls._PAPER_NAMES.items():
            rest = name[len(prefix):]
            if name.startswith(prefix) and rest.isdigit() and not rest.startswith("0"):
                return key, int(rest)
        return None

    def replace(self, **changes) -> Chain:
        """A copy with some fields changed (validated again); also by the paper's names (``J1=…``, ``kappa2=…``,
        ``c3=…``, ``torque_limit=…``)."""
        values = {}
        for name, v in list(changes.items()):
            f = self._paper_field(name)
            if f is not None:
                values[f"{f[0]}[{f[1]}]"] = v
                del changes[name]
        if "torque_limit" in changes:
            changes["input_limit"] = changes.pop("torque_limit")
        out = dataclasses.replace(self, **changes)
        return out.with_parameters(values) if values else out

    def with_parameters(self, values: Mapping[str, float]) -> Chain:
        """A copy with indexed parameters changed: keys ``"inertias[1]"``, ``"stiffness[2]"``, ``"damping[3]"``,
        ``"coupling_damping[1]"``, ``"coulomb[2]"`` (1-based), as in the ``[uncertainty]`` table."""
        return _with_parameters(self, values, ("inertias", "stiffness", "damping", "coupling_damping", "coulomb"))

    # -- sizes and names -----------------------------------------------------------------------------------
    @property
    def n_discs(self) -> int:
        """Number of inertias N."""
        return len(self.inertias)

    input_unit = "N m"
    output_unit = "rad"

    def _output_name(self, output: int | None) -> str:
        return f"theta{self.sensor if output is None else output}"

    def table(self) -> dict:
        """The ``[plant]`` table that describes this plant (JSON outputs carry it as ``plant``)."""
        out: dict = {"kind": "chain", "inertias": list(self.inertias), "stiffness": list(self.stiffness),
                     "damping": list(self.damping), "coupling_damping": list(self.coupling_damping),
                     "sensor": self.sensor}
        out.update(self._common_table())
        if any(self.coulomb):
            out["coulomb"] = list(self.coulomb)
        if self.cogging_amplitude:
            out.update(cogging_amplitude=self.cogging_amplitude, cogging_harmonic=self.cogging_harmonic,
                       cogging_phase=self.cogging_phase)
        if self.ripple_fraction:
            out["ripple_fraction"] = self.ripple_fraction
            out.setdefault("cogging_harmonic", self.cogging_harmonic)
            out.setdefault("cogging_phase", self.cogging_phase)
        return out

    def linear(self) -> Chain:
        """The same chain without the physical effects (friction, cogging, ripple, limit, sensor)."""
        return dataclasses.replace(self, coulomb=None, cogging_amplitude=0.0, ripple_fraction=0.0, input_limit=None,
                                   encoder_counts=None, noise_std=0.0)

    # -- numbers -------------------------------------------------------------------------------------------
    def _stiffness_matrix(self, k: Sequence[float]) -> np.ndarray:
        n = self.n_discs
        K = np.zeros((n, n))
        for i, ki in enumerate(k):
            K[i, i] += ki
            K[i + 1, i + 1] += ki
            K[i, i + 1] -= ki
            K[i + 1, i] -= ki
        return K

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Numeric (A, B, C) of the linear model, state ``[θ_1 … θ_N, θ_1' … θ_N']``, output θ_sensor.

        ``A = [[0, I], [−J⁻¹K, −J⁻¹(C_g + C_k)]]``, ``B = e_{N+1}/J1``, ``C = e_sensorᵀ`` from the numbers (no SymPy);
        the tests compare them with :func:`symbolic_matrices` evaluated at the ECP 205a.
        """
        return self._matrices_for(self.sensor)

    def _matrices_for(self, output: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = self.n_discs
        if isinstance(output, bool) or not isinstance(output, int) or not 1 <= output <= n:
            raise InputError(f"output must be a disc index in [1, {n}], got {output!r}")
        J = np.array(self.inertias)
        K = self._stiffness_matrix(self.stiffness)
        Cm = np.diag(self.damping) + self._stiffness_matrix(self.coupling_damping)
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -K / J[:, None]
        A[n:, n:] = -Cm / J[:, None]
        A[A == 0.0] = 0.0  # no −0.0 entries
        B = np.zeros((2 * n, 1))
        B[n, 0] = 1.0 / J[0]
        C = np.zeros((1, 2 * n))
        C[0, output - 1] = 1.0
        return A, B, C

    def tf_coefficients(self, output: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """θ_output/τ (default the sensor's disc) as numerator and denominator coefficients, highest power first.

        ``D(s) = det(J s² + C s + K)`` and the numerator the cofactor of the driven disc, both by the recurrence of
        a tridiagonal determinant in polynomial arithmetic (numbers only). For the three-disc chain without spring
        damping these are the polynomials of eq. (38) (Appendix A; ``tests/test_plant.py`` compares them). The
        numerator keeps its leading zeros to the denominator's length minus one.
        """
        num_f, den_f = self._tf_fractions(self.sensor if output is None else output)
        den = np.array([float(v) for v in den_f])
        num = _trim(np.array([float(v) for v in num_f]))
        full = np.zeros(len(den) - 1)
        full[len(full) - len(num):] = num
        return full, den

    @property
    def b(self) -> float:
        """High-frequency gain: ratio of the leading coefficients, in exact arithmetic (1/J1 for a collocated
        chain, correctly rounded)."""
        num_f, den_f = self._tf_fractions(self.sensor)
        lead = next(v for v in num_f if v != 0)
        return float(lead / den_f[0])

    def _tf_fractions(self, k: int) -> tuple[list[Fraction], list[Fraction]]:
        """Numerator and denominator of θ_k/τ as exact rationals of the parameters' float values."""
        n = self.n_discs
        if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= n:
            raise InputError(f"output must be a disc index in [1, {n}], got {k!r}")
        # exact rational arithmetic on the floats' values (N <= 12: cheap): exact zeros stay exact (the free
        # chain's D(0) = det K = 0, the integrators count them) and each coefficient is rounded once
        J, kap, cg, ck = ([Fraction(v) for v in vals] for vals in (self.inertias, self.stiffness, self.damping,
                                                                   self.coupling_damping))
        zero = Fraction(0)

        def mul(a: list, b: list) -> list:
            out = [zero] * (len(a) + len(b) - 1)
            for i, x in enumerate(a):
                for j, y in enumerate(b):
                    out[i + j] += x * y
            return out

        def sub(a: list, b: list) -> list:
            m = max(len(a), len(b))
            a, b = [zero] * (m - len(a)) + a, [zero] * (m - len(b)) + b
            return [x - y for x, y in zip(a, b, strict=True)]

        def diag(i: int) -> list:
            kk = (kap[i - 1] if i > 0 else zero) + (kap[i] if i < n - 1 else zero)
            cc = cg[i] + (ck[i - 1] if i > 0 else zero) + (ck[i] if i < n - 1 else zero)
            return [J[i], cc, kk]

        def det(lo: int) -> list:
            """det of the block of discs lo … N (0-based lo), by the tridiagonal recurrence."""
            f_prev, f = [Fraction(1)], diag(lo)
            for i in range(lo + 1, n):
                off = [ck[i - 1], kap[i - 1]]
                f_prev, f = f, sub(mul(diag(i), f), mul(mul(off, off), f_prev))
            return f

        num_f = [Fraction(1)]
        for i in range(k - 1):
            num_f = mul(num_f, [ck[i], kap[i]])
        if k < n:
            num_f = mul(num_f, det(k))
        return num_f, det(0)

    def modes(self) -> Modes:
        """Natural frequencies, mode shapes and θ_sensor/τ antiresonances of the undamped chain."""
        J = np.array(self.inertias)
        K = self._stiffness_matrix(self.stiffness)

        def eig(Jv: np.ndarray, Km: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            # symmetric generalised problem K χ = ω² J χ, solved as J^{-1/2} K J^{-1/2}
            Jm = np.diag(1.0 / np.sqrt(Jv))
            w2, V = np.linalg.eigh(Jm @ Km @ Jm)
            # a rigid-body eigenvalue is exactly 0 (K has the null vector 1); rounding leaves ~1e-14
            w2[np.abs(w2) < 1e-12 * max(np.max(np.abs(w2)), 1e-300)] = 0.0
            return np.maximum(w2, 0.0), Jm @ V

        w2, shapes = eig(J, K)
        for j in range(self.n_discs):
            shapes[:, j] /= shapes[np.argmax(np.abs(shapes[:, j])), j]
        k = self.sensor
        # zeros of the undamped θ_k/τ: the modes of discs k+1 … N with disc k held still
        anti = eig(J[k:], K[k:, k:])[0] if k < self.n_discs else np.zeros(0)
        return Modes(frequencies=tuple(float(math.sqrt(v)) for v in w2), shapes=shapes,
                     antiresonances=tuple(float(math.sqrt(v)) for v in np.sort(anti)))

    def substitutions(self) -> dict[sp.Symbol, sp.Rational]:
        """Map of :func:`chain_symbols`' SymPy symbols to this chain's values (exact rationals of the floats)."""
        import sympy as sp

        syms = chain_symbols(self.n_discs)
        vals = (*self.inertias, *self.stiffness, *self.damping, *self.coupling_damping)
        keys = (*syms["J"], *syms["kappa"], *syms["c"], *syms["d"])
        return {sym: sp.nsimplify(v, rational=True) for sym, v in zip(keys, vals, strict=True)}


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

    kind = "tf"

    def __post_init__(self) -> None:
        den = _floats("den", self.den, None, _coefficient)
        num = _floats("num", self.num, None, _coefficient)
        if not den:
            raise InputError("den must have at least one coefficient")
        if den[0] == 0.0:
            raise InputError(f"den[1] (the leading denominator coefficient) must not be 0, got {list(den)!r}")
        check("plant_states", max(len(den) - 1, 1), "the denominator degree (len(den) - 1)")
        num_t = _trim(np.array(num or (0.0,)))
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
        object.__setattr__(self, "input_unit", _unit("input_unit", self.input_unit))
        object.__setattr__(self, "output_unit", _unit("output_unit", self.output_unit))
        self._check_common()

    def with_parameters(self, values: Mapping[str, float]) -> TfPlant:
        """A copy with indexed coefficients changed: keys ``"num[1]"``, ``"den[2]"`` (1-based, descending powers)."""
        return _with_parameters(self, values, ("num", "den"))

    def table(self) -> dict:
        """The ``[plant]`` table that describes this plant."""
        out: dict = {"kind": "tf", "num": list(self.num), "den": list(self.den)}
        out.update(self._common_table())
        out.update(input_unit=self.input_unit, output_unit=self.output_unit)
        return out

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


@dataclass(frozen=True)
class FrdPlant(PlantBase):
    """A measured frequency response of the drive (sine sweep); ``kind = "frd"``. No model: margins and the
    frequency-domain constraints only.

    Parameters
    ----------
    w : sequence of float
        Frequencies [rad/s], strictly increasing, > 0 (8 … 100000 points).
    mag : sequence of float
        |G(jω)| (absolute, in output unit per input unit), > 0.
    phase_deg : sequence of float
        arg G(jω) [deg], wrapped or not (unwrapped on construction).
    relative_degree : int
        The plant's relative degree (the observer's plant order n), >= 1; required.
    integrators : int
        Open-loop plant poles at s = 0 (for the Nyquist count), >= 0.
    unstable_poles : int
        Open-loop plant poles in the right half plane, >= 0.
    input_limit, encoder_counts, noise_std, measuring_range, input_unit, output_unit, defaults : see :class:`TfPlant`
    source : str
        Where the response came from (the CSV file's name), for reports.
    """

    w: tuple[float, ...] = ()
    mag: tuple[float, ...] = ()
    phase_deg: tuple[float, ...] = ()
    relative_degree: int | None = None
    integrators: int = 0
    unstable_poles: int = 0
    input_limit: float | None = None
    encoder_counts: int | None = None
    noise_std: float = 0.0
    measuring_range: float | None = None
    input_unit: str = "N m"
    output_unit: str = "rad"
    defaults: PlantDefaults = NO_DEFAULTS
    source: str = ""

    kind = "frd"
    has_model = False

    def __post_init__(self) -> None:
        w = _floats("w", self.w, None, _positive_coefficient)
        check("frd_points", len(w), "the number of frequency-response points")
        mag = _floats("mag", self.mag, len(w), _positive_coefficient)
        ph = _floats("phase_deg", self.phase_deg, len(w), _coefficient)
        if any(b <= a for a, b in zip(w, w[1:], strict=False)):
            i = next(i for i in range(len(w) - 1) if w[i + 1] <= w[i])
            raise InputError(f"w must be strictly increasing, got w[{i + 1}] = {w[i]!r} and w[{i + 2}] = {w[i + 1]!r}")
        if self.relative_degree is None:
            raise InputError("relative_degree must be given for a measured response (the observer's plant order n: "
                             "a measurement does not show it)")
        for key in ("relative_degree", "integrators", "unstable_poles"):
            v = getattr(self, key)
            integer_at_least(key, v, 1 if key == "relative_degree" else 0)
        check("plant_order", self.relative_degree, "relative_degree")
        check("plant_order", max(self.integrators, 1), "integrators")
        check("plant_states", max(self.unstable_poles, 1), "unstable_poles")
        unwrapped = np.rad2deg(np.unwrap(np.deg2rad(np.array(ph))))
        object.__setattr__(self, "w", w)
        object.__setattr__(self, "mag", mag)
        object.__setattr__(self, "phase_deg", tuple(float(v) for v in unwrapped))
        object.__setattr__(self, "input_unit", _unit("input_unit", self.input_unit))
        object.__setattr__(self, "output_unit", _unit("output_unit", self.output_unit))
        self._check_common()

    @property
    def b(self) -> None:
        """A measurement has no model: b0 must be given."""
        return None

    def table(self) -> dict:
        """The ``[plant]`` table that describes this plant (``file`` names the source)."""
        out: dict = {"kind": "frd", "file": self.source, "relative_degree": self.relative_degree,
                     "integrators": self.integrators, "unstable_poles": self.unstable_poles}
        out.update(self._common_table())
        out.update(input_unit=self.input_unit, output_unit=self.output_unit)
        return out

    def linear(self) -> FrdPlant:
        """The measurement itself (it already holds whatever the drive did; nothing to take away)."""
        return self

    @property
    def response(self) -> np.ndarray:
        """G(jω) at the measured frequencies (complex)."""
        return np.array(self.mag) * np.exp(1j * np.deg2rad(np.array(self.phase_deg)))

    def frequency_response(self, w) -> np.ndarray:
        """G(jω) interpolated between the measured points: log|G| and the unwrapped phase linear in log ω.

        Raises
        ------
        InputError
            A frequency outside the measured band [w[1], w[-1]].
        """
        w = np.asarray(w, dtype=float)
        lo, hi = self.w[0], self.w[-1]
        if w.size and (np.min(w) < lo * (1 - 1e-12) or np.max(w) > hi * (1 + 1e-12)):
            raise InputError(f"frequency {float(np.min(w) if np.min(w) < lo else np.max(w)):g} rad/s is outside the "
                             f"measured band [{lo:g}, {hi:g}] rad/s of the frd plant")
        lw = np.log(np.clip(w, lo, hi))
        xs = np.log(np.array(self.w))
        lm = np.interp(lw, xs, np.log(np.array(self.mag)))
        ph = np.interp(lw, xs, np.deg2rad(np.array(self.phase_deg)))
        return np.exp(lm + 1j * ph)


AnyPlant = Chain | TfPlant | FrdPlant
"""Every plant description (:class:`PlantBase` subclasses)."""


def Plant(J1: float = 0.0037, J2: float = 0.0011, J3: float = 0.0011, kappa1: float = 1.3, kappa2: float = 1.2,
          c1: float = 0.002, c2: float = 0.0015, c3: float = 0.0015, *,
          coulomb: tuple[float, float, float] = (0.0, 0.0, 0.0), cogging_amplitude: float = 0.0,
          cogging_harmonic: int = 6, cogging_phase: float = 0.0, ripple_fraction: float = 0.0,
          torque_limit: float | None = None, encoder_counts: int | None = None, noise_std: float = 0.0,
          measuring_range: float = 20.0 * math.pi) -> Chain:
    """The three-disc ECP 205a chain (defaults: Appendix A), θ1 measured, with the paper's defaults.

    A function returning a :class:`Chain` (``isinstance(x, Chain)`` tests for a chain plant; ``Plant`` is no class).
    Errors name the table key and the paper's name, e.g. ``inertias[1] (J1) must be > 0``.

    Parameters are the paper's names: J1, J2, J3 [kg·m²], kappa1, kappa2 [N·m/rad], c1, c2, c3 [N·m·s/rad]; the
    physical effects as in :class:`Chain` (``torque_limit`` is its ``input_limit``).

    ``measuring_range`` (20π rad, ten revolutions of disc 1 away from the reference) is the default of the
    controller's plausibility bound e_max: the paper's experiments stay within |r| <= 0.5 rad with mrad errors;
    the command saturates (±2 N·m at ωc = 8, k_x = ωc²·J1) from |e| ≈ 8.4 rad on, so the bound keeps 7× the linear
    range, and a float32 angle below 64 rad still resolves 4e-6 rad, 100× finer than the 16000-count encoder.

    The returned chain carries :data:`ECP205A_DEFAULTS` (ω_r = 2π·2.44 rad/s, ω_c = 8, ω_o = 150, the
    experiments' reference and load, the tuner's ranges).
    """
    try:
        return Chain(inertias=(J1, J2, J3), stiffness=(kappa1, kappa2), damping=(c1, c2, c3), sensor=1,
                     input_limit=torque_limit, coulomb=tuple(coulomb), cogging_amplitude=cogging_amplitude,
                     cogging_harmonic=cogging_harmonic, cogging_phase=cogging_phase,
                     ripple_fraction=ripple_fraction, encoder_counts=encoder_counts, noise_std=noise_std,
                     measuring_range=measuring_range, defaults=ECP205A_DEFAULTS)
    except InputError as exc:  # name the paper's parameter too: "inertias[1] (J1) must be > 0, got 0"
        raise InputError(_with_paper_name(str(exc))) from None


_PAPER_NAMES = {"inertias": "J", "stiffness": "kappa", "damping": "c"}


def _with_paper_name(message: str) -> str:
    """``message`` with the paper's name of the chain parameter it starts with added in parentheses."""
    head, sep, rest = message.partition(" ")
    field, _, index = head.partition("[")
    if field in _PAPER_NAMES and index.endswith("]") and index[:-1].isdigit():
        return f"{head} ({_PAPER_NAMES[field]}{index[:-1]}){sep}{rest}"
    if head == "input_limit":
        return f"input_limit (torque_limit){sep}{rest}"
    return message


ECP205A_DEFAULTS = PlantDefaults(
    wc=8.0, wo=150.0, wr=(2.0 * math.pi * 2.44,), reference_amplitude=0.5, reference_hz=2.44, load=0.2,
    tune=(("wo_range", (20.0, 1000.0)), ("wr_range", (5.0, 40.0)), ("wc_range", (2.0, 30.0)),
          ("w_ref", 2.0 * math.pi * 2.44), ("w_d", 5.0), ("noise_corner", 100.0), ("max_noise_rms", 0.05),
          ("max_noise_gain_db", 50.0), ("min_decay", 0.2)), design_label="hand tuning (paper)",
)
"""The ECP 205a's defaults: the paper's ω̂_r = 2π·2.44 rad/s, its hand design ω_c = 8, ω_o = 150, the experiments'
0.5 rad 2.44 Hz reference and Exp3 load, and the tuner's ranges and weights (the ECP 205a values of the tuner)."""


def chain_symbols(n: int) -> dict[str, tuple]:
    """SymPy symbols of an N-disc chain: ``s``, ``J`` (J_1…J_N), ``kappa`` (κ_1…κ_{N−1}), ``c`` (c_1…c_N), ``d``
    (spring dampings d_1…d_{N−1}); for N = 3 the ``J``, ``kappa``, ``c`` symbols are those of :data:`SYMBOLS`."""
    import sympy as sp

    base = _symbols()
    if n == 3:
        J, kap, c = base[1:4], base[4:6], base[6:9]
    else:
        J = sp.symbols(f"J_1:{n + 1}", positive=True)
        kap = sp.symbols(f"kappa_1:{n}", positive=True) if n > 1 else ()
        c = sp.symbols(f"c_1:{n + 1}", nonnegative=True)
    d = sp.symbols(f"d_1:{n}", nonnegative=True) if n > 1 else ()
    return {"s": base[0], "J": tuple(J), "kappa": tuple(kap), "c": tuple(c), "d": tuple(d)}


def chain_transfer_function(n: int, sensor: int = 1, coupling: bool = False) -> sp.Expr:
    """θ_sensor/τ of an N-disc chain as a SymPy rational function N(s)/D(s) in :func:`chain_symbols`.

    Laplace transform of the ODEs, ``(J s² + C s + K) Θ(s) = [τ, 0, …]ᵀ``, Cramer's rule (D the determinant, N the
    cofactor); ``coupling`` adds the spring dampings d_i. For N = 3, sensor 1, no coupling it is eq. (38).
    """
    import sympy as sp

    check("discs", n, "the number of inertias")
    if not 1 <= sensor <= n:
        raise InputError(f"sensor must be a disc index in [1, {n}], got {sensor!r}")
    sy = chain_symbols(n)
    s, J, kap, c, d = sy["s"], sy["J"], sy["kappa"], sy["c"], sy["d"]
    d = d if coupling else (0,) * (n - 1)
    M = sp.zeros(n, n)
    for i in range(n):
        M[i, i] = J[i] * s**2 + c[i] * s
    for i in range(n - 1):
        k = kap[i] + d[i] * s
        M[i, i] += k
        M[i + 1, i + 1] += k
        M[i, i + 1] -= k
        M[i + 1, i] -= k
    D = sp.expand(M.det(method="berkowitz"))
    return sp.expand(M.cofactor(sensor - 1, 0)) / D


# -- symbolic model ---------------------------------------------------------------------------------------
@cache
def symbolic_matrices() -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """SymPy (A, B, C) of the linear model in the plant's symbols; output θ1."""
    import sympy as sp

    _, J1, J2, J3, K1, K2, C1, C2, C3 = _symbols()
    Jm = sp.diag(J1, J2, J3)
    Km = sp.Matrix([[K1, -K1, 0], [-K1, K1 + K2, -K2], [0, -K2, K2]])
    Cm = sp.diag(C1, C2, C3)
    Jinv = Jm.inv()
    A = sp.BlockMatrix([[sp.zeros(3), sp.eye(3)], [-Jinv * Km, -Jinv * Cm]]).as_explicit()
    B = sp.Matrix([0, 0, 0, 1 / J1, 0, 0])
    C = sp.Matrix([[1, 0, 0, 0, 0, 0]])
    return A, B, C


@cache
def symbolic_transfer_functions() -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """θ1/τ, θ2/τ, θ3/τ as SymPy rational functions N_i(s)/D(s) of eq. (38).

    Derived from the Laplace transform of the ODEs, ``(J s² + C s + K) Θ(s) = [τ, 0, 0]ᵀ``, by Cramer's rule:
    D is the determinant and N_i the cofactors of the first column.
    """
    import sympy as sp

    s, J1, J2, J3, K1, K2, C1, C2, C3 = _symbols()
    M = sp.Matrix(
        [
            [J1 * s**2 + C1 * s + K1, -K1, 0],
            [-K1, J2 * s**2 + C2 * s + K1 + K2, -K2],
            [0, -K2, J3 * s**2 + C3 * s + K2],
        ]
    )
    D = sp.expand(M.det())
    return tuple(sp.expand(M.cofactor(i, 0)) / D for i in range(3))  # type: ignore[return-value]


def appendix_a_coefficients() -> dict[str, sp.Expr]:
    """The coefficients a_ij of Appendix A as printed (commas of the typesetting dropped)."""
    return _appendix_a(*_symbols()[1:])


def _appendix_a(J1, J2, J3, K1, K2, C1, C2, C3) -> dict:
    """Appendix A's a_ij of the given parameters: SymPy symbols (:func:`appendix_a_coefficients`) or floats."""
    return {
        "a41": J1 * J2 * J3,
        "a42": J1 * J2 * C3 + J1 * J3 * C2 + J2 * J3 * C1,
        "a43": J1 * (J2 * K2 + J3 * K1 + J3 * K2 + C2 * C3) + J2 * (J3 * K1 + C1 * C3) + J3 * C1 * C2,
        "a44": J1 * (C2 * K2 + C3 * K1 + C3 * K2) + J2 * (C1 * K2 + C3 * K1) + J3 * (C1 * K1 + C1 * K2 + C2 * K1)
        + C1 * C2 * C3,
        "a45": (J1 + J2 + J3) * K1 * K2 + C1 * (C2 * K2 + C3 * K1 + C3 * K2) + C2 * C3 * K1,
        "a46": (C1 + C2 + C3) * K1 * K2,
        "a11": J2 * J3,
        "a12": J2 * C3 + J3 * C2,
        "a13": J2 * K2 + C2 * C3 + J3 * K1 + J3 * K2,
        "a14": C2 * K2 + C3 * K1 + C3 * K2,
        "a15": K1 * K2,
        "a21": K1 * J3,
        "a22": K1 * C3,
        "a23": K1 * K2,
        "a31": K1 * K2,
    }


def reduced_disturbance() -> dict[str, sp.Expr]:
    """The reduced description (4)–(6): θ1'' = τ/J1 + d̃(t).

    Returns
    -------
    dict
        ``"d_tilde"``: d̃ of eq. (6) in the symbols ``theta_1, theta_2, ddtheta_2, ddtheta_3``;
        ``"theta1_ddot"``: the right-hand side of eq. (4) (τ/J1 + d̃) with symbol ``tau``.
    """
    import sympy as sp

    _, J1, J2, J3, K1, K2, C1, C2, C3 = _symbols()
    th1, th2, dd2, dd3, tau = sp.symbols("theta_1 theta_2 ddtheta_2 ddtheta_3 tau")
    g = K1 * K2 / (J1 * (K1 + K2))
    d = -g * th1 + g * th2 - J2 * K1 / (J1 * (K1 + K2)) * dd2 - J3 * K1 / (J1 * (K1 + K2)) * dd3
    return {"d_tilde": d, "theta1_ddot": tau / J1 + d}


# -- the [plant] table --------------------------------------------------------------------------------------
_COMMON_KEYS = ("input_limit", "encoder_counts", "noise_std", "measuring_range")
TABLE_KEYS: dict[str, tuple[str, ...]] = {
    "chain": ("kind", "inertias", "stiffness", "damping", "coupling_damping", "sensor", *_COMMON_KEYS, "coulomb",
              "cogging_amplitude", "cogging_harmonic", "cogging_phase", "ripple_fraction"),
    "tf": ("kind", "num", "den", *_COMMON_KEYS, "input_unit", "output_unit"),
    "frd": ("kind", "file", "relative_degree", "integrators", "unstable_poles", *_COMMON_KEYS, "input_unit",
            "output_unit"),
}
"""The keys of a ``[plant]`` table, per ``kind`` (anything else is refused by name)."""
DEFAULTS_KEYS = ("wc", "wo", "wr", "reference_amplitude", "reference_hz", "load", "tune", "design_label")
"""The keys of a plant file's optional ``[defaults]`` table (``tune`` is a table of tuner fields)."""
TUNE_DEFAULT_KEYS = ("wo_range", "wr_range", "wc_range", "b0_range", "w_ref", "w_d", "w_lf", "noise_corner",
                     "max_noise_rms", "max_noise_gain_db", "min_decay")
"""The tuner fields a plant file's ``[defaults.tune]`` may give (their ranges are the tuner's: :class:`TuneSpec`
checks the values again)."""


def _reject_unknown(table: Mapping, allowed: Sequence[str], where: str) -> None:
    for key in table:
        if key not in allowed:
            raise InputError(f"{where}: unknown key {key!r} (allowed: {', '.join(allowed)})")


def defaults_from_table(table: Mapping | None, where: str = "[defaults]") -> PlantDefaults:
    """A :class:`PlantDefaults` from a plant file's ``[defaults]`` table (None: no defaults)."""
    if table is None:
        return NO_DEFAULTS
    if not isinstance(table, Mapping):
        raise InputError(f"{where} must be a table, got {table!r}")
    _reject_unknown(table, DEFAULTS_KEYS, where)
    out: dict = {}
    for key in ("wc", "wo"):
        if key in table:
            out[key] = float(check("frequency", table[key], f"{where} {key}"))
    if "reference_hz" in table:
        out["reference_hz"] = float(check("fs", table["reference_hz"], f"{where} reference_hz"))
    if "wr" in table:
        wr = table["wr"]
        wr = [wr] if isinstance(wr, (int, float)) and not isinstance(wr, bool) else wr
        out["wr"] = tuple(float(check("frequency", v, f"{where} wr[{i + 1}]"))
                          for i, v in enumerate(_floats(f"{where} wr", wr, None, finite)))
    for key in ("reference_amplitude", "load"):
        if key in table:
            out[key] = _physical(f"{where} {key}", table[key])
    if "design_label" in table:
        out["design_label"] = _label(f"{where} design_label", table["design_label"])
    if "tune" in table:
        tune = table["tune"]
        if not isinstance(tune, Mapping):
            raise InputError(f"{where} tune must be a table of tuner fields, got {tune!r}")
        _reject_unknown(tune, TUNE_DEFAULT_KEYS, f"{where}.tune")
        items = []
        for k, v in tune.items():
            if k.endswith("_range"):
                vals = _floats(f"{where}.tune {k}", v, 2, _positive_coefficient)
                if not vals[0] < vals[1]:
                    raise InputError(f"{where}.tune {k} must be two numbers [lo, hi] with 0 < lo < hi, got {v!r}")
                items.append((k, vals))
            else:
                items.append((k, _coefficient(f"{where}.tune {k}", v)))
        out["tune"] = tuple(items)
    return PlantDefaults(**out)


def from_table(table: Mapping, *, response: tuple | None = None, defaults: PlantDefaults = NO_DEFAULTS,
               where: str = "[plant]") -> Chain | TfPlant | FrdPlant:
    """The plant a ``[plant]`` table describes (keys :data:`TABLE_KEYS`; SI units; unknown keys refused by name).

    Parameters
    ----------
    table : mapping
        The table (from TOML or a dict).
    response : tuple (w, mag, phase_deg) or None
        The measured response of a ``kind = "frd"`` table (the caller reads ``file``; :mod:`eadrc.plants`).
    defaults : PlantDefaults
        The plant file's ``[defaults]``.
    where : str
        How errors name the table.
    """
    if not isinstance(table, Mapping):
        raise InputError(f"{where} must be a table, got {table!r}")
    kind = table.get("kind")
    if kind not in TABLE_KEYS:
        raise InputError(f"{where} kind must be one of {', '.join(TABLE_KEYS)}, got {kind!r}")
    _reject_unknown(table, TABLE_KEYS[kind], f"{where} (kind {kind!r})")
    args = {k: v for k, v in table.items() if k not in ("kind", "file")}
    for key in ("inertias", "stiffness", "damping", "coupling_damping", "coulomb", "num", "den"):
        if key in args and isinstance(args[key], list):
            args[key] = tuple(args[key])
    required = {"chain": ("inertias", "stiffness"), "tf": ("num", "den"), "frd": ("file", "relative_degree")}[kind]
    for key in required:
        if key not in table:
            raise InputError(f"{where} (kind {kind!r}) needs the key {key!r}")
    try:
        if kind == "chain":
            return Chain(defaults=defaults, **args)
        if kind == "tf":
            return TfPlant(defaults=defaults, **args)
        if response is None:
            raise InputError(f"{where} file: the measured response was not read")
        w, mag, ph = response
        return FrdPlant(w=tuple(w), mag=tuple(mag), phase_deg=tuple(ph), defaults=defaults,
                        source=str(table["file"]), **args)
    except InputError as exc:
        raise InputError(f"{where} {exc}") from None


def from_control(sys, **extras) -> TfPlant | FrdPlant:
    """A plant from a python-control ``TransferFunction``, ``StateSpace`` (SISO, continuous) or
    ``FrequencyResponseData``; ``extras`` are the other fields (``input_limit``, ``relative_degree`` of an FRD, …)."""
    import control

    if isinstance(sys, control.FrequencyResponseData):
        if sys.ninputs != 1 or sys.noutputs != 1:
            raise InputError("the frequency response must be SISO")
        if extras.get("relative_degree") is None:  # a measurement does not show it: asked for, never guessed
            raise InputError("a FrequencyResponseData plant needs its relative degree: pass plant=from_control(frd, "
                             "relative_degree=..., integrators=...) (eadrc.design.from_control)")
        resp = np.asarray(sys.frdata[0, 0, :], complex)
        return FrdPlant(w=tuple(np.asarray(sys.omega, float)), mag=tuple(np.abs(resp)),
                        phase_deg=tuple(np.rad2deg(np.unwrap(np.angle(resp)))), **extras)
    if isinstance(sys, (control.TransferFunction, control.StateSpace)):
        if sys.ninputs != 1 or sys.noutputs != 1:
            raise InputError("the plant must be SISO (one input, one measured output)")
        if not sys.isctime(strict=True):
            raise InputError("the plant must be a continuous-time system (dt = 0)")
        tf = control.tf(sys) if isinstance(sys, control.StateSpace) else sys
        num = np.atleast_1d(np.asarray(tf.num[0][0], float))
        den = np.atleast_1d(np.asarray(tf.den[0][0], float))
        num[np.abs(num) < 1e-12 * np.max(np.abs(num))] = 0.0
        return TfPlant(num=tuple(num), den=tuple(den), **extras)
    raise InputError(f"plant must be a Chain, TfPlant, FrdPlant or a python-control TransferFunction, StateSpace "
                     f"or FrequencyResponseData, got {type(sys).__name__}")


def as_plant(plant) -> Chain | TfPlant | FrdPlant:
    """``plant`` itself when it is a plant description, else :func:`from_control` of it."""
    return plant if isinstance(plant, PlantBase) else from_control(plant)
