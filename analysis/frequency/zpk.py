"""One SISO realisation's frequency response, and its zeros, poles and gain (the grid's and the phase's shape).

:class:`StateSpaceResponse` evaluates ``C (xI − A)^-1 B + D`` by solves on the balanced (continuous:
Hessenberg-reduced) matrix, never from polynomial coefficients. :func:`zeros_poles` finds the zeros, poles and
gain that shape the frequency grid, give the poles on the stability boundary and the branch of the phase; its
result records the path it took (:class:`ZpkPath`) and a numerical fallback warns (:class:`FrequencyWarning`).
"""

from __future__ import annotations

import enum
import warnings
from dataclasses import dataclass

import numpy as np

from ...errors import FrequencyWarning

__all__ = ["FrequencyWarning", "StateSpaceResponse", "ZeroPoleGain", "ZpkPath", "zeros_poles"]

# poles this close (relative) to the stability boundary are taken as lying on it (s = jω or |z| = 1): the
# design puts them there exactly (integrator, resonant model, rigid-body mode); eigen-solvers return ~1e-16 off.
BOUNDARY_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class StateSpaceResponse:
    """The frequency response ``C (xI − A)^-1 B + D`` of a SISO realisation at ``x = jω`` (``x = e^{jωTs}``).

    The realisation is balanced once (scipy's ``matrix_balance`` without permutation, so that states of very
    different scales, as in a high-order observer, do not spoil the solve). Continuous: reduced once to upper
    Hessenberg form ``H = Qᵀ A Q`` (``scipy.linalg.hessenberg``), then one LU solve of ``(jωI − H) y = Qᵀ B`` per
    frequency (numpy's batched solve; partial pivoting on a Hessenberg matrix meets only its subdiagonal).
    python-control's ``frequency_response`` does the same with slycot's ``tb05ad``; without slycot (not a
    dependency here) it solves the unbalanced matrix point by point, and importing it costs seconds at start-up:
    hence these lines. Sampled: ``(x − 1) I − (A − I)`` with ``x − 1 = 2j·sin(ωTs/2)·e^{jωTs/2}``, on the balanced
    matrix itself (exactly the stored one, scaled by powers of two) and one step of iterative refinement with the
    residual in extended precision (``numpy.longdouble``): near z = 1 a fast-sampled observer's matrix is so badly
    conditioned that the Householder rounding of a Hessenberg reduction, or the LU alone, moves W by up to 5e-7
    (measured on the buck at 20 µs and GPIO at 240 µs against 50 digits; refined: 2e-10). No polynomial form
    (expanded coefficients, or the zeros and poles found as their roots) is ever evaluated.
    """

    H: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: float
    ts: float | None

    @classmethod
    def of(cls, A, B, C, D, ts: float | None) -> StateSpaceResponse:
        """The response of the realisation ``(A, B, C, D)`` (sampled with ``ts``)."""
        from scipy.linalg import hessenberg, matrix_balance

        A = np.asarray(A, dtype=float)
        n = A.shape[0]
        B, C = np.asarray(B, dtype=float).reshape(n), np.asarray(C, dtype=float).reshape(n)
        d = float(np.ravel(D)[0]) if np.size(D) else 0.0
        if n == 0:
            return cls(np.zeros((0, 0)), np.zeros(0), np.zeros(0), d, ts)
        _, (s, _) = matrix_balance(A, permute=False, separate=True)
        Ab, Bb, Cb = A / s[:, None] * s[None, :], B / s, C * s
        if ts is not None:
            return cls(Ab - np.eye(n), Bb, Cb, d, ts)
        H, Q = hessenberg(Ab, calc_q=True)
        return cls(H, Q.T @ Bb, Cb @ Q, d, ts)

    def delta(self, w) -> np.ndarray:
        """The solve's shift at ω: jω, or ``e^{jωTs} − 1``."""
        w = np.asarray(w, dtype=float)
        return 1j * w if self.ts is None else 2j * np.sin(w * self.ts / 2) * np.exp(0.5j * w * self.ts)

    def __call__(self, w) -> np.ndarray:
        return self.solve(self.delta(w))

    def solve(self, x: np.ndarray, chunk: int = 256) -> np.ndarray:
        """The response at shifts ``x`` (:meth:`delta`; any complex array); inf where ``xI − H`` is singular."""
        x = np.asarray(x, dtype=complex)
        n = self.H.shape[0]
        out = np.full(x.size, self.d, dtype=complex)
        if n == 0:
            return out.reshape(x.shape)
        xf, eye = x.ravel(), np.eye(n)
        for i in range(0, xf.size, chunk):
            xs = xf[i:i + chunk]
            M = xs[:, None, None] * eye - self.H
            y = _solve(M, self.b)
            if self.ts is not None:  # one refinement step, the residual of the stored matrix in extended precision
                Ml = xs.astype(np.clongdouble)[:, None, None] * eye - self.H.astype(np.longdouble)
                r = self.b - (Ml @ y.astype(np.clongdouble)[..., None])[..., 0]
                with np.errstate(invalid="ignore"):
                    y = y + _solve(M, r.astype(complex))
            out[i:i + chunk] += y @ self.c
        return out.reshape(x.shape)


def _solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``M[k] y[k] = b[k]`` for every k (``b``: one vector or one per k); inf where M[k] is singular. A single
    system by LAPACK's zgesv directly (the root finders' points: numpy's per-call checks cost more than the
    solve)."""
    b = np.broadcast_to(b, M.shape[:2]).astype(complex)
    if M.shape[0] == 1:
        from scipy.linalg.lapack import zgesv

        y, info = zgesv(M[0], b[0])[2:]
        return y[None, :] if info == 0 else np.full(b.shape, np.inf, dtype=complex)
    try:
        return np.linalg.solve(M, b[..., None])[..., 0]
    except np.linalg.LinAlgError:  # a point on a pole: each point alone
        return np.array([_solve_or_inf(m, v) for m, v in zip(M, b, strict=True)])


def _solve_or_inf(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(M, b)
    except np.linalg.LinAlgError:
        return np.full(b.shape, np.inf, dtype=complex)


class ZpkPath(enum.Enum):
    """How :func:`zeros_poles` found a realisation's zeros, poles and gain."""

    STATIC = "static"
    """No states: no zeros, no poles, the gain is D."""
    PENCIL = "pencil"
    """Poles: eigenvalues of A; zeros: QZ on the system pencil; gain: the response at one point off the axis."""
    PENCIL_SECOND_POINT = "pencil, gain at a second point"
    """As ``PENCIL``, the gain taken at a second point: at the first one the response or the factors were zero or
    not finite (a :class:`FrequencyWarning` says so)."""


@dataclass(frozen=True, eq=False)
class ZeroPoleGain:
    """Zeros, poles and gain of a SISO realisation, and the path that found them.

    Attributes
    ----------
    zeros, poles : numpy.ndarray
        Complex arrays (s-plane, or z-plane with ``ts``).
    gain : float
        k in ``k·Π(x − z)/Π(x − p)``.
    path : ZpkPath
        How they were found.
    """

    zeros: np.ndarray
    poles: np.ndarray
    gain: float
    path: ZpkPath


def zeros_poles(A, B, C, D, ts: float | None, integrators: int, resp: StateSpaceResponse) -> ZeroPoleGain:
    """Zeros, poles and gain of a SISO realisation: for the grid, the boundary poles and the phase's branch only.

    Poles: the eigenvalues of A, the ``integrators`` nearest s = 0 (z = 1) put there exactly (they are integrators
    by construction; a multiple one comes out of the eigen-solver split by ε^(1/m)). Zeros: the finite generalised
    eigenvalues of the system pencil ``([[A, B], [C, D]], diag(I, 0))`` (QZ, python-control's method without
    slycot). Gain: the state-space response ``resp`` at one point off the axis divided by the factors there (at a
    second point, with a :class:`FrequencyWarning`, when that quotient is zero or not finite). Near a cluster (the
    sampled observer's zeros near z = 1) the roots are only approximate; nothing but the grid's density and the
    branch (corrected by the state-space phase) depends on them.
    """
    from scipy.linalg import eigvals

    n = A.shape[0]
    o = 0.0 if ts is None else 1.0
    p = np.linalg.eigvals(A).astype(complex) if n else np.zeros(0, complex)
    if integrators:
        p[np.argsort(np.abs(p - o))[:integrators]] = o
    if n == 0:
        return ZeroPoleGain(np.zeros(0, complex), p, float(D[0, 0]), ZpkPath.STATIC)
    pencil = np.block([[A, B], [C, D]])
    ab = eigvals(pencil, np.diag([1.0] * n + [0.0]), homogeneous_eigvals=True)
    scale = 1.0 + float(np.max(np.abs(p), initial=0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        z = ab[0] / ab[1]
    z = z[np.isfinite(z) & (np.abs(z) < 1e10 * scale)]
    x0 = (0.7 + 0.3j) if ts is not None else (0.61 + 1.3j) * scale
    gain, path = _gain_at(x0, z, p, resp, o), ZpkPath.PENCIL
    if not (np.isfinite(gain) and gain != 0.0):
        x1 = (0.3 + 0.8j) if ts is not None else (0.37 + 2.9j) * scale
        warnings.warn(f"the gain of a realisation of order {n} is {gain!r} at x = {x0:.4g}: taken at x = {x1:.4g}",
                      FrequencyWarning, stacklevel=2)
        gain, path = _gain_at(x1, z, p, resp, o), ZpkPath.PENCIL_SECOND_POINT
    return ZeroPoleGain(z, p, gain, path)


def _gain_at(x0: complex, z: np.ndarray, p: np.ndarray, resp: StateSpaceResponse, o: float) -> float:
    """k = H(x0)·Π(x0 − p)/Π(x0 − z), H from the state space (``o``: the shift's origin, 0 or z = 1)."""
    h0 = complex(resp.solve(np.array([x0 - o]))[0])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return float((h0 * np.prod(x0 - p) / np.prod(x0 - z)).real)
