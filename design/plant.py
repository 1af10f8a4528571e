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
import sympy as sp

from ._validate import InputError, finite, integer_at_least, nonnegative, positive
from .limits import check

if TYPE_CHECKING:  # python-control is imported where it is used: it costs seconds at start-up
    import control

__all__ = [
    "Plant",
    "Modes",
    "SYMBOLS",
    "symbolic_matrices",
    "symbolic_transfer_functions",
    "appendix_a_coefficients",
    "reduced_disturbance",
]

s = sp.Symbol("s")
J1, J2, J3 = sp.symbols("J_1 J_2 J_3", positive=True)
K1, K2 = sp.symbols("kappa_1 kappa_2", positive=True)
C1, C2, C3 = sp.symbols("c_1 c_2 c_3", nonnegative=True)
SYMBOLS = {"J_1": J1, "J_2": J2, "J_3": J3, "kappa_1": K1, "kappa_2": K2, "c_1": C1, "c_2": C2, "c_3": C3}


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
        vals = (self.J1, self.J2, self.J3, self.kappa1, self.kappa2, self.c1, self.c2, self.c3)
        return {sym: sp.nsimplify(v, rational=True) for sym, v in zip(SYMBOLS.values(), vals, strict=True)}

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Numeric (A, B, C) of the linear model, state ``[θ1, θ2, θ3, θ1', θ2', θ3']``."""
        A, B, C = symbolic_matrices()
        sub = {k: float(v) for k, v in self.substitutions().items()}
        to = lambda M: np.array(M.subs(sub).evalf(), dtype=float)  # noqa: E731
        return to(A), to(B), to(C)

    def state_space(self, output: int = 1) -> control.StateSpace:
        """The linear model as a python-control ``StateSpace`` from τ to θ_output (1, 2 or 3)."""
        import control
        if output not in (1, 2, 3):
            raise InputError(f"output must be 1, 2 or 3, got {output!r}")
        A, B, _ = self.matrices()
        C = np.zeros((1, 6))
        C[0, output - 1] = 1.0
        return control.ss(A, B, C, 0.0)

    def transfer_function(self, output: int = 1) -> control.TransferFunction:
        """θ_output/τ as a python-control ``TransferFunction`` built from the SymPy coefficients."""
        import control
        if output not in (1, 2, 3):
            raise InputError(f"output must be 1, 2 or 3, got {output!r}")
        tf = symbolic_transfer_functions()[output - 1].subs(self.substitutions())
        num, den = sp.fraction(sp.together(tf))
        num_c = [float(c) for c in sp.Poly(num, s).all_coeffs()]
        den_c = [float(c) for c in sp.Poly(den, s).all_coeffs()]
        return control.tf(num_c, den_c)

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
    th1, th2, dd2, dd3, tau = sp.symbols("theta_1 theta_2 ddtheta_2 ddtheta_3 tau")
    g = K1 * K2 / (J1 * (K1 + K2))
    d = -g * th1 + g * th2 - J2 * K1 / (J1 * (K1 + K2)) * dd2 - J3 * K1 / (J1 * (K1 + K2)) * dd3
    return {"d_tilde": d, "theta1_ddot": tau / J1 + d}
