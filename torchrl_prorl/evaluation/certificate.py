"""The reliability certificate: a confidence bound on the success probability under Φ."""
from __future__ import annotations

from numbers import Integral

from scipy.stats import beta

__all__ = ["clopper_pearson_lower"]


def clopper_pearson_lower(successes: int, n: int, confidence: float = 0.95) -> float:
    """The one-sided Clopper-Pearson lower confidence bound of a success probability.

    The reliability certificate: if ``n`` independent validation episodes, each under its own
    φ drawn from Φ, give ``successes`` = k successes, then with confidence ``confidence`` the
    policy's probability of success under Φ is at least

    ``p_L = Beta⁻¹(1 - confidence; k, n - k + 1)``  (``p_L = 0`` for k = 0),

    the smallest p for which k or more successes have probability ``1 - confidence``. The bound
    is exact (conservative), not asymptotic; it holds for the Φ and the episode distribution the
    episodes were drawn from, nothing beyond.

    Args:
        successes: k, the number of successful episodes.
        n: the number of episodes.
        confidence: the one-sided confidence level, in (0, 1).

    Examples:
        >>> round(clopper_pearson_lower(1000, 1000), 6)  # (1 - confidence) ** (1 / n)
        0.997009
        >>> clopper_pearson_lower(0, 100)
        0.0
    """
    if isinstance(n, bool) or not isinstance(n, Integral) or n < 1:
        raise ValueError(f"n must be an int >= 1, got {n!r}")
    if isinstance(successes, bool) or not isinstance(successes, Integral):
        raise ValueError(f"successes must be an int in [0, n={n}], got {successes!r}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be an int in [0, n={n}], got {successes!r}")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    if successes == 0:
        return 0.0
    return float(beta.ppf(1 - confidence, int(successes), int(n) - int(successes) + 1))
