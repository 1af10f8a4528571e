"""Emit C99 source for one discrete controller: ``NAME.h``, ``NAME.c``, ``NAME_example.c``, ``NAME.mk``.

:func:`emit` is pure: the same discrete design gives byte-identical text on every call (no time stamps, no
paths). The step body is :func:`eadrc.design.program.step_program` traced by :class:`~eadrc.codegen.printer.Tracer`,
so the C controller is the analysed and simulated one, with its checks (a NaN, infinite or implausible
sample holds the command, a non-finite new state is reset bumplessly; the ``NAME_STATUS_*`` bits say which, see
:mod:`eadrc.design.program`); ``NAME_reset`` is :func:`eadrc.design.program.reset_program` traced the same way.

Examples
--------
>>> from eadrc.design import Design
>>> files = emit(Design().discretize(1e-3, u_max=2.0), name="ctl")
>>> sorted(files)
['ctl.c', 'ctl.h', 'ctl.mk', 'ctl_example.c']
>>> "ctl_step(ctl_state *s, ctl_real e)" in files["ctl.c"]
True
"""

from __future__ import annotations

import math
import re

from ..design import InputError, step_program
from ..design.discrete import DiscreteDesign
from ..design.program import (
    STATUS_IMPLAUSIBLE,
    STATUS_NONFINITE,
    STATUS_RESET,
    STATUS_SATURATED,
    plan,
    reset_program,
)
from ..design.units import PlantUnits
from .misra import header_lines as misra_header_lines
from .printer import PRECISIONS, ConstantFormat, Tracer

__all__ = ["emit", "C_FLAGS"]

C_FLAGS = "-std=c99 -pedantic -Wall -Wextra -Wconversion -Wdouble-promotion"
"""Warning flags the generated code is tested with (plus ``-Werror``)."""

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,47}")
_C99_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while "
    "_Bool _Complex _Imaginary".split())
_WIDTH = 110


def _wrap_sum(line: str, indent: str) -> list[str]:
    """Break a long assignment at top-level ``+``/``-`` signs (outside parentheses); the text is unchanged."""
    if len(indent) + len(line) <= _WIDTH or " = " not in line or not line.endswith(";"):
        return [indent + line]
    head, _, expr = line.partition(" = ")
    pieces, depth, start = [], 0, 0
    for i, ch in enumerate(expr):
        depth += (ch == "(") - (ch == ")")
        if depth == 0 and i > start and expr[i - 1:i + 2] in (" + ", " - "):
            pieces.append(expr[start:i - 1])
            start = i
    pieces.append(expr[start:])
    out = [indent + head + " ="]
    cont = indent + "    "
    cur = cont + pieces[0]
    for p in pieces[1:]:
        if len(cur) + 1 + len(p) > _WIDTH:
            out.append(cur)
            cur = cont + p
        else:
            cur += " " + p
    out.append(cur)
    return out


def _wrapped(label: str, parts: list[str], width: int = 106) -> list[str]:
    """``label`` in 15 columns, then ``parts`` joined by ``", "``, wrapped after commas into lines of at most
    ``width`` characters (continuation lines indented 15 columns; a number keeps its unit on its line)."""
    tokens = ", ".join(parts).split(", ")
    lines, cur = [], f"{label:15s}"
    for i, tok in enumerate(tokens):
        tok += "," if i < len(tokens) - 1 else ""
        if len(cur) + len(tok) > width and len(cur) > 15:
            lines.append(cur.rstrip())
            cur = " " * 15
        cur += tok + " "
    lines.append(cur.rstrip())
    return lines


def signal_names(plant) -> tuple[str, str]:
    """The measured output's and the command's names in the generated comments: ``theta<k>`` and ``tau`` for
    a chain, ``y`` and ``u`` for any other plant."""
    return plant.output_name, plant.input_name


def plant_lines(plant) -> list[str]:
    """The header comment's description of ``plant``: its kind and its table's numbers with their units.

    Examples
    --------
    >>> from eadrc.design.plants import TfPlant
    >>> plant_lines(TfPlant(num=(2500.0,), den=(1.0, 50.0, 0.0), input_unit="V"))[0]
    'plant          tf: num = (2500.0), den = (1.0, 50.0, 0.0) (descending powers of s), V to rad'
    """
    first, *rest = plant.description()
    lines = _wrapped("plant", first)
    for part in rest:
        lines += _wrapped("", part)
    if plant.input_limit is not None:
        lines += _wrapped("", [f"input limit {plant.input_limit!r} {plant.input_unit}"])
    return lines


def stability_line(dd: DiscreteDesign) -> str:
    """The header comment's line on the sampled loop with the design's nominal linear plant."""
    if not dd.design.plant.has_model:
        return ("loop           not checked: the plant is a measured response (frd) without a model; check the\n"
                "               loop by its Nyquist criterion (eadrc margins)")
    r = dd.pole_radius
    verdict = "stable" if r < 1.0 else "UNSTABLE"
    return f"loop           {verdict} with the nominal linear plant (sampled loop, largest |z| = {r:.6f})"


def _design_comment(dd: DiscreteDesign, precision: str, command: str | None) -> list[str]:
    d, p = dd.design, dd.design.plant
    y, u = p.output_unit, p.input_unit
    ysig, usig = signal_names(p)
    wr = ", ".join(f"{w!r} rad/s ({w / (2 * math.pi):.6g} Hz)" for w in d.wr) or "none"
    poles = "all at -wo" if d.poles is None else ", ".join(repr(z) for z in d.poles)
    lines = [
        "Error-based ADRC controller step (generated by eadrc; do not edit, regenerate).",
        "",
        *plant_lines(p),
        f"observer       {d.observer.label} (n={d.observer.n}, m={d.observer.m}, "
        f"resonances={d.observer.n_resonances}), states: {', '.join(d.observer.state_names)}",
        f"wc             {d.wc!r} rad/s",
        f"wo             {d.wo!r} rad/s (observer poles {poles})",
        f"wr             {wr}",
        f"b0             {d.b0!r} {PlantUnits.of(p, d.observer.n).b0_inline}",
        f"Ts             {dd.ts!r} s",
        f"discretisation {dd.method} (current observer in innovation form), control law {dd.law}",
        f"limits         [{dd.u_min!r}, {dd.u_max!r}] {u}",
        f"e_max          {dd.e_max!r} {y} (plausibility bound of e)",
        *stability_line(dd).split("\n"),
        f"precision      {precision}",
        "",
        "regenerate:    " + (command or "emit() (eadrc.codegen) on the same design, or the eadrc codegen command "
                             "that wrote these files"),
        "",
        f"e = r - {ysig} [{y}] is the input, the command {usig} [{u}] the output. The state x is the",
        "predicted observer state; the saturated command is fed back to the observer (anti-windup).",
        "Every command is finite and within the limits: a sample that is NaN, +-inf or beyond +-e_max holds the",
        "last command and leaves the state untouched; a new state that is not finite is reset bumplessly from",
        "the held command (status bits NAME_STATUS_*).",
    ]
    return lines


def comment_text(text: str) -> str:
    """``text`` made safe inside a C block comment: ``*/`` and ``/*`` (which end or warn in a comment) are
    printed ``*\\/`` and ``/\\*``, ``??`` (a trigraph start) ``?\\?``, and control characters as escapes."""
    text = "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)
    return text.replace("*/", "*\\/").replace("/*", "/\\*").replace("??", "?\\?")


def _block_comment(lines: list[str]) -> str:
    body = "\n".join((" * " + comment_text(s)).rstrip() for s in lines)
    return "/*\n" + body + "\n */\n"


def _check_name(name: object) -> str:
    rule = ("a C identifier [A-Za-z][A-Za-z0-9_]* of 1 to 48 characters that is not a C99 keyword (a leading '_' "
            "would make the NAME_ macros reserved identifiers)")
    if not isinstance(name, str) or not _NAME.fullmatch(name) or name in _C99_KEYWORDS:
        raise InputError(f"name must be {rule}, got {name!r}")
    return name


def emit(dd: DiscreteDesign, name: str = "eadrc_ctrl", precision: str = "double",
         command: str | None = None) -> dict[str, str]:
    """C99 source of the discrete controller ``dd``.

    Parameters
    ----------
    dd : DiscreteDesign
        The frozen discrete design (its step is printed).
    name : str
        C identifier prefix: ``[A-Za-z][A-Za-z0-9_]*``, at most 48 characters, not a C99 keyword; functions and
        types are ``name_*``, macros ``NAME_*`` (upper case). A leading ``_`` is refused: ``_x`` gives
        ``_X_…`` macros, reserved for the implementation (``_`` alone gives ``__real``).
    precision : {"double", "float"}
        The type ``name_real`` of the state and of the arithmetic.
    command : str or None
        The regenerating command for the header comment (the ``eadrc codegen`` command line passes its own,
        :func:`eadrc.cli.codegen_command_line`); None names no command.

    Returns
    -------
    dict of str to str
        ``{"NAME.h", "NAME.c", "NAME_example.c", "NAME.mk"}`` mapped to their text.
    """
    if not isinstance(dd, DiscreteDesign):
        raise InputError(f"dd must be a DiscreteDesign, got {type(dd).__name__}")
    _check_name(name)
    if precision not in PRECISIONS:
        raise InputError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    comment = _design_comment(dd, precision, command) + [""] + misra_header_lines()
    return {f"{name}.h": _header(dd, name, precision, comment), f"{name}.c": _source(dd, name, precision, comment),
            f"{name}_example.c": _example(name, signal_names(dd.design.plant)[1], dd.design.plant.input_unit),
            f"{name}.mk": _makefile(name, precision)}


def _tracer(dd: DiscreteDesign, name: str, precision: str) -> Tracer:
    """A tracer whose outputs (state, command, status) are the fields of ``NAME_state *s``."""
    lvalues = {f"x{i}": f"s->x[{i}]" for i in range(dd.order)} | {"u": "s->u", "status": "s->status"}
    return Tracer(precision, f"{name}_real", name.upper(), outputs=lvalues)


def _step_body(dd: DiscreteDesign, name: str, precision: str) -> list[str]:
    """The C statements of ``NAME_step``: the design stage's :func:`~eadrc.design.step_program`, traced."""
    tr = _tracer(dd, name, precision)
    out = step_program(dd, [tr.ref(f"s->x[{i}]") for i in range(dd.order)], tr.ref("s->u"), tr.ref("e"), tr.ops)
    assert [tr.text(v) for v in (*out.x, out.u, out.status)] == list(tr.outputs.values())
    return tr.lines + ["return s->u;"]


def _reset_body(dd: DiscreteDesign, name: str, precision: str) -> list[str]:
    """The C statements of ``NAME_reset``: :func:`~eadrc.design.program.reset_program`, traced."""
    tr = _tracer(dd, name, precision)
    out = reset_program(dd, tr.ref("e0"), tr.ref("u0"), tr.ops)
    assert [tr.text(v) for v in out] == list(tr.outputs.values())
    return tr.lines + ["return s->status;"]


def _header(dd: DiscreteDesign, name: str, precision: str, comment: list[str]) -> str:
    """``NAME.h``: the design comment, the constants and status bits, the state type and the prototypes."""
    M, real, d, fmt, N = name.upper(), f"{name}_real", dd.design, ConstantFormat(precision), dd.order
    yu, uu = d.plant.output_unit, d.plant.input_unit
    ysig, usig = signal_names(d.plant)
    ctype = "float" if precision == "float" else "double"

    def lim(v: float) -> str:
        if math.isinf(v):
            return f"(({real})({'-' if v < 0 else ''}INFINITY))"
        return f"(({real}){fmt(v)})"

    state_doc = ", ".join(f"x[{i}] = {s}" for i, s in enumerate(d.observer.state_names))
    h = [_block_comment(comment)]
    h.append(f"#ifndef {M}_H\n#define {M}_H\n")
    if math.isinf(dd.u_min) or math.isinf(dd.u_max):
        h.append("#include <math.h> /* INFINITY for an unlimited side (a macro; no libm call) */\n")
    h.append(f"/* {real}: the arithmetic type of this controller ({precision} precision). */")
    h.append(f"typedef {ctype} {real};\n")
    h.append(f"#define {M}_N_STATES {N}")
    h.append(f"#define {M}_TS (({real}){fmt(dd.ts)}) /* sampling time [s] */")
    h.append(f"#define {M}_U_MIN {lim(dd.u_min)} /* command limits [{uu}] */")
    h.append(f"#define {M}_U_MAX {lim(dd.u_max)}")
    h.append(f"#define {M}_WC {fmt(d.wc)} /* controller bandwidth [rad/s] */")
    h.append(f"#define {M}_WO {fmt(d.wo)} /* observer bandwidth [rad/s] */")
    for k, w in enumerate(d.wr):
        h.append(f"#define {M}_WR{k + 1} {fmt(w)} /* resonant frequency {k + 1} [rad/s] */")
    h.append(f"#define {M}_B0 {fmt(d.b0)} /* input gain estimate [{PlantUnits.of(d.plant, d.observer.n).b0_inline}] */")
    h.append(f"#define {M}_E_MAX (({real}){fmt(dd.e_max)}) /* plausibility bound of e [{yu}] */")
    h.append(f"#define {M}_U_INIT (({real}){fmt(plan(dd).u_init)}) /* command of init and of a refused reset */\n")
    h.append("/* Status bits of the last step (reset: of the last reset); one at most is set. */")
    h.append(f"#define {M}_STATUS_NONFINITE {STATUS_NONFINITE}u  /* e NaN or +-inf: command held, state kept "
             "(reset: e0 or u0, refused) */")
    h.append(f"#define {M}_STATUS_SATURATED {STATUS_SATURATED}u  /* command clamped to the limits (reset: u0) */")
    h.append(f"#define {M}_STATUS_IMPLAUSIBLE {STATUS_IMPLAUSIBLE}u /* |e| > E_MAX: command held, state kept "
             "(reset: |e0|, refused) */")
    h.append(f"#define {M}_STATUS_RESET {STATUS_RESET}u      /* new state not finite: command held, state reset "
             "bumplessly from it and e */\n")
    h.append("/* Controller state, owned by the caller (no allocation, no globals).")
    h.append(f" * {state_doc} (predicted). */")
    h.append("typedef struct {")
    h.append(f"    {real} x[{M}_N_STATES]; /* predicted observer state */")
    h.append(f"    {real} u;               /* last command [{uu}] */")
    h.append(f"    unsigned int status;   /* {M}_STATUS_* bits of the last step */")
    h.append(f"}} {name}_state;\n")
    h.append(f"/* Zero state, command {M}_U_INIT (0 unless the limits exclude it), no status bits. */")
    h.append(f"void {name}_init({name}_state *s);")
    h.append("/* Bumpless start: the next step with e == e0 returns u0, clamped to the limits (status SATURATED).")
    h.append(" * NaN or +-inf e0 or u0 (NONFINITE), or |e0| > E_MAX (IMPLAUSIBLE): refused, the state of init with")
    h.append(" * that status. Returns the status (also in s->status). */")
    h.append(f"unsigned int {name}_reset({name}_state *s, {real} e0, {real} u0);")
    h.append(f"/* One sample: e = r - {ysig} [{yu}] in, command {usig} [{uu}] out: always finite and within the "
             "limits")
    h.append(f" * ({M}_STATUS_* in s->status say when it was held or clamped). */")
    h.append(f"{real} {name}_step({name}_state *s, {real} e);\n")
    h.append(f"#endif /* {M}_H */")
    return "\n".join(h) + "\n"


def _source(dd: DiscreteDesign, name: str, precision: str, comment: list[str]) -> str:
    """``NAME.c``: init, and the traced reset and step."""
    M, real, fmt = name.upper(), f"{name}_real", ConstantFormat(precision)
    iF = dd.design.observer.disturbance_index
    big = "FLT_MAX" if precision == "float" else "DBL_MAX"

    def block(lines: list[str]) -> str:
        return "\n".join(ln for b in lines for ln in _wrap_sum(b.lstrip(), "    " + b[:len(b) - len(b.lstrip())]))

    c = [_block_comment(comment[:1] + ["", f"Design and regenerating command: see {name}.h."])]
    c.append(f"#include <float.h> /* {big}: finite checks without libm */")
    c.append(f'#include "{name}.h"\n')
    c.append(f"void {name}_init({name}_state *s)\n{{")
    c.append("    int i;")
    c.append(f"    for (i = 0; i < {M}_N_STATES; ++i) {{\n        s->x[i] = {fmt(0.0)};\n    }}")
    c.append(f"    s->u = {M}_U_INIT;\n    s->status = 0u;\n}}\n")
    c.append(f"unsigned int {name}_reset({name}_state *s, {real} e0, {real} u0)\n{{")
    c.append(f"    /* checks of e0 and u0; bumpless: x[{iF}] is the disturbance estimate that makes the law give u0 */")
    c.append(block(_reset_body(dd, name, precision)))
    c.append("}\n")
    c.append(f"{real} {name}_step({name}_state *s, {real} e)\n{{")
    c.append("    /* innovation nu, corrected state xh, law v, clamped command usat, next predicted state xn.")
    c.append(f"     * Checks without libm: a NaN fails every ordered comparison, +-inf lies beyond {big} (valid ISO")
    c.append("     * C99 as long as the compiler is not told to assume finite math: no -ffast-math). |e| <= E_MAX")
    c.append("     * rejects NaN, +-inf and implausible samples in one test; a non-finite new state (a NaN or")
    c.append("     * infinite command reaches it through Bd*u) is caught by one test on the sum of its entries. */")
    c.append(block(_step_body(dd, name, precision)))
    c.append("}")
    return "\n".join(c) + "\n"


def _example(name: str, usig: str, unit: str) -> str:
    """``NAME_example.c``: a filter from error samples on stdin to commands on stdout."""
    real = f"{name}_real"
    return "\n".join([
        f"/* {name}_example: reads error samples e (one number per line) from stdin and prints the",
        f" * command {usig} [{unit}] of each sample. Build: see {name}.mk. */",
        "#include <stdio.h>",
        f'#include "{name}.h"',
        "",
        "int main(void)",
        "{",
        f"    {name}_state s;",
        "    double e;",
        f"    {name}_init(&s);",
        '    while (scanf("%lf", &e) == 1) {',
        f"        const {real} u = {name}_step(&s, ({real})e);",
        '        printf("%.17g\\n", (double)u);',
        "    }",
        "    return 0;",
        "}",
        "",
    ])


def _makefile(name: str, precision: str) -> str:
    """``NAME.mk``: the Makefile fragment with the flags the controller is built (and measured) with."""
    M = name.upper()
    return "\n".join([
        f"# {name}: generated controller (include this fragment from a Makefile).",
        "# -ffp-contract=off: no fused multiply-add, so results match the Python reference bit for bit",
        "# (GCC's ISO mode implies it, Clang's default does not).",
        *(["# -fno-tree-slp-vectorize (GCC): from GCC 12 -O2 packs the float state update into vectors that cost",
            "# more than they save (RESO step: 115 instructions with it, 103 without, x86-64); drop it for other",
            "# compilers. In double the vectors pay, so the double fragment keeps them."]
          if precision == "float" else []),
        f"{M}_CFLAGS ?= -std=c99 -O2 -ffp-contract=off{' -fno-tree-slp-vectorize' if precision == 'float' else ''}"
        " -Wall -Wextra",
        f"{M}_SRCS = {name}.c",
        "",
        f"{name}.o: {name}.c {name}.h",
        f"\t$(CC) $({M}_CFLAGS) -c -o $@ {name}.c",
        "",
        f"{name}_example: {name}_example.c {name}.o {name}.h",
        f"\t$(CC) $({M}_CFLAGS) -o $@ {name}_example.c {name}.o",
        "",
    ])
