"""Cost of the generated controller step: instructions per step (callgrind, gcc -O2) against CasADi SX code
generation of the same discrete step, and the Cortex-M4F cross build (double helpers, .text/.bss sizes).

Instruction counts under callgrind are deterministic, so one run of 10^4 steps gives the per-step mean. Every
function is measured the same way: its own translation unit, ``gcc -O2 -std=c99``, constants baked in, one call
per sample from the same kind of loop, instructions counted inclusively from function entry (``--toggle-collect``;
the harness loop is not counted, CasADi's ``fmin``/``fmax`` calls into libm are). CasADi's function is built from
the same ``step_program`` (checks included) on CasADi symbols in the same precision (``casadi_real``); it computes
``[u; x_next; status]`` from ``[x; u_prev; e]``. Two columns:

* ``step``  -- the generated ``NAME_step`` (plausibility check of e, clamp, finiteness check of the new state,
  status, stores of state and last command);
* ``CasADi`` -- CasADi SX code generation of the same program (reads through ``arg``, writes through ``res``).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np
from eadrc.analysis.time.step_graph import CASADI_STEP_OPS
from eadrc.codegen import emit, write
from eadrc.codegen.pil import controller_cflags
from eadrc.design import Design, as_design, step_program

N_STEPS = 10_000
GOAL_INSTR, GOAL_RATIO = 105, 0.66
ARM_FLAGS = ["-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-mthumb", "-O2", "-std=c99"]

EADRC_MAIN = r"""
#include <stdio.h>
#include "NAME.h"
int main(void)
{
    static NAME_real e[NSTEPS];
    NAME_state s;
    NAME_real acc = 0;
    int k;
    for (k = 0; k < NSTEPS; ++k) {
        double v;
        if (scanf("%lf", &v) != 1) return 1;
        e[k] = (NAME_real)v;
    }
    NAME_init(&s);
    for (k = 0; k < NSTEPS; ++k) acc += NAME_step(&s, e[k]);
    printf("%.17g\n", (double)acc);
    return 0;
}
"""

CASADI_MAIN = r"""
#include <stdio.h>
#include "cas.h"
int main(void)
{
    static casadi_real e[NSTEPS];
    casadi_real x[NX + 1] = {0}, out[NX + 2], acc = 0;
    const casadi_real *arg[2];
    casadi_real *res[1];
    casadi_int iw[64];
    casadi_real w[256];
    int k, i;
    for (k = 0; k < NSTEPS; ++k) {
        double v;
        if (scanf("%lf", &v) != 1) return 1;
        e[k] = (casadi_real)v;
    }
    arg[0] = x;
    res[0] = out;
    for (k = 0; k < NSTEPS; ++k) {
        arg[1] = &e[k];
        cas(arg, res, iw, w, 0);
        for (i = 0; i < NX; ++i) x[i] = out[i + 1];
        x[NX] = out[0];
        acc += out[0];
    }
    printf("%.17g\n", (double)acc);
    return 0;
}
"""

def _run(cmd, **kw):
    res = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed:\n{res.stderr}")
    return res


def callgrind_per_step(exe: Path, func: str, inputs: str, tmp: Path) -> tuple[float, str]:
    """Instructions executed inside ``func`` (inclusive) per call, and what the program printed (its sum of u)."""
    res = _run(["valgrind", "--tool=callgrind", f"--toggle-collect={func}", f"--callgrind-out-file={tmp}/cg.out",
                str(exe)], input=inputs)
    m = re.search(r"Collected\s*:\s*(\d+)", res.stderr)
    if m is None:
        raise RuntimeError(f"no instruction count in callgrind output:\n{res.stderr}")
    return int(m.group(1)) / N_STEPS, res.stdout.strip()


def casadi_step_source(dd, precision: str, tmp: Path) -> Path:
    """CasADi SX function [x; u_prev], e -> [u; x_next; status] of the same step, generated as C (constants baked
    in)."""
    x = ca.SX.sym("x", dd.order + 1)
    e = ca.SX.sym("e")
    out = step_program(dd, [x[i] for i in range(dd.order)], x[dd.order], e, CASADI_STEP_OPS)
    f = ca.Function("cas", [x, e], [ca.vertcat(out.u, *out.x, out.status)])
    cg = ca.CodeGenerator("cas.c", {"with_header": True, "casadi_real": precision})
    cg.add(f)
    cg.generate(str(tmp) + "/")
    return tmp / "cas.c"


def main() -> int:
    for tool in ("gcc", "valgrind"):
        if shutil.which(tool) is None:
            print(f"SKIP: {tool} not found on PATH")
            return 0
    rng = np.random.default_rng(1)
    t = np.arange(N_STEPS) * 1e-3
    errs = 0.012 * np.sin(2 * np.pi * 2.44 * t) + 0.006 * rng.standard_normal(N_STEPS)
    inputs = "\n".join(repr(float(v)) for v in errs) + "\n"
    designs = {"reso": Design().discretize(1e-3, u_max=2.0),
               "gpio": as_design("gpio", wc=8, wo=150).discretize(1e-3, u_max=2.0)}
    print(f"instructions per step, gcc -O2 with the fragment's flags (NAME.mk), callgrind, {N_STEPS} steps "
          f"(goal <= {GOAL_INSTR} and <= {GOAL_RATIO}x CasADi)")
    print(f"{'design':8s} {'precision':9s} {'step':>6s} {'CasADi':>7s} {'step/CasADi':>12s}")
    ok = same_as_cas = True
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for key, dd in designs.items():
            for precision in ("double", "float"):
                csrc = casadi_step_source(dd, precision, tmp)
                cmain = tmp / "cas_main.c"
                cmain.write_text(CASADI_MAIN.replace("NSTEPS", str(N_STEPS)).replace("NX", str(dd.order)))
                cexe = tmp / "cas_main"
                _run(["gcc", "-O2", "-std=c99", "-o", str(cexe), str(cmain), str(csrc), "-lm"])  # fmin/fmax: libm
                n_cas, sum_cas = callgrind_per_step(cexe, "cas", inputs, tmp)
                name = f"{key}_{precision[0]}"
                files = emit(dd, name=name, precision=precision)
                write(files, tmp)
                main_c = tmp / f"{name}_main.c"
                main_c.write_text(EADRC_MAIN.replace("NSTEPS", str(N_STEPS)).replace("NAME", name))
                exe = tmp / f"{name}_main"
                # the generated code is built as its Makefile fragment says (-O2 and the fragment's flags)
                _run(["gcc", *controller_cflags(files, name), "-o", str(exe), str(main_c), str(tmp / f"{name}.c")])
                n, sum_step = callgrind_per_step(exe, f"{name}_step", inputs, tmp)
                same_as_cas &= sum_cas == sum_step
                ratio = n / n_cas
                ok &= n <= GOAL_INSTR and ratio <= GOAL_RATIO
                print(f"{key:8s} {precision:9s} {n:6.1f} {n_cas:7.1f} {ratio:12.2f}")
        print("sum of the 10^4 commands, step == CasADi: "
              + ("yes, bit for bit" if same_as_cas else "no (CasADi rounds differently)"))
        print()
        if shutil.which("arm-none-eabi-gcc") is None:
            print("SKIP Cortex-M4F: arm-none-eabi-gcc not found on PATH")
        else:
            print("Cortex-M4F (" + " ".join(ARM_FLAGS) + ")")
            print(f"{'design':8s} {'precision':9s} {'.text':>6s} {'.data':>6s} {'.bss':>5s}  double helpers")
            for key, dd in designs.items():
                for precision in ("float", "double"):
                    name = f"arm_{key}_{precision[0]}"
                    write(emit(dd, name=name, precision=precision), tmp)
                    obj = tmp / f"{name}.o"
                    _run(["arm-none-eabi-gcc", *ARM_FLAGS, "-Wall", "-Wextra", "-Wdouble-promotion", "-Werror",
                          "-c", "-o", str(obj), str(tmp / f"{name}.c")])
                    syms = _run(["arm-none-eabi-nm", str(obj)]).stdout
                    helpers = sorted(set(re.findall(r"__aeabi_d\w+", syms)))
                    size = _run(["arm-none-eabi-size", str(obj)]).stdout.splitlines()[1].split()
                    text, data, bss = (int(v) for v in size[:3])
                    if precision == "float":
                        ok &= not helpers
                    print(f"{key:8s} {precision:9s} {text:6d} {data:6d} {bss:5d}  "
                          f"{', '.join(helpers) if helpers else 'none'}")
    print()
    print("goals met" if ok else "GOALS NOT MET (see table)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
