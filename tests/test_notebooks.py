"""The notebooks in notebooks/ run headless, their stored outputs match a fresh run, they show their figures.

The notebooks are stored *with* their outputs (a reader sees the figures, tables and derivations on GitHub or
in JupyterLab without running anything). The outputs are those of a full-size run, written by::

    .venv/bin/python tests/test_notebooks.py --store            # every notebook
    .venv/bin/python tests/test_notebooks.py --store 03 07      # those whose name starts with 03 or 07

(the same execution as the test below, in a temporary working directory, without ``EADRC_NOTEBOOK_TEST``; no
timing metadata, no widget state, PNG figures palette-encoded; the outputs of cells tagged ``ui`` — the live
sliders — are not stored).

Comparison scheme (``test_notebook_matches_its_stored_outputs``): each notebook is executed afresh with
``EADRC_NOTEBOOK_TEST=1``, which a notebook's first cell reads (``TEST``) to shorten its heavy parts, and
compared with the stored file code cell by code cell:

* numbers: every number in the cell's text outputs (stdout, and the ``text/plain``, ``text/markdown``,
  ``text/html``, ``text/latex`` data of display/result outputs; memory addresses ``0x…`` dropped) must agree
  with the stored one in count and pairwise (:func:`close`): within one unit of the last printed digit (a
  rounding that flips on another CPU's last bit: stored ``0.01188``, fresh ``0.01189``; ``5.18e-12`` vs
  ``5.183e-12``), or within 1e-6 relative (numbers printed in full); compared as decimals, exactly;
* a cell may widen this with the tags ``rel-tol=X`` (relative) and ``abs-tol=X`` (absolute, in the printed
  unit), each stated with its reason in a comment of the cell's source that repeats the tag
  (``test_tolerance_tags_are_explained``): a simulation whose metrics move by percent when one sample crosses
  an encoder step (``tests/bench/sensitivity_experiments.py``), a residual that is rounding noise;
* the text around the numbers (numbers replaced by a placeholder) must be the same, up to alignment: the
  horizontal white space beside a number and the length of a table's rules (``|---|``, ``====``) follow the
  printed widths and are not compared, any other run of spaces counts as one;
* images: a cell whose source calls a plotting function (:data:`PLOT_CALL`) must have an ``image/png`` output,
  in the stored file and in the fresh run; the number of images of every cell must agree;
* no cell may raise.

A cell whose results depend on the reduced size carries the tag ``size-dependent``: under the test setting its
numbers and text are not compared (it must still run and show its images). ``EADRC_NOTEBOOK_FULL=1`` runs the
test at full size, and then every cell is compared. A notebook with a ``size-dependent`` cell must read
``EADRC_NOTEBOOK_TEST`` (else the tag hides a comparison for nothing). Cells tagged ``ui`` (widgets) are executed,
never compared. The stored files hold no path of the machine they were stored on (``test_no_machine_paths``).
"""

from __future__ import annotations

import math
import os
import pathlib
import re
import sys
import tempfile
from decimal import Decimal

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = pathlib.Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))

REL_TOL = 1e-6
SIZE_TAG = "size-dependent"
UI_TAG = "ui"
TEXT_MIMES = ("text/plain", "text/markdown", "text/html", "text/latex")
PLOT_CALL = re.compile(
    r"\b(?:plot_\w+|\w+_plot|\w+_figure|tv\.update|plt\.(?:subplots|figure|plot))\s*\(|\.(?:plot|semilogx|semilogy|loglog)\s*\("
)
"""A call in a cell's source that draws a figure (the plot_* modules' functions, pyplot, Axes plotting, the
interactive view's update)."""

NUMBER = re.compile(r"[-+−]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?|\bnan\b|\binf\b")
ADDRESS = re.compile(r"0x[0-9a-fA-F]+")


def _tags(cell) -> set[str]:
    return set(cell.get("metadata", {}).get("tags", []))


def execute(path: pathlib.Path, *, test: bool) -> nbformat.NotebookNode:
    """Run the notebook at ``path`` (``test``: with ``EADRC_NOTEBOOK_TEST=1``) in a temporary directory."""
    nb = nbformat.read(path, as_version=4)
    env = {"EADRC_NOTEBOOK_TEST": "1" if test else "0", "MPLBACKEND": "module://matplotlib_inline.backend_inline"}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            NotebookClient(nb, timeout=600, kernel_name="python3", record_timing=False, store_widget_state=True,
                           resources={"metadata": {"path": tmp}}).execute()
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return nb


def _texts(cell) -> list[str]:
    """The text outputs of ``cell``; consecutive stdout messages joined into one (the kernel flushes a cell's
    stdout in pieces whose boundaries depend on timing, so one print may arrive as one message or as several)."""
    out: list[str] = []
    stream = False  # whether out[-1] is stdout text
    for o in cell.get("outputs", []):
        if o.output_type == "stream" and o.name == "stdout":
            text = o.text if isinstance(o.text, str) else "".join(o.text)
            out[-1:] = [out[-1] + text] if stream else [*out[-1:], text]
            stream = True
        elif o.output_type in ("display_data", "execute_result"):
            out += [o.data[m] for m in TEXT_MIMES if m in o.data]
            stream = False
    return [ADDRESS.sub("0x…", t if isinstance(t, str) else "".join(t)) for t in out]


def _number_strings(text: str) -> list[str]:
    return [m.replace("−", "-") for m in NUMBER.findall(text)]


RULE = re.compile(r"([-=─━])\1{2,}")
SPACE_BY_NUMBER = re.compile(r"[ \t]*#[ \t]*")
SPACES = re.compile(r"[ \t]+")


def masked(text: str) -> str:
    """``text`` with every number replaced by ``#`` and its alignment (see the module docstring) normalised."""
    t = SPACE_BY_NUMBER.sub("#", NUMBER.sub("#", text))
    t = RULE.sub(r"\1\1\1", t)
    return "\n".join(SPACES.sub(" ", line).strip() for line in t.split("\n"))


def numbers_and_text(cell) -> tuple[list[str], str]:
    """The numbers of a cell's text outputs as printed, and the text with every number replaced by ``#``
    (:func:`masked`)."""
    text = "\n".join(_texts(cell))
    return _number_strings(text), masked(text)


def images(cell) -> int:
    return sum("image/png" in o.get("data", {}) for o in cell.get("outputs", []))


def calls_plot(cell) -> bool:
    return bool(PLOT_CALL.search(cell.source))


def _unit(s: str) -> Decimal | None:
    """One unit of the last printed digit of the number ``s`` (``"0.01188"``: 1e-5; ``"5.18e-12"``: 1e-14),
    None for a number of one significant digit (``"2"``, ``"0.5"``, ``"3e-05"``, ``"10000"``): a flip of its only
    digit is a change of 10 % or more, a count or a coarse value, not a rounding of the last bit."""
    mantissa = re.split("[eE]", s)[0].lstrip("+-")
    significant = mantissa.replace(".", "").lstrip("0")
    if "." not in mantissa:  # the trailing zeros of an integer may be padding ("10000")
        significant = significant.rstrip("0")
    if len(significant) < 2:
        return None
    return Decimal(1).scaleb(Decimal(s).as_tuple().exponent)


TOL_TAGS = ("rel-tol=", "abs-tol=")


def tolerances(cell) -> tuple[float, float]:
    """The cell's relative and absolute tolerance: :data:`REL_TOL` and 0 unless its tags say otherwise."""
    rel, abs_ = REL_TOL, 0.0
    for t in _tags(cell):
        if t.startswith("rel-tol="):
            rel = float(t.partition("=")[2])
        elif t.startswith("abs-tol="):
            abs_ = float(t.partition("=")[2])
    return rel, abs_


def close(a: str | float, b: str | float, rel: float = REL_TOL, abs_: float = 0.0) -> bool:
    """Whether the stored number ``a`` and the fresh ``b`` (as printed) agree: equal; or within one unit of the
    last printed digit of either (the coarser of those with two or more significant digits, :func:`_unit`:
    ``%g`` drops trailing zeros, so ``0.0119`` may be ``0.01190`` or a rounding to 3 digits); or within
    ``rel`` relative or ``abs_`` absolute. NaN agrees with NaN only, an infinity with the same infinity."""
    fa, fb = float(a), float(b)
    if math.isnan(fa) or math.isnan(fb):
        return math.isnan(fa) and math.isnan(fb)
    if math.isinf(fa) or math.isinf(fb):
        return fa == fb
    if math.isclose(fa, fb, rel_tol=rel, abs_tol=abs_):
        return True
    da, db = Decimal(str(a)), Decimal(str(b))
    units = [u for u in (_unit(str(a)), _unit(str(b))) if u is not None]
    return bool(units) and abs(da - db) <= max(units)


def compare(stored: nbformat.NotebookNode, fresh: nbformat.NotebookNode, *, reduced: bool) -> list[str]:
    """Differences between a stored notebook and a fresh run of it (empty: they agree); see the module docstring."""
    problems = []
    code = [(i, s, f) for i, (s, f) in enumerate(zip(stored.cells, fresh.cells, strict=True)) if s.cell_type == "code"]
    for i, s, f in code:
        where = f"cell {i} ({s.source.splitlines()[0][:50] if s.source else ''!r})"
        errors = [o for o in f.get("outputs", []) if o.output_type == "error"]
        if errors:
            problems.append(f"{where}: raised {errors[0].ename}: {errors[0].evalue}")
            continue
        if UI_TAG in _tags(s):
            continue
        if calls_plot(s):
            if not images(s):
                problems.append(f"{where}: plots, but the stored notebook has no image/png output")
            if not images(f):
                problems.append(f"{where}: plots, but the fresh run shows no image/png output")
        if images(s) != images(f):
            problems.append(f"{where}: {images(s)} stored images, {images(f)} in the fresh run")
        if reduced and SIZE_TAG in _tags(s):
            continue
        (ns, ts), (nf, tf) = numbers_and_text(s), numbers_and_text(f)
        if ts != tf:
            problems.append(f"{where}: text differs\n--- stored\n{ts[:2000]}\n--- fresh\n{tf[:2000]}")
        elif len(ns) != len(nf):
            problems.append(f"{where}: {len(ns)} stored numbers, {len(nf)} fresh")
        else:
            rel, abs_ = tolerances(s)
            bad = [(a, b) for a, b in zip(ns, nf, strict=True) if not close(a, b, rel, abs_)]
            if bad:
                problems.append(f"{where}: {len(bad)} numbers differ beyond a unit of their last printed digit and "
                                f"{rel:g} relative{f' and {abs_:g} absolute' if abs_ else ''}, e.g. stored "
                                f"{bad[0][0]} vs fresh {bad[0][1]}")
    return problems


def small_png(data: str) -> str:
    """A base64 PNG re-encoded with a 256-colour palette (figures: a few colours, 3-4x smaller), if smaller."""
    import base64
    import io

    from PIL import Image

    raw = base64.b64decode(data)
    im = Image.open(io.BytesIO(raw))
    out = io.BytesIO()
    im.convert("RGB").quantize(colors=256).save(out, format="PNG", optimize=True)
    return base64.b64encode(out.getvalue()).decode("ascii") + "\n" if out.tell() < len(raw) else data


def clean_for_storing(nb: nbformat.NotebookNode) -> nbformat.NotebookNode:
    """The executed notebook as stored: no outputs of ``ui`` cells, no widget state, a generic kernelspec, the
    PNG figures palette-encoded (:func:`small_png`), the kernel's ``language_info`` as it reported it (JupyterLab
    writes the kernel's into the notebook when it connects: a notebook stored with less opens as modified)."""
    for c in nb.cells:
        for o in c.get("outputs", []):
            if "image/png" in o.get("data", {}):
                o.data["image/png"] = small_png(o.data["image/png"])
        if c.cell_type == "code" and UI_TAG in _tags(c):
            c.outputs = []
            c.execution_count = None
        c.get("metadata", {}).pop("execution", None)
    nb.metadata.pop("widgets", None)
    nb.metadata["kernelspec"] = {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}
    return nb


def machine_paths(text: str) -> list[str]:
    """Paths of this machine found in ``text`` (the repository, the home directory, /tmp, /work)."""
    needles = {str(ROOT), str(pathlib.Path.home()) + "/", "/tmp/", tempfile.gettempdir() + "/"}
    return sorted(n for n in needles if len(n) > 2 and n in text)


# -- tests --------------------------------------------------------------------------------------------------------
def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 6
    assert any("interactive" in p.name for p in NOTEBOOKS)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_stored_notebook_has_outputs_and_its_figures(path):
    """Stored with outputs: every code cell (but ``ui`` cells) has run, every plotting cell holds a PNG."""
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code
    for c in code:
        if UI_TAG in _tags(c):
            continue
        assert c.execution_count is not None, f"{path.name}: not executed: {c.source[:60]!r}"
        assert not [o for o in c.outputs if o.output_type == "error"], f"{path.name}: stored error"
        if calls_plot(c):
            assert images(c) >= 1, f"{path.name}: no stored image for {c.source[:60]!r}"
    if any(SIZE_TAG in _tags(c) for c in code):
        assert "EADRC_NOTEBOOK_TEST" in code[0].source, f"{path.name}: size-dependent cells, no test setting read"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_no_machine_paths(path):
    found = machine_paths(path.read_text(encoding="utf-8"))
    assert not found, f"{path.name} holds {found}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_tolerance_tags_are_explained(path):
    """A cell compared more loosely than :data:`REL_TOL` says why: a comment in its source repeats the tag."""
    for c in nbformat.read(path, as_version=4).cells:
        for t in _tags(c):
            if t.startswith(TOL_TAGS):
                assert 0 < float(t.partition("=")[2]) < 1, f"{path.name}: {t}: a tolerance in (0, 1)"
                assert any(line.lstrip().startswith("#") and t in line for line in c.source.splitlines()), \
                    f"{path.name}: tag {t} without a comment that repeats it in the cell {c.source[:50]!r}"


def test_png_figures_are_modest():
    """The figures are stored at a modest dpi: no notebook file above 1.5 MB."""
    sizes = {p.name: p.stat().st_size for p in NOTEBOOKS}
    assert max(sizes.values()) < 1_500_000, sizes


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_matches_its_stored_outputs(path):
    full = os.environ.get("EADRC_NOTEBOOK_FULL") == "1"
    stored = nbformat.read(path, as_version=4)
    fresh = execute(path, test=not full)
    problems = compare(stored, fresh, reduced=not full)
    assert not problems, f"{path.name} (re-store: python tests/test_notebooks.py --store {path.name[:2]}):\n" + \
        "\n".join(problems)


# -- the comparison itself ----------------------------------------------------------------------------------------
def _nb(*cells):
    nb = nbformat.v4.new_notebook()
    nb.cells = list(cells)
    return nb


def _cell(src, text=None, png=False, tags=()):
    c = nbformat.v4.new_code_cell(src)
    c.execution_count = 1
    if text is not None:
        c.outputs.append(nbformat.v4.new_output("execute_result", data={"text/plain": text}, execution_count=1))
    if png:
        c.outputs.append(nbformat.v4.new_output("display_data", data={"image/png": "iVBOR", "text/plain": "<Figure>"}))
    if tags:
        c.metadata["tags"] = list(tags)
    return c


def test_compare_accepts_numbers_within_the_tolerance_and_refuses_beyond():
    a = _nb(_cell("x", "PM 26.37 deg, -GM −9.923 dB at 0x7f00aa"))
    assert compare(a, _nb(_cell("x", "PM 26.3700001 deg, -GM −9.923 dB at 0x7f11bb")), reduced=True) == []
    assert compare(a, _nb(_cell("x", "PM 26.38 deg, -GM −9.922 dB at 0x1")), reduced=True) == []  # a rounding
    bad = compare(a, _nb(_cell("x", "PM 26.39 deg, -GM −9.923 dB at 0x7f11bb")), reduced=True)  # two units
    assert len(bad) == 1 and "beyond a unit of their last printed digit and 1e-06 relative" in bad[0]
    assert "stored 26.37 vs fresh 26.39" in bad[0]
    assert compare(a, _nb(_cell("x", "PM 26.37 rad, -GM −9.923 dB")), reduced=True)[0].count("text differs") == 1
    assert "text differs" in compare(a, _nb(_cell("x", "PM 26.37 deg, -GM −9.923 dB 1")), reduced=True)[0]
    assert compare(_nb(_cell("x", "0.0 nan")), _nb(_cell("x", "0.0 nan")), reduced=True) == []
    assert compare(_nb(_cell("x", "0.0")), _nb(_cell("x", "1e-300")), reduced=True)  # no absolute floor


@pytest.mark.parametrize(("stored", "fresh"), [
    ("RMS e 0.01188 rad", "RMS e 0.01189 rad"),  # the last digit flips
    ("disk 5.18e-12", "disk 5.183e-12"),  # %.4g drops a trailing zero on one side
    ("x 0.09999", "x 0.1"),  # a carry into the next digit
    ("x 0.5", "x 0.4999"),  # one side printed with one digit: the other side's unit
    ("u 123456.789012", "u 123456.789"),  # printed in full: 1e-6 relative
    ("a −1.5e-03 b", "a -0.0015 b"),  # another spelling of the same number
    ("n 10000 samples", "n 10000 samples"),
    ("x nan inf −inf", "x nan inf −inf"),
    ("| run | e |\n|---|---|\n| reso | 0.01188 |", "| run  | e        |\n|------|----------|\n| reso | 0.011889 |"),
    ("  PM    start  23.97  tuned  21.5  deg", "  PM    start  23.97  tuned   21.51 deg"),  # padding of a column
])
def test_compare_passes_a_rounding_or_an_alignment(stored, fresh):
    assert compare(_nb(_cell("x", stored)), _nb(_cell("x", fresh)), reduced=True) == []


@pytest.mark.parametrize(("stored", "fresh", "says"), [
    ("RMS e 0.01188 rad", "RMS e 0.01188 deg", "text differs"),  # a changed word
    ("RMS e 0.0119 rad", "RMS e 0.0117 rad", "beyond a unit"),  # 2 units of the last digit
    ("RMS e 0.01188 rad", "RMS e 0.01186 rad", "beyond a unit"),
    ("disk 5.18e-12", "disk 5.16e-12", "beyond a unit"),
    ("n 2 discs", "n 3 discs", "beyond a unit"),  # one significant digit: a count, compared to 1e-6
    ("x 0.5", "x 0.6", "beyond a unit"),
    ("x nan", "x 1.5", "beyond a unit"),
    ("x inf", "x 1e308", "beyond a unit"),
    ("| a | 1.25 |\n| b | 2.5 |", "| a | 1.25 |", "text differs"),  # a missing row
    ("| a | 1.25 | 3.5 |", "| a | 1.25 |  |", "text differs"),  # a missing cell
    ("PM 23.97 deg", "PM23.97deg", None),  # white space beside a number is alignment: passes
    ("start design tuned", "start  design\ttuned", None),  # a run of spaces counts as one
    ("start design", "startdesign", "text differs"),  # but not none
])
def test_compare_refuses_a_change(stored, fresh, says):
    got = compare(_nb(_cell("x", stored)), _nb(_cell("x", fresh)), reduced=True)
    if says is None:
        assert got == []
    else:
        assert len(got) == 1 and says in got[0], got


def test_a_cell_s_tolerance_tags_widen_its_comparison_only():
    tagged = _cell("x", "e 0.0003254 rad, r 1.309e-11 rad", tags=("rel-tol=0.15", "abs-tol=1e-9"))
    assert tolerances(tagged) == (0.15, 1e-9) and tolerances(_cell("x", "1")) == (REL_TOL, 0.0)
    fresh = _cell("x", "e 0.0003261 rad, r 1.613e-11 rad")
    assert compare(_nb(tagged), _nb(fresh), reduced=True) == []
    assert compare(_nb(_cell("x", "e 0.0003254 rad, r 1.309e-11 rad")), _nb(fresh), reduced=True)
    far = compare(_nb(tagged), _nb(_cell("x", "e 0.0004 rad, r 1.613e-11 rad")), reduced=True)
    assert len(far) == 1 and "0.15 relative and 1e-09 absolute" in far[0]


def test_close_is_a_unit_of_the_last_printed_digit():
    assert close("0.01188", "0.01189") and not close("0.01188", "0.01190")
    assert close("1.0", "1.1") and not close("1.0", "1.2")  # a trailing zero after the point is printed: 2 digits
    assert close("250", "251") and not close("250", "252")
    assert close("10000", "10001") and close("10001", "10000")  # the finer print's unit, either side
    assert close("0.01188", "0.0119")  # the shorter print may have dropped a trailing zero (%g): its unit
    assert close("1.0e+03", "1.1e+03") and not close("1.0e+03", "1.2e+03")
    assert not close("7", "8") and close("7", "7.000001")


def test_compare_skips_size_dependent_cells_only_in_a_reduced_run():
    a = _nb(_cell("x", "n 16", tags=(SIZE_TAG,)))
    b = _nb(_cell("x", "n 2", tags=(SIZE_TAG,)))
    assert compare(a, b, reduced=True) == []
    assert compare(a, b, reduced=False)


def test_compare_requires_an_image_where_a_cell_plots():
    src = "plot_time.plot_run(r);"
    assert compare(_nb(_cell(src, png=True)), _nb(_cell(src, png=True)), reduced=True) == []
    missing = compare(_nb(_cell(src)), _nb(_cell(src, png=True)), reduced=True)
    assert any("stored notebook has no image" in p for p in missing)
    assert any("fresh run shows no image" in p for p in compare(_nb(_cell(src, png=True)), _nb(_cell(src)),
                                                                 reduced=True))
    assert calls_plot(_cell("fig, ax = plt.subplots()")) and calls_plot(_cell("pf.loop_bode_plot(d, m);"))
    assert not calls_plot(_cell("res = margins(d)"))


def test_numbers_are_read_from_text_markdown_and_latex():
    c = nbformat.v4.new_code_cell("x")
    c.outputs = [nbformat.v4.new_output("stream", name="stdout", text="a 1.5e-3\n"),
                 nbformat.v4.new_output("display_data", data={"text/markdown": "| −2 |", "text/latex": "$x^{3}$",
                                                              "text/plain": "<Markdown>"})]
    nums, text = numbers_and_text(c)
    assert nums == ["1.5e-3", "-2", "3"]
    assert "#" in text and "1.5" not in text


def test_stdout_in_pieces_compares_as_one_print():
    """The kernel may deliver one cell's stdout as one message or as several (flush timing): the same text."""
    def printed(*pieces):
        c = _cell("print(a); print(b)")
        c.outputs = [nbformat.v4.new_output("stream", name="stdout", text=t) for t in pieces]
        return c

    whole, split = printed("a 1.5\nb 2.5\n"), printed("a 1.5\n", "b 2.5\n")
    assert compare(_nb(whole), _nb(split), reduced=True) == []
    assert numbers_and_text(whole) == numbers_and_text(split)
    assert compare(_nb(whole), _nb(printed("a 1.5\n", "b 3.5\n")), reduced=True)  # a change is still seen


def main(argv: list[str]) -> int:
    if not argv or argv[0] != "--store":
        print(__doc__)
        return 2
    chosen = [p for p in NOTEBOOKS if not argv[1:] or any(p.name.startswith(a) for a in argv[1:])]
    for p in chosen:
        nb = clean_for_storing(execute(p, test=False))
        errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
        if errors:
            print(f"{p.name}: {errors[0].ename}: {errors[0].evalue}", file=sys.stderr)
            return 1
        text = nbformat.writes(nb) + "\n"
        if machine_paths(text):
            print(f"{p.name}: outputs hold {machine_paths(text)}", file=sys.stderr)
            return 1
        p.write_text(text, encoding="utf-8")
        print(f"stored {p.relative_to(ROOT)} ({len(text) // 1024} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
