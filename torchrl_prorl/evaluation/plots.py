"""Plots of a validation: reward-map heatmaps and histograms, each saved to a PNG.

matplotlib is imported inside each function and drawn on a bare ``Figure``, rendered by the Agg
backend, so nothing touches ``pyplot``'s global state and no display is needed.
"""
from __future__ import annotations

from pathlib import Path

import torch

from torchrl_prorl.evaluation.episodes import Episodes
from torchrl_prorl.evaluation.maps import RewardMap
from torchrl_prorl.evaluation.summary import time_to_stabilise
from torchrl_prorl.tasks import Task

__all__ = ["plot_reward_map", "plot_returns", "plot_stabilisation"]


def _edges(values: torch.Tensor) -> torch.Tensor:
    """Cell boundaries around evenly spaced centres."""
    half = (values[1] - values[0]) / 2
    return torch.cat([values - half, values[-1:] + half]).double()


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


def plot_reward_map(reward_map: RewardMap, path: str | Path, *, title: str | None = None) -> Path:
    """A heatmap of a reward map's mean return per cell; cells that do not pass are outlined.

    Args:
        reward_map: the map.
        path: where the PNG goes (parent folders are created).

    Keyword Args:
        title: the figure's title; defaults to ``"mean return"`` and the fraction passing.

    Returns:
        ``path``.

    Examples:
        >>> import tempfile
        >>> from torchrl_prorl.evaluation import plot_reward_map, reward_map
        >>> from torchrl_prorl.tasks import CartPole
        >>> # push_right: CartPole's policy pushing right at every step (conftest.py)
        >>> rmap = reward_map(push_right, CartPole(), "masscart", "masspole", n=3, episodes_per_cell=1)
        >>> path = plot_reward_map(rmap, f"{tempfile.mkdtemp()}/map.png")
        >>> path.suffix, path.stat().st_size > 0
        ('.png', True)
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    fig = Figure(figsize=(5.5, 4.5), layout="constrained")
    ax = fig.add_subplot()
    xe, ye = _edges(reward_map.x_values), _edges(reward_map.y_values)
    mesh = ax.pcolormesh(xe.numpy(), ye.numpy(), reward_map.mean_return.T.double().numpy())
    fig.colorbar(mesh, ax=ax, label="mean return")
    for i, j in (~reward_map.passing).nonzero().tolist():
        ax.add_patch(
            Rectangle(
                (xe[i].item(), ye[j].item()),
                (xe[i + 1] - xe[i]).item(),
                (ye[j + 1] - ye[j]).item(),
                fill=False,
                edgecolor="red",
                linewidth=0.8,
            )
        )
    ax.set_xlabel(reward_map.x_label or reward_map.x)
    ax.set_ylabel(reward_map.y_label or reward_map.y)
    ax.set_title(
        title
        or f"mean return; {100 * reward_map.fraction_passing:.1f}% of cells pass (red: fail)"
    )
    return _save(fig, path)


def plot_returns(
    result: Episodes, task: Task, path: str | Path, *, title: str | None = None
) -> Path:
    """A histogram of the episode returns, with the task's success return marked where success
    is a threshold on the return (:meth:`Task.success_return
    <torchrl_prorl.tasks.base.Task.success_return>`, CartPole's).

    Args:
        result: the episodes.
        task: their task.
        path: where the PNG goes.

    Keyword Args:
        title: the figure's title.

    Returns:
        ``path``.

    Examples:
        >>> import tempfile
        >>> from torchrl_prorl.evaluation import plot_returns, run_episodes
        >>> from torchrl_prorl.tasks import CartPole
        >>> # push_right: CartPole's policy pushing right at every step (conftest.py)
        >>> result = run_episodes(push_right, CartPole(), episodes=20)
        >>> plot_returns(result, CartPole(), f"{tempfile.mkdtemp()}/returns.png").is_file()
        True
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5, 3.5), layout="constrained")
    ax = fig.add_subplot()
    ax.hist(result.returns.double().numpy(), bins=40)
    threshold = task.success_return(result.horizon)
    if threshold is not None:
        ax.axvline(threshold, color="red", linestyle="--", label=f"success ≥ {threshold:g}")
        ax.legend()
    ax.set_xlabel("episode return")
    ax.set_ylabel("episodes")
    ax.set_title(title or f"returns of {result.episodes} episodes")
    return _save(fig, path)


def plot_stabilisation(
    result: Episodes, task: Task, path: str | Path, *, title: str | None = None
) -> Path:
    """Histograms of the first step at the maximum reward and of the step from which the state
    stays in the task's target set (:func:`~torchrl_prorl.evaluation.time_to_stabilise`, the
    paper's Fig. 6 for Pendulum).

    Args:
        result: episodes (with ``"state"`` recorded).
        task: their task, one with a target set (``task.target``).
        path: where the PNG goes.

    Keyword Args:
        title: the figure's title.

    Returns:
        ``path``.

    Examples:
        >>> import tempfile
        >>> from torchrl_prorl.evaluation import plot_stabilisation, run_episodes
        >>> from torchrl_prorl.tasks import Pendulum
        >>> # idle: Pendulum's policy of zero torque (conftest.py)
        >>> result = run_episodes(idle, Pendulum(), episodes=10)
        >>> plot_stabilisation(result, Pendulum(), f"{tempfile.mkdtemp()}/stab.png").is_file()
        True
    """
    from matplotlib.figure import Figure

    first_max, stabilise = time_to_stabilise(result, task)
    fig = Figure(figsize=(8, 3.5), layout="constrained")
    bins = torch.linspace(0, result.horizon, 41).numpy()
    panels = (
        ("first step at the maximum reward", first_max),
        (f"step from which {task.target} holds", stabilise),
    )
    for k, (label, steps) in enumerate(panels):
        ax = fig.add_subplot(1, 2, k + 1)
        ax.hist(steps.double().numpy(), bins=bins)
        ax.set_xlabel(label)
        ax.set_ylabel("episodes")
    fig.suptitle(title or f"time to stabilise, {result.episodes} episodes")
    return _save(fig, path)
