"""The interactive tuning view of notebook 09: sliders for ω_c, ω_o, ω̂_r, b_0 and the live figure and tables.

Presentation only (imported by the notebook, by no library module): :func:`update` is the callback the sliders
call, testable without a browser (it returns the figure and the tables); :func:`tuning_ui` builds the widgets
(``ipywidgets``, imported when it is called) and draws the view into widgets it owns (an ``HTML`` for the tables,
an ``Image`` for the figure's PNG); ``tests/browser`` checks it in JupyterLab.
"""

from __future__ import annotations

import html
import io
import re
from dataclasses import dataclass

from .analysis.interactive import TuningView, evaluate, rows_markdown
from .analysis.plots.interactive import close_figure, tuning_view_figure
from .design import PAPER_WR, InputError, Plant
from .design.units import PlantUnits

__all__ = ["LIVE_DPI", "SLIDERS", "Update", "figure_png", "markdown_table_html", "show_tables", "tuning_ui", "update"]

_B0 = round(Plant().b, 1)
_B0_HALF = 0.5 * round(_B0)  # ±50 % of b0 in whole 0.5 steps: the initial value lies on the slider's grid
SLIDERS = {
    "wc": ("ω_c [rad/s]", 2.0, 30.0, 0.5, 8.0),
    "wo": ("ω_o [rad/s]", 40.0, 400.0, 5.0, 150.0),
    "wr": ("ω̂_r [rad/s]", 5.0, 40.0, 0.01, round(PAPER_WR, 2)),
    "b0": (f"b_0 [{PlantUnits.of(Plant(), 2).b0}]", round(_B0 - _B0_HALF, 1), round(_B0 + _B0_HALF, 1), 0.5, _B0),
}
"""Slider name -> (description, min, max, step, initial value)."""

LIVE_DPI = 100.0
"""Resolution [dots per inch] of the live view's figure (its legends then have ~9 px capitals)."""


@dataclass(frozen=True, eq=False)
class Update:
    """What one slider change shows: the view's numbers, its figure and its tables (Markdown)."""

    view: TuningView
    figure: object  # matplotlib Figure, or None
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
           ts: float = 1e-3, duration: float = 5.0, simulate: bool = True, draw: bool = True) -> Update:
    """Evaluate the design the sliders define and draw its figure (``draw=False``: ``figure`` is None)."""
    view = evaluate(wc, wo, wr, b0, ts=ts, duration=duration, simulate=simulate)
    fig = tuning_view_figure(view) if draw else None
    return Update(view, fig, rows_markdown(view.rows, ts), _exp1_markdown(view))


def show_tables(u: Update) -> None:
    """Display the tables of an :class:`Update` (Markdown); the figure is shown by the inline backend."""
    from IPython.display import Markdown, display

    display(Markdown(u.margins_markdown + "\n\n" + u.exp1_markdown))


def figure_png(fig, dpi: float = LIVE_DPI) -> bytes:
    """The PNG bytes of ``fig`` at ``dpi`` (what the live view's ``Image`` widget shows).

    The whole figure, no ``bbox_inches="tight"``: the view's layout already holds its legends, and a tight box
    costs a second rendering per slider move.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def markdown_table_html(md: str) -> str:
    """The pipe tables of ``md`` (as :func:`~eadrc.analysis.interactive.rows_markdown` writes them) as HTML.

    Hand-written: the live view shows its tables in an ``ipywidgets.HTML`` it owns, and neither ipywidgets nor
    the kept libraries convert Markdown; only what the view's tables use is handled (header row, alignment row,
    ``**bold**``, a paragraph of text before a table).
    """
    out, rows, align = [], [], []

    def flush():
        if rows:
            head, *body = rows
            th = "".join(f"<th>{c}</th>" for c in head)
            tds = "".join("<tr>" + "".join(f'<td style="text-align:{a}">{c}</td>' for c, a in zip(r, align,
                                                                                                     strict=False))
                          + "</tr>" for r in body)
            out.append(f"<table><thead><tr>{th}</tr></thead><tbody>{tds}</tbody></table>")
            rows.clear()

    for line in md.splitlines():
        line = html.escape(line.strip(), quote=False)
        line = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", line)
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if all(re.fullmatch(r":?-+:?", c) for c in cells):
                align = ["right" if c.endswith(":") else "left" for c in cells]
            else:
                rows.append(cells)
            continue
        flush()
        if line:
            out.append(f"<p>{line}</p>")
    flush()
    return "\n".join(out)


def tuning_ui(duration: float = 5.0, ts: float = 1e-3, dpi: float = LIVE_DPI):
    """The sliders and the live view (an ``ipywidgets.VBox``); the view updates when a slider is released.

    The view is drawn into widgets this function owns, an ``HTML`` for the tables and an ``Image`` for the
    figure (PNG bytes): setting their values is a widget-state update, which reaches the page whichever kernel
    channel the slider's message came on. (Rendered inside an ``Output`` widget's capture context instead, the
    figure of a callback that runs on a kernel subshell — JupyterLab sends widget messages on one — can leave the
    context and end up in the log console, leaving the view blank.)
    """
    import ipywidgets as w

    sliders = {k: w.FloatSlider(value=v0, min=lo, max=hi, step=st, description=d, continuous_update=False,
                                style={"description_width": "initial"}, layout=w.Layout(width="420px"))
               for k, (d, lo, hi, st, v0) in SLIDERS.items()}
    tables = w.HTML(layout=w.Layout(width="auto"))
    tables.add_class("eadrc-tables")
    image = w.Image(format="png", layout=w.Layout(width="auto", max_width="100%"))
    image.add_class("eadrc-figure")
    status = w.HTML()
    status.add_class("eadrc-status")
    count = [0]

    def redraw(change=None):
        try:
            u = update(**{k: s.value for k, s in sliders.items()}, ts=ts, duration=duration, draw=False)
        except InputError as exc:  # a design the library refuses: say why, keep the sliders alive
            status.value = f"<pre>{html.escape(str(exc))}</pre>(below: the last design it accepted)"
            return
        tables.value = markdown_table_html(u.margins_markdown + "\n\n" + u.exp1_markdown)  # first: it is quick
        fig = tuning_view_figure(u.view)
        try:
            image.value = figure_png(fig, dpi)
        finally:
            close_figure(fig)  # drawn into the Image, never shown by the inline backend
        count[0] += 1
        status.value = f"view {count[0]}"

    for s in sliders.values():
        s.observe(redraw, names="value")
    redraw()
    return w.VBox([w.HBox([w.VBox([sliders["wc"], sliders["wo"]]), w.VBox([sliders["wr"], sliders["b0"]])]),
                   status, tables, image])
