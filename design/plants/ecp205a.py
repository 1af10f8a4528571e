"""The ECP 205a three-disc torsional plant: a :class:`~eadrc.design.plants.chain.Chain` whose numbers are those of
its plant file ``eadrc/plantfiles/ecp205a.toml`` (the only place they are written), and the paper's symbolic model.

:func:`Plant` is the file's linear part (Appendix A: inertias, stiffnesses, viscous frictions; the measuring range
and the ``[defaults]``) in the paper's parameter names; ``Design()`` uses it. The command line's default plant
(``--plant ecp205a``) is the whole file: it adds the assumed Coulomb friction, cogging, torque ripple, the 2 N m
drive limit, the 16000-count encoder and the sensor noise. :data:`ECP205A_PHYSICAL` is the whole file,
:data:`ECP205A_DEFAULTS` its ``[defaults]``.

The linear model is eq. (1) of the paper with the viscous friction ``c_i`` of Appendix A:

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
>>> p.J1, p.torque_limit
(0.0037, None)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...caching import cached
from .._validate import InputError
from ._builtin import builtin_plant
from ._chain_symbolic import _symbols
from .base import PlantDefaults
from .chain import Chain

if TYPE_CHECKING:
    import sympy as sp

__all__ = ["Plant", "ECP205A_DEFAULTS", "ECP205A_PHYSICAL", "SYMBOLS", "symbolic_matrices",  # noqa: F822 - module __getattr__
           "symbolic_transfer_functions", "appendix_a_coefficients", "reduced_disturbance"]

_NAMES = ("J_1", "J_2", "J_3", "kappa_1", "kappa_2", "c_1", "c_2", "c_3")
_MODULE_SYMBOLS = ("s", "J1", "J2", "J3", "K1", "K2", "C1", "C2", "C3")


def __getattr__(name: str):
    """``ECP205A_DEFAULTS`` (the plant file's ``[defaults]``), ``SYMBOLS`` (name → SymPy symbol of the plant's
    parameters) and the symbols ``s, J1, J2, J3, K1, K2, C1, C2, C3``, made when first asked for."""
    if name == "ECP205A_DEFAULTS":
        return _file_chain().defaults
    if name == "ECP205A_PHYSICAL":
        return _file_chain()
    if name == "SYMBOLS":
        return dict(zip(_NAMES, _symbols()[1:], strict=True))
    if name in _MODULE_SYMBOLS:
        return _symbols()[_MODULE_SYMBOLS.index(name)]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _file_chain() -> Chain:
    """The chain of ``ecp205a.toml`` (with its physical effects and ``[defaults]``)."""
    plant = builtin_plant("ecp205a")
    assert isinstance(plant, Chain)  # the file says kind = "chain"
    return plant


ECP205A_PHYSICAL: Chain
"""The ECP 205a as its plant file describes it: :func:`Plant` with the assumed physical effects (Coulomb friction,
cogging, ripple, the 2 N m limit, the 16000-count encoder, sensor noise): the command line's default plant and
the experiments' simulated plant."""
ECP205A_DEFAULTS: PlantDefaults
"""The ECP 205a's defaults (its plant file's ``[defaults]``): the paper's ω̂_r = 2π·2.44 rad/s, its hand design
ω_c = 8, ω_o = 150, the experiments' 0.5 rad 2.44 Hz reference and Exp3 load, and the tuner's ranges and weights."""


def Plant(J1: float | None = None, J2: float | None = None, J3: float | None = None, kappa1: float | None = None,
          kappa2: float | None = None, c1: float | None = None, c2: float | None = None, c3: float | None = None, *,
          coulomb: tuple[float, float, float] = (0.0, 0.0, 0.0), cogging_amplitude: float = 0.0,
          cogging_harmonic: int = 6, cogging_phase: float = 0.0, ripple_fraction: float = 0.0,
          torque_limit: float | None = None, encoder_counts: int | None = None, noise_std: float = 0.0,
          measuring_range: float | None = None) -> Chain:
    """The three-disc ECP 205a chain (defaults: Appendix A), θ1 measured, with the paper's defaults.

    A function returning a :class:`Chain` (``isinstance(x, Chain)`` tests for a chain plant; ``Plant`` is no class).
    Errors name the table key and the paper's name, e.g. ``inertias[1] (J1) must be > 0``.

    Parameters are the paper's names: J1, J2, J3 [kg·m²], kappa1, kappa2 [N·m/rad], c1, c2, c3 [N·m·s/rad]
    (None: the plant file's value, Appendix A: 0.0037, 0.0011, 0.0011, 1.3, 1.2, 0.002, 0.0015, 0.0015); the
    physical effects as in :class:`Chain` (``torque_limit`` is its ``input_limit``), none by default.

    ``measuring_range`` (20π rad, ten revolutions of disc 1 away from the reference) is the default of the
    controller's plausibility bound e_max: the paper's experiments stay within |r| <= 0.5 rad with mrad errors;
    the command saturates (±2 N·m at ωc = 8, k_x = ωc²·J1) from |e| ≈ 8.4 rad on, so the bound keeps 7× the linear
    range, and a float32 angle below 64 rad still resolves 4e-6 rad, 100× finer than the 16000-count encoder.

    The returned chain carries the file's ``[defaults]``, :data:`ECP205A_DEFAULTS` (ω_r = 2π·2.44 rad/s, ω_c = 8,
    ω_o = 150, the experiments' reference and load, the tuner's ranges).
    """
    f = _file_chain()
    pick = lambda given, default: tuple(d if g is None else g for g, d in zip(given, default, strict=True))  # noqa: E731
    try:
        return Chain(inertias=pick((J1, J2, J3), f.inertias), stiffness=pick((kappa1, kappa2), f.stiffness),
                     damping=pick((c1, c2, c3), f.damping), sensor=f.sensor, coupling_damping=f.coupling_damping,
                     input_limit=torque_limit, coulomb=tuple(coulomb), cogging_amplitude=cogging_amplitude,
                     cogging_harmonic=cogging_harmonic, cogging_phase=cogging_phase,
                     ripple_fraction=ripple_fraction, encoder_counts=encoder_counts, noise_std=noise_std,
                     measuring_range=f.measuring_range if measuring_range is None else measuring_range,
                     defaults=f.defaults)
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


# -- symbolic model ---------------------------------------------------------------------------------------
@cached(maxsize=1)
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


@cached(maxsize=1)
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

