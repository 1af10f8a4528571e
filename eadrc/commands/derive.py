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
    d = derivation(structure)
    if args.format == "json":
        print(json.dumps(_to_json(d), indent=2))
        return 0
    fmt = sp.latex if args.format == "latex" else sp.pretty
    print(f"observer {d['observer']} (n={d['n']}, m={d['m']}, K={d['harmonics']}, {d['kind']}-based)")
    print("states: " + ", ".join(d["states"]))
    for key in ("A", "b", "C", "E"):
        print(f"{key} =\n{fmt(d[key])}")
    print(f"det(sI - H) =\n{fmt(d['char_poly'])}")
    print("gains for (s + omega_o)^N:")
    for sym, g in zip(d["gain_symbols"], d["gains"], strict=True):
        print(f"  {sym} = {sp.latex(g) if args.format == 'latex' else g}")
    print(f"Gc(s) numerator =\n{fmt(d['Gc_num'])}")
    print(f"Gc(s) denominator =\n{fmt(d['Gc_den'])}")
    return 0
