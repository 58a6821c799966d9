"""The probabilistic "real" environment: exact physics under sampled φ."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from torchrl_prorl.envs.base import TaskEnv, Transition

__all__ = ["ProbabilisticEnv"]


class ProbabilisticEnv(TaskEnv):
    """A task's exact, batched physics under parameters drawn from Φ.

    φ is drawn per episode (or varies within it, see ``variation``); observation and control
    noise are drawn every step. With ``num_realizations=K`` each step also reports K next states
    for K fresh draws of Φ, which lets :class:`~torchrl_prorl.ReliabilityTransform` compute
    reliability without model error. All arguments are those of
    :class:`~torchrl_prorl.envs.base.TaskEnv`.

    Examples:
        >>> from torchrl.envs.utils import check_env_specs
        >>> from torchrl_prorl.envs import ProbabilisticEnv
        >>> from torchrl_prorl.tasks import CartPole
        >>> env = ProbabilisticEnv(CartPole(), batch_size=(8,), num_realizations=16, seed=0)
        >>> check_env_specs(env)
        >>> td = env.rollout(5)
        >>> td["next", "realizations", "state"].shape
        torch.Size([8, 5, 16, 4])
    """

    def _transition(
        self, state: torch.Tensor, control: torch.Tensor, params: TensorDictBase
    ) -> Transition:
        return Transition(self.task.step(state, control, params))
