"""The one definition of the discrete controller step.

:func:`step_program` is written over scalar arithmetic only, so the same code runs on Python floats (the
reference :func:`step`), on CasADi symbols (the simulator builds its graph from it) and on the C printer's
expression tracer (the generated C is this program printed). An ``ops`` object supplies the two operations
that differ between them: ``let`` (bind a named intermediate) and ``sat`` (saturate).

Known zeros are skipped and unit coefficients are not multiplied, here, once, for every back end.

Examples
--------
>>> from eadrc.design import Design
>>> dd = Design().discretize(1e-3)
>>> st = step(dd, initial_state(dd), 0.01)
>>> round(st.u, 6)
0.903067
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from .discrete import DiscreteDesign

__all__ = [
    "StepOps",
    "StepOutput",
    "FLOAT_OPS",
    "step_program",
    "ControllerState",
    "initial_state",
    "reset",
    "step",
    "STATUS_NONFINITE",
    "STATUS_SATURATED",
    "plan",
    "reset_program",
    "run",
]

T = TypeVar("T")

STATUS_NONFINITE = 1
"""Status bit: the last input sample was not finite; the command was held and the state left untouched."""
STATUS_SATURATED = 2
"""Status bit: the last command was saturated."""


@dataclass(frozen=True)
class StepOps:
    """Back-end operations for :func:`step_program`.

    Attributes
    ----------
    let : callable ``(name, value) -> value``
        Bind an intermediate (identity for numbers; the C tracer emits an assignment).
    sat : callable ``(value, lo, hi) -> value``
        Saturate to ``[lo, hi]`` (only called when a limit is finite).
    """

    let: Callable[[str, Any], Any]
    sat: Callable[[Any, float, float], Any]


FLOAT_OPS = StepOps(let=lambda _name, v: v, sat=lambda v, lo, hi: min(max(v, lo), hi))


@dataclass(frozen=True)
class StepOutput(Generic[T]):
    """What one step computes: command ``u``, next predicted state ``x``, innovation ``nu``, raw command ``v``
    and the corrected estimate ``xhat`` of this sample (``x̂ = x̄ + Lc·ν``: ê, F̂, …)."""

    u: T
    x: tuple[T, ...]
    nu: T
    v: T
    xhat: tuple[T, ...]


@dataclass(frozen=True)
class _Plan:
    """The design's coefficients as Python floats with the zero pattern resolved (built once per design)."""

    n_states: int
    Lc: tuple[tuple[int, float], ...]
    Kw: tuple[tuple[int, float], ...]
    kx: float
    Ad: tuple[tuple[tuple[int, float], ...], ...]
    Bd: tuple[float, ...]
    Lp: tuple[float, ...]
    lo: float
    hi: float


_PLANS: weakref.WeakKeyDictionary[DiscreteDesign, _Plan] = weakref.WeakKeyDictionary()


def plan(dd: DiscreteDesign) -> _Plan:
    """The coefficient plan of ``dd``, built once per (immutable) design and dropped with it."""
    p = _PLANS.get(dd)
    if p is None:
        nz = lambda row: tuple((j, float(c)) for j, c in enumerate(row) if c != 0.0)  # noqa: E731
        p = _Plan(
            n_states=dd.order,
            Lc=nz(dd.Lc),
            Kw=nz(dd.Kw),
            kx=float(dd.kx),
            Ad=tuple(nz(r) for r in dd.Ad),
            Bd=tuple(float(c) for c in dd.Bd),
            Lp=tuple(float(c) for c in dd.Lp),
            lo=float(dd.u_min),
            hi=float(dd.u_max),
        )
        _PLANS[dd] = p
    return p


def _term(c: float, x):
    if c == 1.0:
        return x
    if c == -1.0:
        return -x
    return c * x


def _lin(terms):
    """Sum of ``c·x`` over the given (coefficient, value) pairs; the first term starts the sum."""
    acc = None
    for c, x in terms:
        t = _term(c, x)
        acc = t if acc is None else acc + t
    return 0.0 if acc is None else acc


def step_program(dd: DiscreteDesign, x: Sequence[T], e: T, ops: StepOps = FLOAT_OPS) -> StepOutput[T]:
    """One controller sample on the predicted state ``x`` and the measured error ``e``.

    ::

        ν  = e − x̄_1
        x̂_i = x̄_i + Lc_i·ν                 (only where Lc_i ≠ 0)
        v  = k_x·e + Σ Kw_i·x̂_i
        u  = sat(v)                        (only where a limit is finite)
        x̄⁺_i = Σ_j Ad_ij·x̂_j + Bd_i·u + Lp_i·ν
    """
    p = plan(dd)
    nu = ops.let("nu", e - x[0])
    xhat = list(x)
    for i, c in p.Lc:
        xhat[i] = ops.let(f"xh{i}", x[i] + _term(c, nu))
    v = ops.let("v", _lin([(p.kx, e)] + [(c, xhat[i]) for i, c in p.Kw]))
    if math.isinf(p.lo) and math.isinf(p.hi):
        u = v
    else:
        u = ops.let("u", ops.sat(v, p.lo, p.hi))
    nxt = []
    for i in range(p.n_states):
        terms = [(c, xhat[j]) for j, c in p.Ad[i]]
        if p.Bd[i] != 0.0:
            terms.append((p.Bd[i], u))
        if p.Lp[i] != 0.0:
            terms.append((p.Lp[i], nu))
        nxt.append(_lin(terms))
    return StepOutput(u=u, x=tuple(nxt), nu=nu, v=v, xhat=tuple(xhat))


# -- Python reference ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ControllerState:
    """Controller state owned by the caller: predicted observer state, last command, status bits.

    ``xhat`` is the corrected estimate of the last sample (ê, ê', F̂, …), for inspection; None before the
    first step.
    """

    x: tuple[float, ...]
    u: float = 0.0
    status: int = 0
    xhat: tuple[float, ...] | None = None


def initial_state(dd: DiscreteDesign) -> ControllerState:
    """Zero state (what the C ``NAME_init`` sets)."""
    return ControllerState(x=(0.0,) * dd.order)


def reset_program(dd: DiscreteDesign, e0: T, u0: T) -> tuple[T, ...]:
    """The bumpless-start state for a measured error ``e0`` and the applied command ``u0`` (scalar arithmetic).

    ``x̄ = [e0, 0, …, F̂0, 0, …]`` with ``F̂0 = (u0 − k_x·e0)/Kw_F``, so that the law gives ``u0`` back: the
    first step with ``e = e0`` has zero innovation and returns ``u0`` (within the limits). Like
    :func:`step_program`, written once for every back end (the C printer traces it for ``NAME_reset``).
    """
    p = plan(dd)
    iF = dd.design.observer.disturbance_index
    x: list = [0.0] * p.n_states
    x[0] = e0
    x[iF] = (u0 - _term(p.kx, e0)) / dict(p.Kw)[iF]
    return tuple(x)


def reset(dd: DiscreteDesign, e0: float, u0: float) -> ControllerState:
    """Bumpless start from a measured error ``e0`` and the command ``u0`` being applied.

    The state is :func:`reset_program`'s: the first step with ``e = e0`` returns ``u0`` (within the limits).
    """
    x = reset_program(dd, float(e0), float(u0))
    return ControllerState(x=tuple(float(v) for v in x), u=float(u0), status=0)


def step(dd: DiscreteDesign, state: ControllerState, e: float) -> ControllerState:
    """One sample of the reference controller; returns the new state, whose ``u`` is the command.

    A non-finite ``e`` holds the last command, leaves the observer state untouched and sets
    :data:`STATUS_NONFINITE`.
    """
    if not math.isfinite(e):
        return ControllerState(x=state.x, u=state.u, status=STATUS_NONFINITE, xhat=state.xhat)
    out = step_program(dd, state.x, float(e))
    status = STATUS_SATURATED if out.u != out.v else 0
    return ControllerState(x=out.x, u=out.u, status=status, xhat=out.xhat)


def run(dd: DiscreteDesign, errors: Sequence[float], state: ControllerState | None = None) -> list[float]:
    """Commands for a sequence of error samples (open loop in e), starting from ``state`` or zero."""
    st = initial_state(dd) if state is None else state
    out = []
    for e in errors:
        st = step(dd, st, e)
        out.append(st.u)
    return out
