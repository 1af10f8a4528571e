"""Benchmark: 200 plants × 20 s of the Exp1 simulation of the ECP 205a with the batched simulator.

The plants: the physical ECP 205a with each inertia and stiffness drawn uniformly within ±20 % of its nominal
value (``plant.with_parameters``, a fixed generator). ``simulate_batch`` runs them with one parametric CasADi
function (the plant's numbers are an input), 16 side by side per CasADi ``map`` call. The per-sample cost is
compared with one ``simulate`` run: on a fresh design (building the function included: what a loop of
``simulate`` over differently built functions would pay per plant) and cached (the function reused). The
batch is timed on a fresh design too (one build for all 200). "JIT" compiles the step function to C first.
All in this one run; medians of a few repetitions, wall and CPU time of this process.
"""

import numpy as np
from _timing import timed
from eadrc.analysis.time.experiments import FADE_IN
from eadrc.analysis.time.physical import ECP205A_PHYSICAL
from eadrc.analysis.time.references import plant_harmonic
from eadrc.analysis.time.simulation import clear_cache, simulate, simulate_batch
from eadrc.design import as_design

DURATION = 20.0
SAMPLES = 200
KEYS = ("inertias[1]", "inertias[2]", "inertias[3]", "stiffness[1]", "stiffness[2]")


def fresh():
    """A new design, nothing built for it (the cache is keyed by the design's value: it is cleared)."""
    clear_cache()
    return as_design("reso", plant=ECP205A_PHYSICAL).discretize(1e-3)


def spread(n: int, seed: int = 13):
    plant = ECP205A_PHYSICAL
    rng = np.random.default_rng(seed)
    nominal = {k: getattr(plant, k.split("[")[0])[int(k[-2]) - 1] for k in KEYS}
    return [plant.with_parameters({k: v * rng.uniform(0.8, 1.2) for k, v in nominal.items()}) for _ in range(n)]


def main() -> None:
    plants = spread(SAMPLES)
    ref = plant_harmonic(ECP205A_PHYSICAL, fade_in=FADE_IN)
    seeds = [(1, i) for i in range(SAMPLES)]
    kw = dict(noise_corner_hz=50.0)
    one_first = timed(lambda: simulate(fresh(), plants[0], ref, DURATION, seed=seeds[0], **kw), 3)
    dd = fresh()
    simulate(dd, plants[0], ref, DURATION, **kw)
    one_cached = timed(lambda: simulate(dd, plants[1], ref, DURATION, seed=seeds[1], **kw), 5)
    batch = timed(lambda: simulate_batch(fresh(), plants, ref, DURATION, seeds=seeds, **kw), 3)
    one_jit_first = timed(lambda: simulate(fresh(), plants[0], ref, DURATION, seed=seeds[0], jit=True, **kw), 3)
    dd_jit = fresh()
    simulate(dd_jit, plants[0], ref, DURATION, jit=True, **kw)
    one_jit = timed(lambda: simulate(dd_jit, plants[1], ref, DURATION, seed=seeds[1], jit=True, **kw), 5)
    batch_jit = timed(lambda: simulate_batch(fresh(), plants, ref, DURATION, seeds=seeds, jit=True, **kw), 3)
    # the check: the batch gives each plant's own simulate run
    check = simulate_batch(dd, plants[:4], ref, DURATION, seeds=seeds[:4], **kw)
    same = all(m == simulate(dd, p, ref, DURATION, seed=s, **kw).metrics
               for p, s, m in zip(plants[:4], seeds[:4], check.metrics, strict=True))
    print(f"{SAMPLES} plants (ECP 205a, inertias and stiffnesses ±20 %) × {DURATION:g} s of Exp1 at 1 kHz "
          f"({int(DURATION * 1000)} samples each), RESO (wc 8, wo 150)")
    print(f"  {'':46s} {'wall':>9s}   {'cpu':>9s}   {'per plant wall':>14s}   {'ratio':>6s}")
    rows = [("simulate, one plant, first run (build incl.)", one_first, 1),
            ("simulate, one plant, cached", one_cached, 1),
            (f"simulate_batch, {SAMPLES} plants (build incl.)", batch, SAMPLES),
            ("simulate JIT, one plant, first run", one_jit_first, 1),
            ("simulate JIT, one plant, cached", one_jit, 1),
            (f"simulate_batch JIT, {SAMPLES} plants (compile incl.)", batch_jit, SAMPLES)]
    for name, t, k in rows:
        print(f"  {name:46s} {t.wall:8.3f} s {t.cpu:8.3f} s {1e3 * t.wall / k:11.1f} ms "
              f"{one_cached.wall / (t.wall / k):6.2f}x")
    print("  ratio: the cached single simulate run's time over the per-plant time (> 1: the batch is cheaper per "
          "plant)")
    print(f"  batch per plant vs one simulate run: {batch.wall / SAMPLES / one_first.wall:.2f} of a first run, "
          f"{batch.wall / SAMPLES / one_cached.wall:.2f} of a cached run (wall); "
          f"{batch.cpu / SAMPLES / one_cached.cpu:.2f} of a cached run (cpu)")
    print(f"  JIT batch per plant: {batch_jit.wall / SAMPLES / one_cached.wall:.2f} of a cached VM run (wall), "
          f"{batch_jit.cpu / SAMPLES / one_cached.cpu:.2f} (cpu); {batch_jit.wall / SAMPLES / one_jit.wall:.2f} of a "
          "cached JIT run (wall)")
    print(f"  every batch sample equal to its own simulate run (4 checked): {same}")


if __name__ == "__main__":
    main()
