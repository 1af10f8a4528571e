"""The one definition of the discrete controller step and of its bumpless reset.

:func:`step_program` and :func:`reset_program` are written over scalar arithmetic only, so the same code runs
on Python floats (the reference :func:`step` and :func:`reset`), on CasADi symbols (the simulator builds its
graph from it) and on the C printer's expression tracer (the generated ``NAME_step`` and ``NAME_reset`` are
these programs printed). A :class:`StepOps` object supplies the operations that differ between them.

The step survives any input sample: the command it returns is always finite and within ``[u_min, u_max]``.

* ``|e| <= e_max`` fails (``e`` beyond the plausibility bound :attr:`DiscreteDesign.e_max`, or NaN, or
  ``±inf``): the last command is held and the state left untouched; status :data:`STATUS_IMPLAUSIBLE` (finite
  ``e``) or :data:`STATUS_NONFINITE` (NaN, ``±inf``).
* the new state is not finite (one test on the sum of its entries; a NaN or infinite command always reaches
  it through ``Bd·u``): the command is held and the state is reset bumplessly from the held command and this
  sample (the reset program with ``(e, u_prev)``); status :data:`STATUS_RESET`.
* otherwise the new state and command; :data:`STATUS_SATURATED` when the command was clamped.

Known zeros are skipped and unit coefficients are not multiplied, here, once, for every back end.

Examples
--------
>>> from eadrc.design import Design
>>> dd = Design().discretize(1e-3)
>>> st = step(dd, initial_state(dd), 0.01)
>>> round(st.u, 6), st.status
(0.903067, 0)
>>> step(dd, st, float("nan")).status == STATUS_NONFINITE, step(dd, st, 1e9).u == st.u
(True, True)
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
    "STATUS_IMPLAUSIBLE",
    "STATUS_RESET",
    "STATUS_REJECTED",
    "plan",
    "reset_program",
    "run",
]

T = TypeVar("T")

STATUS_NONFINITE = 1
"""Status bit: the sample ``e`` was NaN or ±inf: command held, state untouched (reset: ``e0`` or ``u0``, refused)."""
STATUS_SATURATED = 2
"""Status bit: the command was clamped to the limits (reset: ``u0`` was)."""
STATUS_IMPLAUSIBLE = 4
"""Status bit: the finite sample had ``|e| > e_max``: command held, state untouched (reset: ``e0``, refused)."""
STATUS_RESET = 8
"""Status bit: the new state was not finite: command held, state reset bumplessly from it and the sample."""
STATUS_REJECTED = STATUS_NONFINITE | STATUS_IMPLAUSIBLE
"""The bits of a rejected sample (either one is set alone)."""


@dataclass(frozen=True)
class StepOps:
    """Back-end operations for :func:`step_program` and :func:`reset_program`.

    Attributes
    ----------
    let : callable ``(name, value) -> value``
        Bind an intermediate (identity for numbers; the C tracer emits an assignment).
    sat : callable ``(name, value, lo, hi) -> (value, status)``
        Saturate to ``[lo, hi]`` and tell whether it clamped (:data:`STATUS_SATURATED`, else ``0``); only
        called when a limit is finite.
    within : callable ``(value, bound) -> condition``
        ``-bound <= value <= bound`` (false for a NaN).
    finite : callable ``(value) -> condition``
        ``value`` is neither NaN nor ±inf.
    branch : callable ``(condition, then, orelse, names) -> tuple``
        ``then()`` if the condition holds, else ``orelse()``: two callables returning tuples of the same length,
        named ``names`` (the C tracer prints an ``if``/``else`` assigning them; CasADi evaluates both and
        selects). Python ints in the tuples are status bits, everything else real.
    """

    let: Callable[[str, Any], Any]
    sat: Callable[[str, Any, float, float], tuple[Any, Any]]
    within: Callable[[Any, float], Any]
    finite: Callable[[Any], Any]
    branch: Callable[[Any, Callable[[], tuple], Callable[[], tuple], tuple[str, ...]], tuple]


def _sat_float(_name: str, v, lo, hi):
    u = min(max(v, lo), hi)
    return u, (STATUS_SATURATED if u != v else 0)


FLOAT_OPS = StepOps(let=lambda _name, v: v, sat=_sat_float, within=lambda v, b: -b <= v <= b, finite=math.isfinite,
                    branch=lambda c, then, orelse, _names: then() if c else orelse())
"""The operations on Python floats (and, with float32 limits, on NumPy scalars)."""


@dataclass(frozen=True)
class StepOutput(Generic[T]):
    """What one step computes: command ``u``, next predicted state ``x`` and ``status`` (the selected result),
    and the arithmetic of the sample: innovation ``nu``, raw command ``v`` and the corrected estimate ``xhat``
    (``x̂ = x̄ + Lc·ν``: ê, F̂, …), which are those of the sample even when it was rejected."""

    u: T
    x: tuple[T, ...]
    status: T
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
    e_max: float
    iF: int
    u_init: float

    @property
    def limited(self) -> bool:
        return not (math.isinf(self.lo) and math.isinf(self.hi))


_PLANS: weakref.WeakKeyDictionary[DiscreteDesign, _Plan] = weakref.WeakKeyDictionary()


def plan(dd: DiscreteDesign) -> _Plan:
    """The coefficient plan of ``dd``, built once per (immutable) design and dropped with it."""
    p = _PLANS.get(dd)
    if p is None:
        nz = lambda row: tuple((j, float(c)) for j, c in enumerate(row) if c != 0.0)  # noqa: E731
        lo, hi = float(dd.u_min), float(dd.u_max)
        p = _Plan(
            n_states=dd.order,
            Lc=nz(dd.Lc),
            Kw=nz(dd.Kw),
            kx=float(dd.kx),
            Ad=tuple(nz(r) for r in dd.Ad),
            Bd=tuple(float(c) for c in dd.Bd),
            Lp=tuple(float(c) for c in dd.Lp),
            lo=lo,
            hi=hi,
            e_max=float(dd.e_max),
            iF=dd.design.observer.disturbance_index,
            u_init=min(max(0.0, lo), hi),
        )
        # the finiteness test of the new state sees a non-finite command only through Bd·u
        assert any(p.Bd), "Bd must not be zero"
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


def _names(p: _Plan) -> tuple[str, ...]:
    return tuple(f"x{i}" for i in range(p.n_states)) + ("u", "status")


def _bumpless(p: _Plan, e0, u0) -> tuple:
    """``x̄ = [e0, 0, …, F̂0, 0, …]`` with ``F̂0 = (u0 − k_x·e0)/Kw_F``: the law gives ``u0`` back at ``e = e0``."""
    x: list = [0.0] * p.n_states
    x[0] = e0
    x[p.iF] = (u0 - _term(p.kx, e0)) / dict(p.Kw)[p.iF]
    return tuple(x)


def step_program(dd: DiscreteDesign, x: Sequence[T], u_prev: T, e: T, ops: StepOps = FLOAT_OPS) -> StepOutput[T]:
    """One controller sample on the predicted state ``x``, the last command ``u_prev`` and the measured error ``e``.

    ::

        ν  = e − x̄_1
        x̂_i = x̄_i + Lc_i·ν                 (only where Lc_i ≠ 0)
        v  = k_x·e + Σ Kw_i·x̂_i
        u  = sat(v)                        (only where a limit is finite)
        x̄⁺_i = Σ_j Ad_ij·x̂_j + Bd_i·u + Lp_i·ν
        |e| <= e_max  and  Σ x̄⁺_i finite:   (x̄⁺, u, saturated or 0)
        |e| <= e_max, Σ x̄⁺_i not finite:   (reset(e, u_prev), u_prev, RESET)
        otherwise:                         (x̄, u_prev, IMPLAUSIBLE if e is finite else NONFINITE)
    """
    p = plan(dd)
    names = _names(p)
    nu = ops.let("nu", e - x[0])
    xhat = list(x)
    for i, c in p.Lc:
        xhat[i] = ops.let(f"xh{i}", x[i] + _term(c, nu))
    v = ops.let("v", _lin([(p.kx, e)] + [(c, xhat[i]) for i, c in p.Kw]))
    u, saturated = ops.sat("usat", v, p.lo, p.hi) if p.limited else (v, 0)

    def accepted() -> tuple:
        nxt = []
        for i in range(p.n_states):
            terms = [(c, xhat[j]) for j, c in p.Ad[i]]
            if p.Bd[i] != 0.0:
                terms.append((p.Bd[i], u))
            if p.Lp[i] != 0.0:
                terms.append((p.Lp[i], nu))
            nxt.append(ops.let(f"xn{i}", _lin(terms)))
        total = ops.let("xsum", _lin((1.0, xi) for xi in nxt))
        return ops.branch(ops.finite(total), lambda: (*nxt, u, saturated),
                          lambda: (*_bumpless(p, e, u_prev), u_prev, STATUS_RESET), names)

    def rejected() -> tuple:
        return (*x, u_prev) + ops.branch(ops.finite(e), lambda: (STATUS_IMPLAUSIBLE,), lambda: (STATUS_NONFINITE,),
                                         names[-1:])

    *xo, uo, so = ops.branch(ops.within(e, p.e_max), accepted, rejected, names)
    return StepOutput(u=uo, x=tuple(xo), status=so, nu=nu, v=v, xhat=tuple(xhat))


def reset_program(dd: DiscreteDesign, e0: T, u0: T, ops: StepOps = FLOAT_OPS) -> tuple[T, ...]:
    """The bumpless-start state, command and status ``(x̄_1, …, x̄_N, u, status)`` for a measured error ``e0`` and
    the applied command ``u0``.

    ``x̄ = [e0, 0, …, F̂0, 0, …]`` with ``F̂0 = (u0 − k_x·e0)/Kw_F``, so that the law gives ``u0`` back: the first
    step with ``e = e0`` has zero innovation and returns ``u0``. ``u0`` outside the limits is clamped
    (:data:`STATUS_SATURATED`); ``|e0| > e_max`` (:data:`STATUS_IMPLAUSIBLE`) or a NaN or infinite ``e0`` or
    ``u0`` (:data:`STATUS_NONFINITE`) is refused: the zero state of :func:`initial_state` with that status.
    Like :func:`step_program`, written once for every back end (the C printer traces it for ``NAME_reset``).
    """
    p = plan(dd)
    names = _names(p)
    refuse = lambda status: lambda: (0.0,) * p.n_states + (p.u_init, status)  # noqa: E731

    def start() -> tuple:
        u, saturated = ops.sat("usat", u0, p.lo, p.hi) if p.limited else (u0, 0)
        return (*_bumpless(p, e0, u), u, saturated)

    return ops.branch(ops.within(e0, p.e_max),
                      lambda: ops.branch(ops.finite(u0), start, refuse(STATUS_NONFINITE), names),
                      lambda: ops.branch(ops.finite(e0), refuse(STATUS_IMPLAUSIBLE), refuse(STATUS_NONFINITE), names),
                      names)


# -- Python reference ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ControllerState:
    """Controller state owned by the caller: predicted observer state, last command, status bits.

    ``xhat`` is the corrected estimate of the last accepted sample (ê, ê', F̂, …), for inspection; None before
    the first one.
    """

    x: tuple[float, ...]
    u: float = 0.0
    status: int = 0
    xhat: tuple[float, ...] | None = None


def initial_state(dd: DiscreteDesign) -> ControllerState:
    """Zero state, the command 0 (clamped to the limits when they exclude it), no status (what ``NAME_init`` sets)."""
    return ControllerState(x=(0.0,) * dd.order, u=plan(dd).u_init)


def reset(dd: DiscreteDesign, e0: float, u0: float) -> ControllerState:
    """Bumpless start from a measured error ``e0`` and the command ``u0`` being applied (:func:`reset_program`).

    The first step with ``e = e0`` returns ``u0``; ``u0`` beyond the limits is clamped (status
    :data:`STATUS_SATURATED`); a NaN or infinite value, or ``|e0| > e_max``, is refused with its status bit and
    the state of :func:`initial_state`.
    """
    *x, u, status = reset_program(dd, float(e0), float(u0))
    return ControllerState(x=tuple(float(v) for v in x), u=float(u), status=status)


def step(dd: DiscreteDesign, state: ControllerState, e: float) -> ControllerState:
    """One sample of the reference controller (:func:`step_program`); returns the new state, whose ``u`` is the
    command and ``status`` the ``STATUS_*`` bits (see the module docstring)."""
    out = step_program(dd, state.x, state.u, float(e))
    xhat = state.xhat if out.status & STATUS_REJECTED else out.xhat
    return ControllerState(x=out.x, u=out.u, status=out.status, xhat=xhat)


def run(dd: DiscreteDesign, errors: Sequence[float], state: ControllerState | None = None) -> list[float]:
    """Commands for a sequence of error samples (open loop in e), starting from ``state`` or zero."""
    st = initial_state(dd) if state is None else state
    out = []
    for e in errors:
        st = step(dd, st, e)
        out.append(st.u)
    return out
