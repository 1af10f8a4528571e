"""Text of symbolic expressions for people: polynomials in s by power, factored, shortest form (``eadrc derive``)."""

from __future__ import annotations

import sympy as sp

__all__ = ["TEXT_COLUMNS", "S", "shorter", "by_power", "factored", "poly_text"]

TEXT_COLUMNS = 160
"""Width of the text format's pretty-printed matrices (SymPy wraps at 80 columns otherwise)."""

S = sp.Symbol("s")


def shorter(expr: sp.Expr) -> str:
    """``expr`` as text, factored when that is shorter."""
    plain, fac = str(expr), str(sp.factor(expr))
    return fac if len(fac) < len(plain) else plain


def by_power(poly: sp.Expr, indent: str = "  ") -> list[str]:
    """One line per power of s, highest first: ``s^k: <coefficient>`` (each coefficient factored when shorter)."""
    p = sp.Poly(sp.expand(poly), S)
    return [f"{indent}s^{k}: {shorter(c)}" for (k,), c in p.terms()]


def factored(name: str, poly: sp.Expr) -> list[str]:
    """``name = c·F1^k1·F2…`` from ``sympy.factor_list`` over the other symbols; factors of degree <= 2 in s inline,
    longer ones named ``P1, P2, …`` and listed :func:`by_power`."""
    const, factors = sp.factor_list(sp.expand(poly), S)
    parts = [] if const == 1 else [str(const)]
    long: list[tuple[str, sp.Expr]] = []
    for f, k in factors:
        if sp.degree(f, S) <= 2:
            text = str(f) if f.is_Symbol else f"({f})"
        else:
            text = f"P{len(long) + 1}"
            long.append((text, f))
        parts.append(text if k == 1 else f"{text}**{k}")
    if parts == ["P1"]:  # no factor found
        f = long[0][1]
        return [f"  {name} (no factor found; degree {sp.degree(f, S)} in s), by power of s:", *by_power(f, "    ")]
    lines = [f"  {name} = {'*'.join(parts) or '1'}"]
    for label, f in long:
        lines.append(f"    {label} (degree {sp.degree(f, S)} in s), by power of s:")
        lines += by_power(f, indent="      ")
    return lines


def poly_text(coeffs: list[float]) -> str:
    """``c0*s^n + … + cn`` of numeric coefficients, highest power first (zero terms left out)."""
    deg = len(coeffs) - 1
    return " + ".join(f"{c:.10g}*s^{deg - i}" if deg - i > 1 else (f"{c:.10g}*s" if deg - i == 1 else f"{c:.10g}")
                      for i, c in enumerate(coeffs) if c != 0.0).replace("+ -", "- ")
