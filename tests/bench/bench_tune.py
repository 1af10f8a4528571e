"""Benchmark: the tuning NLP (IPOPT, multi-start) against a 50×50 grid search over (ω_o, ω_r).

Both use the same constraints on the same frequency grid (the NLP's) and the same objective; the grid search
evaluates the compiled CasADi constraint and objective functions at every point. Printed: wall times (median
of repeats), objectives and their ratios, measured in this one run.
"""

import time

import numpy as np
from _timing import timed
from eadrc.analysis.tuning import TuneSpec, constraint_values, grid_search, tune
from eadrc.design import Design


def _median_time(fn, repeats):
    """Median wall time of ``repeats`` calls and the last call's result."""
    out = []
    t = timed(lambda: out.append(fn()), repeats)
    return t.wall, out[-1]


def main() -> None:
    spec = TuneSpec()  # default constraints, continuous loop, free wo, wr
    t_opt, res = _median_time(lambda: tune(spec, n_starts=4, verify_result=False), 3)
    t_grid, grid = _median_time(lambda: grid_search(spec, n=50), 1)
    d_grid, f_grid = grid.design, grid.objective
    print(f"optimiser: {t_opt:.2f} s (median of 3), objective {res.objective:.6g}, wo={res.design.wo:.5g}, "
          f"wr={res.design.wr[0]:.5g}")
    if d_grid is None:
        print(f"grid 50x50: {t_grid:.2f} s, no feasible point")
        return
    print(f"grid 50x50: {t_grid:.2f} s, objective {f_grid:.6g}, wo={d_grid.wo:.5g}, wr={d_grid.wr[0]:.5g} "
          f"({grid.n_feasible} feasible points)")
    print(f"ratio objective optimiser/grid: {res.objective / f_grid:.4f} (goal <= 1)")
    print(f"ratio wall time grid/optimiser: {t_grid / t_opt:.1f}x (goal >= 10)")
    # a grid search that checks each point by the exact path (margin finder + state-space recheck), as one
    # would without the compiled NLP functions: timed on 20 points, the 2500-point cost extrapolated
    pts = [Design(wo=wo, wr=(wr,)) for wo, wr in zip(np.geomspace(40, 600, 20), np.geomspace(6, 35, 20),
                                                      strict=True)]
    t0 = time.perf_counter()
    for d in pts:
        constraint_values(d, spec)
    per = (time.perf_counter() - t0) / len(pts)
    print(f"exact-path check: {per * 1e3:.1f} ms per point (20 timed) -> 50x50 extrapolated {per * 2500:.0f} s, "
          f"{per * 2500 / t_opt:.0f}x the optimiser (extrapolated, not run)")


if __name__ == "__main__":
    main()
