"""The [uncertainty] table: distribution moments and shapes on 10⁴ draws, truncation at the physical bound,
bounds, determinism from (seed, i), and one-line errors naming the key."""

import math

import numpy as np
import pytest
from eadrc.design import Plant
from eadrc.design._validate import InputError
from eadrc.design.plants import Chain, FrdPlant, TfPlant
from eadrc.design.uncertainty import Uncertainty
from scipy import stats

N = 10_000
TABLE = {"seed": 1, "inertias[1]": {"relative": 0.2}, "stiffness[2]": {"uniform": [0.9, 1.5]},
         "damping[3]": {"normal": [0.0015, 0.0003]}}


def _draws(unc, n=N):
    rows = [unc.draw(i) for i in range(n)]
    return {k: np.array([r[k] for r in rows]) for k in unc.keys}


@pytest.fixture(scope="module")
def ecp():
    unc = Uncertainty.from_table(TABLE, Plant())
    return unc, _draws(unc)


def test_keys_and_nominal_resolution(ecp):
    unc, _ = ecp
    assert unc.keys == ("inertias[1]", "stiffness[2]", "damping[3]")
    d = unc.distributions[0]
    assert (d.a, d.b) == pytest.approx((0.0037 * 0.8, 0.0037 * 1.2), rel=1e-15)
    assert unc.table() == TABLE


def test_uniform_moments_and_bounds(ecp):
    _, x = ecp
    for key, lo, hi in (("inertias[1]", 0.0037 * 0.8, 0.0037 * 1.2), ("stiffness[2]", 0.9, 1.5)):
        v = x[key]
        assert lo <= v.min() and v.max() <= hi
        sd = (hi - lo) / math.sqrt(12.0)
        assert abs(v.mean() - 0.5 * (lo + hi)) < 4.0 * sd / math.sqrt(N), key
        assert v.std() == pytest.approx(sd, rel=0.03), key
        # the draws fill the range: the extremes lie within a few 1/N of the bounds
        assert v.min() - lo < 10.0 * (hi - lo) / N and hi - v.max() < 10.0 * (hi - lo) / N
        assert stats.kstest(v, stats.uniform(lo, hi - lo).cdf).statistic < 1.63 / math.sqrt(N)


def test_normal_far_from_its_bound_has_the_given_moments(ecp):
    _, x = ecp
    v = x["damping[3]"]  # mean 5 std above 0: truncation invisible at 10^4 draws
    assert abs(v.mean() - 0.0015) < 4.0 * 0.0003 / math.sqrt(N)
    assert v.std() == pytest.approx(0.0003, rel=0.03)
    assert stats.kstest(v, stats.norm(0.0015, 0.0003).cdf).statistic < 1.63 / math.sqrt(N)


def test_normal_on_a_positive_parameter_is_truncated_at_zero():
    # mean 1 std above 0: about 16 % of the untruncated mass lies below 0
    unc = Uncertainty.from_table({"seed": 7, "inertias[2]": {"normal": [0.001, 0.001]}}, Plant())
    v = _draws(unc)["inertias[2]"]
    assert v.min() > 0.0
    ref = stats.truncnorm(-1.0, np.inf, loc=0.001, scale=0.001)  # scipy's truncated normal, independent path
    assert abs(v.mean() - ref.mean()) < 4.0 * ref.std() / math.sqrt(N)
    assert v.std() == pytest.approx(ref.std(), rel=0.03)
    assert unc.distributions[0].mean() == pytest.approx(ref.mean(), rel=1e-12)
    assert stats.kstest(v, ref.cdf).statistic < 1.63 / math.sqrt(N)
    # the untruncated normal would fail the same test: the check can tell them apart
    assert stats.kstest(v, stats.norm(0.001, 0.001).cdf).statistic > 5.0 / math.sqrt(N)
    # every drawn plant is valid
    for i in range(50):
        assert unc.plant(i).inertias[1] > 0.0


def test_normal_on_a_nonnegative_parameter_is_truncated_at_zero():
    unc = Uncertainty.from_table({"damping[1]": {"normal": [0.0, 0.002]}}, Plant())  # half-normal
    v = _draws(unc)["damping[1]"]
    assert v.min() >= 0.0
    assert v.mean() == pytest.approx(0.002 * math.sqrt(2.0 / math.pi), rel=0.03)


def test_tf_leading_coefficient_keeps_its_sign_and_free_coefficients_are_normal():
    tf = TfPlant(num=(2.0,), den=(1.0, 3.0, 0.0))
    unc = Uncertainty.from_table({"seed": 3, "num[1]": {"normal": [-0.5, 1.0]}, "den[2]": {"normal": [3.0, 2.0]}},
                                 tf.replace(num=(-0.5,)))
    x = _draws(unc)
    assert x["num[1]"].max() < 0.0  # truncated above at 0, on the side of its mean
    ref = stats.truncnorm(-np.inf, 0.5, loc=-0.5, scale=1.0)
    assert abs(x["num[1]"].mean() - ref.mean()) < 4.0 * ref.std() / math.sqrt(N)
    assert unc.distributions[0].mean() == pytest.approx(ref.mean(), rel=1e-12)
    assert x["den[2]"].min() < 0.0  # an unconstrained coefficient is not truncated
    assert abs(x["den[2]"].mean() - 3.0) < 4.0 * 2.0 / math.sqrt(N)
    assert x["den[2]"].std() == pytest.approx(2.0, rel=0.03)
    p = unc.plant(4)
    assert p.num == (unc.draw(4)["num[1]"],) and p.den[1] == unc.draw(4)["den[2]"]


def test_relative_on_a_negative_nominal_orders_the_bounds():
    tf = TfPlant(num=(1.0,), den=(1.0, -2.0, 0.0))
    unc = Uncertainty.from_table({"den[2]": {"relative": 0.1}}, tf)
    d = unc.distributions[0]
    assert (d.a, d.b) == pytest.approx((-2.2, -1.8))
    v = _draws(unc, 1000)["den[2]"]
    assert -2.2 <= v.min() and v.max() <= -1.8


def test_zero_spread_gives_the_value():
    unc = Uncertainty.from_table({"stiffness[1]": {"relative": 0.0}, "inertias[3]": {"normal": [0.002, 0.0]}},
                                 Plant())
    assert unc.draw(9) == {"stiffness[1]": 1.3, "inertias[3]": 0.002}


def test_determinism_from_seed_and_index_only(ecp):
    unc, x = ecp
    again = Uncertainty.from_table(dict(TABLE), Plant())
    assert again.draw(123) == unc.draw(123)
    assert [again.draw(i) for i in (9999, 5, 0)] == [unc.draw(9999), unc.draw(5), unc.draw(0)]
    assert unc.draw(17)["inertias[1]"] == x["inertias[1]"][17]
    assert Uncertainty.from_table({**TABLE, "seed": 2}, Plant()).draw(0) != unc.draw(0)
    ps = unc.plants(10, 13)
    assert [p.inertias[0] for p in ps] == [unc.draw(i)["inertias[1]"] for i in (10, 11, 12)]
    p = unc.plant(11)
    assert p == Plant().with_parameters(unc.draw(11))
    assert p.stiffness[0] == 1.3 and p.input_limit == Plant().input_limit  # the rest is the nominal plant
    assert len(set(x["inertias[1]"].tolist())) == N  # distinct draws


def test_default_seed_is_zero():
    a = Uncertainty.from_table({"inertias[1]": {"relative": 0.1}}, Plant())
    b = Uncertainty.from_table({"seed": 0, "inertias[1]": {"relative": 0.1}}, Plant())
    assert a.seed == 0 and a.draw(3) == b.draw(3)


def test_two_mass_chain_indices():
    two = Chain(inertias=(0.005, 0.005), stiffness=(700.0,), coupling_damping=(0.01,))
    unc = Uncertainty.from_table({"coupling_damping[1]": {"uniform": [0.0, 0.02]}, "inertias[2]": {"relative": 0.3}},
                                 two)
    p = unc.plant(0)
    assert 0.0 <= p.coupling_damping[0] <= 0.02 and 0.0035 <= p.inertias[1] <= 0.0065


BAD = [
    ({"J1": {"relative": 0.1}}, "unknown parameter 'J1'"),
    ({"masses[1]": {"relative": 0.1}}, "unknown parameter 'masses[1]'"),
    ({"inertias[0]": {"relative": 0.1}}, "unknown parameter 'inertias[0]'"),
    ({"inertias[01]": {"relative": 0.1}}, "unknown parameter 'inertias[01]'"),
    ({"inertias[4]": {"relative": 0.1}}, "'inertias[4]': index out of range, inertias has 3 values"),
    ({"stiffness[3]": {"relative": 0.1}}, "'stiffness[3]': index out of range, stiffness has 2 values"),
    ({"inertias[1]": {"relative": -0.1}}, "'inertias[1]': relative must be >= 0"),
    ({"inertias[1]": {"relative": 1.0}}, "'inertias[1]': the lower bound 0 allows a non-physical value"),
    ({"inertias[1]": {"relative": True}}, "'inertias[1]': relative must be a number"),
    ({"inertias[1]": {"relative": "x"}}, "'inertias[1]' relative must be a finite real number"),
    ({"stiffness[1]": {"uniform": [1.5, 0.9]}}, "'stiffness[1]': uniform = [lo, hi] needs lo <= hi"),
    ({"stiffness[1]": {"uniform": [-0.1, 0.9]}}, "'stiffness[1]': the lower bound -0.1 allows a non-physical"),
    ({"damping[1]": {"uniform": [-0.001, 0.1]}}, "must be >= 0"),
    ({"stiffness[1]": {"uniform": [0.9]}}, "uniform must be a list of two numbers"),
    ({"stiffness[1]": {"uniform": [0.9, float("nan")]}}, "uniform[2] must be a finite real number"),
    ({"stiffness[1]": {"normal": [1.0, -0.1]}}, "'stiffness[1]': normal = [mean, std] needs std >= 0"),
    ({"stiffness[1]": {"normal": [0.0, 0.1]}}, "'stiffness[1]': the mean 0 allows a non-physical value"),
    ({"stiffness[1]": {"normal": [1.0, 1e16]}}, "must be in"),
    ({"stiffness[1]": {"gamma": [1.0, 0.1]}}, "'stiffness[1]' must be a table with one of relative, uniform"),
    ({"stiffness[1]": {"relative": 0.1, "normal": [1.0, 0.1]}}, "must be a table with one of"),
    ({"stiffness[1]": 0.1}, "must be a table with one of"),
    ({"damping[1]": {"relative": 0.1}}, "'damping[1]': relative spread of a nominal value 0 is no spread"),
    ({"seed": -1, "inertias[1]": {"relative": 0.1}}, "seed must be an integer >= 0"),
    ({"seed": 1.5, "inertias[1]": {"relative": 0.1}}, "seed must be an integer >= 0"),
    ({"seed": 1}, "names no parameter"),
]


@pytest.mark.parametrize(("table", "message"), BAD, ids=[m for _, m in BAD])
def test_bad_tables_raise_one_line_naming_the_key(table, message):
    plant = Plant().replace(c1=0.0) if "damping[1]" in table and "relative" in str(table) else Plant()
    with pytest.raises(InputError) as e:
        Uncertainty.from_table(table, plant)
    assert message in str(e.value) and "\n" not in str(e.value)
    assert str(e.value).startswith("[uncertainty]")


@pytest.mark.parametrize(("table", "message"), [
    ({"den[1]": {"uniform": [-0.1, 1.0]}}, "'den[1]': the range [-0.1, 1] allows 0"),
    ({"num[1]": {"relative": 1.5}}, "'num[1]': the range [-1, 5] allows 0"),
    ({"num[1]": {"normal": [0.0, 1.0]}}, "'num[1]': the mean 0 allows a non-physical value"),
    ({"num[2]": {"relative": 0.1}}, "'num[2]': index out of range, num has 1 values"),
    ({"inertias[1]": {"relative": 0.1}}, "unknown parameter 'inertias[1]' of a tf plant (allowed: num[i], den[i]"),
])
def test_bad_tf_tables(table, message):
    with pytest.raises(InputError, match=None) as e:
        Uncertainty.from_table(table, TfPlant(num=(2.0,), den=(1.0, 3.0, 0.0)))
    assert message in str(e.value)


def test_frd_plant_has_no_parameters():
    w = np.logspace(0, 2, 16)
    frd = FrdPlant(w=tuple(w), mag=tuple(1.0 / w ** 2), phase_deg=(-180.0,) * 16, relative_degree=2)
    with pytest.raises(InputError, match=r"\[uncertainty\] a frd plant has no parameters to vary"):
        Uncertainty.from_table({"inertias[1]": {"relative": 0.1}}, frd)


def test_not_a_table_and_bad_index():
    with pytest.raises(InputError, match=r"\[uncertainty\] must be a table"):
        Uncertainty.from_table([1, 2], Plant())
    unc = Uncertainty.from_table({"inertias[1]": {"relative": 0.1}}, Plant())
    with pytest.raises(InputError, match="sample index must be an integer >= 0"):
        unc.draw(-1)
