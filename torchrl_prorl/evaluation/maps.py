"""Reward maps: a policy's mean return over a grid of two physics parameters, the others nominal."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict

from torchrl_prorl.evaluation.episodes import Policy, run_episodes
from torchrl_prorl.evaluation.summary import success
from torchrl_prorl.tasks import Task
from torchrl_prorl.uncertainty import Uncertainty

__all__ = ["RewardMap", "reward_map", "default_maps"]


def default_maps(task: Task) -> tuple[tuple[str, str], ...]:
    """The parameter pairs the task's reward maps cover (:attr:`Task.reward_maps
    <torchrl_prorl.tasks.base.Task>`; the paper's: CartPole (masscart, masspole) and (pole_length,
    gravity); Pendulum (m, l)); ``()`` for a task without maps.

    Examples:
        >>> from torchrl_prorl.tasks import Pendulum
        >>> default_maps(Pendulum())
        (('m', 'l'),)
    """
    return tuple(tuple(pair) for pair in task.reward_maps)


@dataclass
class RewardMap:
    """A policy's returns on a grid over two parameters; every array is indexed ``[i_x, i_y]``.

    A cell passes by the task's rule (:meth:`Task.map_passes
    <torchrl_prorl.tasks.base.Task.map_passes>`): for CartPole when its mean return is at least 195
    (of 200, scaled to the horizon), for Pendulum when every one of its episodes succeeds
    (:func:`~torchrl_prorl.evaluation.success`).

    Attributes:
        x, y: the parameter names.
        x_label, y_label: the axis labels, the names with their units (:meth:`Task.label
            <torchrl_prorl.tasks.base.Task.label>`).
        x_values, y_values: the axes, ``[n]``.
        params: φ of every cell, ``[n, n]`` (the parameters not mapped at their nominal value).
        mean_return: the mean return of each cell's episodes, ``[n, n]``.
        success_rate: the fraction of each cell's episodes that succeeded, ``[n, n]``.
        passing: whether each cell passes, ``[n, n]`` bool.
        fraction_passing: the fraction of cells that pass.

    Examples:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl_prorl.tasks import CartPole
        >>> balance = TensorDictModule(  # push toward the side the pole leans to
        ...     lambda obs: torch.nn.functional.one_hot((obs[..., 2] + 0.3 * obs[..., 3] > 0).long(), 2),
        ...     ["observation"], ["action"],
        ... )
        >>> rmap = reward_map(balance, CartPole(), "masscart", "masspole", n=3, episodes_per_cell=2)
        >>> isinstance(rmap, RewardMap), rmap.x_values.shape, rmap.passing.dtype
        (True, torch.Size([3]), torch.bool)
        >>> rmap.fraction_passing == rmap.passing.double().mean().item()
        True
    """

    x: str
    y: str
    x_values: torch.Tensor
    y_values: torch.Tensor
    params: TensorDict
    mean_return: torch.Tensor
    success_rate: torch.Tensor
    passing: torch.Tensor
    x_label: str | None = None
    y_label: str | None = None

    @property
    def fraction_passing(self) -> float:
        """The fraction of cells that pass."""
        return self.passing.double().mean().item()


def reward_map(
    policy: Policy,
    task: Task,
    x: str,
    y: str,
    *,
    uncertainty: Uncertainty | None = None,
    n: int = 21,
    n_sigma: float = 3.0,
    episodes_per_cell: int = 4,
    horizon: int | None = None,
    seed: int = 0,
) -> RewardMap:
    """The mean return of ``policy`` on an ``n × n`` grid of the physics parameters ``x``, ``y``.

    The grid is :meth:`Uncertainty.grid <torchrl_prorl.Uncertainty.grid>`: nominal ± ``n_sigma``
    std along each axis, clipped to the parameter's interval, the other parameters nominal.
    All ``n * n * episodes_per_cell`` episodes run as one batch of :func:`run_episodes`, each
    cell's φ set on its episodes; observation and control noise stay on, and each episode draws
    its own initial state.

    Args:
        policy: as in :func:`~torchrl_prorl.evaluation.run_episodes`.
        task: the task.
        x, y: two of ``task.physics_parameters``.

    Keyword Args:
        uncertainty: Φ; defaults to the task's paper preset.
        n: the points per axis.
        n_sigma: the half-width of each axis in stds.
        episodes_per_cell: the episodes run at each grid point.
        horizon: the steps per episode; defaults to ``task.horizon``.
        seed: seed of the noise and initial-state draws.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks import CartPole
        >>> # push_right: CartPole's policy pushing right at every step (conftest.py)
        >>> rmap = reward_map(
        ...     push_right, CartPole(), "masscart", "masspole", n=3, episodes_per_cell=2
        ... )
        >>> rmap.mean_return.shape, rmap.fraction_passing
        (torch.Size([3, 3]), 0.0)
    """
    uncertainty = uncertainty if uncertainty is not None else task.default_uncertainty()
    for name, value in (("x", x), ("y", y)):
        if value not in task.physics_parameters:
            raise ValueError(
                f"{name} must be one of the physics parameters {list(task.physics_parameters)} "
                f"of {task.name}, got {value!r}"
            )
    if not isinstance(episodes_per_cell, int) or episodes_per_cell < 1:
        raise ValueError(f"episodes_per_cell must be an int >= 1, got {episodes_per_cell!r}")
    x_values, y_values, grid = uncertainty.grid(x, y, n, n_sigma)
    per_episode = grid.unsqueeze(-1).expand(n, n, episodes_per_cell).reshape(-1)
    result = run_episodes(
        policy,
        task,
        uncertainty,
        episodes=per_episode.batch_size[0],
        horizon=horizon,
        seed=seed,
        params=per_episode.select(*task.physics_parameters).clone(),
    )
    cells = (n, n, episodes_per_cell)
    mean_return = result.returns.reshape(cells).mean(-1)
    ok = success(result, task).reshape(cells)
    passing = task.map_passes(result.returns.reshape(cells), ok, result.horizon)
    axes = (x, y, x_values, y_values, grid)
    scores = (mean_return, ok.double().mean(-1), passing)
    return RewardMap(*axes, *scores, task.label(x), task.label(y))
