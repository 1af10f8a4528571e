"""Benchmark of the command line's start-up: whole processes, as a user runs them.

Prints medians of repeated runs measured in this one run (the machines are shared: compare ratios, not seconds),
each also as a ratio to ``python -c "import numpy"`` measured alongside. Goals (2-core machine): ``--help`` and
``--version`` <= 0.3 s, ``eadrc margins`` (default design, continuous) <= 1.0 s.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from _timing import median_wall

REPEATS = 9
CASES = (
    ("eadrc --help", ["--help"], 0.3),
    ("eadrc --version", ["--version"], 0.3),
    ("eadrc margins", ["margins"], 1.0),
    ("eadrc margins --ts 0.001", ["margins", "--ts", "0.001"], None),
    ("eadrc derive", ["derive"], None),
)


def _run(cmd: list[str]) -> None:
    subprocess.run(cmd, check=True, capture_output=True)


def main() -> None:
    script = Path(sys.executable).with_name("eadrc")  # the console script a user runs
    exe = [str(script)] if script.exists() else [sys.executable, "-m", "eadrc.cli"]
    _run(exe + ["--version"])  # warm the file cache once
    base = median_wall(lambda: _run([sys.executable, "-c", "import numpy"]), REPEATS)
    label = 'python -c "import numpy"'
    print(f"{label:28s} {base:6.3f} s  1.00x numpy  (median of {REPEATS})")
    for name, argv, goal in CASES:
        t = median_wall(lambda argv=argv: _run(exe + argv), REPEATS)
        verdict = "" if goal is None else f"  goal <= {goal:g} s {'met' if t <= goal else 'NOT met'}"
        print(f"{name:28s} {t:6.3f} s {t / base:5.2f}x numpy  (median of {REPEATS}){verdict}")


if __name__ == "__main__":
    main()
