"""Episodes of a policy on the exact simulator (or on a surrogate): many episodes under φ drawn
from Φ, as a batch.

An episode runs for ``horizon`` steps; step ``t`` (counted from 0) applies the policy's action to
the state reached after ``t`` steps and its reward is that of the state it reaches, the paper's
convention. The return counts rewards only while the episode has not ended: a CartPole episode
whose ``k``-th step (counted from 1) reaches a failure state has length ``k`` and return
``k - 1``, the number of states it survived (the failure state's reward is 0).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torch import nn
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from torchrl_prorl import keys
from torchrl_prorl._checks import check_count
from torchrl_prorl.envs import VARIATIONS, ProbabilisticEnv, SurrogateEnv
from torchrl_prorl.models import DynamicsModel
from torchrl_prorl.policy import policy_transforms
from torchrl_prorl.sampling import PhiSampler
from torchrl_prorl.tasks import Task
from torchrl_prorl.uncertainty import Uncertainty

__all__ = ["Episodes", "run_episodes"]

Policy = Callable[[TensorDictBase], TensorDictBase]


@dataclass
class Episodes:
    """The outcome of a batch of episodes.

    After an episode ends, its rewards are 0, ``alive`` is ``False`` and its trajectory entries
    repeat the last ones.

    Attributes:
        returns: the episode returns, ``[E]``.
        lengths: the steps each episode simulated before it ended, ``[E]`` int64.
        rewards: the counted reward of every step, ``[E, T]``.
        alive: whether step ``t`` belongs to the episode, ``[E, T]`` bool.
        trajectory: the recorded keys after every step (``"state"``: the state reached),
            ``[E, T]``.
        params: the episode's φ at reset, ``[E]``.
        initial_state: the initial states, ``[E, state_dim]``.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks import CartPole
        >>> # push_left: CartPole's policy pushing left at every step (conftest.py)
        >>> result = run_episodes(push_left, CartPole(), episodes=5, horizon=100)
        >>> result.episodes, result.horizon, result.states.shape
        (5, 100, torch.Size([5, 100, 4]))
        >>> bool((result.alive.sum(-1) == result.lengths).all()), result.transitions < 5 * 100
        (True, True)
    """

    returns: torch.Tensor
    lengths: torch.Tensor
    rewards: torch.Tensor
    alive: torch.Tensor
    trajectory: TensorDict
    params: TensorDict
    initial_state: torch.Tensor

    @property
    def states(self) -> torch.Tensor:
        """The state reached by every step, ``[E, T, state_dim]``."""
        return self.trajectory[keys.STATE]

    @property
    def episodes(self) -> int:
        return self.returns.shape[0]

    @property
    def horizon(self) -> int:
        return self.rewards.shape[1]

    @property
    def transitions(self) -> int:
        """The simulator steps that belonged to an episode."""
        return int(self.lengths.sum())


def _episodes(
    rewards: torch.Tensor,
    alive: torch.Tensor,
    trajectory: TensorDict,
    params: TensorDictBase,
    initial_state: torch.Tensor,
) -> Episodes:
    return Episodes(
        returns=rewards.sum(-1),
        lengths=alive.sum(-1),
        rewards=rewards,
        alive=alive,
        trajectory=trajectory,
        params=params.clone(),
        initial_state=initial_state.clone(),
    )


def _check_record(record: Sequence[str]) -> tuple[str, ...]:
    record = tuple(record)
    if keys.STATE not in record:
        raise ValueError(f"record must include 'state' (success is judged on it), got {record}")
    return record


def _check_episodes(episodes: int) -> None:
    check_count(episodes, "episodes")


def _check_horizon(task: Task, horizon: int | None) -> int:
    return check_count(task.horizon if horizon is None else horizon, "horizon")


def _check_change(sampler: PhiSampler, horizon: int) -> None:
    """An abrupt change at or after the episode's last step would never happen."""
    if sampler.variation == "abrupt" and sampler.change_step >= horizon:
        raise ValueError(
            f"change_step must be < horizon ({horizon}) with variation='abrupt' (the change "
            f"would never happen), got {sampler.change_step}"
        )


def _check_params(task: Task, params: TensorDictBase, episodes: int) -> None:
    missing = [n for n in task.physics_parameters if n not in params.keys()]
    if missing:
        raise ValueError(
            f"params lacks the physics parameters {missing}; it must give "
            f"{list(task.physics_parameters)}"
        )
    if params.batch_size != torch.Size([episodes]):
        raise ValueError(
            f"params must have batch_size [{episodes}] (one φ per episode), "
            f"got {list(params.batch_size)}"
        )
    task.check_params(params)


def _recorded(td: TensorDictBase, key: str) -> torch.Tensor:
    # The step writes what it reaches under "next"; the action stays at the root.
    for where in (("next", key), key):
        value = td.get(where, None)
        if value is not None:
            return value
    raise ValueError(
        f"record key {key!r} is neither written by the env step nor by the policy; available: "
        f"{sorted(str(k) for k in td.keys(True, True))}"
    )


class _Recorder:
    """Collects a batch of episodes step by step; a step after an episode's end is masked out."""

    def __init__(self, episodes: int, device: torch.device | None = None) -> None:
        self.alive = torch.ones(episodes, dtype=torch.bool, device=device)
        self.rewards: list[torch.Tensor] = []
        self.alives: list[torch.Tensor] = []
        self.steps: list[TensorDict] = []

    def add(self, reward: torch.Tensor, step: TensorDict, done: torch.Tensor) -> None:
        if self.steps:
            step = torch.where(self.alive, step, self.steps[-1])
        self.rewards.append(torch.where(self.alive, reward, torch.zeros_like(reward)))
        self.alives.append(self.alive)
        self.steps.append(step)
        self.alive = self.alive & ~done

    def pad(self, horizon: int) -> None:
        """Masked steps up to ``horizon``, once every episode has ended."""
        while len(self.steps) < horizon:
            ended = torch.ones_like(self.alive)
            self.add(torch.zeros_like(self.rewards[-1]), self.steps[-1], ended)

    def episodes(self, params: TensorDictBase, initial_state: torch.Tensor) -> Episodes:
        return _episodes(
            torch.stack(self.rewards, 1),
            torch.stack(self.alives, 1),
            torch.stack(self.steps, 1),
            params,
            initial_state,
        )


def run_episodes(
    policy: Policy,
    task: Task,
    uncertainty: Uncertainty | None = None,
    *,
    episodes: int = 1000,
    variation: str = "static",
    horizon: int | None = None,
    seed: int = 0,
    params: TensorDictBase | None = None,
    initial_state: torch.Tensor | None = None,
    record: Sequence[str] = (keys.STATE,),
    model: DynamicsModel | None = None,
    **env_kwargs: Any,
) -> Episodes:
    """Runs ``episodes`` episodes of ``policy`` as one batch on the exact simulator.

    The env is :class:`~torchrl_prorl.envs.ProbabilisticEnv` with ``batch_size=(episodes,)``:
    each episode has its own φ (drawn from Φ unless ``params`` is given), and observation and
    control noise are drawn every step. With ``model`` the env is
    :class:`~torchrl_prorl.envs.SurrogateEnv` on that model instead, with the same draws: the
    episodes the policy would have on the surrogate it was trained on, to set beside the exact
    simulator's where a policy fails (where the two disagree, the surrogate misled PPO). The
    batch keeps stepping after an episode has ended; its later steps are masked out (see
    :class:`Episodes`). The policy runs under ``torch.no_grad()`` and
    :class:`~torchrl.envs.utils.ExplorationType.DETERMINISTIC`.

    Args:
        policy: reads ``"observation"`` and writes ``"action"`` in the format of
            ``torchrl.envs.GymEnv(task.gym_id)``.
        task: the task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        episodes: E, the number of episodes.
        variation: ``"static"``, ``"drift"`` or ``"abrupt"`` (see
            :class:`~torchrl_prorl.envs.base.TaskEnv`).
        horizon: T, the steps per episode; defaults to ``task.horizon``.
        seed: seed of the env's draws.
        params: φ of every episode, a TensorDict of batch ``[E]`` giving each of
            ``task.physics_parameters``; drawn from Φ if ``None``.
        initial_state: the initial states ``[E, state_dim]``; drawn from p0 if ``None``.
        record: keys recorded after every step: ``"state"`` (required), ``"observation"``,
            ``"params"`` (φ of the step, which moves under drift), ``"action"``.
        model: a trained surrogate of ``task`` to step in place of the exact simulator.
        env_kwargs: other keyword arguments of the env (``drift_std``, ``change_step``,
            ``dtype``, ``device``).

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks import CartPole
        >>> # push_right: CartPole's policy pushing right at every step (conftest.py)
        >>> result = run_episodes(push_right, CartPole(), episodes=8, horizon=50)
        >>> result.states.shape, bool((result.returns == result.lengths - 1).all())
        (torch.Size([8, 50, 4]), True)
    """
    _check_episodes(episodes)
    horizon = _check_horizon(task, horizon)
    record = _check_record(record)
    if variation not in VARIATIONS:
        raise ValueError(f"variation must be one of {VARIATIONS}, got {variation!r}")
    settings = dict(batch_size=(episodes,), variation=variation, seed=seed, **env_kwargs)
    if model is None:
        env = ProbabilisticEnv(task, uncertainty, **settings)
    else:
        got = model.task.name if isinstance(model, DynamicsModel) else type(model).__name__
        if got != task.name:
            raise ValueError(f"model must be a DynamicsModel of task {task.name!r}, got {got!r}")
        env = SurrogateEnv(model, uncertainty, **settings)
    _check_change(env.phi_sampler, horizon)
    needs = policy_transforms(policy) if isinstance(policy, nn.Module) else None
    if needs is not None:  # a policy with memory: InitTracker and its state's primer
        env = TransformedEnv(env, needs)
    given = TensorDict(batch_size=[episodes], device=env.device)
    if params is not None:
        _check_params(task, params, episodes)
        given[keys.PARAMS] = params
    if initial_state is not None:
        if initial_state.shape != (episodes, task.state_dim):
            raise ValueError(
                f"initial_state must have shape [{episodes}, {task.state_dim}], "
                f"got {list(initial_state.shape)}"
            )
        given[keys.STATE] = initial_state
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.reset(given, set_state=initial_state is not None)
        start = td.select(keys.PARAMS, keys.STATE).clone()
        recorder = _Recorder(episodes, env.device)
        for _ in range(horizon):
            td = env.step(policy(td))
            step = TensorDict({k: _recorded(td, k) for k in record}, batch_size=[episodes])
            recorder.add(td["next", "reward"][..., 0], step, td["next", "done"][..., 0])
            td = step_mdp(td)
    return recorder.episodes(start[keys.PARAMS], start[keys.STATE])
