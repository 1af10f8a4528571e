"""Margins of higher-order plants against a state-space evaluation written here, independent of the margin finder.

The sweep: chains of 1–12 discs (inertias 0.004, 0.002, … kg m², springs 2.5 N m/rad, damping 0.002 N m s/rad to
ground on every disc, sensor on disc 1; RESO ωc 8, ωo 150, ωr 15.33 rad/s, b0 250) and transfer-function plants
of order 2–20 (lightly damped modes with interlaced zeros, as a collocated drive has; coefficients in units that
put the modes near 1 rad/s, so that they can be entered, with the design scaled alike), each continuous and
sampled. A chain's transfer function with 6 or more discs has polynomial coefficients whose roots double
precision cannot resolve; the margins must not depend on them.

The reference (:class:`Reference`) is built here from the physical parameters: a chain's response from its
second-order form ``e_1ᵀ (K − ω² J + jω C)⁻¹ e_1`` (continuous) or from its first-order state space with the
zero-order hold by the matrix exponential (sampled); a transfer-function plant's from a cascade of its first- and
second-order sections, each realised with two states at most (never from the expanded polynomial); the
controller's from its state space, balanced. Crossings are sign changes on a dense grid (log-spaced plus points
across every lightly damped pole), refined by Brent's method; the disk margin from the grid's largest
``|S − T|``, refined by a bounded search. The entered coefficients are rounded expansions of the sections: the
test checks that the exact (50-digit) value of the entered polynomials equals the reference at the crossings, so
the reference is the right answer for what was entered.

Tolerances: PM 1e-3°, disk margin 1e-6 relative, GM 1e-3 dB, crossing frequency 1e-6 relative (the evaluation of
either side holds ~1e-9; the tolerances leave room for the refinement, not for a wrong branch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mpmath
import numpy as np
import pytest
import scipy.linalg
from eadrc.analysis.frequency import margins
from eadrc.analysis.robust import robust
from eadrc.analysis.tuning.spec import TuneSpec
from eadrc.analysis.tuning.verify import VerifiedLoop
from eadrc.design import as_design
from eadrc.design.plants import Chain, TfPlant
from eadrc.design.uncertainty import Uncertainty

PM_TOL_DEG, DISK_RTOL, GM_TOL_DB, W_RTOL = 1e-3, 1e-6, 1e-3, 1e-6
CHAIN_DESIGN = dict(wc=8.0, wo=150.0, wr=(15.33,), b0=250.0)
CHAIN_TS = 1e-3
TF_SCALE = 50.0  # the TF plants' frequency unit: the chain's modes divided by about this
TF_DESIGN = dict(wc=8.0 / TF_SCALE, wo=150.0 / TF_SCALE, wr=(15.33 / TF_SCALE,), b0=250.0 / TF_SCALE**2)
TF_TS = CHAIN_TS * TF_SCALE


# ---------------------------------------------------------------------------------------------------------------
# the plants, from their physical parameters
def chain_parameters(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(inertias, stiffnesses, dampings) of the issue's chain of ``n`` discs."""
    return np.array([0.004] + [0.002] * (n - 1)), np.full(n - 1, 2.5), np.full(n, 0.002)


def chain(n: int) -> Chain:
    J, k, c = chain_parameters(n)
    return Chain(inertias=tuple(J), stiffness=tuple(k), damping=tuple(c))


def _chain_matrices(plant: Chain) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, damping and stiffness matrices of a chain (J θ'' + C θ' + K θ = e_1 τ; damping to ground only)."""
    J, k, c = np.array(plant.inertias), np.array(plant.stiffness), np.array(plant.damping)
    assert not any(plant.coupling_damping)
    n = len(J)
    K = np.zeros((n, n))
    for i, ki in enumerate(k):
        K[np.ix_([i, i + 1], [i, i + 1])] += ki * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return np.diag(J), np.diag(c), K


def chain_state_space(plant: Chain) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First-order (A, B, C) of a chain, state [θ, θ'], output θ_1."""
    M, Cd, K = _chain_matrices(plant)
    n = M.shape[0]
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ Cd]])
    B = np.concatenate([np.zeros(n), Mi[:, 0]]).reshape(-1, 1)
    C = np.zeros((1, 2 * n))
    C[0, 0] = 1.0
    return A, B, C


@dataclass(frozen=True)
class Sections:
    """A transfer function as a cascade of sections ``num_i/den_i`` (each of degree <= 2, proper) times ``gain``."""

    nums: tuple[tuple[float, ...], ...]
    dens: tuple[tuple[float, ...], ...]
    gain: float

    def coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """The expanded numerator and denominator (double precision, highest power first): what a user enters."""
        num, den = np.array([self.gain]), np.array([1.0])
        for a, b in zip(self.nums, self.dens, strict=True):
            num, den = np.polymul(num, a), np.polymul(den, b)
        return num, den

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(A, B, C, D) of the cascade, every section in controllable form with at most two states."""
        A = np.zeros((0, 0))
        B, C, D = np.zeros((0, 1)), np.zeros((1, 0)), self.gain
        for num, den in zip(self.nums, self.dens, strict=True):
            den = np.array(den) / den[0]
            num = np.concatenate([np.zeros(len(den) - len(num)), num]) / den[0] if len(num) < len(den) else (
                np.array(num) / den[0])
            m = len(den) - 1
            a = np.zeros((m, m))
            a[0, :] = -den[1:]
            a[1:, :-1] = np.eye(m - 1)
            b = np.zeros((m, 1))
            b[0, 0] = 1.0
            d = num[0]
            c = (num[1:] - d * den[1:]).reshape(1, m)
            # series: u_section = C x + D u
            n0 = A.shape[0]
            A = np.block([[A, np.zeros((n0, m))], [b @ C, a]])
            B = np.vstack([B, b * D])
            C = np.hstack([d * C, c])
            D = d * D
        return A, B, C, float(D)


def tf_sections(order: int) -> Sections:
    """A plant of ``order`` (2–20), relative degree 2: the chain of ``order // 2`` discs in a frequency unit of
    50 rad/s (its poles and zeros, eigenvalues of its state space and of the sub-chain with disc 1 held, divided
    by 50, gain (1/J1)/50²), for an odd order times a lag-lead ``(s + 20)/(s + 22)``. Its loop with the design
    scaled alike (:data:`TF_DESIGN`) is the chain's loop on a scaled frequency axis."""
    n = order // 2
    plant = chain(n)
    A, _, _ = chain_state_space(plant)
    poles = np.linalg.eigvals(A) / TF_SCALE
    M, Cd, K = (X[1:, 1:] for X in _chain_matrices(plant))  # disc 1 held: the zeros of θ1/τ
    Mi = np.linalg.inv(M) if n > 1 else M
    zeros = np.linalg.eigvals(np.block([[np.zeros((n - 1, n - 1)), np.eye(n - 1)], [-Mi @ K, -Mi @ Cd]]))
    zeros = zeros / TF_SCALE
    up = lambda r: np.sort_complex(r[r.imag > 0])  # noqa: E731
    nums, dens = [], []
    for z, p in zip(up(zeros), up(poles), strict=True):
        nums.append((1.0, -2 * z.real, abs(z) ** 2))
        dens.append((1.0, -2 * p.real, abs(p) ** 2))
    real = np.sort(poles[poles.imag == 0].real)  # the rigid body (0 up to rounding) and −(Σ damping)/(Σ inertia)
    assert len(real) == 2 and abs(real[1]) < 1e-12
    if order % 2:
        nums.append((1.0, 20.0))
        dens.append((1.0, 22.0))
    nums.append((1.0,))
    dens.append((1.0, -real[0], 0.0))
    return Sections(tuple(nums), tuple(dens), (1.0 / plant.inertias[0]) / TF_SCALE**2)


def tf_plant(order: int) -> TfPlant:
    num, den = tf_sections(order).coefficients()
    return TfPlant(num=tuple(num), den=tuple(den))


# ---------------------------------------------------------------------------------------------------------------
# the reference evaluation and margins
def _balanced_resolvent(A, B, C, D):
    """``x ↦ C (xI − A)⁻¹ B + D`` on a diagonally balanced copy (a vector of points)."""
    _, (s, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    Ab, Bb, Cb = A / s[:, None] * s[None, :], B / s[:, None], C * s[None, :]
    n = A.shape[0]

    def f(x):
        x = np.atleast_1d(np.asarray(x, complex))
        M = x[:, None, None] * np.eye(n) - Ab
        return (Cb @ np.linalg.solve(M, np.broadcast_to(Bb, (len(x), n, 1))))[:, 0, 0] + float(np.ravel(D)[0])

    return f


def _zoh(A, B, ts):
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = A * ts, B * ts
    E = scipy.linalg.expm(M)
    return E[:n, :n], E[:n, n:]


@dataclass
class Reference:
    """The loop W(jω) (or W(e^{jωTs})) evaluated here, and the poles that shape the grid."""

    plant_response: object  # ω ↦ Gp (vector)
    ctrl_response: object  # ω ↦ Gc (vector)
    poles: np.ndarray  # continuous-time poles of plant and controller (grid refinement)
    boundary: tuple[float, ...]  # frequencies of poles on the axis (the grid is split there)
    ts: float | None
    w_top: float
    stable: bool  # the closed loop's eigenvalues (the loop realised here)

    def W(self, w):
        w = np.atleast_1d(np.asarray(w, float))
        return self.ctrl_response(w) * self.plant_response(w)


def _ctrl(design, ts):
    if ts is None:
        Ac, Bc, Cc, Dc = design.controller_matrices()
        f = _balanced_resolvent(Ac, Bc.reshape(-1, 1), Cc.reshape(1, -1), Dc)
        return (lambda w: f(1j * w)), np.linalg.eigvals(Ac)
    Ac, Bc, Cc, Dc = design.discretize(ts).controller_matrices()
    f = _balanced_resolvent(Ac, Bc.reshape(-1, 1), Cc.reshape(1, -1), Dc)
    return (lambda w: f(np.exp(1j * w * ts))), np.log(np.linalg.eigvals(Ac).astype(complex)) / ts


def chain_reference(plant: Chain, ts: float | None) -> Reference:
    design = as_design("reso", plant=plant, **CHAIN_DESIGN)
    gc, pc = _ctrl(design, ts)
    A, B, C = chain_state_space(plant)
    n = len(plant.inertias)
    if ts is None:
        M, Cd, K = _chain_matrices(plant)

        def gp(w):  # the second-order form: no first-order realisation at all
            w = np.atleast_1d(np.asarray(w, float))
            out = []
            for i in range(0, w.size, 1000):
                x = w[i:i + 1000, None, None]
                rhs = np.broadcast_to(np.eye(n)[:, :1], (x.shape[0], n, 1))
                out.append(np.linalg.solve(K - x * x * M + 1j * x * Cd, rhs)[:, 0, 0])
            return np.concatenate(out)
        abc = (A, B, C)
    else:
        Ad, Bd = _zoh(A, B, ts)
        f = _balanced_resolvent(Ad, Bd, C, 0.0)
        abc = (Ad, Bd, C)

        def gp(w):
            return f(np.exp(1j * np.atleast_1d(w) * ts))
    return _reference(gp, gc, np.concatenate([np.linalg.eigvals(A), pc]), design, ts, abc)


def tf_reference(order: int, ts: float | None) -> Reference:
    design = as_design("reso", plant=tf_plant(order), **TF_DESIGN)
    gc, pc = _ctrl(design, ts)
    A, B, C, D = tf_sections(order).state_space()
    assert D == 0.0
    if ts is None:
        f = _balanced_resolvent(A, B, C, D)
        abc = (A, B, C)

        def gp(w):
            return f(1j * np.atleast_1d(w))
    else:
        Ad, Bd = _zoh(A, B, ts)
        f = _balanced_resolvent(Ad, Bd, C, D)
        abc = (Ad, Bd, C)

        def gp(w):
            return f(np.exp(1j * np.atleast_1d(w) * ts))
    return _reference(gp, gc, np.concatenate([np.linalg.eigvals(A), pc]), design, ts, abc)


def _closed_loop_stable(Ap, Bp, Cp, design, ts) -> bool:
    """The loop closed around plant (Ap, Bp, Cp) and the design's controller: all poles in the stability region."""
    Ac, Bc, Cc, Dc = design.controller_matrices() if ts is None else design.discretize(ts).controller_matrices()
    Bc, Cc, Dc = Bc.reshape(-1, 1), Cc.reshape(1, -1), float(np.ravel(Dc)[0])
    Acl = np.block([[Ap - Dc * Bp @ Cp, Bp @ Cc], [-Bc @ Cp, Ac]])  # e = −y, u = Cc xc + Dc e
    p = np.linalg.eigvals(Acl)
    return bool(np.all(np.abs(p) < 1)) if ts is not None else bool(np.all(p.real < 0))


def _reference(gp, gc, poles, design, ts, abc) -> Reference:
    wr = tuple(float(w) for w in design.wr)
    top = math.pi / ts * (1 - 1e-9) if ts is not None else 1e5 * (1.0 / TF_SCALE if design.plant.kind == "tf" else 1.0)
    return Reference(gp, gc, poles, wr, ts, top, _closed_loop_stable(*abc, design, ts))


def _grid(ref: Reference) -> list[np.ndarray]:
    lo = 1e-4 * min([abs(p) for p in ref.poles if abs(p) > 1e-9] + [1.0])
    pts = [np.geomspace(lo, ref.w_top, 40000)]
    for p in ref.poles:
        if abs(p) > 1e-9 and abs(p.imag) > 0:
            d = max(abs(p.real), 1e-6 * abs(p))
            pts.append(abs(p.imag) + d * np.linspace(-30, 30, 601))
    g = np.unique(np.concatenate(pts))
    g = g[(g > lo * 0.999) & (g <= ref.w_top)]
    cuts = [0.0, *ref.boundary, math.inf]
    return [g[(g > a * (1 + 1e-9)) & (g < b * (1 - 1e-9))] for a, b in zip(cuts[:-1], cuts[1:], strict=True)]


def _brent(f, a, b):
    from scipy.optimize import brentq

    return brentq(f, a, b, xtol=1e-14 * a, rtol=1e-15)


@dataclass(frozen=True)
class RefMargins:
    pm_deg: float
    w_gc: float
    gm_upper_db: float
    gm_lower_db: float
    disk_margin: float
    gains: tuple[float, ...]
    phases: tuple[float, ...]
    stable: bool


def reference_margins(ref: Reference) -> RefMargins:
    """PM (the gain crossing of least |PM|), ±GM (the phase crossings next to it) and the balanced disk margin."""
    from scipy.optimize import minimize_scalar

    W1 = lambda w: complex(ref.W(w)[0])  # noqa: E731
    gains, phases, peak = [], [], 1.0
    for g in _grid(ref):
        v = ref.W(g)
        lm = np.log(np.abs(v))
        for i in np.flatnonzero(np.sign(lm[:-1]) * np.sign(lm[1:]) < 0):
            gains.append(_brent(lambda w: math.log(abs(W1(w))), g[i], g[i + 1]))
        im = v.imag / np.abs(v)
        for i in np.flatnonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0):
            if v[i].real < 0 or v[i + 1].real < 0:
                w = _brent(lambda w: W1(w).imag / abs(W1(w)), g[i], g[i + 1])
                if W1(w).real < 0:
                    phases.append(w)
        st = np.abs((1 - v) / (1 + v))
        for i in np.argsort(st)[-3:]:
            i = int(min(max(i, 1), len(g) - 2))
            res = minimize_scalar(lambda lw: -abs((1 - W1(math.exp(lw))) / (1 + W1(math.exp(lw)))),
                                  bounds=(math.log(g[i - 1]), math.log(g[i + 1])), method="bounded",
                                  options={"xatol": 1e-12})
            peak = max(peak, -float(res.fun), float(st[i]))
    pms = [(math.degrees(cmath_phase(W1(w)) + math.pi) + 180.0) % 360.0 - 180.0 for w in gains]
    k = int(np.argmin(np.abs(pms)))
    w_gc = gains[k]
    gm = lambda w: -20 * math.log10(abs(W1(w)))  # noqa: E731
    above = [w for w in sorted(phases) if w > w_gc]
    below = [w for w in sorted(phases) if w < w_gc]
    return RefMargins(pms[k], w_gc, gm(above[0]) if above else math.inf, gm(below[-1]) if below else -math.inf,
                      2.0 / peak, tuple(sorted(gains)), tuple(sorted(phases)), ref.stable)


def cmath_phase(z: complex) -> float:
    return math.atan2(z.imag, z.real)


@dataclass(frozen=True)
class Errors:
    pm_deg: float
    disk_rel: float
    gm_db: float
    w_gc_rel: float


def errors(got, ref: RefMargins) -> Errors:
    """|got − reference| of PM [deg], disk margin (relative), ±GM [dB] (the larger), ω_gc (relative); all 0 when
    both say the loop is unstable (no margins), inf when the verdicts differ."""
    if got.stable != ref.stable:
        return Errors(math.inf, math.inf, math.inf, math.inf)
    if not got.stable:
        return Errors(0.0, 0.0, 0.0, 0.0)
    if got.pm_deg is None:
        return Errors(math.inf, math.inf, math.inf, math.inf)

    def gm_err(a, b):
        if math.isinf(a) or math.isinf(b):
            return 0.0 if a == b else math.inf
        return abs(a - b)

    return Errors(abs(got.pm_deg - ref.pm_deg), abs(got.disk_margin / ref.disk_margin - 1),
                  max(gm_err(got.gm_upper_db, ref.gm_upper_db), gm_err(got.gm_lower_db, ref.gm_lower_db)),
                  abs(got.w_gc / ref.w_gc - 1))


CASES = ([("chain", n, ts) for n in range(1, 13) for ts in (None, CHAIN_TS)]
         + [("tf", q, ts) for q in range(2, 21) for ts in (None, TF_TS)])


def _case(kind, n, ts):
    if kind == "chain":
        return as_design("reso", plant=chain(n), **CHAIN_DESIGN), chain_reference(chain(n), ts)
    return as_design("reso", plant=tf_plant(n), **TF_DESIGN), tf_reference(n, ts)


def _params():
    for kind, n, ts in CASES:  # none is slow (62 cases, 19 s in all in a full run on 2 cores)
        yield pytest.param(kind, n, ts, id=f"{kind}{n}-{'cont' if ts is None else 'sampled'}")


def _assert_close(got, ref: RefMargins, what: str):
    e = errors(got, ref)
    assert got.stable == ref.stable, what
    assert e.pm_deg <= PM_TOL_DEG, (what, got.pm_deg, ref.pm_deg)
    assert e.disk_rel <= DISK_RTOL, (what, got.disk_margin, ref.disk_margin)
    assert e.gm_db <= GM_TOL_DB, (what, got.gm_upper_db, got.gm_lower_db, ref.gm_upper_db, ref.gm_lower_db)
    assert e.w_gc_rel <= W_RTOL, (what, got.w_gc, ref.w_gc)


@pytest.mark.parametrize(("kind", "n", "ts"), list(_params()))
def test_margins_equal_the_state_space_reference(kind, n, ts):
    design, ref = _case(kind, n, ts)
    rm = reference_margins(ref)
    got = margins(design, ts=ts)
    _assert_close(got, rm, f"{kind}{n} ts={ts}")
    if not got.stable:  # chain2 (and tf4, tf5: the same loop): unstable, as the reference's eigenvalues say
        return
    # every crossing, not only the ones the definitions pick
    gains = sorted(c.omega for c in got.crossings if c.kind == "gain")
    phases = sorted(c.omega for c in got.crossings if c.kind == "phase")
    np.testing.assert_allclose(gains, rm.gains, rtol=W_RTOL)
    np.testing.assert_allclose(phases, rm.phases, rtol=W_RTOL)


@pytest.mark.parametrize("n", [6, 12])
def test_the_issue_chain_keeps_its_margins(n):
    """The chain of the issue: PM 26.396° at 154.68 rad/s and disk 0.4679 from 5 discs on (not PM −153.7° or
    24.31°, disk 1.189 or 0.431 as the coefficients' roots gave)."""
    r = margins(as_design("reso", plant=chain(n), **CHAIN_DESIGN))
    assert r.stable
    assert r.pm_deg == pytest.approx(26.396, abs=1e-3)
    assert r.w_gc == pytest.approx(154.68, abs=0.01)
    assert r.disk_margin == pytest.approx(0.4679, abs=1e-4)


@pytest.mark.parametrize(("kind", "n"), [("chain", 12), ("tf", 20)])
def test_the_entered_coefficients_give_the_reference(kind, n):
    """The reference is the right answer for what was entered: the exact value of the entered polynomials (50
    digits) equals the reference plant's response at every crossing to 1e-8 (chains: their exact coefficients)."""
    design, ref = _case(kind, n, None)
    rm = reference_margins(ref)
    num, den = design.plant.tf_coefficients()
    with mpmath.workdps(50):
        nm, dm = [mpmath.mpf(float(c)) for c in num], [mpmath.mpf(float(c)) for c in den]
        for w in (*rm.gains, *rm.phases):
            exact = complex(mpmath.polyval(nm, 1j * mpmath.mpf(w)) / mpmath.polyval(dm, 1j * mpmath.mpf(w)))
            assert abs(exact / complex(ref.plant_response(w)[0]) - 1) < 1e-8, w


def test_the_reference_controller_equals_its_transfer_function_in_50_digits():
    """The reference's controller evaluation (balanced state space in double) against its resolvent in 50-digit
    arithmetic."""
    design = as_design("reso", plant=chain(3), **CHAIN_DESIGN)
    gc, _ = _ctrl(design, None)
    Ac, Bc, Cc, Dc = design.controller_matrices()
    with mpmath.workdps(50):
        A, B, C = mpmath.matrix(Ac.tolist()), mpmath.matrix(Bc.tolist()), mpmath.matrix(Cc.reshape(1, -1).tolist())
        for w in (0.1, 15.0, 154.7, 3e3, 1e5):
            x = 1j * mpmath.mpf(w)
            v = (C * mpmath.lu_solve(x * mpmath.eye(A.rows) - A, B))[0, 0] + float(np.ravel(Dc)[0])
            assert abs(complex(v) / complex(gc(np.array([w]))[0]) - 1) < 1e-12


@pytest.mark.parametrize(("kind", "n", "ts"), [("chain", 8, None),
                                             pytest.param("chain", 12, CHAIN_TS, marks=pytest.mark.slow),
                                             ("tf", 20, None)])
def test_tune_verifies_on_the_reference_margins(kind, n, ts):
    """The tuner's verification (:class:`VerifiedLoop`) sees the reference margins, not the coefficients' roots."""
    design, ref = _case(kind, n, ts)
    rm = reference_margins(ref)
    vl = VerifiedLoop(design, TuneSpec(ts=ts))
    _assert_close(vl.margins, rm, f"VerifiedLoop {kind}{n}")


def test_robust_per_sample_margins_equal_the_reference():
    """Robust analysis's per-sample margins on the chain of 12 discs (inertias 2 and 7 spread by ±20 %) equal the
    reference's for each sample's plant."""
    design = as_design("reso", plant=chain(12), **CHAIN_DESIGN)
    unc = Uncertainty.from_table({"seed": 3, "inertias[2]": {"relative": 0.2}, "inertias[7]": {"relative": 0.2}},
                                 design.plant)
    res = robust(design, unc, 3, spec=None)
    for s in res.samples:
        rm = reference_margins(chain_reference(design.plant.with_parameters(s.params), None))
        assert s.stable
        assert abs(s.pm_deg - rm.pm_deg) <= PM_TOL_DEG, (s.pm_deg, rm.pm_deg)
        assert abs(s.disk_margin / rm.disk_margin - 1) <= DISK_RTOL, (s.disk_margin, rm.disk_margin)
        assert abs(s.gm_upper_db - rm.gm_upper_db) <= GM_TOL_DB and abs(s.gm_lower_db - rm.gm_lower_db) <= GM_TOL_DB
