"""The tuner's verdicts are consistent: monotone in a bound, a reported best reachable value is reachable, and a
result is never presented as a plain success against a start design that is better or violates the spec."""

import json
import math
from pathlib import Path

import eadrc.analysis.tuning as T
import numpy as np
import pytest
from eadrc.analysis.tuning import infeasibility, solve
from eadrc.design import Design

from eadrc.cli import main
from eadrc.plants import plant_from_document

TWO_MASS = {"plant": {"kind": "chain", "inertias": [0.004, 0.002], "stiffness": [250.0], "damping": [0.0, 0.0],
                      "coupling_damping": [0.02], "sensor": 1, "input_limit": 10.0},
            "defaults": {"wc": 30.0, "wo": 200.0, "wr": [31.4]}}
"""A two-mass drive (load-to-motor inertia ratio 0.5, collocated sensor) whose start design (ωc 30, ωo 200,
ωr 31.4 rad/s) violates the default disk margin 0.45 on the sampled loop at 1 ms."""
TS = 1e-3
SENSE = {c.name: c.sense for c in T.CONSTRAINTS}

_RUNS: dict = {}


def _start() -> Design:
    p = plant_from_document(TWO_MASS, Path("."))
    return Design(plant=p, wc=30.0, wo=200.0, wr=(31.4,))


def _verdict(**bounds):
    """``(result, None)`` or ``(None, InfeasibleSpec)`` of the two-mass tuning with ``bounds``, once per session."""
    key = tuple(sorted(bounds.items()))
    if key not in _RUNS:
        try:
            _RUNS[key] = (T.tune(T.TuneSpec(ts=TS, **bounds), _start(), n_starts=2), None)
        except T.InfeasibleSpec as e:
            _RUNS[key] = (None, e)
    return _RUNS[key]


def _typed(e: T.InfeasibleSpec) -> float:
    """The best reachable value as the message prints it (what a user would type as the next bound)."""
    return float(str(e).split("best reachable ")[1].split()[0].rstrip(";,"))


def _check_sweep(field: str, name: str, bounds: list[float], fixed: dict) -> list[tuple]:
    """Tune at each bound (loosest first); feasibility never returns once lost; each reported best reachable
    value of ``name``, as printed and as stored, is met by a new tuning at that bound."""
    rows, lost = [], None
    for b in bounds:
        res, e = _verdict(**fixed, **{field: b})
        rows.append((b, res, e))
        if res is not None:
            assert lost is None, f"{field}={b} feasible after {field}={lost} was not"
            v = {c.name: c for c in res.constraints}[name]
            assert v.holds and all(c.holds for c in res.constraints)
        else:
            lost = b if lost is None else lost
    reported = [e for _, res, e in rows if e is not None and e.constraint == name]
    assert reported, f"no sweep point of {field} names {name}"
    for e in reported:
        text = infeasibility.reach_text(e.best, SENSE[e.constraint])
        assert e.design is not None and f"best reachable {text}" in str(e)
        # the reported design itself meets every other constraint and reaches the value, on the verification path
        got = {c.name: c for c in T.constraint_values(e.design, T.TuneSpec(ts=TS, **fixed, **{field: e.bound}))}
        assert got[name].value == pytest.approx(e.best, rel=1e-9)
        assert all(c.holds for n, c in got.items() if n != name)
        typed = _typed(e)
        assert (typed <= e.best) if SENSE[e.constraint] == "min" else (typed >= e.best)
        for ask in {typed, e.best}:
            res, again = _verdict(**fixed, **{field: ask})
            assert again is None, f"{field}={ask} (reported best reachable) is infeasible: {again}"
            assert {c.name: c for c in res.constraints}[name].holds
    return rows


@pytest.mark.slow
def test_disk_margin_sweep_is_monotone_and_a_reported_best_is_reachable():
    bounds = [0.2, 0.3, 0.45]  # loosest first; two infeasible points must report the same best value
    rows = _check_sweep("min_disk_margin", "disk_margin", bounds, {})
    verdicts = [res is not None for _, res, _ in rows]
    assert verdicts[0] and not verdicts[-1]  # the sweep crosses the verdict
    bests = {round(e.best, 12) for _, _, e in rows if e is not None and e.constraint == "disk_margin"}
    assert len(bests) == 1  # the same best reachable value whatever the disk-margin bound asked for


@pytest.mark.slow
def test_decay_sweep_is_monotone_and_a_reported_best_is_reachable():
    # the start design's decay is 7.07 1/s (the rule's default bound is half of it); with a disk margin the
    # drive can meet, the decay bound alone decides
    _check_sweep("min_decay", "decay", [7.0, 28.0], {"min_disk_margin": 0.2})


def test_reach_text_rounds_toward_the_side_that_meets_it():
    rt = infeasibility.reach_text
    assert rt(0.251786, "min") == "0.2517" and rt(0.251736, "min") == "0.2517"
    assert rt(50.00049, "max") == "50.01" and rt(51.0, "max") == "51" and rt(-4.16049, "max") == "-4.16"
    for v in (0.251786, 3.14159, 9.99996, 123456.7, 1e-9 * 7.77777):
        assert float(rt(v, "min")) <= v <= float(rt(v, "max"))
        assert abs(float(rt(v, "min")) - v) <= 1e-3 * abs(v)


# -- the start design against the result ------------------------------------------------------------------------
def test_a_start_that_violates_a_constraint_is_named_first_with_the_cost():
    d = Design()  # the paper's hand tuning: disk margin 0.4663 (continuous), objective 3 by definition
    res = T.tune(T.TuneSpec(min_disk_margin=0.5), d, n_starts=1)
    v = res.verdict
    dm = {c.name: c for c in res.baseline_constraints}["disk_margin"]
    assert not dm.holds and 0.44 < dm.value < 0.5
    assert [c.name for c in v.start_violations] == ["disk_margin"] and not v.start_meets and not v.start_kept
    assert v.start_objective == pytest.approx(res.baseline_objective, rel=1e-6)
    assert v.objective == res.objective and v.ratio == pytest.approx(res.objective / v.start_objective, rel=1e-12)
    s = v.sentence()
    assert s.startswith("the start design violates the spec (disk_margin ")
    assert f"{dm.value:.4g} < 0.5 (by {0.5 - dm.value:.4g})" in s
    assert (f"costs {v.ratio:.3g} times" in s) if v.ratio > 1 else ("lowers the objective" in s)
    assert all(c.holds for c in res.constraints)
    assert res.to_dict()["verdict"]["start_violations"] == ["disk_margin"]


def test_a_start_that_meets_every_constraint_is_never_bettered_by_a_worse_result(monkeypatch):
    # the main path is made to return a verified, feasible design that costs more than the start (a poor local
    # optimum): the result must be the start design itself, said so plainly
    d = Design()
    spec = T.TuneSpec(ts=1e-3)
    worse = Design(wo=150.0, wr=(17.0,))  # meets the ECP 205a's constraints at 1 ms; rejection objective 6.2
    x = [math.log(150.0), math.log(17.0)]
    assert all(c.holds for c in T.constraint_values(worse, spec))

    def rounds(prob_, w, *args, **kw):
        return solve._Best(x=np.array(x), f=99.0, least=None), w

    monkeypatch.setattr(solve, "_rounds", rounds)
    res = T.tune(spec, d, n_starts=1)
    assert res.design is d and res.verdict.start_kept and res.verdict.start_meets
    assert res.objective == pytest.approx(3.0, rel=1e-6) and res.objective <= 99.0
    assert res.verdict.sentence().startswith("the start design meets every constraint and no verified design")


def test_a_start_that_meets_every_constraint_is_improved_on_or_kept():
    res = T.tune(T.TuneSpec(ts=1e-3), Design(), n_starts=2)
    v = res.verdict
    assert v.start_meets and res.objective <= v.start_objective
    assert v.sentence().startswith("the start design meets every constraint")
    assert (res.design is res.baseline) == v.start_kept


def test_cli_report_starts_with_the_verdict(capsys):
    assert main(["tune", "--min-disk-margin", "0.5", "--starts", "1", "--no-simulate"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("the start design violates the spec (disk_margin ") and out[1].startswith("tuned:")
    assert main(["tune", "--min-disk-margin", "0.5", "--starts", "1", "--no-simulate", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["verdict"]["start_violations"] == ["disk_margin"] and doc["verdict"]["sentence"] == out[0]
    assert {"verdict.objective", "verdict.start_objective", "verdict.ratio"} <= set(doc["units"])
