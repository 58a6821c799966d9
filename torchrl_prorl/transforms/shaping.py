"""A dense shaping term added to the reliability reward (a departure from the paper, off by default)."""
from __future__ import annotations

import math

from tensordict import TensorDictBase
from torchrl.envs.transforms import Transform

from torchrl_prorl import keys
from torchrl_prorl.tasks.base import check_finite

__all__ = ["RewardShaping"]


class RewardShaping(Transform):
    """Adds ``weight * task_reward / scale`` to the reward (scaled by ``base_weight`` first).

    Reliability is sparse where the threshold is strict (Pendulum's ``r ≥ -0.01`` holds only
    within about 0.1 rad of upright): far from it every realization misses and the reward is 0
    everywhere, so PPO gets no signal to swing up. A small multiple of the task reward of the
    chosen next state (which :class:`~torchrl_prorl.ReliabilityTransform` keeps under
    ``"task_reward"``) restores a gradient there while the reliability dominates near the goal.
    ``weight = 0`` is the paper's objective; ``base_weight = 0`` with ``weight = 1`` drops the
    reliability and leaves the plain (normalised) task reward, the contrast of the paper's
    ablation.

    Args:
        weight: the coefficient of the normalised task reward.

    Keyword Args:
        scale: the magnitude the task reward is divided by (Pendulum: 16.2736, its range).
        base_weight: the coefficient of the reward it adds to.
        in_key: the task reward's key.
        reward_key: the reward to add to.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> t = RewardShaping(0.5, scale=2.0)
        >>> td = TensorDict(reward=torch.ones(3, 1), task_reward=-torch.ones(3, 1), batch_size=[3])
        >>> t(td)["reward"].squeeze(-1)
        tensor([0.7500, 0.7500, 0.7500])
        >>> RewardShaping(1.0, base_weight=0.0)(td)["reward"].squeeze(-1)  # the task reward alone
        tensor([-1., -1., -1.])
    """

    def __init__(
        self,
        weight: float,
        *,
        scale: float = 1.0,
        base_weight: float = 1.0,
        in_key: str = keys.TASK_REWARD,
        reward_key: str = "reward",
    ) -> None:
        if not math.isfinite(weight):
            raise ValueError(f"weight must be finite, got {weight}")
        if not math.isfinite(base_weight):
            raise ValueError(f"base_weight must be finite, got {base_weight}")
        if not (math.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be finite and > 0, got {scale}")
        super().__init__(in_keys=[in_key, reward_key], out_keys=[reward_key])
        self.weight = float(weight)
        self.scale = float(scale)
        self.base_weight = float(base_weight)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        missing = [k for k in self.in_keys if k not in next_tensordict.keys()]
        if missing:
            raise KeyError(
                f"{type(self).__name__} reads {self.in_keys}, missing {missing}: put it after "
                "a ReliabilityTransform, which writes 'task_reward'"
            )
        task_reward, reward = (next_tensordict.get(k) for k in self.in_keys)
        check_finite(task_reward, f"{type(self).__name__}'s {self.in_keys[0]!r}")
        next_tensordict.set(self.out_keys[0], self.base_weight * reward + self.weight * task_reward / self.scale)
        return next_tensordict

    forward = _call
