"""The surrogate environment: a trained dynamics model in place of the exact physics."""
from __future__ import annotations

import logging
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical

from torchrl_prorl import keys
from torchrl_prorl.envs.base import TaskEnv, Transition
from torchrl_prorl.models import DynamicsModel
from torchrl_prorl.uncertainty import Uncertainty

__all__ = ["SurrogateEnv"]

logger = logging.getLogger(__name__)

NONFINITE_KEY = keys.SURROGATE_NONFINITE


class SurrogateEnv(TaskEnv):
    """PRO-RL's offline env: the learned dynamics f̂(s, u, φ) under parameters drawn from Φ.

    Everything but the transition is :class:`~torchrl_prorl.envs.base.TaskEnv`'s: φ per
    episode (or varying within it), control and observation noise, reward, termination,
    observation, p0, specs, and with ``num_realizations=K`` the K realizations of every step,
    fresh or held for the episode, for which the model runs once on ``[*batch, K]`` rows. The
    model runs without gradients; the env moves it to its device.

    Non-finite predictions never pass silently. A predicted state with a non-finite
    coordinate is replaced by the state it was predicted from, and that step (or that
    realization), like one whose reward is not finite (a finite but absurd state), is marked
    ``terminated`` (and ``done``) and its reward is capped at ``task.threshold - 1`` (a NaN or
    infinite reward becomes that cap), so it ends the episode and counts as a failure for
    reliability (for CartPole that is the failure reward 0). The step is flagged in the boolean
    entry ``"surrogate_nonfinite"`` ``[*batch, 1]`` (True when the step's own prediction or any
    of its realizations was non-finite; registered in the observation spec, False at reset),
    the number of non-finite rows is added to :attr:`nonfinite_count`, and the first occurrence is
    logged as a warning.

    Args:
        model: the trained dynamics model; its task is the env's task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        **kwargs: those of :class:`~torchrl_prorl.envs.base.TaskEnv` (``batch_size``,
            ``num_realizations``, ``hold_realizations``, ``variation``, ``dtype``, ``device``,
            ``seed``, ...).

    Attributes:
        nonfinite_count: non-finite predicted rows so far (steps and realizations).
        is_surrogate: ``True`` (``False`` on the exact env): what a recipe reads to tell the
            two apart.

    Examples:
        >>> from torchrl.envs.utils import check_env_specs
        >>> from torchrl_prorl.envs.surrogate import SurrogateEnv
        >>> from torchrl_prorl.models import DynamicsModel
        >>> from torchrl_prorl.tasks import Pendulum
        >>> model = DynamicsModel(Pendulum())  # untrained here; fit it on LHS data first
        >>> env = SurrogateEnv(model, batch_size=(8,), num_realizations=16, seed=0)
        >>> check_env_specs(env)
        >>> td = env.rollout(5)
        >>> td["next", "realizations", "state"].shape, env.nonfinite_count
        (torch.Size([8, 5, 16, 2]), 0)
    """

    is_surrogate = True

    def __init__(
        self, model: DynamicsModel, uncertainty: Uncertainty | None = None, **kwargs: Any
    ) -> None:
        if not isinstance(model, DynamicsModel):
            raise TypeError(f"model must be a DynamicsModel, got {type(model).__name__}")
        super().__init__(model.task, uncertainty, **kwargs)
        self.model = model.to(self.device)
        self.nonfinite_count = 0

    def _make_specs(self) -> None:
        super()._make_specs()
        spec = self.observation_spec.clone()
        spec[NONFINITE_KEY] = Categorical(
            2, shape=(*self.batch_size, 1), dtype=torch.bool, device=self.device
        )
        self.observation_spec = spec

    def _transition(
        self, state: torch.Tensor, control: torch.Tensor, params: TensorDictBase
    ) -> Transition:
        with torch.no_grad():
            predicted = self.model(state, control, params)
        finite = predicted.isfinite().all(-1, keepdim=True)
        return Transition(torch.where(finite, predicted, state), finite)

    def _fail(self, td: TensorDictBase, finite: torch.Tensor) -> torch.Tensor:
        """Marks the rows of ``td`` whose prediction was non-finite as failures."""
        bad = self._mark_failed(td, finite)
        if bad.any():
            count = int(bad.sum())
            if self.nonfinite_count == 0:
                logger.warning(
                    "%s: the dynamics model predicted %d non-finite states; they keep their "
                    "input state and count as failures. Further ones are counted in "
                    "nonfinite_count without a warning.",
                    type(self).__name__,
                    count,
                )
            self.nonfinite_count += count
        return bad

    def _flag_invalid(
        self, td: TensorDictBase, valid: torch.Tensor | None, realized: torch.Tensor | None
    ) -> None:
        flagged = self._fail(td, valid)
        if realized is not None:
            flagged = flagged | self._fail(td[keys.REALIZATIONS], realized).any(-2)
        td[NONFINITE_KEY] = flagged

    def _initial(self, given: TensorDictBase, B, set_state: bool) -> TensorDictBase:
        out = super()._initial(given, B, set_state)
        out[NONFINITE_KEY] = torch.zeros(*B, 1, dtype=torch.bool, device=self.device)
        return out
