"""Validation of a policy on the real simulator: many episodes under φ drawn from Φ.

An episode runs for ``horizon`` steps; step ``t`` (counted from 0) applies the policy's action to
the state reached after ``t`` steps and its reward is that of the state it reaches, the paper's
convention. The return counts rewards only while the episode has not ended: a CartPole episode
whose ``k``-th step (counted from 1) reaches a failure state has length ``k`` and return
``k - 1``, the number of states it survived (the failure state's reward is 0). Success is the
paper's: a CartPole return of at least 195 of 200; a Pendulum that holds ``|theta| < 0.1`` rad
from step 100 to the end. Both scale with the horizon.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import partial
from typing import Any, Callable, Sequence

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torch import nn
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from torchrl_prorl.envs import VARIATIONS, ProbabilisticEnv, UncertainPhysics
from torchrl_prorl.envs.gym_bridge import GYM_IDS
from torchrl_prorl.evaluation.certificate import clopper_pearson_lower
from torchrl_prorl.policy import policy_transforms
from torchrl_prorl.tasks import CartPole, Pendulum, Task, angle_normalize, make_task
from torchrl_prorl.uncertainty import Uncertainty

__all__ = [
    "CHECKS",
    "Episodes",
    "run_episodes",
    "run_gym_episodes",
    "score_policy",
    "success",
    "first_max_step",
    "stabilise_step",
    "time_to_stabilise",
    "summarize",
    "validate",
]

logger = logging.getLogger(__name__)

Policy = Callable[[TensorDictBase], TensorDictBase]

# The paper's criteria, for its 200-step horizon.
CARTPOLE_SUCCESS_RETURN = 195.0
PENDULUM_UPRIGHT = 0.1  # rad
PENDULUM_HOLD_FROM = 100

#: The default checks of :func:`validate`, as ``(variation, episodes)`` pairs; the paper's check
#: (100 realizations), a larger one for the certificate, and the two time-varying ones.
CHECKS: tuple[tuple[str, int], ...] = (
    ("static", 100),
    ("static", 1000),
    ("drift", 1000),
    ("abrupt", 1000),
)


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
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl_prorl.tasks import CartPole
        >>> push_left = TensorDictModule(
        ...     lambda obs: torch.tensor([1, 0]).expand(*obs.shape[:-1], 2), ["observation"], ["action"]
        ... )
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
        return self.trajectory["state"]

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
    if "state" not in record:
        raise ValueError(f"record must include 'state' (success is judged on it), got {record}")
    return record


def _check_episodes(episodes: int) -> None:
    if not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an int >= 1, got {episodes!r}")


def _check_horizon(task: Task, horizon: int | None) -> int:
    horizon = task.horizon if horizon is None else horizon
    if not isinstance(horizon, int) or horizon < 1:
        raise ValueError(f"horizon must be an int >= 1, got {horizon!r}")
    return horizon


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
    record: Sequence[str] = ("state",),
    **env_kwargs: Any,
) -> Episodes:
    """Runs ``episodes`` episodes of ``policy`` as one batch on the exact simulator.

    The env is :class:`~torchrl_prorl.envs.ProbabilisticEnv` with ``batch_size=(episodes,)``:
    each episode has its own φ (drawn from Φ unless ``params`` is given), and observation and
    control noise are drawn every step. The batch keeps stepping after an episode has ended; its
    later steps are masked out (see :class:`Episodes`). The policy runs under ``torch.no_grad()``
    and :class:`~torchrl.envs.utils.ExplorationType.DETERMINISTIC`.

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
        env_kwargs: other keyword arguments of the env (``drift_std``, ``change_step``,
            ``dtype``, ``device``).

    Examples:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl_prorl.tasks import CartPole
        >>> push_right = TensorDictModule(
        ...     lambda obs: torch.tensor([0, 1]).expand(*obs.shape[:-1], 2),
        ...     in_keys=["observation"],
        ...     out_keys=["action"],
        ... )
        >>> result = run_episodes(push_right, CartPole(), episodes=8, horizon=50)
        >>> result.states.shape, bool((result.returns == result.lengths - 1).all())
        (torch.Size([8, 50, 4]), True)
    """
    _check_episodes(episodes)
    horizon = _check_horizon(task, horizon)
    record = _check_record(record)
    if variation not in VARIATIONS:
        raise ValueError(f"variation must be one of {VARIATIONS}, got {variation!r}")
    env = ProbabilisticEnv(
        task, uncertainty, batch_size=(episodes,), variation=variation, seed=seed, **env_kwargs
    )
    needs = policy_transforms(policy) if isinstance(policy, nn.Module) else None
    if needs is not None:  # a policy with memory: InitTracker and its state's primer
        env = TransformedEnv(env, needs)
    given = TensorDict(batch_size=[episodes], device=env.device)
    if params is not None:
        _check_params(task, params, episodes)
        given["params"] = params
    if initial_state is not None:
        if initial_state.shape != (episodes, task.state_dim):
            raise ValueError(
                f"initial_state must have shape [{episodes}, {task.state_dim}], "
                f"got {list(initial_state.shape)}"
            )
        given["state"] = initial_state
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.reset(given, set_state=initial_state is not None)
        start = td.select("params", "state").clone()
        recorder = _Recorder(episodes, env.device)
        for _ in range(horizon):
            td = env.step(policy(td))
            step = TensorDict({k: _recorded(td, k) for k in record}, batch_size=[episodes])
            recorder.add(td["next", "reward"][..., 0], step, td["next", "done"][..., 0])
            td = step_mdp(td)
    return recorder.episodes(start["params"], start["state"])


# what a gymnasium episode can record after every step
_GYM_RECORD = ("state", "observation", "control", "action")

# gymnasium's batched action for the observations [E, obs_dim] of a step (the first if the flag
# is set), and the action to record
_Actor = Callable[[np.ndarray, bool], tuple[Any, torch.Tensor]]


def _tensordict_actor(policy: Policy, task: Task, episodes: int) -> _Actor:
    """A TorchRL policy as an actor: ``"is_init"`` at the first step, and what the policy
    writes under ``"next"`` (a recurrent state) read back at the root, as ``step_mdp`` does."""
    spec = task.action_spec((episodes,))
    carried: TensorDictBase | None = None

    def act(observation: np.ndarray, first: bool) -> tuple[np.ndarray, torch.Tensor]:
        nonlocal carried
        td = TensorDict(
            observation=torch.from_numpy(observation),
            is_init=torch.full((episodes, 1), first),
            batch_size=[episodes],
        )
        if carried is not None:
            td.update(carried)
        td = policy(td)
        carried = td.get("next", None)
        return spec.to_numpy(td["action"]), td["action"]

    return act


def _gym_episodes(
    act: _Actor,
    make_env: Callable[[int], gym.Env],
    task: Task,
    uncertainty: Uncertainty | None,
    *,
    episodes: int,
    horizon: int,
    seed: int,
    params: TensorDictBase | None,
    initial_state: torch.Tensor | None,
    record: Sequence[str],
) -> Episodes:
    """One episode on each sub-env of a ``SyncVectorEnv`` of ``make_env(noise_seed)``."""
    source = ProbabilisticEnv(task, uncertainty, batch_size=(episodes,), seed=seed)
    draws = source.reset()
    if params is None:
        params = draws["params"]
    _check_params(task, params, episodes)
    if initial_state is None:
        initial_state = draws["state"]
    # each sub-env draws its noise from its own stream, all fixed by the seed
    noise_seeds = torch.randint(2**62, (episodes,), generator=source.rng).tolist()
    envs = gym.vector.SyncVectorEnv([partial(make_env, s) for s in noise_seeds])
    envs.reset()  # a masked reset below needs every sub-env's observation
    for i in range(episodes):
        phi = {n: float(params[n][i]) for n in task.physics_parameters}
        options = {"reset_mask": np.arange(episodes) == i, "params": phi}
        observation, _ = envs.reset(options={**options, "state": initial_state[i].tolist()})
    recorder = _Recorder(episodes)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for t in range(horizon):
            if not recorder.alive.any():
                break  # the sub-envs reset themselves: the steps left would be masked out
            gym_action, action = act(observation, t == 0)
            observation, _, terminated, truncated, info = envs.step(gym_action)
            # the paper's reward, of the true state reached under the applied control
            state = task.wrap(torch.from_numpy(info["state"]))
            control = torch.from_numpy(info["control"]).unsqueeze(-1)
            reached = {
                "state": state,
                "observation": torch.from_numpy(observation),
                "control": control,
                "action": action,
            }
            step = TensorDict({k: reached[k] for k in record}, batch_size=[episodes])
            done = torch.from_numpy(terminated | truncated)
            recorder.add(task.reward(state, control)[..., 0].to(torch.float32), step, done)
    envs.close()
    recorder.pad(horizon)
    return recorder.episodes(params, initial_state)


def run_gym_episodes(
    policy: Policy,
    task: Task,
    uncertainty: Uncertainty | None = None,
    *,
    episodes: int = 100,
    horizon: int | None = None,
    seed: int = 0,
    params: TensorDictBase | None = None,
    initial_state: torch.Tensor | None = None,
    record: Sequence[str] = ("state",),
    **env_kwargs: Any,
) -> Episodes:
    """Runs ``episodes`` episodes of ``policy`` as one batch on gymnasium's own env.

    Each episode has its own sub-env of a ``gymnasium.vector.SyncVectorEnv``, gymnasium's
    ``task.gym_id`` wrapped in :class:`~torchrl_prorl.envs.gym_bridge.UncertainPhysics` (φ
    applied, the noise model of the exact simulator) and truncated at ``horizon``; the policy
    sees the ``[E, observation_dim]`` observations of all sub-envs in one call per step. Every
    episode starts from a reset that sets its φ and initial state. Unless given, those are drawn
    as :func:`run_episodes` draws them with the same ``seed`` and ``episodes``, so both runs
    meet the same φ and initial states; the noise differs (each sub-env draws its own, from a
    seed drawn from ``seed``). The reward is the paper's, ``task.reward`` of the true state
    reached under the applied control (gymnasium's own differs: CartPole's is 1 on the failing
    step too), so the result reads exactly as :func:`run_episodes`'s.

    A policy with memory works as on a TorchRL env: it sees ``"is_init"`` (True at the first
    step) and, at the root, what it wrote under ``"next"`` on the previous step.

    Args:
        policy: as in :func:`run_episodes`; it sees the batch ``[E]`` of observations.
        task: the task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        episodes: the number of episodes.
        horizon: the steps per episode; defaults to ``task.horizon``.
        seed: seed of the φ, initial-state and noise draws.
        params: φ of every episode, as in :func:`run_episodes`.
        initial_state: the initial states ``[E, state_dim]``.
        record: keys recorded after every step: ``"state"`` (required),
            ``"observation"``, ``"control"`` (the applied control, noise included),
            ``"action"`` (the policy's).
        env_kwargs: other keyword arguments of
            :class:`~torchrl_prorl.envs.gym_bridge.UncertainPhysics` (``variation``,
            ``drift_std``, ``change_step``).

    Examples:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl_prorl.tasks import CartPole
        >>> push_right = TensorDictModule(
        ...     lambda obs: torch.tensor([0, 1]).expand(*obs.shape[:-1], 2),
        ...     in_keys=["observation"],
        ...     out_keys=["action"],
        ... )
        >>> exact = run_episodes(push_right, CartPole(), episodes=3, seed=1)
        >>> gym = run_gym_episodes(push_right, CartPole(), episodes=3, seed=1)
        >>> torch.equal(gym.params["masscart"], exact.params["masscart"])
        True
    """
    _check_episodes(episodes)
    horizon = _check_horizon(task, horizon)
    record = _check_gym_record(record)

    def make_env(noise_seed: int) -> gym.Env:
        env = gym.make(task.gym_id, max_episode_steps=horizon, disable_env_checker=True)
        return UncertainPhysics(env, task, uncertainty, seed=noise_seed, **env_kwargs)

    return _gym_episodes(
        _tensordict_actor(policy, task, episodes),
        make_env,
        task,
        uncertainty,
        episodes=episodes,
        horizon=horizon,
        seed=seed,
        params=params,
        initial_state=initial_state,
        record=record,
    )


def _check_gym_record(record: Sequence[str]) -> tuple[str, ...]:
    record = _check_record(record)
    unknown = [k for k in record if k not in _GYM_RECORD]
    if unknown:
        raise ValueError(
            f"record keys {unknown} are not recorded on gymnasium; allowed: {_GYM_RECORD}"
        )
    return record


def first_max_step(rewards: torch.Tensor) -> torch.Tensor:
    """The first step at which each trial reaches its maximum reward.

    Args:
        rewards: ``[E, T]``.

    Returns:
        ``[E]`` int64, in ``[0, T)``.

    Examples:
        >>> first_max_step(torch.tensor([[-3.0, -1.0, -2.0, -1.0]]))
        tensor([1])
    """
    return rewards.argmax(-1)  # argmax returns the first of equal maxima


def stabilise_step(theta: torch.Tensor, tolerance: float = PENDULUM_UPRIGHT) -> torch.Tensor:
    """The step from which ``|theta| < tolerance`` holds to the end of each trial.

    Args:
        theta: the angle reached by every step, ``[E, T]`` (wrapped to [-π, π) here).
        tolerance: the upright band, rad.

    Returns:
        ``[E]`` int64 in ``[0, T]``: 0 if every step is upright, ``T`` if the last is not.

    Examples:
        >>> stabilise_step(torch.tensor([[1.0, 0.05, 0.5, 0.05, 0.0], [1.0, 0.0, 0.0, 0.0, 0.2]]))
        tensor([3, 5])
    """
    outside = angle_normalize(theta).abs() >= tolerance
    steps = torch.arange(1, theta.shape[-1] + 1, device=theta.device)
    return (outside * steps).amax(-1)


def _pendulum_theta(result: Episodes, task: Task) -> torch.Tensor:
    return result.states[..., task.state_names.index("theta")]


def time_to_stabilise(result: Episodes, task: Pendulum) -> tuple[torch.Tensor, torch.Tensor]:
    """Per Pendulum episode, :func:`first_max_step` and :func:`stabilise_step` (Fig. 6).

    Args:
        result: Pendulum episodes with ``"state"`` recorded.
        task: the Pendulum task.

    Returns:
        two ``[E]`` int64 tensors.

    Examples:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl_prorl.tasks import Pendulum
        >>> idle = TensorDictModule(lambda obs: obs[..., :1] * 0, ["observation"], ["action"])
        >>> upright = torch.zeros(3, 2)  # at rest, upright: the maximum reward from step 0
        >>> result = run_episodes(idle, Pendulum(), episodes=3, horizon=20, initial_state=upright)
        >>> first_max, stabilise = time_to_stabilise(result, Pendulum())
        >>> first_max.shape, bool((stabilise <= 20).all())
        (torch.Size([3]), True)
    """
    if not isinstance(task, Pendulum):
        raise ValueError(f"time_to_stabilise needs the pendulum task, got {task.name!r}")
    return first_max_step(result.rewards), stabilise_step(_pendulum_theta(result, task))


def success(result: Episodes, task: Task) -> torch.Tensor:
    """Whether each episode succeeded, ``[E]`` bool.

    CartPole: a return of at least 195 of 200 (97.5% of the horizon). Pendulum: ``|theta| <
    0.1`` rad holds from step 100 of 200 (half the horizon) to the end.

    Examples:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl_prorl.tasks import Pendulum
        >>> idle = TensorDictModule(lambda obs: obs[..., :1] * 0, ["observation"], ["action"])
        >>> success(run_episodes(idle, Pendulum(), episodes=4), Pendulum())
        tensor([False, False, False, False])
    """
    if isinstance(task, CartPole):
        return result.returns >= CARTPOLE_SUCCESS_RETURN * result.horizon / 200
    if isinstance(task, Pendulum):
        hold_from = PENDULUM_HOLD_FROM * result.horizon // 200
        return stabilise_step(_pendulum_theta(result, task)) <= hold_from
    raise ValueError(f"no success criterion for task {task.name!r}; known: cartpole, pendulum")


def _stats(name: str, x: torch.Tensor) -> dict[str, float]:
    q = torch.quantile(x.double(), torch.tensor([0.5, 0.95], dtype=torch.float64))
    return {
        f"{name}_mean": x.double().mean().item(),
        f"{name}_median": q[0].item(),
        f"{name}_p95": q[1].item(),
    }


def summarize(result: Episodes, task: Task, *, confidence: float = 0.95) -> dict[str, float]:
    """The numbers of a validation run, as a flat dict.

    Keys: ``episodes``, ``transitions`` (the simulator steps that belonged to an episode),
    ``success_rate``, ``success_lower`` (the one-sided Clopper-Pearson lower bound of the
    success probability at ``confidence``), ``return_mean``, ``return_std``, ``return_p5``
    (5th percentile), ``return_min``, ``return_max``, ``length_mean``; for Pendulum (the paper's
    Fig. 6) also the mean, median and 95th percentile of :func:`first_max_step` and
    :func:`stabilise_step`, e.g. ``stabilise_step_median``.

    Examples:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl_prorl.tasks import CartPole
        >>> push_right = TensorDictModule(
        ...     lambda obs: torch.tensor([0, 1]).expand(*obs.shape[:-1], 2),
        ...     in_keys=["observation"],
        ...     out_keys=["action"],
        ... )
        >>> summary = summarize(run_episodes(push_right, CartPole(), episodes=16), CartPole())
        >>> summary["episodes"], summary["success_rate"], summary["return_max"] < 195
        (16, 0.0, True)
    """
    ok = success(result, task)
    returns = result.returns.double()
    summary: dict[str, float] = {
        "episodes": result.episodes,
        "transitions": result.transitions,
        "success_rate": ok.double().mean().item(),
        "success_lower": clopper_pearson_lower(int(ok.sum()), result.episodes, confidence),
        "return_mean": returns.mean().item(),
        "return_std": returns.std(unbiased=False).item(),
        "return_p5": torch.quantile(returns, 0.05).item(),
        "return_min": returns.min().item(),
        "return_max": returns.max().item(),
        "length_mean": result.lengths.double().mean().item(),
    }
    if isinstance(task, Pendulum):
        first_max, stabilise = time_to_stabilise(result, task)
        summary.update(_stats("first_max_step", first_max))
        summary.update(_stats("stabilise_step", stabilise))
    return summary


def score_policy(
    policy: Callable[[np.ndarray], Any],
    env_id: str,
    *,
    episodes: int = 100,
    horizon: int | None = None,
    seed: int = 0,
    batched: bool = False,
    confidence: float = 0.95,
    **env_kwargs: Any,
) -> dict[str, float]:
    """Scores any gymnasium policy under Φ as this package's validation scores its own.

    Runs ``episodes`` episodes, one on each sub-env of a ``SyncVectorEnv`` of
    ``gym.make(env_id, **env_kwargs)``, with the φ and initial states that
    :func:`run_episodes` draws with the same ``seed`` (as :func:`run_gym_episodes` does), and
    returns their :func:`summarize`: ``success_rate``, ``success_lower`` (the Clopper-Pearson
    bound at ``confidence``), the return's mean, std, 5th percentile, min and max and, for
    Pendulum, the steps to the first maximum reward and to stabilisation (mean, median, 95th
    percentile). Success and return use the paper's reward, not gymnasium's.

    Args:
        policy: maps an observation (a float32 array) to an action of the env's action space
            (CartPole: 0 or 1; Pendulum: a torque array of shape ``(1,)``). With
            ``batched=True`` it maps the ``[episodes, observation_dim]`` observations of a
            step to a batch of actions instead, in one call.
        env_id: one of :data:`~torchrl_prorl.envs.gym_bridge.GYM_IDS`, e.g.
            ``"torchrl_prorl/Pendulum-v1"``.

    Keyword Args:
        episodes: the number of episodes (realizations of Φ).
        horizon: the steps per episode; defaults to the task's (200).
        seed: seed of the φ, initial-state and noise draws.
        batched: whether ``policy`` takes the whole batch of observations.
        confidence: the confidence of ``success_lower``.
        env_kwargs: the keyword arguments of the id: ``uncertainty`` (Φ), ``variation``
            (``"static"``, ``"drift"``, ``"abrupt"``), ``drift_std``, ``change_step``.

    Examples:
        >>> def balance(obs):  # push towards the side the pole leans to
        ...     return int(obs[2] + 0.5 * obs[3] > 0)
        >>> scores = score_policy(balance, "torchrl_prorl/CartPole-v1", episodes=20)
        >>> scores["episodes"], 0.0 <= scores["success_lower"] <= scores["success_rate"]
        (20, True)
    """
    if env_id not in GYM_IDS:
        raise ValueError(f"env_id must be one of {sorted(GYM_IDS)}, got {env_id!r}")
    _check_episodes(episodes)
    task = make_task(GYM_IDS[env_id])
    horizon = _check_horizon(task, horizon)

    def make_env(noise_seed: int) -> gym.Env:
        return gym.make(env_id, max_episode_steps=horizon, seed=noise_seed, **env_kwargs)

    def act(observation: np.ndarray, first: bool) -> tuple[Any, torch.Tensor]:
        if batched:
            action = np.asarray(policy(observation))
        else:
            action = np.stack([np.asarray(policy(o)) for o in observation])
        return action, torch.as_tensor(action)

    result = _gym_episodes(
        act,
        make_env,
        task,
        env_kwargs.get("uncertainty"),
        episodes=episodes,
        horizon=horizon,
        seed=seed,
        params=None,
        initial_state=None,
        record=("state",),
    )
    return summarize(result, task, confidence=confidence)


def validate(
    policy: Policy,
    task: Task,
    uncertainty: Uncertainty | None = None,
    *,
    checks: Sequence[tuple[str, int]] = CHECKS,
    gym_episodes: int = 100,
    horizon: int | None = None,
    seed: int = 0,
    confidence: float = 0.95,
) -> dict[str, float]:
    """The validation of a policy: :func:`summarize` of every check, with prefixed keys.

    Each check ``(variation, episodes)`` is one :func:`run_episodes` batch, the ``i``-th with
    seed ``seed + i``; its keys are prefixed ``f"{variation}_{episodes}/"``, e.g.
    ``static_100/success_rate`` (the paper's check), ``static_1000/return_p5``,
    ``drift_1000/success_rate``. ``gym_{gym_episodes}/`` is :func:`run_gym_episodes` with seed
    ``seed``: with the default checks it meets the φ and initial states of ``static_100``.

    The ``certificate/`` keys are those of the static check with the most episodes:
    ``episodes``, ``successes``, ``confidence`` and ``reliability_lower``, the Clopper-Pearson
    bound of :func:`~torchrl_prorl.evaluation.clopper_pearson_lower`. ``transitions`` is the
    number of simulator steps the whole validation used (each check's own count is under its
    prefix).

    Args:
        policy: as in :func:`run_episodes`.
        task: the task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        checks: the ``(variation, episodes)`` batches to run.
        gym_episodes: episodes on gymnasium's own env; 0 skips that check.
        horizon: the steps per episode; defaults to ``task.horizon``.
        seed: the seed of the first check.
        confidence: the confidence of the success bounds.

    Examples:
        >>> import torch
        >>> from tensordict.nn import TensorDictModule
        >>> from torchrl_prorl.tasks import CartPole
        >>> push_right = TensorDictModule(
        ...     lambda obs: torch.tensor([0, 1]).expand(*obs.shape[:-1], 2),
        ...     in_keys=["observation"],
        ...     out_keys=["action"],
        ... )
        >>> checks = [("static", 20), ("drift", 20)]
        >>> metrics = validate(push_right, CartPole(), checks=checks, gym_episodes=2)
        >>> metrics["static_20/success_rate"], metrics["certificate/reliability_lower"]
        (0.0, 0.0)
        >>> prefixes = ("static_20", "drift_20", "gym_2")
        >>> metrics["transitions"] == sum(metrics[f"{p}/transitions"] for p in prefixes)
        True
    """
    if not isinstance(gym_episodes, int) or gym_episodes < 0:
        raise ValueError(f"gym_episodes must be an int >= 0, got {gym_episodes!r}")
    prefixes = [f"{variation}_{episodes}" for variation, episodes in checks]
    if len(set(prefixes)) != len(prefixes):
        raise ValueError(f"checks must be distinct (variation, episodes) pairs, got {list(checks)}")
    static = [episodes for variation, episodes in checks if variation == "static"]
    if not static:
        raise ValueError(
            f"checks must include a static check for the certificate, got {list(checks)}"
        )
    metrics: dict[str, float] = {}

    def add(prefix: str, result: Episodes) -> None:
        summary = summarize(result, task, confidence=confidence)
        logger.info("%s: success rate %.4f", prefix, summary["success_rate"])
        metrics.update({f"{prefix}/{k}": v for k, v in summary.items()})

    for i, (prefix, (variation, episodes)) in enumerate(zip(prefixes, checks)):
        add(
            prefix,
            run_episodes(
                policy, task, uncertainty, episodes=episodes, variation=variation,
                horizon=horizon, seed=seed + i,
            ),
        )
    if gym_episodes:
        prefixes.append(f"gym_{gym_episodes}")
        add(
            prefixes[-1],
            run_gym_episodes(
                policy, task, uncertainty, episodes=gym_episodes, horizon=horizon, seed=seed
            ),
        )
    best = f"static_{max(static)}"
    successes = round(metrics[f"{best}/success_rate"] * metrics[f"{best}/episodes"])
    metrics["certificate/episodes"] = metrics[f"{best}/episodes"]
    metrics["certificate/successes"] = successes
    metrics["certificate/confidence"] = confidence
    metrics["certificate/reliability_lower"] = metrics[f"{best}/success_lower"]
    metrics["transitions"] = sum(metrics[f"{prefix}/transitions"] for prefix in prefixes)
    return metrics
