"""Processor-in-the-loop on an emulated Cortex-M4F (``make pil``): each generated float controller (RESO, GPIO;
Ts = 1 ms, limits ±2 N m) cross-compiled with ``-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2`` and
its fragment's flags, run on QEMU's mps2-an386 with the errors of a 10 s Exp1 simulation and compared with the
float32 evaluation of the same step program, bit for bit; then its cost on the target (instructions per step
as QEMU counts them, not cycles; section sizes; stack) and a 40 s closed loop on the target against the host.

Prints ``pil NAME: N/N commands bit-exact`` per controller (and the numbers); exits 1 on any mismatch. With
``--strict`` a missing tool is an error (one line naming the package), without it a skip (``make bench``).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests directory: the shared references

from eadrc.codegen import pil  # noqa: E402
from test_codegen import DESIGNS, float32_trajectory  # noqa: E402
from test_pil import LOOP_SECONDS, exp1_errors  # noqa: E402

import eadrc  # noqa: E402


def main(argv: list[str]) -> int:
    strict = "--strict" in argv
    try:
        tools = pil.Toolchain.find()
    except eadrc.ToolUnavailable as exc:
        print(f"pil: {exc}" if strict else f"pil: skipped ({exc})")
        return 1 if strict else 0
    ok = True
    with tempfile.TemporaryDirectory(prefix="eadrc_pil_") as tmp:
        for name in sorted(DESIGNS):
            t0 = time.perf_counter()
            rep = pil.run_pil(DESIGNS[name](), name, exp1_errors(name), float32_trajectory, Path(tmp) / name,
                              tools, loop_seconds=LOOP_SECONDS)
            lines = pil.report_lines(rep)
            lines.append(f"  wall time {time.perf_counter() - t0:.1f} s (Exp1 simulation, builds, 3 QEMU runs)")
            print("\n".join(lines), flush=True)
            ok = ok and rep.commands.exact and rep.loop is not None and rep.loop.host.exact and rep.loop.numpy.exact
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
