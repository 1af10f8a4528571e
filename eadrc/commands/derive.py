"""``eadrc derive``: symbolic matrices, characteristic polynomial and closed-form gains of an observer, and the
plant's transfer function.

The plant (``--plant``, default the ECP 205a) sets the observer's plant order n (its relative degree; an explicit
``--plant-order`` that differs is an error naming both, unless no ``--plant`` is given: then the structure alone is
derived, without a plant) and the numeric design's defaults. A chain's transfer function θ_sensor/τ is derived
symbolically (:meth:`~eadrc.design.plants.Chain.derivation`, up to ``SYMBOLIC_DISCS`` discs) and shown with the
plant's numbers; a tf plant's is the given one, a zpk or ss plant's its expansion; a measured (frd) response has
none.
"""

from __future__ import annotations

import json

import sympy as sp

from eadrc.cli import add_plant_flag, parse_int
from eadrc.design import ObserverStructure
from eadrc.design.controller import derivation
from eadrc.design.limits import check
from eadrc.design.printing import TEXT_COLUMNS, S, by_power, factored, poly_text, shorter

PRESETS = {"reso": (2, 1, 1, "error"), "gpio": (2, 3, 0, "error"), "eso": (2, 1, 0, "output")}


def register(sub) -> None:
    """Add the ``derive`` subcommand to ``sub``."""
    p = sub.add_parser("derive", help="symbolic observer matrices, char. polynomial and gains")
    add_plant_flag(p)
    p.add_argument("--observer", choices=tuple(PRESETS), default="reso", help="family preset (default reso)")
    p.add_argument("--plant-order", default=None, metavar="N", help="plant order n in [1, 8] (default: the plant's "
                   "relative degree, 2 for the ECP 205a; with --plant it must equal it)")
    p.add_argument("--poly-order", default=None, metavar="M", help="polynomial extended states m in [1, 8]")
    p.add_argument("--harmonics", default=None, metavar="K", help="resonant frequencies K in [0, 8]")
    p.add_argument("--format", choices=("text", "latex", "json"), default="text")
    # the numeric design of the structure (JSON "discrete", --mat): the paper's hand tuning unless given
    p.add_argument("--wc", default=None, help="numeric design: controller bandwidth [rad/s] (default: the plant's, 8 "
                   "for the ECP 205a)")
    p.add_argument("--wo", default=None, help="numeric design: observer bandwidth [rad/s] (default: the plant's, 150 "
                   "for the ECP 205a)")
    p.add_argument("--wr", default=None, help="numeric design: resonant frequencies [rad/s], comma list, one per "
                   "harmonic (default: the plant's, 2π·2.44 for one with the ECP 205a)")
    p.add_argument("--b0", default=None, help="numeric design: input gain b_0 (default: the plant's high-frequency "
                   "gain, 1/J1 for the ECP 205a)")
    p.add_argument("--ts", default=None, help="numeric design: sampling time [s] (default 0.001), ZOH")
    p.add_argument("--mat", default=None, metavar="FILE",
                   help="write the numeric discrete controller (Ad, Bd, Lc, Kw, kx, limits, gains L, k) to a "
                        "MATLAB .mat file")
    p.set_defaults(func=run)


def structure_from_args(args, plant=None) -> ObserverStructure:
    """The family member the flags describe: the preset of ``--observer`` with the orders overridden; the plant
    order n is ``plant``'s relative degree unless ``--plant-order`` gives it (then it must equal that degree when
    ``--plant`` named the plant)."""
    _, m, k, kind = PRESETS[args.observer]
    rd = PRESETS[args.observer][0] if plant is None else plant.relative_degree
    n = rd if args.plant_order is None else parse_int("--plant-order", args.plant_order, "plant_order")
    if n != rd and getattr(args, "plant", None) is not None:
        from eadrc.cli import CliError

        raise CliError(f"--plant-order {n} differs from the relative degree {rd} of the plant {args.plant!r} (the "
                       "observer's plant order n must equal it; omit --plant-order)")
    m = m if args.poly_order is None else parse_int("--poly-order", args.poly_order, "poly_order")
    k = k if args.harmonics is None else parse_int("--harmonics (n_resonances)", args.harmonics, "harmonics")
    if kind == "output":
        check("eso_order", n + m, f"the observer order n + m (--plant-order {n}, --poly-order {m})")
    else:
        check("derive_order", n + m + 2 * k, f"the observer order n + m + 2K (--plant-order {n}, --poly-order {m}, "
                                             f"--harmonics {k})")
    return ObserverStructure(n=n, m=m, n_resonances=k, kind=kind)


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


def plant_lines(pd: dict, plant, latex: bool) -> list[str]:
    """The text (or LaTeX) lines of the plant's :meth:`~eadrc.design.plants.PlantBase.derivation`."""
    y, u = plant.output_unit, plant.input_unit
    lines = [f"plant ({pd['kind']}): {pd['name']} in {y} per {u}: {pd['note']}"]
    if pd["num_symbolic"] is not None:
        if latex:
            lines += [f"N(s) =\n{sp.latex(pd['num_symbolic'])}", f"D(s) =\n{sp.latex(pd['den_symbolic'])}"]
        else:
            lines += ["N(s), by power of s:", *by_power(pd["num_symbolic"]), "D(s), by power of s:",
                      *by_power(pd["den_symbolic"])]
        used = {str(x) for x in (pd["num_symbolic"].free_symbols | pd["den_symbolic"].free_symbols)}
        lines.append("with " + ", ".join(f"{k} = {v:g}" for k, v in pd["values"].items() if k in used) + " (SI):")
    if pd["num"] is not None:
        lines += [f"  N(s) = {poly_text(pd['num'])}", f"  D(s) = {poly_text(pd['den'])}"]
    return lines


def _plant_json(pd: dict) -> dict:
    out = dict(pd)
    for key in ("num_symbolic", "den_symbolic"):
        out[key] = None if pd[key] is None else str(pd[key])
    return out


PLANT_UNITS = {"plant_model.num": "coefficients of s^k, highest power first; num/den in {y} per {u}",
               "plant_model.den": "coefficients of s^k, highest power first",
               "plant_model.values": "SI: J_i kg m^2, kappa_i N m/rad, c_i and d_i N m s/rad"}
"""Units of the ``plant_model`` entries of the JSON document (templates in the plant's units)."""


def run(args) -> int:
    """Print the symbolic derivation of the chosen observer and the plant's transfer function; returns the exit
    code."""
    from eadrc.cli import plant_from_args

    plant = plant_from_args(args)
    structure = structure_from_args(args, plant)
    if structure.n != plant.relative_degree:  # no --plant: the structure alone
        plant = None
    mat = _mat_path(args)
    dd, which = numeric_design(args, structure, plant) if args.format == "json" or mat is not None else (None, "")
    d = derivation(structure)
    pd = None if plant is None else plant.derivation()
    if mat is not None:
        from eadrc.cli import Outputs
        from eadrc.export import discrete_document, discrete_units, write_mat

        with Outputs() as staged:  # the units of the JSON document's discrete.* (the plant's)
            write_mat(staged.stage(mat), discrete_document(dd), discrete_units(dd.design.plant, dd.design.observer.n))
    if args.format == "json":
        from eadrc.export import derive_document, with_plant

        doc = derive_document(_to_json(d), dd, which)
        doc["plant_model"] = None if pd is None else _plant_json(pd)
        units = dict(PLANT_UNITS)
        if pd is None or not pd["values"]:  # a chain's parameter values only
            units.pop("plant_model.values")
        doc["units"] = {**doc["units"], **units}
        doc = with_plant(doc, plant, structure.n)
        print(json.dumps(doc, indent=2))
        return 0
    latex = args.format == "latex"
    if pd is not None:
        print("\n".join(plant_lines(pd, plant, latex)))
    else:
        print(f"plant: none (--plant-order {structure.n} differs from the default plant's relative degree; the "
              "structure alone)")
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
        print(f"  {sym} = {sp.latex(g) if latex else shorter(g)}")
    if latex:
        print(f"Gc(s) numerator =\n{fmt(d['Gc_num'])}")
        print(f"Gc(s) denominator =\n{fmt(d['Gc_den'])}")
        print(f"Gc(s) factored =\n{sp.latex(sp.factor(d['Gc_num'], S) / sp.factor(d['Gc_den'], S))}")
    else:
        print("Gc(s) = numerator / denominator, factored (a factor of degree > 2 by power of s):")
        print("\n".join(factored("numerator", d["Gc_num"]) + factored("denominator", d["Gc_den"])))
    return 0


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


def numeric_design(args, structure: ObserverStructure, plant=None):
    """The discrete controller of ``structure`` for ``plant`` with the numeric flags (default: the plant's defaults,
    for the ECP 205a the paper's hand tuning ωc = 8, ωo = 150, ωr = 2π·2.44 rad/s for one harmonic; b0 the plant's
    high-frequency gain, 1/J1 of the ECP 205a; ZOH at Ts = 1 ms) and a sentence saying which design it is.

    Returns ``(None, reason)`` when there is no numeric design (an output-based ESO; several harmonics without
    ``--wr``; a value the plant gives no default for; no plant of the structure's order) and neither a numeric flag
    nor ``--mat`` asks for one; raises :class:`~eadrc.cli.CliError` naming the flag when they do.
    """
    from eadrc.cli import CliError, InputError, parse_float_list, parse_number, required_message, warn_unstable
    from eadrc.design import Design

    asked = getattr(args, "mat", None) is not None or any(getattr(args, k, None) is not None for k in NUMERIC_FLAGS)
    wc = None if args.wc is None else parse_number("--wc", args.wc, "frequency")
    wo = None if args.wo is None else parse_number("--wo", args.wo, "frequency")
    wr = None if args.wr is None else tuple(parse_float_list("--wr", args.wr, key="frequency"))
    b0 = None if args.b0 is None else parse_number("--b0", args.b0, "b0")
    ts = 1e-3 if args.ts is None else parse_number("--ts", args.ts, "ts")
    try:
        if plant is None:
            raise InputError(f"no plant of relative degree {structure.n} (--plant-order): give --plant")
        one_wr = structure.kind == "error" and structure.n_resonances == 1
        missing = [f"--{key}" for key, v in (("wc", wc), ("wo", wo), ("wr", wr if one_wr else 0))
                   if v is None and getattr(plant.defaults, key) is None]
        if missing:  # every value at once, in the words of the other commands
            raise InputError(required_message(missing))
        if structure.kind == "error" and structure.n_resonances > 1 and wr is None:
            raise InputError(f"--wr must give {structure.n_resonances} resonant frequencies (one per harmonic)")
        if wr is not None and len(wr) != structure.n_resonances:
            raise InputError(f"--wr must have {structure.n_resonances} values for observer {structure.name} "
                             f"(--harmonics), got {len(wr)}")
        dd = Design(observer=structure, wc=wc, wo=wo, wr=wr, b0=b0, plant=plant).discretize(ts)
    except InputError as exc:
        if asked:
            raise CliError(f"derive: no numeric design for observer {structure.name}: {exc}") from None
        return None, f"none: {exc}"
    if asked and plant.has_model:
        warn_unstable(dd)
    d = dd.design
    wr_text = ", ".join(f"{w:g}" for w in d.wr) or "-"
    name = plant.builtin_name
    label = f"plant {name}" if name is not None else f"the {plant.kind} plant of --plant"
    source = ("the flags" if asked else "the paper's hand tuning" if name == "ecp205a"
              else "the plant file's defaults")
    return dd, (f"{structure.name}: wc={d.wc:g}, wo={d.wo:g}, wr=[{wr_text}] rad/s, b0={d.b0:g}, {label}, "
                f"ZOH at ts={dd.ts:g} s ({source}; "
                "--wc --wo --wr --b0 --ts set it)")
