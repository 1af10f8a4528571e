"""The toolkit's caches: one decorator, keyed by value, bounded (least recently used dropped), cleared in one call.

:func:`cached` replaces :func:`functools.cache` and :func:`functools.lru_cache` everywhere in the package: its key is
the *value* of the arguments (:func:`value_key`: a frozen dataclass compared by identity, such as a
:class:`~eadrc.design.Design`, by its fields; a numpy array by its dtype, shape and bytes), every cache has a
``maxsize``, and every cache is registered, so that :func:`clear_caches` empties them all. numpy arrays in a
cached result (alone, or in a tuple, list or dict) are made read-only, so that a caller that writes into one gets
an error instead of changing what the next caller receives.

``functools.cached_property`` on a frozen object is per object (dropped with it) and stays where it is.

This module imports only :mod:`eadrc.errors` of the package, and numpy only when an argument or a result is an array.

>>> from eadrc.caching import cached
>>> @cached(maxsize=2)
... def square(x):
...     return x * x
>>> square(3), square(3), square.cache_info().hits
(9, 9, 1)
"""

from __future__ import annotations

import dataclasses
import functools
import sys
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any, NamedTuple, TypeVar

from .errors import InputError

__all__ = ["cached", "value_key", "clear_caches", "registered", "CacheInfo"]

F = TypeVar("F", bound=Callable[..., Any])

_REGISTRY: list[Callable[..., Any]] = []
"""Every function decorated with :func:`cached`, in the order their modules were imported."""

_MISSING = object()


class CacheInfo(NamedTuple):
    """Hits, misses, the bound and the current number of entries of one cache."""

    hits: int
    misses: int
    maxsize: int
    currsize: int


def value_key(x: Any) -> Hashable:
    """A hashable key of ``x``'s value.

    A numpy array: its dtype, shape and bytes. A tuple, list or dict: the keys of its items. A dataclass that
    compares by identity (``eq=False``, such as :class:`~eadrc.design.Design`): its type and the keys of its fields.
    Anything else (numbers, strings, frozen dataclasses that compare by value, such as the plants): itself.
    """
    np = sys.modules.get("numpy")
    if np is not None and isinstance(x, np.ndarray):
        return ("ndarray", x.dtype.str, x.shape, x.tobytes())
    if isinstance(x, (tuple, list)):
        return (type(x).__name__, *(value_key(v) for v in x))
    if isinstance(x, dict):
        return ("dict", *sorted((k, value_key(v)) for k, v in x.items()))
    if dataclasses.is_dataclass(x) and not isinstance(x, type) and not type(x).__dataclass_params__.eq:
        return (type(x), *(value_key(getattr(x, f.name)) for f in dataclasses.fields(x)))
    return x


def _read_only(x: Any) -> Any:
    """``x`` with every numpy array in it (alone, or in a tuple, list or dict) made read-only, in place."""
    np = sys.modules.get("numpy")
    if np is None:
        return x
    if isinstance(x, np.ndarray):
        x.flags.writeable = False
    elif isinstance(x, (tuple, list)):
        for v in x:
            _read_only(v)
    elif isinstance(x, dict):
        for v in x.values():
            _read_only(v)
    return x


def cached(maxsize: int, *, key: Callable[..., Any] | None = None) -> Callable[[F], F]:
    """Decorator: keep up to ``maxsize`` results of the function, least recently used dropped first.

    Parameters
    ----------
    maxsize : int
        The bound (>= 1).
    key : callable, optional
        Maps the call's arguments to what identifies the result (default: all of them); :func:`value_key` is
        applied to what it returns.

    The decorated function has ``cache_clear()``, ``cache_info()`` (a :class:`CacheInfo`), ``lookup(*args,
    **kwargs)`` (the kept result, or None; the call is not made) and ``__wrapped__`` (the function itself).
    """
    if not isinstance(maxsize, int) or maxsize < 1:
        raise InputError(f"maxsize must be an integer >= 1, got {maxsize!r}")

    def decorate(fn: F) -> F:
        store: OrderedDict[Hashable, Any] = OrderedDict()
        lock = threading.RLock()
        counts = [0, 0]  # hits, misses

        def make_key(args: tuple, kwargs: dict) -> Hashable:
            raw = key(*args, **kwargs) if key is not None else (args, kwargs)
            return value_key(raw)

        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            k = make_key(args, kwargs)
            with lock:
                hit = store.get(k, _MISSING)
                if hit is not _MISSING:
                    store.move_to_end(k)
                    counts[0] += 1
                    return hit
                counts[1] += 1
            value = _read_only(fn(*args, **kwargs))
            with lock:
                store[k] = value
                store.move_to_end(k)
                while len(store) > maxsize:
                    store.popitem(last=False)
            return value

        def lookup(*args, **kwargs):
            with lock:
                return store.get(make_key(args, kwargs))

        def cache_clear() -> None:
            with lock:
                store.clear()
                counts[:] = [0, 0]

        def cache_info() -> CacheInfo:
            with lock:
                return CacheInfo(counts[0], counts[1], maxsize, len(store))

        wrapper.lookup = lookup  # type: ignore[attr-defined]
        wrapper.cache_clear = cache_clear  # type: ignore[attr-defined]
        wrapper.cache_info = cache_info  # type: ignore[attr-defined]
        _REGISTRY.append(wrapper)
        return wrapper  # type: ignore[return-value]

    return decorate


def registered() -> tuple[Callable[..., Any], ...]:
    """Every cache of the modules imported so far (the decorated functions)."""
    return tuple(_REGISTRY)


def clear_caches() -> None:
    """Empty every cache of the toolkit (the next call computes again: benchmarks of cold runs, or memory)."""
    for f in _REGISTRY:
        f.cache_clear()  # type: ignore[attr-defined]
