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

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..caching import cached
from ._validate import InputError, choice, integer_at_least

if TYPE_CHECKING:  # SymPy is imported where it is used: the numeric design and the CLI start without it
    import sympy as sp

__all__ = [
    "ObserverStructure",
    "ObserverMatrices",
    "reso",
    "gpio",
    "eso",
    "s",  # noqa: F822 - module __getattr__
    "omega_c",  # noqa: F822 - module __getattr__
    "omega_o",  # noqa: F822 - module __getattr__
    "b_0",  # noqa: F822 - module __getattr__
    "controller_gains",
    "controller_gains_numeric",
]

_SYMBOL_NAMES = ("s", "omega_c", "omega_o", "b_0")


@cached(maxsize=1)
def _symbols() -> tuple[sp.Symbol, sp.Symbol, sp.Symbol, sp.Symbol]:
    """The module's SymPy symbols ``s, omega_c, omega_o, b_0`` (SymPy imported on first use)."""
    import sympy as sp

    return (sp.Symbol("s"), sp.Symbol("omega_c", positive=True), sp.Symbol("omega_o", positive=True),
            sp.Symbol("b_0", nonzero=True))


def __getattr__(name: str):
    """``s``, ``omega_c``, ``omega_o``, ``b_0``: created (and SymPy imported) when first asked for."""
    if name in _SYMBOL_NAMES:
        return _symbols()[_SYMBOL_NAMES.index(name)]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def controller_gains(n: int) -> tuple[sp.Expr, ...]:
    """Controller gains ``(k_1, …, k_n)`` from ``s^n + k_n s^(n−1) + … + k_1 = (s + ω_c)^n``.

    >>> controller_gains(2)
    (omega_c**2, 2*omega_c)
    """
    import sympy as sp

    integer_at_least("n", n, 1)
    omega_c = _symbols()[1]
    return tuple(sp.binomial(n, i - 1) * omega_c ** (n - i + 1) for i in range(1, n + 1))


def controller_gains_numeric(n: int, wc: float) -> tuple[float, ...]:
    """The numbers of :func:`controller_gains` at ``ω_c = wc``: ``binom(n, i−1)·wc^(n−i+1)`` (no SymPy).

    >>> controller_gains_numeric(2, 8.0)
    (64.0, 16.0)
    """
    integer_at_least("n", n, 1)
    return tuple(math.comb(n, i - 1) * wc ** (n - i + 1) for i in range(1, n + 1))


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
    def label(self) -> str:
        """:attr:`name` for people: the paper's members as they are, any other with its state count N
        (``n4-m1-r1 (7 states)``), so that the name says what the README and the generated header count."""
        name = self.name
        return name if name in ("reso", "gpio", "eso") else f"{name} ({self.order} states)"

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
        import sympy as sp

        if self.n_resonances == 1:
            return (sp.Symbol("omega_r", positive=True),)
        return tuple(sp.Symbol(f"omega_r{i + 1}", positive=True) for i in range(self.n_resonances))

    @property
    def gain_symbols(self) -> tuple[sp.Symbol, ...]:
        """Observer-gain symbols ``l_1 … l_N``."""
        import sympy as sp

        return tuple(sp.Symbol(f"l_{i + 1}") for i in range(self.order))

    @property
    def symbols(self) -> dict[str, sp.Symbol]:
        """All symbols the structure's expressions use, by name."""
        out = dict(zip(_SYMBOL_NAMES, _symbols(), strict=True))
        out.update({str(w): w for w in self.omega_r})
        return out

    # -- model --------------------------------------------------------------------------------------------
    @property
    def matrices(self) -> ObserverMatrices:
        """A, b, C, E of the observer model, in the paper's state order (cached per structure)."""
        return _matrices(self)

    def _build_matrices(self) -> ObserverMatrices:
        import sympy as sp

        b_0 = _symbols()[3]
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
        import sympy as sp

        L = sp.Matrix(list(gains) if gains is not None else self.gain_symbols)
        mats = self.matrices
        return mats.A - L * mats.C

    def _build_cofactors(self) -> tuple[sp.Expr, tuple[sp.Expr, ...]]:
        import sympy as sp

        s = _symbols()[0]
        M = s * sp.eye(self.order) - self.matrices.A
        d = sp.expand(M.det(method="berkowitz"))
        cof = tuple(sp.expand(M.cofactor(i, 0, method="berkowitz")) for i in range(self.order))
        return d, cof

    def char_poly(self, gains: Sequence[sp.Expr] | None = None) -> sp.Expr:
        """``det(sI − H)`` as an expanded SymPy polynomial in ``s``.

        It equals ``det(sI − A) + Σ_i l_i·cof_i1(sI − A)`` because ``L C`` only changes the first column.
        """
        import sympy as sp

        L = list(gains) if gains is not None else list(self.gain_symbols)
        d, cof = _cofactors(self)
        return sp.expand(d + sum(li * ci for li, ci in zip(L, cof, strict=True)))

    def _build_gains_in_alpha(self) -> tuple[tuple[sp.Symbol, ...], tuple[sp.Expr, ...]]:
        import sympy as sp

        s = _symbols()[0]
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
        import sympy as sp

        s, _, omega_o, _ = _symbols()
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

    # -- numbers without SymPy ------------------------------------------------------------------------------
    def numeric_model(self, wc: float, wr: Sequence[float], b0: float) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` of :attr:`matrices` at ``ω_c = wc``, ``ω_r = wr``, ``b_0 = b0``, built from numbers.

        Entry by entry the same arithmetic as evaluating the symbolic matrices (``−binom·ω_c^p``, ``−ω_r²``,
        ``∓b_0``); ``tests/test_numeric_design.py`` compares the two.
        """
        n, m, N = self.n, self.m, self.order
        wr = tuple(float(w) for w in wr)
        if len(wr) != self.n_resonances:
            raise InputError(f"wr must have {self.n_resonances} entries, got {len(wr)}")
        A = np.zeros((N, N))
        for i in range(n - 1):
            A[i, i + 1] = 1.0
        A[n - 1, n] = 1.0
        if self.kind == "error":
            k = controller_gains_numeric(n, wc)
            for i in range(1, n):
                A[n - 1, i] = -k[i]
        for j in range(m - 1):
            A[n + j, n + j + 1] = 1.0
        for r, w in enumerate(wr):
            p = n + m + 2 * r
            A[n + m - 1, p] = 1.0
            A[p, p + 1] = 1.0
            A[p + 1, p] = -(w**2)
        b = np.zeros(N)
        b[n - 1] = -b0 if self.kind == "error" else b0
        return A, b

    def numeric_char_poly_parts(self, wc: float, wr: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """``det(sI − A)`` and the cofactors ``cof_i1(sI − A)`` as coefficient arrays (highest power first).

        ``det(sI − H) = d(s) + Σ_i l_i·cof_i(s)`` (:meth:`char_poly`). The family's chain structure gives them
        as products of known factors: with ``P(s) = s^n + k_n s^(n−1) + … + k_2 s`` (the embedded controller
        gains; ``s^n`` for the output-based ESO) and ``R(s) = Π_r (s² + ω_r²)``, ``d = P·s^m·R``; the state
        ``e^(i)`` has ``cof = (s^(n−1−i) + k_n s^(n−2−i) + … + k_(i+2))·s^m·R``, ``F^(j)`` has ``s^(m−1−j)·R``,
        and resonance r has ``s·R/(s² + ω_r²)`` and ``R/(s² + ω_r²)``. Every coefficient is a sum of products
        of positive numbers: no cancellation.

        Returns
        -------
        d : numpy.ndarray
            ``N + 1`` coefficients of ``det(sI − A)`` (monic).
        cof : numpy.ndarray
            ``N × N``: column i holds the ``N`` coefficients of ``s^(N−1) … s^0`` of the cofactor of state i.
        """
        n, m, N = self.n, self.m, self.order
        wr = tuple(float(w) for w in wr)
        if len(wr) != self.n_resonances:
            raise InputError(f"wr must have {self.n_resonances} entries, got {len(wr)}")
        k = controller_gains_numeric(n, wc) if self.kind == "error" else (0.0,) * n
        chain = [1.0, *(k[i] for i in range(n - 1, 0, -1))]  # 1, k_n, …, k_2
        P = np.array([*chain, 0.0])
        factors = [np.array([1.0, 0.0, w**2]) for w in wr]

        def prod(polys) -> np.ndarray:
            out = np.array([1.0])
            for q in polys:
                out = np.polymul(out, q)
            return out

        R = prod(factors)
        sm = np.array([1.0] + [0.0] * m)
        d = np.polymul(np.polymul(P, sm), R)
        cols = [np.polymul(np.polymul(np.array(chain[: n - i]), sm), R) for i in range(n)]
        cols += [np.polymul(np.array([1.0] + [0.0] * (m - 1 - j)), R) for j in range(m)]
        for r in range(self.n_resonances):
            others = prod(f for q, f in enumerate(factors) if q != r)
            cols += [np.polymul(np.array([1.0, 0.0]), others), others]
        cof = np.zeros((N, N))
        for i, c in enumerate(cols):
            cof[N - c.size:, i] = c
        return d, cof

    def numeric_gains(self, wc: float, wr: Sequence[float], alpha: Sequence[float]) -> np.ndarray:
        """Observer gains L (state order) that make ``det(sI − H) = s^N + α_1 s^(N−1) + … + α_N``, from numbers.

        The numeric counterpart of :meth:`gains_in_target_coefficients`: the coefficients of
        :meth:`numeric_char_poly_parts` matched to ``α``: a linear system. For one resonance or none it is lower
        triangular with a unit diagonal (forward substitution); otherwise it is solved after Theorem 1's scaling
        (``s = ω·σ`` with ``ω = |α_N|^(1/N)``, gain i scaled by ``ω^(level_i + 1)``), which makes its entries O(1).
        ``tests/test_numeric_design.py`` checks it against the SymPy closed form (1e-12 relative over the family).
        """
        N = self.order
        alpha = np.asarray(alpha, dtype=float).reshape(-1)
        if alpha.size != N:
            raise InputError(f"alpha must have {N} entries (observer order), got {alpha.size}")
        d, cof = self.numeric_char_poly_parts(wc, wr)
        rhs = alpha - d[1:]
        if not np.any(np.triu(cof, 1)) and np.all(np.diag(cof) == 1.0):
            x = np.zeros(N)  # forward substitution: invariant under the scaling, so done unscaled
            for i in range(N):
                x[i] = rhs[i] - cof[i, :i] @ x[:i]
            return x
        w = abs(float(alpha[-1])) ** (1.0 / N) or 1.0
        rows = w ** -np.arange(1.0, N + 1.0)  # row k: the coefficient of s^(N−1−k)
        cols = w ** (np.array(self.levels, dtype=float) + 1.0)
        x = np.linalg.solve(cof * rows[:, None] * cols[None, :], rhs * rows)
        return x * cols

    def gains_in_target_coefficients(self) -> tuple[tuple[sp.Symbol, ...], tuple[sp.Expr, ...]]:
        """Gains as linear functions of the target coefficients ``α`` of ``s^N + α_1 s^(N−1) + … + α_N``."""
        return _gains_in_alpha(self)


# Symbolic derivations are cached per structure (structures are frozen and hashable).
@cached(maxsize=32)
def _matrices(structure: ObserverStructure) -> ObserverMatrices:
    return structure._build_matrices()


@cached(maxsize=32)
def _cofactors(structure: ObserverStructure) -> tuple[sp.Expr, tuple[sp.Expr, ...]]:
    return structure._build_cofactors()


@cached(maxsize=32)
def _gains_in_alpha(structure: ObserverStructure) -> tuple[tuple[sp.Symbol, ...], tuple[sp.Expr, ...]]:
    return structure._build_gains_in_alpha()


@cached(maxsize=1)
def reso() -> ObserverStructure:
    """The paper's error-based RESO (n = 2, m = 1, one resonance)."""
    return ObserverStructure(2, 1, 1)


@cached(maxsize=1)
def gpio() -> ObserverStructure:
    """The paper's error-based GPIO (n = 2, m = 3, no resonance)."""
    return ObserverStructure(2, 3, 0)


@cached(maxsize=1)
def eso() -> ObserverStructure:
    """The conventional output-based ESO of the literature (n = 2, m = 1)."""
    return ObserverStructure(2, 1, 0, kind="output")
