"""One closed-loop run's inputs and result: loads (:class:`Load`, :func:`step_load`), the sampled reference
derivatives, sensor noise and loads of the run, and the :class:`SimResult` built from the step's outputs (with
its :class:`~eadrc.analysis.time.metrics.Metrics`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ...design import InputError
from ...design._validate import finite, instance_of, integer_at_least, positive
from .metrics import NOISE_CORNER_HZ, Metrics, compute_metrics
from .physical import n_states, structure_of
from .references import Reference, samples
from .step_graph import _sizes

__all__ = ["Load", "step_load", "SimResult"]


@dataclass(frozen=True)
class Load:
    """A load on one disc of a chain (``disc`` 1 is the driven one; a torque in N·m) or, with ``disc`` 1, the
    input disturbance of a TF plant (in its input's unit): ``fn(t) -> value``. :func:`simulate` checks ``disc``
    against the plant (1 … N for a chain of N discs, 1 for a TF)."""

    disc: int
    fn: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    name: str = "load"

    def __post_init__(self) -> None:
        integer_at_least("disc", self.disc, 1)


def step_load(disc: int, torque: float, t_on: float, t_off: float = math.inf, unit: str = "N·m") -> Load:
    """A load ``torque`` (in ``unit``, the plant's input unit) on ``disc`` for ``t_on <= t < t_off``."""
    integer_at_least("disc", disc, 1)
    torque, t_on, t_off = finite("torque", torque), finite("t_on", t_on), float(t_off)
    if not t_off > t_on:
        raise InputError(f"t_off must be > t_on, got t_on={t_on!r}, t_off={t_off!r}")
    return Load(disc, lambda t: np.where((t >= t_on) & (t < t_off), torque, 0.0),
                f"{torque:g} {unit} step on disc {disc} at {t_on:g} s")


@dataclass(frozen=True, eq=False)
class SimResult:
    """One closed-loop run, sampled at ``t_k`` (arrays of length M).

    ``theta``/``omega`` are M × N (a chain of N discs: every disc's angle and speed; a TF: M × 1, its output y
    and y'); ``x`` the plant state (M × nx), ``y`` the true measured output. ``e`` is the true error r − y,
    ``e_meas`` the one the controller saw; ``u`` the (saturated) command; ``F_true`` the total disturbance of the
    error model ``e^(n) + k_n e^(n−1) + … + k_2 ė = −b_0 τ + F`` evaluated on the plant, ``F_hat`` and ``e_hat``
    the observer's corrected estimates x̂. ``kind`` is the plant's (``chain`` or ``tf``).
    """

    t: np.ndarray
    r: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    e: np.ndarray
    e_meas: np.ndarray
    u: np.ndarray
    F_true: np.ndarray
    F_hat: np.ndarray
    e_hat: np.ndarray
    metrics: Metrics
    ts: float
    ss_start: float
    x: np.ndarray | None = None
    y: np.ndarray | None = None
    names: tuple[str, ...] = ()

    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the plant signals of :meth:`to_dict`: ``theta1 … thetaN, omega1 … omegaN`` of a chain, ``y,
        y_d1`` of a TF (the plant's structure names them)."""
        return self.names

    def to_dict(self) -> dict:
        """Plain data (JSON, CSV): ``ts``, ``ss_start``, ``metrics`` (:meth:`Metrics.to_dict`) and ``signals``,
        each a list of floats: t, r, the plant signals (:attr:`output_names`), e, e_meas, u, F_true, F_hat,
        e_hat."""
        cols = [self.theta[:, i] for i in range(self.theta.shape[1])] + [self.omega[:, i]
                                                                         for i in range(self.omega.shape[1])]
        per_disc = dict(zip(self.output_names, cols, strict=True))
        arrays = {"t": self.t, "r": self.r, **per_disc, "e": self.e, "e_meas": self.e_meas, "u": self.u,
                  "F_true": self.F_true, "F_hat": self.F_hat, "e_hat": self.e_hat}
        return {"ts": self.ts, "ss_start": self.ss_start, "metrics": self.metrics.to_dict(),
                "signals": {k: v.tolist() for k, v in arrays.items()}}


def _samples_count(duration: float, ts: float) -> int:
    duration = positive("duration", duration)
    n = int(round(duration / ts))
    if n < 2:
        raise InputError(f"duration must cover at least 2 samples of ts={ts:g} s, got {duration!r}")
    return n


def _as_reference(reference) -> Reference:
    if isinstance(reference, Reference):
        return reference
    arr = np.asarray(reference, dtype=float)
    if arr.ndim == 2 and arr.shape[0] == 2:
        return samples(arr[0], arr[1])
    raise InputError("reference must be a Reference or a 2 × M array of (t, r) samples")


def _inputs(dd, plant, reference, loads, n, seed):
    nx, nl, order, _ = _sizes(dd, plant)
    t = np.arange(n) * dd.ts
    rs = _as_reference(reference).derivatives(t, max(order, 2))[: order + 1]
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, plant.noise_std, n) if plant.noise_std > 0 else np.zeros(n)
    L = np.zeros((nl, n))
    for ld in loads or ():
        instance_of("loads", ld, Load, "Load objects (see step_load)")
        if ld.disc > nl:
            raise InputError(f"load disc must be {plant.load_points_text()}, got {ld.disc}")
        L[ld.disc - 1] += np.broadcast_to(np.asarray(ld.fn(t), dtype=float), (n,))
    return t, np.vstack([*rs, noise, L])


def _result(dd, plant, t, r, Y, ss_start, noise_corner_hz: float = NOISE_CORNER_HZ) -> SimResult:
    nx = n_states(plant)
    X = Y[0:nx].T.copy()
    y_true, y_dot = Y[nx + 6].copy(), Y[nx + 7].copy()
    structure = structure_of(plant)
    theta, omega = structure.traces(X, y_true, y_dot)
    e = r - y_true
    duration = t[-1] + dd.ts
    t_ss = duration / 2 if ss_start is None else float(ss_start)
    if not 0 <= t_ss < t[-1]:
        raise InputError(f"ss_start must be in [0, {t[-1]:g}) s, got {ss_start!r}")
    res = dict(t=t, r=r, theta=theta, omega=omega, e=e, e_meas=Y[nx].copy(), u=Y[nx + 1].copy(),
               F_true=Y[nx + 2].copy(), F_hat=Y[nx + 3].copy(), e_hat=Y[nx + 4].copy())
    m = compute_metrics(t, e, res["u"], res["e_hat"], res["F_true"], res["F_hat"], Y[nx + 5], dd.ts, t_ss,
                        noise_corner_hz)
    return SimResult(metrics=m, ts=dd.ts, ss_start=t_ss, x=X, y=y_true, names=structure.trace_names(theta.shape[1]),
                     **res)
