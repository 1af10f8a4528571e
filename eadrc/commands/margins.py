"""``eadrc margins``: stability verdict, crossings and margins of W = Gc·Gp over a grid of designs.

The text tables live here, with the command that prints them (the library returns :class:`MarginResult`
objects): :func:`format_table` (one line per loop, and a footer naming the plant and, for a measured plant, what
the numbers rest on) and :func:`paper_table` (the paper's Tables 1–2 layout). ``--plant`` selects the plant
(default the ECP 205a); a measured (frd) plant is analysed on its own band (see
:mod:`eadrc.analysis.frequency`).
"""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING

from eadrc.cli import (
    CliError,
    Outputs,
    add_design_flags,
    designs_from_args,
    parse_float_list,
    parse_one,
    slow_observer_note,
    warn,
)

if TYPE_CHECKING:
    from eadrc.analysis.frequency import MarginResult

__all__ = ["register", "run", "format_table", "paper_table", "plant_line", "FOOTER"]


def register(sub) -> None:
    """Add the ``margins`` subcommand to ``sub``."""
    p = sub.add_parser("margins", help="gain/phase/disk/delay margins of the loop Gc·Gp (Tables 1–2)")
    add_design_flags(p, lists=True)
    p.add_argument("--ts", default=None, help="sampling time [s]: analyse the sampled loop (default continuous)")
    p.add_argument("--method", choices=("zoh", "euler"), default=None,
                   help="discretisation of the controller with --ts (default zoh)")
    p.add_argument("--json", action="store_true", help="print {\"rows\": [...]} as JSON")
    p.add_argument("--plot", default=None, metavar="FILE",
                   help="write a figure of the designs to FILE (default kind: |Ge|, |Gd|, |Gn|; see --plot-kind)")
    p.add_argument("--plot-kind", choices=PLOT_KINDS, default=None,
                   help="figure of --plot: sensitivity (|Ge|, |Gd|, |Gn|, the default), bode (|W| and arg W with "
                        f"the margins marked) or nyquist (W with the disk-margin disk); bode and nyquist draw at "
                        f"most {MAX_LOOP_PLOTS} designs, one row each")
    p.set_defaults(func=run)


def run(args) -> int:
    """Compute and print the margins of every design of the grid; returns the exit code."""
    from eadrc.analysis.frequency import margins

    if args.observer == "gpio" and args.wr is not None:
        parse_float_list("--wr", args.wr, key="frequency")  # still validated, then ignored
    designs = designs_from_args(args, lists=True)
    plant = designs[0].plant
    ts = None
    if args.ts is not None:
        ts = parse_one("--ts", args.ts, key="ts")
    if args.method is not None and ts is None:
        raise CliError("--method needs --ts (the continuous loop has no discretisation)")
    method = args.method or "zoh"
    plot = Outputs.file("--plot", args.plot, plot=True) if args.plot is not None else None
    kind = _plot_kind(args, plot, designs)
    if ts is not None:
        for d in designs:  # Nyquist, wo*ts and the Euler stability check, before any work
            d.discretize(ts, method=method)
    results = [margins(d, ts=ts, method=method) for d in designs]  # an frd plant's band is checked here
    if plot is not None:
        with Outputs() as out:
            _plot(designs, results, ts, method, out.stage(plot), kind)
    for note in filter(None, map(slow_observer_note, designs)):  # after every error, which then comes alone
        warn(note)
    if args.json:
        from eadrc.export import margins_document, with_plant

        doc = with_plant(margins_document(r.to_dict() for r in results), plant, designs[0].observer.n)
        print(json.dumps(doc, indent=1))
    else:
        print(format_table(results, plant=plant, labels=[d.observer.label for d in designs]))
    return 0


PLOT_KINDS = ("sensitivity", "bode", "nyquist")
"""The figures of ``--plot-kind``."""
MAX_LOOP_PLOTS = 4
"""At most this many designs in a ``bode`` or ``nyquist`` figure (one row of panels each)."""


def _plot_kind(args, plot, designs) -> str:
    """The checked ``--plot-kind`` (default ``sensitivity``), before any work."""
    kind = args.plot_kind
    if kind is not None and plot is None:
        raise CliError("--plot-kind needs --plot FILE")
    kind = kind or "sensitivity"
    if kind != "sensitivity" and len(designs) > MAX_LOOP_PLOTS:
        raise CliError(f"--plot-kind {kind} draws at most {MAX_LOOP_PLOTS} designs, the grid has {len(designs)} "
                       "(use --plot-kind sensitivity, or fewer --wc/--wo/--wr values)")
    return kind


def _plot(designs, results, ts, method: str, path, kind: str = "sensitivity") -> None:
    """Write the ``kind`` figure of ``designs`` (their margins ``results``) to ``path``."""
    from eadrc.analysis.plots import frequency as pf

    n = len(designs)
    if kind == "sensitivity":
        fig, axes = pf.plt.subplots(3, 1, figsize=(7, 10), sharex=True)
    elif kind == "bode":
        fig, axes = pf.plt.subplots(2 * n, 1, figsize=(10, 6.5 * n))
    else:
        fig, axes = pf.plt.subplots(n, 2, figsize=(12, 7.5 * n), squeeze=False)
    try:
        if kind == "sensitivity":
            for ax, which in zip(axes, ("Ge", "Gd", "Gn"), strict=True):
                pf.sensitivity_plot(designs, which, ts=ts, ax=ax, method=method)
        for i, (d, r) in enumerate(zip(designs, results, strict=True)):
            if kind == "bode":
                pf.loop_bode_plot(d, r, ts=ts, axes=axes[2 * i:2 * i + 2], method=method)
            elif kind == "nyquist":
                pf.nyquist_plot(d, r, ts=ts, axes=axes[i], method=method)
                if n > 1:  # the figure title names one design: each row names its own
                    axes[i][0].set_title(f"overview (compressed radius): {pf.design_label(d, ts)}", fontsize=9)
                    axes[i][1].set_title(f"zoom around −1, disk α = {r.disk_margin:.3f}" if r.stable
                                         else "zoom around −1: closed loop UNSTABLE", fontsize=9)
        if kind == "nyquist" and n > 1:
            fig.suptitle("Nyquist of W = Gc·Gp, one row per design", fontsize=10)
        fig.tight_layout()
        fig.savefig(path, bbox_inches="tight")
    finally:
        pf.plt.close(fig)


def _fmt(x: float | None, spec: str = ".2f") -> str:
    if x is None:
        return "—"
    if not math.isfinite(x):
        return "inf" if x > 0 else "-inf"
    return format(x, spec)


def plant_line(plant) -> str:
    """One line naming the plant: its built-in name (or kind) and what describes it, with its units.

    Examples
    --------
    >>> from eadrc.design.plants import TfPlant
    >>> plant_line(TfPlant(num=(2.0,), den=(1.0, 3.0, 0.0), input_unit="V", output_unit="rad/s"))
    'plant: tf of order 2, relative degree 2; input V, output rad/s'
    """
    name, what = plant.builtin_name, plant.summary()
    return f"plant: {name + ', ' + what if name else what}; input {plant.input_unit}, output {plant.output_unit}"


def format_table(results: list[MarginResult], plant=None, labels: list[str] | None = None) -> str:
    """One line per loop: observer, ωc, ωo, ωr, +GM, −GM, PM, ω_gc, disk margin, delay margin, the stable gain
    range [dB] around the nominal loop, verdict.

    The stable range is shown because the defined −GM (last phase crossing below ω_gc) is not always where a
    gain reduction destabilises the loop: a loop that crosses 0 dB several times can lose stability sooner.
    Footer lines: the units of the columns without one in the header, and that difference (:data:`FOOTER`);
    with ``plant`` the line that names it (:func:`plant_line`); for a measured plant the note of the result
    (interpolation, band, Nyquist count), once when every row has the same, marked ``*`` on the verdicts.
    ``labels``: the observer column's text per row (default each result's ``observer`` name; the command passes
    :attr:`ObserverStructure.label`, which counts the states of a member that is not the paper's).
    """
    labels = [r.observer for r in results] if labels is None else labels
    width = max([8, *map(len, labels)])
    head = (f"{'observer':{width}} {'wc':>6} {'wo':>7} {'wr':>8} {'+GM[dB]':>8} {'-GM[dB]':>8} {'PM[deg]':>8} "
            f"{'w_gc[rad/s]':>11} {'disk[1]':>7} {'delay[ms]':>9} {'stable gain [dB]':>17}  stable")
    lines = [head]
    for r, label in zip(results, labels, strict=True):
        wr = ",".join(f"{w:.4g}" for w in r.wr) or "-"
        dm = None if r.delay_margin_s is None else 1e3 * r.delay_margin_s
        if r.method == "frd":
            verdict = ("yes*" if r.stable else f"NO*: {r.unstable_count} closed-loop pole(s) in the unstable region "
                       "(Nyquist count)")
        else:
            verdict = "yes" if r.stable else "NO: " + " ".join(f"{p.real:.4g}{p.imag:+.4g}j" for p in r.unstable_poles)
        gi = "-" if r.gain_interval_db is None else f"{_fmt(r.gain_interval_db[0])}..{_fmt(r.gain_interval_db[1])}"
        lines.append(f"{label:{width}} {r.wc:6.4g} {r.wo:7.4g} {wr:>8} {_fmt(r.gm_upper_db):>8} "
                     f"{_fmt(r.gm_lower_db):>8} {_fmt(r.pm_deg):>8} {_fmt(r.w_gc, '.4g'):>11} "
                     f"{_fmt(r.disk_margin, '.3f'):>7} {_fmt(dm, '.3f'):>9} {gi:>17}  {verdict}")
    foot = list(FOOTER)
    if plant is not None:
        foot.append(plant_line(plant))
    from eadrc.analysis.frequency import describe

    notes = list(dict.fromkeys(describe(r.note) for r in results if r.note))
    foot += [f"* {n}" for n in notes]
    return "\n".join(lines + foot)


FOOTER = ("wc, wo, wr, w_gc in rad/s; disk: balanced disk margin alpha [1]; delay margin in ms",
          "-GM is the gain margin at the last phase crossing below w_gc; the stable gain range is where k*W stays "
          "stable: they differ when a phase crossing below that one destabilises first")
"""The footer of :func:`format_table`: units, and why −GM and the stable gain range can differ."""


def paper_table(wc: float, ts: float | None = None) -> str:
    """The paper's Table 1 (wc = 10) or Table 2 (wc = 20) layout: columns ωo × ωr, rows +GM, −GM, PM per observer.

    GPIO has no ω_r: its value is repeated across the three ω_r columns of each ω_o.
    """
    from eadrc.analysis.frequency import margins
    from eadrc.paper import paper_grid

    res = {(d.observer.name, d.wo, d.wr): margins(d, ts=ts) for d in paper_grid(wc)}
    cols = [(f * wc, wr) for f in (8, 16, 24) for wr in (4.0, 16.0, 32.0)]
    lines = [f"wc = {wc:g} rad/s" + ("" if ts is None else f", Ts = {ts:g} s"),
             f"{'wo':14}" + "".join(f"{f'{f}wc = {f * wc:g}':>27}" for f in (8, 16, 24)),
             f"{'wr [rad/s]':14}" + "".join(f"{wr:9g}" for _, wr in cols)]
    for obs in ("gpio", "reso"):
        for key, name in (("gm_upper_db", "+GM [dB]"), ("gm_lower_db", "-GM [dB]"), ("pm_deg", "PM [deg]")):
            vals = []
            for wo, wr in cols:
                r = res[(obs, wo, () if obs == "gpio" else (wr,))]
                vals.append(_fmt(getattr(r, key)) if r.stable else "unstab")
            lines.append(f"{obs.upper() + ' ' + name:14}" + "".join(f"{v:>9}" for v in vals))
    return "\n".join(lines)
