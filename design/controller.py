"""The error-based control law (11)–(12), its transfer function Gc(s), and Theorem 1's scaled matrix H_q.

Law: ``τ = (u_0 + F̂)/b_0`` with ``u_0 = k_1 e`` (measured error), the remaining gains ``k_2 … k_n`` being
embedded in the observer (see :mod:`eadrc.design.observer`). Substituting the law into the observer gives
the controller state space from e to τ::

    x̂' = (A − L C + b e_Fᵀ/b_0) x̂ + (L + b k_1/b_0) e,    τ = (e_Fᵀ x̂ + k_1 e)/b_0

For the error-based family ``b = −b_0 e_n``, so ``b e_Fᵀ/b_0`` cancels the F-coupling of row n: the
disturbance block becomes autonomous except for the innovation, and Gc(s) has the internal-model poles
``s^m·Π(s² + ω_r²)``.

How the derived RESO Gc(s) differs from eq. (39) as printed (γ_i the observer gains, k_1 = ω_c²,
k_2 = 2ω_c):

* denominator: derived ``b_0·s·(s² + ω_r²)·(s² + (k_2 + γ_1)s + γ_2 + γ_1 k_2)``; eq. (39) omits the
  integrator factor ``s`` and writes ``ω_r`` for ``ω_r²``;
* ``g_12``: derived ``k_1 γ_1 + k_1 k_2 + γ_3``; eq. (39) omits ``γ_3``;
* ``g_14``: derived ``k_1 γ_3 + k_2 γ_4 + γ_5 + ω_r² g_12`` (with the corrected ``g_12``); eq. (39) writes the
  undefined ``β_3, β_4, β_5`` for ``γ_3, γ_4, γ_5``;
* ``g_11, g_13, g_15, g_16`` agree with eq. (39).

:func:`controller_tf_symbolic` returns the derived coefficients; ``tests/test_controller.py`` checks each
statement above symbolically and Gc(s) against the state-space form numerically.

For the output-based ESO the controller sees ``y = −e`` (reference zero) and applies
``τ = −(k_1 ŷ + k_2 ŷ' + … + f̂)/b_0``, the feedback part of the conventional 2-DOF law.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..caching import cached
from .observer import ObserverStructure, b_0, controller_gains, omega_o, s

__all__ = ["ControllerTF", "controller_state_space_symbolic", "controller_tf_symbolic", "theorem1_Hq", "derivation"]


@dataclass(frozen=True)
class ControllerTF:
    """Gc(s) = num(s)/den(s) as SymPy polynomials in ``s``.

    Attributes
    ----------
    num, den : sympy.Expr
        Expanded numerator and denominator (den monic times ``b_0``).
    """

    num: sp.Expr
    den: sp.Expr

    @property
    def den_factors(self) -> sp.Expr:
        """The denominator factored over the symbols (shows the internal-model factors)."""
        return sp.factor(self.den, s)

    @property
    def expr(self) -> sp.Expr:
        """``num/den`` as one expression."""
        return self.num / self.den

    def coefficients(self) -> tuple[list[sp.Expr], list[sp.Expr]]:
        """Numerator and denominator coefficients, highest power of ``s`` first."""
        return sp.Poly(self.num, s).all_coeffs(), sp.Poly(self.den, s).all_coeffs()


def controller_state_space_symbolic(
    structure: ObserverStructure, gains: tuple[sp.Expr, ...] | None = None
) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix, sp.Expr]:
    """Symbolic (Ac, Bc, Cc, Dc) of the controller from e to τ.

    ``gains`` default to the symbols ``l_i`` (as the paper keeps γ_i); pass ``structure.gains()`` for the
    closed-form values.
    """
    mats = structure.matrices
    N, iF = structure.order, structure.disturbance_index
    L = sp.Matrix(list(gains) if gains is not None else structure.gain_symbols)
    k = controller_gains(structure.n)
    eF = sp.zeros(1, N)
    if structure.kind == "error":
        # τ = (k1 e + F̂)/b0, measurement e
        eF[0, iF] = 1
        Kx = eF / b_0
        D = k[0] / b_0
        sign = 1
    else:
        # τ = −(k1 ŷ + … + kn ŷ^(n−1) + f̂)/b0, measurement y = −e
        for i in range(structure.n):
            eF[0, i] = k[i]
        eF[0, iF] = 1
        Kx = -eF / b_0
        D = sp.Integer(0)
        sign = -1
    Ac = mats.A - L * mats.C + mats.b * Kx
    Bc = sign * L + mats.b * D
    return Ac, Bc, Kx, D


@cached(maxsize=32)
def controller_tf_symbolic(structure: ObserverStructure, closed_form: bool = False) -> ControllerTF:
    """Gc(s) = τ(s)/E(s) derived from the state space.

    Uses the SISO identity ``C adj(sI − A) B = det(sI − A + B C) − det(sI − A)``, which keeps the
    derivation polynomial (no symbolic matrix inverse).

    Parameters
    ----------
    structure : ObserverStructure
    closed_form : bool
        Substitute the closed-form gains for ``(s + ω_o)^N`` (default: keep the gain symbols ``l_i``).
    """
    if closed_form:  # substitute into the derivation with gain symbols: cheaper than the determinant with them
        general = controller_tf_symbolic(structure, closed_form=False)
        sub = dict(zip(structure.gain_symbols, structure.gains(), strict=True))
        return ControllerTF(num=sp.expand(general.num.subs(sub)), den=sp.expand(general.den.subs(sub)))
    Ac, Bc, Cc, Dc = controller_state_space_symbolic(structure)
    M = s * sp.eye(structure.order) - Ac
    den = sp.expand(M.det(method="berkowitz"))
    num = sp.expand((M + Bc * Cc).det(method="berkowitz") - den + Dc * den)
    # scale so that the denominator is b0 times a monic polynomial, as in eq. (39)
    lead = sp.Poly(den, s).LC()
    num, den = sp.expand(num * b_0 / lead), sp.expand(den * b_0 / lead)
    return ControllerTF(num=num, den=den)


def theorem1_Hq(structure: ObserverStructure) -> sp.Matrix:
    """Theorem 1's scaled error matrix ``H_q = Λ⁻¹ H Λ / ω_o`` with ``Λ = diag(ω_o^(i−N))``.

    With the closed-form gains its eigenvalues are all −1 (``det(sI − H_q) = (s + 1)^N``), independent of
    ω_r and ω_c: H_q is Hurwitz for any finite ω_r.
    """
    N = structure.order
    H = structure.H(structure.gains())
    Lam = sp.diag(*[omega_o ** (i - N) for i in range(1, N + 1)])
    return sp.simplify(Lam.inv() * H * Lam / omega_o)


def derivation(structure: ObserverStructure) -> dict:
    """The derivation of ``structure`` as plain data (SymPy objects): matrices, state names, gain symbols and
    closed-form gains, characteristic polynomial, the controller's Gc(s) numerator and factored denominator, and
    the symbols used (``eadrc derive`` prints it as text, LaTeX or JSON)."""
    mats = structure.matrices
    out = {
        "observer": structure.name,
        "n": structure.n,
        "m": structure.m,
        "harmonics": structure.n_resonances,
        "kind": structure.kind,
        "states": list(structure.state_names),
        "A": mats.A,
        "b": mats.b,
        "C": mats.C,
        "E": mats.E,
        "gain_symbols": list(structure.gain_symbols),
        "gains": list(structure.gains()),
        "char_poly": sp.collect(structure.char_poly(), sp.Symbol("s")),
    }
    tf = controller_tf_symbolic(structure)
    out["Gc_num"], out["Gc_den"] = tf.num, tf.den_factors
    used = set()
    for v in out.values():
        if isinstance(v, sp.Basic):
            used |= v.free_symbols
        elif isinstance(v, list):
            for x in v:
                if isinstance(x, sp.Basic):
                    used |= x.free_symbols
    out["symbols"] = sorted(str(x) for x in used)
    return out
