"""LMI-optimised observer gains (cvxpy): a pole region plus an H∞ bound from sensor noise to F̂.

The pole-placement observer puts every pole at −ω_o. Here the gains minimise an upper bound γ on the H∞ norm
from measurement noise n (``y = e + n``) to the disturbance-estimate error ``F − F̂``, with every observer pole
in the region ``{Re λ <= −decay·ω_o} ∩ {|λ| <= radius·ω_o}``. The estimation error obeys
``ε' = (A − L C) ε − L n``, ``z = e_Fᵀ ε``. With ``Y = P L`` the conditions are LMIs in ``(P, Y, γ)``:

* decay ``Re λ <= −α``: ``He(P A − Y C) + 2α P ≺ 0``;
* bounded-real lemma (noise bound)::

      [[He(P A − Y C),  −Y,    e_F],
       [−Yᵀ,            −γ,    0  ],
       [e_Fᵀ,           0,     −γ ]]  ≺ 0

* disk ``|λ| <= r``: ``[[−r P, P A − Y C], [(P A − Y C)ᵀ, −r P]] ≺ 0``.

The problem is solved in Theorem 1's coordinates (states scaled by ``ω_o^(1−i)``, time by ``ω_o``) where
every entry is O(1); the raw gains span eight decades, which no conic solver handles in double precision.
The common P makes the region-plus-bound conditions sufficient, not necessary (the usual LMI conservatism);
the returned ``gamma`` is the H∞ norm recomputed on a dense frequency grid, ``gamma_bound`` the LMI's bound.

The gains are turned into a :class:`~eadrc.design.Design` through their poles (``Design(poles=…)``): for the
observable single-output pair the poles fix the gains, so the rest of the toolkit (discretisation, margins,
simulation, C code) uses the LMI observer unchanged.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from ...design import Design, InputError
from ...design._validate import positive
from ...errors import SolverError

__all__ = ["LmiResult", "lmi_observer", "noise_to_estimate_hinf", "ObserverComparison", "compare_observers"]


@dataclass(frozen=True, eq=False)
class LmiResult:
    """LMI observer gains and their comparison with pole placement at the same ω_o.

    Attributes
    ----------
    gains : numpy.ndarray
        Observer gains L (state order, unscaled).
    poles : numpy.ndarray
        Eigenvalues of ``A − L C``.
    design : Design
        The design with these poles (its ``observer_gains`` equal ``gains``).
    gamma, gamma_bound : float
        H∞ norm from sensor noise to ``F − F̂`` (dense grid) and the LMI's bound [rad/s² per rad].
    gamma_pole_placement : float
        The same norm for the pole-placement gains (all poles at −ω_o).
    status : str
        cvxpy's solver status.
    """

    gains: np.ndarray
    poles: np.ndarray
    design: Design
    gamma: float
    gamma_bound: float
    gamma_pole_placement: float
    status: str

    def to_dict(self) -> dict:
        """Plain dict for JSON: gains (state order) and poles as ``[re, im]`` pairs."""
        return {"gains": list(self.gains), "poles": [[z.real, z.imag] for z in self.poles]}


def noise_to_estimate_hinf(design: Design, gains: np.ndarray | None = None, n_grid: int = 4000) -> float:
    """``max_ω |e_Fᵀ (jωI − (A − L C))⁻¹ L|`` on a dense log grid (10⁻² … 10³·ω_o) — the H∞ norm n → F − F̂."""
    L = np.asarray(design.observer_gains if gains is None else gains, float)
    H = design.A - np.outer(L, design.C)
    iF = design.observer.disturbance_index
    w = np.logspace(math.log10(design.wo) - 2, math.log10(design.wo) + 3, n_grid)
    N = H.shape[0]
    best = 0.0
    for wi in w:
        x = np.linalg.solve(1j * wi * np.eye(N) - H, L)
        best = max(best, abs(x[iF]))
    return float(best)


def lmi_observer(design: Design | None = None, decay: float = 0.5, radius: float = 3.0,
                 solver: str = "CLARABEL") -> LmiResult:
    """Observer gains minimising the noise-to-F̂ H∞ bound with poles in the region (in units of ω_o).

    Parameters
    ----------
    design : Design, optional
        ω_c, ω_o, ω_r, b_0 and the observer structure (default: the paper's RESO).
    decay : float
        Pole region ``Re λ <= −decay·ω_o``, in (0, radius).
    radius : float
        Pole region ``|λ| <= radius·ω_o``, > decay.
    solver : str
        cvxpy solver name.

    Raises
    ------
    InputError
        Bad region parameters.
    SolverError
        The LMIs are infeasible or the solver fails (a ``RuntimeError``).
    """
    d = design or Design()
    decay = positive("decay", decay)
    if not (math.isfinite(radius) and radius > decay):
        raise InputError(f"radius must be a finite number > decay ({decay}), got {radius!r}")
    N, wo, iF = d.observer.order, d.wo, d.observer.disturbance_index
    t = wo ** -np.arange(N)  # x̃_i = x_i / ω_o^(i-1)
    T, Ti = np.diag(t), np.diag(1 / t)
    As = T @ d.A @ Ti / wo
    Cs = (d.C @ Ti).reshape(1, N)
    ez = np.zeros((N, 1))
    ez[iF, 0] = 1.0  # z = F − F̂ in scaled states is ω_o^iF·x̃_F: a constant factor on γ
    P = cp.Variable((N, N), symmetric=True)
    Y = cp.Variable((N, 1))
    g = cp.Variable()
    eps = 1e-7
    M = P @ As - Y @ Cs
    brl = cp.bmat([[M + M.T, -Y, ez],
                   [-Y.T, -g * np.eye(1), np.zeros((1, 1))],
                   [ez.T, np.zeros((1, 1)), -g * np.eye(1)]])
    disk = cp.bmat([[-radius * P, M], [M.T, -radius * P]])
    cons = [P >> eps * np.eye(N), 0.5 * (brl + brl.T) << -eps * np.eye(N + 2),
            M + M.T + 2 * decay * P << -eps * np.eye(N),
            0.5 * (disk + disk.T) << -eps * np.eye(2 * N), cp.trace(P) <= 1e3]
    prob = cp.Problem(cp.Minimize(g), cons)
    prob.solve(solver=solver)
    if prob.status not in ("optimal", "optimal_inaccurate") or P.value is None:
        raise SolverError(f"LMI observer: solver status {prob.status} for decay={decay}, radius={radius}")
    Ls = np.linalg.solve(P.value, Y.value).ravel()
    L = Ti @ Ls * wo  # back to unscaled gains
    poles = np.linalg.eigvals(d.A - np.outer(L, d.C))
    # conjugate pairs made exact for Design(poles=...)
    poles = np.array(sorted(poles, key=lambda z: (round(z.real, 6), z.imag)))
    pd = d.replace(poles=tuple(_pair(poles)))
    return LmiResult(gains=L, poles=poles, design=pd, gamma=noise_to_estimate_hinf(d, L),
                     gamma_bound=float(g.value) * wo**iF, gamma_pole_placement=noise_to_estimate_hinf(d),
                     status=prob.status)


def _pair(poles: np.ndarray) -> list[complex]:
    """Symmetrise a numerically conjugate set of poles (real ones made exactly real)."""
    out, used = [], np.zeros(len(poles), bool)
    for i, p in enumerate(poles):
        if used[i]:
            continue
        used[i] = True
        if abs(p.imag) < 1e-9 * max(1.0, abs(p)):
            out.append(complex(p.real, 0.0))
            continue
        j = min((k for k in range(len(poles)) if not used[k]), key=lambda k: abs(poles[k] - np.conj(p)))
        used[j] = True
        q = 0.5 * (p + np.conj(poles[j]))
        out += [q, np.conj(q)]
    return out


@dataclass(frozen=True)
class ObserverComparison:
    """Noise and tracking figures of one design (numeric python-control path, sampled loop at ``ts``).

    Attributes
    ----------
    label : str
        The design's name in the comparison.
    hinf_noise_to_f : float
        H∞ norm sensor noise → F − F̂ (continuous observer).
    noise_rms : float
        Control-noise RMS [N m] for white sensor noise of std ``noise_std`` (discrete Lyapunov equation).
    noise_gain_db : float
        max |Gn(e^{jωTs})| above ``noise_corner`` [dB re 1 N m/rad].
    s_ref : float
        Mean |S|² over [0.9, 1.1]·ω_ref (tracking at the reference frequency).
    disk_margin : float
        From the margin finder (sampled loop).
    """

    label: str
    hinf_noise_to_f: float
    noise_rms: float
    noise_gain_db: float
    s_ref: float
    disk_margin: float

    def to_dict(self) -> dict:
        """Plain dict for JSON: label and the five figures."""
        return dataclasses.asdict(self)


def compare_observers(designs: dict[str, Design], ts: float = 1e-3, noise_std: float = 1e-4,
                      noise_corner: float | None = None, w_ref: float | None = None) -> list[ObserverComparison]:
    """Compare designs (e.g. LMI vs pole placement at the same ω_o) on noise and tracking.

    ``noise_corner`` [rad/s] (start of the band of ``noise_gain_db``) and ``w_ref`` [rad/s] (centre of ``s_ref``)
    default to the plant's tuner defaults (:meth:`~eadrc.design.plants.PlantDefaults.tune_value`; the ECP 205a: 100
    and 2π·2.44); ``w_ref`` else to the design's resonance. The plant's measured output is the one analysed.
    """
    import control
    import scipy.linalg

    from ..frequency import margins

    out = []
    for label, d in designs.items():
        # the tracking frequency follows the plant (its tuner default w_ref, else its resonance), never the ECP 205a's
        w_ref_d = w_ref or d.plant.defaults.tune_value("w_ref") or (d.wr[0] if d.wr else None)
        if w_ref_d is None:
            raise InputError(f"w_ref must be given for design {label!r}: its plant has no default w_ref and the design "
                             "no resonance")
        corner = noise_corner or d.plant.defaults.tune_value("noise_corner")
        if corner is None:
            raise InputError(f"noise_corner must be given for design {label!r}: its plant has no default noise_corner")
        dd = d.discretize(ts)
        gc, gp = dd.controller_ss(), control.c2d(d.plant.state_space(), ts, "zoh")
        gn = control.feedback(gc, gp)
        sens = control.feedback(control.ss([], [], [], [[1.0]], ts), gc * gp)
        P = scipy.linalg.solve_discrete_lyapunov(gn.A, gn.B @ gn.B.T)
        var = float((gn.C @ P @ gn.C.T + gn.D @ gn.D.T)[0, 0])
        w = np.logspace(math.log10(corner), math.log10(math.pi / ts), 3000)
        ng = 20 * math.log10(float(np.max(np.abs(np.ravel(gn(np.exp(1j * w * ts)))))))
        wr = np.linspace(0.9 * w_ref_d, 1.1 * w_ref_d, 21)
        s_ref = float(np.mean(np.abs(np.ravel(sens(np.exp(1j * wr * ts)))) ** 2))
        out.append(ObserverComparison(label=label, hinf_noise_to_f=noise_to_estimate_hinf(d),
                                      noise_rms=noise_std * math.sqrt(var), noise_gain_db=ng, s_ref=s_ref,
                                      disk_margin=float(margins(d, ts=ts).disk_margin)))
    return out
