"""The bridge to gymnasium's own environments: φ drawn from Φ and applied to their attributes.

Final validation runs on gymnasium itself (docs/concepts.rst, "Design principles"):
:class:`UncertainPhysics` wraps gymnasium's ``CartPole-v1`` / ``Pendulum-v1``, sets the episode's
physical and environmental parameters on the unwrapped env, perturbs the applied control and
returns the observation of the noisy measured state, with the same draws, measurement model and
time variation as :class:`~torchrl_prorl.envs.ProbabilisticEnv`.

Importing the package registers, for every task with a bridge, the gymnasium id
``f"torchrl_prorl/{task.gym_id}"`` (:data:`GYM_IDS`), so that any gymnasium user can make the
uncertain env by id: ``gym.make("torchrl_prorl/Pendulum-v1", variation="drift")``.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs import GymWrapper

from torchrl_prorl.envs.base import check_given_state
from torchrl_prorl.sampling import PhiSampler
from torchrl_prorl.tasks import TASKS, Task, make_task, task_class
from torchrl_prorl.tasks.registry import EXTRA_TASKS
from torchrl_prorl.uncertainty import Uncertainty

__all__ = [
    "GYM_IDS", "UncertainPhysics", "make_gym_env", "apply_physics", "apply_control", "step_batch"
]


def _check_bridge(env: gym.Env, task: Task) -> None:
    if task.gym_env_class is None:
        raise ValueError(
            f"task {task.name!r} has no gymnasium bridge (its gym_env_class is None); bridged "
            f"tasks: {sorted(set(GYM_IDS.values()))}"
        )
    if not isinstance(env.unwrapped, task.gym_env_class):
        raise ValueError(
            f"env for task {task.name!r} must be gymnasium's {task.gym_env_class.__name__} "
            f"({task.gym_id}), got {type(env.unwrapped).__name__}"
        )


def apply_physics(env: gym.Env, task: Task, params: Mapping[str, float]) -> None:
    """Sets the physics parameters ``params`` of ``task`` on gymnasium's unwrapped ``env``.

    The task's :meth:`~torchrl_prorl.tasks.base.Task.apply_gym_physics` also recomputes derived
    attributes and sets the task's constants (e.g. CartPole's ``total_mass`` and ``tau``), so
    that gymnasium's step is ``task.step`` under ``params``.

    Args:
        env: gymnasium's env for ``task.gym_id`` (wrapped or not).
        task: the task.
        params: a value for each of ``task.physics_parameters``.

    Examples:
        >>> import gymnasium as gym
        >>> from torchrl_prorl.tasks import CartPole
        >>> env = gym.make("CartPole-v1")
        >>> params = dict(masscart=2.0, masspole=0.5, pole_length=1.2, gravity=9.8)
        >>> apply_physics(env, CartPole(), params)
        >>> env.unwrapped.length, env.unwrapped.total_mass
        (0.6, 2.5)
    """
    _check_bridge(env, task)
    task.apply_gym_physics(env.unwrapped, {n: float(params[n]) for n in task.physics_parameters})


def apply_control(env: gym.Env, task: Task, control: float | Sequence[float]) -> Any:
    """The gymnasium action that applies the (noisy) ``control`` of ``task`` to ``env``.

    The task's :meth:`~torchrl_prorl.tasks.base.Task.gym_action` builds it (CartPole pushes with
    ``±force_mag``: ``force_mag`` is set to ``|control|`` and the action is ``control > 0``;
    Pendulum takes the torque itself).

    Args:
        env: gymnasium's env for ``task.gym_id``.
        task: the task.
        control: the applied control ``u``, e.g. ``task.control(action, noise)``: a float for
            a task of one actuator, else a sequence of ``task.control_dim`` floats.

    Examples:
        >>> import gymnasium as gym
        >>> from torchrl_prorl.tasks import CartPole
        >>> env = gym.make("CartPole-v1")
        >>> apply_control(env, CartPole(), -9.9), env.unwrapped.force_mag
        (0, 9.9)
    """
    _check_bridge(env, task)
    return task.gym_action(env.unwrapped, _gym_control(control))


def _gym_control(control: Any) -> float | np.ndarray:
    """A control as :meth:`~torchrl_prorl.tasks.base.Task.gym_action` takes it: a float for one
    actuator, else a float64 array."""
    values = np.asarray(control, dtype=np.float64).reshape(-1)
    return float(values[0]) if values.size == 1 else values


class _NoiseBlocks:
    """A noise drawn ``size`` steps at a time: a draw per step would cost more than the step."""

    def __init__(self, draw: Callable[[tuple[int]], torch.Tensor], size: int = 256) -> None:
        self._draw, self._size = draw, size
        self._block: tuple[torch.Tensor, ...] = ()
        self._next = size

    def next(self) -> torch.Tensor:
        if self._next == self._size:
            self._block, self._next = self._draw((self._size,)).unbind(0), 0
        self._next += 1
        return self._block[self._next - 1]


class UncertainPhysics(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Gymnasium's own env for a task, under physics, noise and time variation drawn from Φ.

    On every :meth:`reset` φ (the task's physics parameters) is drawn from Φ and applied to the
    unwrapped env (:func:`apply_physics`); on every :meth:`step` control noise is drawn and the
    noisy control applied (:func:`apply_control`), and the returned observation is
    ``task.observe`` of the true state under freshly drawn observation noise, the measurement
    model of :class:`~torchrl_prorl.envs.ProbabilisticEnv`. The reward, termination and
    truncation are gymnasium's own (CartPole: 1 on every step; Pendulum: the cost of the state
    left); ``info`` carries what the paper's ``task.reward(state, control)`` needs.

    The wrapper draws both noises from its generator 256 steps at a time (a draw per step would
    cost more than gymnasium's step) and skips the φ update of a static episode.

    ``info`` holds ``"params"`` (the φ of the step, or of the episode at reset: a dict of
    floats), ``"state"`` (the true state, float64) and, after a step, ``"control"`` (the applied
    control, noise included, before gymnasium's clipping: a float for a task of one actuator,
    else a float64 array of ``task.control_dim``).

    Args:
        env: gymnasium's env for ``task.gym_id``, e.g. ``gym.make(task.gym_id)``.
        task: the task, or its name in :data:`~torchrl_prorl.tasks.TASKS`.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        variation: ``"static"``, ``"drift"`` or ``"abrupt"``, as in
            :class:`~torchrl_prorl.envs.base.TaskEnv` (whose draws this wrapper shares).
        drift_std: random-walk step per step in units of each parameter's std.
        change_step: the step of the abrupt change.
        seed: seed of the φ and noise draws; ``reset(seed=...)`` reseeds them and the env.

    ``reset(options=...)`` accepts, besides the env's own options, ``"params"``: a mapping
    giving every physics parameter, which sets the episode's φ instead of drawing it, and
    ``"state"``: the initial true state.

    The wrapper records its constructor arguments, so ``gym.make(env.spec)`` recreates it and
    ``gym.make_vec(..., wrappers=[lambda env: UncertainPhysics(env, task)])`` builds vector envs
    whose sub-envs draw their own φ (each seeds its draws from torch's global generator unless
    ``seed`` is given, and ``reset(seed=...)`` reseeds them).

    Examples:
        >>> import gymnasium as gym
        >>> from torchrl_prorl.tasks import CartPole
        >>> env = UncertainPhysics(gym.make("CartPole-v1"), CartPole(), seed=0)
        >>> obs, info = env.reset(seed=0)
        >>> sorted(info["params"])
        ['gravity', 'masscart', 'masspole', 'pole_length']
        >>> env.unwrapped.length == info["params"]["pole_length"] / 2
        True
        >>> obs, reward, terminated, truncated, info = env.step(1)
        >>> obs.shape, obs.dtype
        ((4,), dtype('float32'))

        The registered ids (:data:`GYM_IDS`) build it by name:

        >>> env = gym.make("torchrl_prorl/Pendulum-v1", variation="drift")
        >>> _, info = env.reset(seed=0)
        >>> sorted(info["params"]), env.spec.max_episode_steps
        (['g', 'l', 'm'], 200)
    """

    def __init__(
        self,
        env: gym.Env,
        task: Task | str,
        uncertainty: Uncertainty | None = None,
        *,
        variation: str = "static",
        drift_std: float = 0.05,
        change_step: int = 100,
        seed: int | None = None,
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(
            self,
            task=task,
            uncertainty=uncertainty,
            variation=variation,
            drift_std=drift_std,
            change_step=change_step,
            seed=seed,
        )
        gym.Wrapper.__init__(self, env)
        if variation == "mixed":
            raise ValueError(
                "variation='mixed' splits a batch of episodes into static, drift and abrupt "
                "rows; a gymnasium env runs one episode: give 'static', 'drift' or 'abrupt'"
            )
        task = make_task(task) if isinstance(task, str) else task
        _check_bridge(env, task)
        self.task = task
        # Φ's split, its draws and the time variation are exactly those of the torch env.
        self.phi_sampler = PhiSampler(
            task,
            uncertainty,
            variation=variation,
            drift_std=drift_std,
            change_step=change_step,
            dtype=torch.float64,
            seed=seed,
        )
        self.uncertainty = self.phi_sampler.uncertainty
        self.action_space = task.gym_action_space()
        # the measurement noise is Gaussian: a noisy observation can leave any finite box
        self.observation_space = gym.spaces.Box(
            -np.inf, np.inf, shape=env.observation_space.shape, dtype=np.float32
        )
        self._params: TensorDict | None = None
        self._t = 0
        self._step_info: dict[str, Any] | None = None  # gymnasium's last step's (None: a reset)
        self._new_noise()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        options = dict(options or {})
        params, state = options.pop("params", None), options.pop("state", None)
        if seed is not None:
            self.phi_sampler.manual_seed(seed)
            self._new_noise()
        _, info = self.env.reset(seed=seed, options=options or None)
        if params is None:
            self._set_params(self.phi_sampler.draw_params(()))
        else:
            self._set_params(self._given_params(params))
        self._t, self._step_info = 0, None
        if state is not None:
            self.task.set_gym_state(self.unwrapped, self._given_state(state))
        return self._observation(), self._info(info)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        observation, control, [(_, reward, terminated, truncated, info)] = step_batch(
            [self], self.task.action_from_gym(action).unsqueeze(0)
        )
        return observation[0], reward, terminated, truncated, self._info(info, _gym_control(control[0]))

    def _new_noise(self) -> None:
        draws, task = self.phi_sampler, self.task

        def measurement_offsets(shape: tuple[int]) -> torch.Tensor:
            states = torch.zeros(*shape, task.state_dim, dtype=torch.float64)
            return task.measurement_offset(draws.draw_observation_noise(shape), states)

        self._control_noise = _NoiseBlocks(draws.draw_control_noise)
        self._measurement_offset = _NoiseBlocks(measurement_offsets)

    def _set_params(self, params: TensorDict) -> None:
        self._params = params
        self._params_dict = {n: params[n].item() for n in self.task.physics_parameters}
        self.task.apply_gym_physics(self.unwrapped, self._params_dict)

    def _observation(self) -> np.ndarray:
        return _observe([self])[0]

    def _info(self, info: dict[str, Any], control: float | None = None) -> dict[str, Any]:
        info = {**info, "params": dict(self._params_dict),
                "state": self.task.gym_state(self.unwrapped, self._step_info)}
        if control is not None:
            info["control"] = control
        return info

    def _given_params(self, params: Mapping[str, Any]) -> TensorDict:
        names = self.task.physics_parameters
        if set(params) != set(names):
            raise ValueError(
                f"options['params'] must give exactly the physics parameters {list(names)} of "
                f"{self.task.name}, got {sorted(params)}"
            )
        values = {}
        for n in names:
            try:
                values[n] = torch.tensor(float(params[n]), dtype=torch.float64)
            except (TypeError, ValueError) as err:
                raise TypeError(
                    f"options['params'][{n!r}] must be a number, got {params[n]!r}"
                ) from err
        params = TensorDict(values, batch_size=())
        self.task.check_params(params, "options['params']")  # the check of ProbabilisticEnv.reset
        return params

    def _given_state(self, state: Any) -> np.ndarray:
        try:
            state = torch.as_tensor(np.asarray(state, dtype=np.float64))
        except (TypeError, ValueError) as err:
            raise TypeError(f"options['state'] must be numbers, got {state!r}") from err
        check_given_state(self.task, state, "options['state']")
        if state.dim() != 1:
            raise ValueError(
                f"options['state'] must be one state of shape ({self.task.state_dim},), "
                f"got {tuple(state.shape)}"
            )
        return state.numpy().copy()


def step_batch(
    envs: Sequence[UncertainPhysics], actions: torch.Tensor
) -> tuple[np.ndarray, torch.Tensor, list[tuple[Any, Any, bool, bool, dict[str, Any]]]]:
    """Steps each of ``envs`` (wrappers of one task) with its row of ``actions``, as
    :meth:`UncertainPhysics.step` does, with the torch work of all of them in one call each.

    Each env moves a varying φ and draws its control noise from its own generator, in the order
    its own step would; the noisy controls of all envs are ``task.control(actions, noises)``, and
    the observations ``task.observe_clean`` of their true states plus their measurement noise.
    Only gymnasium's own step runs once per env: 100 Pendulum episodes of a validation run
    about six times faster than on a ``SyncVectorEnv`` of :class:`UncertainPhysics`, whose
    sub-envs make a dozen small torch calls each a step (``python
    benchmarks/gym_validation.py``).

    Args:
        envs: the :class:`UncertainPhysics` wrappers to step, each after a reset.
        actions: the task's actions ``[len(envs), ...]`` (those of its ``action_spec``, e.g. a
            one-hot CartPole push), not gymnasium's.

    Returns:
        The observations ``[len(envs), observation_dim]`` (float32), the applied controls
        ``[len(envs), control_dim]`` (float64, noise included, before gymnasium's clipping) and each env's
        inner ``step`` result ``(observation, reward, terminated, truncated, info)`` (its
        observation and info are gymnasium's, without the noise model).

    Examples:
        >>> import gymnasium as gym
        >>> import torch
        >>> from torchrl_prorl.tasks import Pendulum
        >>> envs = [UncertainPhysics(gym.make("Pendulum-v1"), Pendulum(), seed=s) for s in (0, 1)]
        >>> for env in envs:
        ...     _ = env.reset(seed=0)
        >>> observations, controls, steps = step_batch(envs, torch.zeros(2, 1))
        >>> observations.shape, controls.shape, len(steps)
        ((2, 3), torch.Size([2, 1]), 2)
    """
    if len(envs) != len(actions):
        raise ValueError(f"step_batch needs one action per env, got {len(actions)} for {len(envs)}")
    task = envs[0].task
    for env in envs:
        if env._params is None:
            raise RuntimeError("UncertainPhysics.step was called before reset")
        if env.phi_sampler.variation != "static":  # a static φ holds for the whole episode
            env._set_params(env.phi_sampler.vary(env._params, torch.tensor([env._t])))
    noise = torch.stack([env._control_noise.next() for env in envs])
    controls = task.control(actions, noise)
    steps = []
    for env, control in zip(envs, controls):
        steps.append(env.env.step(task.gym_action(env.unwrapped, _gym_control(control))))
        env._step_info = steps[-1][-1]
        env._t += 1
    return _observe(envs), controls, steps


def _true_states(envs: Sequence[UncertainPhysics]) -> torch.Tensor:
    """The true states ``[len(envs), state_dim]`` (float64) of gymnasium's unwrapped envs."""
    return torch.from_numpy(
        np.stack([envs[0].task.gym_state(env.unwrapped, env._step_info) for env in envs])
    )


def _observe(envs: Sequence[UncertainPhysics]) -> np.ndarray:
    """The noisy observations ``[len(envs), observation_dim]`` of the envs' true states."""
    offsets = torch.stack([env._measurement_offset.next() for env in envs])
    observation = envs[0].task.observe_clean(_true_states(envs) + offsets)
    return observation.numpy().astype(np.float32)


def make_gym_env(task: Task, uncertainty: Uncertainty | None = None, **kwargs) -> GymWrapper:
    """``GymWrapper(UncertainPhysics(gym.make(task.gym_id), task, uncertainty, **kwargs))``.

    Its action spec is that of ``torchrl.envs.GymEnv(task.gym_id)`` (CartPole: one-hot; Pendulum:
    a torque in [-2, 2]), so a policy that drives one drives the other with no adapter.

    Args:
        task: the task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        kwargs: the keyword arguments of :class:`UncertainPhysics`.

    Examples:
        >>> from torchrl.envs.utils import check_env_specs
        >>> from torchrl_prorl.tasks import Pendulum
        >>> env = make_gym_env(Pendulum(), variation="drift", seed=0)
        >>> check_env_specs(env)
        >>> env.rollout(3)["action"].shape
        torch.Size([3, 1])
    """
    return GymWrapper(UncertainPhysics(gym.make(task.gym_id), task, uncertainty, **kwargs))


#: The gymnasium ids registered on import, each mapped to the name of its task in
#: :data:`~torchrl_prorl.tasks.TASKS` or :data:`~torchrl_prorl.tasks.EXTRA_TASKS`:
#: ``"torchrl_prorl/CartPole-v1"``, ``"torchrl_prorl/InvertedPendulum-v5"``, ... (an extra's id
#: imports its task only when made).
GYM_IDS: dict[str, str] = {
    **{f"torchrl_prorl/{TASKS[name].gym_id}": name
       for name in TASKS if name not in EXTRA_TASKS and TASKS[name].gym_env_class is not None},
    **{f"torchrl_prorl/{extra.gym_id}": name for name, extra in EXTRA_TASKS.items()},
}
_HORIZONS = {name: EXTRA_TASKS[name].horizon if name in EXTRA_TASKS else TASKS[name].horizon
             for name in GYM_IDS.values()}


def _make_registered(task: str, render_mode: str | None = None, **kwargs) -> UncertainPhysics:
    """The entry point of the ids in :data:`GYM_IDS`: the bare gymnasium env under Φ."""
    # the task goes by name: gymnasium compares a recreated env's arguments with the recorded ones
    env = task_class(task).gym_env_class(render_mode=render_mode)
    return UncertainPhysics(env, task, **kwargs)


for _id, _task in GYM_IDS.items():
    if _id in gym.registry:  # the module was imported twice (as doctests may do)
        continue
    # The paper's horizon (200 steps) truncates the episode; gymnasium's CartPole-v1 allows 500.
    gym.register(
        _id,
        entry_point=f"{__name__}:_make_registered",
        kwargs={"task": _task},
        max_episode_steps=_HORIZONS[_task],
    )
