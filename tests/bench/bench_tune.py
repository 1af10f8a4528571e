"""Benchmark: the tuning NLP (IPOPT, multi-start) against a 50×50 grid search over (ω_o, ω_r).

Both use the same constraints on the same frequency grid (the NLP's) and the same objective; the grid search
evaluates the compiled CasADi constraint and objective functions at every point. Printed: wall times (median
of repeats), objectives and their ratios, measured in this one run.
"""

import statistics
import time

from eadrc.analysis.tune import TuneSpec, grid_search, tune


def _median_time(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    spec = TuneSpec()  # default constraints, continuous loop, free wo, wr
    t_opt, res = _median_time(lambda: tune(spec, n_starts=4, verify_result=False), 3)
    t_grid, (d_grid, f_grid) = _median_time(lambda: grid_search(spec, n=50), 1)
    print(f"optimiser: {t_opt:.2f} s (median of 3), objective {res.objective:.6g}, wo={res.design.wo:.5g}, "
          f"wr={res.design.wr[0]:.5g}")
    if d_grid is None:
        print(f"grid 50x50: {t_grid:.2f} s, no feasible point")
        return
    print(f"grid 50x50: {t_grid:.2f} s, objective {f_grid:.6g}, wo={d_grid.wo:.5g}, wr={d_grid.wr[0]:.5g}")
    print(f"ratio objective optimiser/grid: {res.objective / f_grid:.4f} (goal <= 1)")
    print(f"ratio wall time grid/optimiser: {t_grid / t_opt:.1f}x (goal >= 10)")


if __name__ == "__main__":
    main()
