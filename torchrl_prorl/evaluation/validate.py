"""The validation of a policy: static and time-varying checks on the exact simulator, a check
on gymnasium, and the reliability certificate, as one flat dict of metrics."""
from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

from torchrl_prorl._checks import check_count, check_real
from torchrl_prorl.evaluation.episodes import Episodes, Policy, run_episodes
from torchrl_prorl.evaluation.gym_episodes import run_gym_episodes
from torchrl_prorl.evaluation.summary import summarize
from torchrl_prorl.tasks import Task
from torchrl_prorl.uncertainty import Uncertainty

__all__ = [
    "CHANGE_FRACTIONS",
    "CHECKS",
    "DRIFT_STDS",
    "drift_curve",
    "run_checks",
    "run_drift_curve",
    "summarize_checks",
    "validate",
]

logger = logging.getLogger(__name__)

#: The default checks of :func:`validate`, as ``(variation, episodes)`` pairs; the paper's check
#: (100 realizations), a larger one for the certificate, and the two time-varying ones.
CHECKS: tuple[tuple[str, int], ...] = (
    ("static", 100),
    ("static", 1000),
    ("drift", 1000),
    ("abrupt", 1000),
)


def run_checks(
    policy: Policy,
    task: Task,
    uncertainty: Uncertainty | None = None,
    *,
    checks: Sequence[tuple[str, int]] = CHECKS,
    gym_episodes: int = 100,
    horizon: int | None = None,
    seed: int = 0,
) -> dict[str, Episodes]:
    """The episodes of :func:`validate`'s checks, keyed by their prefixes.

    Each check ``(variation, episodes)`` is one :func:`run_episodes` batch, the ``i``-th with
    seed ``seed + i``, under the key ``f"{variation}_{episodes}"`` (e.g. ``"static_1000"``);
    ``f"gym_{gym_episodes}"`` is :func:`run_gym_episodes` with seed ``seed`` (with the default
    checks it meets the φ and initial states of ``static_100``). The keys come in that order.
    :func:`summarize_checks` turns the result into :func:`validate`'s metrics; the episodes
    themselves serve plots (:func:`~torchrl_prorl.evaluation.plot_returns`) without running a
    check again.

    Args:
        policy: as in :func:`run_episodes`.
        task: the task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        checks: the ``(variation, episodes)`` batches to run: distinct pairs, at least one
            static (the certificate's).
        gym_episodes: episodes on gymnasium's own env; 0 skips that check.
        horizon: the steps per episode; defaults to ``task.horizon``.
        seed: the seed of the first check.

    Examples:
        >>> from torchrl_prorl.evaluation import run_checks
        >>> from torchrl_prorl.tasks import CartPole
        >>> # push_right: CartPole's policy pushing right at every step (conftest.py)
        >>> results = run_checks(push_right, CartPole(), checks=[("static", 20)], gym_episodes=2)
        >>> {prefix: result.episodes for prefix, result in results.items()}
        {'static_20': 20, 'gym_2': 2}
    """
    if not isinstance(gym_episodes, int) or gym_episodes < 0:
        raise ValueError(f"gym_episodes must be an int >= 0, got {gym_episodes!r}")
    prefixes = [f"{variation}_{episodes}" for variation, episodes in checks]
    if len(set(prefixes)) != len(prefixes):
        raise ValueError(f"checks must be distinct (variation, episodes) pairs, got {list(checks)}")
    if not any(variation == "static" for variation, _ in checks):
        raise ValueError(
            f"checks must include a static check for the certificate, got {list(checks)}"
        )
    results = {
        prefix: run_episodes(
            policy, task, uncertainty, episodes=episodes, variation=variation,
            horizon=horizon, seed=seed + i,
        )
        for i, (prefix, (variation, episodes)) in enumerate(zip(prefixes, checks))
    }
    if gym_episodes:
        results[f"gym_{gym_episodes}"] = run_gym_episodes(
            policy, task, uncertainty, episodes=gym_episodes, horizon=horizon, seed=seed
        )
    return results


def _summaries(results: Mapping[str, Episodes], task: Task, confidence: float) -> dict[str, float]:
    """:func:`summarize` of each result, its keys prefixed with the result's; logs each success
    rate."""
    metrics: dict[str, float] = {}
    for prefix, result in results.items():
        summary = summarize(result, task, confidence=confidence)
        logger.info("%s: success rate %.4f", prefix, summary["success_rate"])
        metrics.update({f"{prefix}/{k}": v for k, v in summary.items()})
    return metrics


def summarize_checks(
    results: Mapping[str, Episodes], task: Task, *, confidence: float = 0.95
) -> dict[str, float]:
    """:func:`validate`'s metrics of the episodes of :func:`run_checks`.

    :func:`summarize` of every check, its keys prefixed with the check's (e.g.
    ``static_100/success_rate``, the paper's check), and the ``certificate/`` keys of the static
    check with the most episodes: ``episodes``, ``successes``, ``confidence`` and
    ``reliability_lower``, the Clopper-Pearson bound of
    :func:`~torchrl_prorl.evaluation.clopper_pearson_lower`. ``transitions`` is the number of
    simulator steps of all the checks (each check's own count is under its prefix). Logs each
    check's success rate.

    Args:
        results: the episodes of each check, keyed ``f"{variation}_{episodes}"`` or
            ``f"gym_{episodes}"`` as :func:`run_checks` returns them.
        task: their task.

    Keyword Args:
        confidence: the confidence of the success bounds.

    Examples:
        >>> from torchrl_prorl.evaluation import run_checks, summarize_checks
        >>> from torchrl_prorl.tasks import CartPole
        >>> # push_left: CartPole's policy pushing left at every step (conftest.py)
        >>> checks = [("static", 10), ("static", 30)]
        >>> results = run_checks(push_left, CartPole(), checks=checks, gym_episodes=0)
        >>> metrics = summarize_checks(results, CartPole())
        >>> metrics["certificate/episodes"]  # the static check with the most episodes
        30
        >>> metrics["transitions"] == sum(result.transitions for result in results.values())
        True
    """
    static = [prefix for prefix in results if prefix.startswith("static_")]
    if not static:
        raise ValueError(
            f"results must include a static check for the certificate, got {list(results)}"
        )
    metrics = _summaries(results, task, confidence)
    best = max(static, key=lambda prefix: results[prefix].episodes)
    successes = round(metrics[f"{best}/success_rate"] * metrics[f"{best}/episodes"])
    metrics["certificate/episodes"] = metrics[f"{best}/episodes"]
    metrics["certificate/successes"] = successes
    metrics["certificate/confidence"] = confidence
    metrics["certificate/reliability_lower"] = metrics[f"{best}/success_lower"]
    metrics["transitions"] = sum(metrics[f"{prefix}/transitions"] for prefix in results)
    return metrics


def validate(
    policy: Policy,
    task: Task,
    uncertainty: Uncertainty | None = None,
    *,
    confidence: float = 0.95,
    **settings: Any,
) -> dict[str, float]:
    """The validation of a policy: :func:`summarize_checks` of :func:`run_checks`.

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
        confidence: the confidence of the success bounds.
        settings: :func:`run_checks`' keyword arguments, its defaults where not given:
            ``checks`` (the ``(variation, episodes)`` batches to run), ``gym_episodes``
            (episodes on gymnasium's own env; 0 skips that check), ``horizon`` (the steps per
            episode; defaults to ``task.horizon``) and ``seed`` (the seed of the first check).

    Examples:
        >>> from torchrl_prorl.evaluation import validate
        >>> from torchrl_prorl.tasks import CartPole
        >>> # push_right: CartPole's policy pushing right at every step (conftest.py)
        >>> checks = [("static", 20), ("drift", 20)]
        >>> metrics = validate(push_right, CartPole(), checks=checks, gym_episodes=2)
        >>> metrics["static_20/success_rate"], metrics["certificate/reliability_lower"]
        (0.0, 0.0)
        >>> prefixes = ("static_20", "drift_20", "gym_2")
        >>> metrics["transitions"] == sum(metrics[f"{p}/transitions"] for p in prefixes)
        True
    """
    results = run_checks(policy, task, uncertainty, **settings)
    return summarize_checks(results, task, confidence=confidence)


#: The drift rates of :func:`drift_curve`, in σ of each parameter per step (the ``drift``
#: check of :data:`CHECKS` drifts at 0.05).
DRIFT_STDS: tuple[float, ...] = (0.05, 0.1, 0.2, 0.4)
#: The abrupt changes of :func:`drift_curve`, at these fractions of the horizon.
CHANGE_FRACTIONS: tuple[float, ...] = (0.25, 0.75)


def run_drift_curve(
    policy: Policy,
    task: Task,
    uncertainty: Uncertainty | None = None,
    *,
    episodes: int = 200,
    drift_stds: Sequence[float] = DRIFT_STDS,
    change_steps: Sequence[int] | None = None,
    horizon: int | None = None,
    seed: int = 0,
) -> dict[str, Episodes]:
    """The episodes of :func:`drift_curve`: one :func:`run_episodes` batch a point.

    Every point runs ``episodes`` episodes with the same ``seed``, so that they start from the
    same φ and initial states and a drift follows the same random walk, scaled (common random
    numbers: the points differ in the rate of change, not in their draws). The keys are
    ``f"drift_std_{std:g}"`` for each drift rate, then ``f"abrupt_at_{step}"`` for each change
    step.

    Args:
        policy: as in :func:`run_episodes`.
        task: the task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        episodes: the episodes of each point.
        drift_stds: the random walk's steps, σ of each parameter per step (finite, > 0).
        change_steps: the steps of the abrupt changes, each in ``[1, horizon)``; defaults to
            :data:`CHANGE_FRACTIONS` of the horizon.
        horizon: the steps per episode; defaults to ``task.horizon``.
        seed: the seed of every point.

    Examples:
        >>> from torchrl_prorl.evaluation import run_drift_curve
        >>> from torchrl_prorl.tasks import CartPole
        >>> list(run_drift_curve(push_right, CartPole(), episodes=4, drift_stds=[0.1, 0.4]))
        ['drift_std_0.1', 'drift_std_0.4', 'abrupt_at_50', 'abrupt_at_150']
    """
    horizon = check_count(task.horizon if horizon is None else horizon, "horizon")
    if change_steps is None:
        change_steps = [max(1, int(f * horizon)) for f in CHANGE_FRACTIONS]
    stds = [check_real(std, "drift_stds", low=0.0, open_low=True) for std in drift_stds]
    steps = [check_count(step, "change_steps") for step in change_steps]
    if late := [step for step in steps if step >= horizon]:
        raise ValueError(
            f"change_steps must be < horizon ({horizon}): a change at or after the last step "
            f"never happens, got {late}"
        )
    points = [(f"drift_std_{std:g}", {"variation": "drift", "drift_std": std}) for std in stds]
    points += [(f"abrupt_at_{step}", {"variation": "abrupt", "change_step": step}) for step in steps]
    if len({name for name, _ in points}) != len(points):
        raise ValueError(f"drift_stds and change_steps must be distinct, got {stds} and {steps}")
    return {
        name: run_episodes(
            policy, task, uncertainty, episodes=episodes, horizon=horizon, seed=seed, **kwargs
        )
        for name, kwargs in points
    }


def drift_curve(
    policy: Policy,
    task: Task,
    uncertainty: Uncertainty | None = None,
    *,
    confidence: float = 0.95,
    **settings: Any,
) -> dict[str, float]:
    """Success and returns against the rate at which φ changes: the metrics of
    :func:`run_drift_curve`'s points.

    :func:`summarize` of each point, its keys prefixed with the point's (e.g.
    ``drift_std_0.1/success_rate``, ``drift_std_0.4/return_p5``, ``abrupt_at_50/success_rate``),
    and ``drift_curve/transitions``, the simulator steps of all the points. The ``settings`` are
    :func:`run_drift_curve`'s keyword arguments, and ``confidence`` that of the success bounds.

    Examples:
        >>> from torchrl_prorl.evaluation import drift_curve
        >>> from torchrl_prorl.tasks import CartPole
        >>> metrics = drift_curve(push_left, CartPole(), episodes=4, drift_stds=[0.2])
        >>> metrics["drift_std_0.2/success_rate"], metrics["abrupt_at_150/episodes"]
        (0.0, 4)
    """
    results = run_drift_curve(policy, task, uncertainty, **settings)
    metrics = _summaries(results, task, confidence)
    metrics["drift_curve/transitions"] = sum(r.transitions for r in results.values())
    return metrics
