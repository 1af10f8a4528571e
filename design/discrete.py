"""The discrete form of a design at sampling time Ts.

Default (``method="zoh"``): the extended-state model is discretised with a zero-order hold,
``Ad = exp(A·Ts)``, ``Bd = ∫₀^Ts exp(A·t) b dt`` (exact structural zeros kept exact), and the observer is the
*current* observer in innovation form: its error matrix ``(I − Lc C) Ad`` has every pole at
``z = exp(p_i·Ts)`` (``exp(−ω_o Ts)`` by default).

The control law is ``u = k_x·e + K_w·ŵ`` with ``k_x = k_1/b_0`` on the measured error and feedforward gains
``K_w`` on the disturbance states ``ŵ = [F̂, …]``. With ``law="francis"`` (default) ``K_w = Γ`` solves the
discrete regulator (Francis) equations of the sampled error model ``x_p⁺ = A_pp x_p + B_p u + A_pw w``,
``w⁺ = A_ww w``, ``e = C_p x_p``::

    Π A_ww = A_pp Π + B_p Γ + A_pw,      C_p Π = 0

so the error is zero on the invariant manifold for every exosystem trajectory, and the discrete e→τ
transfer function keeps the internal model (poles at ``z = 1`` and ``z = exp(±jω_r Ts)``). With
``law="naive"`` the continuous law ``K_w = e_Fᵀ/b_0`` is used on the ZOH observer; the disturbance moves
during the hold and the resonant internal model is lost (kept as a named option for comparison).

``method="euler"``: forward Euler of the continuous observer, ``x̂(k+1) = x̂(k) + Ts·(A x̂ + b u + L ν)``,
with the continuous law. Its error poles are ``1 + p_i·Ts``: stable only for ``ω_o·Ts < 2``.

The step itself (one definition, used by the Python reference, the CasADi simulator and the C printer) is in
:mod:`eadrc.design.program`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from ._validate import InputError, choice, finite, positive
from .limits import check

if TYPE_CHECKING:  # python-control is imported where it is used: it costs seconds at start-up
    import control

    from .numeric import Design  # numeric imports this module (Design.discretize): the annotations only

__all__ = ["DiscreteDesign", "zoh", "place_observer_delta", "francis_feedforward", "METHODS", "LAWS",
           "ZOH_MAX_WO_TS", "EULER_MAX_WO_TS"]

METHODS = ("zoh", "euler")
LAWS = ("francis", "naive")

ZOH_MAX_WO_TS = 20.0
"""Largest accepted ω_o·Ts for ZOH designs (exp(−20) ≈ 2e-9: beyond it the observer is a deadbeat in all but
name and the design meaningless)."""
EULER_MAX_WO_TS = 2.0
"""Forward Euler's observer error poles ``1 − ω_o·Ts`` leave the unit circle at ω_o·Ts = 2 (the sampled loop with
the plant is checked too, and is usually unstable well before)."""


def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def zoh(A: np.ndarray, b: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH discretisation of ``x' = A x + b u`` by the augmented exponential (Van Loan).

    Entries that are zero for every Ts (no path in the graph of A from state j to state i, or from the
    input to state i) are set to exactly 0, and a state that nothing drives (zero column of A) keeps the
    exact identity column; ``scipy.linalg.expm`` leaves ~1e-20 residues there, which would defeat the
    structure-aware code generator.
    """
    N = A.shape[0]
    M = np.zeros((N + 1, N + 1))
    M[:N, :N] = A * ts
    M[:N, N] = b * ts
    E = scipy.linalg.expm(M)
    reach = (np.abs(M) > 0) | np.eye(N + 1, dtype=bool)
    for _ in range(N + 1):  # transitive closure of the graph (N ≤ ~20)
        reach = reach | ((reach.astype(int) @ reach.astype(int)) > 0)
    E[~reach] = 0.0
    for j in range(N):
        if not np.any(A[:, j]):
            E[:N, j] = 0.0
            E[j, j] = 1.0
    return E[:N, :N], E[:N, N]


def place_observer_delta(Ad: np.ndarray, C: np.ndarray, z_poles: np.ndarray, ts: float, scale: float,
                         levels: tuple[int, ...]) -> np.ndarray:
    """Predictor gain ``Lp`` with ``eig(Ad − Lp C) = z_poles``, placed in the delta domain.

    ``Ad = I + Ts·Aδ`` and ``Ad − Lp C = I + Ts·(Aδ − Lδ C)``, so the placement is done for ``(Aδ, C)`` at
    ``(z − 1)/Ts`` after Theorem 1's scaling ``D = diag(scale^level)`` (``levels``: derivative level of each
    state, :attr:`ObserverStructure.levels`), which makes the entries of ``D⁻¹ Aδ D / scale`` O(1). This keeps
    Ackermann's formula (``control.acker``, which accepts repeated poles, unlike ``scipy.signal.place_poles``)
    well conditioned although ``Ad → I`` as Ts → 0. ``C`` must be ``e_1ᵀ`` (level 0).
    """
    import control
    N = Ad.shape[0]
    dvec = np.array([scale**k for k in levels], dtype=float)
    At = ((Ad - np.eye(N)) / ts) * (1.0 / dvec)[:, None] * dvec[None, :] / scale
    Ct = np.asarray(C, dtype=float).reshape(1, N) * dvec[None, :]
    pt = (np.asarray(z_poles) - 1.0) / ts / scale
    Lt = np.asarray(control.acker(At.T, Ct.T, pt)).reshape(N)
    return ts * scale * dvec * Lt


def francis_feedforward(Ad: np.ndarray, Bd: np.ndarray, n: int) -> np.ndarray:
    """Γ of the discrete regulator equations ``Π A_ww = A_pp Π + B_p Γ + A_pw``, ``C_p Π = 0``.

    ``n`` is the plant-part dimension (the first ``n`` states); the output is ``e = x_1``. Solved as one
    linear system in ``(vec Π, Γ)`` by Kronecker products.
    """
    N = Ad.shape[0]
    nw = N - n
    App, Apw, Aww = Ad[:n, :n], Ad[:n, n:], Ad[n:, n:]
    Bp = Bd[:n].reshape(n, 1)
    Cp = np.zeros((1, n))
    Cp[0, 0] = 1.0
    In, Iw = np.eye(n), np.eye(nw)
    top = np.hstack([np.kron(Aww.T, In) - np.kron(Iw, App), -np.kron(Iw, Bp)])
    bot = np.hstack([np.kron(Iw, Cp), np.zeros((nw, nw))])
    rhs = np.concatenate([Apw.reshape(-1, order="F"), np.zeros(nw)])
    sol = np.linalg.solve(np.vstack([top, bot]), rhs)
    return sol[n * nw:]


@dataclass(frozen=True, eq=False)
class DiscreteDesign:
    """The discrete controller of a design, as the data that the single step definition runs on.

    The step (see :func:`eadrc.design.program.step`) on the predicted state ``x̄``::

        ν  = e − x̄_1                        innovation (explicit)
        x̂  = x̄ + Lc·ν                       correction
        u  = sat(k_x·e + K_w·x̂)             command, saturated to [u_min, u_max]
        x̄⁺ = Ad·x̂ + Bd·u + Lp·ν             prediction with the *applied* command (anti-windup)

    ZOH current observer: ``Lp = 0``. Forward Euler: ``Lc = 0``, ``Lp = Ts·L``.

    Attributes
    ----------
    design : Design
    ts : float
    method : {"zoh", "euler"}
    law : {"francis", "naive"}
    u_min, u_max : float
        Command limits (−inf/inf when unlimited).
    e_max : float
        Plausibility bound of the measured error [rad] (the unit of the measured output): a sample with
        ``|e| > e_max`` is rejected like a NaN (command held, state untouched; see
        :mod:`eadrc.design.program`). Defaults to the plant's :attr:`~eadrc.design.plants.PlantBase.e_max`
        (its measuring range).
    Ad, Bd, Lc, Lp, Kw : numpy.ndarray
        Read-only arrays (N × N, N, N, N, N); ``Kw`` is zero on the error states.
    kx : float
        Gain on the measured error, ``k_1/b_0``.
    """

    design: Design
    ts: float
    method: str
    law: str
    u_min: float
    u_max: float
    e_max: float
    Ad: np.ndarray
    Bd: np.ndarray
    Lc: np.ndarray
    Lp: np.ndarray
    Kw: np.ndarray
    kx: float

    @classmethod
    def from_design(cls, design: Design, ts: float = 1e-3, method: str = "zoh", law: str | None = None,
                    u_min: float | None = None, u_max: float | None = None,
                    e_max: float | None = None) -> DiscreteDesign:
        """Discretise ``design`` at ``ts``; limits default to ± the plant's torque limit (or unlimited), the
        plausibility bound ``e_max`` [rad] to the plant's measuring range (``e_max`` in (0, 1e9] rad).

        ``law`` defaults to ``"francis"`` for ZOH; forward Euler has only the continuous law (``"naive"``).
        """
        ts = positive("ts", ts)
        choice("method", method, METHODS)
        wmax = float(np.max(np.abs(design.target_poles)))
        limit = ZOH_MAX_WO_TS if method == "zoh" else EULER_MAX_WO_TS
        if not wmax * ts <= limit or (method == "euler" and wmax * ts == limit):
            raise InputError(f"wo*ts must be {'<=' if method == 'zoh' else '<'} {limit:g} for method {method}, "
                             f"got {wmax * ts:.4g} (wo = {wmax:g} rad/s, ts = {ts:g} s)")
        for w in design.wr:
            if not w * ts < math.pi:
                raise InputError(f"wr = {w:g} rad/s must be below the Nyquist frequency pi/ts = {math.pi / ts:.6g} "
                                 f"rad/s at ts = {ts:g} s")
        law = law if law is not None else ("francis" if method == "zoh" else "naive")
        choice("law", law, LAWS if method == "zoh" else ("naive",))
        lim = design.plant.input_limit
        hi = (lim if lim is not None else math.inf) if u_max is None else finite("u_max", u_max)
        if u_max is not None and u_min is None and not hi > 0:
            raise InputError(f"u_max must be > 0 when u_min is not given (u_min defaults to -u_max), got {hi!r}")
        lo = (-hi if u_max is not None or lim is not None else -math.inf) if u_min is None else finite(
            "u_min", u_min)
        if not lo < hi:
            raise InputError(f"u_min must be < u_max, got u_min={lo!r}, u_max={hi!r}")
        e_max = float(check("e_max", design.plant.e_max if e_max is None else e_max))
        A, b, C = design.A, design.b, design.C
        N, n, iF = design.observer.order, design.observer.n, design.observer.disturbance_index
        kx = design.controller_gains[0] / design.b0
        Kw = np.zeros(N)
        if method == "euler":
            Ad, Bd = np.eye(N) + ts * A, ts * b
            Lc, Lp = np.zeros(N), ts * design.observer_gains
            Kw[iF] = 1.0 / design.b0
        else:
            Ad, Bd = zoh(A, b, ts)
            z = np.exp(design.target_poles * ts)
            Lp_pred = place_observer_delta(Ad, C, z, ts, scale=float(np.max(np.abs(design.target_poles))),
                                           levels=design.observer.levels)
            Lc = np.linalg.solve(Ad, Lp_pred)  # (I − Lc C) Ad is similar to Ad − Ad Lc C
            Lp = np.zeros(N)
            if law == "francis":
                Kw[n:] = francis_feedforward(Ad, Bd, n)
            else:
                Kw[iF] = 1.0 / design.b0
        dd = cls(design=design, ts=ts, method=method, law=law, u_min=float(lo), u_max=float(hi), e_max=e_max,
                 Ad=_readonly(Ad), Bd=_readonly(Bd), Lc=_readonly(Lc), Lp=_readonly(Lp), Kw=_readonly(Kw),
                 kx=float(kx))
        if method == "euler" and design.plant.has_model and not dd.pole_radius < 1.0:
            raise InputError(f"method euler: the sampled loop with the nominal plant is unstable at wo*ts = "
                             f"{wmax * ts:.4g} (largest |z| = {dd.pole_radius:.4g}); use method zoh or a smaller ts")
        return dd

    @property
    def order(self) -> int:
        """Number of observer states N."""
        return self.Ad.shape[0]

    @property
    def error_matrix(self) -> np.ndarray:
        """The observer's estimation-error transition matrix (poles at ``exp(p_i Ts)`` for ZOH)."""
        N = self.order
        C = np.zeros((1, N))
        C[0, 0] = 1.0
        return (np.eye(N) - np.outer(self.Lc, C)) @ self.Ad - np.outer(self.Lp, C)

    def controller_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """``(Ac, Bc, Cc, Dc)`` of the linear (unsaturated) controller e → τ on the predicted state."""
        N = self.order
        C = np.zeros((1, N))
        C[0, 0] = 1.0
        corr = np.eye(N) - np.outer(self.Lc, C)  # x̂ = corr·x̄ + Lc·e
        Kw = self.Kw.reshape(1, N)
        Bd = self.Bd.reshape(N, 1)
        Lp = self.Lp.reshape(N, 1)
        Ac = (self.Ad + Bd @ Kw) @ corr - Lp @ C
        Bc = (self.Ad + Bd @ Kw) @ self.Lc.reshape(N, 1) + Bd * self.kx + Lp
        Cc = Kw @ corr
        Dc = float((Kw @ self.Lc.reshape(N, 1))[0, 0] + self.kx)
        return Ac, Bc, Cc, Dc

    @cached_property
    def closed_loop_poles(self) -> np.ndarray:
        """Poles (z-plane) of the sampled loop closed around the design's own (nominal, linear) plant, θ1 measured.

        The plant is discretised by ZOH at Ts; ``e = r − θ1`` and ``τ = Gc(z)·e`` without saturation. Read-only.
        """
        self.design.plant.require_model("the sampled loop's stability check")
        Ap, Bp, Cp = self.design.plant.matrices()
        Apd, Bpd = zoh(Ap, Bp.reshape(-1), self.ts)
        Bpd, Cp = Bpd.reshape(-1, 1), Cp.reshape(1, -1)
        Ac, Bc, Cc, Dc = self.controller_matrices()
        # e = −Cp·xp (r = 0); u = Cc·xc + Dc·e
        Acl = np.block([[Apd - Dc * (Bpd @ Cp), Bpd @ Cc], [-Bc @ Cp, Ac]])
        p = np.linalg.eigvals(Acl)
        p.setflags(write=False)
        return p

    @property
    def pole_radius(self) -> float:
        """Largest |z| of :attr:`closed_loop_poles`; the nominal sampled loop is stable when it is < 1."""
        return float(np.max(np.abs(self.closed_loop_poles)))

    def controller_ss(self) -> control.StateSpace:
        """The linear (unsaturated) discrete controller e → τ on the predicted state, dt = Ts (signals ``e`` →
        ``tau``)."""
        import control
        Ac, Bc, Cc, Dc = self.controller_matrices()
        return control.ss(Ac, Bc, Cc, [[Dc]], self.ts, inputs="e", outputs="tau", name="Gc")

    def to_dict(self) -> dict:
        """Plain-data summary of the discrete design."""
        out = self.design.to_dict()
        out.update({"ts": self.ts, "method": self.method, "law": self.law, "u_min": self.u_min,
                    "u_max": self.u_max, "e_max": self.e_max})
        return out
