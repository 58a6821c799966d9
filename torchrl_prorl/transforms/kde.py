"""Batched Gaussian kernel density estimates over K realizations: the mode and the exceedance.

Every function takes any leading batch shape; the K realizations sit on the dimension right
after it (``[*batch, K, d]`` points, ``[*batch, K]`` values). Each dimension is standardised
over the K realizations first, and a dimension without spread (all K values equal up to
rounding) is dropped, so degenerate realizations give finite results, never NaN.
"""
from __future__ import annotations

import math

import torch

__all__ = [
    "BANDWIDTH_RULES",
    "bandwidth_factor",
    "check_bandwidth",
    "kde_exceedance",
    "kde_log_density",
    "kde_mode",
    "standardize",
]

#: The named bandwidth rules of the Gaussian KDE (a float factor is also accepted).
BANDWIDTH_RULES = ("scott", "silverman")

# torch's CPU exp takes a slow underflow path below about -87 (float32); e^-80 is already
# negligible next to the self-term e^0 of every point, so clamping changes no density.
_MIN_EXPONENT = -80.0
# A spread below this many ulps of the values' magnitude is rounding, not variation.
_SPREAD_ULPS = 64


def check_bandwidth(bandwidth: str | float) -> None:
    """Raises a ``ValueError`` unless ``bandwidth`` is a rule of :data:`BANDWIDTH_RULES` or a
    finite number > 0.

    Args:
        bandwidth: a rule name (``"scott"``, ``"silverman"``) or a kernel-width factor.

    Examples:
        >>> from torchrl_prorl.transforms.kde import check_bandwidth
        >>> check_bandwidth("scott"), check_bandwidth(0.5)
        (None, None)
        >>> check_bandwidth(-1.0)
        Traceback (most recent call last):
        ...
        ValueError: bandwidth must be a finite float > 0, got -1.0
    """
    if isinstance(bandwidth, str):
        if bandwidth not in BANDWIDTH_RULES:
            raise ValueError(
                f"bandwidth must be one of {BANDWIDTH_RULES} or a float > 0, got {bandwidth!r}"
            )
    elif isinstance(bandwidth, bool) or not isinstance(bandwidth, (int, float)):
        raise ValueError(
            f"bandwidth must be one of {BANDWIDTH_RULES} or a float > 0, got {bandwidth!r}"
        )
    elif not (math.isfinite(bandwidth) and bandwidth > 0):
        raise ValueError(f"bandwidth must be a finite float > 0, got {bandwidth}")


def bandwidth_factor(bandwidth: str | float, n: int, d: torch.Tensor) -> torch.Tensor:
    """The kernel width in units of each dimension's standard deviation.

    Scott's rule ``n^(-1/(d+4))`` and Silverman's ``(n (d+2) / 4)^(-1/(d+4))`` (scipy's
    ``gaussian_kde`` definitions), or the given number.

    Args:
        bandwidth: ``"scott"``, ``"silverman"`` or a float > 0.
        n: the number of points K.
        d: the number of (non-degenerate) dimensions, an integer tensor of any shape.

    Examples:
        >>> import torch
        >>> bandwidth_factor("scott", 1024, torch.tensor([1, 4]))
        tensor([0.2500, 0.4204])
    """
    check_bandwidth(bandwidth)
    d = d.to(torch.get_default_dtype())
    if bandwidth == "scott":
        return n ** (-1.0 / (d + 4))
    if bandwidth == "silverman":
        return (n * (d + 2) / 4) ** (-1.0 / (d + 4))
    return torch.full_like(d, float(bandwidth))


def standardize(points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Centres and scales each dimension of ``points`` ``[*batch, K, d]`` over its K points.

    Returns:
        ``(z, std)``: the standardised points ``[*batch, K, d]``, 0 on every dimension without
        spread, and the per-dimension standard deviation ``[*batch, d]``, 0 on those dimensions.

    Examples:
        >>> import torch
        >>> z, std = standardize(torch.tensor([[[0.0, 5.0], [2.0, 5.0]]]))
        >>> z
        tensor([[[-1.,  0.],
                 [ 1.,  0.]]])
        >>> std
        tensor([[1., 0.]])
    """
    mean = points.mean(-2, keepdim=True)
    std = points.std(-2, correction=0)
    scale = points.abs().amax(-2)
    active = std > _SPREAD_ULPS * torch.finfo(points.dtype).eps * scale
    z = (points - mean) / torch.where(active, std, 1.0).unsqueeze(-2)
    return torch.where(active.unsqueeze(-2), z, 0.0), torch.where(active, std, 0.0)


def kde_log_density(
    points: torch.Tensor, bandwidth: str | float = "scott", *, chunk_size: int = 2**18
) -> torch.Tensor:
    """The log density of the Gaussian KDE of each batch's K points, at each of those points.

    The kernel is a diagonal Gaussian whose width per dimension is
    :func:`bandwidth_factor` times that dimension's standard deviation; dimensions without spread
    are left out (the density lives on the others). The K × K kernel sums are computed in
    chunks of at most ``chunk_size`` elements (square tiles of the symmetric kernel matrix,
    those above the diagonal only), one ``bmm`` of the augmented coordinates
    ``[u, 1, -|u|²/2]`` per chunk, so memory stays O(chunk_size + batch · K).

    Args:
        points: ``[*batch, K, d]``.
        bandwidth: ``"scott"``, ``"silverman"`` or a float > 0 (in units of std).

    Keyword Args:
        chunk_size: the number of kernel evaluations per chunk.

    Returns:
        ``[*batch, K]``.

    Examples:
        >>> import torch
        >>> x = torch.tensor([[[0.0], [0.1], [0.2], [3.0]]])
        >>> kde_log_density(x).argmax(-1)
        tensor([1])
    """
    if points.ndim < 2:
        raise ValueError(f"points must have shape [*batch, K, d], got {tuple(points.shape)}")
    if not (isinstance(chunk_size, int) and chunk_size >= 1):
        raise ValueError(f"chunk_size must be an int >= 1, got {chunk_size!r}")
    *batch, K, D = points.shape
    z, std = standardize(points)
    d = (std > 0).sum(-1)
    h = bandwidth_factor(bandwidth, K, d).to(device=points.device, dtype=points.dtype)
    u = (z / h[..., None, None]).reshape(-1, K, D)
    half_sq = -0.5 * (u * u).sum(-1, keepdim=True)
    ones = torch.ones_like(half_sq)
    # exponent of pair (i, j): u_i·u_j - |u_i|²/2 - |u_j|²/2 = -|u_i - u_j|²/2
    queries = torch.cat([u, ones, half_sq], -1)
    keys = torch.cat([u, half_sq, ones], -1).transpose(1, 2)
    # square tiles of the symmetric K × K kernel matrix: each tile above the diagonal adds its
    # row sums to its queries and its column sums to its keys, which halves the exp work
    tile = min(K, max(1, math.isqrt(chunk_size)))
    envs = max(1, chunk_size // (tile * tile))
    sums = points.new_zeros(u.shape[0], K)
    for e in range(0, u.shape[0], envs):
        rows = slice(e, e + envs)
        for i in range(0, K, tile):
            for j in range(i, K, tile):
                block = torch.bmm(queries[rows, i : i + tile], keys[rows, :, j : j + tile])
                block.clamp_(min=_MIN_EXPONENT).exp_()
                sums[rows, i : i + tile] += block.sum(-1)
                if j != i:
                    sums[rows, j : j + tile] += block.sum(-2)
    log_std = torch.where(std > 0, std, 1.0).log().sum(-1)
    log_norm = math.log(K) + d * (0.5 * math.log(2 * math.pi)) + d * h.log() + log_std
    return sums.log().reshape(*batch, K) - log_norm.unsqueeze(-1)


def kde_mode(
    points: torch.Tensor, bandwidth: str | float = "scott", *, chunk_size: int = 2**18
) -> torch.Tensor:
    """The index of the most probable of K points under their Gaussian KDE (the paper's Eq. 8).

    Ties (all points identical) give index 0. Arguments are those of :func:`kde_log_density`.

    Returns:
        ``[*batch]`` int64 indices into the K dimension.

    Examples:
        >>> import torch
        >>> x = torch.tensor([[[5.0, 1.0], [0.0, 0.0], [0.1, 0.0], [0.0, 0.1]]])
        >>> kde_mode(x)
        tensor([1])
    """
    return kde_log_density(points, bandwidth, chunk_size=chunk_size).argmax(-1)


def kde_exceedance(
    values: torch.Tensor, threshold: float, bandwidth: str | float = "scott"
) -> torch.Tensor:
    """``Pr(V >= threshold)`` under the Gaussian KDE of K values: ``mean_k Φ((v_k - thr) / h)``.

    ``h`` is :func:`bandwidth_factor` (d = 1) times the K values' standard deviation. The
    estimate is smooth in the threshold, positive even where every value misses it. Where the
    values have no spread the kernel degenerates to the indicator ``v_k >= threshold``.

    Args:
        values: ``[*batch, K]``.
        threshold: the threshold.
        bandwidth: ``"scott"``, ``"silverman"`` or a float > 0 (in units of std).

    Returns:
        ``[*batch]``.

    Examples:
        >>> import torch
        >>> v = torch.tensor([[0.0, 1.0, 2.0], [1.0, 1.0, 1.0]])
        >>> p = kde_exceedance(v, 5.0)
        >>> bool(p[0] > 0), float(p[1])
        (True, 0.0)
    """
    K = values.shape[-1]
    _, std = standardize(values.unsqueeze(-1))
    h = bandwidth_factor(bandwidth, K, torch.ones((), dtype=torch.int64)).item() * std[..., 0]
    # log Φ keeps the far tail (torch's ndtr is 0 below about -7 in float32, -9 in float64)
    x = (values - threshold) / torch.where(h > 0, h, 1.0).unsqueeze(-1)
    smooth = (torch.special.log_ndtr(x).logsumexp(-1) - math.log(K)).exp()
    hard = (values >= threshold).to(values.dtype).mean(-1)
    return torch.where(h > 0, smooth, hard)
