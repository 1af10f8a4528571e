"""Text reports shared by the commands (presentation only: they format library results, never compute them)."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["tune_report_lines", "observer_comparison_lines"]



def _fmt(v) -> str:
    return "-" if v is None else f"{v:.4g}"


def tune_report_lines(doc: dict) -> list[str]:
    """A short text report of a tuning result document (:meth:`eadrc.analysis.tuning.TuneResult.to_dict`)."""
    d, b = doc["design"], doc["baseline"]["design"]
    lines = [f"tuned:    wc={d['wc']:.4g} wo={d['wo']:.5g} wr={[round(x, 4) for x in d['wr']]} b0={d['b0']:.5g}"
             f" ts={d['ts']}",
             f"baseline: wc={b['wc']:.4g} wo={b['wo']:.5g} wr={[round(x, 4) for x in b['wr']]} b0={b['b0']:.5g}",
             f"objective {doc['objective']:.4g} (baseline {doc['baseline']['objective']:.4g}; "
             f"terms relative to baseline: "
             + ", ".join(f"{k} {v:.3g}" for k, v in doc["objective_terms"].items()) + ")",
             f"{'':18s}{'tuned':>12s}{'baseline':>12s}"]
    for key in ("disk_margin", "gm_upper_db", "gm_lower_db", "pm_deg", "delay_margin_s"):
        lines.append(f"{key:18s}{_fmt(doc['margins'][key]):>12s}{_fmt(doc['baseline']['margins'][key]):>12s}")
    for c, cb in zip(doc["constraints"], doc["baseline"]["constraints"], strict=True):
        rel = ">=" if c["kind"] == "min" else "<="
        lines.append(f"{c['name'] + ' ' + rel + ' ' + format(c['bound'], 'g'):18s}{c['value']:12.4g}"
                     f"{cb['value']:12.4g}{'  active' if c['active'] else ''}")
    if "exp1" in doc:
        for k in doc["exp1"]:
            lines.append(f"exp1 {k:13s}{doc['exp1'][k]:12.4g}{doc['baseline']['exp1'][k]:12.4g}")
    lines.append(f"solved in {doc['solve_time_s']:.2f} s ({doc['starts']} starts)")
    return lines


def observer_comparison_lines(rows: Sequence, wo: float) -> list[str]:
    """One line per :class:`eadrc.analysis.lmi.ObserverComparison` at the observer bandwidth ``wo``."""
    return [f"observer {r.label:9s} at wo={wo:.4g}: noise->F H-inf {r.hinf_noise_to_f:.4g}, "
            f"control-noise RMS {r.noise_rms:.3g} N m (1e-4 rad sensor noise), mean|S|^2 near w_ref "
            f"{r.s_ref:.3g}, disk margin {r.disk_margin:.3f}" for r in rows]
