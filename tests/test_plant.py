"""Plant: Appendix A term by term, modes, state space vs transfer function, reduced model (4)–(6)."""

import numpy as np
import pytest
import sympy as sp
from eadrc.design import Plant
from eadrc.design.plants import ecp205a as P


def _coeffs(expr):
    return sp.Poly(expr, P.s).all_coeffs()


def test_transfer_functions_match_appendix_a_term_by_term():
    a = P.appendix_a_coefficients()
    tfs = P.symbolic_transfer_functions()
    den = sp.fraction(tfs[0])[1]
    D = _coeffs(den)
    assert len(D) == 7 and D[-1] == 0  # a41 s^6 + … + a46 s, no constant term (rigid-body mode)
    for i, c in enumerate(D[:-1], start=1):
        assert sp.expand(c - a[f"a4{i}"]) == 0, f"a4{i}"
    for k, tf in enumerate(tfs, start=1):
        num, d = sp.fraction(tf)
        assert sp.expand(d - den) == 0
        for i, c in enumerate(_coeffs(num), start=1):
            assert sp.expand(c - a[f"a{k}{i}"]) == 0, f"a{k}{i}"
    assert len(_coeffs(sp.fraction(tfs[0])[0])) == 5 and len(_coeffs(sp.fraction(tfs[2])[0])) == 1


def test_a43_without_the_c2c3_term_would_disagree():
    # the check above can fail: drop one product from the printed a43 and it must no longer match
    a43 = P.appendix_a_coefficients()["a43"] - P.J1 * P.C2 * P.C3
    D = _coeffs(sp.fraction(P.symbolic_transfer_functions()[0])[1])
    assert sp.expand(D[2] - a43) != 0


def test_modes_of_ecp205a():
    m = Plant().modes()
    assert m.frequencies[0] == 0.0
    assert m.frequencies[1] == pytest.approx(26.0, abs=0.05)
    assert m.frequencies[2] == pytest.approx(55.1, abs=0.05)
    np.testing.assert_allclose(m.shapes[:, 0], [1, 1, 1], atol=1e-9)  # rigid body
    # every mode satisfies (K − ω² J) χ = 0
    p = Plant()
    J = np.diag([p.J1, p.J2, p.J3])
    K = np.array([[1.3, -1.3, 0], [-1.3, 2.5, -1.2], [0, -1.2, 1.2]])
    for w, chi in zip(m.frequencies, m.shapes.T, strict=True):
        assert np.linalg.norm((K - w**2 * J) @ chi) < 1e-9
    # antiresonances are the zeros of the undamped N1 and lie between the modes
    assert 0 < m.antiresonances[0] < m.frequencies[1] < m.antiresonances[1] < m.frequencies[2]
    undamped = Plant(c1=0, c2=0, c3=0).transfer_function(1)
    zeros = np.sort(np.abs(np.imag(undamped.zeros())))
    np.testing.assert_allclose(zeros[::2], m.antiresonances, rtol=1e-9)


def test_characteristic_equation_of_paper_section_2_1_4():
    p = Plant()
    J1, J2, J3, k1, k2 = p.J1, p.J2, p.J3, p.kappa1, p.kappa2
    for w in Plant().modes().frequencies:
        val = (J1 * J2 * J3 * w**6 - (J1 * (J2 * k2 + J3 * k1 + J3 * k2) + J2 * J3 * k1) * w**4
               + (J1 * k1 * k2 + J2 * k1 * k2 + J3 * k1 * k2) * w**2)
        assert abs(val) < 1e-9 * (J1 * J2 * J3 * 55.2**6)


@pytest.mark.parametrize("output", [1, 2, 3])
def test_state_space_equals_transfer_function(output):
    p = Plant()
    ss, tf = p.state_space(output), p.transfer_function(output)
    for w in np.logspace(-1, 3, 25):
        a, b = ss(1j * w), tf(1j * w)
        assert abs(a - b) <= 1e-10 * abs(b)


def test_reduced_disturbance_reproduces_theta1_equation():
    r = P.reduced_disturbance()
    th1, th2, th3, dd2, dd3, tau = sp.symbols("theta_1 theta_2 theta_3 ddtheta_2 ddtheta_3 tau")
    # undamped eq. (1): substitute θ2'', θ3'' and compare with θ1'' = (τ − κ1 θ1 + κ1 θ2)/J1
    sub = {dd2: (P.K1 * th1 - (P.K1 + P.K2) * th2 + P.K2 * th3) / P.J2, dd3: (P.K2 * th2 - P.K2 * th3) / P.J3}
    lhs = r["theta1_ddot"].subs(sub)
    assert sp.simplify(lhs - (tau - P.K1 * th1 + P.K1 * th2) / P.J1) == 0


@pytest.mark.parametrize(
    "kwargs, name",
    [({"J1": 0}, r"inertias\[1\] \(J1\) must be > 0"), ({"kappa2": -1}, r"stiffness\[2\] \(kappa2\) must be > 0"),
     ({"c1": -0.1}, r"damping\[1\] \(c1\) must be >= 0"), ({"J2": float("nan")}, r"inertias\[2\] \(J2\) .*finite"),
     ({"coulomb": (0.1, 0.1)}, "coulomb"), ({"ripple_fraction": 1.0}, "ripple_fraction"),
     ({"torque_limit": 0}, r"input_limit \(torque_limit\) must be > 0"), ({"encoder_counts": 0}, "encoder_counts"),
     ({"noise_std": -1e-3}, "noise_std"), ({"cogging_harmonic": 0}, "cogging_harmonic")],
)
def test_bad_plant_parameters_name_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Plant(**kwargs)
