"""The extended-state observer family: symbolic matrices, characteristic polynomial, closed-form gains.

A member is fixed by the plant order ``n`` (>= 1), the number ``m`` (>= 1) of polynomial extended states and
the number ``K`` (>= 0) of resonant frequencies. The total disturbance is ``F = F_p + Σ_r F_w,r`` with
``F_p^(m) = 0`` and ``F_w,r'' = −ω_r² F_w,r``. State order (the paper's for RESO and GPIO)::

    [e, e', …, e^(n−1),  F, F', …, F^(m−1),  F_w,1^(m), F_w,1^(m+1),  …,  F_w,K^(m), F_w,K^(m+1)]

so every resonance adds two states with the internal model ``ẍ = −ω_r² x`` and feeds ``F^(m−1)``.

Error-based form (eqs. 10, 16, 19): the error dynamics ``e^(n) + k_n e^(n−1) + … + k_2 e' = −b_0 τ + F``
embed the controller gains ``k_2 … k_n`` in A (k from ``(s + ω_c)^n``); ``b = −b_0`` in row n. The
conventional output-based ESO (``kind="output"``) observes ``y^(n) = b_0 τ + F`` with no gains embedded.

RESO is ``ObserverStructure(n=2, m=1, n_resonances=1)``, GPIO ``ObserverStructure(n=2, m=3)``.

Gains come from matching ``det(sI − (A − L C))`` to a target polynomial. The characteristic polynomial is
affine in ``L`` (cofactor expansion along the first column, the only one ``L C`` touches), so the
matching is a linear system that SymPy solves exactly, once per structure, in terms of the target's
coefficients; the default target is ``(s + ω_o)^N``.

Examples
--------
>>> reso = ObserverStructure(2, 1, 1)
>>> reso.state_names
('e', 'e_d1', 'F', 'Fw1_d1', 'Fw1_d2')
>>> reso.gains()[0]
-2*omega_c + 5*omega_o
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import sympy as sp

from ._validate import InputError, choice, integer_at_least

__all__ = [
    "ObserverStructure",
    "ObserverMatrices",
    "reso",
    "gpio",
    "eso",
    "s",
    "omega_c",
    "omega_o",
    "b_0",
    "controller_gains",
]

s = sp.Symbol("s")
omega_c = sp.Symbol("omega_c", positive=True)
omega_o = sp.Symbol("omega_o", positive=True)
b_0 = sp.Symbol("b_0", nonzero=True)


def controller_gains(n: int) -> tuple[sp.Expr, ...]:
    """Controller gains ``(k_1, …, k_n)`` from ``s^n + k_n s^(n−1) + … + k_1 = (s + ω_c)^n``.

    >>> controller_gains(2)
    (omega_c**2, 2*omega_c)
    """
    integer_at_least("n", n, 1)
    return tuple(sp.binomial(n, i - 1) * omega_c ** (n - i + 1) for i in range(1, n + 1))


@dataclass(frozen=True)
class ObserverMatrices:
    """Symbolic observer model ``x' = A x + b τ + E F_p^(m)``, ``y = C x``."""

    A: sp.Matrix
    b: sp.Matrix
    C: sp.Matrix
    E: sp.Matrix


@dataclass(frozen=True)
class ObserverStructure:
    """One member of the observer family.

    Parameters
    ----------
    n : int
        Plant (error-dynamics) order, >= 1.
    m : int
        Number of polynomial extended states, >= 1.
    n_resonances : int
        Number of resonant frequencies, >= 0 (two states each).
    kind : {"error", "output"}
        Error-based observer of the paper, or the conventional output-based ESO.
    """

    n: int = 2
    m: int = 1
    n_resonances: int = 1
    kind: str = "error"

    def __post_init__(self) -> None:
        integer_at_least("n", self.n, 1)
        integer_at_least("m", self.m, 1)
        integer_at_least("n_resonances", self.n_resonances, 0)
        choice("kind", self.kind, ("error", "output"))

    # -- naming -------------------------------------------------------------------------------------------
    @property
    def order(self) -> int:
        """Number of observer states N = n + m + 2K."""
        return self.n + self.m + 2 * self.n_resonances

    @property
    def name(self) -> str:
        """Short name: ``reso``, ``gpio``, ``eso`` for the paper's members, else a descriptive one."""
        if self.kind == "output":
            return "eso" if (self.n, self.m, self.n_resonances) == (2, 1, 0) else f"eso-n{self.n}-m{self.m}"
        if (self.n, self.m, self.n_resonances) == (2, 1, 1):
            return "reso"
        if (self.n, self.m, self.n_resonances) == (2, 3, 0):
            return "gpio"
        return f"n{self.n}-m{self.m}-r{self.n_resonances}"

    @property
    def state_names(self) -> tuple[str, ...]:
        """State names in state order (``e_d1`` is e', ``Fw2_d1`` the first state of resonance 2)."""
        y = "e" if self.kind == "error" else "y"
        F = "F" if self.kind == "error" else "f"
        d = lambda base, k: base if k == 0 else f"{base}_d{k}"  # noqa: E731
        names = [d(y, i) for i in range(self.n)] + [d(F, j) for j in range(self.m)]
        for r in range(self.n_resonances):
            names += [d(f"{F}w{r + 1}", self.m), d(f"{F}w{r + 1}", self.m + 1)]
        return tuple(names)

    @property
    def levels(self) -> tuple[int, ...]:
        """Derivative level of each state relative to e (e^(i): i; F^(j): n + j; F_w,r^(m+k): n + m + k).

        Theorem 1's scaling generalised: ``diag(ω_o^level)`` makes every entry of ``A/ω_o`` O(1).
        """
        n, m = self.n, self.m
        return tuple(range(n + m)) + (n + m, n + m + 1) * self.n_resonances

    @property
    def disturbance_index(self) -> int:
        """Index of the total-disturbance estimate F̂ in the state vector (= n)."""
        return self.n

    @property
    def omega_r(self) -> tuple[sp.Symbol, ...]:
        """Resonant-frequency symbols: ``(omega_r,)`` for one resonance, ``omega_r1, omega_r2, …`` for several."""
        if self.n_resonances == 1:
            return (sp.Symbol("omega_r", positive=True),)
        return tuple(sp.Symbol(f"omega_r{i + 1}", positive=True) for i in range(self.n_resonances))

    @property
    def gain_symbols(self) -> tuple[sp.Symbol, ...]:
        """Observer-gain symbols ``l_1 … l_N``."""
        return tuple(sp.Symbol(f"l_{i + 1}") for i in range(self.order))

    @property
    def symbols(self) -> dict[str, sp.Symbol]:
        """All symbols the structure's expressions use, by name."""
        out = {"s": s, "omega_c": omega_c, "omega_o": omega_o, "b_0": b_0}
        out.update({str(w): w for w in self.omega_r})
        return out

    # -- model --------------------------------------------------------------------------------------------
    @property
    def matrices(self) -> ObserverMatrices:
        """A, b, C, E of the observer model, in the paper's state order (cached per structure)."""
        return _matrices(self)

    def _build_matrices(self) -> ObserverMatrices:
        n, m, N = self.n, self.m, self.order
        A = sp.zeros(N, N)
        for i in range(n - 1):
            A[i, i + 1] = 1
        A[n - 1, n] = 1
        if self.kind == "error":
            k = controller_gains(n)
            for i in range(1, n):  # e^(n) = −k_n e^(n−1) − … − k_2 e' + F − b_0 τ
                A[n - 1, i] = -k[i]
        for j in range(m - 1):
            A[n + j, n + j + 1] = 1
        for r, w in enumerate(self.omega_r):
            p = n + m + 2 * r
            A[n + m - 1, p] = 1
            A[p, p + 1] = 1
            A[p + 1, p] = -(w**2)
        b = sp.zeros(N, 1)
        b[n - 1] = -b_0 if self.kind == "error" else b_0
        C = sp.zeros(1, N)
        C[0, 0] = 1
        E = sp.zeros(N, 1)
        E[n + m - 1] = 1
        return ObserverMatrices(A=A, b=b, C=C, E=E)

    def H(self, gains: Sequence[sp.Expr] | None = None) -> sp.Matrix:
        """Estimation-error matrix ``H = A − L C`` (``gains`` default: the symbols ``l_i``)."""
        L = sp.Matrix(list(gains) if gains is not None else self.gain_symbols)
        mats = self.matrices
        return mats.A - L * mats.C

    def _build_cofactors(self) -> tuple[sp.Expr, tuple[sp.Expr, ...]]:
        M = s * sp.eye(self.order) - self.matrices.A
        d = sp.expand(M.det(method="berkowitz"))
        cof = tuple(sp.expand(M.cofactor(i, 0, method="berkowitz")) for i in range(self.order))
        return d, cof

    def char_poly(self, gains: Sequence[sp.Expr] | None = None) -> sp.Expr:
        """``det(sI − H)`` as an expanded SymPy polynomial in ``s``.

        It equals ``det(sI − A) + Σ_i l_i·cof_i1(sI − A)`` because ``L C`` only changes the first column.
        """
        L = list(gains) if gains is not None else list(self.gain_symbols)
        d, cof = _cofactors(self)
        return sp.expand(d + sum(li * ci for li, ci in zip(L, cof, strict=True)))

    def _build_gains_in_alpha(self) -> tuple[tuple[sp.Symbol, ...], tuple[sp.Expr, ...]]:
        N = self.order
        alpha = sp.symbols(f"alpha_1:{N + 1}")
        coeffs = sp.Poly(self.char_poly(), s).all_coeffs()  # leading 1, then s^(N−1) … s^0
        eqs = [coeffs[i] - alpha[i - 1] for i in range(1, N + 1)]
        (sol,) = sp.linsolve(eqs, list(self.gain_symbols))
        return alpha, tuple(sp.expand(g) for g in sol)

    def gains(self, poles: Sequence[sp.Expr] | None = None) -> tuple[sp.Expr, ...]:
        """Closed-form observer gains ``L = (l_1, …, l_N)`` in state order.

        Parameters
        ----------
        poles : sequence, optional
            Target poles (numbers or SymPy expressions, complex ones in conjugate pairs). Default: all ``N``
            at ``−ω_o``, i.e. target ``(s + ω_o)^N``.
        """
        N = self.order
        if poles is None:
            target = sp.expand((s + omega_o) ** N)
        else:
            poles = list(poles)
            if len(poles) != N:
                raise InputError(f"poles must have {N} entries (observer order), got {len(poles)}")
            target = sp.expand(sp.prod([s - sp.sympify(p) for p in poles]))
        tc = sp.Poly(target, s).all_coeffs()
        alpha, sol = _gains_in_alpha(self)
        sub = dict(zip(alpha, tc[1:], strict=True))
        return tuple(sp.expand(g.subs(sub)) for g in sol)

    def gains_in_target_coefficients(self) -> tuple[tuple[sp.Symbol, ...], tuple[sp.Expr, ...]]:
        """Gains as linear functions of the target coefficients ``α`` of ``s^N + α_1 s^(N−1) + … + α_N``."""
        return _gains_in_alpha(self)


# Symbolic derivations are cached per structure (structures are frozen and hashable).
@cache
def _matrices(structure: ObserverStructure) -> ObserverMatrices:
    return structure._build_matrices()


@cache
def _cofactors(structure: ObserverStructure) -> tuple[sp.Expr, tuple[sp.Expr, ...]]:
    return structure._build_cofactors()


@cache
def _gains_in_alpha(structure: ObserverStructure) -> tuple[tuple[sp.Symbol, ...], tuple[sp.Expr, ...]]:
    return structure._build_gains_in_alpha()


@cache
def reso() -> ObserverStructure:
    """The paper's error-based RESO (n = 2, m = 1, one resonance)."""
    return ObserverStructure(2, 1, 1)


@cache
def gpio() -> ObserverStructure:
    """The paper's error-based GPIO (n = 2, m = 3, no resonance)."""
    return ObserverStructure(2, 3, 0)


@cache
def eso() -> ObserverStructure:
    """The conventional output-based ESO of the literature (n = 2, m = 1)."""
    return ObserverStructure(2, 1, 0, kind="output")
