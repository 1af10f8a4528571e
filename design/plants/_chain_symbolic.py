"""The chain's symbolic model (SymPy, imported on first use): its symbols and θ_k/τ by Cramer's rule."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...caching import cached
from .._validate import InputError
from ..limits import check

if TYPE_CHECKING:
    import sympy as sp

__all__ = ["chain_symbols", "chain_transfer_function"]

_NAMES = ("J_1", "J_2", "J_3", "kappa_1", "kappa_2", "c_1", "c_2", "c_3")


@cached(maxsize=1)
def _symbols() -> tuple[sp.Symbol, ...]:
    """``s, J_1, J_2, J_3, kappa_1, kappa_2, c_1, c_2, c_3`` (SymPy imported on first use)."""
    import sympy as sp

    return (sp.Symbol("s"), *sp.symbols("J_1 J_2 J_3", positive=True), *sp.symbols("kappa_1 kappa_2", positive=True),
            *sp.symbols("c_1 c_2 c_3", nonnegative=True))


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
