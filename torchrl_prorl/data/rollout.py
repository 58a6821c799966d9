"""Transitions of random-policy episodes: the paper's contrast to the Latin hypercube."""
from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDict

from torchrl_prorl import keys
from torchrl_prorl._progress import progress_bar
from torchrl_prorl.data.source import TransitionSource, make_transitions
from torchrl_prorl.tasks import Task
from torchrl_prorl.uncertainty import Uncertainty

__all__ = ["RandomRolloutSource"]


class RandomRolloutSource(TransitionSource):
    """Transitions collected by a uniformly random policy on the exact physics under Φ.

    ``num_envs`` episodes run side by side from p0 (``task.initial_state``), each under its
    own φ drawn from Φ; the policy picks each action uniformly (a random one-hot for a
    discrete task, a uniform control in ``control_low``/``control_high`` otherwise) and fresh
    control noise is drawn every step. An episode that terminates or reaches the task's
    horizon restarts with a new initial state and a new φ. The transitions come out in the
    same format as :class:`~torchrl_prorl.data.LatinHypercubeSource`'s, time-major: the
    ``num_envs`` transitions of step 1, then those of step 2, ... Each call of :meth:`sample`
    starts new episodes.

    The data cover only what random episodes reach, which is the point of the ablation
    "LHS vs random rollouts".

    Args:
        task: the task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        num_envs: the number of episodes run side by side.
        source: ``seed`` (of the source's generator) and ``dtype`` (of the floating entries),
            as :class:`~torchrl_prorl.data.TransitionSource` takes them.

    Examples:
        >>> from torchrl_prorl.data import RandomRolloutSource
        >>> from torchrl_prorl.tasks import CartPole
        >>> td = RandomRolloutSource(CartPole(), seed=0, num_envs=16).sample(100)
        >>> td.shape, td["action"].dtype
        (torch.Size([100]), torch.int64)
    """

    kind = "random_rollout"

    def __init__(
        self,
        task: Task,
        uncertainty: Uncertainty | None = None,
        *,
        num_envs: int = 1024,
        **source: Any,
    ) -> None:
        super().__init__(task, uncertainty, **source)
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        self.num_envs = num_envs
        self.rng = self.phi_sampler.rng

    def _random_action(self, shape: tuple[int, ...]) -> torch.Tensor:
        if self.task.discrete:
            n = self.task.action_spec().space.n
            index = torch.randint(n, shape, generator=self.rng)
            return torch.nn.functional.one_hot(index, n)
        low, high = (torch.tensor(b, dtype=self.dtype)
                     for b in (self.task.control_low, self.task.control_high))
        u = torch.rand(*shape, len(low), generator=self.rng, dtype=self.dtype)
        return low + u * (high - low)

    def _action(self, state: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """The action of each env's step from ``state`` at episode step ``t`` ``[num_envs]``
        (0: an episode's first); here uniform."""
        return self._random_action(state.shape[:-1])

    def _sample(self, n: int, progress: bool) -> TensorDict:
        B = (self.num_envs,)
        phi = self.phi_sampler
        state = phi.initial_state(B)
        params = phi.draw_params(B)
        t = torch.zeros(B, dtype=torch.int64)
        steps, collected = [], 0
        with progress_bar(total=n, desc=f"random rollouts {self.task.name}", unit="step",
                          progress=progress) as bar:
            while collected < n:
                action = self._action(state, t)
                noise = phi.draw_control_noise(B)
                td = make_transitions(self.task, state, action, self.task.control(action, noise),
                                      params)
                steps.append(td)
                collected += td.shape[0]
                bar.update(min(td.shape[0], n - bar.n))
                t += 1
                restart = td["next", "terminated"].squeeze(-1) | (t >= self.task.horizon)
                fresh_state = phi.initial_state(B)
                fresh_params = phi.draw_params(B)
                state = torch.where(restart.unsqueeze(-1), fresh_state, td["next", keys.STATE])
                params = fresh_params.where(restart, td[keys.PARAMS])
                t = torch.where(restart, 0, t)
        return torch.cat(steps)[:n]
