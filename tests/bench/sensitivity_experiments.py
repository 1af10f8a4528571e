"""How far a 1e-15 relative perturbation of an input moves each Exp1–Exp4 metric over the 20 s runs.

The baseline test (``tests/test_experiments.py``) compares every metric with a stored run. The simulated loop is
nonlinear (Coulomb friction, saturation, encoder quantisation): two machines whose BLAS kernels round the design's
linear algebra differently in the last bit run two slightly different loops. What such a last-bit difference can
move a metric is measured here, by running each experiment with one input perturbed by 1e-15 relative (a few ulp):

* ``wo``: the observer bandwidth, by 1, 2, 3 and 4 times 1e-15 (every controller gain moves, as a different
  rounding of the design does);
* ``J1``: the driven disc's inertia (the plant and b0 move);
* ``J2``: the middle disc's inertia (the plant's matrices and its discretisation move);
* ``coulomb1``: the driven disc's Coulomb torque (the friction discontinuity itself).

Each is applied with both signs (14 perturbed runs of every run of the experiment). Printed per experiment and
metric: the largest relative change ``|perturbed - nominal| / |nominal|``. Two regimes show: while the sampled
angle stays on the same side of every encoder step, a metric moves by 1e-15 to 1e-8 relative; once one sample
lands on the other side of a step (2*pi/16000 rad), the run continues as another realisation of the quantisation
and the friction's stick-slip, and the noise metrics move by up to a few percent. The baseline test's tolerance
is a stated factor above these numbers, read from the file ``--store`` writes
(``tests/data/ecp205a_experiments_sensitivity.json``; see ``tests/test_experiments.py``)::

    .venv/bin/python tests/bench/sensitivity_experiments.py            # the table (~1 min on one core)
    .venv/bin/python tests/bench/sensitivity_experiments.py exp1 --json
    .venv/bin/python tests/bench/sensitivity_experiments.py --store    # write the data file
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from eadrc.analysis.time.experiments import run_experiment
from eadrc.analysis.time.physical import ECP205A_PHYSICAL

EPS = 1e-15
"""Relative size of the perturbation (on 0.0011 or 150 that is 5–9 ulp)."""

DATA = Path(__file__).resolve().parents[1] / "data" / "ecp205a_experiments_sensitivity.json"
ABOUT = ("Largest relative change of each Exp1-Exp4 metric (20 s, seed 0, every run of the experiment) when one "
         "input is perturbed by eps relative (the perturbations listed); written by "
         "tests/bench/sensitivity_experiments.py --store, read by tests/test_experiments.py for its tolerances.")


def perturbations(eps: float = EPS) -> dict[str, dict]:
    """The keyword arguments of :func:`run_experiment` of each perturbed run, by name."""
    p = ECP205A_PHYSICAL
    out = {}
    for sign, tag in ((1.0, "+"), (-1.0, "-")):
        f = 1.0 + sign * eps
        for k in (1, 2, 3, 4):
            out[f"wo{tag}{k}"] = {"wo": float(p.defaults.wo) * (1.0 + sign * k * eps)}
        out[f"J1{tag}"] = {"plant": p.with_parameters({"inertias[1]": p.inertias[0] * f})}
        out[f"J2{tag}"] = {"plant": p.with_parameters({"inertias[2]": p.inertias[1] * f})}
        out[f"coulomb1{tag}"] = {"plant": p.with_parameters({"coulomb[1]": p.coulomb[0] * f})}
    return out


def _metrics(res) -> dict[str, dict[str, float | None]]:
    return {r["label"]: r["metrics"] for r in res.to_dict()["runs"]}


def rel_change(a: float | None, b: float | None) -> float:
    """``|a - b| / |a|`` (0 when both are equal, inf when only ``a`` is 0 or one of them is None)."""
    if a is None or b is None:
        return 0.0 if a is b else math.inf
    if a == b:
        return 0.0
    return abs(a - b) / abs(a) if a != 0 else math.inf


def sensitivity(name: str, eps: float = EPS) -> dict[str, float]:
    """The largest relative change of each metric of experiment ``name`` over the perturbed runs."""
    nominal = _metrics(run_experiment(name))
    worst: dict[str, float] = {}
    for kwargs in perturbations(eps).values():
        for label, m in _metrics(run_experiment(name, **kwargs)).items():
            for key, v in m.items():
                worst[key] = max(worst.get(key, 0.0), rel_change(nominal[label][key], v))
    return worst


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("experiments", nargs="*", default=["exp1", "exp2", "exp3", "exp4"])
    ap.add_argument("--eps", type=float, default=EPS, help="relative perturbation (default 1e-15)")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    ap.add_argument("--store", action="store_true", help=f"write {DATA.name} (all four experiments)")
    a = ap.parse_args(argv)
    if a.store and (a.experiments != ["exp1", "exp2", "exp3", "exp4"] or a.eps != EPS):
        ap.error("--store measures all four experiments at the default --eps")
    out = {}
    for name in a.experiments:
        t0 = time.perf_counter()
        out[name] = sensitivity(name, a.eps)
        if not a.json:
            print(f"{name} ({time.perf_counter() - t0:.0f} s): relative change of each metric, worst over "
                  f"{len(perturbations())} perturbations of {a.eps:g} and every run")
            for key, v in sorted(out[name].items()):
                print(f"  {key:24s} {v:9.2e}")
            print(f"  {'worst':24s} {max(out[name].values()):9.2e}")
    doc = {"about": ABOUT, "eps": a.eps, "perturbations": list(perturbations(a.eps)), "relative_change": out}
    if a.json:
        print(json.dumps(doc, indent=1))
    if a.store:
        DATA.write_text(json.dumps(doc, indent=1, sort_keys=False) + "\n", encoding="utf-8")
        print(f"stored {DATA.relative_to(DATA.parents[2])}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
