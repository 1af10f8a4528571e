"""``eadrc demo``: the main job on the default plant — ``eadrc tune`` with the default constraints at Ts = 1 ms.

Writes ``build/demo/`` (``tune.json``, ``tuning.png``, the tuned controller's C code, ``lmi.json``) and prints
the plant modes, the hand-tuned design's gains and a short report of the tuned design against it. Both JSON files
carry the ``units`` of their fields; ``tune.json`` the emitted controller's matrices and gains under ``discrete``
and the plant's table under ``plant`` (:mod:`eadrc.export`). The demo is the ECP 205a's job; ``eadrc tune
--plant NAME|FILE.toml`` is the same on any plant.
"""

from __future__ import annotations

import json

from eadrc.cli import Outputs, warn_unstable
from eadrc.design import Design

DEFAULT_OUT = "build/demo"
"""The demo's output directory (created with ``build/`` when missing; a ``--out`` given must be in an existing
directory)."""


def register(sub) -> None:
    """Add the ``demo`` subcommand to ``sub``."""
    p = sub.add_parser("demo", help="tune the default plant (ECP 205a) at Ts = 1 ms and write build/demo/")
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output directory, in an existing directory (default "
                   f"{DEFAULT_OUT}, created with its parent)")
    p.add_argument("--no-simulate", action="store_true", help="skip the simulated Exp1 comparison")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run the default tuning job and write its files; returns the exit code."""
    from eadrc.analysis.plots.tuning import plot_tuning
    from eadrc.analysis.robust.lmi import compare_observers, lmi_observer
    from eadrc.analysis.time.physical import ECP205A_PHYSICAL
    from eadrc.analysis.tuning import TuneSpec, exp1_comparison, tune
    from eadrc.codegen import emit
    from eadrc.export import lmi_document, tune_document, with_plant
    from eadrc.reports import observer_comparison_lines, tune_report_lines

    names = ("tune.json", "tuning.png", "lmi.json", *(f"eadrc_tuned{x}" for x in (".h", ".c", "_example.c", ".mk")))
    out = Outputs.directory("--out", args.out, names=names, parents=args.out == DEFAULT_OUT)
    d = Design()
    modes = d.plant.modes()
    p = d.plant
    print(f"plant: ECP 205a (J1={p.J1:g}, J2={p.J2:g}, J3={p.J3:g} kg m^2, kappa1={p.kappa1:g}, "
          f"kappa2={p.kappa2:g} N m/rad)")
    print("natural frequencies [rad/s]: " + ", ".join(f"{w:.2f}" for w in modes.frequencies))
    print("theta1/tau antiresonances [rad/s]: " + ", ".join(f"{w:.2f}" for w in modes.antiresonances))
    print(f"hand tuning: {d.observer.name}, wc={d.wc:g}, wo={d.wo:g}, wr={d.wr[0]:.4f} rad/s, b0={d.b0:.4f}")
    print("controller gains k: " + ", ".join(f"{k:.6g}" for k in d.controller_gains))
    print("observer gains L:   " + ", ".join(f"{x:.6g}" for x in d.observer_gains))

    spec = TuneSpec(ts=1e-3)
    res = tune(spec, d)
    exp1 = None if args.no_simulate else exp1_comparison(res)
    # the controller that Exp1 simulated: the physical plant's torque limits (anti-windup) are part of it
    dd = res.design.replace(plant=ECP205A_PHYSICAL).discretize(spec.ts)
    doc = with_plant(tune_document(res.to_dict(exp1), dd), ECP205A_PHYSICAL, d.observer.n)
    warn_unstable(dd)
    files = emit(dd, name="eadrc_tuned", command="eadrc demo")
    doc["emitted"] = sorted(files)
    lmi = lmi_observer(Design(wo=res.design.wo, wr=res.design.wr))
    rows = compare_observers({"lmi": lmi.design, "placement": res.design}, ts=spec.ts)
    with Outputs() as staged:  # every file under a temporary name, renamed when all are written
        for fname, text in files.items():
            staged.stage(out / fname).write_text(text, encoding="utf-8", newline="\n")
        plot_tuning(res, staged.stage(out / "tuning.png"))
        staged.stage(out / "tune.json").write_text(json.dumps(doc, indent=2) + "\n")
        lmi_doc = lmi_document({**lmi.to_dict(), "comparison": [r.to_dict() for r in rows]})
        staged.stage(out / "lmi.json").write_text(json.dumps(lmi_doc, indent=2) + "\n")
    print("tuned observer gains L: " + ", ".join(f"{x:.6g}" for x in res.design.observer_gains))
    print("\n".join(tune_report_lines(doc) + observer_comparison_lines(rows, res.design.wo)))
    print(f"wrote {out}/: tune.json, lmi.json, tuning.png, " + ", ".join(sorted(files)))
    return 0
