"""Tests of Φ (torchrl_prorl.uncertainty): sampling, nominal values, icdf, grids, specs."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import torch
from scipy import stats

from torchrl_prorl import (
    CartPole,
    Fixed,
    Kind,
    Parameter,
    Pendulum,
    TruncatedNormal,
    Uncertainty,
    Uniform,
)

# Sample size of the moment checks; tolerances below are derived from it.
N = 200_000


def make_phi() -> Uncertainty:
    """One parameter of each shape of distribution, with every kind."""
    return Uncertainty(
        [
            Parameter("mass", TruncatedNormal(1.0, 0.333, 0.1, 1.9), "physical"),
            Parameter("skewed", TruncatedNormal(0.0, 1.0, -0.5, 3.0), "environmental"),
            Parameter("half", TruncatedNormal(0.0, 1.0, 0.0, math.inf), Kind.PHYSICAL),
            Parameter("noise", TruncatedNormal(0.0, 0.1), "observation"),
            Parameter("push", Uniform(-1.0, 3.0), "control"),
            Parameter("fixed", Fixed(2.5), "physical"),
        ]
    )


def scipy_dist(d):
    """The frozen scipy distribution of a continuous parameter."""
    if isinstance(d, Uniform):
        return stats.uniform(loc=d.low, scale=d.high - d.low)
    a, b = (d.low - d.mean) / d.std, (d.high - d.mean) / d.std
    return stats.truncnorm(a, b, loc=d.mean, scale=d.std)


CONTINUOUS = ["mass", "skewed", "half", "noise", "push"]


# -- sampling -------------------------------------------------------------------------------


@pytest.mark.parametrize("shape", [(), (7,), (2, 3), (4, 1, 5), (3, 0)])
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_sample_batch_shape_and_dtype(shape, dtype):
    phi = make_phi()
    td = phi.sample(shape, generator=torch.Generator().manual_seed(0), dtype=dtype)
    assert td.batch_size == torch.Size(shape)
    assert set(td.keys()) == set(phi.names)
    for name in phi.names:
        assert td[name].shape == torch.Size(shape)
        assert td[name].dtype == dtype


def test_sample_is_reproducible_with_a_generator():
    phi = make_phi()
    a = phi.sample((50,), generator=torch.Generator().manual_seed(3))
    b = phi.sample((50,), generator=torch.Generator().manual_seed(3))
    c = phi.sample((50,), generator=torch.Generator().manual_seed(4))
    for name in phi.names:
        torch.testing.assert_close(a[name], b[name], rtol=0, atol=0)
    for name in CONTINUOUS:
        assert not torch.equal(a[name], c[name]), name


def test_sample_draws_are_independent_between_calls():
    phi = make_phi()
    g = torch.Generator().manual_seed(0)
    a, b = phi.sample((50,), generator=g), phi.sample((50,), generator=g)
    for name in CONTINUOUS:
        assert not torch.equal(a[name], b[name]), name


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_samples_stay_in_their_intervals(dtype):
    phi = make_phi()
    td = phi.sample((N,), generator=torch.Generator().manual_seed(1), dtype=dtype)
    for name, p in phi.parameters.items():
        x = td[name]
        assert torch.isfinite(x).all(), name
        low = torch.tensor(p.distribution.low, dtype=dtype)
        high = torch.tensor(p.distribution.high, dtype=dtype)
        assert (x >= low).all() and (x <= high).all(), name
    assert (td["fixed"] == 2.5).all()


@pytest.mark.parametrize("name", CONTINUOUS)
def test_sample_moments_and_distribution_match_scipy(name):
    phi = make_phi()
    g = torch.Generator().manual_seed(2)
    x = phi.sample((N,), generator=g, dtype=torch.float64)[name].numpy()
    ref = scipy_dist(phi[name].distribution)
    mean, var, excess_kurtosis = (float(v) for v in ref.stats(moments="mvk"))
    std = math.sqrt(var)
    # 5 standard errors of the sample mean and of the sample std (which depends on the kurtosis)
    assert abs(x.mean() - mean) < 5 * std / math.sqrt(N)
    assert abs(x.std(ddof=1) - std) < 5 * std * math.sqrt((excess_kurtosis + 2) / (4 * N))
    assert stats.kstest(x, ref.cdf).pvalue > 1e-4


# -- nominal --------------------------------------------------------------------------------


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_nominal_values(dtype):
    phi = make_phi()
    td = phi.nominal((2, 3), dtype=dtype)
    expected = {"mass": 1.0, "skewed": 0.0, "half": 0.0, "noise": 0.0, "push": 1.0, "fixed": 2.5}
    assert td.batch_size == torch.Size((2, 3))
    for name, value in expected.items():
        assert td[name].dtype == dtype
        assert (td[name] == value).all(), name
    assert phi.nominal()["mass"].shape == torch.Size(())


def test_fixed_at_nominal_samples_only_the_nominal_values():
    phi = make_phi()
    fixed = phi.fixed_at_nominal()
    assert fixed.names == phi.names
    assert all(fixed[n].kind == phi[n].kind for n in phi.names)
    td = fixed.sample((100,), generator=torch.Generator().manual_seed(0))
    nominal = phi.nominal((100,))
    for name in phi.names:
        torch.testing.assert_close(td[name], nominal[name], rtol=0, atol=0)


def test_uniform_support_spreads_only_the_bounded_dynamics_parameters():
    phi = make_phi().replace(half=TruncatedNormal(0.0, 1.0, 0.0, 2.0))
    spread = phi.uniform_support()
    assert spread.names == phi.names
    assert spread["mass"].distribution == Uniform(0.1, 1.9)
    assert spread["skewed"].distribution == Uniform(-0.5, 3.0)
    assert spread["half"].distribution == Uniform(0.0, 2.0)
    for kept in ("noise", "push", "fixed"):  # noise, a control parameter, a fixed one
        assert spread[kept] == phi[kept]
    td = spread.sample((N,), generator=torch.Generator().manual_seed(0))
    # uniform: a tenth of the draws in the interval's top tenth, where Φ puts 1.2%
    top = (td["mass"] > 1.72).double().mean().item()
    assert abs(top - 0.1) < 0.005, top


def test_uniform_support_refuses_an_unbounded_interval_naming_it():
    with pytest.raises(ValueError, match="'half' is TruncatedNormal.*unbounded"):
        make_phi().uniform_support()


# -- icdf -----------------------------------------------------------------------------------

LEVELS = torch.tensor(
    [1e-9, 1e-4, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 1 - 1e-4, 1 - 1e-9], dtype=torch.float64
)


def test_icdf_matches_scipy_ppf():
    phi = make_phi()
    u = LEVELS.unsqueeze(-1).expand(-1, len(phi))
    td = phi.icdf(u)
    assert td.batch_size == torch.Size([len(LEVELS)])
    for name in CONTINUOUS:
        expected = scipy_dist(phi[name].distribution).ppf(LEVELS.numpy())
        np.testing.assert_allclose(td[name].numpy(), expected, rtol=1e-8, atol=1e-10, err_msg=name)
        assert td[name].dtype == torch.float64
    assert (td["fixed"] == 2.5).all()


def test_icdf_is_monotone_and_maps_the_cube_onto_the_intervals():
    phi = make_phi()
    u = torch.linspace(0, 1, 1001, dtype=torch.float64).unsqueeze(-1).expand(-1, len(phi))
    td = phi.icdf(u)
    for name in CONTINUOUS:
        x = td[name]
        assert torch.isfinite(x).all(), name
        assert (x.diff() > 0).all(), name
    for name, p in phi.parameters.items():
        d = p.distribution
        if math.isfinite(d.low):
            assert td[name][0].item() == pytest.approx(d.low, abs=1e-12), name
        if math.isfinite(d.high):
            assert td[name][-1].item() == pytest.approx(d.high, abs=1e-12), name


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_icdf_keeps_batch_shape_and_dtype(dtype):
    phi = make_phi()
    u = torch.rand(2, 5, len(phi), generator=torch.Generator().manual_seed(0), dtype=dtype)
    td = phi.icdf(u)
    assert td.batch_size == torch.Size((2, 5))
    assert all(td[n].dtype == dtype for n in phi.names)


def test_icdf_rejects_a_wrong_number_of_columns():
    phi = make_phi()
    with pytest.raises(ValueError, match=rf"\[\*batch, {len(phi)}\].*\(4, 2\)"):
        phi.icdf(torch.rand(4, 2))


# -- grid -----------------------------------------------------------------------------------


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_grid_spans_n_sigma_clipped_to_the_interval(dtype):
    phi = make_phi()
    xs, ys, td = phi.grid("mass", "skewed", n=7, n_sigma=2.0, dtype=dtype)
    # mass: 1 ± 2·0.333 lies inside [0.1, 1.9]; skewed: 0 ± 2 is clipped below at -0.5
    torch.testing.assert_close(xs, torch.linspace(1 - 0.666, 1 + 0.666, 7, dtype=dtype))
    torch.testing.assert_close(ys, torch.linspace(-0.5, 2.0, 7, dtype=dtype))
    assert td.batch_size == torch.Size((7, 7))
    torch.testing.assert_close(td["mass"], xs.unsqueeze(1).expand(7, 7))
    torch.testing.assert_close(td["skewed"], ys.unsqueeze(0).expand(7, 7))
    nominal = phi.nominal((7, 7), dtype=dtype)
    for name in ("half", "noise", "push", "fixed"):
        torch.testing.assert_close(td[name], nominal[name], rtol=0, atol=0)
        assert td[name].dtype == dtype


def test_grid_is_clipped_on_both_sides_of_a_wide_span():
    phi = make_phi()
    xs, ys, _ = phi.grid("push", "mass", n=5, n_sigma=10.0)
    assert (xs[0].item(), xs[-1].item()) == pytest.approx((-1.0, 3.0))
    assert (ys[0].item(), ys[-1].item()) == pytest.approx((0.1, 1.9))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"x": "mass", "y": "bogus"}, "unknown parameter 'bogus'"),
        ({"x": "bogus", "y": "mass"}, "unknown parameter 'bogus'"),
        ({"x": "mass", "y": "mass"}, "'mass' twice"),
        ({"x": "mass", "y": "fixed"}, "'fixed' is fixed"),
        ({"x": "mass", "y": "skewed", "n": 1}, "n must be >= 2, got 1"),
        ({"x": "mass", "y": "skewed", "n_sigma": 0.0}, "n_sigma must be > 0, got 0.0"),
        ({"x": "mass", "y": "skewed", "n_sigma": -1.0}, "n_sigma must be > 0, got -1.0"),
    ],
)
def test_grid_rejects_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=re.escape(match)):
        make_phi().grid(**kwargs)


# -- selection, replacement, repr -----------------------------------------------------------


def test_select_keeps_order_and_kinds():
    phi = make_phi()
    assert phi.select("physical").names == ["mass", "half", "fixed"]
    assert phi.select(Kind.OBSERVATION, "control").names == ["noise", "push"]
    assert all(p.kind == Kind.PHYSICAL for p in phi.select("physical").parameters.values())


def test_replace_changes_only_the_named_distributions():
    phi = make_phi()
    new = phi.replace(mass=Fixed(1.5))
    assert new.names == phi.names
    assert new["mass"].distribution == Fixed(1.5) and new["mass"].kind == Kind.PHYSICAL
    assert all(new[n] == phi[n] for n in phi.names if n != "mass")
    assert phi["mass"].distribution == TruncatedNormal(1.0, 0.333, 0.1, 1.9)


def test_equality_is_by_value_and_order():
    phi = make_phi()
    assert phi == make_phi() and phi is not make_phi()
    assert phi != phi.replace(mass=Fixed(1.5))
    assert phi != Uncertainty(reversed(list(phi.parameters.values())))
    assert phi != phi.select("physical")


def test_repr_names_every_parameter_with_its_kind():
    phi = make_phi()
    lines = repr(phi).splitlines()
    for name, p in phi.parameters.items():
        matching = [line for line in lines if re.search(rf"\b{name}\b", line)]
        assert len(matching) == 1, name
        assert p.kind.value in matching[0], name
        assert type(p.distribution).__name__ in matching[0], name



def test_repr_writes_numbers_as_a_person_would():
    text = repr(CartPole().default_uncertainty())
    # masspole's interval is 0.1 * 0.1 and 1.9 * 0.1 in floating point
    assert "TruncatedNormal(mean=0.1, std=0.0333, low=0.01, high=0.19)," in text
    assert "TruncatedNormal(mean=0, std=0.1)," in text  # no infinite bounds
    assert not re.search(r"\d{7,}", text), text


@pytest.mark.parametrize(
    "distribution",
    [TruncatedNormal(1.0, 1 / 3, 0.1, 1.9), TruncatedNormal(0.0, 0.01), Uniform(-0.5, 2.0),
     Fixed(9.8)],
)
def test_distribution_repr_rebuilds_it(distribution):
    namespace = {"TruncatedNormal": TruncatedNormal, "Uniform": Uniform, "Fixed": Fixed}
    rebuilt = eval(repr(distribution), namespace)
    assert type(rebuilt) is type(distribution)
    for field in ("low", "high", "std", "nominal"):
        assert math.isclose(getattr(rebuilt, field), getattr(distribution, field), rel_tol=1e-11)


def test_parameter_repr_is_its_constructor_call():
    p = Parameter("mass", TruncatedNormal(1.0, 0.333, 0.1, 1.9), "physical")
    assert repr(p) == (
        "Parameter('mass', TruncatedNormal(mean=1, std=0.333, low=0.1, high=1.9), 'physical')"
    )
    assert eval(repr(p), {"Parameter": Parameter, "TruncatedNormal": TruncatedNormal}) == p


# -- the tasks' presets ---------------------------------------------------------------------

_NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?")


def _states(numbers: list[float], value: float) -> bool:
    return any(math.isclose(x, value, rel_tol=1e-6, abs_tol=1e-9) for x in numbers)


@pytest.mark.parametrize("task", [CartPole(), Pendulum()], ids=lambda t: t.name)
def test_presets_state_their_intervals_in_the_docstring(task):
    doc = type(task).default_uncertainty.__doc__
    assert doc, f"{type(task).__name__}.default_uncertainty has no docstring"
    numbers = [float(x) for x in _NUMBER.findall(doc)]
    truncated = 0
    for name, p in task.default_uncertainty().parameters.items():
        d = p.distribution
        if not (math.isfinite(d.low) and math.isfinite(d.high)):
            continue
        truncated += 1
        assert name in doc, name
        # the interval may be stated as [low, high], as [a, b] × the mean, or as mean ± half-width
        forms = [(d.low, d.high), (d.mean, (d.high - d.low) / 2)]
        if d.mean != 0:
            forms.append((d.low / d.mean, d.high / d.mean))
        assert any(_states(numbers, a) and _states(numbers, b) for a, b in forms), (
            f"the docstring of {type(task).__name__}.default_uncertainty does not state the "
            f"interval [{d.low}, {d.high}] of {name!r}"
        )
    assert truncated >= 3


# -- bad specifications ---------------------------------------------------------------------

nan, inf = math.nan, math.inf


@pytest.mark.parametrize(
    "distribution, match",
    [
        (TruncatedNormal(1.0, -0.1), "std of 'p' must be >= 0, got -0.1"),
        (TruncatedNormal(1.0, 0.1, 2.0, 0.0), "interval of 'p' must satisfy low < high"),
        (TruncatedNormal(1.0, 0.1, 1.0, 1.0), "interval of 'p' must satisfy low < high"),
        (Uniform(2.0, 1.0), "interval of 'p' must satisfy low < high"),
        (Uniform(1.0, 1.0), "interval of 'p' must satisfy low < high"),
        (TruncatedNormal(3.0, 0.1, 0.0, 2.0), "mean of 'p' must lie in its interval"),
        (TruncatedNormal(-0.5, 0.1, 0.0, inf), "mean of 'p' must lie in its interval"),
        (TruncatedNormal(nan, 0.1), "mean of 'p' must be finite, got nan"),
        (TruncatedNormal(inf, 0.1), "mean of 'p' must be finite, got inf"),
        (TruncatedNormal(1.0, nan), "std of 'p' must be finite, got nan"),
        (TruncatedNormal(1.0, inf), "std of 'p' must be finite, got inf"),
        (TruncatedNormal(1.0, 0.1, nan, 2.0), "low of 'p' must be finite, got nan"),
        (TruncatedNormal(1.0, 0.1, 0.0, nan), "high of 'p' must be finite, got nan"),
        (Uniform(nan, 1.0), "low of 'p' must be finite, got nan"),
        (Uniform(0.0, inf), "high of 'p' must be finite, got inf"),
        (Fixed(nan), "value of 'p' must be finite, got nan"),
        (Fixed(-inf), "value of 'p' must be finite, got -inf"),
    ],
)
def test_bad_specs_raise_naming_the_parameter(distribution, match):
    with pytest.raises(ValueError, match=re.escape(match)):
        Parameter("p", distribution, "physical")
    with pytest.raises(ValueError, match=re.escape(match.replace("'p'", "'mass'"))):
        make_phi().replace(mass=distribution)


def test_bad_parameters_raise():
    with pytest.raises(ValueError, match="'bogus' is not a valid Kind"):
        Parameter("p", Fixed(1.0), "bogus")
    with pytest.raises(TypeError, match="distribution of 'p' must be .*Fixed, got float"):
        Parameter("p", 1.0, "physical")
    with pytest.raises(ValueError, match="parameter 'p' is given twice"):
        Uncertainty([Parameter("p", Fixed(1.0), "physical"), Parameter("p", Fixed(2.0), "control")])


@pytest.mark.parametrize(
    "call",
    [
        lambda phi: phi["bogus"],
        lambda phi: phi.replace(bogus=Fixed(1.0)),
        lambda phi: phi.grid("bogus", "mass"),
    ],
    ids=["getitem", "replace", "grid"],
)
def test_unknown_names_raise_and_list_the_known_ones(call):
    with pytest.raises(ValueError, match=r"unknown parameter 'bogus'.*'mass'.*'fixed'"):
        call(make_phi())


def test_a_std_much_wider_than_the_interval_samples_the_whole_interval():
    # the CDF levels of 0.1 and 1.9 under std 1e17 are equal in float64: today every draw is 1.0
    wide = TruncatedNormal(1.0, 1e17, 0.1, 1.9)
    x = wide.sample((N,), torch.Generator().manual_seed(0), torch.float64, "cpu")
    assert 0.1 <= x.min() < 0.11 and 1.89 < x.max() <= 1.9
    torch.testing.assert_close(x.std().item(), 1.8 / math.sqrt(12), rtol=0.01, atol=0)
    levels = torch.tensor([0.0, 0.5, 1.0], dtype=torch.float64)
    torch.testing.assert_close(wide.icdf(levels), torch.tensor([0.1, 1.0, 1.9], dtype=torch.float64))


@pytest.mark.parametrize(
    "distribution, what",
    [
        (lambda: TruncatedNormal("1.0", 0.1), "mean"),
        (lambda: TruncatedNormal(1.0, torch.tensor(0.1)), "std"),
        (lambda: Uniform(0.0, "2"), "high"),
        (lambda: Fixed(True), "value"),
    ],
    ids=["str-mean", "tensor-std", "str-high", "bool-value"],
)
def test_a_value_that_is_no_number_names_the_parameter(distribution, what):
    with pytest.raises(TypeError, match=rf"{what} of 'p' must be a number, got "):
        Parameter("p", distribution(), "physical")
