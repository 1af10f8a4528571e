"""Benchmark: 20 s at 1 kHz on the physical plant — CasADi sampled loop vs a plain Python loop.

The plain loop calls the design stage's reference ``step`` each sample and ``scipy.integrate.solve_ivp``
(RK45, rtol 1e-8, atol 1e-10) between samples. The CasADi run is ``simulate`` (RK4, 4 substeps, mapaccum):
"first run" on a fresh design includes building the graph (and, for JIT, compiling it); "cached" reuses the
functions built for that design (a sweep over seeds, references or loads). All in this one run; medians.
"""

import statistics
import time

from eadrc.analysis.physical import ECP205A_PHYSICAL
from eadrc.analysis.references import harmonic
from eadrc.analysis.simulate import simulate, simulate_plain
from eadrc.design import as_design

DURATION = 20.0


def fresh():
    return as_design("reso", plant=ECP205A_PHYSICAL).discretize(1e-3)


def timed(fn, repeats):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def main() -> None:
    plant = ECP205A_PHYSICAL
    ref = harmonic(fade_in=1.0)
    run = lambda dd, jit: simulate(dd, plant, ref, DURATION, progress=False, jit=jit)  # noqa: E731
    t_vm_first = timed(lambda: run(fresh(), False), 3)
    t_jit_first = timed(lambda: run(fresh(), True), 3)
    dd_vm, dd_jit = fresh(), fresh()
    run(dd_vm, False)
    run(dd_jit, True)
    t_vm = timed(lambda: run(dd_vm, False), 5)
    t_jit = timed(lambda: run(dd_jit, True), 5)
    t_py = timed(lambda: simulate_plain(fresh(), plant, ref, DURATION), 1)
    print(f"20 s at 1 kHz, physical plant, RESO (wc 8, wo 150): {int(DURATION * 1000)} samples")
    print(f"  plain Python loop (step + solve_ivp):      {t_py:8.3f} s")
    for name, t in (("CasADi VM, first run (build incl.)", t_vm_first), ("CasADi VM, cached", t_vm),
                    ("CasADi JIT, first run (compile incl.)", t_jit_first), ("CasADi JIT, cached", t_jit)):
        print(f"  {name:40s} {t:8.3f} s   ratio {t_py / t:6.1f}x")


if __name__ == "__main__":
    main()
