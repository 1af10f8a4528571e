"""The interactive tuning view of notebook 07: sliders for ω_c, ω_o, ω̂_r, b_0 and the live figure and tables.

Presentation only (imported by the notebook, by no library module): :func:`update` is the callback the sliders
call, testable without a browser (it returns the figure and the tables); :func:`tuning_ui` builds the widgets
(``ipywidgets``, imported when it is called).
"""

from __future__ import annotations

from dataclasses import dataclass

from .analysis.interactive import TuningView, evaluate, rows_markdown
from .analysis.plot_interactive import close_figure, tuning_view_figure
from .design import PAPER_WR, InputError, Plant

__all__ = ["SLIDERS", "Update", "update", "show_tables", "tuning_ui"]

_B0 = Plant().b
SLIDERS = {
    "wc": ("ω_c [rad/s]", 2.0, 30.0, 0.5, 8.0),
    "wo": ("ω_o [rad/s]", 40.0, 400.0, 5.0, 150.0),
    "wr": ("ω̂_r [rad/s]", 5.0, 40.0, 0.05, round(PAPER_WR, 2)),
    "b0": ("b_0 [rad/(s^2 N m)]", round(0.5 * _B0, 1), round(1.5 * _B0, 1), 0.5, round(_B0, 1)),
}
"""Slider name -> (description, min, max, step, initial value)."""


@dataclass(frozen=True, eq=False)
class Update:
    """What one slider change shows: the view's numbers, its figure and its tables (Markdown)."""

    view: TuningView
    figure: object  # matplotlib Figure
    margins_markdown: str
    exp1_markdown: str


def _exp1_markdown(view: TuningView) -> str:
    m = view.exp1_metrics
    if not m:
        return ""
    dur = view.exp1.runs[0].result.t[-1]
    head = f"Exp1, {dur:.3g} s on the physical plant:\n\n| metric | value |\n|---|---:|"
    return head + "".join(f"\n| {k} | {v:.4g} |" for k, v in m.items())


def update(wc: float = 8.0, wo: float = 150.0, wr: float = PAPER_WR, b0: float | None = None, *,
           ts: float = 1e-3, duration: float = 5.0, simulate: bool = True) -> Update:
    """Evaluate the design the sliders define and draw its figure (the callback of :func:`tuning_ui`)."""
    view = evaluate(wc, wo, wr, b0, ts=ts, duration=duration, simulate=simulate)
    return Update(view, tuning_view_figure(view), rows_markdown(view.rows, ts), _exp1_markdown(view))


def show_tables(u: Update) -> None:
    """Display the tables of an :class:`Update` (Markdown); the figure is shown by the inline backend."""
    from IPython.display import Markdown, display

    display(Markdown(u.margins_markdown + "\n\n" + u.exp1_markdown))


def tuning_ui(duration: float = 5.0, ts: float = 1e-3):
    """The sliders and the live output (an ``ipywidgets.VBox``); the view updates when a slider is released."""
    import ipywidgets as w
    from IPython.display import clear_output, display

    sliders = {k: w.FloatSlider(value=v0, min=lo, max=hi, step=st, description=d, continuous_update=False,
                                style={"description_width": "initial"}, layout=w.Layout(width="420px"))
               for k, (d, lo, hi, st, v0) in SLIDERS.items()}
    out = w.Output()

    def redraw(change=None):
        with out:
            clear_output(wait=True)
            try:
                u = update(**{k: s.value for k, s in sliders.items()}, ts=ts, duration=duration)
            except InputError as exc:  # a design the library refuses: say why, keep the sliders alive
                print(f"{exc}")
                return
            show_tables(u)
            display(u.figure)
            close_figure(u.figure)  # shown here, not again by the inline backend at the end of the cell

    for s in sliders.values():
        s.observe(redraw, names="value")
    redraw()
    return w.VBox([w.HBox([w.VBox([sliders["wc"], sliders["wo"]]), w.VBox([sliders["wr"], sliders["b0"]])]), out])
