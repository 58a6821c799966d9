"""The probabilistic "real" environment: exact physics under sampled φ."""
from __future__ import annotations

import logging

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical

from torchrl_prorl import keys
from torchrl_prorl.envs.base import TaskEnv, Transition

logger = logging.getLogger(__name__)

__all__ = ["ProbabilisticEnv"]


class ProbabilisticEnv(TaskEnv):
    """A task's exact, batched physics under parameters drawn from Φ.

    φ is drawn per episode (or varies within it, see ``variation``); observation and control
    noise are drawn every step. With ``num_realizations=K`` each step also reports K next states
    for K fresh draws of Φ, which lets :class:`~torchrl_prorl.ReliabilityTransform` compute
    reliability without model error. All arguments are those of
    :class:`~torchrl_prorl.envs.base.TaskEnv`.

    For a task whose physics can fail on a row (``task.can_diverge``: a MuJoCo simulation that
    diverges), a failed step or realization is never passed on: it keeps its input state, is
    ``terminated`` (and ``done``) with its reward capped at ``task.threshold - 1``, and is
    flagged in the boolean entry ``"physics_diverged"`` ``[*batch, 1]`` (in the observation
    spec, False at reset); :attr:`diverged_count` counts the failed rows and the first is
    logged as a warning.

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

    diverged_count = 0

    def _make_specs(self) -> None:
        super()._make_specs()
        if self.task.can_diverge:
            spec = self.observation_spec.clone()
            spec[keys.PHYSICS_DIVERGED] = Categorical(
                2, shape=(*self.batch_size, 1), dtype=torch.bool, device=self.device
            )
            self.observation_spec = spec

    def _transition(
        self, state: torch.Tensor, control: torch.Tensor, params: TensorDictBase
    ) -> Transition:
        return Transition(*self.task.transition(state, control, params))

    def _flag_invalid(
        self, td: TensorDictBase, valid: torch.Tensor | None, realized: torch.Tensor | None
    ) -> None:
        if not self.task.can_diverge:
            return
        flagged = self._mark_failed(td, valid)
        count = int(flagged.sum())
        if realized is not None:
            failed = self._mark_failed(td[keys.REALIZATIONS], realized)
            count += int(failed.sum())
            flagged = flagged | failed.any(-2)
        if count and not self.diverged_count:
            logger.warning("%s: the physics of %s diverged on %d rows; they keep their input "
                           "state and count as failures (diverged_count counts further ones)",
                           type(self).__name__, self.task.name, count)
        self.diverged_count += count
        td[keys.PHYSICS_DIVERGED] = flagged

    def _initial(self, given: TensorDictBase, B, set_state: bool) -> TensorDictBase:
        out = super()._initial(given, B, set_state)
        if self.task.can_diverge:
            out[keys.PHYSICS_DIVERGED] = torch.zeros(*B, 1, dtype=torch.bool, device=self.device)
        return out
