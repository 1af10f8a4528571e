"""The chain's physical model for simulation (:class:`ChainStructure`): friction, cogging, ripple, springs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import PlantStructure

__all__ = ["COULOMB_SMOOTHING", "ChainStructure"]

COULOMB_SMOOTHING = 0.01
"""ω_s [rad/s] of the smooth Coulomb friction ``fc·tanh(ω/ω_s)`` of the physical model."""


@dataclass(frozen=True)
class ChainStructure(PlantStructure):
    """The simulation structure of a chain: N discs, the sensor, and which of its physical effects are present.

    ``coupling`` and ``coulomb`` flag the nonzero spring dampings and Coulomb frictions, ``cogging`` and ``ripple``
    a nonzero cogging amplitude and ripple fraction. State ``[θ1 … θN, ω1 … ωN]``, one load torque per disc::

        τ_a   = sat(τ, ±τ_max) · (1 + r·sin(n·θ1 + φ))                   limit, then commutation ripple
        J1 ω1' = τ_a − c1 ω1 − s1 − fc1·tanh(ω1/ω_s) − k_c sin(n·θ1 + φ) + l1
        Ji ωi' = −ci ωi + s_{i−1} − s_i − fci·tanh(ωi/ω_s) + li            (1 < i < N; the last disc has no s_N)

    with the spring torques ``s_i = κ_i (θ_i − θ_{i+1}) + d_i (ω_i − ω_{i+1})``.
    """

    sensor: int = 1
    coupling: tuple[bool, ...] = ()
    coulomb: tuple[bool, ...] = ()
    cogging: bool = False
    ripple: bool = False

    @property
    def sizes(self) -> tuple[int, int]:
        """(2N, N)."""
        return 2 * self.n, self.n

    def model_names(self) -> tuple[str, ...]:
        """The chain's parameters present in the graph (the table's keys, 1-based)."""
        n = self.n
        out = [f"inertias[{i + 1}]" for i in range(n)] + [f"stiffness[{i + 1}]" for i in range(n - 1)]
        out += [f"damping[{i + 1}]" for i in range(n)]
        out += [f"coupling_damping[{i + 1}]" for i in range(n - 1) if self.coupling[i]]
        out += [f"coulomb[{i + 1}]" for i in range(n) if self.coulomb[i]]
        if self.cogging:
            out.append("cogging_amplitude")
        if self.ripple:
            out.append("ripple_fraction")
        if self.cogging or self.ripple:
            out += ["cogging_harmonic", "cogging_phase"]
        return tuple(out)

    def what(self) -> str:
        """``N-disc chain, sensor k, coupling […], coulomb […]`` and the effects present."""
        effects = [f"coupling {list(map(int, self.coupling))}", f"coulomb {list(map(int, self.coulomb))}"]
        effects += [k for k, v in (("cogging", self.cogging), ("ripple", self.ripple)) if v]
        return f"{self.n}-disc chain, sensor {self.sensor}, {', '.join(effects)}"

    def model_rhs(self, p: list, x, u, load, ops) -> list:
        """The equations of the class docstring; absent effects are left out of the graph."""
        n = self.n
        it = iter(p)
        take = lambda k: tuple(next(it) for _ in range(k))  # noqa: E731
        masked = lambda mask: tuple(next(it) if on else 0.0 for on in mask)  # noqa: E731
        J, K, C = take(n), take(n - 1), take(n)
        Cc, Fc = masked(self.coupling), masked(self.coulomb)
        kc = next(it) if self.cogging else 0.0
        rf = next(it) if self.ripple else 0.0
        h, ph = take(2) if (self.cogging or self.ripple) else (6, 0.0)
        th = [x[i] for i in range(n)]
        w = [x[n + i] for i in range(n)]
        t = u
        sin_angle = ops.sin(h * th[0] + ph) if (self.ripple or self.cogging) else 0.0
        if self.ripple:
            t = t * (1.0 + rf * sin_angle)
        springs = []
        for i in range(n - 1):
            sp = K[i] * (th[i] - th[i + 1])
            if self.coupling[i]:
                sp = sp + Cc[i] * (w[i] - w[i + 1])
            springs.append(sp)
        out = []
        for i in range(n):
            m = t - C[0] * w[0] if i == 0 else (-C[i]) * w[i]
            if i > 0:
                m = m + springs[i - 1]
            if i < n - 1:
                m = m - springs[i]
            m = m + load[i]
            if self.coulomb[i]:
                m = m - Fc[i] * ops.tanh(w[i] / COULOMB_SMOOTHING)
            if i == 0 and self.cogging:
                m = m - kc * sin_angle
            out.append(m / J[i])
        return w + out

    def output(self, p, x):
        """θ_sensor."""
        return x[self.sensor - 1]

    def known_derivative(self, x, f, k: int):
        """y' = ω_sensor and y'' = ω_sensor' themselves."""
        if k > 2:
            return None
        i = self.n + self.sensor - 1
        return x[i] if k == 1 else f[i]

    def traces(self, x: np.ndarray, y: np.ndarray, y_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every disc's angle and speed (M × N each)."""
        return x[:, :self.n].copy(), x[:, self.n:].copy()

    def trace_names(self, n: int) -> tuple[str, ...]:
        """``theta1 … thetaN, omega1 … omegaN``."""
        return tuple(f"{k}{i + 1}" for k in ("theta", "omega") for i in range(n))
