"""Input validation shared by the design stage.

Every public constructor checks its arguments here so that bad input fails early with one line that names
the parameter and the allowed range. Nothing is clamped or guessed.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from ..errors import InputError

__all__ = ["InputError", "positive", "nonnegative", "finite", "integer_at_least", "distinct_positive", "choice",
           "instance_of", "not_text"]


def not_text(name: str, value: object, expected: str = "a number") -> object:
    """Return ``value`` unless it is a string (or bytes), which is refused where a number is ``expected``.

    The one rule of every TOML file and every library call: ``wc = "8"`` is text, not the number 8, and is not
    converted (the command line converts the text of its flags itself, before the value gets here).

    Examples
    --------
    >>> not_text("tune.ts", 1e-3)
    0.001
    >>> not_text("ts", "1e-3")
    Traceback (most recent call last):
    ...
    eadrc.errors.InputError: ts must be a number, got the string '1e-3' (write numbers without quotes)
    """
    if isinstance(value, (str, bytes)):
        raise InputError(f"{name} must be {expected}, got the string {value!r} (write numbers without quotes)")
    return value


def finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise :class:`InputError` if it is not a finite real number (a string is
    refused: :func:`not_text`)."""
    not_text(name, value, "a finite real number")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a finite real number, got {value!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{name} must be a finite real number, got {value!r}")
    return v


def positive(name: str, value: float) -> float:
    """Return ``value`` as float if it is finite and > 0."""
    v = finite(name, value)
    if v <= 0.0:
        raise InputError(f"{name} must be > 0, got {value!r}")
    return v


def nonnegative(name: str, value: float) -> float:
    """Return ``value`` as float if it is finite and >= 0."""
    v = finite(name, value)
    if v < 0.0:
        raise InputError(f"{name} must be >= 0, got {value!r}")
    return v


def integer_at_least(name: str, value: int, minimum: int) -> int:
    """Return ``value`` if it is an integer >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return value


def distinct_positive(name: str, values: Iterable[float]) -> tuple[float, ...]:
    """Return ``values`` as a tuple of floats, each finite and > 0, no two equal."""
    out = tuple(positive(f"{name}[{i}]", v) for i, v in enumerate(values))
    if len(set(out)) != len(out):
        raise InputError(f"{name} must not contain repeated values, got {list(out)!r}")
    return out


def choice(name: str, value: object, allowed: Iterable[object]) -> object:
    """Return ``value`` if it is one of ``allowed`` (strings, or any values shown with ``str``)."""
    allowed = tuple(allowed)
    if value not in allowed:
        raise InputError(f"{name} must be one of {', '.join(map(str, allowed))}, got {value!r}")
    return value


def instance_of(name: str, value: object, cls: type, what: str | None = None) -> object:
    """Return ``value`` if it is an instance of ``cls``; the message says ``what`` is expected (default the
    class name)."""
    if not isinstance(value, cls):
        raise InputError(f"{name} must be {what or 'a ' + cls.__name__}, got {type(value).__name__}")
    return value
