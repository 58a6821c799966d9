"""The robust-RL field's grid protocol (RRLS, Zouitine et al. 2024; M2TD3, Tanabe et al. 2022):
the worst case and the average, over a grid spanning the uncertainty set, of each grid point's
mean return and success."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
from tensordict import TensorDict

from torchrl_prorl.evaluation.episodes import Policy, run_episodes
from torchrl_prorl.models import DynamicsModel
from torchrl_prorl.tasks import Task
from torchrl_prorl.uncertainty import Fixed, TruncatedNormal, Uncertainty, Uniform

__all__ = ["GridScores", "grid_axes", "grid_protocol", "grid_values"]

#: The span of a truncated Gaussian's grid axis, in stds either side of its mean (clipped to its
#: interval): ±2σ holds 95% of an untruncated Gaussian's mass, the "set" a Gaussian Φ describes.
GAUSSIAN_SPAN = 2.0


def grid_axes(
    task: Task, uncertainty: Uncertainty | None = None, *, values: int = 10,
    span: float = GAUSSIAN_SPAN,
) -> dict[str, torch.Tensor]:
    """The grid's values along each uncertain physics parameter of Φ, float64.

    A uniform parameter's axis is ``linspace(low, high, values)`` (both ends, as M2TD3; RRLS's
    ``arange`` leaves out the upper one); a truncated Gaussian's spans ``mean ± span·std``
    clipped to its interval; a fixed parameter is not an axis.

    Args:
        task: the task.
        uncertainty: Φ; defaults to the task's preset.

    Keyword Args:
        values: values per axis (10 in the field).
        span: the half-width of a Gaussian axis in stds.

    Examples:
        >>> from torchrl_prorl.evaluation import grid_axes
        >>> from torchrl_prorl.tasks import Pendulum
        >>> axes = grid_axes(Pendulum(), values=3)
        >>> {k: [round(x, 3) for x in v.tolist()] for k, v in axes.items()}
        {'m': [0.334, 1.0, 1.666], 'l': [0.334, 1.0, 1.666], 'g': [9.94, 10.0, 10.06]}
    """
    if isinstance(values, bool) or not isinstance(values, int) or values < 2:
        raise ValueError(f"values must be an int >= 2, got {values!r}")
    if not span > 0:
        raise ValueError(f"span must be > 0, got {span!r}")
    phi = task.default_uncertainty() if uncertainty is None else uncertainty
    task.check_uncertainty(phi)
    axes = {}
    for name in task.physics_parameters:
        d = phi[name].distribution
        if isinstance(d, Fixed):
            continue
        if isinstance(d, Uniform):
            low, high = d.low, d.high
        elif isinstance(d, TruncatedNormal):
            low, high = max(d.mean - span * d.std, d.low), min(d.mean + span * d.std, d.high)
        else:
            raise TypeError(f"no grid for parameter {name!r} with distribution {d!r}")
        axes[name] = torch.linspace(low, high, values, dtype=torch.float64)
    if not axes:
        raise ValueError(f"Φ of {task.name} has no uncertain physics parameter to grid over")
    return axes


def grid_values(
    task: Task, uncertainty: Uncertainty | None = None, *, max_points: int = 100, most: int = 10
) -> int:
    """The values per axis of the largest grid over Φ within ``max_points`` points.

    The field's grid has ``most`` (10) values per uncertain physics parameter, ``10 ** d``
    points; where that exceeds ``max_points`` the grid keeps the largest ``v`` with
    ``v ** d <= max_points`` (at least 2, each axis's ends).

    Args:
        task: the task.
        uncertainty: Φ; defaults to the task's preset.

    Keyword Args:
        max_points: the most grid points; most: the values per axis where the budget allows.

    Examples:
        >>> from torchrl_prorl.evaluation import grid_values
        >>> from torchrl_prorl.tasks import CartPole, Pendulum
        >>> grid_values(Pendulum()), grid_values(CartPole()), grid_values(Pendulum(), max_points=1000)
        (4, 3, 10)
    """
    for name, value, low in (("max_points", max_points, 1), ("most", most, 2)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValueError(f"{name} must be an int >= {low}, got {value!r}")
    d = len(grid_axes(task, uncertainty, values=2))
    values = most
    while values > 2 and values**d > max_points:
        values -= 1
    return values


@dataclass
class GridScores:
    """Each grid point's mean return and success rate, and the worst case and average.

    Attributes:
        axes: the grid's values along each parameter (:func:`grid_axes`).
        returns: each point's mean return over its episodes, ``[values] * d``.
        success: each point's success rate, same shape.
        episodes: episodes a point.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.evaluation import GridScores
        >>> axes = {"m": torch.tensor([1.0, 2.0]), "l": torch.tensor([0.5, 1.0])}
        >>> scores = GridScores(axes, torch.tensor([[10.0, 4.0], [8.0, 6.0]]),
        ...                     torch.tensor([[1.0, 0.0], [1.0, 0.5]]), episodes=2)
        >>> s = scores.summary()
        >>> s["worst_return"], s["average_return"], s["worst_return_at"]
        (4.0, 7.0, {'m': 1.0, 'l': 1.0})
    """

    axes: dict[str, torch.Tensor]
    returns: torch.Tensor
    success: torch.Tensor
    episodes: int

    def point(self, flat_index: int) -> dict[str, float]:
        """The φ of the point at ``flat_index`` of the flattened grid."""
        index = torch.unravel_index(torch.tensor(flat_index), self.returns.shape)
        return {n: float(a[i]) for (n, a), i in zip(self.axes.items(), index)}

    def summary(self) -> dict[str, Any]:
        """``worst_return`` (the lowest point's mean return), ``average_return`` (the mean over
        points), ``worst_success``, ``average_success``, the φ of the worst return and of the
        worst success, and the grid's size."""
        r, s = self.returns.flatten(), self.success.flatten()
        return {
            "worst_return": float(r.min()),
            "average_return": float(r.mean()),
            "worst_success": float(s.min()),
            "average_success": float(s.mean()),
            "worst_return_at": self.point(int(r.argmin())),
            "worst_success_at": self.point(int(s.argmin())),
            "points": r.numel(),
            "episodes_per_point": self.episodes,
        }


def grid_protocol(
    policy: Policy,
    task: Task,
    uncertainty: Uncertainty | None = None,
    *,
    values: int = 10,
    episodes: int = 30,
    span: float = GAUSSIAN_SPAN,
    horizon: int | None = None,
    seed: int = 0,
    batch: int = 4096,
    model: DynamicsModel | None = None,
    **env_kwargs: Any,
) -> GridScores:
    """Scores ``policy`` on the exact simulator (or the surrogate ``model``) at every point of
    the grid over Φ.

    Each of the ``values ** d`` points (:func:`grid_axes`) runs ``episodes`` episodes (30, as
    M2TD3) with φ fixed at the point; the noises and p0 are drawn as in :func:`run_episodes`,
    and success is the task's rule (for the MuJoCo pendulums gymnasium's: no termination in
    1,000 steps). Episodes run ``batch`` at a time.

    Args:
        policy: as for :func:`run_episodes`.
        task: the task.
        uncertainty: Φ; defaults to the task's preset.

    Keyword Args:
        values: values per axis; episodes: episodes a point; span: a Gaussian axis's half-width
            in stds; horizon: steps per episode (the task's by default); seed: seed of the
            first batch's draws (batch ``i`` uses ``seed + i``); batch: episodes per run;
            model: a trained surrogate stepped in place of the exact simulator, with the same
            draws (:func:`~torchrl_prorl.evaluation.run_episodes`).
        env_kwargs: other keyword arguments of the env (``dtype``, ``device``).

    Examples:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl_prorl.evaluation import grid_protocol
        >>> from torchrl_prorl.tasks import CartPole
        >>> push = TensorDictModule(lambda o: torch.tensor([0, 1]).expand(*o.shape[:-1], 2),
        ...                         ["observation"], ["action"])
        >>> scores = grid_protocol(push, CartPole(), values=2, episodes=3, horizon=20)
        >>> scores.returns.shape, scores.summary()["points"]
        (torch.Size([2, 2, 2, 2]), 16)
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an int >= 1, got {episodes!r}")
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise ValueError(f"batch must be an int >= 1, got {batch!r}")
    phi = task.default_uncertainty() if uncertainty is None else uncertainty
    axes = grid_axes(task, phi, values=values, span=span)
    mesh = torch.meshgrid(*axes.values(), indexing="ij")
    points = {n: m.flatten() for n, m in zip(axes, mesh)}
    count = mesh[0].numel()
    fixed = {n: phi[n].distribution.nominal for n in task.physics_parameters if n not in axes}
    dtype = env_kwargs.get("dtype", torch.float32)
    per_episode = {n: v.repeat_interleave(episodes) for n, v in points.items()}
    total = count * episodes
    returns, succeeded = [], []
    for i, start in enumerate(range(0, total, batch)):
        rows = slice(start, min(start + batch, total))
        n = rows.stop - rows.start
        params = TensorDict(
            {**{k: v[rows].to(dtype) for k, v in per_episode.items()},
             **{k: torch.full((n,), v, dtype=dtype) for k, v in fixed.items()}},
            batch_size=[n],
        )
        result = run_episodes(policy, task, phi, episodes=n, horizon=horizon, seed=seed + i,
                              params=params, model=model, **env_kwargs)
        returns.append(result.returns.double())
        succeeded.append(task.success(result.states, result.rewards).double())
    shape = mesh[0].shape
    return GridScores(
        axes=axes,
        returns=torch.cat(returns).reshape(count, episodes).mean(-1).reshape(shape),
        success=torch.cat(succeeded).reshape(count, episodes).mean(-1).reshape(shape),
        episodes=episodes,
    )
