"""Latin-hypercube actions and φ at the states that exploring rollouts of the exact physics visit.

Where a task's physical states fill its LHS box (the pendulums), the paper's hypercube over the
box is the data to learn from. Where they lie on a thin part of it (a hopping body above its
floor, feet on it), most of the box is no physical state, and data there teach the surrogate
little about the states a policy meets. This source takes its states from real rollouts instead,
and keeps the Latin hypercube for the rest of each point.
"""
from __future__ import annotations

import math
import os
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_prorl import keys
from torchrl_prorl._checks import check_count, check_real
from torchrl_prorl._io import checksum
from torchrl_prorl.data.lhs import LatinHypercubeSource
from torchrl_prorl.data.rollout import RandomRolloutSource
from torchrl_prorl.policy import load_policy
from torchrl_prorl.tasks import Task
from torchrl_prorl.uncertainty import Uncertainty

__all__ = ["VisitedStateSource"]

_PROBE_ERRORS = (RuntimeError, ValueError, KeyError, TypeError)  # what a mismatched policy raises


class VisitedStateSource(RandomRolloutSource):
    """Latin-hypercube (action, φ, control noise) at states that exploring rollouts visit.

    Phase 1 runs exploring episodes on the exact physics as
    :class:`~torchrl_prorl.data.RandomRolloutSource` does: ``num_envs`` side by side, each from
    p0 under its own φ drawn from Φ, restarted with a new state and φ when it terminates (a
    diverged MuJoCo step terminates) or reaches the task's horizon. They take ``explore_steps``
    steps, rounded up to whole batches of ``num_envs`` (:attr:`explore_rows`). The exploring
    policy is uniform random actions (``explore_policy=None``) or a given policy: its
    deterministic action on the observation of the state (the task's measurement model, noise
    drawn from Φ) plus N(0, ``explore_std``²) noise in the action's units, clipped to the action
    bounds. A policy with memory gets ``"is_init"`` (True at an episode's first step) and, at
    the root, what it wrote under ``"next"`` on the previous step, as TorchRL's recurrent
    modules expect; its memory records the action it chose, not the noise added to it.

    Phase 2 draws ``m`` states from the visited ones (the states phase 1 stepped from, each used
    ⌊m / explore_rows⌋ or ⌈m / explore_rows⌉ times, in random order) and pairs them with the
    action, φ and control-noise columns of a Latin hypercube: those of
    :class:`~torchrl_prorl.data.LatinHypercubeSource`, stratified as there (a hypercube's columns
    without its state columns are a hypercube too). The exact physics run ONE step from each.

    Every step of phase 1 is a real-simulator transition. With ``keep_explore`` (the default)
    the data hold them: :meth:`sample` of ``n`` gives the :attr:`explore_rows` rollout
    transitions, then ``m = n - explore_rows`` Latin-hypercube ones, all real, and costs ``n``
    steps. Without it the data are ``m = n`` Latin-hypercube transitions and cost
    ``n + explore_rows`` steps. :meth:`real_transitions` says which. The format is
    :class:`~torchrl_prorl.data.LatinHypercubeSource`'s; each call of :meth:`sample` runs new
    episodes and draws a fresh hypercube.

    Args:
        task: the task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        explore_policy: ``None`` (uniform random actions), a ``policy.pt`` path (read by
            :func:`~torchrl_prorl.load_policy`, which refuses a policy of another task), or a
            ``TensorDictModule`` that reads ``"observation"`` and writes ``"action"`` in the
            task's action format.
        explore_std: the std of the Gaussian noise added to the policy's action, >= 0; 0 but
            with a policy of a continuous task.
        explore_steps: the phase-1 steps, >= 1.
        keep_explore: the data hold phase 1's transitions too.
        num_envs: the episodes phase 1 runs side by side.
        scramble, chunk_size: of the Latin hypercube, as
            :class:`~torchrl_prorl.data.LatinHypercubeSource` takes them.
        source: ``seed`` and ``dtype``, as :class:`~torchrl_prorl.data.TransitionSource` takes
            them.

    Examples:
        >>> from torchrl_prorl.controllers import lqr_policy
        >>> from torchrl_prorl.data import VisitedStateSource
        >>> from torchrl_prorl.tasks import Pendulum
        >>> task = Pendulum()
        >>> source = VisitedStateSource(task, seed=0, explore_steps=64, num_envs=8)
        >>> td = source.sample(256)  # 64 rollout steps, then 192 LHS points at their states
        >>> td.shape, source.real_transitions(256)
        (torch.Size([256]), 256)
        >>> lqr = VisitedStateSource(task, seed=0, explore_policy=lqr_policy(task),
        ...                          explore_std=0.5, explore_steps=64, num_envs=8,
        ...                          keep_explore=False)
        >>> lqr.sample(256).shape, lqr.real_transitions(256), lqr.metadata()["explore_std"]
        (torch.Size([256]), 320, 0.5)
    """

    kind = "visited"

    def __init__(
        self,
        task: Task,
        uncertainty: Uncertainty | None = None,
        *,
        explore_policy: TensorDictModuleBase | str | os.PathLike | None = None,
        explore_std: float = 0.0,
        explore_steps: int = 2000,
        keep_explore: bool = True,
        num_envs: int = 16,
        scramble: bool = True,
        chunk_size: int = 2**16,
        **source: Any,
    ) -> None:
        super().__init__(task, uncertainty, num_envs=num_envs, **source)
        self.explore_std = check_real(explore_std, "explore_std", low=0.0)
        self.explore_steps = check_count(explore_steps, "explore_steps")
        #: the phase-1 steps: explore_steps rounded up to whole batches of num_envs
        self.explore_rows = math.ceil(self.explore_steps / num_envs) * num_envs
        self.keep_explore = bool(keep_explore)
        self.lhs = LatinHypercubeSource(task, self.uncertainty, scramble=scramble,
                                        chunk_size=chunk_size, seed=self.seed, dtype=self.dtype)
        if explore_policy is None:
            self.explore_policy, self._policy_name = None, "random"
        elif isinstance(explore_policy, (str, os.PathLike)):
            self.explore_policy = load_policy(explore_policy, task=task.name)
            self._policy_name = str(explore_policy)
        elif isinstance(explore_policy, TensorDictModuleBase):
            self.explore_policy, self._policy_name = explore_policy, type(explore_policy).__name__
        else:
            raise TypeError(
                f"explore_policy must be None (random actions), a policy file's path or a "
                f"TensorDictModule, got {type(explore_policy).__name__}"
            )
        if self.explore_std and (self.explore_policy is None or task.discrete):
            why = ("random actions take no noise" if self.explore_policy is None
                   else f"{task.name}'s actions are one-hot choices")
            raise ValueError(
                f"explore_std adds Gaussian noise to an exploring policy's continuous action, "
                f"but {why}: it must be 0, got {self.explore_std}"
            )
        self._carried: TensorDictBase | None = None
        if self.explore_policy is not None:
            first = next(iter(self.explore_policy.parameters()), None)
            self._policy_dtype = self.dtype if first is None else first.dtype
            self._probe()

    def _observe(
        self, state: torch.Tensor, t: torch.Tensor, noise: TensorDictBase | None
    ) -> TensorDict:
        td = TensorDict(
            observation=self.task.observe(state, noise).to(self._policy_dtype),
            is_init=(t == 0).unsqueeze(-1),
            batch_size=state.shape[:-1],
        )
        if self._carried is not None:  # a policy with memory: what it carried from the last step
            td.update(self._carried)
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            return self.explore_policy(td)

    def _probe(self) -> None:
        """Runs the policy once on the observation of the LHS box's centre (no random draw)."""
        low, high = self.task.state_box(self.dtype)
        try:
            td = self._observe(((low + high) / 2)[None], torch.zeros(1, dtype=torch.int64), None)
            self.task.check_action(td["action"])
        except _PROBE_ERRORS as err:
            raise ValueError(
                f"explore_policy must read 'observation' [*batch, {self.task.observation_dim}] "
                f"of {self.task.name} and write 'action' in its format "
                f"{tuple(self.task.action_spec().shape)}; on a probe it raised "
                f"{type(err).__name__}: {err}"
            ) from err

    def _action(self, state: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        if self.explore_policy is None:
            return super()._action(state, t)
        td = self._observe(state, t, self.phi_sampler.draw_observation_noise(state.shape[:-1]))
        self._carried = td.get("next", None)
        action = td["action"]
        if self.task.discrete:
            return action.to(torch.int64)
        action = action.to(self.dtype)
        if self.explore_std:
            low, high = (torch.tensor(b, dtype=self.dtype)
                         for b in (self.task.control_low, self.task.control_high))
            step = torch.randn(action.shape, generator=self.rng, dtype=self.dtype)
            action = torch.minimum(torch.maximum(action + self.explore_std * step, low), high)
        return action

    def real_transitions(self, n: int) -> int:
        """The real-simulator steps :meth:`sample` of ``n`` transitions takes; raises for an
        ``n`` that leaves no Latin-hypercube point beside the kept rollout steps."""
        check_count(n, "n (the number of transitions)")
        if self.keep_explore and n <= self.explore_rows:
            raise ValueError(
                f"n (the number of transitions) must be > the {self.explore_rows} exploring "
                f"steps the data keep (keep_explore=True: they hold those steps, then "
                f"n - {self.explore_rows} Latin-hypercube points), got {n}"
            )
        return n if self.keep_explore else n + self.explore_rows

    def settings(self) -> dict[str, Any]:
        return {
            "explore_policy": self._policy_name,
            "explore_policy_sha256": None if self.explore_policy is None
            else checksum(self.explore_policy.state_dict()),
            "explore_std": self.explore_std,
            "explore_steps": self.explore_steps,
            "keep_explore": self.keep_explore,
            "num_envs": self.num_envs,
        }

    def _sample(self, n: int, progress: bool) -> TensorDict:
        self.real_transitions(n)  # refuses an n that leaves no Latin-hypercube point
        rows = self.explore_rows
        m = n - rows if self.keep_explore else n
        self._carried = None
        explored = super()._sample(rows, progress)
        # every visited state m / rows times, give or take one, in random order
        cycles = [torch.randperm(rows, generator=self.rng) for _ in range(math.ceil(m / rows))]
        states = explored[keys.STATE][torch.cat(cycles)[:m]]
        points = self.lhs.transitions(self.lhs.points(m), state=states, progress=progress)
        return torch.cat([explored, points]) if self.keep_explore else points
