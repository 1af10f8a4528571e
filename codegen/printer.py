"""C expression printing: a tracer that runs the design stage's step program and records it as C.

:func:`eadrc.design.program.step_program` is written over scalar arithmetic, so running it on :class:`CExpr`
values (instead of floats) yields the C text of exactly the same operations in exactly the same order. The
``let`` operation of :class:`Tracer` emits ``const REAL name = <expr>;`` and returns a reference to ``name``;
``sat`` prints the clamp against the limit macros, ``branch`` an ``if``/``else``.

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

from ..design import InputError, program
from ..errors import InternalError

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

    def _left(self) -> str:
        """Left operand of ``+``/``-``: a sum as it is (left to right), a product in parentheses (MISRA C:2012
        rule 12.1: precedence made explicit; the grouping is the one C gives anyway)."""
        return self.text if self.prec != _PRODUCT else f"({self.text})"

    # -- arithmetic ----------------------------------------------------------------------------------------
    def __add__(self, other) -> CExpr:
        b = self._lift(other)
        if b is NotImplemented:
            return NotImplemented
        if b.neg is not None and b.text.startswith("-"):
            return CExpr(f"{self._left()} - {b.neg._wrap(_ATOM)}", _SUM, self.fmt)
        return CExpr(f"{self._left()} + {b._wrap(_ATOM)}", _SUM, self.fmt)

    def __radd__(self, other) -> CExpr:
        a = self._lift(other)
        return NotImplemented if a is NotImplemented else a + self

    def __sub__(self, other) -> CExpr:
        b = self._lift(other)
        if b is NotImplemented:
            return NotImplemented
        return CExpr(f"{self._left()} - {b._wrap(_ATOM)}", _SUM, self.fmt)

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
    """The :class:`~eadrc.design.program.StepOps` of the C printer (:attr:`ops`): records the program as C lines.

    ``let`` emits ``const REAL name = value;``; ``sat`` a clamp branch that also sets ``name_status``;
    ``branch`` an ``if``/``else`` that assigns its outputs (declared before it, or written straight into the
    outputs of an enclosing branch of the same names, or into the lvalue ``outputs`` maps the name to; an
    assignment of a value to itself is left out); ``within`` and ``finite`` print comparisons against
    ``PREFIX_E_MAX`` and ``FLT_MAX``/``DBL_MAX`` (``<float.h>``). Status bits print as the ``PREFIX_STATUS_*``
    macros.

    Parameters
    ----------
    precision : {"double", "float"}
    real : str
        The C type name used in declarations.
    prefix : str
        The macro prefix: ``PREFIX_U_MIN``, ``PREFIX_U_MAX``, ``PREFIX_E_MAX``, ``PREFIX_STATUS_*``.
    outputs : mapping of str to str, optional
        Branch output names written straight into C lvalues (e.g. ``{"u": "s->u"}``), without a local.
    """

    def __init__(self, precision: str, real: str, prefix: str, outputs: dict[str, str] | None = None) -> None:
        self.fmt = ConstantFormat(precision)
        self.real = real
        self.prefix = prefix
        self.real_max = "FLT_MAX" if precision == "float" else "DBL_MAX"
        self.status_macros = {getattr(program, k): f"{prefix}_{k}" for k in program.__all__
                              if k.startswith("STATUS_") and k != "STATUS_REJECTED"}
        self.lines: list[str] = []
        self.outputs = dict(outputs or {})
        self._declared: set[str] = set(self.outputs.values())
        self._unsigned: set[str] = set()
        self.ops = program.StepOps(let=self.let, sat=self.sat, within=self.within, finite=self.finite,
                                   branch=self.branch)

    def ref(self, text: str) -> CExpr:
        """An atom (a variable or struct member) as a traced value."""
        return CExpr(text, _ATOM, self.fmt)

    def to_expr(self, value) -> CExpr:
        """A traced value or a Python number as an expression."""
        return value if isinstance(value, CExpr) else self.ref("0")._lift(value)

    def text(self, value) -> str:
        """C text of a traced value, a real constant or a status (a Python int: its macro, ``0u`` for none)."""
        if isinstance(value, int) and not isinstance(value, bool):
            return self.status_macros[value] if value else "0u"
        return self.to_expr(value).text

    def _is_unsigned(self, value) -> bool:
        return (isinstance(value, int) and not isinstance(value, bool)) or (
            isinstance(value, CExpr) and value.text in self._unsigned)

    def let(self, name: str, value) -> CExpr:
        """Emit ``const REAL name = value;`` and return a reference to ``name``."""
        self.lines.append(f"const {self.real} {name} = {self.to_expr(value).text};")
        return self.ref(name)

    def sat(self, name: str, value, lo: float, hi: float) -> tuple[CExpr, CExpr]:
        """The clamp of ``value`` to ``[lo, hi]`` as a branch; an infinite side is left out (same as
        ``min(max(v, lo), hi)`` with ``status = (u != v) ? SATURATED : 0``).

        Inside the limits ``u = v`` and the status is 0, else the clamp expression and ``PREFIX_STATUS_SATURATED``;
        a NaN ``v`` fails the within-limits test (and stays NaN, as in ``min``/``max``).
        """
        v = self.to_expr(value)._wrap(_ATOM)
        lo_m, hi_m = f"{self.prefix}_U_MIN", f"{self.prefix}_U_MAX"
        text = v
        if not math.isinf(hi):
            text = f"({v} > {hi_m}) ? {hi_m} : {text}"
        if not math.isinf(lo):
            inner = text if text == v else f"({text})"
            text = f"({v} < {lo_m}) ? {lo_m} : {inner}"
        # With both limits, `!(v > hi)` after `v >= lo` (v is a number there) is `v <= hi` and lets x86 compare
        # against the constant in memory (one load fewer).
        if math.isinf(lo):
            inside = f"{v} <= {hi_m}"
        elif math.isinf(hi):
            inside = f"{v} >= {lo_m}"
        else:
            inside = f"({v} >= {lo_m}) && !({v} > {hi_m})"
        st = f"{name}_status"
        self._unsigned.add(st)
        self.lines += [
            f"{self.real} {name};",
            f"unsigned int {st};",
            f"if ({inside}) {{",
            f"    {name} = {v};",
            f"    {st} = 0u;",
            "} else {",
            f"    {name} = {text};",
            f"    {st} = {self.status_macros[program.STATUS_SATURATED]};",
            "}",
        ]
        return self.ref(name), self.ref(st)

    def within(self, value, bound: float) -> str:
        """``-E_MAX <= value <= E_MAX`` (false for a NaN); ``bound`` is printed as ``PREFIX_E_MAX``."""
        v = self.to_expr(value)._wrap(_SUM)
        return f"({v} <= {self.prefix}_E_MAX) && ({v} >= -{self.prefix}_E_MAX)"

    def finite(self, value) -> str:
        """``value`` is finite, without libm: a NaN fails every ordered comparison, ±inf lies beyond REAL_MAX."""
        v = self.to_expr(value)._wrap(_SUM)
        return f"({v} >= -{self.real_max}) && ({v} <= {self.real_max})"

    def branch(self, cond: str, then, orelse, names: tuple[str, ...]) -> tuple[CExpr, ...]:
        """Emit ``if (cond) { …then…; names = … } else { …orelse…; names = … }`` and return the names.

        Outputs not yet declared are declared before the ``if`` (``unsigned int`` for status values, else
        REAL); an output already declared by an enclosing branch is assigned directly.
        """
        names = tuple(self.outputs.get(n, n) for n in names)
        new = [n for n in names if n not in self._declared]
        self._declared.update(new)
        outer, blocks, unsigned = self.lines, [], set()
        for fn in (then, orelse):
            saved = set(self._declared)
            self.lines = []
            values = fn()
            if len(values) != len(names):
                raise InternalError(f"branch outputs {names} got {len(values)} values")
            written: list[str] = []
            for n, val in zip(names, values, strict=True):
                if self._is_unsigned(val):
                    unsigned.add(n)
                text = self.text(val)
                if any(w in text for w in written):
                    raise InternalError(f"branch output {n} = {text} reads an output assigned before it")
                if text != n:
                    self.lines.append(f"{n} = {text};")
                    written.append(n)
            blocks.append(self.lines)
            self._declared = saved
        self.lines = outer
        self._unsigned |= unsigned
        reals = [n for n in new if n not in unsigned]
        if reals:
            self.lines.append(f"{self.real} {', '.join(reals)};")
        if any(n in unsigned for n in new):
            self.lines.append(f"unsigned int {', '.join(n for n in new if n in unsigned)};")
        self.lines.append(f"if ({cond}) {{")
        self.lines += ["    " + ln for ln in blocks[0]]
        self.lines.append("} else {")
        self.lines += ["    " + ln for ln in blocks[1]]
        self.lines.append("}")
        return tuple(self.ref(n) for n in names)
