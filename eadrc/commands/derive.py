"""``eadrc derive``: symbolic matrices, characteristic polynomial and closed-form gains of an observer."""

from __future__ import annotations

import json

import sympy as sp

from eadrc.cli import parse_int
from eadrc.design import ObserverStructure, controller_tf_symbolic
from eadrc.design.limits import check

PRESETS = {"reso": (2, 1, 1, "error"), "gpio": (2, 3, 0, "error"), "eso": (2, 1, 0, "output")}


def register(sub) -> None:
    """Add the ``derive`` subcommand to ``sub``."""
    p = sub.add_parser("derive", help="symbolic observer matrices, char. polynomial and gains")
    p.add_argument("--observer", choices=tuple(PRESETS), default="reso", help="family preset (default reso)")
    p.add_argument("--plant-order", default=None, metavar="N", help="plant order n in [1, 8]")
    p.add_argument("--poly-order", default=None, metavar="M", help="polynomial extended states m in [1, 8]")
    p.add_argument("--harmonics", default=None, metavar="K", help="resonant frequencies K in [0, 8]")
    p.add_argument("--format", choices=("text", "latex", "json"), default="text")
    # the numeric design of the structure (JSON "discrete", --mat): the paper's hand tuning unless given
    p.add_argument("--wc", default=None, help="numeric design: controller bandwidth [rad/s] (default 8)")
    p.add_argument("--wo", default=None, help="numeric design: observer bandwidth [rad/s] (default 150)")
    p.add_argument("--wr", default=None, help="numeric design: resonant frequencies [rad/s], comma list, one per "
                   "harmonic (default 2π·2.44 for one)")
    p.add_argument("--b0", default=None, help="numeric design: input gain b_0 (default 1/J1 of the ECP 205a)")
    p.add_argument("--ts", default=None, help="numeric design: sampling time [s] (default 0.001), ZOH")
    p.add_argument("--mat", default=None, metavar="FILE",
                   help="write the numeric discrete controller (Ad, Bd, Lc, Kw, kx, limits, gains L, k) to a "
                        "MATLAB .mat file")
    p.set_defaults(func=run)


def structure_from_args(args) -> ObserverStructure:
    """The family member the flags describe: the preset of ``--observer`` with the orders overridden."""
    n, m, k, kind = PRESETS[args.observer]
    n = n if args.plant_order is None else parse_int("--plant-order", args.plant_order, "plant_order")
    m = m if args.poly_order is None else parse_int("--poly-order", args.poly_order, "poly_order")
    k = k if args.harmonics is None else parse_int("--harmonics (n_resonances)", args.harmonics, "harmonics")
    if kind == "output":
        check("eso_order", n + m, f"the observer order n + m (--plant-order {n}, --poly-order {m})")
    else:
        check("derive_order", n + m + 2 * k, f"the observer order n + m + 2K (--plant-order {n}, --poly-order {m}, "
                                             f"--harmonics {k})")
    return ObserverStructure(n=n, m=m, n_resonances=k, kind=kind)


def derivation(structure: ObserverStructure) -> dict:
    """The derivation as plain data (SymPy objects), shared by the three output formats."""
    mats = structure.matrices
    out = {
        "observer": structure.name,
        "n": structure.n,
        "m": structure.m,
        "harmonics": structure.n_resonances,
        "kind": structure.kind,
        "states": list(structure.state_names),
        "A": mats.A,
        "b": mats.b,
        "C": mats.C,
        "E": mats.E,
        "gain_symbols": list(structure.gain_symbols),
        "gains": list(structure.gains()),
        "char_poly": sp.collect(structure.char_poly(), sp.Symbol("s")),
    }
    tf = controller_tf_symbolic(structure)
    out["Gc_num"], out["Gc_den"] = tf.num, tf.den_factors
    used = set()
    for v in out.values():
        if isinstance(v, sp.Basic):
            used |= v.free_symbols
        elif isinstance(v, list):
            for x in v:
                if isinstance(x, sp.Basic):
                    used |= x.free_symbols
    out["symbols"] = sorted(str(x) for x in used)
    return out


def _to_json(d: dict) -> dict:
    def conv(v):
        if isinstance(v, sp.MatrixBase):
            return [[str(x) for x in v.row(i)] for i in range(v.rows)]
        if isinstance(v, sp.Basic):
            return str(v)
        if isinstance(v, list):
            return [conv(x) for x in v]
        return v

    return {k: conv(v) for k, v in d.items()}


def run(args) -> int:
    """Print the symbolic derivation of the chosen observer; returns the exit code."""
    structure = structure_from_args(args)
    mat = _mat_path(args)
    dd, which = numeric_design(args, structure) if args.format == "json" or mat is not None else (None, "")
    d = derivation(structure)
    if mat is not None:
        from eadrc.cli import Outputs
        from eadrc.export import discrete_document, write_mat

        with Outputs() as staged:
            write_mat(staged.stage(mat), discrete_document(dd))
    if args.format == "json":
        from eadrc.export import derive_document

        print(json.dumps(derive_document(_to_json(d), dd, which), indent=2))
        return 0
    latex = args.format == "latex"
    fmt = sp.latex if latex else (lambda x: sp.pretty(x, num_columns=TEXT_COLUMNS))
    print(f"observer {d['observer']} (n={d['n']}, m={d['m']}, K={d['harmonics']}, {d['kind']}-based)")
    print("states: " + ", ".join(d["states"]))
    for key in ("A", "b", "C", "E"):
        if latex or d[key].cols > 1:
            print(f"{key} =\n{fmt(d[key])}")
        else:  # a column as a transposed row: one line instead of 2N − 1
            print(f"{key} = transpose of\n{fmt(d[key].T)}")
    if latex:
        print(f"det(sI - H) =\n{fmt(d['char_poly'])}")
    else:
        print("det(sI - H), by power of s:")
        print("\n".join(by_power(d["char_poly"])))
    print("gains for (s + omega_o)^N:")
    for sym, g in zip(d["gain_symbols"], d["gains"], strict=True):
        print(f"  {sym} = {sp.latex(g) if latex else _shorter(g)}")
    if latex:
        print(f"Gc(s) numerator =\n{fmt(d['Gc_num'])}")
        print(f"Gc(s) denominator =\n{fmt(d['Gc_den'])}")
        print(f"Gc(s) factored =\n{sp.latex(sp.factor(d['Gc_num'], _S) / sp.factor(d['Gc_den'], _S))}")
    else:
        print("Gc(s) = numerator / denominator, factored (a factor of degree > 2 by power of s):")
        print("\n".join(factored("numerator", d["Gc_num"]) + factored("denominator", d["Gc_den"])))
    return 0


TEXT_COLUMNS = 160
"""Width of the text format's pretty-printed matrices (SymPy wraps at 80 columns otherwise)."""

_S = sp.Symbol("s")


def _shorter(expr: sp.Expr) -> str:
    """``expr`` as text, factored when that is shorter."""
    plain, fac = str(expr), str(sp.factor(expr))
    return fac if len(fac) < len(plain) else plain


def by_power(poly: sp.Expr, indent: str = "  ") -> list[str]:
    """One line per power of s, highest first: ``s^k: <coefficient>`` (each coefficient factored when shorter)."""
    p = sp.Poly(sp.expand(poly), _S)
    return [f"{indent}s^{k}: {_shorter(c)}" for (k,), c in p.terms()]


def factored(name: str, poly: sp.Expr) -> list[str]:
    """``name = c·F1^k1·F2…`` from ``sympy.factor_list`` over the other symbols; factors of degree <= 2 in s inline,
    longer ones named ``P1, P2, …`` and listed :func:`by_power`."""
    const, factors = sp.factor_list(sp.expand(poly), _S)
    parts = [] if const == 1 else [str(const)]
    long: list[tuple[str, sp.Expr]] = []
    for f, k in factors:
        if sp.degree(f, _S) <= 2:
            text = str(f) if f.is_Symbol else f"({f})"
        else:
            text = f"P{len(long) + 1}"
            long.append((text, f))
        parts.append(text if k == 1 else f"{text}**{k}")
    if parts == ["P1"]:  # no factor found
        f = long[0][1]
        return [f"  {name} (no factor found; degree {sp.degree(f, _S)} in s), by power of s:", *by_power(f, "    ")]
    lines = [f"  {name} = {'*'.join(parts) or '1'}"]
    for label, f in long:
        lines.append(f"    {label} (degree {sp.degree(f, _S)} in s), by power of s:")
        lines += by_power(f, indent="      ")
    return lines


NUMERIC_FLAGS = ("wc", "wo", "wr", "b0", "ts")
"""The flags of the numeric design (``discrete`` of the JSON document, ``--mat``)."""


def _mat_path(args):
    """The checked ``--mat`` file (a ``.mat`` name), or None."""
    from eadrc.cli import CliError, Outputs

    if getattr(args, "mat", None) is None:
        return None
    path = Outputs.file("--mat", args.mat)
    if path.suffix.lower() != ".mat":
        raise CliError(f"--mat: the file name must end in .mat, got {args.mat!r}")
    return path


def numeric_design(args, structure: ObserverStructure):
    """The discrete controller of ``structure`` with the numeric flags (default: the paper's hand tuning, ωc = 8,
    ωo = 150, ωr = 2π·2.44 rad/s for one harmonic, b0 = 1/J1 of the ECP 205a, ZOH at Ts = 1 ms) and a sentence
    saying which design it is.

    Returns ``(None, reason)`` when the structure has no numeric design (an output-based ESO; several harmonics
    without ``--wr``) and neither a numeric flag nor ``--mat`` asks for one; raises :class:`~eadrc.cli.CliError`
    naming the flag when they do.
    """
    from eadrc.cli import CliError, InputError, parse_float_list, parse_number, warn_unstable
    from eadrc.design import Design

    asked = getattr(args, "mat", None) is not None or any(getattr(args, k, None) is not None for k in NUMERIC_FLAGS)
    wc = 8.0 if args.wc is None else parse_number("--wc", args.wc, "frequency")
    wo = 150.0 if args.wo is None else parse_number("--wo", args.wo, "frequency")
    wr = None if args.wr is None else tuple(parse_float_list("--wr", args.wr, key="frequency"))
    b0 = None if args.b0 is None else parse_number("--b0", args.b0, "b0")
    ts = 1e-3 if args.ts is None else parse_number("--ts", args.ts, "ts")
    try:
        if structure.kind == "error" and structure.n_resonances > 1 and wr is None:
            raise InputError(f"--wr must give {structure.n_resonances} resonant frequencies (one per harmonic)")
        if wr is not None and len(wr) != structure.n_resonances:
            raise InputError(f"--wr must have {structure.n_resonances} values for observer {structure.name} "
                             f"(--harmonics), got {len(wr)}")
        dd = Design(observer=structure, wc=wc, wo=wo, wr=wr, b0=b0).discretize(ts)
    except InputError as exc:
        if asked:
            raise CliError(f"derive: no numeric design for observer {structure.name}: {exc}") from None
        return None, f"none: {exc}"
    if asked:
        warn_unstable(dd)
    d = dd.design
    wr_text = ", ".join(f"{w:g}" for w in d.wr) or "-"
    source = "the flags" if asked else "the paper's hand tuning"
    return dd, (f"{structure.name}: wc={d.wc:g}, wo={d.wo:g}, wr=[{wr_text}] rad/s, b0={d.b0:g}, ECP 205a plant, "
                f"ZOH at ts={dd.ts:g} s ({source}; "
                "--wc --wo --wr --b0 --ts set it)")
