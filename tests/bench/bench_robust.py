"""Benchmark of the Monte Carlo robustness run (``eadrc.analysis.robust``): sampled-loop margins of many perturbed
plants in process against a 2-worker local Dask cluster, and the cost of one sample against one ``margins`` call.

Prints figures measured in this one run (the machines are shared: compare ratios, not seconds). The long runs are
timed once each (one run of 4000 samples is itself the sum of 4000 sample costs); the single ``margins`` call is a
median of repeats. Goal: the 2-worker cluster at least 1.6x faster than in process on the 4000 samples, the
cluster's start-up reported separately (it is paid once per cluster, not per run). The samples' numbers are checked
bit for bit between the two runs.

``python tests/bench/bench_robust.py [SAMPLES]`` (default 4000).
"""

from __future__ import annotations

import json
import sys
import time

from _timing import median_wall

TABLE = {"seed": 1, "inertias[1]": {"relative": 0.25}, "inertias[2]": {"relative": 0.2},
         "inertias[3]": {"relative": 0.2}, "stiffness[1]": {"relative": 0.2}, "stiffness[2]": {"relative": 0.2}}
TS = 1e-3
GOAL = 1.6


def main(n: int = 4000) -> None:
    from distributed import LocalCluster
    from eadrc.analysis.frequency import margins
    from eadrc.analysis.robust import robust
    from eadrc.analysis.time.physical import ECP205A_PHYSICAL
    from eadrc.design import as_design
    from eadrc.design.uncertainty import Uncertainty

    d = as_design("reso", plant=ECP205A_PHYSICAL)
    unc = Uncertainty.from_table(TABLE, ECP205A_PHYSICAL)
    robust(d, unc, 20, ts=TS, spec=None)  # warm the per-process caches of this process
    plants = [unc.plant(i) for i in range(20)]
    t_one = median_wall(lambda: [margins(d.replace(plant=p), ts=TS) for p in plants], 5) / len(plants)

    t0 = time.perf_counter()
    local = robust(d, unc, n, ts=TS, spec=None, batch=50)
    t_local = time.perf_counter() - t0

    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1",
                           dashboard_address=None)
    t_start = time.perf_counter() - t0
    try:
        t0 = time.perf_counter()
        dist = robust(d, unc, n, ts=TS, spec=None, batch=50, scheduler=cluster.scheduler_address)
        t_dist = time.perf_counter() - t0
    finally:
        cluster.close()
    same = json.dumps(local.to_dict(max_samples=n)) == json.dumps(dist.to_dict(max_samples=n))

    speedup = t_local / t_dist
    print(f"{n} samples, sampled-loop margins (Ts = {TS:g} s), ECP 205a with 5 uncertain parameters, batch 50")
    print(f"  one margins call (median of 5 x 20 plants):   {t_one * 1e3:8.2f} ms")
    print(f"  in process (synchronous):                     {t_local:8.2f} s  = {t_local / n * 1e3:6.2f} ms/sample "
          f"({t_local / n / t_one:.2f}x one margins call)")
    print(f"  2-worker local cluster, start-up:             {t_start:8.2f} s  (separate, once per cluster)")
    print(f"  2-worker local cluster, run (connect + tasks): {t_dist:8.2f} s  = {t_dist / n * 1e3:6.2f} ms/sample "
          f"(of which connecting {dist.timings['startup_s']:.2f} s, "
          f"warming the workers {dist.timings['warmup_s']:.2f} s)")
    print(f"  speed-up cluster / in process: {speedup:.2f}x (goal >= {GOAL}x {'met' if speedup >= GOAL else 'NOT met'})"
          f"; with the start-up {t_local / (t_dist + t_start):.2f}x")
    print(f"  samples bit for bit equal: {same}; {100 * local.summary.fraction_stable:.1f} % stable, disk margin p5/"
          f"p50/p95 = {local.summary.percentiles['disk_margin'].p5:.4f}/"
          f"{local.summary.percentiles['disk_margin'].p50:.4f}/{local.summary.percentiles['disk_margin'].p95:.4f}")
    if not same:
        raise SystemExit("the cluster's numbers differ from the in-process run")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 4000)
