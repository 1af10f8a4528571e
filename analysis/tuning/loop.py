"""The parametrised loop on a frequency grid: the controller's symbolic TF in CasADi, the plant's constants.

The controller Gc(s) = Nc(s)/Dc(s) is the *symbolic* transfer function of
:func:`eadrc.design.controller_tf_symbolic` with the closed-form gains, lambdified into CasADi expressions, so
the NLP sees the same formulas as the numeric design. CasADi has no complex type: Nc(jω), Dc(jω) are split into
real and imaginary parts, and the plant's Np(jω), Dp(jω) are constants on the grid. Every formula here takes an
:class:`~.ops.ArrayOps` (numpy or CasADi); the NLP's variables are the natural logarithms of the free parameters.

Any plant: a plant with a model (:class:`~eadrc.design.plants.LinearPlant`) gives Np = G(jω) from its state space
and Dp = 1 (the expanded polynomials lose the response of a chain of six or more discs near its modes); its
transfer function's coefficients serve only the characteristic polynomial (the Routh rows and the pole decay),
whose verdict the verification repeats from eigenvalues. A measured response (frd) gives Np = G(jω), interpolated
between its points, and Dp = 1 (the characteristic polynomial, and with it the Routh rows and the pole decay, then
do not exist: the NLP imposes no stability rows, nominal stability is verified by the Nyquist count of the margin
finder).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import control
import numpy as np
import sympy as sp

from ...caching import cached
from ...design import Design, InputError, ObserverStructure, controller_tf_symbolic
from ...design.limits import check
from ...design.observer import b_0, omega_c, omega_o, s
from .ops import NUMPY, ArrayOps
from .spec import FREE_NAMES

if TYPE_CHECKING:
    from ...design.plants import PlantBase
    from .spec import TuneSpec

__all__ = ["Problem", "LoopQuantities", "quantities", "z_plane", "char_poly", "shift_scale_matrix",
           "routh_first_column", "margin_grid", "plant_ss", "plant_response", "noise_weights", "routh_scale"]


@cached(maxsize=32)
def _gc_coefficients(structure: ObserverStructure) -> Callable:
    """Gc numerator/denominator coefficients (highest power first) as a CasADi-callable of (wc, wo, wr…, b0)."""
    tf = controller_tf_symbolic(structure, closed_form=True)
    num = sp.Poly(tf.num, s).all_coeffs()
    den = sp.Poly(tf.den, s).all_coeffs()
    args = (omega_c, omega_o, *structure.omega_r, b_0)
    # modules: the expressions are polynomials, CasADi SX/MX overload + − * **
    return sp.lambdify(args, [num, den], modules=[{"sqrt": ca.sqrt}])


@cached(maxsize=64)
def _plant_polys(plant: PlantBase) -> tuple[np.ndarray, np.ndarray]:
    """The measured output's transfer-function numerator and denominator coefficients (highest power first,
    without leading zeros); empty arrays for a plant without a model
    (:meth:`~eadrc.design.plants.PlantBase.polynomials`)."""
    return plant.polynomials()


@cached(maxsize=64)
def plant_ss(plant: PlantBase) -> control.StateSpace:
    """The plant (input to the measured output) as a state space (a model is required; the last 64 plants are
    kept, so that a Monte Carlo run keeps none per sample)."""
    plant.require_model("the verification's state-space loop")
    return plant.state_space()  # type: ignore[attr-defined]


def plant_response(plant: PlantBase, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``Np(jω), Dp(jω)`` on ``w`` (complex) with ``Dp = 1``: a model's ``G(jω)`` from its state space
    (:func:`~eadrc.analysis.frequency.plant_response`; the expanded polynomials of a chain of six or more discs
    lose the response near its modes), a measured response's ``G(jω)`` interpolated
    (:meth:`~eadrc.design.plants.FrdPlant.frequency_response`)."""
    w = np.asarray(w, float)
    if not plant.has_model:
        return plant.frequency_response(w), np.ones(len(w), complex)
    from ..frequency import plant_response as state_space_response

    return state_space_response(plant, w), np.ones(len(w), complex)


def routh_scale(base: Design) -> float:
    """The frequency scale of the Routh rows [rad/s]: a third of the start design's ω_o (50 rad/s for the ECP
    205a's hand design), so that the scaled polynomial's coefficients stay within a few decades."""
    return base.wo / 3.0


class Problem:
    """The free parameters of a start design under a spec: log-variables ↔ parameter values ↔ designs.

    Parameters
    ----------
    spec : TuneSpec
        Free parameters and their ranges.
    base : Design
        Start and fixed values.
    scenarios : sequence of PlantBase, optional
        Further plants the constraints are imposed on (scenario tuning): :attr:`plants` is the start design's
        plant (scenario 0, the nominal) followed by these, a plant equal to one before it left out.

    Attributes
    ----------
    plants : tuple of PlantBase
        The scenario plants, the nominal first (one plant: plain tuning).

    Raises
    ------
    InputError
        ``wr`` free for an observer without exactly one resonance; a ``b0_range`` beyond the b0 limit; a scenario
        plant of another relative degree than the nominal, or without a model when the nominal has one (and the
        converse).
    """

    def __init__(self, spec: TuneSpec, base: Design, scenarios: Sequence[PlantBase] = ()):
        spec.require_resolved("Problem")
        self.spec, self.base = spec, base
        self.plant = base.plant
        plants = [base.plant]
        for i, p in enumerate(scenarios):
            if p.relative_degree != base.plant.relative_degree or p.has_model != base.plant.has_model:
                raise InputError(f"scenarios[{i}]: a scenario plant must have the nominal plant's relative degree "
                                 f"({base.plant.relative_degree}) and {'a' if base.plant.has_model else 'no'} model, "
                                 f"got {p.kind} of relative degree {p.relative_degree}")
            if p not in plants:
                plants.append(p)
        self.plants: tuple[PlantBase, ...] = tuple(plants)
        st = base.observer
        self.structure = st
        if "wr" in spec.free and st.n_resonances == 0:
            raise InputError(f"free contains wr but the {st.name} observer has no resonant frequency "
                             f"(allowed for it: {', '.join(f for f in FREE_NAMES if f != 'wr')})")
        if st.n_resonances > 1 and "wr" in spec.free:
            raise InputError(f"free contains wr but the {st.name} observer has {st.n_resonances} resonant "
                             "frequencies (wr is tunable for one resonance only)")
        self.free = tuple(spec.free)
        self.b_nominal = float(base.plant.b) if base.plant.b is not None else float(base.b0)
        """The b0 that ``b0_range`` multiplies: the plant's high-frequency gain (frd: the start design's b0)."""
        if "b0" in self.free:
            for f in spec.b0_range:
                check("b0", float(f * self.b_nominal), "b0_range")
        self.np_, self.dp_ = _plant_polys(base.plant)

    def scenario(self, i: int) -> Problem:
        """The problem on scenario plant ``i`` (0: ``self``): the same spec, variables and bounds, the start
        design on :attr:`plants` ``[i]`` (its b0 kept: the controller is the same on every scenario)."""
        if i == 0:
            return self
        cache = self.__dict__.setdefault("_scenario_problems", {})
        if i not in cache:
            cache[i] = Problem(self.spec, self.base.replace(plant=self.plants[i]))
        return cache[i]

    def scenario_problems(self) -> list[Problem]:
        """:meth:`scenario` for every plant of :attr:`plants` (the nominal first)."""
        return [self.scenario(i) for i in range(len(self.plants))]

    def plant_response(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:func:`plant_response` of the plant on ``w``."""
        return plant_response(self.plant, w)

    def values(self, x, ops: ArrayOps = NUMPY) -> dict:
        """Parameter values (floats, or CasADi with :data:`~.ops.CASADI`) from log-variables ``x``."""
        b = self.base
        out = {"wc": b.wc, "wo": b.wo, "wr": b.wr[0] if b.wr else None, "b0": b.b0}
        for i, name in enumerate(self.free):
            out[name] = ops.exp(x[i])
        return out

    def design(self, x) -> Design:
        """The design at log-variables ``x``."""
        v = self.values(x)
        wr = (v["wr"],) if self.structure.n_resonances == 1 else self.base.wr
        return self.base.replace(wc=v["wc"], wo=v["wo"], wr=wr, b0=v["b0"])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the log-variables (ω_o also by the ω_o·Ts limit when sampled)."""
        sp_ = self.spec
        lo, hi = [], []
        for name in self.free:
            a, b = getattr(sp_, f"{name}_range")
            if name == "b0":
                a, b = a * self.b_nominal, b * self.b_nominal
            if name == "wo" and sp_.ts:
                b = min(b, sp_.wo_ts_limit() / sp_.ts)
            lo.append(math.log(a))
            hi.append(math.log(b))
        return np.array(lo), np.array(hi)

    def start(self) -> np.ndarray:
        """The log-variables of the start design, clipped to the bounds."""
        b = self.base
        val = {"wo": b.wo, "wr": b.wr[0] if b.wr else 1.0, "wc": b.wc, "b0": b.b0}
        lo, hi = self.bounds()
        return np.clip(np.array([math.log(val[name]) for name in self.free]), lo, hi)

    def gc_coeffs(self, v: dict) -> tuple[list, list]:
        """Gc numerator and denominator coefficients (highest power first) at parameter values ``v``."""
        wr = (v["wr"],) if self.structure.n_resonances == 1 else tuple(self.base.wr)
        num, den = _gc_coefficients(self.structure)(v["wc"], v["wo"], *wr, v["b0"])
        return num, den


def _powers_matrices(w: np.ndarray, deg: int) -> tuple[np.ndarray, np.ndarray]:
    """Real/imag parts of (jω)^k for coefficient vectors ordered highest power first (k = deg … 0)."""
    k = np.arange(deg, -1, -1)
    P = (1j * w[:, None]) ** k[None, :]
    return P.real, P.imag


def _poly_mul(a: list, b: Sequence[float]) -> list:
    out = [0] * (len(a) + len(b) - 1)
    for i, ai in enumerate(a):
        for j, bj in enumerate(b):
            if bj != 0:
                out[i + j] = out[i + j] + ai * bj
    return out


def _poly_add(a: list, b: list) -> list:
    n = max(len(a), len(b))
    a = [0] * (n - len(a)) + list(a)
    b = [0] * (n - len(b)) + list(b)
    return [x + y for x, y in zip(a, b, strict=True)]


def char_poly(prob: Problem, v: dict) -> list:
    """Coefficients of the characteristic polynomial ``Dc Dp + Nc Np`` (highest first; numbers or CasADi; the
    plant needs a model)."""
    prob.plant.require_model("the characteristic polynomial (pole decay, Routh rows)")
    num, den = prob.gc_coeffs(v)
    return _poly_add(_poly_mul(list(den), prob.dp_), _poly_mul(list(num), prob.np_))


def shift_scale_matrix(deg: int, sigma, ws: float, ops: ArrayOps = NUMPY):
    """Matrix M with q = M p: q(z) = p(ws·z − σ)/ws^deg (coefficients highest power first).

    ``sigma`` a float or (with :data:`~.ops.CASADI`) a CasADi symbol, for the decay maximisation."""
    M = ops.zeros(deg + 1)
    for j in range(deg + 1):  # p term c_j s^(deg−j) → (ws z − σ)^(deg−j)
        k = deg - j
        for i in range(k + 1):  # z^i coefficient: C(k,i) ws^i (−σ)^(k−i)
            M[deg - i, j] += math.comb(k, i) * ws**i * (-sigma) ** (k - i) / ws**deg
    return M


def routh_first_column(c) -> list:
    """First column of the Routh array of a polynomial with coefficients ``c`` (highest first, c[0] > 0)."""
    n = len(c) - 1
    r0 = [c[i] for i in range(0, n + 1, 2)]
    r1 = [c[i] for i in range(1, n + 1, 2)]
    col = [r0[0], r1[0]]
    rows = [r0, r1]
    for _ in range(n - 1):
        a, b = rows[-2], rows[-1]
        new = []
        for j in range(len(a) - 1):
            bj1 = b[j + 1] if j + 1 < len(b) else 0
            new.append((b[0] * a[j + 1] - a[0] * bj1) / b[0])
        if not new:
            break
        rows.append(new)
        col.append(new[0])
    return col


@dataclass(frozen=True)
class _LoopTerms:
    """Re, Im of Nc(jω), Dc(jω) (numbers or CasADi) and the plant's Np(jω), Dp(jω) (numpy complex)."""

    ncr: Any
    nci: Any
    dcr: Any
    dci: Any
    Np: np.ndarray
    Dp: np.ndarray

    def products(self):
        """Re, Im of ``N = Nc Np`` and ``D = Dc Dp``."""
        return (*_cmul(self.ncr, self.nci, self.Np), *_cmul(self.dcr, self.dci, self.Dp))


def _loop_terms(prob: Problem, v: dict, w: np.ndarray, ops: ArrayOps) -> _LoopTerms:
    num, den = prob.gc_coeffs(v)
    Rn, In = _powers_matrices(w, len(num) - 1)
    Rd, Id = _powers_matrices(w, len(den) - 1)
    return _LoopTerms(ops.matvec(Rn, num), ops.matvec(In, num), ops.matvec(Rd, den), ops.matvec(Id, den),
                      *prob.plant_response(w))


def _cmul(ar, ai, b: np.ndarray):
    """(ar + j ai)·b with b a numpy complex constant vector."""
    return ar * b.real - ai * b.imag, ar * b.imag + ai * b.real


@dataclass(frozen=True)
class LoopQuantities:
    """Squared magnitudes on a grid (numpy arrays or CasADi vectors).

    Attributes
    ----------
    st : array
        ``|S − T|²`` (the balanced disk margin is ``2/max|S − T|``).
    gn : array
        ``|Gn|² = |Gc S|²`` (sensor noise to torque).
    s : array
        ``|S|²``.
    gd : array
        ``|Gd|² = |Gp S|²`` (input load to θ1).
    """

    st: Any
    gn: Any
    s: Any
    gd: Any


def quantities(prob: Problem, v: dict, w: np.ndarray, ops: ArrayOps = NUMPY) -> LoopQuantities:
    """The :class:`LoopQuantities` of the loop at parameter values ``v`` on the grid ``w``."""
    t = _loop_terms(prob, v, w, ops)
    ar, ai, br, bi = t.products()

    def mag2(r, i):
        return r * r + i * i

    chi = mag2(br + ar, bi + ai)  # |Dc Dp + Nc Np|²
    gnr, gni = _cmul(t.ncr, t.nci, t.Dp)
    sens = mag2(br, bi) / chi
    return LoopQuantities(st=mag2(br - ar, bi - ai) / chi, gn=mag2(gnr, gni) / chi, s=sens,
                          gd=sens * ops.const(np.abs(t.Np) ** 2 / np.abs(t.Dp) ** 2))


def z_plane(prob: Problem, v: dict, w: np.ndarray, ops: ArrayOps = NUMPY):
    """Re, Im of ``Z = S − T = (Dc Dp − Nc Np)/(Dc Dp + Nc Np)`` on ``w``."""
    ar, ai, br, bi = _loop_terms(prob, v, w, ops).products()  # N = Nc Np, D = Dc Dp
    chi = (br + ar) * (br + ar) + (bi + ai) * (bi + ai)
    # (D − N)·conj(D + N) = |D|² − |N|² + 2j (Re N Im D − Im N Re D)
    return (br * br + bi * bi - ar * ar - ai * ai) / chi, 2 * (ar * bi - ai * br) / chi


@cached(maxsize=64)
def _margin_grid_cached(lo: float, hi: float, n: int, band: tuple[float, float], modes: tuple[float, ...],
                        measured: tuple[float, ...]) -> np.ndarray:
    base = np.logspace(math.log10(lo), math.log10(hi), n)
    b_lo, b_hi = max(lo, band[0]), min(hi, band[1])
    if b_lo < b_hi:
        base = np.union1d(base, np.logspace(math.log10(b_lo), math.log10(b_hi), 2 * n // 3))
    clusters = [m * (1 + np.linspace(-0.12, 0.12, 121)) for m in modes if m > 0]
    w = np.union1d(base, np.concatenate(clusters)) if clusters else base
    w = np.union1d(w, np.array(measured))
    return w[(w >= lo) & (w <= hi)]


def margin_grid(spec: TuneSpec, plant: PlantBase) -> np.ndarray:
    """The GM/PM ray constraints' grid: ``3·n_grid`` log points over :meth:`TuneSpec.band`, ``2·n_grid`` more over
    the crossover band ``[1.5·wo_range[0], wo_range[1]]`` (30–1000 rad/s for the ECP 205a) and 121 points within
    ±12 % of each of the plant's characteristic frequencies (where the Nyquist curve moves fastest: a chain's
    undamped modes and antiresonances, :meth:`~eadrc.design.plants.Chain.modes`; any other model's |p|, |z| of its
    poles and zeros, :meth:`~eadrc.design.plants.LinearPlant.characteristic_frequencies`); for a measured
    response its own points instead. On the hand tuning the restriction (κ = 0.3) then costs
    <= 0.3 dB of stable-gain range and <= 0.3 deg of phase margin (tests/test_tune.py)."""
    lo, hi = spec.band(plant)
    modes, measured = plant.margin_grid_frequencies()
    return _margin_grid_cached(float(lo), float(hi), 3 * int(spec.n_grid),
                               (1.5 * spec.wo_range[0], float(spec.wo_range[1])), tuple(float(x) for x in modes),
                               measured)


def noise_weights(spec: TuneSpec, w: np.ndarray) -> np.ndarray:
    """Trapezoid weights for σ_u² = σ² (Ts/π) ∫_0^{π/Ts} |Gn|² dω on the grid ``w``."""
    ts = spec.ts or 1e-3
    wq = np.concatenate([[0.0], w[w <= math.pi / ts]])
    tw = np.zeros(len(wq))
    dw = np.diff(wq)
    tw[:-1] += dw / 2
    tw[1:] += dw / 2
    out = np.zeros(len(w))
    out[: len(wq) - 1] = tw[1:]  # |Gn(0)| = 0 is not assumed: the ω = 0 share goes to the first point
    out[0] += tw[0]
    return out * ts / math.pi
