"""The numeric design path (no SymPy at run time) against the SymPy closed forms it replaced.

Design's gains and matrices come from :meth:`ObserverStructure.numeric_gains` / ``numeric_model``, the plant's
from :meth:`Plant.matrices` / ``tf_coefficients``, and the margins path writes out scipy.signal's tf2zpk/ss2zpk.
Each is compared here with the symbolic derivation (evaluated exactly) or the library call it replaces, and
the paper's Tables 1–2 margins with the values computed before the change.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from eadrc.analysis import frequency as F
from eadrc.design import Design, ObserverStructure, Plant, TfPlant
from eadrc.design.observer import b_0, controller_gains, controller_gains_numeric, omega_c, omega_o
from eadrc.design.plants import ecp205a as P

from eadrc.paper import paper_grid

FAMILY = list(itertools.product((1, 2, 3), (1, 2, 3, 4), (0, 1, 2, 3)))
# (ωc, ωo, ωr…): the paper's hand tuning, a Table 2 corner (ωr ≪ ωo) and resonances above ωo
PARAMS = [(8.0, 150.0, (15.33, 40.0, 90.0)), (20.0, 480.0, (4.0, 16.0, 32.0)), (3.0, 30.0, (50.0, 70.0, 110.0))]


def _plant_of_degree(n: int) -> TfPlant:
    """b/s^n with the ECP 205a's b = 1/J1: a plant whose relative degree matches observer order n (b0 unchanged)."""
    return TfPlant(num=(1 / 0.0037,), den=(1.0,) + (0.0,) * n)


def _rational(x: float) -> sp.Rational:
    return sp.Rational(repr(float(x)))


def _exact(expr: sp.Expr, sub: dict) -> float:
    return float(sp.N(sp.sympify(expr).subs(sub), 30))


@pytest.mark.parametrize(("n", "m", "k"), FAMILY, ids=[f"n{n}-m{m}-r{k}" for n, m, k in FAMILY])
def test_numeric_gains_equal_the_sympy_closed_form(n, m, k):
    st = ObserverStructure(n, m, k)
    closed = st.gains()  # target (s + ωo)^N
    N = st.order
    for wc, wo, wrs in PARAMS:
        wr = wrs[:k]
        sub = {omega_c: _rational(wc), omega_o: _rational(wo)}
        sub |= {w: _rational(v) for w, v in zip(st.omega_r, wr, strict=True)}
        exact = np.array([_exact(g, sub) for g in closed])
        alpha = [math.comb(N, i) * wo**i for i in range(1, N + 1)]
        got = st.numeric_gains(wc, wr, alpha)
        np.testing.assert_allclose(got, exact, rtol=1e-12, atol=0)
        # the design uses them (alpha from np.poly of the poles)
        d = Design(observer=st, plant=_plant_of_degree(n), wc=wc, wo=wo, wr=wr)
        np.testing.assert_allclose(d.observer_gains, exact, rtol=1e-12, atol=0)


@pytest.mark.parametrize(("n", "m", "k"), [(2, 1, 1), (2, 3, 0), (3, 2, 2), (1, 4, 3)])
def test_numeric_model_equals_the_symbolic_matrices(n, m, k):
    st = ObserverStructure(n, m, k)
    wc, wr, b0 = 8.0, (15.33, 40.0, 90.0)[:k], 270.27
    A, b = st.numeric_model(wc, wr, b0)
    sub = {omega_c: wc, b_0: b0} | dict(zip(st.omega_r, wr, strict=True))
    np.testing.assert_array_equal(A, np.array(st.matrices.A.subs(sub), dtype=float))
    np.testing.assert_array_equal(b, np.array(st.matrices.b.subs(sub), dtype=float).ravel())
    assert controller_gains_numeric(n, wc) == tuple(float(g.subs(omega_c, wc)) for g in controller_gains(n))


def test_numeric_char_poly_parts_equal_the_symbolic_cofactors():
    st = ObserverStructure(2, 2, 2)
    wc, wr = 8.0, (15.0, 40.0)
    d, cof = st.numeric_char_poly_parts(wc, wr)
    s = sp.Symbol("s")
    sub = {omega_c: wc} | dict(zip(st.omega_r, wr, strict=True))
    dsym, csym = st.char_poly([0] * st.order), [st.char_poly([int(i == j) for j in range(st.order)]) for i in
                                                  range(st.order)]
    np.testing.assert_allclose(d, [float(c) for c in sp.Poly(dsym.subs(sub), s).all_coeffs()], rtol=1e-14)
    for i in range(st.order):
        want = sp.Poly(sp.expand((csym[i] - dsym).subs(sub)), s).all_coeffs()
        np.testing.assert_allclose(cof[st.order - len(want):, i], [float(c) for c in want], rtol=1e-14)


def test_gains_for_given_poles_equal_the_sympy_gains():
    poles = (-100.0, -120.0 + 30.0j, -120.0 - 30.0j, -200.0, -90.0)
    d = Design(wc=8.0, wr=(16.0,), poles=poles)
    st = d.observer
    sub = {omega_c: 8, st.omega_r[0]: 16}
    exact = [complex(sp.N(g.subs(sub), 30)) for g in st.gains([sp.nsimplify(p) for p in poles])]
    np.testing.assert_allclose(d.observer_gains, np.real(exact), rtol=1e-12)
    assert np.allclose(np.sort_complex(np.linalg.eigvals(d.H)), np.sort_complex(np.array(poles)), rtol=1e-8)


@pytest.mark.parametrize("plant", [Plant(), Plant(J1=0.005, c2=0.003), Plant(c1=0, c2=0, c3=0, kappa2=2.5)])
def test_plant_matrices_and_polynomials_equal_the_symbolic_model(plant):
    A, B, C = plant.matrices()
    As, Bs, Cs = P.symbolic_matrices()
    sub = {k: float(v) for k, v in plant.substitutions().items()}
    for got, sym in ((A, As), (B, Bs), (C, Cs)):
        np.testing.assert_allclose(got, np.array(sym.subs(sub).evalf(), dtype=float), rtol=1e-15, atol=0)
    for output in (1, 2, 3):
        num, den = plant.tf_coefficients(output)
        tf = plant.transfer_function(output)
        tn, td = np.asarray(tf.num[0][0], float), np.asarray(tf.den[0][0], float)
        assert den[-1] == 0.0 and td[-1] == 0.0  # the rigid-body mode: no constant term
        assert len(num) == len(den) - 1  # num padded to len(den) - 1 (strictly proper), highest power first
        num = np.trim_zeros(num, "f")
        assert len(num) == len(tn) == {1: 5, 2: 3, 3: 1}[output]  # numerator degree 4, 2, 0 for discs 1-3
        np.testing.assert_allclose(num / den[0], tn / td[0], rtol=1e-14)
        np.testing.assert_allclose(den / den[0], td / td[0], rtol=1e-14)


def test_controller_matrices_are_those_of_controller_ss():
    d = Design()
    ss = d.controller_ss()
    for got, want in zip(d.controller_matrices(), (ss.A, ss.B, ss.C, ss.D), strict=True):
        np.testing.assert_array_equal(got, want)


REFERENCE = json.loads((Path(__file__).parent / "data" / "margins_paper_grid_reference.json").read_text())["rows"]


@pytest.mark.parametrize("ts", [None, 1e-3])
def test_paper_grid_margins_unchanged_by_the_numeric_gains(ts):
    rows = [r for r in REFERENCE if r["ts"] == ts]
    designs = paper_grid(10) + paper_grid(20)
    assert len(rows) == len(designs) == 24
    for d, ref in zip(designs, rows, strict=True):
        r = F.margins(d, ts=ts)
        assert (r.observer, r.wc, r.wo, list(r.wr), r.stable) == (ref["observer"], ref["wc"], ref["wo"], ref["wr"],
                                                                 ref["stable"])
        for key in ("gm_upper_db", "gm_lower_db", "pm_deg", "w_gc", "disk_margin", "delay_margin_s"):
            assert getattr(r, key) == pytest.approx(ref[key], rel=1e-9, abs=0), (d.to_dict(), key)
