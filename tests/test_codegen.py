"""Generated C against the Python reference step: bit-level agreement, sanitizers, bad samples, closed loop."""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
from pathlib import Path

import control
import numpy as np
import pytest
from eadrc.codegen import C_FLAGS, ConstantFormat, Tracer, emit, write
from eadrc.codegen.source import _WIDTH
from eadrc.design import Design, Plant, StepOps, as_design, initial_state, reset, step, step_program
from eadrc.design.program import FLOAT_OPS, STATUS_IMPLAUSIBLE, STATUS_NONFINITE, STATUS_SATURATED, reset_program

from eadrc.cli import codegen_command_line

GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="gcc not found on PATH (CI installs it)")
WARN = C_FLAGS.split() + ["-Werror"]
UMAX = 2.0
N_SAMPLES = 100_000

HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include "NAME.h"
/* prints, per input sample: command, status, predicted state; optional argv: reset e0 u0 (its status first) */
int main(int argc, char **argv)
{
    NAME_state s;
    double e;
    int i;
    NAME_init(&s);
    if (argc == 3) {
        const unsigned int st = NAME_reset(&s, (NAME_real)strtod(argv[1], NULL), (NAME_real)strtod(argv[2], NULL));
        printf("%.17g %u", (double)s.u, st);
        for (i = 0; i < NAME_N_STATES_M; ++i) {
            printf(" %.17g", (double)s.x[i]);
        }
        printf("\n");
    }
    while (scanf("%lf", &e) == 1) {
        const NAME_real u = NAME_step(&s, (NAME_real)e);
        printf("%.17g %u", (double)u, s.status);
        for (i = 0; i < NAME_N_STATES_M; ++i) {
            printf(" %.17g", (double)s.x[i]);
        }
        printf("\n");
    }
    return 0;
}
"""

DESIGNS = {
    "reso": lambda: Design().discretize(1e-3, u_max=UMAX),
    "gpio": lambda: as_design("gpio", wc=8, wo=150).discretize(1e-3, u_max=UMAX),
}


def error_sequence(n: int, seed: int = 5) -> np.ndarray:
    """Random plus a 2.44 Hz harmonic, sized so that the command saturates now and then."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    return 0.012 * np.sin(2 * np.pi * 2.44 * t) + 0.006 * rng.standard_normal(n)


def python_trajectory(dd, errors, state=None):
    st = initial_state(dd) if state is None else state
    u, status, x = [], [], []
    for e in errors:
        st = step(dd, st, float(e))
        u.append(st.u)
        status.append(st.status)
        x.append(st.x)
    return np.array(u), np.array(status), np.array(x)


def build(tmp: Path, dd, name: str, precision: str, flags=(), kind="harness") -> Path:
    files = emit(dd, name=name, precision=precision)
    write(files, tmp)
    src = HARNESS.replace("NAME_N_STATES_M", f"{name.upper()}_N_STATES").replace("NAME", name)
    (tmp / f"{name}_harness.c").write_text(src)
    exe = tmp / f"{name}_{kind}"
    cmd = [GCC, *WARN, "-O2", *flags, "-o", str(exe), str(tmp / f"{name}_harness.c"), str(tmp / f"{name}.c")]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stderr == "", res.stderr  # no warning either
    return exe


def run_c(exe: Path, errors, args=()):
    text = "\n".join(repr(float(e)) for e in errors) + "\n"
    res = subprocess.run([str(exe), *args], input=text, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    rows = np.array([[float(v) for v in ln.split()] for ln in res.stdout.splitlines()])
    return rows[:, 0], rows[:, 1].astype(int), rows[:, 2:], res.stderr


@pytest.fixture(scope="module")
def reference():
    """Python reference trajectories (10^5 samples) per design, computed once."""
    errors = error_sequence(N_SAMPLES)
    return {k: (f(), errors, python_trajectory(f(), errors)) for k, f in DESIGNS.items()} | {"errors": errors}


f32 = np.float32


def _sat32(_name, v, lo, hi):
    u = min(max(v, f32(lo)), f32(hi))
    return u, (STATUS_SATURATED if u != v else 0)


F32_OPS = StepOps(let=FLOAT_OPS.let, sat=_sat32, within=lambda v, b: -f32(b) <= v <= f32(b),
                  finite=lambda v: bool(np.isfinite(v)), branch=FLOAT_OPS.branch)
"""The step program's operations in float32 (NumPy scalars; Python-float coefficients are rounded to float32 like
the C ``f`` literals, NumPy 2 promotion rules)."""


def float32_trajectory(dd, errors):
    """The same step program evaluated in float32 arithmetic."""
    x, u = [f32(0.0)] * dd.order, f32(0.0)
    us = np.empty(len(errors))
    with np.errstate(all="ignore"):  # a rejected sample is computed too (then discarded)
        for k, e in enumerate(errors):
            out = step_program(dd, x, u, f32(e), F32_OPS)
            x, u = list(out.x), out.u
            us[k] = out.u
    return us


@needs_gcc
@pytest.mark.parametrize("observer", sorted(DESIGNS))
def test_c_double_matches_python_step(tmp_path, reference, observer):
    dd, errors, (u_py, st_py, x_py) = reference[observer]
    exe = build(tmp_path, dd, "ctl", "double")
    u_c, st_c, x_c, _ = run_c(exe, errors)
    assert len(u_c) == N_SAMPLES
    sat = np.mean(st_py == 2)
    assert 0.005 < sat < 0.5, f"the sequence should saturate sometimes, saturated fraction {sat}"
    assert np.max(np.abs(u_c - u_py)) <= 1e-12 * np.max(np.abs(u_py))
    scale = np.max(np.abs(x_py), axis=0)
    assert np.all(np.max(np.abs(x_c - x_py), axis=0) <= 1e-12 * scale)
    np.testing.assert_array_equal(st_c, st_py)


@needs_gcc
@pytest.mark.parametrize("observer", sorted(DESIGNS))
def test_c_float_is_the_step_program_in_float32(tmp_path, reference, observer):
    """Open loop in e the float build equals the float32 evaluation of the program bit for bit.

    (Against the double reference the open-loop difference grows slowly, because the controller has its
    internal-model poles on the unit circle; the 1e-4·umax agreement is checked in closed loop below.)
    """
    dd, errors, _ = reference[observer]
    exe = build(tmp_path, dd, "ctl", "float")
    u_c, _, _, _ = run_c(exe, errors)
    np.testing.assert_array_equal(u_c, float32_trajectory(dd, errors))


@needs_gcc
def test_sanitizers_report_nothing(tmp_path, reference):
    dd, errors, (u_py, _, _) = reference["reso"]
    errs = errors.copy()
    errs[1000:1003] = [math.nan, math.inf, -math.inf]
    exe = build(tmp_path, dd, "ctl", "double", flags=["-g", "-fsanitize=address,undefined",
                                                       "-fno-sanitize-recover=all"], kind="asan")
    u_c, _, _, stderr = run_c(exe, errs)
    assert stderr == ""
    assert len(u_c) == N_SAMPLES
    u_ref, _, _ = python_trajectory(dd, errs)
    assert np.max(np.abs(u_c - u_ref)) <= 1e-12 * np.max(np.abs(u_ref))


@needs_gcc
@pytest.mark.parametrize("precision", ["double", "float"])
def test_nonfinite_sample_holds_command_and_state(tmp_path, precision):
    dd = DESIGNS["reso"]()
    errs = list(error_sequence(40)) + [math.nan, math.inf, 0.01, -math.inf, math.nan] + list(error_sequence(20, 9))
    exe = build(tmp_path, dd, "ctl", precision)
    u_c, st_c, x_c, _ = run_c(exe, errs)
    u_py, st_py, x_py = python_trajectory(dd, errs)
    np.testing.assert_array_equal(st_c, st_py)
    for k in (40, 41, 43, 44):
        assert st_c[k] == 1
        assert u_c[k] == u_c[k - 1]
        np.testing.assert_array_equal(x_c[k], x_c[k - 1])
    assert st_c[42] != 1 and st_c[45] != 1
    tol = 1e-12 if precision == "double" else 1e-4
    assert np.max(np.abs(u_c - u_py)) <= tol * UMAX


@needs_gcc
@pytest.mark.parametrize("observer", sorted(DESIGNS))
def test_reset_is_bumpless_and_matches_python(tmp_path, observer):
    dd = DESIGNS[observer]()
    e0, u0 = 0.0123, 0.75
    exe = build(tmp_path, dd, "ctl", "double")
    errs = [e0] + list(error_sequence(30))
    u_c, st_c, x_c, _ = run_c(exe, errs, args=(repr(e0), repr(u0)))
    assert st_c[0] == 0 and u_c[0] == u0  # the reset row
    np.testing.assert_array_equal(x_c[0], reset(dd, e0, u0).x)
    u_c, x_c = u_c[1:], x_c[1:]
    u_py, _, x_py = python_trajectory(dd, errs, state=reset(dd, e0, u0))
    assert abs(u_c[0] - u0) <= 1e-12 * abs(u0)
    assert np.max(np.abs(u_c - u_py)) <= 1e-12 * UMAX
    np.testing.assert_allclose(x_c, x_py, rtol=1e-12, atol=1e-12 * np.max(np.abs(x_py)))


@needs_gcc
@pytest.mark.parametrize("precision, big", [("double", 1.7976931348623157e308), ("float", 3.4028234663852886e38)])
def test_extreme_samples(tmp_path, precision, big):
    """+-REAL_MAX and +-(e_max + 1 ulp) are implausible (held), +-e_max, the smallest subnormal and -0 are samples."""
    dd = DESIGNS["reso"]()
    exe = build(tmp_path, dd, "ctl", precision)
    tiny = 5e-324 if precision == "double" else 1e-45
    emax = dd.e_max if precision == "double" else float(f32(dd.e_max))
    above = math.nextafter(emax, math.inf) if precision == "double" else float(np.nextafter(f32(emax), f32(np.inf)))
    for last, held in ((big, True), (-big, True), (above, True), (-above, True), (emax, False), (-emax, False),
                       (tiny, False), (-0.0, False)):
        errs = list(error_sequence(10)) + [last]
        u_c, st_c, x_c, _ = run_c(exe, errs)
        assert (st_c[-1] == STATUS_IMPLAUSIBLE) == held, (last, st_c[-1])
        if held:
            assert u_c[-1] == u_c[-2] and np.array_equal(x_c[-1], x_c[-2])
        if precision == "double":
            u_py, st_py, x_py = python_trajectory(dd, errs)
            np.testing.assert_array_equal(u_c, u_py)
            np.testing.assert_array_equal(st_c, st_py)
            np.testing.assert_array_equal(x_c, x_py)


@needs_gcc
@pytest.mark.parametrize("precision", ["double", "float"])
def test_reset_checks_its_inputs_like_python(tmp_path, precision):
    """NAME_reset refuses NaN, +-inf and |e0| > e_max (zero state, its status), clamps u0 to the limits."""
    dd = DESIGNS["reso"]()
    exe = build(tmp_path, dd, "ctl", precision)
    cases = [(0.01, 0.5, 0), (0.01, 100.0, STATUS_SATURATED), (0.01, -100.0, STATUS_SATURATED),
             (math.nan, 0.0, STATUS_NONFINITE), (0.0, math.nan, STATUS_NONFINITE), (math.inf, 0.0, STATUS_NONFINITE),
             (0.0, -math.inf, STATUS_NONFINITE), (100.0, 0.0, STATUS_IMPLAUSIBLE), (-1e30, 1.0, STATUS_IMPLAUSIBLE)]
    for e0, u0, status in cases:
        rows_u, rows_st, rows_x, _ = run_c(exe, [e0 if math.isfinite(e0) and abs(e0) < 1 else 0.0],
                                           args=(repr(e0), repr(u0)))
        assert rows_st[0] == status, (e0, u0)
        want = reset(dd, e0, u0)
        assert want.status == status
        if precision == "double":
            assert rows_u[0] == want.u and list(rows_x[0]) == list(want.x)
        else:
            *x32, u32, st32 = reset_program(dd, f32(e0), f32(u0), F32_OPS)
            assert st32 == status and rows_u[0] == float(u32) and list(rows_x[0]) == [float(v) for v in x32]
        assert dd.u_min <= rows_u[0] <= dd.u_max
        if status & (STATUS_NONFINITE | STATUS_IMPLAUSIBLE):
            assert rows_u[0] == 0.0 and not np.any(rows_x[0])
        else:  # bumpless: the next step at e0 returns the (clamped) command
            assert rows_st[1] in (0, STATUS_SATURATED) and abs(rows_u[1] - min(max(u0, -UMAX), UMAX)) <= 1e-6


CLAMP = r"""
#include <stdio.h>
#define T_U_MIN (LO_VALUE)
#define T_U_MAX (HI_VALUE)
#define T_STATUS_SATURATED 2u
int main(void)
{
    double v;
    while (scanf("%lf", &v) == 1) {
        BODY
        printf("%.17g %u\n", u, u_status);
    }
    return 0;
}
"""


@needs_gcc
@pytest.mark.parametrize("lo, hi", [(-2.0, 2.0), (-math.inf, 2.0), (-0.5, math.inf)])
def test_clamp_branch_is_min_max_and_sets_status(tmp_path, lo, hi):
    """The printed clamp branch equals ``min(max(v, lo), hi)`` with ``status = (u != v)``, NaN and -0 included."""
    tr = Tracer("double", "double", "T")
    u, status = tr.sat("u", tr.ref("v"), lo, hi)
    assert (u.text, status.text) == ("u", "u_status")
    src = (CLAMP.replace("LO_VALUE", repr(lo) if math.isfinite(lo) else "-1e300")
           .replace("HI_VALUE", repr(hi) if math.isfinite(hi) else "1e300")
           .replace("BODY", "\n        ".join(tr.lines)))
    (tmp_path / "clamp.c").write_text(src)
    exe = tmp_path / "clamp"
    res = subprocess.run([GCC, *WARN, "-O2", "-o", str(exe), str(tmp_path / "clamp.c")], capture_output=True, text=True)
    assert res.returncode == 0 and res.stderr == "", res.stderr
    vs = [-3.0, -2.0000000000000004, -2.0, -1.0, -0.5000000000000001, -0.5, -0.0, 0.0, 1.9999999999999998, 2.0,
          2.0000000000000004, 3.0, 1e300, math.inf, -math.inf, math.nan]
    u_c, st_c, _, _ = run_c(exe, vs)
    u_py = np.array([min(max(v, lo), hi) for v in vs])
    st_py = np.array([2 if u != v else 0 for u, v in zip(u_py, vs, strict=True)])
    np.testing.assert_array_equal(u_c, u_py)
    np.testing.assert_array_equal(np.signbit(u_c), np.signbit(u_py))
    np.testing.assert_array_equal(st_c, st_py)


def test_emit_is_deterministic_and_structure_aware():
    dd = DESIGNS["reso"]()
    cmd = codegen_command_line(dd, "ctl", "double")
    a, b = emit(dd, name="ctl", command=cmd), emit(DESIGNS["reso"](), name="ctl", command=cmd)
    assert a == b
    src = a["ctl.c"]
    body = src[src.index("ctl_step(ctl_state"):]
    # one multiplication per coefficient that is neither 0 nor 1: known zeros skipped, loops unrolled
    code = [ln for ln in body.splitlines() if not ln.lstrip().startswith(("/*", "*"))]
    n_mul = sum(ln.count(" * ") for ln in code)
    dd_nnz = (np.count_nonzero(dd.Lc) + np.count_nonzero(dd.Kw) + 1
              + sum(int(np.count_nonzero((r != 0) & (r != 1))) for r in dd.Ad) + np.count_nonzero(dd.Bd))
    assert n_mul == dd_nnz + 1  # + k_x*e of the bumpless state on the reset path
    assert "malloc" not in src and "for (" not in body and "static" not in src
    assert "const ctl_real nu = e - s->x[0];" in src
    hdr = a["ctl.h"]
    for key in ("CTL_U_MIN ((ctl_real)-2.0)", "CTL_U_MAX ((ctl_real)2.0)", "CTL_TS ((ctl_real)0.001)",
                "CTL_E_MAX ((ctl_real)62.831853071795862)", "CTL_STATUS_IMPLAUSIBLE 4u", "CTL_STATUS_RESET 8u",
                "eadrc codegen --observer reso --wc 8.0 --wo 150.0", "precision      double", "b0 "):
        assert key in hdr
    f = emit(dd, name="ctl", precision="float")
    assert "typedef float ctl_real;" in f["ctl.h"]
    consts = [t for t in f["ctl.c"].replace("(", " ").replace(")", " ").replace(";", " ").split()
              if t[:1].isdigit()]
    assert consts and all(t.endswith("f") for t in consts if "." in t or "e" in t)
    # float constants round-trip: the 9-digit literal gives back the float32 value of the coefficient
    for c in (float(dd.Lc[4]), float(dd.Ad[0, 4]), float(dd.Kw[4])):
        lit = ConstantFormat("float")(c)
        assert lit in f["ctl.c"]
        assert np.float32(float(lit[:-1])) == np.float32(c)
        dlit = ConstantFormat("double")(c)
        assert dlit in a["ctl.c"] and float(dlit) == c


def test_emit_rejects_bad_input():
    dd = DESIGNS["reso"]()
    for bad in ("1ctl", "_", "__x", "_X", "_x", "int", "while", "a" * 49, "a-b", "", "ctl\n", 3):
        with pytest.raises(ValueError, match=r"^name must be a C identifier .* not a C99 keyword"):
            emit(dd, name=bad)
    with pytest.raises(ValueError, match="precision must be one of"):
        emit(dd, precision="half")
    with pytest.raises(ValueError, match="dd must be a DiscreteDesign"):
        emit(Design())


@needs_gcc
@pytest.mark.parametrize("name", ["x", "X", "a" * 48, "int_", "ctl_"])
def test_comment_text_is_escaped_and_edge_names_compile(tmp_path, name):
    """A regenerating command with ``*/``, ``/*``, a trigraph and a newline stays inside the header comment."""
    dd = DESIGNS["reso"]()
    out = "o*/x /* y ??/\nz"
    files = emit(dd, name=name, precision="float", command=codegen_command_line(dd, name, "float", out_dir=out))
    hdr = files[f"{name}.h"]
    comment = hdr[:hdr.index("\n */\n")]
    assert "*/" not in comment and "/*" not in comment[2:] and "??" not in comment
    assert r"'o*\/x /\* y ?\?/\nz'" in comment
    write(files, tmp_path)
    main = tmp_path / "main.c"
    main.write_text(f'#include "{name}.h"\nint main(void)\n{{\n    {name}_state s;\n    {name}_init(&s);\n'
                    f"    return {name}_step(&s, ({name}_real)0.01) > 1.0f\n"
                    f"        || {name}_reset(&s, 0.0f, 0.0f) != 0u;\n}}\n")
    res = subprocess.run([GCC, *WARN, "-Wcomment", "-Wtrigraphs", "-O2", "-o", str(tmp_path / "m"), str(main),
                          str(tmp_path / f"{name}.c")], capture_output=True, text=True)
    assert res.returncode == 0 and res.stderr == "", res.stderr
    assert subprocess.run([str(tmp_path / "m")]).returncode == 0


@needs_gcc
def test_unlimited_and_one_sided_limits_compile_and_match(tmp_path):
    errors = error_sequence(2000)
    for k, dd in enumerate([Design().discretize(1e-3), Design().discretize(1e-3, u_min=-0.5),
                            Design().discretize(1e-3, method="euler")]):
        exe = build(tmp_path, dd, f"c{k}", "double")
        u_c, st_c, _, _ = run_c(exe, errors)
        u_py, st_py, _ = python_trajectory(dd, errors)
        assert np.max(np.abs(u_c - u_py)) <= 1e-12 * np.max(np.abs(u_py))
        np.testing.assert_array_equal(st_c, st_py)


# -- closed loop ----------------------------------------------------------------------------------------------
def _shared_object(tmp: Path, dd, precision: str):
    name = "loop"
    write(emit(dd, name=name, precision=precision), tmp)
    so = tmp / f"{name}_{precision}.so"
    res = subprocess.run([GCC, *WARN, "-O2", "-fPIC", "-shared", "-o", str(so), str(tmp / f"{name}.c")],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    real = ctypes.c_float if precision == "float" else ctypes.c_double

    class State(ctypes.Structure):
        _fields_ = [("x", real * dd.order), ("u", real), ("status", ctypes.c_uint)]

    lib = ctypes.CDLL(str(so))
    lib.loop_step.restype = real
    lib.loop_step.argtypes = [ctypes.POINTER(State), real]
    lib.loop_init.argtypes = [ctypes.POINTER(State)]
    return lib, State


def closed_loop(controller, t_end: float = 20.0, ts: float = 1e-3):
    """Nominal plant, ZOH-discretised, with ``controller(e) -> u``; returns (t, e, u)."""
    sysd = control.c2d(Plant().state_space(output=1), ts, method="zoh")
    A, B, C = (np.asarray(m) for m in (sysd.A, sysd.B, sysd.C))
    B, C = B[:, 0], C[0]
    n = int(round(t_end / ts))
    t = np.arange(n) * ts
    r = 0.5 * np.sin(2 * np.pi * 2.44 * t)
    xp = np.zeros(A.shape[0])
    es, us = np.empty(n), np.empty(n)
    for k in range(n):
        e = r[k] - float(C @ xp)
        u = controller(e)
        es[k], us[k] = e, u
        xp = A @ xp + B * u
    return t, es, us


@needs_gcc
@pytest.mark.parametrize("observer", sorted(DESIGNS))
def test_closed_loop_c_tracks_like_python(tmp_path, observer):
    """10^5 samples (100 s) of r = 0.5 sin(2π·2.44 t) on the ZOH nominal plant: C double, C float, Python."""
    dd = DESIGNS[observer]()
    st = [initial_state(dd)]

    def py_ctrl(e):
        st[0] = step(dd, st[0], e)
        return st[0].u

    t, e_py, u_py = closed_loop(py_ctrl, t_end=100.0)
    tail = t >= t[-1] - 5.0
    rms = lambda e: float(np.sqrt(np.mean(e[tail] ** 2)))  # noqa: E731
    res = {}
    for precision in ("double", "float"):
        lib, State = _shared_object(tmp_path, dd, precision)
        s = State()
        lib.loop_init(ctypes.byref(s))
        res[precision] = closed_loop(lambda e, s=s, lib=lib: float(lib.loop_step(ctypes.byref(s), e)),
                                     t_end=100.0)[1:]
    (e_d, u_d), (e_f, u_f) = res["double"], res["float"]
    assert np.max(np.abs(u_d - u_py)) <= 1e-12 * np.max(np.abs(u_py))
    assert np.max(np.abs(u_f - u_py)) <= 1e-4 * UMAX
    if observer == "reso":
        # the resonant internal model removes the 2.44 Hz error; float leaves its rounding floor (~ulp of θ1)
        assert rms(e_py) < 1e-9 and rms(e_d) < 1e-9 and rms(e_f) < 1e-6, (rms(e_py), rms(e_f))
    else:
        # GPIO has no resonant model: a visible residual, the same for the C builds as for Python
        assert rms(e_py) > 1e-3
        assert abs(rms(e_d) - rms(e_py)) <= 1e-9 * rms(e_py)
        assert abs(rms(e_f) - rms(e_py)) <= 1e-4 * rms(e_py)


# -- closed loop with any plant ---------------------------------------------------------------------------------
def _tf3():
    from eadrc.design.plants import TfPlant

    return TfPlant(num=(2500.0,), den=(1.0, 50.0, 400.0, 0.0), input_limit=24.0, input_unit="V")


def _builtin(name):
    from eadrc.plants import load_plant

    return load_plant(name)


# plant, design (wc, wo, wr [rad/s]), ts [s], reference amplitude (output unit) and frequency [Hz], seconds
PLANT_LOOPS = {
    # two-mass drive: the observer above the 529 rad/s shaft mode (largest |z| = 0.99005)
    "two-mass": (lambda: _builtin("two-mass"), (10.0, 400.0, 4 * math.pi), 1e-3, 1.0, 2.0, 10.0),
    # buck-fed DC motor, 4th order (n = 4: 7 observer states), speed in rad/s, volts in (largest |z| = 0.99694)
    "buck-dc-motor": (lambda: _builtin("buck-dc-motor"), (100.0, 20000.0, 2 * math.pi), 5e-5, 10.0, 1.0, 2.0),
    # a third-order tf (n = 3: 6 observer states), relative degree 3 (largest |z| = 0.99641)
    "tf3": (_tf3, (5.0, 100.0, 10.0), 1e-3, 0.5, 10.0 / (2 * math.pi), 20.0),
}


def plant_closed_loop(plant, controller, ts: float, amp: float, hz: float, t_end: float):
    """The plant's linear model, ZOH-sampled by python-control, with ``controller(e) -> u`` and r = amp·sin(2π·hz·t);
    returns (t, e, u)."""
    sysd = control.c2d(plant.linear().state_space(), ts, method="zoh")
    A, B, C = (np.asarray(m) for m in (sysd.A, sysd.B, sysd.C))
    B, C = B[:, 0], C[0]
    n = int(round(t_end / ts))
    t = np.arange(n) * ts
    r = amp * np.sin(2 * np.pi * hz * t)
    xp = np.zeros(A.shape[0])
    es, us = np.empty(n), np.empty(n)
    for k in range(n):
        e = r[k] - float(C @ xp)
        u = controller(e)
        es[k], us[k] = e, u
        xp = A @ xp + B * u
    return t, es, us


@needs_gcc
@pytest.mark.parametrize("key", sorted(PLANT_LOOPS))
def test_closed_loop_c_equals_python_on_any_plant(tmp_path, key):
    """The double C of a design for another plant, in closed loop with that plant's sampled linear model: the
    commands equal the Python step's bit for bit, and the resonant model removes the reference's error."""
    make, (wc, wo, wr), ts, amp, hz, t_end = PLANT_LOOPS[key]
    plant = make()
    dd = as_design("reso", wc=wc, wo=wo, wr=(wr,), plant=plant).discretize(ts)
    assert dd.order == plant.relative_degree + 3 and dd.u_max == plant.input_limit == -dd.u_min
    assert dd.pole_radius < 0.998
    st = [initial_state(dd)]

    def py_ctrl(e):
        st[0] = step(dd, st[0], e)
        return st[0].u

    t, e_py, u_py = plant_closed_loop(plant, py_ctrl, ts, amp, hz, t_end)
    lib, State = _shared_object(tmp_path, dd, "double")
    s = State()
    lib.loop_init(ctypes.byref(s))
    _, e_c, u_c = plant_closed_loop(plant, lambda e: float(lib.loop_step(ctypes.byref(s), e)), ts, amp, hz, t_end)
    np.testing.assert_array_equal(u_c, u_py)
    np.testing.assert_array_equal(e_c, e_py)
    rms = lambda sel: float(np.sqrt(np.mean(e_c[sel] ** 2)))  # noqa: E731
    start, tail = t < 0.1 * t_end, t >= 0.8 * t_end
    assert s.status == 0 and np.max(np.abs(u_c[tail])) < plant.input_limit  # the tail is linear (no clamp)
    # a real transient first (the error is not trivially zero), then the error of the sine is gone
    assert rms(start) > 1e-3 * amp, rms(start)
    assert rms(tail) < 1e-7 * amp, rms(tail)


@needs_gcc
def test_float_build_of_a_higher_order_plant_follows_the_double_loop(tmp_path):
    """The float build of the 3rd-order design in the same loop: within 1e-4 of the limit of the double commands."""
    make, (wc, wo, wr), ts, amp, hz, _ = PLANT_LOOPS["tf3"]
    plant = make()
    dd = as_design("reso", wc=wc, wo=wo, wr=(wr,), plant=plant).discretize(ts)
    res = {}
    for precision in ("double", "float"):
        lib, State = _shared_object(tmp_path, dd, precision)
        s = State()
        lib.loop_init(ctypes.byref(s))
        res[precision] = plant_closed_loop(plant, lambda e, s=s, lib=lib: float(lib.loop_step(ctypes.byref(s), e)),
                                           ts, amp, hz, 5.0)
    diff = np.max(np.abs(res["float"][2] - res["double"][2]))
    assert 0.0 < diff <= 1e-4 * plant.input_limit, diff


def test_header_describes_the_plant_in_its_units():
    buck = _builtin("buck-dc-motor")
    make, (wc, wo, wr), ts, *_ = PLANT_LOOPS["buck-dc-motor"]
    files = emit(as_design("reso", wc=wc, wo=wo, wr=(wr,), plant=buck).discretize(ts), name="m")
    hdr = files["m.h"]
    assert "plant          tf: num = (19712774301000.0), den = (1.0, 5871.5922356, 141375306.41," in hdr
    assert "(descending powers of s), V to rad/s" in hdr and "input limit 32.0 V" in hdr
    assert "M_U_MIN ((m_real)-32.0) /* command limits [V] */" in hdr
    assert "/* plausibility bound of e [rad/s] */" in hdr and "[rad/s/(s^4 V)]" in hdr
    assert "e = r - y [rad/s] in, command u [V] out" in hdr and "#define M_N_STATES 7" in hdr
    assert "N m" not in hdr and "theta" not in hdr and "torque" not in hdr
    assert "loop           stable with the nominal linear plant (sampled loop, largest |z| = 0.99694" in hdr
    two = _builtin("two-mass")
    hdr = emit(as_design("reso", wc=10, wo=400, wr=(12.0,), plant=two).discretize(1e-3), name="m")["m.h"]
    assert ("plant          chain of 2 discs, disc 1 driven, sensor disc 1:\n *                J = (0.005, 0.005) kg "
            "m^2, kappa = (700.0,) N m/rad" not in hdr)  # a one-element tuple is printed without its comma
    assert "J = (0.005, 0.005) kg m^2, kappa = (700.0) N m/rad, c = (0.0, 0.0) N m s/rad" in hdr
    assert "coupling damping d = (0.01) N m s/rad" in hdr and "limits         [-14.0, 14.0] N m" in hdr
    assert "(ECP 205a" not in hdr
    assert "sensor disc 1 (ECP 205a, Appendix A)" in emit(DESIGNS["reso"](), name="m")["m.h"]
    head = files["m.h"][:files["m.h"].index(" * observer")]  # the plant's lines are wrapped
    assert all(len(ln) <= _WIDTH for ln in head.splitlines())


def test_pil_harness_refuses_another_plant():
    from eadrc.codegen import pil
    from eadrc.design import InputError

    dd = as_design("reso", wc=10, wo=400, wr=(12.0,), plant=_builtin("two-mass")).discretize(1e-3)
    with pytest.raises(InputError, match="ECP 205a's model only"):
        pil.sources(dd, "x")
    assert "pil_plant_coeffs.h" in pil.sources(as_design("reso", plant=_builtin("ecp205a")).discretize(1e-3), "x")
