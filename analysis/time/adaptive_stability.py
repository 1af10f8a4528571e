"""Stability of the frequency-adaptive loop while ω_r moves: the margins of the sampled loop with ω̂_r frozen over
``[wr_min, wr_max]`` (:func:`frozen_margins`) and a common quadratic Lyapunov function of the frozen loops
(:func:`lyapunov_certificate`, cvxpy); see :mod:`eadrc.analysis.time.adaptive`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...design._validate import integer_at_least, positive
from ...design.adaptive import AdaptiveDesign

__all__ = ["FrozenMargins", "frozen_margins", "LyapunovCertificate", "lyapunov_certificate"]


@dataclass(frozen=True, eq=False)
class FrozenMargins:
    """Margins of the sampled loop with ω̂_r frozen, over a grid of ``[wr_min, wr_max]``.

    ``wr`` [rad/s] and per point the :class:`~eadrc.analysis.frequency.MarginResult` (``margins``) and the largest
    closed-loop |z| of the scheduled (polynomial) coefficients (``radius``); the ranges are over the grid."""

    wr: np.ndarray
    margins: tuple
    radius: np.ndarray

    def column(self, key: str) -> np.ndarray:
        """One margin over the grid (NaN where it is None)."""
        return np.array([np.nan if getattr(m, key) is None else float(getattr(m, key)) for m in self.margins])

    def ranges(self) -> dict[str, tuple[float, float]]:
        """``{key: (min, max)}`` of pm_deg, gm_upper_db, gm_lower_db, disk_margin, delay_margin_s and radius."""
        out = {k: (float(np.nanmin(self.column(k))), float(np.nanmax(self.column(k))))
               for k in ("pm_deg", "gm_upper_db", "gm_lower_db", "disk_margin", "delay_margin_s")}
        out["radius"] = (float(self.radius.min()), float(self.radius.max()))
        return out

    def to_dict(self) -> dict:
        """Plain data: the grid and, per point, the margins (units: rad/s, deg, dB, 1, s)."""
        keys = ("pm_deg", "gm_upper_db", "gm_lower_db", "disk_margin", "delay_margin_s", "w_gc")
        return {"wr": self.wr.tolist(), "radius": self.radius.tolist(),
                **{k: [None if math.isnan(v) else v for v in self.column(k).tolist()] for k in keys},
                "units": {"wr": "rad/s", "radius": "1", "pm_deg": "deg", "gm_upper_db": "dB", "gm_lower_db": "dB",
                          "disk_margin": "1", "delay_margin_s": "s", "w_gc": "rad/s"}}


def frozen_margins(ad: AdaptiveDesign, n: int = 21) -> FrozenMargins:
    """The margins (:func:`~eadrc.analysis.frequency.margins`, all crossings and the disk margin) of the sampled
    loop with the design at each frozen ω_r of an ``n``-point grid of ``[wr_min, wr_max]``, and the pole radius
    of the loop with the step's scheduled coefficients at the same points."""
    from ..frequency import margins

    n = integer_at_least("n", n, 2)
    grid = np.linspace(ad.settings.wr_min, ad.settings.wr_max, n)
    res = tuple(margins(ad.design.replace(wr=(float(w),)), ts=ad.ts) for w in grid)
    return FrozenMargins(grid, res, np.array([ad.frozen_pole_radius(float(w)) for w in grid]))


@dataclass(frozen=True, eq=False)
class LyapunovCertificate:
    """Result of :func:`lyapunov_certificate`.

    Attributes
    ----------
    found : bool
        A P was found and verified (every vertex inequality holds in floating point with the stated margin).
    P : numpy.ndarray or None
        The Lyapunov matrix in the coordinates ``z = Lᵀ·x`` (L: Cholesky factor of the Lyapunov matrix of the
        frozen loop at the start frequency).
    scale : numpy.ndarray
        diag L.
    rho : float
        Contraction bound: ``V(x⁺) <= rho²·V(x)`` at every vertex.
    worst_eig : float
        Largest eigenvalue of ``Aᵥᵀ P Aᵥ − rho² P`` over the vertices (negative when proven), relative to
        ``λ_min(P)``.
    vertices : int
        Number of vertex matrices (2 per power of t above 0 kept in the loop polynomial).
    solver : str
    """

    found: bool
    P: np.ndarray | None
    scale: np.ndarray
    rho: float
    worst_eig: float
    vertices: int
    solver: str


def _loop_polynomial(ad: AdaptiveDesign) -> list[np.ndarray]:
    """``A(t) = Σ_k A_k t^k``: the frozen loop matrix as a matrix polynomial in t = α·ω̂² + β (exact: every
    coefficient of the step is a polynomial in t and the loop matrix is affine in the controller's Ad, Lc, Kw
    only through products … so it is computed by interpolation at deg+1 points of the full loop degree)."""
    deg = max(len(c.poly) for c in ad.coefs) - 1
    total = 3 * deg + 1  # Ac contains products of up to three coefficient polynomials (Ad·Lc, Bd·Kw·Lc, ...)
    ts_ = np.cos(np.pi * (np.arange(total + 1) + 0.5) / (total + 1))
    mats = []
    for t in ts_:
        w = math.sqrt((t - ad.beta) / ad.alpha)
        mats.append(ad.frozen_loop_matrix(w))
    V = np.vander(ts_, total + 1, increasing=True)
    coef = np.linalg.solve(V, np.stack([m.ravel() for m in mats]))
    return [c.reshape(mats[0].shape) for c in coef]


def lyapunov_certificate(ad: AdaptiveDesign, rho: float | None = None, solver: str = "CLARABEL",
                         margin: float = 1e-5) -> LyapunovCertificate:
    """Search a common quadratic Lyapunov function of the frozen loops over the whole ``[wr_min, wr_max]``.

    The frozen loop matrix is a matrix polynomial ``A(t) = Σ_k A_k t^k`` in t ∈ [−1, 1] (the step's coefficients
    are polynomials in t). ``(t, t², …)`` lies in the box ``[−1, 1] × [0, 1] × [−1, 1] × …`` (odd powers in
    [−1, 1], even in [0, 1]); ``Aᵀ P A ≺ rho² P`` is convex in A (Schur complement), so if it holds at the box's
    vertices it holds on their convex hull, which contains every A(t). A P ≻ 0 found this way (cvxpy, then
    verified in NumPy) proves: the linear loop (nominal plant, no saturation, no quantisation) is exponentially
    stable for **any** sequence of ω̂_r in the range, however fast it moves. It proves nothing about the
    estimator's own dynamics (the coupling of ω̂_r to the loop's signals), the nonlinear plant, saturation or
    a plant other than the nominal one. ``rho`` defaults to the midpoint between the largest frozen pole radius
    and 1. The SDP is solved in the coordinates of the start frequency's Lyapunov matrix (well conditioned).
    """
    import cvxpy as cp
    import scipy.linalg

    A_k = _loop_polynomial(ad)
    # keep the powers that matter (|A_k| above rounding), the others are zero to the fit's accuracy
    size = max(np.max(np.abs(a)) for a in A_k)
    used = [k for k, a in enumerate(A_k) if k == 0 or np.max(np.abs(a)) > 1e-11 * size]
    A_k = [A_k[k] for k in used]
    radius = max(ad.frozen_pole_radius(float(w)) for w in np.linspace(ad.settings.wr_min, ad.settings.wr_max, 21))
    rho = 0.5 * (1.0 + radius) if rho is None else positive("rho", rho)
    # coordinates in which the frozen loop at the start frequency contracts in the identity norm: P0 of its
    # Lyapunov equation, z = Lᵀ·x with P0 = L·Lᵀ (the SDP is then well conditioned, P near I)
    mid = ad.frozen_loop_matrix(ad.wr0)
    P0 = scipy.linalg.solve_discrete_lyapunov((mid / rho).T, np.eye(mid.shape[0]))
    L = np.linalg.cholesky(0.5 * (P0 + P0.T))
    Li = np.linalg.inv(L.T)
    A_k = [L.T @ a @ Li for a in A_k]
    sc = np.diag(L)
    import itertools

    ranges = [(-1.0, 1.0) if k % 2 else (0.0, 1.0) for k in used[1:]]
    verts = [A_k[0] + sum(v * a for v, a in zip(corner, A_k[1:], strict=True))
             for corner in itertools.product(*ranges)]
    n = A_k[0].shape[0]
    P = cp.Variable((n, n), symmetric=True)
    eps = positive("margin", margin)
    cons = [P >> np.eye(n)]
    for Av in verts:
        M = cp.bmat([[rho**2 * P, Av.T @ P], [P @ Av, P]])
        cons.append(0.5 * (M + M.T) >> eps * np.eye(2 * n))
    prob = cp.Problem(cp.Minimize(cp.trace(P)), cons)
    try:
        prob.solve(solver=solver)
    except cp.error.SolverError:
        return LyapunovCertificate(False, None, sc, rho, math.inf, len(verts), solver)
    if P.value is None or prob.status not in ("optimal", "optimal_inaccurate"):
        return LyapunovCertificate(False, None, sc, rho, math.inf, len(verts), solver)
    Pv = 0.5 * (P.value + P.value.T)
    lmin = float(np.min(np.linalg.eigvalsh(Pv)))
    worst = max(float(np.max(np.linalg.eigvalsh(Av.T @ Pv @ Av - rho**2 * Pv))) for Av in verts) / lmin
    return LyapunovCertificate(lmin > 0 and worst < 0, Pv, sc, rho, worst, len(verts), solver)
