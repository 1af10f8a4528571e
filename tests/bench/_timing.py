"""Timing helper shared by the benchmark scripts (medians: the machines are shared and noisy)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Timing:
    """Median wall time and median CPU time of this process [s] over ``repeats`` calls.

    The CPU time does not count the waits when other processes share the cores.
    """

    wall: float
    cpu: float
    repeats: int


def timed(fn: Callable[[], object], repeats: int) -> Timing:
    """Call ``fn`` ``repeats`` times and return the medians."""
    wall, cpu = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return Timing(statistics.median(wall), statistics.median(cpu), repeats)


def median_wall(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time [s] of ``repeats`` calls of ``fn``."""
    return timed(fn, repeats).wall
