import math

import pytest
import torch
from scipy.stats import gaussian_kde

from torchrl_prorl.transforms.kde import (
    bandwidth_factor,
    kde_exceedance,
    kde_log_density,
    kde_mode,
    standardize,
)


def _direct_log_density(points: torch.Tensor, factor: float) -> torch.Tensor:
    """The KDE of ``[K, d]`` points at the points, from the textbook formula in float64."""
    x = points.double()
    width = factor * x.std(0, correction=0)
    z = (x[:, None, :] - x[None, :, :]) / width
    log_norm = torch.log(width).sum() + 0.5 * x.shape[1] * math.log(2 * math.pi)
    return torch.logsumexp(-0.5 * z.square().sum(-1), 1) - log_norm - math.log(x.shape[0])


@pytest.mark.parametrize("d", [1, 3, 6])
def test_bandwidth_factor_matches_scipy(d):
    data = torch.randn(d, 500, generator=torch.Generator().manual_seed(d)).numpy()
    kde = gaussian_kde(data)
    dims = torch.tensor([d])
    assert bandwidth_factor("scott", 500, dims).item() == pytest.approx(kde.scotts_factor())
    assert bandwidth_factor("silverman", 500, dims).item() == pytest.approx(kde.silverman_factor())
    assert bandwidth_factor(0.3, 500, dims).item() == pytest.approx(0.3)


@pytest.mark.parametrize("bandwidth", ["scott", "silverman", 0.4])
def test_log_density_matches_direct_formula(bandwidth):
    g = torch.Generator().manual_seed(1)
    points = torch.randn(3, 60, 3, generator=g, dtype=torch.float64) * torch.tensor([1.0, 5.0, 0.2])
    got = kde_log_density(points, bandwidth)
    factor = bandwidth_factor(bandwidth, 60, torch.tensor(3)).item()
    for b in range(3):
        torch.testing.assert_close(got[b], _direct_log_density(points[b], factor))


@pytest.mark.parametrize("chunk_size", [1000, 4096, 300 * 300 - 1, 300 * 300, 2 * 300 * 300 + 5])
def test_chunked_and_unchunked_agree(chunk_size):
    points = torch.randn(5, 300, 4, generator=torch.Generator().manual_seed(2))
    assert 300 % math.isqrt(1000) and 300 % math.isqrt(4096)  # ragged last tiles
    whole = kde_log_density(points, chunk_size=10**9)
    chunked = kde_log_density(points, chunk_size=chunk_size)
    torch.testing.assert_close(chunked, whole)
    assert torch.equal(chunked.argmax(-1), whole.argmax(-1))


def test_mode_recovers_mixture_mode():
    # 0.7 N(0, I) + 0.3 N((4, 4), I): the density peaks at the origin, the mean at (1.2, 1.2)
    g = torch.Generator().manual_seed(3)
    B, K = 8, 2000
    far = torch.rand(B, K, 1, generator=g) < 0.3
    points = torch.randn(B, K, 2, generator=g) + 4.0 * far
    index = kde_mode(points)
    chosen = points.take_along_dim(index[:, None, None], 1).squeeze(1)
    assert (chosen.norm(dim=-1) < 0.4).all(), chosen


def test_mode_over_leading_batch_dims():
    points = torch.randn(2, 3, 50, 2, generator=torch.Generator().manual_seed(4))
    index = kde_mode(points)
    assert index.shape == (2, 3)
    assert torch.equal(index.reshape(-1), kde_mode(points.reshape(6, 50, 2)))


def test_degenerate_dimensions_are_ignored():
    g = torch.Generator().manual_seed(5)
    active = torch.randn(4, 100, 2, generator=g)
    exact = torch.full((4, 100, 1), 3.7)
    # a constant 1000 whose K copies differ by an ulp, as a float32 computation can leave them
    ulp = torch.nextafter(torch.tensor(1000.0), torch.tensor(2000.0)) - 1000.0
    rounded = 1000.0 + ulp * torch.randint(0, 2, (4, 100, 1), generator=g)
    expected = kde_log_density(active)
    got = kde_log_density(torch.cat([exact, active, rounded], -1))
    torch.testing.assert_close(got, expected)
    z, std = standardize(torch.cat([exact, active, rounded], -1))
    assert (std[:, [0, 3]] == 0).all() and (z[..., [0, 3]] == 0).all()


def test_identical_points_give_no_nan():
    points = torch.full((3, 64, 4), 0.25)
    log_density = kde_log_density(points)
    assert torch.isfinite(log_density).all()
    assert (kde_mode(points) == 0).all()
    single = torch.randn(2, 1, 3)
    assert torch.isfinite(kde_log_density(single)).all()


def test_exceedance_matches_closed_form():
    # v ~ N(mu, 1): the KDE's expected exceedance is Pr(N(mu, 1 + h²) >= thr) with h = K^(-1/5)
    g = torch.Generator().manual_seed(6)
    B, K = 32, 4096
    mu = torch.linspace(-2.0, 2.0, B, dtype=torch.float64)
    values = mu[:, None] + torch.randn(B, K, generator=g, dtype=torch.float64)
    h = K ** (-1 / 5)
    for threshold in (-1.0, 0.0, 0.7):
        expected = torch.special.ndtr((mu - threshold) / math.sqrt(1 + h**2))
        got = kde_exceedance(values, threshold)
        tolerance = 4 * (expected * (1 - expected) / K).sqrt() + 1e-3
        assert ((got - expected).abs() <= tolerance).all()


def test_exceedance_is_smooth_where_every_value_misses():
    values = torch.randn(4, 256, generator=torch.Generator().manual_seed(7)).clamp(max=3.0)
    p = torch.stack([kde_exceedance(values, t) for t in (3.5, 4.0, 4.5)])
    assert (p > 0).all() and (p < 1e-3).all()
    assert (p[1:] < p[:-1]).all()


def test_exceedance_without_spread_is_the_indicator():
    values = torch.full((3, 10), 2.0)
    assert kde_exceedance(values, 1.0).tolist() == [1.0] * 3
    assert kde_exceedance(values, 2.0).tolist() == [1.0] * 3
    assert kde_exceedance(values, 3.0).tolist() == [0.0] * 3


@pytest.mark.parametrize("bandwidth", ["scot", -1.0, 0.0, float("nan"), True, None])
def test_bad_bandwidth_raises(bandwidth):
    with pytest.raises(ValueError, match="bandwidth must be"):
        kde_mode(torch.randn(1, 5, 2), bandwidth)
    with pytest.raises(ValueError, match="bandwidth must be"):
        kde_exceedance(torch.randn(1, 5), 0.0, bandwidth)


def test_bad_shapes_and_chunk_size_raise():
    with pytest.raises(ValueError, match=r"\[\*batch, K, d\]"):
        kde_log_density(torch.randn(5))
    with pytest.raises(ValueError, match="chunk_size must be an int >= 1, got 0"):
        kde_log_density(torch.randn(1, 5, 2), chunk_size=0)
