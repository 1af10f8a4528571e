"""The CLI's bad-input contract, table-driven over every command.

Each row: exit code 2 with exactly one stderr line ``eadrc: error: …`` naming the flag or TOML key (or, for
valid but suspicious input, exit 0 with exactly one ``eadrc: warning: …`` line), no traceback, and no file left
behind in the row's directory. Every error row fails before any heavy work.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from eadrc.cli import main

E, W = "error", "warning"
BIG_FIELD = "x" * 200_000

# (argv with {d} = the row's directory, kind, text the message must contain, files to create first)
ROWS: list[tuple[list[str], str, str, dict[str, str]]] = []


def row(argv: str | list[str], needle: str | tuple[str, ...], kind: str = E,
        files: dict[str, str] | None = None) -> None:
    """One row; ``needle`` is the text the message must contain (a tuple: every one of them)."""
    ROWS.append((argv.split() if isinstance(argv, str) else argv, kind, needle, files or {}))


# --- design flags of every command: huge, NaN, inf, negative, zero, text, too many values ---------------------
for cmd, extra in (("margins", ""), ("simulate", " --experiment exp1 --duration 0.5"), ("codegen", " --out {d}/c")):
    for flag in ("--wc", "--wo", "--wr"):
        for bad in ("1e308", "nan", "inf", "-inf", "-1", "0", "abc", "1e7", ""):
            row(f"{cmd} {flag}".split() + [bad] + extra.split(), flag)
    for bad in ("1e308", "-1", "0", "nan", "1e-300", "x", "1e16"):
        row(f"{cmd} --b0 {bad}{extra}", "--b0")
    row(f"{cmd} --observer eso{extra}", "--observer")
    row(f"{cmd} --observer gpio --wr -3{extra}", "--wr")
for cmd, extra in (("simulate", " --experiment exp1 --duration 0.5"), ("codegen", " --out {d}/c")):
    row(f"{cmd} --wc 8,9{extra}", "--wc")
    row(f"{cmd} --wo 100,200{extra}", "--wo")
    row(f"{cmd} --wr 10,20{extra}", "--wr")
    for bad in ("1e308", "-1e-3", "0", "nan", "inf", "1e-9", "11", "x"):
        row(f"{cmd} --ts {bad}{extra}", "--ts")
    row(f"{cmd} --ts 0.2{extra}", "wo*ts")                      # ZOH bound wo*ts <= 20
    row(f"{cmd} --ts 1e-3 --wr 4000{extra}", "Nyquist")         # wr above pi/ts
    row(f"{cmd} --ts 0.02 --method euler{extra}", "wo*ts")
    row(f"{cmd} --method rk4{extra}", "--method")
    row(f"{cmd} --law pid{extra}", "--law")
    row(f"{cmd} --wo 1e6{extra}", "wo*ts")

# --- [plant] table (design stage: --plant FILE.toml, read by every command; here through margins) ------------
PCHAIN = '[plant]\nkind = "chain"\n'
PTF = '[plant]\nkind = "tf"\n'
PZPK = '[plant]\nkind = "zpk"\n'
PSS = '[plant]\nkind = "ss"\n'
PFRD = '[plant]\nkind = "frd"\nfile = "s.csv"\nrelative_degree = 2\n'
CSV_OK = "w,mag,phase_deg\n" + "".join(f"{1.0 + i},{1.0 / (1.0 + i) ** 2},-180\n" for i in range(10))
for text, needle in (
    (PCHAIN + "inertias = [0.0, 1.0]\nstiffness = [1.0]\n", "inertias[1] must be > 0"),
    (PCHAIN + "inertias = [1.0, 1.0]\nstiffness = [-2.0]\n", "stiffness[1] must be > 0"),
    (PCHAIN + "inertias = [1.0, 1.0]\nstiffness = [1.0, 2.0]\n", "stiffness must have 1 values"),
    (PCHAIN + "inertias = [1.0, 1.0]\nstiffness = [1.0]\ndamping = [0.1]\n", "damping must have 2 values"),
    (PCHAIN + "inertias = [1.0, 1.0]\nstiffness = [1.0]\ncoupling_damping = [-1.0]\n", "coupling_damping[1]"),
    (PCHAIN + "inertias = [1.0, 1.0]\nstiffness = [1.0]\nsensor = 3\n", "sensor must be a disc index in [1, 2]"),
    (PCHAIN + "inertias = [1.0]\nstiffness = []\ninput_limit = 0\n", "input_limit must be > 0"),
    (PCHAIN + "inertias = [1.0]\nstiffness = []\nbogus = 1\n", "unknown key 'bogus'"),
    (PCHAIN + "stiffness = [1.0]\n", "needs the key 'inertias'"),
    (PCHAIN + "inertias = \"x\"\nstiffness = []\n", "inertias must be a list of numbers"),
    ('[plant]\nkind = "beam"\n', "kind must be one of chain, frd, ss, tf, zpk"),
    (PTF + "num = [1.0, 0.0, 0.0]\nden = [1.0, 0.0]\n", "improper"),
    (PTF + "num = [1.0, 0.0]\nden = [1.0, 0.0]\n", "relative degree 0"),
    (PTF + "num = [1.0]\nden = [0.0, 1.0, 0.0]\n", "leading denominator coefficient"),
    (PTF + "num = [0.0]\nden = [1.0, 0.0, 0.0]\n", "num must have a nonzero coefficient"),
    (PTF + "num = [1.0]\nden = [1.0" + ", 1.0" * 24 + ", 0.0]\n", "must be an integer in [1, 24]"),
    (PTF + "num = [1.0]\nden = [1.0, 0.0, 0.0]\ninertias = [1.0]\n", "unknown key 'inertias'"),
    (PTF + "num = [1.0]\nden = [1.0, 0.0, 0.0]\ninput_unit = \"\"\n", "input_unit"),
    (PTF + "num = [1.0]\nden = [1.0, 0.0, 0.0]\n[extra]\n", "unknown table 'extra'"),
    # zpk: [re, im] pairs (a complex pair once, im > 0), the gain
    (PZPK + "poles = [[-1.0, 2.0], [-1.0, -2.0]]\ngain = 1.0\n", "poles[2] = [-1, -2]: give a complex pair once"),
    (PZPK + "poles = [[-1.0, 2.0, 0.0]]\ngain = 1.0\n", "poles[1] must be a pair [re, im]"),
    (PZPK + "poles = [-1.0]\ngain = 1.0\n", "poles[1] must be a pair [re, im]"),
    (PZPK + "poles = \"x\"\ngain = 1.0\n", "poles must be a list of [re, im] pairs"),
    (PZPK + "poles = []\ngain = 1.0\n", "poles must have at least one entry"),
    (PZPK + "zeros = [[-1.0, 0.0]]\npoles = [[-2.0, 0.0]]\ngain = 1.0\n", "must be strictly proper: 1 zeros"),
    (PZPK + "poles = [[0.0, 0.0]]\ngain = 0.0\n", "gain must be nonzero"),
    (PZPK + "poles = [[0.0, 0.0]]\ngain = 1e16\n", "gain"),
    (PZPK + "poles = [[0.0, 0.0]]\ngain = \"1\"\n", "gain"),
    (PZPK + "poles = [[\"a\", 0.0]]\ngain = 1.0\n", "poles[1] re"),
    (PZPK + "poles = [[0.0, 0.0]]\n", "needs the key 'gain'"),
    (PZPK + "gain = 1.0\n", "needs the key 'poles'"),
    (PZPK + "poles = [[0.0, 0.0]]\ngain = 1.0\nnum = [1.0]\n", "unknown key 'num'"),
    (PZPK + "poles = [" + ", ".join(["[-1.0, 1.0]"] * 13) + "]\ngain = 1.0\n", "the number of poles"),
    (PZPK + "poles = [[0.0, 0.0]]\ngain = 1.0\noutput_unit = \"\"\n", "output_unit"),
    # ss: A n x n, B n x 1, C 1 x n, D = [[0]]
    (PSS + "A = [[0.0, 1.0]]\nB = [[0.0], [1.0]]\nC = [[1.0, 0.0]]\n", "A must be n × n (square): row 1 has 2"),
    (PSS + "A = [[0.0, 1.0], [0.0]]\nB = [[0.0], [1.0]]\nC = [[1.0, 0.0]]\n", "row 2 has 1 value(s), expected 2"),
    (PSS + "A = []\nB = [[0.0]]\nC = [[1.0]]\n", "A must be a nested list of n × n"),
    (PSS + "A = [[0.0, 1.0], [0.0, 0.0]]\nB = [0.0, 1.0]\nC = [[1.0, 0.0]]\n", "B must be a nested list of 2 × 1"),
    (PSS + "A = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0]]\nC = [[1.0, 0.0]]\n", "B must have 2 row(s)"),
    (PSS + "A = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0, 1.0], [1.0, 0.0]]\nC = [[1.0, 0.0]]\n",
     "B must be 2 × 1 (one input"),
    (PSS + "A = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0], [1.0]]\nC = [[1.0, 0.0], [0.0, 1.0]]\n",
     "C must have 1 row(s) (1 × 2 (one output"),
    (PSS + "A = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0], [1.0]]\nC = [[1.0]]\n", "C must be 1 × 2"),
    (PSS + "A = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0], [1.0]]\nC = [[1.0, 0.0]]\nD = [[1.0]]\n",
     "D must be [[0]] (the observer needs a strictly proper plant"),
    (PSS + "A = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0], [1.0]]\nC = [[1.0, 0.0]]\nD = [[0.0, 0.0]]\n",
     "D must be 1 × 1"),
    (PSS + "A = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0], [0.0]]\nC = [[1.0, 0.0]]\n",
     "transfer function C (sI − A)⁻¹ B is zero"),
    (PSS + "A = [[0.0, 1.0], [0.0, \"x\"]]\nB = [[0.0], [1.0]]\nC = [[1.0, 0.0]]\n", "A[2][2]"),
    (PSS + "A = [[0.0, 1.0], [0.0, 1e16]]\nB = [[0.0], [1.0]]\nC = [[1.0, 0.0]]\n", "A[2][2]"),
    (PSS + "B = [[0.0], [1.0]]\nC = [[1.0, 0.0]]\n", "needs the key 'A'"),
    (PSS + "A = [[0.0, 1.0], [0.0, 0.0]]\nC = [[1.0, 0.0]]\n", "needs the key 'B'"),
    (PSS + "A = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0], [1.0]]\n", "needs the key 'C'"),
    (PSS + "A = [[0.0]]\nB = [[1.0]]\nC = [[1.0]]\nden = [1.0]\n", "unknown key 'den'"),
    (PSS + "A = [[0.0]]\nB = [[1.0]]\nC = [[1.0]]\ninput_unit = \"\"\n", "input_unit"),
):
    row("margins --plant {d}/p.toml", needle, files={"p.toml": text})
row("margins --plant {d}/p.toml", "header must be exactly w,mag,phase_deg",
    files={"p.toml": PFRD, "s.csv": "freq,mag,phase\n1,1,0\n"})
row("margins --plant {d}/p.toml", "line 3", files={"p.toml": PFRD, "s.csv": "w,mag,phase_deg\n1,1,0\n2,x,0\n"})
row("margins --plant {d}/p.toml", "w must be strictly increasing",
    files={"p.toml": PFRD, "s.csv": CSV_OK.replace("2.0,", "0.5,", 1)})
row("margins --plant {d}/p.toml", "unknown key 'sensor'", files={"p.toml": PFRD + "sensor = 1\n", "s.csv": CSV_OK})
row("margins --plant {d}/p.toml", "needs the key 'relative_degree'",
    files={"p.toml": PFRD.replace("relative_degree = 2\n", ""), "s.csv": CSV_OK})
row("margins --plant {d}/p.toml", "not valid TOML", files={"p.toml": "[plant\n"})
row("margins --plant {d}/p.toml", "has no [plant] table", files={"p.toml": "[defaults]\nwc = 8.0\n"})
row("margins --plant {d}/p.txt", "--plant", files={"p.txt": PTF})
row("margins --plant nosuchplant", "--plant")

# --- margins ----------------------------------------------------------------------------------------------------
for bad in ("1e308", "-1e-3", "0", "nan", "1e-3,2e-3", "abc", "20"):
    row(f"margins --ts {bad}", "--ts")
row("margins --ts 1e-3 --wr 4000", "Nyquist")
row("margins --ts 10", "wo*ts")
row("margins --method euler", "--method")                       # needs --ts
row("margins --ts 1e-3 --method rk4", "--method")
row("margins --wo " + ",".join(str(100 + i) for i in range(40)) + " --wc " + ",".join(str(1 + i) for i in range(30)),
    "grid")
row("margins --plot {d}/fig.xyz", "--plot")
row("margins --plot {d}/fig", "--plot")
row("margins --plot {d}", "--plot")                             # a folder
row("margins --plot {d}/adir", "--plot", files={"adir/keep": ""})
row("margins --plot {d}/missing/fig.png", "--plot")
row("margins --plot /proc/eadrc-nowhere.png", "--plot")
row("margins --observer gpio --wc 10 --wo 5", "wo = 5 <= wc = 10", W)
row("margins --bogus 1", "--bogus")
row("margins --plot {d}/fig.png --plot-kind polar", "--plot-kind")
row("margins --plot {d}/fig.png --plot-kind", "--plot-kind")
row("margins --plot-kind bode", "--plot-kind")                 # needs --plot
row("margins --plot {d}/fig.png --plot-kind nyquist --wo 100,110,120,130,140", "--plot-kind")  # > 4 designs
row("margins --plant two-mass", "--wc, --wo, --wr are required")             # a plant without defaults
row("margins --plant two-mass --wc 10 --wo 400", "--wr is required")


def _ecp_sweep(lo: float, hi: float, n: int = 400) -> str:
    from eadrc.design import Plant

    w = np.geomspace(lo, hi, n)
    g = Plant().linear().frequency_response(w)
    return "w,mag,phase_deg\n" + "".join(f"{a!r},{abs(b)!r},{float(np.degrees(np.angle(b)))!r}\n"
                                         for a, b in zip(w.tolist(), g.tolist(), strict=True))


MFRD = '[plant]\nkind = "frd"\nfile = "s.csv"\nrelative_degree = 2\nintegrators = 1\n'
MFLAGS = " --wc 8 --wo 150 --wr 15.33"
row("margins --plant {d}/p.toml" + MFLAGS, "b0 must be given", files={"p.toml": MFRD, "s.csv": _ecp_sweep(0.05, 2e4)})
row("margins --plant {d}/p.toml --b0 270" + MFLAGS, "top of the measured band",
    files={"p.toml": MFRD, "s.csv": _ecp_sweep(0.05, 100.0)})
row("margins --plant {d}/p.toml --b0 270" + MFLAGS, "outside the measured band",
    files={"p.toml": MFRD, "s.csv": _ecp_sweep(20.0, 2e4)})
row("margins --plant {d}/p.toml --b0 270" + MFLAGS, "integrators = 0",
    files={"p.toml": MFRD.replace("integrators = 1", "integrators = 0"), "s.csv": _ecp_sweep(0.05, 2e4)})
row("margins --plant {d}/p.toml --b0 270 --ts 0.1 --wo 50" + MFLAGS.replace(" --wo 150", ""), "Nyquist",
    files={"p.toml": MFRD, "s.csv": _ecp_sweep(50.0, 2e4)})

# --- simulate ---------------------------------------------------------------------------------------------------
X1 = "simulate --experiment exp1"
row("simulate --experiment exp9", "--experiment")
row("simulate", "--experiment")
for bad in ("-1", "0", "nan", "inf", "1e9", "x", "1e308"):
    row(f"{X1} --duration {bad}", "--duration")
row(f"{X1} --ts 1e-9", "--ts")                                   # default 20 s: 2e10 samples
row(f"{X1} --ts 1e-7", "--ts")                                   # default 20 s: 2e8 samples
row(f"{X1} --duration 1e-4", "--duration")                       # fewer than 2 samples
for bad in ("-3", "1.5", "x", "99999999999", "1e3"):
    row(f"{X1} --seed {bad}", "--seed")
for bad in ("{d}/out.csv/", "{d}", "{d}/missing/o.csv"):
    row(f"{X1} --duration 0.01 --csv {bad}", "--csv")
for bad in ("{d}/p.xyz", "{d}/p", "{d}", "{d}/missing/p.png"):
    row(f"{X1} --duration 0.01 --plot {bad}", "--plot")
row(f"{X1} --duration 0.01 --plot {{d}}/p.xyz --csv {{d}}/o.csv", "--plot")   # the CSV is not written either
row(f"{X1} --duration 0.01 --csv {{d}}/same.png --plot {{d}}/same.png", "same file")
row(f"{X1} --duration 0.01 --b0 1000", "unstable (largest |z| = 1.002)", W)
TWO = "simulate --plant two-mass --wc 10 --wo 400 --duration 0.5"           # a plant without [defaults]
row(f"{TWO} --experiment exp1 --wr 6.28", "--amplitude")
# every value a plant without [defaults] lacks, in one line
row("simulate --plant two-mass --experiment exp1", "--wc, --wo, --wr, --amplitude are required for this plant")
row("simulate --plant two-mass --experiment exp3 --wo 400", "--wc, --wr, --amplitude, --load are required")
row("simulate --plant two-mass --experiment exp1 --observer gpio", "--wc, --wo, --amplitude, --reference-hz are")
row("codegen --plant two-mass --wc 3 --out {d}/c", "--wo, --wr are required for this plant")
row(f"{TWO} --experiment exp3 --wr 6.28 --amplitude 1", "--load")
row(f"{TWO} --experiment exp1 --observer gpio --amplitude 1", "--reference-hz")
row(f"{TWO} --experiment exp4 --observer gpio --amplitude 1 --reference-hz 1", "--wr")
row(f"{TWO} --experiment exp1 --amplitude 1", "--wr")
for bad in ("x", "nan", "inf", "0", "1e308"):
    row(f"{X1} --duration 0.5 --amplitude {bad}", "--amplitude")
for bad in ("x", "nan", "inf", "0", "-1", "1e9"):
    row(f"{X1} --duration 0.5 --reference-hz {bad}", "--reference-hz")
for bad in ("x", "nan", "0", "1e308"):
    row(f"simulate --experiment exp3 --duration 0.5 --load {bad}", "--load")
for bad in ("0", "4", "a", "1,1", ""):
    row(["simulate", "--experiment", "exp3", "--duration", "0.5", "--load-disc", bad], "--load-disc")
row("simulate --experiment exp1 --duration 0.5 --plant {d}/p.toml --b0 200 --wc 8 --wo 150 --wr 10",
    "simulate needs a plant model", files={"p.toml": PFRD, "s.csv": CSV_OK})
row(f"{X1} --duration 0.5 --reference-hz 600", "Nyquist")             # above 1/(2 ts) at the default 1 ms
row(f"{X1} --duration 0.5 --reference-hz 60 --ts 0.01", "--reference-hz")
row("simulate --experiment exp1 --duration 0.5 --plant {d}/none.toml", "--plant: cannot read")
row("simulate --experiment exp1 --duration 0.5 --plant {d}/adir.toml", "--plant: cannot read",
    files={"adir.toml/keep": ""})

# --- codegen ----------------------------------------------------------------------------------------------------
CG = "codegen --out {d}/c"
for bad in ("1e308", "-1e308", "nan", "x", "1e10"):
    row(f"{CG} --umax {bad}", "--umax")
    row(f"{CG} --umin {bad} --umax 2", "--umin")
row(f"{CG} --umax 1 --umin 2", "u_min must be < u_max")
row(f"{CG} --precision half", "--precision")
row(f"{CG} --b0 1000", "largest |z| = 1.002")                     # b0 wrong by 10x: unstable, refused
row(f"{CG} --b0 9.26", "--allow-unstable")
row(f"{CG} --wc 200", "unstable")
row(f"{CG} --wc 200 --wo 150", "unstable")
row(f"{CG} --ts 0.2 --wo 750", "wo*ts")                           # wo*Ts = 150
row(f"{CG} --ts 1e-3 --wr 3200", "Nyquist")
row("codegen --out {d}/file.txt", "--out", files={"file.txt": "x"})
row("codegen --out {d}/c --name ctl", "--out", files={"c/ctl.h/keep": ""})   # a target is a folder
row("codegen --out /proc/eadrc-nowhere/x", "/proc/eadrc-nowhere")
row("codegen --config {d}/missing.toml --out {d}/c", "--config")
row("codegen --config {d}/bad.toml --out {d}/c", "--config", files={"bad.toml": "wc = = 3"})
row("codegen --config {d}/bin.toml --out {d}/c", "--config", files={"bin.toml": "\udcff"})
for body, needle in (
    ('wc = "x"', "wc"), ("wc = true", "wc"), ("wr = []", "wr"), ("observer = 5", "observer"),
    ('observer = "eso"', "observer"), ("wo = 1e308", "wo"), ("wo = -150", "wo"), ("wc = nan", "wc"),
    ("wc = inf", "wc"), ("b0 = 0", "b0"), ("b0 = [1, 2]", "b0"), ("wr = [1, 2]", "wr"), ('wr = ["a"]', "wr"),
    ("ts = 1e308", "ts"), ('ts = "fast"', "ts"), ("ts = -1e-3", "ts"), ("ts = true", "ts"), ("umax = 1e308", "umax"),
    ('umin = "low"', "umin"), ("precision = 5", "precision"), ('precision = "half"', "precision"),
    ('method = "rk4"', "method"), ('law = "pid"', "law"), ("name = 3", "name"), ("out = 3", "out"),
    ("bandwidth = 3", "bandwidth"), ("[design]\nts = 1e-3", "design.'ts'"), ("[design]\nwo = 1e308", "design.wo"),
    ('[design]\nwc = "8"', "design.wc"), ("[codegen]\nts = 0", "codegen.ts"), ("[codegen]\nfoo = 1", "codegen.'foo'"),
    ("design = 3", "design"), ("[other]\nx = 1", "other"), ("wc = 8\n[design]\nwc = 9", "twice"),
    ("wo = 1e6", "wo*ts"), ("wr = 4000", "Nyquist"), ("b0 = 1000", "unstable"),
):
    row("codegen --config {d}/c.toml --out {d}/c", needle, files={"c.toml": body})
row(f"{CG} --b0 1000 --allow-unstable", "largest |z| = 1.002", W)
row(f"{CG} --wc 200 --wo 150 --allow-unstable", "wo = 150 <= wc = 200", W)
CG_FRD = {"f.toml": '[plant]\nkind = "frd"\nfile = "s.csv"\nrelative_degree = 2\n',
          "s.csv": "w,mag,phase_deg\n" + "".join(f"{10.0 ** (k / 8):.6g},{1e-2 / (k + 1):.6g},-180\n"
                                                  for k in range(24))}
row(f"{CG} --plant two-mass", "--wc, --wo, --wr are required")                  # no defaults in its file
row(f"{CG} --plant two-mass --wc 10 --wo 400", "--wr is required")
row(f"{CG} --plant nosuch", "--plant")
row(f"{CG} --plant {{d}}/missing.toml", "missing.toml")
row(f"{CG} --plant {{d}}/p.toml", "inertias",
    files={"p.toml": '[plant]\nkind = "chain"\ninertias = [-1.0]\nstiffness = []\n'})
row(f"{CG} --plant {{d}}/f.toml --wc 8 --wo 150 --wr 15 --b0 270", "--allow-unstable", files=CG_FRD)
row(f"{CG} --plant {{d}}/f.toml --wc 8 --wo 150 --wr 15", "b0 must be given", files=CG_FRD)
row(f"{CG} --plant {{d}}/f.toml --wc 8 --wo 150 --wr 15 --b0 270 --allow-unstable", "not checked", W, files=CG_FRD)
row(f"{CG} --plant buck-dc-motor --wc 100 --wo 20000 --wr 6.28 --ts 5e-5 --umax 1e10", "--umax")
row(f"{CG} --plant buck-dc-motor --wc 100 --wo 1000 --wr 6.28", "largest |z| = 1.003")
for body, needle in (("plant = 3", "plant"), ('plant = "nosuch"', "plant"), ('[design]\nplant = "x.toml"', "x.toml")):
    row("codegen --config {d}/c.toml --out {d}/c", needle, files={"c.toml": body})

# --- derive -----------------------------------------------------------------------------------------------------
for flag in ("--plant-order", "--poly-order", "--harmonics"):
    for bad in ("100000", "-1", "x", "1.5", "1e3", ""):
        row(["derive", flag, bad], flag)
row("derive --plant-order 0", "--plant-order")
row("derive --poly-order 0", "--poly-order")
row("derive --harmonics 1000000", "--harmonics")
row("derive --plant-order 8 --poly-order 8 --harmonics 8", "--plant-order 8")
row("derive --observer eso --plant-order 8", "--plant-order 8")
row("derive --observer pid", "--observer")
row("derive --format yaml", "--format")
for flag in ("--wc", "--wo", "--b0", "--ts"):                     # the numeric design (JSON "discrete", --mat)
    for bad in ("1e308", "nan", "-1", "0", "x"):
        row(["derive", "--format", "json", flag, bad], flag)
for bad in ("nan", "-3", "x", "1,x"):
    row(["derive", "--format", "json", "--wr", bad], "--wr")
row("derive --format json --wr 10,20", "--wr")                   # one harmonic
row("derive --format json --harmonics 2 --wr 10", "--wr")
row("derive --harmonics 2 --mat {d}/h.mat", "--wr")              # two harmonics need --wr for a numeric design
row("derive --format json --observer gpio --wr 10", "--wr")      # GPIO has no resonance
row("derive --format json --ts 0.2", "wo*ts")
row("derive --format json --ts 1e-3 --wr 4000", "Nyquist")
row("derive --observer eso --mat {d}/e.mat", "eso")              # an output-based ESO has no numeric design
row("derive --observer eso --format json --wo 100", "eso")
row("derive --mat {d}/d.txt", "--mat")
row("derive --mat {d}", "--mat")                                 # a folder
row("derive --mat {d}/missing/d.mat", "--mat")
row("derive --mat /proc/eadrc-nowhere.mat", "--mat")
row("derive --ts 0.2 --mat {d}/d.mat", "wo*ts")                  # the .mat is not written
row("derive --plant two-mass --plant-order 3", "relative degree 2")  # names both
row("derive --plant buck-dc-motor --plant-order 2", "--plant-order 2")
row("derive --plant nosuch", "--plant")
row("derive --plant {d}/missing.toml", "missing.toml")
row("derive --plant {d}/p.toml", "stiffness", files={"p.toml": '[plant]\nkind = "chain"\ninertias = [1.0, 2.0]\n'
                                                                'stiffness = [1.0, 2.0]\n'})
row("derive --plant two-mass --format json --wc 10", "--wo, --wr are required")
row("derive --plant two-mass --mat {d}/t.mat", "--wc, --wo, --wr are required")  # the .mat is not written
row("derive --plant-order 3 --format json --wc 8", "give --plant")

# --- identify ---------------------------------------------------------------------------------------------------
SIG = "t,theta1\n" + "".join(f"{k / 1000:.3f},{np.sin(k / 10):.6f}\n" for k in range(64))
for bad in ("-1", "0", "nan", "inf", "1e308", "x", "1e10"):
    row(f"identify {{d}}/s.csv --column theta1 --fs {bad}", "--fs", files={"s.csv": SIG})
for bad in ("x", "-5", "4", "1.5", "100000"):
    row(f"identify {{d}}/s.csv --column theta1 --fs 1000 --nperseg {bad}", "--nperseg", files={"s.csv": SIG})
row("identify {d}/s.csv --column nope --fs 1000", "column 'nope'", files={"s.csv": SIG})
row("identify {d}/s.csv --fs 1000", "--column", files={"s.csv": SIG})
row("identify --column theta1", "FILE")
row("identify {d}/none.csv --column x --fs 1", "none.csv")
row("identify {d} --column x --fs 1", "identify")                       # a folder
row("identify {d}/long.csv --column a --fs 1000", "long.csv", files={"long.csv": "a\n" + BIG_FIELD + "\n"})
row("identify {d}/bin.csv --column a --fs 1000", "bin.csv", files={"bin.csv": "a\n\udcff\n"})
row("identify {d}/e.csv --column a --fs 1000", "empty", files={"e.csv": ""})
row("identify {d}/t.csv --column a --fs 1000", "not numeric", files={"t.csv": "a\n1\nx\n"})
row("identify {d}/n.csv --column a --fs 1000", "at least 16", files={"n.csv": "a\n1\n2\n3\n"})
row("identify {d}/i.csv --column a --fs 1000", "finite", files={"i.csv": "a\n" + "inf\n" * 20})
row("identify {d}/s.csv --column theta1 --time-column nope", "--time-column", files={"s.csv": SIG})
row("identify {d}/s.csv --column theta1 --time-column theta1", "--time-column", files={"s.csv": SIG})  # not increasing
row("identify {d}/s.csv --column theta1 --fs 1000 --time-column t", "--time-column", files={"s.csv": SIG})
row("identify {d}/j.csv --column a", "--time-column",                   # one interval 50 % long (allowed: 1 %)
    files={"j.csv": "t,a\n" + "".join(f"{k / 1000 + 5e-4 * (k >= 30):.6f},{np.sin(k)}\n" for k in range(64))})
row("identify {d}/j.csv --column a", "within 1 % of the median",
    files={"j.csv": "t,a\n" + "".join(f"{k / 1000 + 5e-4 * (k >= 30):.6f},{np.sin(k)}\n" for k in range(64))})
row("identify {d}/b.csv --column a", "--time-column",                   # time goes back at sample 40
    files={"b.csv": "time,a\n" + "".join(f"{(k - 20 * (k >= 40)) / 1000},{np.sin(k)}\n" for k in range(64))})
row("identify {d}/n.csv --column a", ("n.csv line 11: column 't' holds 'nan'", "not a finite number"),
    files={"n.csv": "t,a\n" + "".join(f"{'nan' if k == 9 else k / 1000},{np.sin(k)}\n" for k in range(64))})
row("identify {d}/f.csv --column a", "--time-column",                   # fs = 1e12 Hz: above the fs limit
    files={"f.csv": "t,a\n" + "".join(f"{k * 1e-12!r},{np.sin(k)}\n" for k in range(64))})
row("identify {d}/a.csv --column a", "--fs", files={"a.csv": "a\n" + "".join(f"{np.sin(k)}\n" for k in range(64))})
row("identify {d}/s.csv --column theta1 --run x", "--run", files={"s.csv": SIG})   # no run column
row("identify {d}/m.csv --column a", "--run NAME ('A', 'B')",
    files={"m.csv": "run,t,a\n" + "".join(f"{r},{k / 1000},{np.sin(k)}\n" for r in "AB" for k in range(64))})
row("identify {d}/m.csv --column a --run C", "--run",
    files={"m.csv": "run,t,a\n" + "".join(f"{r},{k / 1000},{np.sin(k)}\n" for r in "AB" for k in range(64))})
row("identify --time-column t", "FILE")
row("identify --run A", "FILE")
for bad in ("{d}/p.xyz", "{d}/p", "{d}", "{d}/missing/p.png", "/proc/eadrc-nowhere.png"):
    row(f"identify {{d}}/s.csv --column theta1 --plot {bad}", "--plot", files={"s.csv": SIG})
row("identify {d}/s.csv --column nope --plot {d}/p.png", "column 'nope'", files={"s.csv": SIG})   # no p.png left
row("identify {d}/s.png --column theta1 --plot {d}/s.png", "--plot", files={"s.png": SIG})        # the input
row("identify {d}/sc.csv --column x", "columns: 't', 'a'", files={"sc.csv": "t;a\n" + "0;1\n" * 20})  # sniffed ;
row("identify {d}/s.csv --column theta1 --fs 1000", "within 2 resolutions", W, files={"s.csv": SIG})  # 64 samples
row("identify --plant two-mass", "--excitation-hz")                     # no reference_hz in its file
row("identify --plant {d}/t.toml --excitation-hz 1", "--amplitude",      # no input_limit to take 15 % of
    files={"t.toml": '[plant]\nkind = "tf"\nnum = [1.0]\nden = [1.0, 1.0, 0.0]\n'})
for bad in ("0", "-1", "x", "nan", "inf", "1e9"):
    row(f"identify --excitation-hz {bad}", "--excitation-hz")
for bad in ("x", "0", "nan", "1e308"):
    row(f"identify --amplitude {bad}", "--amplitude")
row("identify {d}/s.csv --column theta1 --fs 1000 --excitation-hz 1", "--excitation-hz", files={"s.csv": SIG})
row("identify --plant {d}/p.toml", "--plant", files={"p.toml": PFRD, "s.csv": CSV_OK})

# --- tune (the checks run before the tuner) ---------------------------------------------------------------------
for flag, bad in (("--ts", "1e308"), ("--ts", "-1e-3"), ("--ts", "0"), ("--ts", "nan"), ("--starts", "0"),
                  ("--starts", "100000"), ("--starts", "x"), ("--min-disk-margin", "nan"),
                  ("--min-disk-margin", "5"), ("--min-gm-db", "-3"), ("--max-gm-lower-db", "6"),
                  ("--min-pm-deg", "120"), ("--noise-std", "-1"), ("--min-decay", "inf"), ("--objective", "speed"),
                  ("--free", "wo,zeta"), ("--free", "wo,wo"), ("--free", "")):
    row(["tune", flag, bad], flag)
row("tune --emit-c {d}/f.txt", "--emit-c", files={"f.txt": ""})
row("tune --emit-c /proc/eadrc-nowhere/x", "--emit-c")
row("tune --plot {d}/t.xyz", "--plot")
row("tune --plot {d}", "--plot")
row("tune {d}/missing.toml", "FILE")
row("tune {d}", "FILE")
row("tune {d}/b.toml", "TOML", files={"b.toml": "[tune\n"})
for body, needle in (
    ("[tune]\nn_grid = 100000000", "tune.n_grid"), ("[tune]\nn_grid = 10", "tune.n_grid"),
    ("[tune]\nn_grid = 3.5", "tune.n_grid"), ("[tune]\nn_starts = 1000", "tune.n_starts"),
    ("[tune]\nn_starts = true", "tune.n_starts"), ("[tune]\nts = 1e308", "tune.ts"), ('[tune]\nts = "x"', "tune.ts"),
    ("[tune]\nfree = \"wo\"", "tune.free"), ("[tune]\nfree = [1]", "tune.free"), ('[tune]\nfree = ["zeta"]', "free"),
    ("[tune]\nwo_range = [1000, 20]", "tune.wo_range"), ("[tune]\nwo_range = [1, 1e308]", "tune.wo_range"),
    ("[tune]\nwo_range = [20]", "tune.wo_range"), ('[tune]\nwr_range = ["a", "b"]', "tune.wr_range"),
    ("[tune]\nb0_range = [0, 2]", "tune.b0_range"), ("[tune]\nw_ref = -1", "tune.w_ref"),
    ("[tune]\nw_d = 1e308", "tune.w_d"), ("[tune]\nobjective = 3", "tune.objective"),
    ('[tune]\nobjective = "speed"', "tune.objective"), ("[tune]\nbogus = 1", "tune.bogus"),
    ("[design]\nobserver = 5", "design.observer"), ('[design]\nobserver = "eso"', "design.observer"),
    ('[design]\nwc = "x"', "design.wc"), ("[design]\nwc = true", "design.wc"), ("[design]\nwr = []", "design.wr"),
    ("[design]\nwo = 1e308", "design.wo"), ("[design]\nwr = 1e308", "design.wr"), ("[design]\nb0 = 1e308", "design.b0"),
    ("[design]\nwo = nan", "design.wo"), ("[design]\nfoo = 1", "design.foo"),
    ('[design]\nobserver = "gpio"\n[tune]\nfree = ["wo", "wr"]', "tune.free"),
    ("[constraints]\nmin_disk_margin = true", "constraints.min_disk_margin"),
    ('[constraints]\nmin_pm_deg = "x"', "constraints.min_pm_deg"),
    ("[constraints]\nmin_pm_deg = 120", "constraints.min_pm_deg"), ("[constraints]\nmin_decay = nan", "min_decay"),
    ("[constraints]\nbogus = 1", "constraints.bogus"), ("[extra]\nx = 1", "[extra]"), ("design = 1", "design"),
):
    row("tune {d}/s.toml", needle, files={"s.toml": body})
row("tune --observer eso", "--observer")
# tune's design flags (--observer --wc --wo --wr --b0) override [design]; errors name the flag
for flag in ("--wc", "--wo", "--wr"):
    for bad in ("1e308", "nan", "inf", "-1", "0", "abc", "1e7", ""):
        row(["tune", flag, bad], flag)
    row(["tune", flag, bad, "{d}/s.toml"], flag, files={"s.toml": "[design]\nwc = 8.0\nwo = 150.0\nwr = 15.0\n"})
for bad in ("1e308", "-1", "0", "nan", "x", "1e16"):
    row(["tune", "--b0", bad], "--b0")
row("tune --wc 8,9", "--wc")
row("tune --wo 100,200", "--wo")
row("tune --wr 10,20", "--wr")
row("tune --observer gpio --free wo,wr", "--free")
row("tune --observer gpio --wr -3", "--wr")
row(["tune", "--free", "wo,wr", "{d}/g.toml"], "--free", files={"g.toml": '[design]\nobserver = "gpio"'})
row("tune --mat {d}/t.txt", "--mat")
row("tune --mat {d}", "--mat")                                   # a folder
row("tune --mat {d}/missing/t.mat", "--mat")
row("tune --mat /proc/eadrc-nowhere.mat", "--mat")
row("tune --mat {d}/adir.mat", "--mat", files={"adir.mat/keep": ""})
row("tune --ts 0 --mat {d}/t.mat", "--ts")                       # nothing written
# tune on any plant: [plant]/[defaults] in the TOML or --plant, not both; values the plant has no default for
TUNE_PTF = '[plant]\nkind = "tf"\nnum = [2500.0]\nden = [1.0, 50.0, 0.0]\n'
TUNE_DES = "[design]\nwc = 10.0\nwo = 100.0\nwr = 5.0\n"
TUNE_FRD = ('[plant]\nkind = "frd"\nfile = "s.csv"\nrelative_degree = 2\nintegrators = 1\n'
            "[design]\nwc = 8.0\nwo = 150.0\nwr = 15.0\nb0 = 270.0\n")
TUNE_CSV = "w,mag,phase_deg\n" + "".join(f"{10.0 ** (i / 10)},{270.0 / 10.0 ** (i / 5)},-180\n" for i in range(-10, 41))
row(["tune", "--plant", "two-mass", "{d}/p.toml"], "--plant", files={"p.toml": TUNE_PTF + TUNE_DES})
row("tune --plant two-mass", "--wc (or [design] wc), --wo (or [design] wo), --wr (or [design] wr) are required")
row("tune --plant two-mass --wc 2 --wo 40", "--wr (or [design] wr) is required")
row("tune --plant nosuch", "--plant")
for bad in ("x", "0", "nan", "inf", "1e308"):                         # the Exp1 comparison's reference amplitude
    row(f"tune --plant two-mass --amplitude {bad}", "--amplitude")
row("tune --amplitude 0.5 --no-simulate", "--amplitude sets the reference of the Exp1 comparison, which --no-simulate")
row("tune --plant {d}/p.toml --b0 270 --amplitude 0.5" + MFLAGS, "--amplitude: a measured frequency response cannot",
    files={"p.toml": MFRD, "s.csv": _ecp_sweep(0.05, 2e4)})
row("tune {d}/p.toml", "[defaults]", files={"p.toml": "[defaults]\nwc = 8.0\n"})
row("tune {d}/p.toml", "bogus", files={"p.toml": TUNE_PTF + "bogus = 1\n" + TUNE_DES})
row("tune {d}/p.toml", "den", files={"p.toml": '[plant]\nkind = "tf"\nnum = [1.0]\nden = [0.0, 1.0, 0.0]\n' + TUNE_DES})
row("tune {d}/p.toml", "design.wr", files={"p.toml": TUNE_PTF + "[design]\nwc = 10.0\nwo = 100.0\n"})
row("tune {d}/p.toml --observer eso", "--observer", files={"p.toml": TUNE_PTF + TUNE_DES})
row("tune {d}/p.toml --wo 0", "--wo", files={"p.toml": TUNE_PTF + TUNE_DES})  # the flag overrides [design]
row("tune {d}/p.toml", "w_ref", files={"p.toml": TUNE_PTF + '[design]\nobserver = "gpio"\nwc = 10.0\nwo = 100.0\n'})
row("tune {d}/p.toml", "[defaults].tune: unknown key",
    files={"p.toml": TUNE_PTF + "[defaults.tune]\nbogus = 1\n" + TUNE_DES})
row("tune {d}/f.toml --min-decay 0.2", "--min-decay", files={"f.toml": TUNE_FRD, "s.csv": TUNE_CSV})
row("tune {d}/f.toml --noise-std 1e-4", "--noise-std", files={"f.toml": TUNE_FRD, "s.csv": TUNE_CSV})
# a range names the plant's units once the plant is known (without a plant: in words, TuneSpec's message)
BUCK = "tune --plant buck-dc-motor --wc 50 --wo 2000 --wr 100"
row(f"{BUCK} --noise-std -1", "--noise-std must be in (0, 1000] rad/s, got -1")
row(f"{BUCK} --max-noise-gain-db 500", "--max-noise-gain-db must be in [-200, 200] dB re 1 V per rad/s, got 500")
row("tune --noise-std 1e-4 --max-noise-rms 0", "--max-noise-rms must be in (0, 1e+09] N m, got 0")
row("tune {d}/f.toml --objective ise", "objective", files={"f.toml": TUNE_FRD, "s.csv": TUNE_CSV})
row("tune {d}/f.toml", "w_lf", files={"f.toml": TUNE_FRD + "[tune]\nw_lf = 0.5\n", "s.csv": TUNE_CSV})
row("tune {d}/f.toml", "[plant] file", files={"f.toml": TUNE_FRD.replace("s.csv", "missing.csv")})
# tune --scenarios / [tune] scenarios, check_samples (scenario tuning needs [uncertainty])
TUNE_UNC = '[uncertainty]\nseed = 1\n"inertias[1]" = { relative = 0.25 }\n'
for bad in ("0", "65", "x", "1.5", "", "-2"):
    row(["tune", "--scenarios", bad, "{d}/u.toml"], "--scenarios", files={"u.toml": TUNE_UNC})
for bad in ("-1", "100001", "x", "2.5"):
    row(["tune", "--scenarios", "2", "--check-samples", bad, "{d}/u.toml"], "--check-samples",
        files={"u.toml": TUNE_UNC})
row("tune --scenarios 4", "--scenarios")                                  # no [uncertainty] (no file)
row("tune {d}/n.toml --scenarios 4", "[uncertainty]", files={"n.toml": "[tune]\nn_grid = 300\n"})
row("tune {d}/n.toml", "tune.scenarios", files={"n.toml": "[tune]\nscenarios = 3\n"})
row("tune --check-samples 10 {d}/u.toml", "--check-samples", files={"u.toml": TUNE_UNC})  # no scenarios
for body, needle in (("scenarios = 0", "tune.scenarios"), ("scenarios = 65", "tune.scenarios"),
                     ("scenarios = true", "tune.scenarios"), ("scenarios = 2.5", "tune.scenarios"),
                     ('scenarios = "4"', "tune.scenarios"), ("scenarios = 2\ncheck_samples = -1", "tune.check_samples"),
                     ("scenarios = 2\ncheck_samples = 1e9", "tune.check_samples"),
                     ("check_samples = 5", "tune.check_samples")):
    row("tune {d}/u.toml", needle, files={"u.toml": TUNE_UNC + "[tune]\n" + body + "\n"})
for entry, needle in (('"bogus[1]" = { relative = 0.1 }', "bogus[1]"), ('"inertias[9]" = { relative = 0.1 }',
                      "inertias[9]"), ('"stiffness[1]" = { relative = -0.1 }', "relative"),
                      ('"inertias[2]" = { uniform = [-1.0, 1.0] }', "inertias[2]")):
    row("tune {d}/u.toml --scenarios 2", needle, files={"u.toml": "[uncertainty]\n" + entry + "\n"})

# --- demo -------------------------------------------------------------------------------------------------------
row("demo --out {d}/f.txt", "--out", files={"f.txt": ""})
row("demo --out {d}/o", "--out", files={"o/tune.json/keep": ""})
row("demo --out /proc/eadrc-nowhere/x", "--out")
row("demo --bogus", "--bogus")

# --- top level --------------------------------------------------------------------------------------------------
row("frobnicate", "frobnicate")
row("", "COMMAND")


def _listing(d) -> list[str]:
    return sorted(os.path.relpath(os.path.join(r, f), d) for r, ds, fs in os.walk(d) for f in fs + ds)


def _write(d, files: dict[str, str]) -> None:
    for name, text in files.items():
        p = d / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if name.endswith("/keep") or name.endswith("keep"):
            continue
        p.write_bytes(text.encode("utf-8", "surrogateescape"))


# --- adaptive RESO: simulate --experiment exp5, codegen --adaptive, [adaptive] table -----------------------------
X5 = "simulate --experiment exp5"
for key in ("--wr-min", "--wr-max", "--rate", "--freeze-amplitude", "--gain"):
    for bad in ("nan", "-1", "0", "x", "1e308"):
        row(f"{X5} {key} {bad}", key)
        row(f"codegen --adaptive {key} {bad} --out {{d}}/c", key)
for bad in ("0", "2.5", "x", "1001"):
    row(f"{X5} --update-period {bad}", "--update-period")
    row(f"codegen --adaptive --update-period {bad} --out {{d}}/c", "--update-period")
row(f"{X5} --wr-min 20 --wr-max 10", "--wr-min must be < wr_max")
row(f"{X5} --wr-min 20 --wr-max 30", "[wr_min, wr_max]")            # the start value 2*pi*2.44 is outside
row(f"{X5} --duration 5", "--duration")
row(f"{X5} --observer gpio", "--observer")
row(f"{X5} --csv {{d}}/missing/x.csv", "--csv")                  # exp5 writes --csv and --plot now
row(f"{X5} --plot {{d}}/x.xyz", "--plot")
row(f"{X5} --plot {{d}}/x.png --csv {{d}}/x.png", "same file")
row(f"{X5} --plot {{d}}/x.png --duration 5", "--duration")            # refused before anything is written
row(f"{X5} --csv {{d}}/x.csv --wr-min 20 --wr-max 30", "[wr_min, wr_max]")
row("simulate --experiment exp1 --wr-min 5 --duration 0.5", "--wr-min")   # exp5 only
row("codegen --wr-min 5 --out {d}/c", "--wr-min")                       # needs --adaptive
row("codegen --adaptive --method euler --out {d}/c", "--adaptive")
row("codegen --adaptive --update-period 50 --out {d}/c", "update_period")  # decimated estimator too slow
row("codegen --adaptive --observer gpio --out {d}/c", "resonance")
# a range over which the frozen-wr loop is unstable somewhere: refused, nothing written
row("codegen --adaptive --wr-min 5 --wr-max 400 --update-period 1 --out {d}/c", "unstable at wr")  # high wr_max
row("codegen --adaptive --wo 30 --out {d}/c", "unstable at wr")           # small wo: unstable at the top of the range
row("codegen --config {d}/a.toml --out {d}/c", "unstable at wr", files={"a.toml": "[codegen]\nadaptive = true\n"
                                                                          "[adaptive]\nwr_min = 5.0\nwr_max = 400.0\n"
                                                                          "update_period = 1\n"})
row("codegen --config {d}/a.toml --out {d}/c", "adaptive.'bogus'", files={"a.toml": "[adaptive]\nbogus = 1\n"})
row("codegen --config {d}/a.toml --out {d}/c", "adaptive.rate", files={"a.toml": "[codegen]\nadaptive = true\n"
                                                                        "[adaptive]\nrate = -2\n"})
row("codegen --config {d}/a.toml --out {d}/c", "codegen.adaptive", files={"a.toml": "[codegen]\nadaptive = 3\n"})
row("codegen --config {d}/a.toml --out {d}/c", "adaptive.wr_min", files={"a.toml": "[adaptive]\nwr_min = 3.0\n"})


# --- robust: flags, [uncertainty], [design], [constraints], [tune] ts (all refused before any sample) -----------
RU = '[uncertainty]\nseed = 1\n"inertias[1]" = { relative = 0.2 }\n'
RB = "robust {d}/u.toml"
row("robust", "FILE.toml")
row("robust {d}/missing.toml", ("FILE: cannot read '", "missing.toml': No such file or directory"))
row(RB, ("FILE: '", "u.toml' is not valid TOML"), files={"u.toml": "[uncertainty\n"})
row(RB, "has no [uncertainty] table", files={"u.toml": "[design]\nwo = 150\n"})
row(RB, "unknown section [bogus]", files={"u.toml": RU + "[bogus]\nx = 1\n"})
row(RB, "design.bogus", files={"u.toml": RU + "[design]\nbogus = 1\n"})
row(RB, "design.wo", files={"u.toml": RU + '[design]\nwo = "x"\n'})
row(RB, "design.wo", files={"u.toml": RU + "[design]\nwo = -5\n"})
row(RB, "design.observer", files={"u.toml": RU + '[design]\nobserver = "eso"\n'})
row(RB, "constraints.bogus", files={"u.toml": RU + "[constraints]\nbogus = 1\n"})
row(RB, "constraints.min_disk_margin", files={"u.toml": RU + "[constraints]\nmin_disk_margin = 3.0\n"})
row(RB, "constraints.min_disk_margin", files={"u.toml": RU + '[constraints]\nmin_disk_margin = "x"\n'})
row(RB, "tune.ts", files={"u.toml": RU + "[tune]\nts = -1.0\n"})
row(RB, "[defaults] in", files={"u.toml": RU + "[defaults]\nwc = 8.0\n"})
row(RB + " --plant two-mass", "the plant is given twice",
    files={"u.toml": RU + '[plant]\nkind = "chain"\ninertias = [1.0, 1.0]\nstiffness = [1.0]\n'})
for bad in ("0", "-1", "x", "1.5", "", "10000001"):
    row(["robust", "{d}/u.toml", "--samples", bad], "--samples", files={"u.toml": RU})
for bad in ("0", "x", "100001"):
    row(["robust", "{d}/u.toml", "--batch", bad], "--batch", files={"u.toml": RU})
for bad in ("0", "x", "257", "-2"):
    row(["robust", "{d}/u.toml", "--workers", bad], "--workers", files={"u.toml": RU})
row(RB + " --workers 2 --scheduler tcp://127.0.0.1:1", "exclude each other", files={"u.toml": RU})
row(["robust", "{d}/u.toml", "--scheduler", ""], "--scheduler", files={"u.toml": RU})
row(["robust", "{d}/u.toml", "--scheduler", "tcp://a b"], "--scheduler", files={"u.toml": RU})
for bad in ("nan", "-1e-3", "0", "x", "11"):
    row(["robust", "{d}/u.toml", "--ts", bad], "--ts", files={"u.toml": RU})
row(RB + " --ts 0.2", "wo*ts", files={"u.toml": RU})
row(RB + " --duration 5", "--duration needs --simulate", files={"u.toml": RU})
for bad in ("-1", "0", "x", "nan"):
    row(["robust", "{d}/u.toml", "--simulate", "--duration", bad], "--duration", files={"u.toml": RU})
row(RB + " --plot {d}/x.xyz", "--plot", files={"u.toml": RU})
row(RB + " --out {d}/x.txt", "--out: the file name must end in .jsonl", files={"u.toml": RU})
row(RB + " --out {d}/missing/x.jsonl", "--out", files={"u.toml": RU})
row(RB + " --out {d}/x.jsonl --plot {d}/x.png --samples 0", "--samples", files={"u.toml": RU})  # nothing written
row(RB + " --wo nan", "--wo", files={"u.toml": RU})
row(RB + " --observer eso", "--observer", files={"u.toml": RU})
row(RB + " --bogus", "--bogus", files={"u.toml": RU})
for entry, needle in (
    ('"bogus[1]" = { relative = 0.1 }', "unknown parameter 'bogus[1]'"),
    ('"J1" = { relative = 0.1 }', "unknown parameter 'J1'"),
    ('"inertias[4]" = { relative = 0.1 }', "'inertias[4]': index out of range"),
    ('"inertias[1]" = { relative = -0.1 }', "'inertias[1]': relative must be >= 0"),
    ('"inertias[1]" = { relative = 1.2 }', "'inertias[1]': the lower bound"),
    ('"stiffness[1]" = { uniform = [1.5, 0.9] }', "'stiffness[1]': uniform = [lo, hi] needs lo <= hi"),
    ('"stiffness[1]" = { uniform = [-0.5, 0.9] }', "'stiffness[1]': the lower bound -0.5 allows a non-physical"),
    ('"stiffness[1]" = { uniform = [0.9] }', "'stiffness[1]': uniform must be a list of two numbers"),
    ('"damping[3]" = { normal = [0.0015, -0.0003] }', "'damping[3]': normal = [mean, std] needs std >= 0"),
    ('"stiffness[2]" = { normal = [-1.0, 0.1] }', "'stiffness[2]': the mean -1 allows a non-physical value"),
    ('"stiffness[2]" = { gamma = 1.0 }', "'stiffness[2]' must be a table with one of relative, uniform, normal"),
    ('"stiffness[2]" = 0.1', "'stiffness[2]' must be a table with one of"),
    ('seed = -1\n"inertias[1]" = { relative = 0.1 }', "[uncertainty] seed must be an integer >= 0"),
    ('seed = 1.5\n"inertias[1]" = { relative = 0.1 }', "[uncertainty] seed must be an integer >= 0"),
    ("seed = 1", "[uncertainty] names no parameter"),
):
    row(RB, needle, files={"u.toml": "[uncertainty]\n" + entry + "\n"})
row(RB + " --plant two-mass --wc 20 --wo 600 --wr 300", "'inertias[3]': index out of range, inertias has 2 values",
    files={"u.toml": '[uncertainty]\n"inertias[3]" = { relative = 0.1 }\n'})
row(RB + " --plant buck-dc-motor --wc 50 --wo 2000 --observer gpio", "'den[1]': the range [-0.5, 2.5] allows 0",
    files={"u.toml": '[uncertainty]\n"den[1]" = { relative = 1.5 }\n'})
row(RB + " --plant buck-dc-motor --wc 50 --wo 2000 --observer gpio", "unknown parameter 'inertias[1]' of a tf plant",
    files={"u.toml": RU})


# --- one rule for every TOML file: a string where a number is expected is refused, naming the key -------------
STR = "got the string"
for body, needle in (('[tune]\nn_starts = "4"', "tune.n_starts"), ('[tune]\nts = "1e-3"', "tune.ts"),
                     ('[tune]\nn_grid = "300"', "tune.n_grid"), ('[tune]\nw_ref = "10"', "tune.w_ref"),
                     ('[tune]\nwo_range = ["50", "500"]', "tune.wo_range[0]"), ('[design]\nwc = "8"', "design.wc"),
                     ('[design]\nwr = [15.0, "16"]', "design.wr"), ('[constraints]\nmin_pm_deg = "30"',
                                                                   "constraints.min_pm_deg")):
    row("tune {d}/s.toml", (needle, STR), files={"s.toml": body + "\n"})
for body, needle in (('[tune]\nts = "1e-3"', "tune.ts"), ('[design]\nwo = "150"', "design.wo"),
                     ('[design]\nb0 = "270"', "design.b0")):
    row(RB, (needle, STR), files={"u.toml": RU + body + "\n"})
for entry, needle in (('"inertias[1]" = { relative = "0.2" }', "'inertias[1]' relative"),
                      ('"inertias[1]" = { uniform = ["0.003", 0.004] }', "'inertias[1]' uniform[1]"),
                      ('"inertias[1]" = { normal = [0.0037, "0.0003"] }', "'inertias[1]' normal[2]")):
    row(RB, (needle, STR), files={"u.toml": "[uncertainty]\n" + entry + "\n"})
for body, needle in (('ts = "1e-3"', "--config: ts"), ('umax = "2"', "--config: umax"), ('e_max = "10"', "e_max"),
                     ('[codegen]\numin = "-2"', "codegen.umin"), ('[design]\nwo = "150"', "design.wo"),
                     ('[design]\nwr = ["15"]', "design.wr"), ('b0 = "270"', "b0"),
                     ('[codegen]\nadaptive = true\n[adaptive]\nrate = "20"', "adaptive.rate"),
                     ('[codegen]\nadaptive = true\n[adaptive]\nupdate_period = "10"', "adaptive.update_period")):
    row("codegen --config {d}/c.toml --out {d}/c", (needle, STR), files={"c.toml": body + "\n"})
PCH2 = PCHAIN + "inertias = [0.0037, 0.0011]\nstiffness = [1.3]\n"
for text, needle in ((PCHAIN + 'inertias = ["0.0037", 0.0011]\nstiffness = [1.3]\n', "[plant] inertias[1]"),
                     (PCHAIN + 'inertias = [0.0037, 0.0011]\nstiffness = ["1.3"]\n', "[plant] stiffness[1]"),
                     (PCH2 + 'input_limit = "2"\n', "[plant] input_limit"),
                     (PCH2 + 'damping = ["0.002", 0.001]\n', "[plant] damping[1]"),
                     (PCH2 + 'coulomb = ["0.01", 0.0]\n', "[plant] coulomb[1]"),
                     (PCH2 + 'measuring_range = "10"\n', "[plant] measuring_range"),
                     (PTF + 'num = ["2500"]\nden = [1.0, 50.0, 0.0]\n', "[plant] num[1]"),
                     (PTF + 'num = [2500.0]\nden = [1.0, "50", 0.0]\n', "[plant] den[2]"),
                     (PCH2 + '[defaults]\nwc = "8"\n', "[defaults] wc"),
                     (PCH2 + '[defaults]\nwr = ["15"]\n', "[defaults] wr[1]"),
                     (PCH2 + '[defaults]\nreference_amplitude = "0.5"\n', "[defaults] reference_amplitude"),
                     (PCH2 + '[defaults]\nreference_hz = "2"\n', "[defaults] reference_hz"),
                     (PCH2 + '[defaults]\nload = "0.2"\n', "[defaults] load"),
                     (PCH2 + '[defaults.tune]\nwo_range = ["50", 500]\n', "[defaults].tune wo_range[1]"),
                     (PCH2 + '[defaults.tune]\nw_ref = "10"\n', "[defaults].tune w_ref")):
    row("margins --plant {d}/p.toml --wc 8 --wo 150 --wr 15", (needle, STR), files={"p.toml": text})
for bad in ("5", '""', '"x*/y"', '"' + "x" * 41 + '"'):  # the start design's name: 1-40 printable characters
    row("margins --plant {d}/p.toml --wc 8 --wo 150 --wr 15", "[defaults] design_label must be a short name (1-40",
        files={"p.toml": PCH2 + f"[defaults]\ndesign_label = {bad}\n"})


# --- an error comes alone: every design of a command is checked before any warning is printed ------------------
row("simulate --experiment exp2 --wr 3000 --duration 1", "wr = 3300 rad/s must be below the Nyquist")  # 110 % wr
row("simulate --experiment exp4 --wo 16000 --wc 300 --duration 1", "wo*ts must be <= 20")  # 133 % wo; 100 % warns
row("margins --plant {d}/p.toml --b0 270 --wc 10 --wo 5,150" + MFLAGS.replace(" --wc 8 --wo 150", ""),
    "top of the measured band", files={"p.toml": MFRD, "s.csv": _ecp_sweep(0.05, 100.0)})  # wo 5 <= wc 10 warns
row(f"{CG} --wc 200 --wo 150 --allow-unstable --wr-min 5", "--wr-min needs --adaptive")      # written: it warns


# --- an output directory may be created, but not its missing parents (as --csv and --plot refuse them) ----------
PARENT = "parent directory"
row("codegen --out {d}/missing/dir/x", ("--out", PARENT))
row("codegen --out {d}/missing/x --config {d}/c.toml", ("--out", PARENT), files={"c.toml": "wo = 150.0\n"})
row("tune --emit-c {d}/missing/x --no-simulate", ("--emit-c", PARENT))
row("demo --out {d}/missing/x", ("--out", PARENT))
row("codegen --out {d}/f.txt/x", ("--out", "is not a directory"), files={"f.txt": "x"})


# --- a message names its place: the file (and the column and line of a CSV); a missing file reads the same ------
NOFILE = "cannot read '"
for argv, name in (("tune {d}/x.toml", "FILE"), ("robust {d}/x.toml", "FILE"), ("codegen --config {d}/x.toml",
                   "--config"), ("margins --plant {d}/x.toml", "--plant"), ("derive --plant {d}/x.toml", "--plant"),
                   ("simulate --experiment exp1 --plant {d}/x.toml", "--plant"),
                   ("identify {d}/x.toml --column a --fs 1", "FILE")):
    row(argv, (f"{name}: {NOFILE}", "x.toml': No such file or directory"))
    row(argv.replace("x.toml", "dir.toml"), (f"{name}: {NOFILE}", "dir.toml': Is a directory"),
        files={"dir.toml/keep": ""})
row("margins --plant {d}/p.toml --b0 270" + MFLAGS, ("[plant] file: cannot read '", "none.csv': No such file"),
    files={"p.toml": MFRD.replace("s.csv", "none.csv")})
row("tune {d}/p.toml", ("[plant] file: cannot read '", "none.csv': No such file"),
    files={"p.toml": MFRD.replace("s.csv", "none.csv")})
SIG_NAN = "t,a\n" + "".join(f"{k / 1000},{'nan' if k == 7 else np.sin(k)}\n" for k in range(64))
row("identify {d}/s.csv --column a", ("s.csv line 9: column 'a' holds 'nan'", "finite"), files={"s.csv": SIG_NAN})
row("identify {d}/s.csv --column a --fs 1000", "s.csv line 9: column 'a'", files={"s.csv": SIG_NAN})
row("identify {d}/m.csv --column a --run B", "m.csv line 69: column 'a' holds 'inf'",
    files={"m.csv": "run,t,a\n" + "".join(f"{r},{k / 1000},{'inf' if (r, k) == ('B', 3) else np.sin(k)}\n"
                                           for r in "AB" for k in range(64))})
row("margins --plant {d}/p.toml --b0 270" + MFLAGS, "s.csv line 4, column 'mag': 'nan' is not finite",
    files={"p.toml": MFRD, "s.csv": "w,mag,phase_deg\n1,1,0\n2,1,0\n3,nan,0\n"})


@pytest.mark.parametrize("argv, kind, needle, files", ROWS, ids=[f"{i}:{' '.join(r[0])[:60]}" for i, r in
                                                                 enumerate(ROWS)])
def test_bad_input(tmp_path, capsys, argv, kind, needle, files):
    _write(tmp_path, files)
    before = _listing(tmp_path)
    argv = [a.replace("{d}", str(tmp_path)) for a in argv]
    rc = main(argv)
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert "Traceback" not in err
    assert len(lines) == 1, err
    assert all(n in lines[0] for n in ((needle,) if isinstance(needle, str) else needle)), err
    if kind == E:
        assert rc == 2 and lines[0].startswith("eadrc: error: "), err
        assert _listing(tmp_path) == before  # no file left behind
    else:
        assert rc == 0 and lines[0].startswith("eadrc: warning: "), err
        assert not [f for f in _listing(tmp_path) if ".tmp" in f]


def test_the_table_is_large_enough():
    assert len(ROWS) >= 150


@pytest.mark.parametrize("exc", [RuntimeError("boom"), np.linalg.LinAlgError("SVD did not converge"),
                                 ValueError("a library bug, not bad input")])
def test_internal_error_is_exit_1_one_line_and_traceback_with_debug(monkeypatch, capsys, exc):
    import eadrc.commands.margins as margins_cmd

    def broken(args):
        raise exc

    monkeypatch.setattr(margins_cmd, "run", broken)
    assert main(["margins"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("eadrc: internal error: ") and type(exc).__name__ in err
    assert "Traceback" not in err
    assert main(["--debug", "margins"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and err.splitlines()[-1].startswith("eadrc: internal error: ")


def test_simulate_knows_the_experiments_and_their_default_duration():
    from eadrc.analysis.time import experiments

    from eadrc.commands import simulate

    assert simulate.EXPERIMENT_NAMES == (*experiments.EXPERIMENTS, "exp5")  # exp5: eadrc.analysis.time.adaptive
    assert simulate.DEFAULT_DURATION == experiments.DEFAULT_DURATION


def test_outputs_are_renamed_at_the_end_and_removed_on_error(tmp_path):
    from eadrc.cli import Outputs

    with Outputs() as out:
        out.stage(tmp_path / "new" / "a.txt").write_text("a")
        assert not (tmp_path / "new" / "a.txt").exists()
    assert (tmp_path / "new" / "a.txt").read_text() == "a"
    with pytest.raises(RuntimeError), Outputs() as out:
        out.stage(tmp_path / "other" / "b.txt").write_text("b")
        raise RuntimeError
    assert sorted(os.listdir(tmp_path)) == ["new"] and os.listdir(tmp_path / "new") == ["a.txt"]


def test_toml_false_switches_a_constraint_off(tmp_path):
    import argparse

    from eadrc.commands.tune import build

    f = tmp_path / "s.toml"
    f.write_text("[constraints]\nmax_noise_gain_db = false\nmin_disk_margin = 0.5\n")
    args = argparse.Namespace(file=str(f), **{k: None for k in (
        "min_disk_margin", "min_gm_db", "max_gm_lower_db", "min_pm_deg", "noise_std", "max_noise_rms",
        "max_noise_gain_db", "min_decay", "ts", "free", "objective", "starts")})
    job = build(args)
    assert job.spec.max_noise_gain_db is None and job.spec.min_disk_margin == 0.5
    f.write_text('[design]\nobserver = "gpio"\n')  # GPIO has no wr: its default free parameters are wo alone
    job = build(args)
    assert job.spec.free == ("wo",) and job.design.observer.name == "gpio"


def test_margins_method_euler_differs_from_zoh(capsys):
    import json

    rows = {}
    for m in ("zoh", "euler"):
        assert main(["margins", "--json", "--ts", "1e-3", "--method", m, "--wo", "100"]) == 0
        rows[m] = json.loads(capsys.readouterr().out)["rows"][0]
    assert rows["zoh"]["stable"] and rows["euler"]["stable"]
    assert rows["zoh"]["pm_deg"] != pytest.approx(rows["euler"]["pm_deg"], rel=1e-6)



# --- the library (Python calls): one-line InputError naming the parameter ----------------------------------------
def _frd_design():
    import control
    from eadrc.design import Design, Plant

    Design(plant=control.frd(Plant().state_space(), np.logspace(-1, 3, 50)))


def _tune(*args):
    from eadrc.analysis import tune

    tune(*args)


def _design():
    from eadrc.design import Design

    return Design()


def _spec():
    from eadrc.analysis import TuneSpec

    return TuneSpec()


PY_ROWS = [
    (_frd_design, (), r"from_control\(frd, relative_degree=\.\.\., integrators=\.\.\.\)"),
    (_tune, ("reso",), r"^tune: spec must be a TuneSpec \(or give the Design first: tune\(design, spec\)\)"),
    (lambda: _tune(_spec(), _spec()), (), r"^tune: design= must be a Design"),
    (lambda: _tune(_design(), _design()), (), r"^tune: spec must be a TuneSpec"),
]


@pytest.mark.parametrize("fn, args, pattern", PY_ROWS, ids=range(len(PY_ROWS)))
def test_bad_python_input(fn, args, pattern):
    from eadrc.design import InputError

    with pytest.raises(InputError, match=pattern) as exc:
        fn(*args)
    assert "\n" not in str(exc.value)
