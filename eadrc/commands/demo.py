"""``eadrc demo``: the main job on the default plant (for now: the design summary of the paper's tuning)."""

from __future__ import annotations

import numpy as np

from eadrc.design import Design


def register(sub) -> None:
    p = sub.add_parser("demo", help="design summary of the default plant (ECP 205a, the paper's tuning)")
    p.set_defaults(func=run)


def run(args) -> int:
    d = Design()
    modes = d.plant.modes()
    p = d.plant
    print(f"plant: ECP 205a (J1={p.J1:g}, J2={p.J2:g}, J3={p.J3:g} kg m^2, kappa1={p.kappa1:g}, "
          f"kappa2={p.kappa2:g} N m/rad)")
    print("natural frequencies [rad/s]: " + ", ".join(f"{w:.2f}" for w in modes.frequencies))
    print("theta1/tau antiresonances [rad/s]: " + ", ".join(f"{w:.2f}" for w in modes.antiresonances))
    print(f"design: {d.observer.name}, wc={d.wc:g}, wo={d.wo:g}, wr={d.wr[0]:.4f} rad/s, b0={d.b0:.4f}")
    print("controller gains k: " + ", ".join(f"{k:.6g}" for k in d.controller_gains))
    print("observer gains L:   " + ", ".join(f"{x:.6g}" for x in d.observer_gains))
    gc = d.controller_tf()
    fmt = lambda zs: ", ".join(f"{z.real:.4g}{z.imag:+.4g}j" for z in sorted(zs, key=lambda z: (z.real, z.imag)))  # noqa: E731
    print("Gc poles: " + fmt(np.atleast_1d(gc.poles())))
    print("Gc zeros: " + fmt(np.atleast_1d(gc.zeros())))
    dd = d.discretize(1e-3)
    print("discrete (Ts=1 ms, ZOH current observer, Francis feedforward): Kw*b0 = "
          + ", ".join(f"{x:.6g}" for x in dd.Kw[d.observer.n:] * d.b0))
    return 0
