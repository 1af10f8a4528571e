"""Fuzz: 10^6 steps and resets of the generated C (ASan + UBSan) on random, huge, subnormal and non-finite samples.

Every command is finite and within the limits and (limited designs) every state finite, over all 10^6 records,
for the RESO with ±2 N m limits and without limits, double and float; on a deterministic
subset of >= 10^5 records (every reset, every state reset, a random rest) the C result equals the Python program
bit for bit, started from the C state before that record (double: Python floats; float: the float32 run).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from eadrc.codegen import C_FLAGS, emit, write
from eadrc.design import Design, step_program
from eadrc.design.program import (
    FLOAT_OPS,
    STATUS_IMPLAUSIBLE,
    STATUS_NONFINITE,
    STATUS_RESET,
    STATUS_SATURATED,
    reset_program,
)
from test_codegen import F32_OPS

GCC = shutil.which("gcc")
N_RECORDS = 1_000_000
N_CHECKED = 100_000
UMAX = 2.0
STEP, RESET, POKE = 0, 1, 2
CLASSES = ("normal", "near e_max", "huge", "+-REAL_MAX", "subnormal", "nan", "+-inf")

HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include "fz.h"
/* stdin: n, then n op bytes, n values a, n values b (fz_real); stdout per record: u, status, x (binary).
 * op 0: step(a); 1: reset(a, b); 2: poke x[(int)b] = a (to drive the state out of range). */
int main(void)
{
    fz_state s;
    long n, k;
    unsigned char *op;
    fz_real *a, *b;
    if (fread(&n, sizeof n, 1, stdin) != 1) return 2;
    op = malloc((size_t)n);
    a = malloc((size_t)n * sizeof *a);
    b = malloc((size_t)n * sizeof *b);
    if (!op || !a || !b) return 3;
    if (fread(op, 1, (size_t)n, stdin) != (size_t)n || fread(a, sizeof *a, (size_t)n, stdin) != (size_t)n
        || fread(b, sizeof *b, (size_t)n, stdin) != (size_t)n) return 4;
    fz_init(&s);
    for (k = 0; k < n; ++k) {
        if (op[k] == 0) {
            (void)fz_step(&s, a[k]);
        } else if (op[k] == 1) {
            (void)fz_reset(&s, a[k], b[k]);
        } else {
            s.x[(int)b[k]] = a[k];
        }
        fwrite(&s.u, sizeof s.u, 1, stdout);
        fwrite(&s.status, sizeof s.status, 1, stdout);
        fwrite(s.x, sizeof s.x[0], FZ_N_STATES, stdout);
    }
    free(op);
    free(a);
    free(b);
    return 0;
}
"""


def fuzz_inputs(dd, precision: str, n: int, seed: int):
    """Ops and values, and the class of each value; deterministic for a seed."""
    real = np.float32 if precision == "float" else np.float64
    info = np.finfo(real)
    rng = np.random.default_rng(seed)
    kind = rng.choice(len(CLASSES), size=(2, n), p=[0.55, 0.05, 0.12, 0.03, 0.1, 0.08, 0.07])
    sign = np.where(rng.random((2, n)) < 0.5, -1.0, 1.0)
    vals = np.empty((2, n), dtype=real)
    with np.errstate(over="ignore"):
        cand = [
            rng.normal(0.0, 0.02, (2, n)),
            dd.e_max * (1.0 + rng.uniform(-1e-6, 1e-6, (2, n))) * sign,
            sign * 10.0 ** rng.uniform(0.0, np.log10(float(info.max)), (2, n)),
            sign * float(info.max),
            sign * float(info.smallest_subnormal) * rng.integers(1, 2**20, (2, n)),
            np.full((2, n), np.nan),
            sign * np.inf,
        ]
        for c, values in enumerate(cand):
            vals[kind == c] = np.asarray(values, dtype=real)[kind == c]
    op = rng.choice(3, size=n, p=[0.985, 0.01, 0.005]).astype(np.uint8)
    # a poke writes a huge finite value into one state entry (the next step overflows: reset path)
    poke = op == POKE
    vals[0, poke] = (np.where(rng.random(poke.sum()) < 0.5, -1.0, 1.0) * float(info.max) / 4).astype(real)
    vals[1, poke] = rng.integers(0, dd.order, poke.sum()).astype(real)
    kind[0, poke] = CLASSES.index("huge")
    return op, vals[0], vals[1], kind


def run_c(tmp: Path, dd, precision: str, op, a, b):
    write(emit(dd, name="fz", precision=precision), tmp)
    (tmp / "fz_harness.c").write_text(HARNESS)
    exe = tmp / "fz_fuzz"
    flags = [*C_FLAGS.split(), "-Werror", "-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
    res = subprocess.run([GCC, *flags, "-o", str(exe), str(tmp / "fz_harness.c"), str(tmp / "fz.c")],
                         capture_output=True, text=True)
    assert res.returncode == 0 and res.stderr == "", res.stderr
    payload = np.int64(len(op)).tobytes() + op.tobytes() + a.tobytes() + b.tobytes()
    res = subprocess.run([str(exe)], input=payload, capture_output=True, timeout=300)
    assert res.returncode == 0 and res.stderr == b"", res.stderr.decode()
    real = a.dtype
    rec = np.dtype([("u", real), ("status", np.uint32), ("x", real, dd.order)])
    out = np.frombuffer(res.stdout, dtype=rec)
    assert out.size == len(op)
    return out


def python_record(dd, precision, x, u, op, a, b):
    """The Python program on one record from the state (x, u): (u, status, x)."""
    if precision == "float":
        f32 = np.float32
        x, u, a, b, ops = [f32(v) for v in x], f32(u), f32(a), f32(b), F32_OPS
    else:
        x, u, a, b, ops = [float(v) for v in x], float(u), float(a), float(b), FLOAT_OPS
    if op == RESET:
        *xn, un, st = reset_program(dd, a, b, ops)
        return un, st, xn
    out = step_program(dd, x, u, a, ops)
    return out.u, out.status, out.x


DESIGNS = {"limited": lambda: Design().discretize(1e-3, u_max=UMAX), "unlimited": lambda: Design().discretize(1e-3)}


@pytest.mark.skipif(GCC is None, reason="gcc not found on PATH (CI installs it): the fuzz test builds the C")
@pytest.mark.parametrize("limits", sorted(DESIGNS))
@pytest.mark.parametrize("precision", ["double", "float"])
def test_fuzz_c_survives_every_sample_and_equals_python(tmp_path, precision, limits):
    dd = DESIGNS[limits]()
    op, a, b, kind = fuzz_inputs(dd, precision, N_RECORDS, seed=20240 + (precision == "float"))
    out = run_c(tmp_path, dd, precision, op, a, b)
    u, status, x = out["u"].astype(float), out["status"], out["x"].astype(float)
    # every record: finite command within the limits, finite state, one status bit at most
    assert np.all(np.isfinite(u))
    if limits == "limited":
        assert np.all(np.isfinite(x))
    else:  # a held command so large that its bumpless state overflows (|u| > ~1e306): reset again, command held
        bad = np.flatnonzero(~np.all(np.isfinite(x), axis=1) & (op == STEP))
        assert np.all(status[bad] & (STATUS_RESET | STATUS_NONFINITE | STATUS_IMPLAUSIBLE)) and np.all(
            u[bad] == u[bad - 1])
    assert np.all((u >= dd.u_min) & (u <= dd.u_max))
    assert set(np.unique(status)) <= {0, STATUS_NONFINITE, STATUS_SATURATED, STATUS_IMPLAUSIBLE, STATUS_RESET}
    steps = op == STEP
    counts = {name: int(np.sum(status[steps] == bit)) for name, bit in
              (("nonfinite", STATUS_NONFINITE), ("implausible", STATUS_IMPLAUSIBLE), ("reset", STATUS_RESET),
               ("saturated", STATUS_SATURATED))}
    assert all(c > 100 for k, c in counts.items() if k != "saturated"), counts  # every path is exercised
    assert (counts["saturated"] > 100) if limits == "limited" else (counts["saturated"] == 0), counts
    # the held command: a rejected sample leaves command and state as they were
    prev = np.r_[False, steps[1:] & ((status[1:] & (STATUS_NONFINITE | STATUS_IMPLAUSIBLE)) != 0)]
    idx = np.flatnonzero(prev)
    assert np.array_equal(u[idx], u[idx - 1]) and np.array_equal(x[idx], x[idx - 1])
    # C == Python, bit for bit, from the C state before the record
    rng = np.random.default_rng(7)
    special = np.flatnonzero((op == RESET) | ((op == STEP) & (status == STATUS_RESET)))
    rest = np.setdiff1d(np.flatnonzero(op != POKE), special)
    chosen = np.union1d(special, rng.choice(rest, N_CHECKED - special.size, replace=False))
    assert chosen.size >= N_CHECKED
    x0 = np.zeros(dd.order)
    with np.errstate(all="ignore"):
        for k in chosen:
            xs, us = (x[k - 1], u[k - 1]) if k else (x0, 0.0)
            up, sp, xp = python_record(dd, precision, xs, us, op[k], a[k], b[k])
            assert (float(up), int(sp)) == (u[k], int(status[k])), (k, op[k], a[k], b[k])
            assert [float(v) for v in xp] == list(x[k]), (k, op[k], a[k], b[k])
    by_class = {name: int(np.sum(kind[0, steps] == c)) for c, name in enumerate(CLASSES)}
    print(f"\nfuzz {precision} {limits}: {N_RECORDS} records ({int(steps.sum())} steps, {int((op == RESET).sum())} "
          f"resets, {int((op == POKE).sum())} pokes); step inputs by class {by_class}; statuses {counts}; outputs "
          f"outside the limits or not finite: 0; C == Python bit for bit on {chosen.size} records")
