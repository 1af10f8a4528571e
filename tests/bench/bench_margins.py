"""Benchmark of the frequency-domain analysis: the 24 loops of the paper's Tables 1–2, all crossings.

Prints medians of repeated runs measured in this one run (the machines are shared: compare ratios, not seconds).
Goal: the 24 continuous loops in < 0.5 s in process (designs built inside the timed region).
"""

from __future__ import annotations

import control
import numpy as np
from _timing import median_wall


def main() -> None:
    from eadrc.analysis.frequency import loop, margins

    from eadrc.paper import paper_grid

    grid = lambda: paper_grid(10) + paper_grid(20)  # noqa: E731
    for d in grid():  # warm the per-structure and per-plant caches (SymPy lambdify, plant polynomials)
        margins(d)
        margins(d, ts=1e-3)
    n_cross = sum(len(margins(d).crossings) for d in grid())

    t_cont = median_wall(lambda: [margins(d) for d in grid()], 7)
    t_disc = median_wall(lambda: [margins(d, ts=1e-3) for d in grid()], 7)
    t_design = median_wall(grid, 7)
    goal = "met" if t_cont < 0.5 else "NOT met"
    print(f"24 loops, continuous (designs + all {n_cross} crossings + disk + delay): {t_cont * 1e3:7.1f} ms "
          f"(median of 7; goal < 500 ms {goal}); {t_cont / 24 * 1e3:.2f} ms per loop")
    print(f"24 loops, sampled Ts = 1 ms:                                  {t_disc * 1e3:7.1f} ms "
          f"(median of 7), {t_disc / t_cont:.2f}x continuous")
    print(f"  of which building the 24 designs:                          {t_design * 1e3:7.1f} ms")

    # reference point: python-control's stability_margins on the same loops (crossings only, no disk margin)
    tfs = [control.ss2tf(loop(d).W) for d in grid()]
    t_pc = median_wall(lambda: [control.stability_margins(tf, returnall=True) for tf in tfs], 7)
    print(f"python-control stability_margins(returnall) on the 24 loop TFs: {t_pc * 1e3:7.1f} ms (median of 7; "
          f"TFs prebuilt), ours/theirs {t_cont / t_pc:.2f}x")
    om = np.geomspace(1e-2, 1e4, 4000)
    t_dm = median_wall(lambda: control.disk_margins(loop(grid()[0]).W, om), 3)
    print(f"python-control disk_margins, one loop, 4000-point grid:         {t_dm * 1e3:7.1f} ms (median of 3)")


if __name__ == "__main__":
    main()
