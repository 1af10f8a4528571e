"""Benchmark of the design stage: `eadrc derive` (RESO, GPIO) and building the discrete design.

Prints medians of repeated runs measured in this one run (the machines are shared: compare ratios, not seconds).
"""

from __future__ import annotations

import subprocess
import sys

from _timing import median_wall


def main() -> None:
    exe = [sys.executable, "-m", "eadrc.cli", "derive", "--format", "json"]
    base = median_wall(lambda: subprocess.run([sys.executable, "-c", "import eadrc.design"], check=True,
                                          capture_output=True), 3)
    print(f"python + import eadrc.design:            {base * 1e3:8.1f} ms (median of 3)")
    for obs in ("reso", "gpio"):
        t = median_wall(lambda obs=obs: subprocess.run(exe + ["--observer", obs], check=True, capture_output=True), 5)
        print(f"eadrc derive --observer {obs} (process):  {t * 1e3:8.1f} ms (median of 5), "
              f"{t / base:4.1f}x the bare import")

    # in process, every cache cleared before each run: the derivation itself
    from eadrc.design import Design, ObserverStructure

    from eadrc import clear_caches
    from eadrc.commands.derive import derivation

    def fresh(structure):
        clear_caches()
        derivation(structure)

    for name, st in (("reso", ObserverStructure(2, 1, 1)), ("gpio", ObserverStructure(2, 3, 0)),
                     ("n3-m4-r3", ObserverStructure(3, 4, 3))):
        t = median_wall(lambda st=st: fresh(st), 3)
        print(f"derivation {name:9s} in process (cold caches): {t * 1e3:8.1f} ms (median of 3)")

    d = Design()
    d.discretize(1e-3)  # warm the compiled numeric functions
    t = median_wall(lambda: d.discretize(1e-3), 50)
    tn = median_wall(lambda: Design(wo=180.0).discretize(1e-3), 50)
    print(f"discretize (ZOH, current observer, Francis):  {t * 1e6:8.1f} us (median of 50)")
    print(f"new Design + discretize:                     {tn * 1e6:8.1f} us (median of 50)")


if __name__ == "__main__":
    main()
