"""EPOpt's episode selection: the frames of a batch's worst episodes by return."""
from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase

__all__ = ["worst_episodes"]


def worst_episodes(batch: TensorDictBase, epsilon: float) -> torch.Tensor:
    """The frames of the batch's worst ``epsilon`` fraction of episodes by return (EPOpt).

    EPOpt (Rajeswaran et al., 2017, Alg. 1) trains on the ε-percentile of the sampled
    trajectories' returns, a CVaR objective over Φ. The batch is ``[B, T]`` as a collector
    returns it, with ``("next", "reward")`` and ``("next", "done")``; an env row may hold
    several episodes. Only episodes that end inside the batch compete (a row's unfinished
    last episode would rank low for being cut short), unless none does; at least one episode
    is kept.

    Args:
        batch: the collected batch, of shape ``[B, T]``.
        epsilon: the fraction in ``(0, 1]`` of episodes kept.

    Returns:
        a bool mask of shape ``[B, T]``, for :meth:`PPO.update`.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> reward = torch.tensor([[1.0, 1.0, 1.0, 1.0], [0.0, 5.0, 0.0, 0.0]])
        >>> done = torch.tensor([[False, True, False, True], [False, False, False, True]])
        >>> batch = TensorDict(
        ...     {"next": {"reward": reward[..., None], "done": done[..., None]}}, batch_size=[2, 4]
        ... )
        >>> worst_episodes(batch, 0.25)  # returns 2, 2 and 5: ceil(0.25 x 3) = 1 episode kept
        tensor([[ True,  True, False, False],
                [False, False, False, False]])
    """
    if not 0 < epsilon <= 1:
        raise ValueError(f"epsilon must be in (0, 1], got {epsilon!r}")
    if batch.ndim != 2:
        raise ValueError(f"batch must have shape [B, T], got {list(batch.shape)}")
    done = batch["next", "done"].reshape(batch.shape).long()
    reward = batch["next", "reward"].reshape(batch.shape)
    rows, steps = batch.shape
    episode = done.cumsum(1) - done  # the done frame belongs to the episode it ends
    ids = episode + torch.arange(rows, device=done.device)[:, None] * (steps + 1)
    returns = torch.zeros(rows * (steps + 1), dtype=reward.dtype, device=reward.device)
    returns.scatter_add_(0, ids.reshape(-1), reward.reshape(-1))
    ended = episode < done.sum(1, keepdim=True)
    candidates = torch.unique(ids[ended] if ended.any() else ids)
    keep = max(1, math.ceil(epsilon * candidates.numel() - 1e-9))
    worst = candidates[torch.argsort(returns[candidates], stable=True)[:keep]]
    return torch.isin(ids, worst)
