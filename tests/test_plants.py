"""Plant descriptions of any kind: chains of N discs, transfer functions, measured responses, plant files.

Every model is checked against an independent path: a state space this file builds from the parameters with
its own loops (python-control evaluates it), the SymPy derivation of the chain evaluated in exact rationals,
Appendix A, and the averaged buck-converter/DC-motor equations written out here.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import sympy as sp
from eadrc.design import Chain, Design, FrdPlant, InputError, Plant, TfPlant, as_design
from eadrc.design import plants as P
from eadrc.design.plants import ecp205a

from eadrc.plants import builtin_description, builtin_names, load_plant, read_frd_csv

W = np.logspace(-1, 4, 41) * 1.013  # off the lightly damped modes' exact frequencies


def _chain_ss(J, K, c, d, sensor):
    """θ_sensor/τ of the chain, built from the equations of motion disc by disc (not from the toolkit)."""
    n = len(J)
    A = np.zeros((2 * n, 2 * n))
    for i in range(n):
        A[i, n + i] = 1.0
        A[n + i, n + i] -= c[i] / J[i]
        for j, k_, d_ in ((i - 1, K[i - 1] if i else 0.0, d[i - 1] if i else 0.0),
                          (i + 1, K[i] if i < n - 1 else 0.0, d[i] if i < n - 1 else 0.0)):
            if 0 <= j < n:  # spring i–j pulls θ_i towards θ_j
                A[n + i, i] -= k_ / J[i]
                A[n + i, j] += k_ / J[i]
                A[n + i, n + i] -= d_ / J[i]
                A[n + i, n + j] += d_ / J[i]
    B = np.zeros((2 * n, 1))
    B[n, 0] = 1.0 / J[0]
    C = np.zeros((1, 2 * n))
    C[0, sensor - 1] = 1.0
    return control.ss(A, B, C, 0.0)


CHAINS = [  # (inertias, stiffness, damping, coupling damping)
    ((0.0037, 0.0011), (1.3,), (0.002, 0.0015), (0.0,)),
    ((0.005, 0.005), (700.0,), (0.0, 0.0), (0.01,)),
    ((0.0037, 0.0011, 0.0011), (1.3, 1.2), (0.002, 0.0015, 0.0015), (0.0, 0.0)),
    ((0.01, 0.002, 0.004, 0.003), (5.0, 2.0, 3.0), (0.01, 0.0, 0.002, 0.001), (0.001, 0.0, 0.0005)),
]


@pytest.mark.parametrize("J, K, c, d", CHAINS)
def test_chain_matrices_and_tf_equal_an_independent_state_space(J, K, c, d):
    for sensor in range(1, len(J) + 1):
        p = Chain(inertias=J, stiffness=K, damping=c, coupling_damping=d, sensor=sensor)
        ref = _chain_ss(J, K, c, d, sensor)
        A, B, C = p.matrices()
        np.testing.assert_allclose(A, ref.A, rtol=1e-15, atol=0)
        np.testing.assert_array_equal(B, ref.B)
        np.testing.assert_array_equal(C, ref.C)
        want = np.array([complex(ref(1j * w)) for w in W])
        for got in (p.frequency_response(W), np.array([complex(p.transfer_function()(1j * w)) for w in W]),
                    np.array([complex(p.state_space()(1j * w)) for w in W])):
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=0)


def _rational(x: float) -> sp.Rational:
    return sp.Rational(repr(float(x)))


@pytest.mark.parametrize("n", [2, 3, 4])
@pytest.mark.parametrize("sensor", [1, 2])
def test_symbolic_chain_tf_at_numbers_equals_tf_coefficients(n, sensor):
    J, K, c, d = CHAINS[{2: 0, 3: 2, 4: 3}[n]]
    d = tuple(0.0007 * (i + 1) for i in range(n - 1))  # nonzero spring damping: the coupling terms count
    expr = P.chain_transfer_function(n, sensor, coupling=True)
    sy = P.chain_symbols(n)
    sub = {sym: _rational(v) for syms, vals in ((sy["J"], J), (sy["kappa"], K), (sy["c"], c), (sy["d"], d))
           for sym, v in zip(syms, vals, strict=True)}
    num_s, den_s = sp.fraction(sp.together(expr))
    s = sy["s"]
    num_x = [float(v) for v in sp.Poly(sp.expand(num_s.subs(sub)), s).all_coeffs()]
    den_x = [float(v) for v in sp.Poly(sp.expand(den_s.subs(sub)), s).all_coeffs()]
    p = Chain(inertias=J, stiffness=K, damping=c, coupling_damping=d, sensor=sensor)
    num, den = p.tf_coefficients()
    num = np.trim_zeros(num, "f")
    assert len(den) == len(den_x) == 2 * n + 1 and len(num) == len(num_x)
    np.testing.assert_allclose(den / den[0], np.array(den_x) / den_x[0], rtol=1e-12, atol=0)
    np.testing.assert_allclose(num / den[0], np.array(num_x) / den_x[0], rtol=1e-12, atol=0)
    # without spring damping the symbolic and numeric paths agree as well (the flag changes the model)
    p0 = p.replace(coupling_damping=None)
    expr0 = P.chain_transfer_function(n, sensor)
    f = sp.lambdify(s, expr0.subs({k: v for k, v in sub.items() if k not in sy["d"]}), "numpy")
    np.testing.assert_allclose(p0.frequency_response(W), [complex(f(1j * w)) for w in W], rtol=1e-9, atol=0)


def test_three_disc_chain_is_appendix_a_and_the_old_symbolic_derivation():
    for i in range(3):
        assert sp.simplify(P.chain_transfer_function(3, i + 1) - ecp205a.symbolic_transfer_functions()[i]) == 0
    num, den = sp.fraction(sp.together(P.chain_transfer_function(3, 1)))
    s = P.chain_symbols(3)["s"]
    a = ecp205a.appendix_a_coefficients()
    den_a = sum(a[f"a4{k}"] * s ** (7 - k) for k in range(1, 7))  # D(s) = s · (a41 s^5 + … + a46)
    num_a = sum(a[f"a1{k}"] * s ** (5 - k) for k in range(1, 6))
    assert sp.expand(num * den_a - den * num_a) == 0
    # and the numbers: Plant() (the ECP 205a) against Appendix A evaluated in floats
    p = Plant()
    av = ecp205a._appendix_a(*(float(v) for v in (p.J1, p.J2, p.J3, p.kappa1, p.kappa2, p.c1, p.c2, p.c3)))
    n_, d_ = p.tf_coefficients(1)
    np.testing.assert_allclose(d_, [av[f"a4{k}"] for k in range(1, 7)] + [0.0], rtol=1e-14)
    np.testing.assert_allclose(np.trim_zeros(n_, "f"), [av[f"a1{k}"] for k in range(1, 6)], rtol=1e-14)


@pytest.mark.parametrize("J, K, c, d", CHAINS)
def test_relative_degree_and_b_of_chains(J, K, c, d):
    n = len(J)
    for k in range(1, n + 1):
        p = Chain(inertias=J, stiffness=K, damping=c, coupling_damping=(0.0,) * (n - 1), sensor=k)
        assert p.relative_degree == 2 * k  # each spring between drive and sensor adds two integrations
        assert p.b == pytest.approx(math.prod(K[: k - 1]) / math.prod(J[:k]), rel=1e-12)
        pd = p.replace(coupling_damping=(0.002,) * (n - 1))  # damped springs pass the velocity: degree k + 1
        assert pd.relative_degree == k + 1
        assert pd.b == pytest.approx(0.002 ** (k - 1) / math.prod(J[:k]), rel=1e-12)
    assert Chain(inertias=J, stiffness=K).b == pytest.approx(1.0 / J[0], rel=1e-15)  # collocated: 1/J1


def test_relative_degree_and_b_of_transfer_functions():
    p = TfPlant(num=(0.0, 3.0, 6.0), den=(2.0, 1.0, 5.0, 0.0))
    assert p.relative_degree == 2 and p.b == 1.5 and p.integrators == 1 and p.unstable_poles == 0
    num, den = p.tf_coefficients()
    assert list(num) == [0.0, 3.0, 6.0] and list(den) == [2.0, 1.0, 5.0, 0.0]
    q = TfPlant(num=(1.0,), den=(1.0, -2.0, 0.0, 0.0))
    assert q.relative_degree == 3 and q.integrators == 2 and q.unstable_poles == 1
    # the observable canonical form has the same response
    ss = control.ss(*p.matrices(), 0.0)
    np.testing.assert_allclose([complex(ss(1j * w)) for w in W], p.frequency_response(W), rtol=1e-10)


def test_from_control_tf_ss_and_frd():
    G = control.tf([50.0, 100.0], [1.0, 3.0, 40.0, 0.0])
    p = P.from_control(G, input_limit=5.0)
    assert isinstance(p, TfPlant) and p.num == (50.0, 100.0) and p.den == (1.0, 3.0, 40.0, 0.0)
    assert p.input_limit == 5.0 and p.relative_degree == 2 and p.b == 50.0
    q = P.from_control(control.ss(G))
    np.testing.assert_allclose(q.frequency_response(W), p.frequency_response(W), rtol=1e-9)
    assert q.relative_degree == 2 and q.b == pytest.approx(50.0, rel=1e-12)
    w = np.logspace(0, 3, 60)
    f = P.from_control(control.frd(G, w), relative_degree=2, integrators=1)
    assert isinstance(f, FrdPlant) and not f.has_model and f.b is None and f.integrators == 1
    want = np.array([complex(G(1j * x)) for x in w])
    np.testing.assert_allclose(f.response, want, rtol=1e-12)
    np.testing.assert_allclose(f.frequency_response(w), want, rtol=1e-12)
    mid = np.sqrt(w[10] * w[11])  # interpolated between two points: close to the model, not equal
    assert abs(f.frequency_response([mid])[0] / complex(G(1j * mid)) - 1) < 0.05
    with pytest.raises(InputError, match="outside the measured band"):
        f.frequency_response([0.5])
    with pytest.raises(InputError, match="needs a plant model"):
        f.require_model("the stability check")
    assert P.as_plant(G) == p.replace(input_limit=None) and P.as_plant(p) is p
    with pytest.raises(InputError, match="continuous-time"):
        P.from_control(control.tf([1.0], [1.0, 0.5], dt=0.01))
    with pytest.raises(InputError, match="SISO"):
        P.from_control(control.ss(np.eye(2), np.eye(2), np.eye(2), 0))
    with pytest.raises(InputError, match="python-control"):
        P.from_control("1/s^2")


def test_design_accepts_a_python_control_plant_and_checks_the_relative_degree():
    G = control.tf([270.27], [1.0, 0.5, 0.0])
    d = Design(plant=G, wc=8.0, wo=150.0, wr=(15.0,))
    assert isinstance(d.plant, TfPlant) and d.b0 == pytest.approx(270.27)
    with pytest.raises(InputError, match=r"relative degree 3 differs from the observer's plant order n = 2"):
        Design(plant=TfPlant(num=(1.0,), den=(1.0, 0.0, 0.0, 0.0)), wc=8.0, wo=150.0, wr=(15.0,))
    d3 = as_design("reso", plant=TfPlant(num=(2.0,), den=(1.0, 0.0, 0.0, 0.0)), wc=8.0, wo=150.0, wr=(15.0,))
    assert d3.observer.n == 3 and d3.b0 == 2.0
    with pytest.raises(InputError, match="wc"):  # no defaults in a TF: nothing of the ECP 205a sneaks in
        Design(plant=TfPlant(num=(1.0,), den=(1.0, 0.0, 0.0)), wo=150.0, wr=(15.0,))


def test_with_parameters_and_replace_by_paper_names():
    p = Plant()
    q = p.with_parameters({"inertias[1]": 0.005, "stiffness[2]": 2.5, "damping[3]": 0.0})
    assert q == p.replace(J1=0.005, kappa2=2.5, c3=0.0)
    assert (q.J1, q.kappa2, q.c3, q.J2) == (0.005, 2.5, 0.0, p.J2)
    assert q.b == pytest.approx(200.0, rel=1e-12) and q.defaults == p.defaults
    assert p.replace(torque_limit=3.0).input_limit == 3.0 == p.replace(torque_limit=3.0).torque_limit
    t = TfPlant(num=(4.0,), den=(1.0, 2.0, 0.0)).with_parameters({"den[2]": 3.0, "num[1]": 5.0})
    assert t.den == (1.0, 3.0, 0.0) and t.num == (5.0,)
    with pytest.raises(InputError, match=r"unknown parameter 'mass\[1\]'.*inertias\[i\]"):
        p.with_parameters({"mass[1]": 1.0})
    with pytest.raises(InputError, match=r"'inertias\[4\]': index out of range, inertias has 3 values"):
        p.with_parameters({"inertias[4]": 1.0})
    with pytest.raises(InputError, match=r"inertias\[1\] must be > 0"):
        p.with_parameters({"inertias[1]": -1.0})
    with pytest.raises(AttributeError, match="J4"):
        _ = p.J4


def test_builtin_plants_load_and_match_their_sources():
    assert builtin_names() == ("ecp205a", "two-mass", "buck-dc-motor")
    for name in builtin_names():
        p = load_plant(name)
        assert p.builtin_name == name
        assert len(builtin_description(name)) > 20
    from eadrc.analysis.time.physical import ECP205A_PHYSICAL

    assert load_plant("ecp205a") == ECP205A_PHYSICAL
    two = load_plant("two-mass")
    JM, JL, KS, CS = 0.005, 0.005, 700.0, 0.01  # the file's source (see its header)
    assert (two.inertias, two.stiffness, two.coupling_damping) == ((JM, JL), (KS,), (CS,))
    assert two.relative_degree == 2 and two.b == 1 / JM and two.input_limit == 14.0
    modes = two.modes()
    assert modes.frequencies[1] == pytest.approx(math.sqrt(KS * (1 / JM + 1 / JL)), rel=1e-12)
    assert modes.frequencies[1] / (2 * math.pi) == pytest.approx(84.2, abs=0.05)  # "around 85 Hz"
    assert modes.antiresonances[0] == pytest.approx(math.sqrt(KS / JL), rel=1e-12)
    assert two.defaults == P.NO_DEFAULTS  # the source gives no tuning
    # the buck-converter/DC-motor TF against its averaged equations, written out here
    L, C, R, La, Ra, k, J, b = 4.94e-3, 4.7e-6, 39.2, 2.22e-3, 0.983, 0.1201, 118.2e-6, 129.6e-6
    A = np.array([[0, -1 / L, 0, 0], [1 / C, -1 / (R * C), -1 / C, 0], [0, 1 / La, -Ra / La, -k / La],
                  [0, 0, k / J, -b / J]])
    ref = control.ss(A, [[1 / L], [0], [0], [0]], [[0, 0, 0, 1.0]], 0.0)
    buck = load_plant("buck-dc-motor")
    assert buck.kind == "tf" and buck.relative_degree == 4 and buck.input_limit == 32.0
    assert (buck.input_unit, buck.output_unit) == ("V", "rad/s")
    assert buck.b == pytest.approx(k / (L * C * La * J), rel=1e-9)
    np.testing.assert_allclose(buck.frequency_response(W), [complex(ref(1j * w)) for w in W], rtol=1e-9)
    np.testing.assert_allclose(np.sort_complex(buck.poles), np.sort_complex(np.linalg.eigvals(A)), rtol=1e-9)
    assert buck.unstable_poles == 0 and buck.integrators == 0


CHAIN_TOML = """# my drive
[plant]
kind = "chain"
inertias = [0.004, 0.002]
stiffness = [3.0]
damping = [0.001, 0.0]
coupling_damping = [0.0005]
sensor = 2
input_limit = 1.5
encoder_counts = 4096

[defaults]
wc = 5.0
wo = 100.0
wr = [12.0]
"""


def test_load_user_plant_files(tmp_path):
    (tmp_path / "c.toml").write_text(CHAIN_TOML)
    c = load_plant(tmp_path / "c.toml")
    assert c == Chain(inertias=(0.004, 0.002), stiffness=(3.0,), damping=(0.001, 0.0), coupling_damping=(0.0005,),
                      sensor=2, input_limit=1.5, encoder_counts=4096,
                      defaults=P.PlantDefaults(wc=5.0, wo=100.0, wr=(12.0,)))
    assert c.relative_degree == 3 and c.builtin_name is None
    assert P.from_table(c.table(), defaults=c.defaults) == c  # the table round-trips
    (tmp_path / "t.toml").write_text('[plant]\nkind = "tf"\nnum = [2500.0]\nden = [1.0, 50.0, 0.0]\n'
                                     'input_limit = 12.0\ninput_unit = "V"\noutput_unit = "rad"\n')
    t = load_plant(str(tmp_path / "t.toml"))
    assert t == TfPlant(num=(2500.0,), den=(1.0, 50.0, 0.0), input_limit=12.0, input_unit="V")
    assert t.b == 2500.0 and t.relative_degree == 2 and t.table()["num"] == [2500.0]
    # a measured response next to its TOML file
    G = control.tf([2500.0], [1.0, 50.0, 0.0])
    w = np.logspace(-1, 3, 50)
    resp = np.array([complex(G(1j * x)) for x in w])
    phase = np.rad2deg(np.angle(resp))  # wrapped: the reader unwraps
    rows = "".join(f"{float(x)!r},{float(abs(g))!r},{float(ph)!r}\n" for x, g, ph in zip(w, resp, phase, strict=True))
    (tmp_path / "sweep.csv").write_text("w,mag,phase_deg\n" + rows)
    (tmp_path / "f.toml").write_text('[plant]\nkind = "frd"\nfile = "sweep.csv"\nrelative_degree = 2\n'
                                     'integrators = 1\n')
    f = load_plant(tmp_path / "f.toml")
    assert isinstance(f, FrdPlant) and f.source == "sweep.csv" and f.integrators == 1 and len(f.w) == 50
    np.testing.assert_allclose(f.response, resp, rtol=1e-12)
    assert f.table()["file"] == "sweep.csv"
    cols = read_frd_csv(tmp_path / "sweep.csv")
    assert [len(x) for x in cols] == [50, 50, 50] and cols[0][0] == w[0]


@pytest.mark.parametrize("make, needle", [
    (lambda: Chain(inertias=(0.0, 1.0), stiffness=(1.0,)), r"inertias\[1\] must be > 0"),
    (lambda: Chain(inertias=(1.0, 1.0), stiffness=(-1.0,)), r"stiffness\[1\] must be > 0"),
    (lambda: Chain(inertias=(1.0, 1.0), stiffness=(1.0,), sensor=3), r"sensor must be a disc index in \[1, 2\]"),
    (lambda: Chain(inertias=(1.0, 1.0), stiffness=(1.0, 2.0)), "stiffness must have 1 values, got 2"),
    (lambda: Chain(inertias=(1.0, 1.0), stiffness=(1.0,), damping=(0.1,)), "damping must have 2 values, got 1"),
    (lambda: Chain(inertias=(1.0,) * 13, stiffness=(1.0,) * 12), "inertias"),
    (lambda: TfPlant(num=(1.0, 0.0, 0.0), den=(1.0, 0.0)), "improper: numerator degree 2 > denominator degree 1"),
    (lambda: TfPlant(num=(1.0,), den=(0.0, 1.0, 0.0)), r"den\[1\] \(the leading denominator coefficient\)"),
    (lambda: TfPlant(num=(1.0, 2.0), den=(1.0, 3.0)), "relative degree 0"),
    (lambda: FrdPlant(w=(1.0, 2.0) * 4, mag=(1.0,) * 8, phase_deg=(0.0,) * 8), "w must be strictly increasing"),
    (lambda: FrdPlant(w=tuple(range(1, 9)), mag=(1.0,) * 7, phase_deg=(0.0,) * 8), "mag must have 8 values"),
    (lambda: FrdPlant(w=tuple(range(1, 5)), mag=(1.0,) * 4, phase_deg=(0.0,) * 4), "frequency-response points"),
    (lambda: P.from_table({"kind": "chain", "inertias": [1.0], "stiffness": [], "mass": 2}), "unknown key 'mass'"),
    (lambda: P.from_table({"kind": "tf", "num": [1.0]}), "needs the key 'den'"),
    (lambda: P.defaults_from_table({"wc": 8.0, "speed": 1}), "unknown key 'speed'"),
])
def test_bad_plants_are_one_line_errors_naming_the_key(make, needle):
    with pytest.raises(InputError, match=needle) as err:
        make()
    assert "\n" not in str(err.value)


def test_bad_csv_header_names_the_file(tmp_path):
    (tmp_path / "s.csv").write_text("omega,mag,phase\n1,1,0\n")
    with pytest.raises(InputError, match=r"s\.csv: the header must be exactly w,mag,phase_deg, got 'omega,mag,phase'"):
        read_frd_csv(tmp_path / "s.csv")
    (tmp_path / "t.csv").write_text("w,mag,phase_deg\n1,1\n")
    with pytest.raises(InputError, match="line 2: expected 3 values, got 2"):
        read_frd_csv(tmp_path / "t.csv")


def test_design_summary_names_the_plant_kind():
    assert Design().to_dict()["plant_kind"] == "chain"
    d = Design(plant=TfPlant(num=(270.27,), den=(1.0, 0.0, 0.0)), wc=8.0, wo=150.0, wr=(15.0,))
    assert d.to_dict()["plant_kind"] == "tf" and d.discretize(1e-3).to_dict()["plant_kind"] == "tf"
    f = P.from_control(control.frd(control.tf([270.27], [1.0, 0.0, 0.0]), np.logspace(0, 3, 40)), relative_degree=2)
    assert Design(plant=f, wc=8.0, wo=150.0, wr=(15.0,), b0=270.27).to_dict()["plant_kind"] == "frd"
