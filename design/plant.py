"""The three-disc torsional plant (ECP 205a) as a frozen parameter object and its symbolic model.

The linear design model is eq. (1) of the paper with the viscous friction ``c_i`` of Appendix A:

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
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from ._validate import InputError, finite, integer_at_least, nonnegative, positive
from .limits import check

if TYPE_CHECKING:  # python-control and SymPy are imported where they are used: they cost seconds at start-up
    import control
    import sympy as sp

__all__ = [
    "Plant",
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
    """Modal analysis of the undamped plant.

    Attributes
    ----------
    frequencies : tuple of float
        Natural frequencies [rad/s], ascending; the first is the rigid-body mode (0).
    shapes : numpy.ndarray
        Mode shapes as columns (3 × 3), each scaled so that its largest-magnitude entry is +1.
    antiresonances : tuple of float
        Antiresonance frequencies of θ1/τ [rad/s], ascending (zeros of the undamped N1).
    """

    frequencies: tuple[float, ...]
    shapes: np.ndarray
    antiresonances: tuple[float, ...]


@dataclass(frozen=True)
class Plant:
    """Torsional plant parameters; defaults are the ECP 205a values of Appendix A.

    Parameters
    ----------
    J1, J2, J3 : float
        Disc inertias [kg·m²], > 0.
    kappa1, kappa2 : float
        Spring stiffnesses [N·m/rad], > 0.
    c1, c2, c3 : float
        Viscous friction [N·m·s/rad], >= 0.
    coulomb : tuple of 3 float
        Coulomb friction torque per disc [N·m], >= 0 (physical model only; 0 = off).
    cogging_amplitude : float
        Cogging torque amplitude k_c [N·m] of ``k_c·sin(n·θ1 + φ)``, >= 0 (0 = off).
    cogging_harmonic : int
        Cogging harmonic n, >= 1 (paper: 2 × 3 = 6).
    cogging_phase : float
        Cogging phase φ [rad].
    ripple_fraction : float
        Torque-ripple fraction in [0, 1) (the paper quotes up to 0.13; 0 = off).
    torque_limit : float or None
        Actuator limit |τ| <= torque_limit [N·m]; None = unlimited.
    encoder_counts : int or None
        Encoder counts per revolution for quantisation of θ1; None = ideal sensor.
    noise_std : float
        Standard deviation of white sensor noise on θ1 [rad], >= 0.
    measuring_range : float
        Largest |e| = |r − θ1| [rad] a healthy measurement can show, in (0, 1e9] rad: the default of the
        controller's plausibility bound ``e_max`` (a sample beyond it is treated as a sensor fault). ECP 205a:
        20π rad, ten revolutions of disc 1 away from the reference. The paper's experiments stay within
        |r| <= 0.5 rad with mrad errors; the command saturates (±2 N·m at ωc = 8, k_x = ωc²·J1) from
        |e| ≈ 8.4 rad on, so the bound keeps 7× the linear range; and a float32 angle below 64 rad still
        resolves 4e-6 rad, 100× finer than the 16000-count encoder.
    """

    J1: float = 0.0037
    J2: float = 0.0011
    J3: float = 0.0011
    kappa1: float = 1.3
    kappa2: float = 1.2
    c1: float = 0.002
    c2: float = 0.0015
    c3: float = 0.0015
    coulomb: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cogging_amplitude: float = 0.0
    cogging_harmonic: int = 6
    cogging_phase: float = 0.0
    ripple_fraction: float = 0.0
    torque_limit: float | None = None
    encoder_counts: int | None = None
    noise_std: float = 0.0
    measuring_range: float = 20.0 * math.pi

    def __post_init__(self) -> None:
        for name in ("J1", "J2", "J3", "kappa1", "kappa2"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        for name in ("c1", "c2", "c3", "cogging_amplitude", "noise_std"):
            object.__setattr__(self, name, nonnegative(name, getattr(self, name)))
        if len(tuple(self.coulomb)) != 3:
            raise InputError(f"coulomb must have 3 entries (one per disc), got {self.coulomb!r}")
        object.__setattr__(
            self, "coulomb", tuple(nonnegative(f"coulomb[{i}]", v) for i, v in enumerate(self.coulomb))
        )
        integer_at_least("cogging_harmonic", self.cogging_harmonic, 1)
        object.__setattr__(self, "cogging_phase", finite("cogging_phase", self.cogging_phase))
        r = finite("ripple_fraction", self.ripple_fraction)
        if not 0.0 <= r < 1.0:
            raise InputError(f"ripple_fraction must be in [0, 1), got {self.ripple_fraction!r}")
        object.__setattr__(self, "ripple_fraction", r)
        if self.torque_limit is not None:
            object.__setattr__(self, "torque_limit", positive("torque_limit", self.torque_limit))
        object.__setattr__(self, "measuring_range", float(check("e_max", self.measuring_range, "measuring_range")))
        if self.encoder_counts is not None:
            integer_at_least("encoder_counts", self.encoder_counts, 1)

    # -- derived quantities -------------------------------------------------------------------------------
    @property
    def b(self) -> float:
        """True input gain b = 1/J1 of the reduced model (5)."""
        return 1.0 / self.J1

    def replace(self, **changes: float) -> Plant:
        """Return a copy with some parameters changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def substitutions(self) -> dict[sp.Symbol, sp.Rational | sp.Float]:
        """Map of the plant's SymPy symbols to this plant's values (exact rationals of the floats)."""
        import sympy as sp

        vals = (self.J1, self.J2, self.J3, self.kappa1, self.kappa2, self.c1, self.c2, self.c3)
        return {sym: sp.nsimplify(v, rational=True) for sym, v in zip(_symbols()[1:], vals, strict=True)}

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Numeric (A, B, C) of the linear model, state ``[θ1, θ2, θ3, θ1', θ2', θ3']``.

        ``A = [[0, I], [−J⁻¹K, −J⁻¹C]]``, ``B = e_4/J1``, ``C = e_1ᵀ`` from the numbers (no SymPy);
        ``tests/test_numeric_design.py`` compares them with :func:`symbolic_matrices` evaluated at this plant.
        """
        J = np.array([self.J1, self.J2, self.J3])
        k1, k2 = self.kappa1, self.kappa2
        K = np.array([[k1, -k1, 0.0], [-k1, k1 + k2, -k2], [0.0, -k2, k2]])
        Cm = np.diag([self.c1, self.c2, self.c3])
        A = np.zeros((6, 6))
        A[:3, 3:] = np.eye(3)
        A[3:, :3] = -K / J[:, None]
        A[3:, 3:] = -Cm / J[:, None]
        A[A == 0.0] = 0.0  # no −0.0 entries
        B = np.zeros((6, 1))
        B[3, 0] = 1.0 / self.J1
        C = np.zeros((1, 6))
        C[0, 0] = 1.0
        return A, B, C

    def tf_coefficients(self, output: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """θ_output/τ as numerator and denominator coefficients (highest power first), from numbers.

        The polynomials of eq. (38) through the coefficients of Appendix A (:func:`appendix_a_coefficients`,
        evaluated in floating point): ``D(s) = a41 s⁶ + … + a46 s`` (the constant term is exactly 0, the
        rigid-body mode), ``N1 = a11 s⁴ + … + a15``, ``N2 = a21 s² + a22 s + a23``, ``N3 = a31``. The same
        rational function as :meth:`transfer_function` without SymPy or python-control (that one scales
        numerator and denominator by a common factor); ``tests/test_numeric_design.py`` compares them.
        """
        if output not in (1, 2, 3):
            raise InputError(f"output must be 1, 2 or 3, got {output!r}")
        a = _appendix_a(self.J1, self.J2, self.J3, self.kappa1, self.kappa2, self.c1, self.c2, self.c3)
        den = np.array([a["a41"], a["a42"], a["a43"], a["a44"], a["a45"], a["a46"], 0.0])
        num = {1: [a["a11"], a["a12"], a["a13"], a["a14"], a["a15"]], 2: [a["a21"], a["a22"], a["a23"]],
               3: [a["a31"]]}[output]
        return np.array(num, dtype=float), den

    def state_space(self, output: int = 1) -> control.StateSpace:
        """The linear model as a python-control ``StateSpace`` from τ to θ_output (1, 2 or 3); signals ``tau`` →
        ``theta1`` (``theta2``, ``theta3``)."""
        import control
        if output not in (1, 2, 3):
            raise InputError(f"output must be 1, 2 or 3, got {output!r}")
        A, B, _ = self.matrices()
        C = np.zeros((1, 6))
        C[0, output - 1] = 1.0
        return control.ss(A, B, C, 0.0, inputs="tau", outputs=f"theta{output}", name="Gp")

    def transfer_function(self, output: int = 1) -> control.TransferFunction:
        """θ_output/τ as a python-control ``TransferFunction`` built from the SymPy coefficients (signals ``tau``
        → ``theta1`` …)."""
        import control
        if output not in (1, 2, 3):
            raise InputError(f"output must be 1, 2 or 3, got {output!r}")
        import sympy as sp

        s = _symbols()[0]
        tf = symbolic_transfer_functions()[output - 1].subs(self.substitutions())
        num, den = sp.fraction(sp.together(tf))
        num_c = [float(c) for c in sp.Poly(num, s).all_coeffs()]
        den_c = [float(c) for c in sp.Poly(den, s).all_coeffs()]
        return control.tf(num_c, den_c, inputs="tau", outputs=f"theta{output}", name="Gp")

    def modes(self) -> Modes:
        """Natural frequencies, mode shapes and θ1/τ antiresonances of the undamped model."""
        J = np.diag([self.J1, self.J2, self.J3])
        k1, k2 = self.kappa1, self.kappa2
        K = np.array([[k1, -k1, 0.0], [-k1, k1 + k2, -k2], [0.0, -k2, k2]])
        # symmetric generalised problem K χ = ω² J χ, solved as J^{-1/2} K J^{-1/2}
        Jm = np.diag(1.0 / np.sqrt(np.diag(J)))
        w2, V = np.linalg.eigh(Jm @ K @ Jm)
        # the rigid-body eigenvalue is exactly 0 (K has the null vector [1, 1, 1]); rounding leaves ~1e-14
        w2[np.abs(w2) < 1e-12 * np.max(np.abs(w2))] = 0.0
        shapes = Jm @ V
        for j in range(3):
            shapes[:, j] /= shapes[np.argmax(np.abs(shapes[:, j])), j]
        # antiresonances: zeros of N1 = det of the (2,3) block of K − ω² J
        a4 = self.J2 * self.J3
        a2 = -(self.J2 * k2 + self.J3 * (k1 + k2))
        a0 = k1 * k2
        roots = np.sort(np.roots([a4, a2, a0]).real)
        return Modes(
            frequencies=tuple(float(math.sqrt(v)) for v in w2),
            shapes=shapes,
            antiresonances=tuple(float(math.sqrt(v)) for v in roots),
        )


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
