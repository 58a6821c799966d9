"""The validation of a policy: static and time-varying checks on the exact simulator, a check
on gymnasium, and the reliability certificate, as one flat dict of metrics."""
from __future__ import annotations

import logging
from typing import Sequence

from torchrl_prorl.evaluation.episodes import Episodes, Policy, run_episodes
from torchrl_prorl.evaluation.gym_episodes import run_gym_episodes
from torchrl_prorl.evaluation.summary import summarize
from torchrl_prorl.tasks import Task
from torchrl_prorl.uncertainty import Uncertainty

__all__ = ["CHECKS", "validate"]

logger = logging.getLogger(__name__)

#: The default checks of :func:`validate`, as ``(variation, episodes)`` pairs; the paper's check
#: (100 realizations), a larger one for the certificate, and the two time-varying ones.
CHECKS: tuple[tuple[str, int], ...] = (
    ("static", 100),
    ("static", 1000),
    ("drift", 1000),
    ("abrupt", 1000),
)


def validate(
    policy: Policy,
    task: Task,
    uncertainty: Uncertainty | None = None,
    *,
    checks: Sequence[tuple[str, int]] = CHECKS,
    gym_episodes: int = 100,
    horizon: int | None = None,
    seed: int = 0,
    confidence: float = 0.95,
) -> dict[str, float]:
    """The validation of a policy: :func:`summarize` of every check, with prefixed keys.

    Each check ``(variation, episodes)`` is one :func:`run_episodes` batch, the ``i``-th with
    seed ``seed + i``; its keys are prefixed ``f"{variation}_{episodes}/"``, e.g.
    ``static_100/success_rate`` (the paper's check), ``static_1000/return_p5``,
    ``drift_1000/success_rate``. ``gym_{gym_episodes}/`` is :func:`run_gym_episodes` with seed
    ``seed``: with the default checks it meets the φ and initial states of ``static_100``.

    The ``certificate/`` keys are those of the static check with the most episodes:
    ``episodes``, ``successes``, ``confidence`` and ``reliability_lower``, the Clopper-Pearson
    bound of :func:`~torchrl_prorl.evaluation.clopper_pearson_lower`. ``transitions`` is the
    number of simulator steps the whole validation used (each check's own count is under its
    prefix).

    Args:
        policy: as in :func:`run_episodes`.
        task: the task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        checks: the ``(variation, episodes)`` batches to run.
        gym_episodes: episodes on gymnasium's own env; 0 skips that check.
        horizon: the steps per episode; defaults to ``task.horizon``.
        seed: the seed of the first check.
        confidence: the confidence of the success bounds.

    Examples:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl_prorl.evaluation import validate
        >>> from torchrl_prorl.tasks import CartPole
        >>> push_right = TensorDictModule(
        ...     lambda obs: torch.tensor([0, 1]).expand(*obs.shape[:-1], 2),
        ...     in_keys=["observation"],
        ...     out_keys=["action"],
        ... )
        >>> checks = [("static", 20), ("drift", 20)]
        >>> metrics = validate(push_right, CartPole(), checks=checks, gym_episodes=2)
        >>> metrics["static_20/success_rate"], metrics["certificate/reliability_lower"]
        (0.0, 0.0)
        >>> prefixes = ("static_20", "drift_20", "gym_2")
        >>> metrics["transitions"] == sum(metrics[f"{p}/transitions"] for p in prefixes)
        True
    """
    if not isinstance(gym_episodes, int) or gym_episodes < 0:
        raise ValueError(f"gym_episodes must be an int >= 0, got {gym_episodes!r}")
    prefixes = [f"{variation}_{episodes}" for variation, episodes in checks]
    if len(set(prefixes)) != len(prefixes):
        raise ValueError(f"checks must be distinct (variation, episodes) pairs, got {list(checks)}")
    static = [episodes for variation, episodes in checks if variation == "static"]
    if not static:
        raise ValueError(
            f"checks must include a static check for the certificate, got {list(checks)}"
        )
    metrics: dict[str, float] = {}

    def add(prefix: str, result: Episodes) -> None:
        summary = summarize(result, task, confidence=confidence)
        logger.info("%s: success rate %.4f", prefix, summary["success_rate"])
        metrics.update({f"{prefix}/{k}": v for k, v in summary.items()})

    for i, (prefix, (variation, episodes)) in enumerate(zip(prefixes, checks)):
        add(
            prefix,
            run_episodes(
                policy, task, uncertainty, episodes=episodes, variation=variation,
                horizon=horizon, seed=seed + i,
            ),
        )
    if gym_episodes:
        prefixes.append(f"gym_{gym_episodes}")
        add(
            prefixes[-1],
            run_gym_episodes(
                policy, task, uncertainty, episodes=gym_episodes, horizon=horizon, seed=seed
            ),
        )
    best = f"static_{max(static)}"
    successes = round(metrics[f"{best}/success_rate"] * metrics[f"{best}/episodes"])
    metrics["certificate/episodes"] = metrics[f"{best}/episodes"]
    metrics["certificate/successes"] = successes
    metrics["certificate/confidence"] = confidence
    metrics["certificate/reliability_lower"] = metrics[f"{best}/success_lower"]
    metrics["transitions"] = sum(metrics[f"{prefix}/transitions"] for prefix in prefixes)
    return metrics
