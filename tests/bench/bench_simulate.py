"""Benchmark: 20 s at 1 kHz on the physical plant — CasADi sampled loop vs a plain Python loop.

The plain loop calls the design stage's reference ``step`` each sample and ``scipy.integrate.solve_ivp``
(RK45, rtol 1e-8, atol 1e-10) between samples. The CasADi run is ``simulate`` (RK4, 4 substeps, mapaccum):
"first run" on a fresh design includes building the graph (and, for JIT, compiling it); "cached" reuses the
functions built for that design (a sweep over seeds, references or loads). The default is the VM (CasADi's
SX virtual machine, BLOCK samples per SX call, no compiler). "one sample per call" is the earlier default
for comparison: a mapaccum of the one-sample step function, 2000 samples per call, DM conversion of the
results. All in this one run; medians.
"""


import numpy as np
from _timing import timed as _timed
from eadrc.analysis.time.physical import ECP205A_PHYSICAL
from eadrc.analysis.time.references import harmonic
from eadrc.analysis.time.simulation import BLOCK, block_function, initial_z, simulate, simulate_plain, step_function
from eadrc.design import as_design

DURATION = 20.0


def fresh():
    return as_design("reso", plant=ECP205A_PHYSICAL).discretize(1e-3)


def timed(fn, repeats):
    """Median wall time and median CPU time [s] (see ``_timing.timed``)."""
    t = _timed(fn, repeats)
    return t.wall, t.cpu


def one_sample_per_call(dd, plant, ref):
    """The earlier evaluation: one-sample step mapaccum-ed over 2000-sample chunks, DM in and out."""
    n = int(DURATION / dd.ts)
    t = np.arange(n) * dd.ts
    r, rd, rdd = ref.evaluate(t)
    W = np.vstack([r, rd, rdd, np.random.default_rng(0).normal(0.0, plant.noise_std, n), np.zeros((3, n))])
    F = step_function(dd, plant).mapaccum("loop", 2000, 1, {"base": 2})
    z = initial_z(dd, r[0])
    Ys = []
    for k0 in range(0, n, 2000):
        Z, Y = F(z, W[:, k0:k0 + 2000])
        z = np.asarray(Z[:, -1]).ravel()
        Ys.append(np.asarray(Y))
    return np.hstack(Ys)


def main() -> None:
    plant = ECP205A_PHYSICAL
    ref = harmonic(fade_in=1.0)
    run = lambda dd, jit: simulate(dd, plant, ref, DURATION, jit=jit)  # noqa: E731
    t_vm_first = timed(lambda: run(fresh(), False), 3)
    t_jit_first = timed(lambda: run(fresh(), True), 3)
    dd_vm, dd_jit = fresh(), fresh()
    run(dd_vm, False)
    run(dd_jit, True)
    t_vm = timed(lambda: run(dd_vm, False), 5)
    t_jit = timed(lambda: run(dd_jit, True), 5)
    dd_s2 = fresh()
    simulate(dd_s2, plant, ref, DURATION, substeps=2)
    t_s2 = timed(lambda: simulate(dd_s2, plant, ref, DURATION, substeps=2), 5)
    t_old_first = timed(lambda: one_sample_per_call(fresh(), plant, ref), 3)
    t_py = timed(lambda: simulate_plain(fresh(), plant, ref, DURATION), 1)
    print(f"20 s at 1 kHz, physical plant, RESO (wc 8, wo 150): {int(DURATION * 1000)} samples")
    instr = block_function(dd_vm, plant).n_instructions() / BLOCK
    print(f"  VM instructions per sample: {instr:.0f} ({BLOCK} samples per SX call)")
    print(f"  {'':44s} {'wall':>8s}   {'ratio':>6s}    {'us/sample':>9s}   {'cpu':>7s}   {'ratio':>6s}")
    print(f"  {'plain Python loop (step + solve_ivp)':44s} {t_py[0]:8.3f} s {'':19s} {t_py[1]:7.3f} s")
    for name, t in (("CasADi VM, first run (default)", t_vm_first), ("CasADi VM, cached (default)", t_vm),
                    ("CasADi VM, cached, substeps=2 (less accurate)", t_s2),
                    ("VM one sample per call, first run (earlier)", t_old_first),
                    ("CasADi JIT, first run (compile incl.)", t_jit_first), ("CasADi JIT, cached", t_jit)):
        print(f"  {name:44s} {t[0]:8.3f} s {t_py[0] / t[0]:6.1f}x {1e6 * t[0] / (DURATION * 1000):9.1f}"
              f"     {t[1]:7.3f} s {t_py[1] / t[1]:6.1f}x")


if __name__ == "__main__":
    main()
