"""Processor-in-the-loop: the generated float controller cross-compiled for a Cortex-M4F and run on QEMU.

The harness is made for the ECP 205a only: its plant is the ECP 205a's linear model (:func:`plant_matrices`) and
its closed-loop reference the paper's 0.5 rad, 2.44 Hz sine; :func:`sources` and :func:`run_pil` refuse a design
for any other plant (:func:`require_ecp205a`). Any plant's C runs in closed loop with its own sampled model on the
host instead (``tests/test_codegen.py``).

The target is Arm's MPS2 AN386 image (Cortex-M4 with the single-precision FPU) as QEMU's ``mps2-an386``
machine emulates it. A small bare-metal harness (``codegen/pil/``: vector table and reset handler, a linker
script for the AN386 memory map, the harness main and the float closed-loop plant) is linked with newlib's
``rdimon`` semihosting library, so the target reads its input samples from and writes its commands to files of
the host (binary float32). The harness uses only the public generated API (``NAME_state``, ``NAME_init``,
``NAME_step``), through a generated two-line binding header.

Three explicit steps, as for any generated code: :func:`sources` (pure: every file text), :func:`build_target`
/ :func:`build_host` (the compilers), :func:`run_target` / :func:`run_host` (QEMU or the host executable). The
parsing and comparing in between is pure (:func:`pack`, :func:`unpack`, :func:`compare`, :func:`parse_size`,
:func:`parse_stack_usage`, :func:`count_step_instructions`, :func:`plant_loop_float32`); :func:`run_pil` runs
the whole check for one controller and returns a :class:`PilReport`.

QEMU counts instructions, not cycles: :func:`count_step_instructions` reads an instruction trace of QEMU
(``-singlestep -d exec,nochain``: one translation block per instruction, one log line per executed
instruction) and counts the executed instructions whose address lies in ``NAME_step``.

Examples
--------
>>> import numpy as np
>>> data = pack(MODE_OPEN, np.array([0.5, -0.25], dtype=np.float32))
>>> len(data)
20
>>> compare(np.array([1.0, 2.0], dtype=np.float32), np.array([1.0, 2.5])).n_exact
1
"""

from __future__ import annotations

import math
import re
import shutil
import struct
import subprocess
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..design import InputError
from ..design.discrete import DiscreteDesign, zoh
from ..design.plants.ecp205a import Plant
from ..errors import ToolFailed, ToolUnavailable
from .files import write
from .source import C_FLAGS, emit

__all__ = [
    "CPU_FLAGS", "QEMU_MACHINE", "MODE_OPEN", "MODE_LOOP", "Toolchain", "Agreement",
    "SectionSizes", "StepInstructions", "LoopResult", "PilReport", "harness_files", "binding_header",
    "plant_matrices", "plant_header", "controller_cflags", "sources", "pack", "unpack", "compare",
    "plant_loop_float32", "parse_size", "parse_stack_usage", "parse_symbol", "count_step_instructions",
    "static_instructions", "build_target", "build_host", "run_target", "run_host", "run_pil", "report_lines",
    "require_ecp205a",
]

CPU_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
"""Code generation flags of the Cortex-M4F build (Thumb-2, single-precision FPU, hard-float ABI)."""
OPT_FLAGS = ("-O2",)
"""Optimisation level of the target build (the fragment's own ``-O2`` too)."""
QEMU_MACHINE = ("-M", "mps2-an386", "-nographic", "-semihosting-config", "enable=on,target=native")
"""QEMU arguments: the AN386 board, no display, semihosting served by the host."""
HOST_FLAGS = ("-std=c99", "-O2", "-ffp-contract=off")
"""Host build of the same harness (the closed-loop reference on the host)."""
HARNESS_WARN = (*C_FLAGS.split(), "-Werror")
"""The harness is compiled with the warning flags of the generated code's tests."""
HARNESS_FILES = ("an386.ld", "startup.c", "harness.c", "plant.c", "plant.h")
"""The harness files shipped in ``codegen/pil/``."""
MODE_OPEN = 0
"""Input samples are errors e; the output is the command of each."""
MODE_LOOP = 1
"""Input samples are references r; the harness closes the loop around its float plant; output (e, u) pairs."""
MAGIC = 0x314C4950  # "PIL1"
_HEAD = struct.Struct("<3I")

#: executable -> Debian package that provides it
PACKAGES = {
    "arm-none-eabi-gcc": "gcc-arm-none-eabi",
    "arm-none-eabi-size": "binutils-arm-none-eabi",
    "arm-none-eabi-nm": "binutils-arm-none-eabi",
    "arm-none-eabi-objdump": "binutils-arm-none-eabi",
    "qemu-system-arm": "qemu-system-arm",
    "gcc": "gcc",
}


@dataclass(frozen=True)
class Toolchain:
    """Paths of the executables a PIL run needs (see :meth:`find`)."""

    cc: str
    size: str
    nm: str
    objdump: str
    qemu: str
    host_cc: str

    @classmethod
    def find(cls) -> Toolchain:
        """Look the tools up on ``PATH``.

        Raises
        ------
        ToolUnavailable
            When one is missing, naming the packages to install (newlib ships with ``gcc-arm-none-eabi`` as
            ``libnewlib-arm-none-eabi``).
        """
        found = {exe: shutil.which(exe) for exe in PACKAGES}
        missing = [exe for exe, path in found.items() if path is None]
        if missing:
            pkgs = sorted({PACKAGES[m] for m in missing} | ({"libnewlib-arm-none-eabi"}
                                                             if "arm-none-eabi-gcc" in missing else set()))
            raise ToolUnavailable(f"PIL needs {', '.join(missing)}: apt-get install {' '.join(pkgs)}")
        return cls(cc=found["arm-none-eabi-gcc"], size=found["arm-none-eabi-size"], nm=found["arm-none-eabi-nm"],
                   objdump=found["arm-none-eabi-objdump"], qemu=found["qemu-system-arm"], host_cc=found["gcc"])


@dataclass(frozen=True)
class Agreement:
    """Bit-level agreement of two float32 sequences.

    Attributes
    ----------
    n : int
        Number of samples compared.
    n_exact : int
        Samples whose float32 bit patterns are equal.
    first_mismatch : int or None
        Index of the first differing sample; None when all agree.
    max_abs_diff : float
        Largest absolute difference (0.0 when bit-exact).
    """

    n: int
    n_exact: int
    first_mismatch: int | None
    max_abs_diff: float

    @property
    def exact(self) -> bool:
        """True when every sample agrees bit for bit."""
        return self.n > 0 and self.n_exact == self.n


@dataclass(frozen=True)
class SectionSizes:
    """``arm-none-eabi-size`` (Berkeley format) of one object file, in bytes."""

    text: int
    data: int
    bss: int


@dataclass(frozen=True)
class StepInstructions:
    """Executed Thumb-2 instructions per call of ``NAME_step`` (QEMU counts instructions, not cycles).

    Attributes
    ----------
    calls : int
        Calls traced.
    mean, min, max : float, int, int
        Instructions executed inside the function per call (it is a leaf: no call leaves its range).
    static : int
        Instructions of the function in the disassembly (every branch of it once).
    """

    calls: int
    mean: float
    min: int
    max: int
    static: int


@dataclass(frozen=True)
class LoopResult:
    """The closed loop on the target against the same C on the host and against a float32 NumPy loop.

    Attributes
    ----------
    n : int
        Samples (1 kHz).
    rms_target, rms_host : float
        Steady-state RMS error [rad] over the second half, target and host build.
    host : Agreement
        Target against host, on the pairs (e, u) flattened.
    numpy : Agreement
        Target against the NumPy float32 recomputation (plant driven by the target's commands, controller
        reference fed the target's errors), on (e, u) flattened.
    """

    n: int
    rms_target: float
    rms_host: float
    host: Agreement
    numpy: Agreement


@dataclass(frozen=True)
class PilReport:
    """Everything one PIL run of one controller measured (see :func:`run_pil`)."""

    name: str
    commands: Agreement
    instructions: StepInstructions
    sizes: SectionSizes
    stack: int
    double_helpers: tuple[str, ...]
    loop: LoopResult | None


# -- pure: file texts ---------------------------------------------------------------------------------------
def harness_files() -> dict[str, str]:
    """The shipped harness sources ``{filename: text}`` (startup, linker script, main, plant)."""
    root = resources.files(__package__).joinpath("pil")
    return {f: root.joinpath(f).read_text(encoding="utf-8") for f in HARNESS_FILES}


def binding_header(name: str) -> str:
    """``pil_binding.h``: the harness's names for the public API of the generated controller ``name``."""
    return "\n".join([
        f"/* PIL binding of the generated controller {name} (generated by eadrc.codegen.pil). */",
        "#ifndef PIL_BINDING_H", "#define PIL_BINDING_H", f'#include "{name}.h"',
        f"typedef {name}_real pil_real;", f"typedef {name}_state pil_state;",
        f"#define pil_init {name}_init", f"#define pil_step {name}_step", "#endif", ""])


def plant_matrices(ts: float, plant: Plant | None = None) -> tuple[np.ndarray, np.ndarray]:
    """ZOH ``(Ad, bd)`` of the linear plant model (default the nominal ECP 205a) at sampling time ``ts``."""
    A, B, _ = (Plant() if plant is None else plant).matrices()
    return zoh(A, B[:, 0], ts)


def _f32_literal(v: float) -> str:
    x = np.float32(v)
    if x == 0:
        return "0.0f"
    text = f"{float(x):.9g}"
    if "." not in text and "e" not in text:
        text += ".0"
    return text + "f"


def plant_header(ad: np.ndarray, bd: np.ndarray) -> str:
    """``pil_plant_coeffs.h``: ``Ad`` and ``bd`` as float literals (9 digits: each gives back its float32)."""
    n = ad.shape[0]
    rows = ",\n".join("    {" + ", ".join(_f32_literal(v) for v in row) + "}" for row in ad)
    return "\n".join([
        "/* ZOH plant coefficients of the PIL closed loop (generated by eadrc.codegen.pil). */",
        "#ifndef PIL_PLANT_COEFFS_H", "#define PIL_PLANT_COEFFS_H", f"#define PIL_PLANT_N {n}",
        f"static const float pil_plant_ad[{n}][{n}] = {{", rows, "};",
        f"static const float pil_plant_bd[{n}] = {{" + ", ".join(_f32_literal(v) for v in bd) + "};",
        "#endif", ""])


def controller_cflags(files: Mapping[str, str], name: str) -> list[str]:
    """The ``NAME_CFLAGS`` of the generated Makefile fragment ``NAME.mk``."""
    m = re.search(rf"^{name.upper()}_CFLAGS \??= (.*)$", files[f"{name}.mk"], re.MULTILINE)
    if m is None:
        raise InputError(f"{name}.mk defines no {name.upper()}_CFLAGS")
    return m.group(1).split()


def require_ecp205a(dd: DiscreteDesign) -> None:
    """Raise :class:`InputError` unless ``dd`` is designed for the ECP 205a (its linear model, Appendix A): the
    harness's plant and reference are the ECP 205a's."""
    p = dd.design.plant
    if p.builtin_name != "ecp205a":
        raise InputError(f"the processor-in-the-loop harness closes the loop around the ECP 205a's model only; the "
                         f"design is for a {p.kind} plant that is not the ECP 205a")


def sources(dd: DiscreteDesign, name: str, ts_plant: float | None = None) -> dict[str, str]:
    """Every file of the PIL build of ``dd`` as float code: the generated controller, harness, binding, plant
    (the ECP 205a's: :func:`require_ecp205a`)."""
    require_ecp205a(dd)
    files = dict(emit(dd, name=name, precision="float"))
    files.update(harness_files())
    files["pil_binding.h"] = binding_header(name)
    files["pil_plant_coeffs.h"] = plant_header(*plant_matrices(dd.ts if ts_plant is None else ts_plant))
    return files


# -- pure: data in and out ----------------------------------------------------------------------------------
def pack(mode: int, samples: np.ndarray) -> bytes:
    """``pil.in`` for ``mode`` (:data:`MODE_OPEN` errors, :data:`MODE_LOOP` references), rounded to float32."""
    if mode not in (MODE_OPEN, MODE_LOOP):
        raise InputError(f"mode must be {MODE_OPEN} or {MODE_LOOP}, got {mode!r}")
    x = np.asarray(samples, dtype=np.float32).ravel()
    return _HEAD.pack(MAGIC, mode, x.size) + x.astype("<f4").tobytes()


def unpack(data: bytes) -> tuple[int, np.ndarray]:
    """``(mode, values)`` of ``pil.out``: float32 commands (open loop) or an ``(n, 2)`` array of (e, u)."""
    if len(data) < _HEAD.size:
        raise InputError(f"pil.out is {len(data)} bytes, shorter than its header")
    magic, mode, n = _HEAD.unpack_from(data)
    width = 1 if mode == MODE_OPEN else 2
    values = np.frombuffer(data, dtype="<f4", offset=_HEAD.size)
    if magic != MAGIC or mode not in (MODE_OPEN, MODE_LOOP) or values.size != n * width:
        raise InputError(f"pil.out malformed: magic {magic:#x}, mode {mode}, {values.size} values for n = {n}")
    return mode, (values if width == 1 else values.reshape(n, 2))


def compare(target: np.ndarray, reference: np.ndarray) -> Agreement:
    """Bit-level comparison of ``target`` with ``reference`` rounded to float32 (NaNs equal when their bits are)."""
    a = np.asarray(target, dtype=np.float32).ravel()
    b = np.asarray(reference, dtype=np.float64).astype(np.float32).ravel()
    if a.size != b.size:
        return Agreement(max(a.size, b.size), 0, 0, math.inf)
    same = a.view(np.uint32) == b.view(np.uint32)
    bad = np.flatnonzero(~same)
    diff = float(np.max(np.abs(a.astype(np.float64) - b.astype(np.float64)))) if a.size else 0.0
    return Agreement(int(a.size), int(np.count_nonzero(same)), int(bad[0]) if bad.size else None, diff)


def plant_loop_float32(ad: np.ndarray, bd: np.ndarray, r: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Errors ``e(k) = r(k) - θ1(k)`` of the harness's float plant driven by the commands ``u``, in float32.

    The same operations in the same order as ``plant.c`` (each row summed left to right, then ``+ bd·u``),
    on NumPy float32 scalars: with ``u`` the target's commands this reproduces the target's errors.
    """
    f32 = np.float32
    A = [[f32(v) for v in row] for row in np.asarray(ad)]
    b = [f32(v) for v in np.asarray(bd)]
    rr = np.asarray(r, dtype=np.float32)
    uu = np.asarray(u, dtype=np.float32)
    n = len(b)
    x = [f32(0.0)] * n
    es = np.empty(rr.size, dtype=np.float32)
    for k in range(rr.size):
        es[k] = rr[k] - x[0]
        uk = uu[k]
        xn = []
        for i in range(n):
            Ai = A[i]
            acc = Ai[0] * x[0]
            for j in range(1, n):
                acc = acc + Ai[j] * x[j]
            xn.append(acc + b[i] * uk)
        x = xn
    return es


# -- pure: tool output --------------------------------------------------------------------------------------
def parse_size(text: str) -> SectionSizes:
    """Section sizes from the Berkeley output of ``size`` for one file (``text data bss dec hex filename``)."""
    lines = [ln.split() for ln in text.strip().splitlines()]
    if len(lines) < 2 or lines[0][:3] != ["text", "data", "bss"]:
        raise InputError(f"unexpected size output: {text!r}")
    t, d, b = (int(v) for v in lines[1][:3])
    return SectionSizes(t, d, b)


def parse_stack_usage(text: str, function: str) -> int:
    """Stack bytes of ``function`` from a GCC ``-fstack-usage`` file (``file:line:col:function  bytes  kind``)."""
    for ln in text.splitlines():
        parts = ln.split("\t")
        if len(parts) >= 2 and parts[0].rsplit(":", 1)[-1] == function:
            return int(parts[1])
    raise InputError(f"no stack usage of {function} in {text!r}")


def parse_symbol(nm_text: str, symbol: str) -> tuple[int, int]:
    """``(address, size)`` of ``symbol`` from ``nm -S`` (the Thumb bit cleared)."""
    for ln in nm_text.splitlines():
        parts = ln.split()
        if len(parts) == 4 and parts[3] == symbol:
            return int(parts[0], 16) & ~1, int(parts[1], 16)
    raise InputError(f"symbol {symbol} not in the nm output")


_TRACE = re.compile(r"^Trace \d+: \S+ \[[0-9a-fA-F]+/([0-9a-fA-F]+)/[0-9a-fA-F]+/([0-9a-fA-F]+)\]", re.MULTILINE)
_CF_COUNT_MASK = 0x1FF  # QEMU's translation-block flags: the instruction budget of the block (1 when single-stepping)


def count_step_instructions(trace: str, address: int, size: int, static: int) -> StepInstructions:
    """Executed instructions per call of the function at ``[address, address + size)``.

    ``trace`` is QEMU's ``-singlestep -d exec,nochain`` log: one ``Trace`` line per executed translation block
    of one instruction (``[cs_base/pc/flags/cflags]``, the block's instruction budget in the low bits of
    ``cflags``). A call starts at each execution of ``address``.
    """
    counts: list[int] = []
    for m in _TRACE.finditer(trace):
        pc = int(m.group(1), 16)
        if not address <= pc < address + size:
            continue
        if int(m.group(2), 16) & _CF_COUNT_MASK != 1:
            raise InputError(f"the trace at {pc:#x} is not one instruction per block (run QEMU with -singlestep)")
        if pc == address:
            counts.append(0)
        if counts:
            counts[-1] += 1
    if not counts:
        raise InputError(f"the trace never executes the function at {address:#x}")
    return StepInstructions(len(counts), float(np.mean(counts)), min(counts), max(counts), static)


def static_instructions(objdump_text: str, function: str) -> int:
    """Instructions of ``function`` in an ``objdump -d`` listing (its literal pool, ``.word``, not counted)."""
    m = re.search(rf"^[0-9a-f]+ <{re.escape(function)}>:\n(.*?)(?:\n\n|\Z)", objdump_text, re.MULTILINE | re.DOTALL)
    if m is None:
        raise InputError(f"{function} not in the disassembly")
    n = 0
    for ln in m.group(1).splitlines():
        parts = ln.split("\t")
        if len(parts) >= 3 and parts[0].strip().endswith(":") and not parts[2].startswith("."):
            n += 1
    return n


# -- I/O: build and run -------------------------------------------------------------------------------------
def _run(cmd: list[str], cwd: Path, timeout: float, what: str) -> subprocess.CompletedProcess:
    res = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    if res.returncode != 0:
        raise ToolFailed(f"{what} failed (status {res.returncode}): {res.stderr.strip()[:2000]}")
    return res


def build_target(files: Mapping[str, str], out_dir: Path, name: str, tools: Toolchain) -> Path:
    """Write ``files`` into ``out_dir`` and cross-compile the harness ELF ``NAME.elf`` for the Cortex-M4F.

    The controller is compiled with its fragment's ``NAME_CFLAGS`` plus :data:`CPU_FLAGS`, ``-O2`` and
    ``-fstack-usage`` (``NAME.su``) into ``NAME.o``; the harness with the same code-generation flags; the link
    uses newlib's semihosting library (``--specs=rdimon.specs``) and ``an386.ld``.
    """
    out = Path(out_dir)
    write(files, out)
    cpu = [*CPU_FLAGS, *OPT_FLAGS]
    ctl = [*controller_cflags(files, name), *cpu]
    _run([tools.cc, *ctl, "-fstack-usage", "-c", "-o", f"{name}.o", f"{name}.c"], out, 120, f"compiling {name}.c")
    objs = [f"{name}.o"]
    for src in ("startup.c", "harness.c", "plant.c"):
        obj = src.replace(".c", ".o")
        _run([tools.cc, *HARNESS_WARN, "-ffp-contract=off", *cpu, "-c", "-o", obj, src], out, 120,
             f"compiling {src}")
        objs.append(obj)
    elf = f"{name}.elf"
    _run([tools.cc, *cpu, "--specs=rdimon.specs", "-nostartfiles", "-T", "an386.ld", "-o", elf, *objs],
         out, 120, f"linking {elf}")
    return out / elf


def build_host(files: Mapping[str, str], out_dir: Path, name: str, tools: Toolchain) -> Path:
    """The same controller, harness main and plant compiled for the host (``gcc`` :data:`HOST_FLAGS`)."""
    out = Path(out_dir)
    write(files, out)
    exe = f"{name}_host"
    _run([tools.host_cc, *controller_cflags(files, name), *HOST_FLAGS, "-o", exe, "harness.c", "plant.c",
          f"{name}.c"], out, 120, f"host build of {name}")
    return out / exe


def run_target(elf: Path, data: bytes, tools: Toolchain, timeout: float = 60.0,
               trace: bool = False) -> tuple[bytes, str]:
    """Run ``elf`` on QEMU's mps2-an386 with ``data`` as ``pil.in`` (in the ELF's directory).

    Returns ``pil.out`` and, with ``trace``, QEMU's per-instruction log (``-icount shift=0 -singlestep
    -d exec,nochain``); raises :class:`~eadrc.errors.ToolFailed` on a non-zero exit status or a timeout.
    """
    cwd = Path(elf).parent
    (cwd / "pil.in").write_bytes(data)
    (cwd / "pil.out").unlink(missing_ok=True)
    cmd = [tools.qemu, *QEMU_MACHINE, "-kernel", Path(elf).name]
    log = cwd / "qemu_trace.log"
    if trace:
        cmd += ["-icount", "shift=0", "-singlestep", "-d", "exec,nochain", "-D", log.name]
    try:
        _run(cmd, cwd, timeout, f"qemu {Path(elf).name}")
    except subprocess.TimeoutExpired as exc:
        raise ToolFailed(f"qemu {Path(elf).name} did not finish within {timeout} s") from exc
    return (cwd / "pil.out").read_bytes(), (log.read_text() if trace else "")


def run_host(exe: Path, data: bytes, timeout: float = 60.0) -> bytes:
    """Run the host build with ``data`` as ``pil.in``; returns ``pil.out``."""
    cwd = Path(exe).parent
    (cwd / "pil.in").write_bytes(data)
    _run([str(Path(exe).resolve())], cwd, timeout, Path(exe).name)
    return (cwd / "pil.out").read_bytes()


Reference = Callable[[DiscreteDesign, np.ndarray], np.ndarray]


def run_pil(dd: DiscreteDesign, name: str, errors: np.ndarray, reference: Reference, work_dir: Path,
            tools: Toolchain | None = None, loop_seconds: float | None = 40.0, trace_samples: int = 200,
            timeout: float = 60.0) -> PilReport:
    """The PIL check of one controller: open loop bit for bit, cost on the target, and the closed loop.

    Parameters
    ----------
    dd : DiscreteDesign
        The controller (emitted as float code).
    name : str
        C prefix of the generated files.
    errors : numpy.ndarray
        Open-loop input: the error sequence e [rad] (rounded to float32).
    reference : callable
        ``reference(dd, errors) -> commands``: the float32 evaluation of the same step program on the host.
    work_dir : pathlib.Path
        Build and run directory (written to).
    tools : Toolchain or None
        None looks the tools up (:meth:`Toolchain.find`).
    loop_seconds : float or None
        Duration of the closed loop, r = 0.5·sin(2π·2.44·t) at 1/``dd.ts``; None skips it.
    trace_samples : int
        Open-loop samples of the traced run that counts instructions per step.
    timeout : float
        Seconds per QEMU run.

    Returns
    -------
    PilReport
    """
    tools = Toolchain.find() if tools is None else tools
    work = Path(work_dir)
    files = sources(dd, name)
    elf = build_target(files, work, name, tools)
    e32 = np.asarray(errors, dtype=np.float32)
    _, u_target = unpack(run_target(elf, pack(MODE_OPEN, e32), tools, timeout)[0])
    commands = compare(u_target, reference(dd, e32))

    nm = _run([tools.nm, "-S", elf.name], work, 60, "nm").stdout
    address, size = parse_symbol(nm, f"{name}_step")
    listing = _run([tools.objdump, "-d", f"{name}.o"], work, 60, "objdump").stdout
    _, trace = run_target(elf, pack(MODE_OPEN, e32[:trace_samples]), tools, timeout, trace=True)
    insns = count_step_instructions(trace, address, size, static_instructions(listing, f"{name}_step"))
    sizes = parse_size(_run([tools.size, f"{name}.o"], work, 60, "size").stdout)
    stack = parse_stack_usage((work / f"{name}.su").read_text(), f"{name}_step")
    syms = _run([tools.nm, f"{name}.o"], work, 60, "nm").stdout
    helpers = tuple(sorted({m for m in re.findall(r"\b(__aeabi_d\w+)", syms)}))

    loop = None
    if loop_seconds is not None:
        n = int(round(loop_seconds / dd.ts))
        t = np.arange(n) * dd.ts
        r = (0.5 * np.sin(2 * np.pi * 2.44 * t)).astype(np.float32)
        data = pack(MODE_LOOP, r)
        _, eu_t = unpack(run_target(elf, data, tools, timeout)[0])
        _, eu_h = unpack(run_host(build_host(files, work, name, tools), data, timeout))
        ad, bd = plant_matrices(dd.ts)
        e_np = plant_loop_float32(ad, bd, r, eu_t[:, 1])
        u_np = reference(dd, eu_t[:, 0])
        tail = slice(n // 2, n)
        rms = lambda e: float(np.sqrt(np.mean(np.asarray(e[tail], dtype=np.float64) ** 2)))  # noqa: E731
        loop = LoopResult(n, rms(eu_t[:, 0]), rms(eu_h[:, 0]), compare(eu_t, eu_h),
                          compare(eu_t, np.column_stack([e_np, u_np])))
    return PilReport(name, commands, insns, sizes, stack, helpers, loop)


def report_lines(rep: PilReport) -> list[str]:
    """Human-readable lines of a :class:`PilReport`; the first is ``pil NAME: N/N commands bit-exact``."""
    c, i, s = rep.commands, rep.instructions, rep.sizes
    first = f"pil {rep.name}: {c.n_exact}/{c.n} commands bit-exact"
    if not c.exact:
        first += f" (first mismatch at sample {c.first_mismatch}, max |diff| {c.max_abs_diff:.3g} N m)"
    lines = [
        first,
        f"  cost {rep.name}_step: {i.mean:.1f} instructions per step (min {i.min}, max {i.max}, {i.calls} calls "
        f"traced; QEMU counts instructions, not cycles), {i.static} instructions in the function",
        f"  size {rep.name}.o: .text {s.text} B, .data {s.data} B, .bss {s.bss} B; stack {rep.stack} B "
        f"({rep.name}_step, -fstack-usage); double helpers: {', '.join(rep.double_helpers) or 'none'}",
    ]
    if rep.loop is not None:
        lp = rep.loop
        lines.append(
            f"  loop {lp.n / 1000:g} k samples: RMS e (second half) target {lp.rms_target:.6g} rad, host "
            f"{lp.rms_host:.6g} rad; target vs host {lp.host.n_exact}/{lp.host.n}, vs numpy float32 "
            f"{lp.numpy.n_exact}/{lp.numpy.n} values bit-exact")
    return lines
