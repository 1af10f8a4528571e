"""The cache helper: value keys, bounded (least recently used dropped), one call clears every cache, read-only
arrays (a caller that writes into a cached result gets an error instead of changing the next caller's)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from eadrc.design import Design, Plant

import eadrc
from eadrc.caching import cached, registered, value_key


def test_value_key_compares_designs_and_arrays_by_value():
    d = Design()
    assert value_key(d) == value_key(Design()) == value_key(pickle.loads(pickle.dumps(d)))
    assert value_key(d) != value_key(Design(wo=151.0))
    a = np.arange(6.0)
    assert value_key(a) == value_key(a.copy()) == value_key(a[::1])
    assert value_key(a) != value_key(a.reshape(2, 3)) and value_key(a) != value_key(a.astype(np.float32))
    assert value_key({"b": 1, "a": a}) == value_key({"a": a.copy(), "b": 1})


def test_least_recently_used_is_dropped_at_the_bound():
    calls = []

    @cached(maxsize=2)
    def f(x):
        calls.append(x)
        return x

    f(1), f(2), f(1), f(3)  # 2 is the least recently used when 3 comes
    assert f.cache_info().currsize == 2 and f.lookup(2) is None and f.lookup(1) == 1
    f(2)
    assert calls == [1, 2, 3, 2]
    with pytest.raises(eadrc.InputError, match="maxsize"):
        cached(maxsize=0)


def test_one_call_clears_every_cache():
    from eadrc.analysis.tuning import loop
    from eadrc.design import controller, observer

    d = Design()
    controller.controller_tf_symbolic(d.observer)
    loop.plant_ss(d.plant)
    assert {controller.controller_tf_symbolic, observer._matrices, loop.plant_ss} <= set(registered())
    assert loop.plant_ss.cache_info().currsize >= 1
    eadrc.clear_caches()
    assert all(f.cache_info().currsize == 0 for f in registered())


def test_the_margin_grid_is_read_only_and_stays_as_computed():
    from eadrc.analysis.tuning import TuneSpec, loop
    from eadrc.analysis.tuning.resolve import resolve_spec

    d = Design()
    spec, plant = resolve_spec(TuneSpec(), d.plant, d), d.plant
    w = loop.margin_grid(spec, plant)
    before = w.copy()
    with pytest.raises(ValueError, match="read-only"):
        w[0] = -1.0
    again = loop.margin_grid(spec, plant)
    assert again is w and np.array_equal(again, before)
    eadrc.clear_caches()
    assert np.array_equal(loop.margin_grid(spec, plant), before)  # bit for bit the same when computed again


def test_plant_ss_keeps_a_bounded_number_of_monte_carlo_samples():
    from eadrc.analysis.tuning import loop

    eadrc.clear_caches()
    for k in range(100):
        loop.plant_ss(Plant(J1=0.0037 * (1 + k / 1000)))
    info = loop.plant_ss.cache_info()
    assert info.currsize == info.maxsize == 64 and info.misses == 100
