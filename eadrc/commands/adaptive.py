"""The frequency-adaptive RESO on the command line: the ``[adaptive]`` settings (flags and TOML table of the same
names), ``eadrc simulate --experiment exp5`` and ``eadrc codegen --adaptive``.

Flags: ``--wr-min``, ``--wr-max`` [rad/s], ``--rate`` [rad/s^2], ``--freeze-amplitude`` [rad/s^2],
``--update-period`` [samples], ``--gain`` [1/s]; TOML keys ``wr_min`` … ``gain`` in an ``[adaptive]`` table.
Defaults: :class:`eadrc.design.adaptive.AdaptiveSettings`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from eadrc.cli import CliError, InputError

KEYS = ("wr_min", "wr_max", "rate", "freeze_amplitude", "update_period", "gain")
"""The ``[adaptive]`` keys (flags: ``--`` and dashes)."""
HELP = {"wr_min": "lower clamp of the estimated wr [rad/s] (default 2*pi*1.2)",
        "wr_max": "upper clamp of the estimated wr [rad/s] (default 2*pi*4)",
        "rate": "rate limit of the estimate [rad/s^2] (default 20)",
        "freeze_amplitude": "freeze the estimate while the oscillation in F-hat is below this [rad/s^2] (default 5)",
        "update_period": "samples per estimator update and rescheduling (default 10)",
        "gain": "frequency-locked-loop gain [1/s] (default 2)"}


def flag(key: str) -> str:
    return "--" + key.replace("_", "-")


def add_flags(p: argparse.ArgumentParser) -> None:
    """The ``[adaptive]`` flags (default None: the TOML value or the library default)."""
    for key in KEYS:
        p.add_argument(flag(key), dest=key, default=None, help=HELP[key])


def settings(values: dict, names: dict[str, str]):
    """:class:`~eadrc.design.adaptive.AdaptiveSettings` from flag texts or TOML values (None: default); an error
    names the flag or key (``names[key]``) and its range."""
    from eadrc.design.adaptive import SETTING_RANGES, AdaptiveSettings

    kw = {}
    for key in KEYS:
        v = values.get(key)
        if v is None:
            continue
        rng = SETTING_RANGES[key]
        if isinstance(v, bool):
            raise CliError(f"{names[key]} must be a number {rng.text()}, got {v!r}")
        try:
            x = (int(v.strip()) if rng.integer else float(v.strip())) if isinstance(v, str) else v
        except ValueError:
            raise CliError(f"{names[key]} must be {'an integer' if rng.integer else 'a number'} {rng.text()}, "
                           f"got {v!r}") from None
        if rng.integer and isinstance(x, float):
            raise CliError(f"{names[key]} must be an integer {rng.text()}, got {v!r}")
        if not isinstance(x, (int, float)):
            raise CliError(f"{names[key]} must be a number {rng.text()}, got {v!r}")
        kw[key] = x
    try:
        return AdaptiveSettings(**kw)
    except InputError as exc:
        msg = str(exc)
        for key in KEYS:  # the message names the key: show the flag or TOML key the user wrote
            if msg.startswith(key + " ") and key in names:
                msg = names[key] + msg[len(key):]
                break
        raise CliError(msg) from None


def flag_names() -> dict[str, str]:
    return {k: flag(k) for k in KEYS}


def command_suffix(s) -> str:
    """The adaptive flags of a regenerating command line."""
    return " --adaptive " + " ".join(f"{flag(k)} {getattr(s, k)!r}" for k in KEYS)


# -- simulate --experiment exp5 ----------------------------------------------------------------------------
def run_exp5(args, design, ts: float, duration: float | None, seed: int, plot, csv_path=None) -> int:
    """``eadrc simulate --experiment exp5``: the table or ``--json`` document of Exp5 (with the drift case);
    ``--plot`` the figure of :func:`eadrc.analysis.plots.adaptive.plot_exp5`, ``--csv`` the sampled signals of
    every run (:func:`write_exp5_csv`), both written only when the whole run succeeded."""
    if args.method != "zoh" or args.law not in (None, "francis"):
        raise CliError("exp5 runs the zoh current observer with the francis law: --method/--law must be left out")
    if args.observer != "reso":
        raise CliError(f"--observer must be reso for exp5 (its runs are fixed, oracle, adaptive RESO and GPIO), got "
                       f"{args.observer!r}")
    if args.wr is not None:
        raise CliError("--wr is not used by exp5 (the adaptive run starts at 2*pi*2.44 rad/s); use --wr-min/--wr-max")
    s = settings(vars(args), flag_names())
    from eadrc.analysis.time.adaptive import EXP5_DURATION, EXP5_F1, EXP5_SWITCH
    from eadrc.analysis.time.adaptive import run_exp5 as _run

    duration = EXP5_DURATION if duration is None else duration
    if not duration > EXP5_SWITCH + 1.0:
        raise CliError(f"--duration must be > {EXP5_SWITCH + 1.0:g} s for exp5 (the switch is at {EXP5_SWITCH:g} s), "
                       f"got {duration:g}")
    try:
        out = _run(wc=design.wc, wo=design.wo, duration=duration, seed=seed, settings=s, ts=ts)
    except InputError as exc:
        raise CliError(str(exc)) from None
    if csv_path is not None or plot is not None:
        from eadrc.cli import Outputs

        with Outputs() as files:
            if csv_path is not None:
                write_exp5_csv(files.stage(csv_path), out)
            if plot is not None:
                from eadrc.analysis.plots.adaptive import plot_exp5

                plot_exp5(out, str(files.stage(plot)))
    doc = out.to_dict()
    if args.json:
        from eadrc.export import exp5_document

        design_doc = {"wc": design.wc, "wo": design.wo, "wr0": 2 * math.pi * EXP5_F1, "ts": ts}
        json.dump(exp5_document(doc, design_doc), sys.stdout, indent=2)
        print()
    else:
        print(f"{out.name}: {out.description}")
        print(table(doc["runs"] + doc["drift"]))
    return 0


EXP5_CSV_COLUMNS = ("case", "run", "t", "r", "f_ref", "theta1", "e", "u", "wr_hat")
"""Columns of ``--csv`` for exp5, named as in the other experiments' files (units in the README, not in the
names): case (switch or drift), run name (unique in the file, so ``eadrc identify --run NAME`` picks one: the
switch case's runs by their label, ``reso-fixed`` …, the drift case's as ``drift-reso-fixed`` …), t [s], reference
r [rad], its frequency f_ref [Hz], theta1 [rad], e = r - theta1 [rad], command u [N m], and wr_hat [rad/s] (the
estimate, or the oracle's scheduled value; empty for the fixed-frequency runs)."""


def write_exp5_csv(path: str, out) -> None:
    """The sampled signals of every run of Exp5 (:data:`EXP5_CSV_COLUMNS`), one row per sample; the first line
    names the columns."""
    import csv

    from eadrc.analysis.time.adaptive import exp5_frequencies

    t0 = out.runs[0].result.t
    f_switch, f_drift = exp5_frequencies(float(t0[-1] + (t0[1] - t0[0])))
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(EXP5_CSV_COLUMNS)
        for case, runs, freq in (("switch", out.runs, f_switch), ("drift", out.drift, f_drift)):
            for run in runs:
                res = run.result
                f = freq(res.t)
                wr = run.wr_trace
                for k in range(res.t.size):
                    w.writerow((case, run.label.replace(" ", "-"), f"{res.t[k]:.6f}", f"{res.r[k]:.17g}",
                                f"{f[k]:.17g}", f"{res.theta[k, 0]:.17g}", f"{res.e[k]:.17g}", f"{res.u[k]:.17g}",
                                "" if wr is None else f"{wr[k]:.17g}"))


def table(rows: list[dict]) -> str:
    """Text table: rms_error_ss and control noise of every run, wr_final and wr_settle_s of the adaptive ones."""
    head = (f"{'run':24s} {'rms_error_ss[rad]':>18s} {'control_noise_rms[N m]':>23s} {'wr_final[rad/s]':>16s} "
            f"{'wr_settle_s[s]':>15s}")
    lines = [head]
    for r in rows:
        m = r["metrics"]
        wf = r.get("wr_final")
        st = r.get("wr_settle_s", math.nan) if wf is not None else None
        lines.append(f"{r['label']:24s} {m['rms_error_ss']:18.4e} {m['control_noise_rms']:23.4e} "
                     + (f"{wf:16.4f} " if wf is not None else f"{'-':>16s} ")
                     + (f"{'-':>15s}" if wf is None else (f"{'never':>15s}" if st is None else f"{st:15.3f}")))
    return "\n".join(lines)


# -- codegen --adaptive ------------------------------------------------------------------------------------
def split_table(data: dict) -> dict:
    """Remove and return the ``[adaptive]`` table of a codegen TOML document (checked: known keys only)."""
    sub = data.pop("adaptive", {}) if isinstance(data.get("adaptive"), dict) else {}
    for key in sub:
        if key not in KEYS:
            raise CliError(f"--config: unknown key adaptive.{key!r} (allowed: {', '.join(KEYS)})")
    return sub


def codegen_files(design, dd, s: dict, names: dict, table_values: dict, args, command):
    """The files of ``eadrc codegen --adaptive``: the settings from flags over the ``[adaptive]`` table."""
    from eadrc.codegen.adaptive import emit_adaptive
    from eadrc.design._validate import not_text
    from eadrc.design.adaptive import SETTING_RANGES, AdaptiveDesign

    values, where = {}, {}
    for key in KEYS:
        f = getattr(args, key, None)
        if f is not None:
            values[key], where[key] = f, flag(key)
        elif key in table_values:  # a TOML number, never a string (a flag's text is converted by settings)
            values[key], where[key] = table_values[key], f"--config: adaptive.{key}"
            rng = SETTING_RANGES[key]
            not_text(where[key], values[key], f"{'an integer' if rng.integer else 'a number'} {rng.text()}")
    st = settings(values, where | {k: flag(k) for k in KEYS if k not in where})
    try:
        ad = AdaptiveDesign.from_design(design, ts=dd.ts, settings=st, u_min=dd.u_min if math.isfinite(dd.u_min)
                                        else None, u_max=dd.u_max if math.isfinite(dd.u_max) else None,
                                        e_max=dd.e_max, check_stability=not args.allow_unstable)
    except InputError as exc:
        raise CliError(f"--adaptive: {exc}") from None
    return emit_adaptive(ad, name=s["name"], precision=s["precision"],
                         command=None if command is None else command + command_suffix(st))
