"""N lumped inertias on torsional springs, disc 1 driven, any disc measured (``kind = "chain"``; the ECP 205a is
one, :mod:`~eadrc.design.plants.ecp205a`).

Examples
--------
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
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from .._validate import InputError, finite, integer_at_least
from ..limits import check
from ._chain_structure import COULOMB_SMOOTHING, ChainStructure
from ._chain_symbolic import chain_symbols, chain_transfer_function
from .base import (
    COMMON_KEYS,
    NO_DEFAULTS,
    LinearPlant,
    PhysicalModel,
    PlantDefaults,
    SignalLabels,
    floats,
    nonnegative_coefficient,
    physical,
    physical_values,
    trim,
    with_parameters,
)

if TYPE_CHECKING:
    import sympy as sp

__all__ = ["Chain", "ChainStructure", "COULOMB_SMOOTHING", "Modes", "chain_symbols", "chain_transfer_function"]


def _numbers(values) -> str:
    return "(" + ", ".join(repr(float(v)) for v in values) + ")"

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



SYMBOLIC_DISCS = 4
"""Chains of up to this many discs get their transfer function in symbols (:meth:`Chain.derivation`); a longer
chain's is shown with its numbers only (the symbolic cofactors grow fast: 6 discs with spring damping take ~10 s
and 4e5 characters)."""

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

    kind: ClassVar[str] = "chain"
    TABLE_KEYS: ClassVar[tuple[str, ...]] = (
        "inertias", "stiffness", "damping", "coupling_damping", "sensor", *COMMON_KEYS, "coulomb",
        "cogging_amplitude", "cogging_harmonic", "cogging_phase", "ripple_fraction")
    REQUIRED: ClassVar[tuple[str, ...]] = ("inertias", "stiffness")
    UNCERTAIN_PARAMETERS: ClassVar[dict[str, str | None]] = {
        "inertias": "positive", "stiffness": "positive", "damping": "nonnegative", "coupling_damping": "nonnegative",
        "coulomb": "nonnegative"}

    def __post_init__(self) -> None:
        J = floats("inertias", self.inertias, None, physical)
        n = len(J)
        check("discs", n, "the number of inertias")
        set_ = object.__setattr__
        set_(self, "inertias", J)
        set_(self, "stiffness", floats("stiffness", self.stiffness, n - 1, physical))
        zeros = (0.0,) * n
        set_(self, "damping", floats("damping", zeros if self.damping is None else self.damping, n,
                                      nonnegative_coefficient))
        set_(self, "coupling_damping", floats("coupling_damping", zeros[1:] if self.coupling_damping is None
                                               else self.coupling_damping, n - 1, nonnegative_coefficient))
        set_(self, "coulomb", floats("coulomb", zeros if self.coulomb is None else self.coulomb, n,
                                      nonnegative_coefficient))
        if isinstance(self.sensor, bool) or not isinstance(self.sensor, int) or not 1 <= self.sensor <= n:
            raise InputError(f"sensor must be a disc index in [1, {n}] (1-based), got {self.sensor!r}")
        set_(self, "cogging_amplitude", nonnegative_coefficient("cogging_amplitude", self.cogging_amplitude))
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
        return with_parameters(self, values, ("inertias", "stiffness", "damping", "coupling_damping", "coulomb"))

    # -- sizes and names -----------------------------------------------------------------------------------
    @property
    def n_discs(self) -> int:
        """Number of inertias N."""
        return len(self.inertias)

    input_unit = "N m"
    output_unit = "rad"

    def _output_name(self, output: int | None) -> str:
        return f"theta{self.sensor if output is None else output}"

    @property
    def output_name(self) -> str:
        """``theta<sensor>``."""
        return f"theta{self.sensor}"

    @property
    def input_name(self) -> str:
        """``tau``: the torque on disc 1."""
        return "tau"

    @property
    def signal_labels(self) -> SignalLabels:
        """θ_sensor and τ, the angle in rad, one trace per disc."""
        k = self.sensor
        return SignalLabels(f"θ{k}", "τ", "N·m" if self.input_unit == "N m" else self.input_unit, "angle [rad]",
                            tuple(f"θ{i + 1}" for i in range(self.n_discs)), rf"$\theta_{{{k}}}$", r"$\tau$")

    @property
    def n_inputs(self) -> int:
        """One load torque per disc."""
        return self.n_discs

    input_disturbance: ClassVar[bool] = False

    def parameter_unit(self, field: str) -> str:
        """SI units of the chain's uncertain parameters."""
        return {"inertias": "kg m^2", "stiffness": "N m/rad", "damping": "N m s/rad", "coupling_damping": "N m s/rad",
                "coulomb": "N m"}[field]

    def load_points_text(self) -> str:
        """What a load index may be, for error messages."""
        return f"a disc index in [1, {self.n_discs}] for this {self.n_discs}-disc chain"

    def load_name(self, point: int) -> str:
        """``bottom`` (disc 1), ``top`` (disc N), ``middle`` (disc 2 of 3), else ``disc k``."""
        n = self.n_discs
        if n > 1 and point == 1:
            return "bottom"
        if n > 1 and point == n:
            return "top"
        if n == 3 and point == 2:
            return "middle"
        return f"disc {point}"

    def load_points(self, given: Sequence[int] | None) -> tuple[int, ...]:
        """Disc indices of the loads: ``given`` checked (distinct, in [1, N]); None: every disc, the top first."""
        n = self.n_discs
        if given is None:
            return tuple(range(n, 0, -1))
        if isinstance(given, (str, bytes)) or not hasattr(given, "__len__") or not len(given):
            raise InputError(f"load_discs must be a non-empty list of disc indices in [1, {n}], got {given!r}")
        out: list[int] = []
        for k in given:
            integer_at_least("load disc", k, 1)
            if k > n:
                raise InputError(f"load disc must be a disc index in [1, {n}] for this {n}-disc chain, got {k}")
            if k in out:
                raise InputError(f"load_discs must not repeat a disc, got {list(given)!r}")
            out.append(int(k))
        return tuple(out)

    def summary(self) -> str:
        """One line: the number of discs and the sensor."""
        return f"chain of {self.n_discs} discs, sensor on disc {self.sensor}"

    def description(self) -> list[list[str]]:
        """The C header's plant lines: the chain and its numbers with units (a built-in plant named)."""
        n = self.n_discs
        name = self.builtin_name
        head = (f"chain of {n} disc{'s' if n > 1 else ''}, disc 1 driven, sensor disc {self.sensor}"
                + (" (ECP 205a, Appendix A)" if name == "ecp205a" else ""))
        parts = [f"J = {_numbers(self.inertias)} kg m^2"]
        if n > 1:
            parts.append(f"kappa = {_numbers(self.stiffness)} N m/rad")
        parts.append(f"c = {_numbers(self.damping)} N m s/rad")
        if any(self.coupling_damping):
            parts.append(f"coupling damping d = {_numbers(self.coupling_damping)} N m s/rad")
        return [[head + ":"], parts]

    def derivation(self) -> dict:
        """θ_k/τ derived in symbols from the equations of motion (up to :data:`SYMBOLIC_DISCS` discs) and with the
        chain's numbers; ``values`` the parameters by symbol name (SI)."""
        import sympy as sp

        out = super().derivation()
        n, k = self.n_discs, self.sensor
        out["name"] = f"theta_{k}/tau"
        sy = chain_symbols(n)
        keys = (*sy["J"], *sy["kappa"], *sy["c"], *sy["d"])
        vals = (*self.inertias, *self.stiffness, *self.damping, *self.coupling_damping)
        out["values"] = {str(key): float(v) for key, v in zip(keys, vals, strict=True)}
        if n > SYMBOLIC_DISCS:
            out["note"] = (f"chain of {n} discs: the numbers of det(J s^2 + C s + K) and its cofactor (symbolic form "
                           f"for up to {SYMBOLIC_DISCS} discs)")
            return out
        coupling = any(self.coupling_damping)
        num_s, den_s = sp.fraction(chain_transfer_function(n, k, coupling))
        out["num_symbolic"], out["den_symbolic"] = sp.expand(num_s), sp.expand(den_s)
        subs, s = self.substitutions(), sy["s"]
        out["num"] = [float(c) for c in sp.Poly(out["num_symbolic"].subs(subs), s).all_coeffs()]
        out["den"] = [float(c) for c in sp.Poly(out["den_symbolic"].subs(subs), s).all_coeffs()]
        out["note"] = (f"derived from (J s^2 + C s + K) Theta(s) = e_1 tau(s) by Cramer's rule, chain of {n} disc"
                       f"{'s' if n > 1 else ''}, sensor disc {k}" + (", spring damping d_i" if coupling else ""))
        return out

    def margin_grid_frequencies(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The undamped modes and antiresonances (:meth:`modes`): where the Nyquist curve moves fastest."""
        m = self.modes()
        return (*m.frequencies, *m.antiresonances), ()

    def physical_model(self) -> PhysicalModel:
        """The chain with its friction, cogging, ripple, limit and encoder (:class:`ChainStructure`)."""
        s = ChainStructure(self.n_discs, self.input_limit is not None, self.encoder_counts is not None, self.sensor,
                           coupling=tuple(c != 0.0 for c in self.coupling_damping),
                           coulomb=tuple(c != 0.0 for c in self.coulomb), cogging=self.cogging_amplitude != 0.0,
                           ripple=self.ripple_fraction != 0.0)
        vals = [*self.inertias, *self.stiffness, *self.damping]
        vals += [c for c, on in zip(self.coupling_damping, s.coupling, strict=True) if on]
        vals += [c for c, on in zip(self.coulomb, s.coulomb, strict=True) if on]
        vals += [self.cogging_amplitude] if s.cogging else []
        vals += [self.ripple_fraction] if s.ripple else []
        vals += [float(self.cogging_harmonic), self.cogging_phase] if (s.cogging or s.ripple) else []
        return PhysicalModel(s, physical_values(self, vals))

    def nonlinear_rates(self) -> tuple[float, ...]:
        """The smoothed Coulomb friction's slope ``fc/(ω_s·J)`` of each disc."""
        return tuple(fc / (COULOMB_SMOOTHING * J) for fc, J in zip(self.coulomb, self.inertias, strict=True))

    def energy(self, x: np.ndarray) -> np.ndarray:
        """Mechanical energy ``½ Σ J_i ω_i² + ½ Σ κ_i (θ_i − θ_{i+1})²`` of chain states (… × 2N) [J]."""
        x = np.asarray(x, dtype=float)
        n = self.n_discs
        if x.shape[-1] != 2 * n:
            raise InputError(f"x must have {2 * n} states per row for a {n}-disc chain, got {x.shape[-1]}")
        th, w = np.moveaxis(x[..., :n], -1, 0), np.moveaxis(x[..., n:], -1, 0)
        kin = sum(J * wi**2 for J, wi in zip(self.inertias, w, strict=True))
        pot = sum(k * (th[i] - th[i + 1]) ** 2 for i, k in enumerate(self.stiffness))
        return 0.5 * (kin + pot)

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
        num = trim(np.array([float(v) for v in num_f]))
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
