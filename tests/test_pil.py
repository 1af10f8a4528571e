"""Processor-in-the-loop: the generated float controllers on an emulated Cortex-M4F (QEMU mps2-an386), and
MISRA C:2012 (cppcheck) on the generated files.

Tests marked ``pil`` need ``arm-none-eabi-gcc`` + newlib, ``qemu-system-arm`` and ``cppcheck``: outside CI they
skip with the package to install, in CI (``CI=true``) they fail. The pure parsing tests run everywhere.
"""

from __future__ import annotations

import doctest
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from eadrc.analysis.time.experiments import run_experiment
from eadrc.codegen import emit, misra, pil, write
from eadrc.codegen.pil import MODE_LOOP, MODE_OPEN, Toolchain
from test_codegen import DESIGNS, UMAX, float32_trajectory

from eadrc import ToolUnavailable

EXP1_SECONDS = 10.0
LOOP_SECONDS = 40.0


def exp1_errors(observer: str) -> np.ndarray:
    """The error the controller saw (``e_meas``) in a 10 s Exp1 simulation with ``observer``: 10^4 samples."""
    return run_experiment("exp1", observer=observer, duration=EXP1_SECONDS).runs[0].result.e_meas


def _unavailable(message: str):
    if os.environ.get("CI") == "true":
        pytest.fail(message)
    pytest.skip(message)


def _tools() -> Toolchain:
    try:
        return Toolchain.find()
    except ToolUnavailable as exc:
        _unavailable(str(exc))


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """One PIL run per controller (open loop, cost, closed loop), shared by the tests below."""
    tools = _tools()
    out = {}
    for name in sorted(DESIGNS):
        dd = DESIGNS[name]()
        errors = exp1_errors(name)
        work = tmp_path_factory.mktemp(f"pil_{name}")
        out[name] = (pil.run_pil(dd, name, errors, float32_trajectory, work, tools, loop_seconds=LOOP_SECONDS),
                     errors)
    return out


# -- on the target -------------------------------------------------------------------------------------------
@pytest.mark.pil
@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_target_commands_are_the_float32_program_bit_for_bit(reports, name):
    rep, errors = reports[name]
    assert rep.commands.n == len(errors) == 10_000
    assert rep.commands.exact, pil.report_lines(rep)[0]
    assert pil.report_lines(rep)[0] == f"pil {name}: 10000/10000 commands bit-exact"


@pytest.mark.pil
@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_target_cost_sizes_and_stack(reports, name):
    rep, _ = reports[name]
    ins, sz = rep.instructions, rep.sizes
    assert ins.calls == 200
    # the straight-line step of a 4- or 5-state observer: tens to a few hundred instructions, each call alike
    assert 40 <= ins.min <= ins.mean <= ins.max <= 400
    assert ins.max - ins.min <= 0.25 * ins.mean
    assert ins.min < ins.static  # not every branch of the function runs in one call
    assert 100 <= sz.text <= 4096 and sz.data == 0 and sz.bss == 0  # no globals: the state is the caller's
    assert 0 <= rep.stack <= 64
    assert rep.double_helpers == ()  # the float build stays in single precision


@pytest.mark.pil
@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_closed_loop_on_target_equals_host_and_numpy(reports, name):
    lp = reports[name][0].loop
    assert lp.n == int(LOOP_SECONDS * 1000)
    assert lp.host.exact and lp.numpy.exact
    assert lp.host.n == 2 * lp.n
    assert lp.rms_target == lp.rms_host
    if name == "reso":
        # resonant internal model: the 2.44 Hz error is removed down to the float32 rounding floor of θ1
        # (the double loop of the same plant and controller gives 2.9e-9 rad over the same window)
        assert 1e-9 < lp.rms_target < 1e-6
    else:
        # GPIO has no resonant model: the residual of the double loop, 6.4458e-3 rad, to float32 accuracy
        assert abs(lp.rms_target - 6.4458e-3) <= 1e-3 * 6.4458e-3


@pytest.mark.pil
def test_target_follows_the_double_simulation_of_exp1(reports):
    """The float commands (= the target's, bit for bit) against the double commands of the Exp1 run that made
    the errors: close at first, then drifting apart slowly, because the recorded errors are replayed open loop
    and the controller's integrating and resonant modes (poles on the unit circle) keep the float32 rounding
    (measured: 3e-5 N m after 1 s, 1.3e-2 N m for GPIO and 5.6e-4 N m for RESO after 10 s)."""
    for name in sorted(DESIGNS):
        rep, errors = reports[name]
        u_sim = run_experiment("exp1", observer=name, duration=EXP1_SECONDS).runs[0].result.u
        diff = np.abs(float32_trajectory(DESIGNS[name](), errors) - u_sim)
        assert np.max(diff[:1000]) <= 1e-4 * UMAX
        assert np.max(diff) <= 1e-2 * UMAX


# -- MISRA C:2012 ------------------------------------------------------------------------------------------
def _cppcheck_findings(tmp: Path) -> tuple[set[str], str]:
    exe = shutil.which("cppcheck")
    if exe is None:
        _unavailable("MISRA check needs cppcheck: apt-get install cppcheck")
    findings, text = set(), ""
    for name in sorted(DESIGNS):
        for precision in ("float", "double"):
            d = tmp / f"{name}_{precision}"
            files = emit(DESIGNS[name](), name=name, precision=precision)
            write({k: v for k, v in files.items() if k in (f"{name}.c", f"{name}.h")}, d)
            res = subprocess.run([exe, *misra.CPPCHECK_ARGS, f"{name}.c", f"{name}.h"], cwd=d,
                                 capture_output=True, text=True, timeout=300)
            assert res.returncode == 0, res.stderr
            findings |= misra.parse_findings(res.stderr)
            text += res.stderr
    return findings, text


@pytest.mark.pil
def test_misra_findings_are_the_listed_deviations(tmp_path):
    findings, text = _cppcheck_findings(tmp_path)
    assert "misra" in " ".join(misra.CPPCHECK_ARGS)
    listed = {d.rule for d in misra.DEVIATIONS}
    assert findings <= listed, f"unlisted MISRA findings {sorted(findings - listed)}:\n{text}"
    assert listed <= findings, f"listed deviations that no longer occur: {sorted(listed - findings)}"


@pytest.mark.pil
def test_misra_findings_of_a_fourth_order_plant_are_listed(tmp_path):
    """The 7-state controller of the buck-fed DC motor (n = 4) deviates from no other rule than the default's."""
    import math

    from eadrc.design import as_design

    from eadrc.plants import load_plant

    exe = shutil.which("cppcheck")
    if exe is None:
        _unavailable("MISRA check needs cppcheck: apt-get install cppcheck")
    dd = as_design("reso", wc=100.0, wo=20000.0, wr=(2 * math.pi,), plant=load_plant("buck-dc-motor")).discretize(5e-5)
    listed = {d.rule for d in misra.DEVIATIONS}
    for precision in ("float", "double"):
        files = emit(dd, name="buck", precision=precision)
        d = tmp_path / precision
        write({k: v for k, v in files.items() if k in ("buck.c", "buck.h")}, d)
        res = subprocess.run([exe, *misra.CPPCHECK_ARGS, "buck.c", "buck.h"], cwd=d, capture_output=True, text=True,
                             timeout=300)
        assert res.returncode == 0, res.stderr
        assert misra.parse_findings(res.stderr) <= listed, res.stderr


def test_misra_header_lines_name_every_deviation():
    lines = misra.header_lines()
    assert lines[0].startswith("MISRA C:2012")
    for d in misra.DEVIATIONS:
        assert any(ln.startswith(f"  Rule {d.rule} ({d.category}): ") for ln in lines), d.rule
    assert all(len(ln) <= 106 for ln in lines)


def test_misra_parse_findings():
    text = ("reso.c:12:5: style: misra violation (use --rule-texts=<file> to get proper output) "
            "[misra-c2012-15.5]\n    return s->u;\n    ^\nreso.h:3:1: style: ... [misra-c2012-2.5]\n"
            "nofile: information: other [missingInclude]\n")
    assert misra.parse_findings(text) == {"15.5", "2.5"}


# -- pure parts (no tools) -----------------------------------------------------------------------------------
def test_pack_unpack_roundtrip_and_malformed():
    x = np.array([0.1, -2.0, 3.5e-8], dtype=np.float32)
    data = pil.pack(MODE_LOOP, x)
    assert data[:4] == b"PIL1" and len(data) == 12 + 4 * 3
    # an open-loop answer is the header and one float per sample
    mode, u = pil.unpack(pil.pack(MODE_OPEN, x))
    assert mode == MODE_OPEN and u.dtype == np.float32
    np.testing.assert_array_equal(u, x)
    mode, pairs = pil.unpack(pil.pack(MODE_LOOP, np.arange(4.0)[:2]) + np.float32([7, 8]).tobytes())
    assert mode == MODE_LOOP and pairs.shape == (2, 2) and pairs[1, 1] == 8
    with pytest.raises(ValueError, match="malformed"):
        pil.unpack(pil.pack(MODE_OPEN, x)[:-4])  # the header promises 3 samples, 2 follow
    with pytest.raises(ValueError, match="mode must be"):
        pil.pack(3, x)


def test_compare_is_bitwise():
    a = np.array([1.0, -0.0, 0.5, 3e-41], dtype=np.float32)  # a subnormal too
    ok = pil.compare(a, a.astype(np.float64))
    assert ok.exact and ok.n == 4 and ok.first_mismatch is None and ok.max_abs_diff == 0.0
    one_ulp = a.copy()
    one_ulp[2] = np.nextafter(np.float32(0.5), np.float32(1.0))
    r = pil.compare(one_ulp, a)
    assert (r.n_exact, r.first_mismatch) == (3, 2) and not r.exact
    signed = pil.compare(np.float32([0.0]), np.float32([-0.0]))
    assert not signed.exact  # +0 and -0 differ in their bits
    assert not pil.compare(a[:2], a).exact


def test_tool_output_parsers():
    size = ("   text\t   data\t    bss\t    dec\t    hex\tfilename\n"
            "    948\t      0\t      0\t    948\t    3b4\treso.o\n")
    assert pil.parse_size(size) == pil.SectionSizes(948, 0, 0)
    su = "reso.c:10:6:reso_init\t0\tstatic\nreso.c:81:11:reso_step\t8\tstatic\n"
    assert pil.parse_stack_usage(su, "reso_step") == 8
    with pytest.raises(ValueError, match="no stack usage"):
        pil.parse_stack_usage(su, "gpio_step")
    nm = "00000164 00000290 T reso_step\n000003f4 0000004c T pil_reset_handler\n"
    assert pil.parse_symbol(nm, "reso_step") == (0x164, 0x290)
    listing = ("00000000 <reso_step>:\n   0:\tedd0 5a00 \tvldr\ts11, [r0]\n   4:\t2302      \tmovs\tr3, #2\n"
               "   6:\t4770      \tbx\tlr\n   8:\t3f0520b6 \t.word\t0x3f0520b6\n\n"
               "00000010 <x>:\n  10:\t4770 \tbx\tlr\n")
    assert pil.static_instructions(listing, "reso_step") == 3


def test_count_step_instructions_splits_calls_at_the_entry():
    def line(pc: int, cflags: int = 0xFF020201) -> str:
        return f"Trace 0: 0x7f00 [00800408/{pc:08x}/00000110/{cflags:08x}] f\n"

    step = [0x100, 0x104, 0x106, 0x10A]
    trace = "".join(line(pc) for pc in [0x20, *step, 0x30, 0x32, *step[:2], 0x10A, 0x40])
    got = pil.count_step_instructions(trace, 0x100, 0x20, static=9)
    assert (got.calls, got.min, got.max, got.mean, got.static) == (2, 3, 4, 3.5, 9)
    with pytest.raises(ValueError, match="one instruction per block"):
        pil.count_step_instructions(line(0x100, 0xFF020205), 0x100, 0x20, static=9)
    with pytest.raises(ValueError, match="never executes"):
        pil.count_step_instructions(line(0x20), 0x100, 0x20, static=9)


def test_plant_header_literals_give_back_the_float32_coefficients():
    ad, bd = pil.plant_matrices(1e-3)
    text = pil.plant_header(ad, bd)
    lits = [float(t[:-1]) for t in re.findall(r"-?\d[\d.e+-]*f", text)]
    want = np.concatenate([ad.ravel(), bd]).astype(np.float32)
    np.testing.assert_array_equal(np.float32(lits), want)
    assert "#define PIL_PLANT_N 6" in text


def test_plant_loop_float32_tracks_the_double_plant():
    """The float32 plant recursion of the harness against the same ZOH plant in double, open loop."""
    ad, bd = pil.plant_matrices(1e-3)
    n = 2000
    u = 0.05 * np.sin(2 * np.pi * 2.44 * np.arange(n) * 1e-3)
    r = np.zeros(n)
    e32 = pil.plant_loop_float32(ad, bd, r, u)
    x, e64 = np.zeros(6), np.empty(n)
    for k in range(n):
        e64[k] = -x[0]
        x = ad @ x + bd * u[k]
    assert np.max(np.abs(e64)) > 1e-2
    assert np.max(np.abs(e32 - e64)) <= 1e-4 * np.max(np.abs(e64))  # float32 coefficients, a rigid-body mode


@pytest.mark.parametrize("module", [pil, misra], ids=["pil", "misra"])
def test_docstring_examples(module):
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


def test_sources_bind_the_public_api_only():
    dd = DESIGNS["gpio"]()
    files = pil.sources(dd, "gpio")
    assert set(pil.HARNESS_FILES) <= set(files)
    assert {"gpio.c", "gpio.h", "pil_binding.h", "pil_plant_coeffs.h"} <= set(files)
    assert "typedef float gpio_real;" in files["gpio.h"]
    binding = files["pil_binding.h"]
    assert "#define pil_step gpio_step" in binding and "#define pil_init gpio_init" in binding
    for f in ("harness.c", "plant.c", "startup.c"):
        assert "gpio" not in files[f] and "s.x" not in files[f]
    assert "-ffp-contract=off" in pil.controller_cflags(files, "gpio")


def test_missing_tool_names_the_package(monkeypatch):
    real = shutil.which
    monkeypatch.setattr(shutil, "which", lambda exe: None if exe == "qemu-system-arm" else real(exe))
    if any(real(e) is None for e in pil.PACKAGES if e != "qemu-system-arm"):
        pytest.skip("another PIL tool is missing too")
    with pytest.raises(ToolUnavailable) as exc:
        Toolchain.find()
    assert str(exc.value) == "PIL needs qemu-system-arm: apt-get install qemu-system-arm"
