"""The frozen, validated numeric design: plant, observer structure, ω_c, ω_o, resonances, b_0.

The numbers come from the numeric forms of the family (:meth:`ObserverStructure.numeric_model`,
:meth:`ObserverStructure.numeric_gains`: the same model and the same coefficient matching as the symbolic
derivation of :mod:`eadrc.design.observer`, in floating point), so a design needs no SymPy at run time; the
tests compare them with the SymPy closed forms (1e-12 relative over the family), so numeric and symbolic
designs cannot drift apart.

Examples
--------
>>> d = Design()                      # RESO, ω_c = 8, ω_o = 150, ω_r = 2π·2.44, b_0 = 1/J1
>>> [round(x) for x in d.observer_gains[:2]]
[734, 213021]
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from ._validate import InputError, distinct_positive, finite, positive
from .discrete import DiscreteDesign, _readonly
from .limits import check
from .observer import ObserverStructure, controller_gains_numeric, reso
from .plants import PlantBase, as_plant
from .plants.ecp205a import Plant

if TYPE_CHECKING:  # python-control is imported where it is used: it costs seconds at start-up
    import control

__all__ = ["Design", "PAPER_WR", "as_design"]

PAPER_WR = 2.0 * math.pi * 2.44
"""The paper's identified resonant frequency ω̂_r = 2π·2.44 rad/s (Exp1)."""


@dataclass(frozen=True, eq=False)
class Design:
    """A numeric error-based ADRC design.

    Parameters
    ----------
    observer : ObserverStructure
        Observer family member (default RESO).
    wc : float or None
        Controller bandwidth ω_c [rad/s], > 0; None: the plant's default (the ECP 205a: 8), else required.
    wo : float or None
        Observer bandwidth ω_o [rad/s], > 0 (all observer poles at −ω_o unless ``poles`` is given); None: the
        plant's default (the ECP 205a: 150), else required.
    wr : sequence of float or None
        Resonant frequencies [rad/s], one per resonance of ``observer``, each > 0, no repeats. None (the
        default): the plant's identified ones (:attr:`PlantDefaults.wr`; the ECP 205a: the paper's 2π·2.44 rad/s)
        for an observer with resonances — required for a plant without them — and none for an observer without.
    b0 : float or None
        Input-gain estimate b_0 > 0; None means the plant's high-frequency gain :attr:`~PlantBase.b` (1/J1 of a
        collocated chain, the ratio of a TF's leading coefficients); required for a measured (frd) plant.

    Frequencies must lie in (0, 1e6] rad/s and ``b0`` in [1e-6, 1e15] (:mod:`eadrc.design.limits`).
    plant : PlantBase or python-control system
        The plant the design is for (ECP 205a by default); its relative degree must equal the observer's plant
        order n. A python-control ``TransferFunction``/``StateSpace``/``FrequencyResponseData`` is converted
        (:func:`~eadrc.design.plants.from_control`).
    poles : sequence of complex or None
        Observer poles instead of all at −ω_o (conjugate pairs, negative real parts).
    """

    observer: ObserverStructure = field(default_factory=reso)
    wc: float | None = None
    wo: float | None = None
    wr: tuple[float, ...] | None = None
    b0: float | None = None
    plant: PlantBase = field(default_factory=Plant)
    poles: tuple[complex, ...] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.observer, ObserverStructure):
            raise InputError(f"observer must be an ObserverStructure, got {self.observer!r}")
        if self.observer.kind != "error":
            raise InputError("observer must be error-based (kind='error') for a numeric design")
        object.__setattr__(self, "plant", as_plant(self.plant))
        for key in ("wc", "wo"):
            v = getattr(self, key)
            if v is None:
                v = getattr(self.plant.defaults, key)
                if v is None:
                    raise InputError(f"{key} must be given (rad/s): the plant has no default {key}")
            object.__setattr__(self, key, check("frequency", positive(key, v), key))
        rd = self.plant.relative_degree
        check("plant_order", rd, "the plant's relative degree (the observer's plant order n)")
        if rd != self.observer.n:
            raise InputError(f"the plant's relative degree {rd} differs from the observer's plant order n = "
                             f"{self.observer.n} ({self.observer.name}): they must be equal")
        if self.wr is None:
            known = self.plant.defaults.wr
            if self.observer.n_resonances and (known is None or len(known) != self.observer.n_resonances):
                raise InputError(f"wr must be given ({self.observer.n_resonances} value(s), rad/s): the plant has no "
                                 "identified resonant frequency (eadrc identify estimates one)")
            wr = tuple(known) if self.observer.n_resonances else ()
        else:
            wr = (self.wr,) if isinstance(self.wr, (int, float)) else tuple(self.wr)
        if len(wr) != self.observer.n_resonances:
            raise InputError(
                f"wr must have {self.observer.n_resonances} entries for observer {self.observer.name}, "
                f"got {len(wr)}"
            )
        wr = distinct_positive("wr", wr)
        object.__setattr__(self, "wr", tuple(check("frequency", w, f"wr[{i}]") for i, w in enumerate(wr)))
        if self.b0 is None and self.plant.b is None:
            raise InputError(f"b0 must be given for a {self.plant.kind} plant (a measured response has no model)")
        b0 = float(check("b0", self.plant.b, "the plant's high-frequency gain b")) if self.b0 is None else check(
            "b0", positive("b0", self.b0), "b0")
        object.__setattr__(self, "b0", b0)
        if self.poles is not None:
            poles = tuple(complex(p) for p in self.poles)
            if len(poles) != self.observer.order:
                raise InputError(f"poles must have {self.observer.order} entries, got {len(poles)}")
            for i, p in enumerate(poles):
                finite(f"poles[{i}].real", p.real)
                finite(f"poles[{i}].imag", p.imag)
                if p.real >= 0:
                    raise InputError(f"poles[{i}] must have a negative real part, got {p!r}")
            if not np.allclose(np.sort_complex(np.array(poles)), np.sort_complex(np.conj(poles))):
                raise InputError("poles must come in complex-conjugate pairs")
            object.__setattr__(self, "poles", poles)

    def replace(self, **changes) -> Design:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    # -- numbers (computed once per immutable design; the arrays are read-only) -----------------------------
    @cached_property
    def target_poles(self) -> np.ndarray:
        """The observer poles the gains place (continuous time)."""
        p = np.full(self.observer.order, -self.wo, dtype=complex) if self.poles is None else np.array(
            self.poles, dtype=complex)
        p.setflags(write=False)
        return p

    @cached_property
    def controller_gains(self) -> np.ndarray:
        """``(k_1, …, k_n)`` from ``(s + ω_c)^n``."""
        return _readonly(controller_gains_numeric(self.observer.n, self.wc))

    @cached_property
    def observer_gains(self) -> np.ndarray:
        """Continuous observer gains L (state order) from the closed-form formulas."""
        alpha = np.real(np.poly(self.target_poles))[1:]
        return _readonly(self.observer.numeric_gains(self.wc, self.wr, alpha))

    @cached_property
    def _model(self) -> tuple[np.ndarray, np.ndarray]:
        return self.observer.numeric_model(self.wc, self.wr, self.b0)

    @cached_property
    def A(self) -> np.ndarray:
        """Observer model matrix A (N × N)."""
        return _readonly(self._model[0])

    @cached_property
    def b(self) -> np.ndarray:
        """Observer input vector b (N,)."""
        return _readonly(self._model[1])

    @cached_property
    def C(self) -> np.ndarray:
        """Observer output row C (N,) = e_1."""
        c = np.zeros(self.observer.order)
        c[0] = 1.0
        return _readonly(c)

    @cached_property
    def H(self) -> np.ndarray:
        """Estimation-error matrix ``A − L C``."""
        return _readonly(self.A - np.outer(self.observer_gains, self.C))

    def controller_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(Ac, Bc, Cc, Dc)`` of the continuous controller Gc from e to τ (numpy, no python-control).

        ``Ac = H + b·Kx``, ``Bc = L + b·k_1/b_0``, ``Cc = Kx = e_Fᵀ/b_0``, ``Dc = k_1/b_0`` (1 × 1).
        """
        N, iF = self.observer.order, self.observer.disturbance_index
        k1 = self.controller_gains[0]
        Kx = np.zeros((1, N))
        Kx[0, iF] = 1.0 / self.b0
        Ac = self.H + np.outer(self.b, Kx)
        Bc = (self.observer_gains + self.b * k1 / self.b0).reshape(-1, 1)
        return Ac, Bc, Kx, np.array([[k1 / self.b0]])

    def controller_ss(self) -> control.StateSpace:
        """Continuous controller Gc from e to τ as a python-control ``StateSpace`` (signals ``e`` → ``tau``)."""
        import control

        return control.ss(*self.controller_matrices(), inputs="e", outputs="tau", name="Gc")

    def controller_tf(self) -> control.TransferFunction:
        """Continuous controller Gc(s) as a python-control ``TransferFunction`` (signals ``e`` → ``tau``)."""
        import control
        return control.ss2tf(self.controller_ss(), name="Gc")

    def to_dict(self) -> dict:
        """A plain-data summary (for JSON and headers); ``plant_kind`` names the plant's kind (chain, tf, frd), the
        plant's own table is :meth:`~eadrc.design.plants.PlantBase.table`."""
        return {
            "observer": self.observer.name,
            "n": self.observer.n,
            "m": self.observer.m,
            "wc": self.wc,
            "wo": self.wo,
            "wr": list(self.wr),
            "b0": self.b0,
            "poles": None if self.poles is None else [[p.real, p.imag] for p in self.poles],
            "plant_kind": self.plant.kind,
        }

    def discretize(self, ts: float = 1e-3, method: str = "zoh", law: str | None = None,
                   u_min: float | None = None, u_max: float | None = None,
                   e_max: float | None = None) -> DiscreteDesign:
        """The discrete form at sampling time ``ts``; see :class:`eadrc.design.discrete.DiscreteDesign`."""
        return DiscreteDesign.from_design(self, ts=ts, method=method, law=law, u_min=u_min, u_max=u_max,
                                          e_max=e_max)


def as_design(observer: str | ObserverStructure = "reso", wc: float | None = None, wo: float | None = None,
              wr: Sequence[float] | None = None, b0: float | None = None, plant=None) -> Design:
    """Convenience constructor by observer name: ``reso`` (m = 1, one resonance) or ``gpio`` (m = 3), with the
    plant order n = the plant's relative degree; ``wr`` ignored for GPIO. ``wc``, ``wo`` default to the plant's
    :class:`~eadrc.design.plants.PlantDefaults` (the ECP 205a: 8 and 150 rad/s), required for a plant without them."""
    if not isinstance(observer, (str, ObserverStructure)):
        raise InputError(f"observer must be reso, gpio or an ObserverStructure, got {observer!r}")
    plant = Plant() if plant is None else as_plant(plant)
    if isinstance(observer, str):
        n = plant.relative_degree
        table = {"reso": ObserverStructure(n, 1, 1), "gpio": ObserverStructure(n, 3, 0)}
        if observer not in table:
            raise InputError(f"observer must be one of reso, gpio, got {observer!r}")
        observer = table[observer]
    if observer.n_resonances == 0:
        wr = ()
    for key, v in (("wc", wc), ("wo", wo)):
        if v is None and getattr(plant.defaults, key) is None:
            raise InputError(f"{key} must be given (rad/s): the plant has no default {key}")
    wc = plant.defaults.wc if wc is None else wc
    wo = plant.defaults.wo if wo is None else wo
    return Design(observer=observer, wc=wc, wo=wo, wr=None if wr is None else tuple(wr), b0=b0, plant=plant)
