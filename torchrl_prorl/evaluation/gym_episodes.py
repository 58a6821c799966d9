"""Episodes of a policy on gymnasium's own env under Φ, and the score of any gymnasium policy."""
from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_prorl import keys
from torchrl_prorl._checks import check_real
from torchrl_prorl.envs import UncertainPhysics
from torchrl_prorl.envs.gym_bridge import GYM_IDS, _true_states, step_batch
from torchrl_prorl.evaluation.episodes import (
    Episodes,
    Policy,
    _check_change,
    _check_episodes,
    _check_horizon,
    _check_params,
    _check_record,
    _Recorder,
)
from torchrl_prorl.evaluation.summary import summarize
from torchrl_prorl.sampling import PhiSampler
from torchrl_prorl.tasks import Task, make_task
from torchrl_prorl.uncertainty import Uncertainty

__all__ = ["run_gym_episodes", "score_policy"]

# what a gymnasium episode can record after every step
_GYM_RECORD = (keys.STATE, keys.OBSERVATION, keys.CONTROL, "action")

# the task's actions [E, ...] (its action_spec's, not gymnasium's) for the observations
# [E, obs_dim] of a step (the first if the flag is set)
_Actor = Callable[[np.ndarray, bool], torch.Tensor]


def _tensordict_actor(policy: Policy, episodes: int) -> _Actor:
    """A TorchRL policy as an actor: ``"is_init"`` at the first step, and what the policy
    writes under ``"next"`` (a recurrent state) read back at the root, as ``step_mdp`` does."""
    carried: TensorDictBase | None = None

    def act(observation: np.ndarray, first: bool) -> torch.Tensor:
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
        return td["action"]

    return act


def _bridge(env: gym.Env) -> UncertainPhysics:
    """The :class:`UncertainPhysics` layer of ``env``'s wrappers (``gym.make`` of a registered
    id puts gymnasium's own wrappers around it)."""
    while not isinstance(env, UncertainPhysics):
        env = env.env
    return env


def _gym_episodes(
    act: _Actor,
    make_env: Callable[[int], gym.Env],
    task: Task,
    uncertainty: Uncertainty | None,
    episodes: int,
    horizon: int,
    seed: int,
    params: TensorDictBase | None,
    initial_state: torch.Tensor | None,
    record: Sequence[str],
) -> Episodes:
    """One episode on each of ``episodes`` envs ``make_env(noise_seed)``, stepped as a batch
    (:func:`~torchrl_prorl.envs.gym_bridge.step_batch`); the settings are
    :func:`run_gym_episodes`' own, in its order."""
    # φ and the initial states as run_episodes' reset draws them with the same seed: φ, p0,
    # then the first observation's noise, which fixes where the noise seeds below come from
    sampler = PhiSampler(task, uncertainty, seed=seed)
    drawn_params = sampler.draw_params((episodes,))
    drawn_state = sampler.initial_state((episodes,))
    sampler.draw_observation_noise((episodes,))
    if params is None:
        params = drawn_params
    _check_params(task, params, episodes)
    if initial_state is None:
        initial_state = drawn_state
    # each env draws its noise from its own stream, all fixed by the seed
    noise_seeds = torch.randint(2**62, (episodes,), generator=sampler.rng).tolist()
    envs = [make_env(s) for s in noise_seeds]
    _check_change(_bridge(envs[0]).phi_sampler, horizon)
    observation = []
    for i, env in enumerate(envs):
        # a reset without options first: each env's draws stay those of the SyncVectorEnv
        # this loop replaced, which reset every sub-env before the reset that sets φ and state
        env.reset()
        phi = {n: float(params[n][i]) for n in task.physics_parameters}
        options = {"params": phi, "state": initial_state[i].tolist()}
        observation.append(env.reset(options=options)[0])
    observation = np.stack(observation)
    bridges = [_bridge(env) for env in envs]
    recorder = _Recorder(episodes)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for t in range(horizon):
            alive = recorder.alive.nonzero().squeeze(-1)
            if not alive.numel():
                break  # the steps left would be masked out
            action = act(observation, t == 0)
            # an ended episode is not stepped again: its entries below are masked out
            live = [bridges[i] for i in alive.tolist()]
            stepped, control, steps = step_batch(live, action[alive])
            observation = observation.copy()  # the step recorded last keeps its own
            observation[alive.numpy()] = stepped
            state = task.wrap(_true_states(bridges))
            applied = torch.zeros(episodes, task.control_dim, dtype=torch.float64)
            applied[alive] = control
            done = torch.zeros(episodes, dtype=torch.bool)
            ended = [terminated or truncated for *_, terminated, truncated, _ in steps]
            done[alive] = torch.tensor(ended)
            # the paper's reward, of the true state reached under the applied control
            reached = {
                keys.STATE: state,
                keys.OBSERVATION: torch.from_numpy(observation),
                keys.CONTROL: applied,
                "action": action,
            }
            step = TensorDict({k: reached[k] for k in record}, batch_size=[episodes])
            recorder.add(task.reward(state, applied)[..., 0].to(torch.float32), step, done)
    for env in envs:
        env.close()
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
    record: Sequence[str] = (keys.STATE,),
    **env_kwargs: Any,
) -> Episodes:
    """Runs ``episodes`` episodes of ``policy`` as one batch on gymnasium's own env.

    Each episode has its own env, gymnasium's ``task.gym_id`` wrapped in
    :class:`~torchrl_prorl.envs.gym_bridge.UncertainPhysics` (φ applied, the noise model of the
    exact simulator) and truncated at ``horizon``; the envs step as a batch
    (:func:`~torchrl_prorl.envs.gym_bridge.step_batch`: gymnasium's own step once per env, the
    noise model's torch work once for all), an ended episode is not stepped again, and the
    policy sees the ``[E, observation_dim]`` observations of all envs in one call per step. Every
    episode starts from a reset that sets its φ and initial state. Unless given, those are drawn
    as :func:`run_episodes` draws them with the same ``seed`` and ``episodes``, so both runs
    meet the same φ and initial states; the noise differs (each env draws its own, from a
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
        >>> from torchrl_prorl.evaluation import run_episodes
        >>> from torchrl_prorl.tasks import CartPole
        >>> # push_right: CartPole's policy pushing right at every step (conftest.py)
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

    actor = _tensordict_actor(policy, episodes)
    return _gym_episodes(
        actor, make_env, task, uncertainty, episodes, horizon, seed, params, initial_state, record
    )


def _check_gym_record(record: Sequence[str]) -> tuple[str, ...]:
    record = _check_record(record)
    unknown = [k for k in record if k not in _GYM_RECORD]
    if unknown:
        raise ValueError(
            f"record keys {unknown} are not recorded on gymnasium; allowed: {_GYM_RECORD}"
        )
    return record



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

    Runs ``episodes`` episodes, each on its own env ``gym.make(env_id, **env_kwargs)``, all
    stepped as a batch, with the φ and initial states that :func:`run_episodes` draws with the
    same ``seed`` (as :func:`run_gym_episodes` does), and returns their :func:`summarize`:
    ``success_rate``, ``success_lower`` (the Clopper-Pearson bound at ``confidence``), the
    return's mean, std, 5th percentile, min and max and, for Pendulum, the steps to the first
    maximum reward and to stabilisation (mean, median, 95th percentile). Success and return use
    the paper's reward, not gymnasium's.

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
    check_real(confidence, "confidence", low=0.0, high=1.0, open_low=True, open_high=True)
    task = make_task(GYM_IDS[env_id])
    horizon = _check_horizon(task, horizon)

    def make_env(noise_seed: int) -> gym.Env:
        return gym.make(env_id, max_episode_steps=horizon, seed=noise_seed, **env_kwargs)

    def act(observation: np.ndarray, first: bool) -> torch.Tensor:
        if batched:
            actions = list(policy(observation))
            if len(actions) != len(observation):
                raise ValueError(
                    f"a batched policy must return one action per observation: it returned "
                    f"{len(actions)} actions for {len(observation)} observations"
                )
        else:
            actions = [policy(o) for o in observation]
        return torch.stack([task.action_from_gym(a) for a in actions])

    uncertainty = env_kwargs.get("uncertainty")
    result = _gym_episodes(
        act, make_env, task, uncertainty, episodes, horizon, seed, None, None, (keys.STATE,)
    )
    return summarize(result, task, confidence=confidence)
