"""C expression printing: a tracer that runs the design stage's step program and records it as C.

:func:`eadrc.design.program.step_program` is written over scalar arithmetic, so running it on :class:`CExpr`
values (instead of floats) yields the C text of exactly the same operations in exactly the same order. The
``let`` operation of :class:`Tracer` emits ``const REAL name = <expr>;`` and returns a reference to ``name``;
``sat`` prints the clamp against the limit macros.

Evaluation order is kept: ``a + b + c`` in C is ``(a + b) + c`` like Python's left-to-right sum, a right
operand that is itself a sum is parenthesised, and ``a + (-c)·x`` is printed as ``a - c*x`` (exact in IEEE
arithmetic: negation is exact). With ``-std=c99`` GCC does not contract ``a*b + c`` into a fused multiply-add
(``-ffp-contract=off`` is the ISO default), so the double build reproduces the Python reference bit for bit.

Examples
--------
>>> fmt = ConstantFormat("double")
>>> fmt(0.1), ConstantFormat("float")(0.1)
('0.10000000000000001', '0.100000001f')
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..design import InputError

__all__ = ["PRECISIONS", "ConstantFormat", "CExpr", "Tracer"]

PRECISIONS = ("double", "float")

# precedence levels of the printed text: higher binds tighter
_ATOM, _PRODUCT, _SUM = 3, 2, 1


class ConstantFormat:
    """Print a Python float as a C literal that round-trips in the chosen precision.

    ``double``: 17 significant digits (``%.17g``), which always round-trips an IEEE double.
    ``float``: the value rounded to float32, printed with 9 significant digits and an ``f`` suffix.

    Parameters
    ----------
    precision : {"double", "float"}
    """

    def __init__(self, precision: str) -> None:
        if precision not in PRECISIONS:
            raise InputError(f"precision must be one of {PRECISIONS}, got {precision!r}")
        self.precision = precision

    def __call__(self, c: float) -> str:
        """The literal of the finite value ``c`` (a leading minus sign included when negative)."""
        c = float(c)
        if not math.isfinite(c):
            raise InputError(f"constant must be finite to be printed as a C literal, got {c!r}")
        if self.precision == "float":
            with np.errstate(over="ignore", under="ignore"):
                f32 = np.float32(c)
            if not math.isfinite(float(f32)) or (c != 0.0 and f32 == 0.0):
                raise InputError(f"constant {c!r} is outside the float32 range; use precision='double'")
            text = _with_point(f"{float(f32):.9g}")
            return text + "f"
        return _with_point(f"{c:.17g}")


def _with_point(text: str) -> str:
    """Make ``text`` a floating literal (``2`` -> ``2.0``), keeping exponents (``1e-05``)."""
    return text if any(ch in text for ch in ".en") else text + ".0"


@dataclass(frozen=True)
class CExpr:
    """A traced scalar: its C text, the precedence of that text and, when cheap, its negation.

    Arithmetic with other :class:`CExpr` values and Python floats builds new expressions; the result is
    never evaluated, only printed.
    """

    text: str
    prec: int
    fmt: ConstantFormat
    neg: CExpr | None = None

    # -- helpers -------------------------------------------------------------------------------------------
    def _lift(self, other) -> CExpr:
        if isinstance(other, CExpr):
            return other
        if isinstance(other, (int, float)):
            c = float(other)
            lit = self.fmt(abs(c))
            if c < 0 or (c == 0 and math.copysign(1.0, c) < 0):
                return CExpr(f"-{lit}", _PRODUCT, self.fmt, neg=CExpr(lit, _ATOM, self.fmt))
            return CExpr(lit, _ATOM, self.fmt, neg=CExpr(f"-{lit}", _PRODUCT, self.fmt))
        return NotImplemented

    def _wrap(self, at_least: int) -> str:
        return self.text if self.prec >= at_least else f"({self.text})"

    # -- arithmetic ----------------------------------------------------------------------------------------
    def __add__(self, other) -> CExpr:
        b = self._lift(other)
        if b is NotImplemented:
            return NotImplemented
        if b.neg is not None and b.text.startswith("-"):
            return CExpr(f"{self.text} - {b.neg._wrap(_PRODUCT)}", _SUM, self.fmt)
        return CExpr(f"{self.text} + {b._wrap(_PRODUCT)}", _SUM, self.fmt)

    def __radd__(self, other) -> CExpr:
        a = self._lift(other)
        return NotImplemented if a is NotImplemented else a + self

    def __sub__(self, other) -> CExpr:
        b = self._lift(other)
        if b is NotImplemented:
            return NotImplemented
        return CExpr(f"{self.text} - {b._wrap(_PRODUCT)}", _SUM, self.fmt)

    def __rsub__(self, other) -> CExpr:
        a = self._lift(other)
        return NotImplemented if a is NotImplemented else a - self

    def __neg__(self) -> CExpr:
        return CExpr(f"-{self._wrap(_PRODUCT)}", _PRODUCT, self.fmt, neg=self)

    def __mul__(self, other) -> CExpr:
        b = self._lift(other)
        if b is NotImplemented:
            return NotImplemented
        if not isinstance(other, CExpr):
            return b * self  # constant first, ``c * x`` (multiplication is commutative in IEEE arithmetic)
        text = f"{self._wrap(_PRODUCT)} * {b._wrap(_ATOM)}"
        neg = None
        if self.text.startswith("-") and self.neg is not None and self.neg.prec == _ATOM:  # (-c) * x
            neg = CExpr(f"{self.neg.text} * {b._wrap(_ATOM)}", _PRODUCT, self.fmt)
        return CExpr(text, _PRODUCT, self.fmt, neg=neg)

    def __rmul__(self, other) -> CExpr:
        a = self._lift(other)
        return NotImplemented if a is NotImplemented else a * self

    def __truediv__(self, other) -> CExpr:
        b = self._lift(other)
        if b is NotImplemented:
            return NotImplemented
        return CExpr(f"{self._wrap(_PRODUCT)} / {b._wrap(_ATOM)}", _PRODUCT, self.fmt)

    def __str__(self) -> str:
        return self.text


class Tracer:
    """The :class:`~eadrc.design.program.StepOps` of the C printer: records ``let`` bindings as C lines.

    Parameters
    ----------
    precision : {"double", "float"}
    real : str
        The C type name used in declarations.
    lo_macro, hi_macro : str
        Names of the limit macros used by the clamp.
    """

    def __init__(self, precision: str, real: str, lo_macro: str, hi_macro: str,
                 saturated_macro: str = "1u") -> None:
        self.fmt = ConstantFormat(precision)
        self.real = real
        self.lo_macro, self.hi_macro = lo_macro, hi_macro
        self.saturated_macro = saturated_macro
        self.lines: list[str] = []
        self.status_var: str | None = None

    def ref(self, text: str) -> CExpr:
        """An atom (a variable or struct member) as a traced value."""
        return CExpr(text, _ATOM, self.fmt)

    def to_expr(self, value) -> CExpr:
        """A traced value or a Python number as an expression."""
        return value if isinstance(value, CExpr) else self.ref("0")._lift(value)

    def let(self, name: str, value) -> CExpr:
        """Emit ``const REAL name = value;`` and return a reference to ``name``.

        A clamp (the result of :meth:`sat`) is emitted as a branch instead, which also sets the status
        variable ``status`` (:attr:`status_var`): ``u = v; status = 0`` inside the limits, else the clamp
        expression and ``status = saturated_macro``. That is ``status = (u != v) ? saturated : 0`` without
        the second comparison: inside the limits ``v`` is a number and ``u == v``; outside, or for a NaN
        ``v``, ``u != v``.
        """
        if isinstance(value, _Clamp):
            if self.status_var is not None:
                raise RuntimeError("the traced step saturates more than once; one clamp per step is supported")
            self.status_var = "status"
            self.lines += [
                f"{self.real} {name};",
                "unsigned int status;",
                f"if ({value.inside}) {{",
                f"    {name} = {value.v};",
                "    status = 0u;",
                "} else {",
                f"    {name} = {value.text};",
                f"    status = {self.saturated_macro};",
                "}",
            ]
            return self.ref(name)
        self.lines.append(f"const {self.real} {name} = {self.to_expr(value).text};")
        return self.ref(name)

    def sat(self, value, lo: float, hi: float) -> CExpr:
        """The clamp of ``value`` to ``[lo, hi]``; an infinite side is left out (same as ``min(max(v, lo), hi)``).

        The result prints as the conditional expression; :meth:`let` prints it as a branch (see there).
        """
        v = self.to_expr(value)._wrap(_ATOM)
        text = v
        if not math.isinf(hi):
            text = f"{v} > {self.hi_macro} ? {self.hi_macro} : {text}"
        if not math.isinf(lo):
            inner = text if text == v else f"({text})"
            text = f"{v} < {self.lo_macro} ? {self.lo_macro} : {inner}"
        # The within-limits test is false for a NaN v. With both limits, `!(v > hi)` after `v >= lo` (v is a
        # number there) is `v <= hi` and lets x86 compare against the constant in memory (one load fewer).
        if math.isinf(lo):
            inside = f"{v} <= {self.hi_macro}" if not math.isinf(hi) else "1"
        elif math.isinf(hi):
            inside = f"{v} >= {self.lo_macro}"
        else:
            inside = f"{v} >= {self.lo_macro} && !({v} > {self.hi_macro})"
        return _Clamp(text, _SUM - 1 if text != v else _ATOM, self.fmt, v=v, inside=inside)


@dataclass(frozen=True)
class _Clamp(CExpr):
    """A traced clamp: the conditional expression (``text``), its operand ``v`` and the within-limits test."""

    v: str = ""
    inside: str = ""
