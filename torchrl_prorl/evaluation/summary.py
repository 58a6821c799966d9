"""What a batch of episodes amounts to: success by the task's rule, time to stabilise, the
summary numbers of a validation run."""
from __future__ import annotations

import torch

from torchrl_prorl.evaluation.certificate import clopper_pearson_lower
from torchrl_prorl.evaluation.episodes import Episodes
from torchrl_prorl.tasks import Task, angle_normalize
from torchrl_prorl.tasks.base import settle_step

__all__ = ["first_max_step", "stabilise_step", "success", "summarize", "time_to_stabilise"]


def first_max_step(rewards: torch.Tensor) -> torch.Tensor:
    """The first step at which each trial reaches its maximum reward.

    Args:
        rewards: ``[E, T]``.

    Returns:
        ``[E]`` int64, in ``[0, T)``.

    Examples:
        >>> first_max_step(torch.tensor([[-3.0, -1.0, -2.0, -1.0]]))
        tensor([1])
    """
    return rewards.argmax(-1)  # argmax returns the first of equal maxima


def stabilise_step(theta: torch.Tensor, tolerance: float = 0.1) -> torch.Tensor:
    """The step from which ``|theta| < tolerance`` holds to the end of each trial.

    Args:
        theta: the angle reached by every step, ``[E, T]`` (wrapped to [-π, π) here).
        tolerance: the upright band, rad.

    Returns:
        ``[E]`` int64 in ``[0, T]``: 0 if every step is upright, ``T`` if the last is not.

    Examples:
        >>> stabilise_step(torch.tensor([[1.0, 0.05, 0.5, 0.05, 0.0], [1.0, 0.0, 0.0, 0.0, 0.2]]))
        tensor([3, 5])
    """
    return settle_step(angle_normalize(theta).abs() < tolerance)


def time_to_stabilise(result: Episodes, task: Task) -> tuple[torch.Tensor, torch.Tensor]:
    """Per episode, :func:`first_max_step` and the step from which the state stays in the task's
    target set (:meth:`Task.in_target <torchrl_prorl.tasks.base.Task.in_target>`; the paper's Fig. 6
    for Pendulum).

    Args:
        result: episodes with ``"state"`` recorded.
        task: their task; it must define a target set (``task.target`` is not ``None``).

    Returns:
        two ``[E]`` int64 tensors.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.evaluation import run_episodes
        >>> from torchrl_prorl.tasks import Pendulum
        >>> # idle: Pendulum's policy of zero torque (conftest.py)
        >>> upright = torch.zeros(3, 2)  # at rest, upright: the maximum reward from step 0
        >>> result = run_episodes(idle, Pendulum(), episodes=3, horizon=20, initial_state=upright)
        >>> first_max, stabilise = time_to_stabilise(result, Pendulum())
        >>> first_max.shape, bool((stabilise <= 20).all())
        (torch.Size([3]), True)
    """
    if task.target is None:
        raise ValueError(
            f"time_to_stabilise needs a task with a target set (task.target), and "
            f"{task.name!r} has none"
        )
    return first_max_step(result.rewards), settle_step(task.in_target(result.states))


def success(result: Episodes, task: Task) -> torch.Tensor:
    """Whether each episode succeeded by the task's rule (:meth:`Task.success
    <torchrl_prorl.tasks.base.Task.success>`), ``[E]`` bool.

    CartPole: a return of at least 195 of 200 (97.5% of the horizon). Pendulum: ``|theta| <
    0.1`` rad holds from step 100 of 200 (half the horizon) to the end.

    Examples:
        >>> from torchrl_prorl.evaluation import run_episodes
        >>> from torchrl_prorl.tasks import Pendulum
        >>> # idle: Pendulum's policy of zero torque (conftest.py)
        >>> success(run_episodes(idle, Pendulum(), episodes=4), Pendulum())
        tensor([False, False, False, False])
    """
    return task.success(result.states, result.rewards)


def _stats(name: str, x: torch.Tensor) -> dict[str, float]:
    q = torch.quantile(x.double(), torch.tensor([0.5, 0.95], dtype=torch.float64))
    return {
        f"{name}_mean": x.double().mean().item(),
        f"{name}_median": q[0].item(),
        f"{name}_p95": q[1].item(),
    }


def summarize(result: Episodes, task: Task, *, confidence: float = 0.95) -> dict[str, float]:
    """The numbers of a validation run, as a flat dict.

    Keys: ``episodes``, ``transitions`` (the simulator steps that belonged to an episode),
    ``success_rate``, ``success_lower`` (the one-sided Clopper-Pearson lower bound of the
    success probability at ``confidence``), ``return_mean``, ``return_std``, ``return_p5``
    (5th percentile), ``return_min``, ``return_max``, ``length_mean``; for a task with a target
    set (Pendulum, the paper's Fig. 6) also the mean, median and 95th percentile of
    :func:`first_max_step` and of the step from which it stays there
    (:func:`time_to_stabilise`), e.g. ``stabilise_step_median``.

    Examples:
        >>> from torchrl_prorl.evaluation import run_episodes
        >>> from torchrl_prorl.tasks import CartPole
        >>> # push_right: CartPole's policy pushing right at every step (conftest.py)
        >>> summary = summarize(run_episodes(push_right, CartPole(), episodes=16), CartPole())
        >>> summary["episodes"], summary["success_rate"], summary["return_max"] < 195
        (16, 0.0, True)
    """
    ok = success(result, task)
    returns = result.returns.double()
    summary: dict[str, float] = {
        "episodes": result.episodes,
        "transitions": result.transitions,
        "success_rate": ok.double().mean().item(),
        "success_lower": clopper_pearson_lower(int(ok.sum()), result.episodes, confidence),
        "return_mean": returns.mean().item(),
        "return_std": returns.std(unbiased=False).item(),
        "return_p5": torch.quantile(returns, 0.05).item(),
        "return_min": returns.min().item(),
        "return_max": returns.max().item(),
        "length_mean": result.lengths.double().mean().item(),
    }
    if task.target is not None:
        first_max, stabilise = time_to_stabilise(result, task)
        summary.update(_stats("first_max_step", first_max))
        summary.update(_stats("stabilise_step", stabilise))
    return summary
