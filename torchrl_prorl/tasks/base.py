"""The analytic side of a PRO-RL problem, shared by the exact env, the surrogate and the LHS."""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from functools import cached_property
from typing import Any

import numpy as np
import torch
from torchrl.data import OneHot, TensorSpec

from torchrl_prorl.uncertainty import Kind, Uncertainty, check_float_dtype

__all__ = ["Task", "angle_normalize", "check_finite", "settle_step", "stack_columns"]

Params = Mapping[str, torch.Tensor]


def stack_columns(*columns: torch.Tensor) -> torch.Tensor:
    """``torch.stack(columns, -1)``, broadcast, with each column stored contiguously.

    The result ``[*batch, d]`` is a view of a ``[d, *batch]`` tensor. Building it is a plain
    copy per column, and ``unbind(-1)`` of it, where every task's physics starts, gives
    contiguous columns again. On 16,384 rows (this 2-core CPU) a product of two contiguous columns
    takes 3 µs against 19 µs for two columns of a row-major ``[B, 4]`` tensor, and the stack
    8 µs against 150 µs. The values are those of ``torch.stack``; only the strides differ.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks import stack_columns
        >>> x = stack_columns(torch.tensor([1.0, 2.0]), torch.tensor(3.0))
        >>> x, x.stride(), x[:, 0].is_contiguous()
        (tensor([[1., 3.],
                [2., 3.]]), (1, 2), True)
    """
    return torch.stack(torch.broadcast_tensors(*columns), 0).movedim(0, -1)


def angle_normalize(x: torch.Tensor) -> torch.Tensor:
    """Wraps an angle to [-π, π), as gymnasium's Pendulum does for its cost.

    Args:
        x: angles in radians, any shape.

    Examples:
        >>> import math, torch
        >>> from torchrl_prorl.tasks import angle_normalize
        >>> wrapped = angle_normalize(torch.tensor([0.5, math.pi, 2 * math.pi + 0.5]))
        >>> [round(v, 4) for v in wrapped.tolist()]
        [0.5, -3.1416, 0.5]
    """
    return torch.remainder(x + math.pi, 2 * math.pi) - math.pi


def settle_step(inside: torch.Tensor) -> torch.Tensor:
    """The step from which ``inside`` holds to the end of each trial.

    Args:
        inside: whether the state reached by each step is in the target set, ``[E, T]`` bool.

    Returns:
        ``[E]`` int64 in ``[0, T]``: 0 if every step is inside, ``T`` if the last is not.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks.base import settle_step
        >>> settle_step(torch.tensor([[False, True, False, True, True], [True] * 5]))
        tensor([3, 0])
    """
    steps = torch.arange(1, inside.shape[-1] + 1, device=inside.device)
    return (~inside * steps).amax(-1)


class Task(ABC):
    """A problem as the paper poses it: state, observation, reward, termination, p0, control.

    Subclasses fill in the class attributes and the physics. Everything is batched over any
    leading shape: a state is ``[*batch, state_dim]``, a control ``[*batch, control_dim]``
    (``[*batch, 1]`` for the classic tasks), and each parameter in ``params`` a tensor
    broadcastable to ``[*batch]``.

    Attributes:
        name: short name ("cartpole").
        gym_id: the gymnasium id whose physics :meth:`step` reproduces.
        state_names: names of the state coordinates, in order.
        angle_dims: state coordinates that are angles living on the circle.
        observation_dim: size of :meth:`observe`'s output.
        physics_parameters: the Φ parameters :meth:`step` reads (physical and environmental).
        positive_parameters: those of them that are physical only when > 0 (masses, lengths,
            gravity): Φ must keep them positive and so must parameters given to an env.
        observation_noise: per state coordinate, the Φ parameter of its measurement noise
            (``None`` where the coordinate is observed exactly).
        control_noise: the Φ parameter added to the applied control: one independent draw of
            its distribution per actuator (``[*batch, control_dim]``).
        state_low, state_high: the box of states the Latin hypercube covers.
        observation_scale: a typical magnitude of each observation coordinate (networks divide
            by it).
        threshold: the paper's ``r_threshold``.
        reward_scale: the magnitude of the task reward's range (for normalising it).
        horizon: episode length.
        discrete: whether actions are one-hot choices (else a continuous box).
        control_dim: the size of the applied control (1 but for multi-actuator MuJoCo models).
        can_diverge: whether :meth:`step` can fail on a row (a MuJoCo simulation that
            diverges); the exact env then flags the rows :meth:`transition` reports.
        termination_misses: whether a step that terminates misses the threshold whatever its
            reward (see :meth:`reliability_reward`): for a task whose termination is a failure
            yet whose reward can meet the threshold on it (Hopper's fast fall); not for one
            whose termination is its goal (Acrobot).
        reward_maps: the pairs of physics parameters whose reward maps the paper draws
            (:func:`~torchrl_prorl.evaluation.default_maps`); ``()`` for none.
        units: the unit of each parameter, for plot labels (:meth:`label`).
        target: the target set a stabilised episode stays in, as a plot label
            (``"|θ| < 0.1 rad"``), or ``None`` when the task has none (see :meth:`in_target`).
        lqr_state_costs: the default state costs ``q`` of an LQR at the rest state
            (:func:`~torchrl_prorl.controllers.lqr_policy`), or ``None``.
        gym_env_class: gymnasium's env class of :attr:`gym_id`, or ``None`` when the task has
            no gymnasium bridge (see :meth:`apply_gym_physics`).

    A continuous task also sets ``control_low`` and ``control_high``, the box its actions are
    drawn from by the Latin hypercube. The tutorial "Add a new probabilistic task" writes a
    complete subclass (MountainCarContinuous).

    Beyond the physics a task owns what evaluation, plots and reference controllers need of it:
    its success rule (:meth:`success`), the pass rule of a reward-map cell (:meth:`map_passes`),
    its target set (:meth:`in_target`), the state a controller estimates from an observation
    (:meth:`estimate_state`), the action that applies a desired control (:meth:`action_for`),
    and how gymnasium's own env is set to its φ (:meth:`apply_gym_physics`,
    :meth:`gym_action`, :meth:`gym_action_space`, :meth:`action_from_gym`). The optional ones
    raise a ``NotImplementedError`` naming the task and the method when a task lacks them.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks import CartPole, Task
        >>> task = CartPole()
        >>> isinstance(task, Task), task.state_dim, task.threshold
        (True, 4, 1.0)
        >>> s = task.initial_state((3,), generator=torch.Generator().manual_seed(0))
        >>> phi = task.default_uncertainty().nominal((3,))
        >>> u = task.control(torch.tensor([[0, 1]] * 3), torch.zeros(3, 1))
        >>> task.step(s, u, phi).shape, task.reward(s, u).squeeze(-1).tolist()
        (torch.Size([3, 4]), [1.0, 1.0, 1.0])
    """

    name: str
    gym_id: str
    state_names: tuple[str, ...]
    angle_dims: tuple[int, ...] = ()
    observation_dim: int
    physics_parameters: tuple[str, ...]
    positive_parameters: tuple[str, ...] = ()
    observation_noise: tuple[str | None, ...]
    control_noise: str
    state_low: tuple[float, ...]
    state_high: tuple[float, ...]
    observation_scale: tuple[float, ...]
    threshold: float
    reward_scale: float
    horizon: int = 200
    discrete: bool
    control_dim: int = 1
    can_diverge: bool = False
    termination_misses: bool = False
    reward_maps: tuple[tuple[str, str], ...] = ()
    units: Mapping[str, str] = {}
    target: str | None = None
    lqr_state_costs: tuple[float, ...] | None = None
    gym_env_class: type | None = None
    #: p0's box ``(low, high)``, the same for every coordinate; ``None``: the LHS box
    #: (:meth:`state_box`)
    initial_box: tuple[float, float] | None = None

    @property
    def state_dim(self) -> int:
        return len(self.state_names)

    @abstractmethod
    def default_uncertainty(self) -> Uncertainty:
        """The paper's Φ for this task."""

    @abstractmethod
    def action_spec(self, shape: Sequence[int] = ()) -> TensorSpec:
        """The action spec in the format of ``torchrl.envs.GymEnv`` for :attr:`gym_id`."""

    @abstractmethod
    def control(self, action: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """The control ``[*batch, control_dim]`` an action applies, with the control noise
        ``[*batch, control_dim]`` (one draw per actuator) added by :meth:`add_noise`."""

    def add_noise(self, control: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """``control + noise``, once ``noise`` is checked to be ``[*batch, control_dim]``: a
        noise of another trailing shape would broadcast into a control of the wrong shape."""
        if not isinstance(noise, torch.Tensor) or noise.shape[-1:] != (self.control_dim,):
            raise ValueError(
                f"control noise of {self.name} must be a tensor of shape "
                f"[*batch, {self.control_dim}] (one draw per actuator), got {_describe(noise)}"
            )
        return control + noise

    @abstractmethod
    def step(self, state: torch.Tensor, control: torch.Tensor, params: Params) -> torch.Tensor:
        """The exact next state under the applied ``control`` and parameters ``params``."""

    def transition(
        self, state: torch.Tensor, control: torch.Tensor, params: Params
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """:meth:`step` and whether each row's step succeeded (``[*batch, 1]`` bool), or
        ``None`` when every row does (the torch physics); a task that :attr:`can_diverge`
        returns its failed rows' input state, flagged."""
        return self.step(state, control, params), None

    def reward(self, state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        """The paper's reward ``[*batch, 1]`` of ``state`` reached under ``control``: by default
        the first of :meth:`outcome`, for a task that computes the two at once (it overrides
        one of them)."""
        if type(self).outcome is Task.outcome:
            raise NotImplementedError(f"{type(self).__name__} defines neither reward nor outcome")
        return self.outcome(state, control)[0]

    @abstractmethod
    def terminated(self, state: torch.Tensor) -> torch.Tensor:
        """Whether ``state`` is a failure state, ``[*batch, 1]`` bool."""

    def outcome(
        self, state: torch.Tensor, control: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``(reward(state, control), terminated(state))``, what the envs ask of every state
        reached; a task whose two share their work computes it once here (CartPole's reward
        is its survival)."""
        return self.reward(state, control), self.terminated(state)

    def reliability_reward(self, reward: torch.Tensor, terminated: torch.Tensor) -> torch.Tensor:
        """The reward the reliability counts (the envs' realization ``"reward"``): the task
        reward, capped at ``threshold - 1`` on a terminating step where
        :attr:`termination_misses` (the cap the envs give a failed row). The env's own reward,
        the one returns are made of, stays the task reward."""
        if not self.termination_misses:
            return reward
        return torch.where(terminated, reward.clamp_max(self.threshold - 1), reward)

    @abstractmethod
    def observe_clean(self, state: torch.Tensor) -> torch.Tensor:
        """The observation of a (noise-free, or already noised) state."""

    def initial_state(
        self, shape: Sequence[int], generator: torch.Generator | None = None,
        dtype: torch.dtype = torch.float32, device=None,
    ) -> torch.Tensor:
        """Draws states from p0, ``[*shape, state_dim]``: a uniform draw in ``[0, 1)`` for each
        coordinate, which :meth:`initial_of_unit` maps to a state."""
        check_float_dtype(dtype)
        u = torch.rand(*shape, self.state_dim, generator=generator, dtype=dtype, device=device)
        return self.initial_of_unit(u)

    def initial_of_unit(self, u: torch.Tensor) -> torch.Tensor:
        """p0's states of uniform draws ``u`` in ``[0, 1)`` ``[*batch, state_dim]``: by default
        ``low + u * (high - low)`` of :attr:`initial_box` (or of :meth:`state_box`)."""
        if self.initial_box is None:
            low, high = (t.to(u.device) for t in self.state_box(u.dtype))
        else:
            low, high = (
                torch.full((self.state_dim,), v, dtype=u.dtype, device=u.device)
                for v in self.initial_box
            )
        return low + u * (high - low)

    # -- evaluation, controllers and the gymnasium bridge ----------------------------------

    def success(self, states: torch.Tensor, rewards: torch.Tensor) -> torch.Tensor:
        """Whether each episode succeeded, ``[E]`` bool.

        Args:
            states: the state reached by every step, ``[E, T, state_dim]`` (after an episode's
                end its last state repeats).
            rewards: the counted reward of every step, ``[E, T]`` (0 after the end).
        """
        raise self._lacks("success", "success rule")

    def success_return(self, horizon: int) -> float | None:
        """The return at or above which an episode of ``horizon`` steps succeeds, or ``None``
        when success is not a threshold on the return."""
        return None

    def map_passes(
        self, returns: torch.Tensor, succeeded: torch.Tensor, horizon: int
    ) -> torch.Tensor:
        """Whether each reward-map cell passes, from its episodes' ``returns`` and
        ``succeeded`` ``[*cells, episodes]``; by default, when every episode succeeded."""
        return succeeded.all(-1)

    def in_target(self, state: torch.Tensor) -> torch.Tensor:
        """Whether each state lies in the target set of :attr:`target`, ``[*batch]`` bool."""
        raise self._lacks("in_target", "target set")

    def estimate_state(self, observation: torch.Tensor) -> torch.Tensor:
        """The state a controller estimates from an observation (the measurement inverted)."""
        raise self._lacks("estimate_state", "observation -> state estimate")

    def action_for(self, control: torch.Tensor) -> torch.Tensor:
        """The action, in :meth:`action_spec`'s format, that applies the control nearest to a
        desired ``control`` ``[*batch, 1]``."""
        raise self._lacks("action_for", "action for a desired control")

    def pump_control(self, state: torch.Tensor, params: Params, gain: float) -> torch.Tensor:
        """The energy-pumping control ``[*batch]`` that drives the energy under ``params``
        towards that of the rest state (:func:`~torchrl_prorl.controllers.swing_up_policy`)."""
        raise self._lacks("pump_control", "energy-pumping swing-up")

    def apply_gym_physics(self, env: Any, params: Mapping[str, float]) -> None:
        """Sets ``params`` (and the task's constants) on gymnasium's unwrapped ``env`` so that
        its step is :meth:`step` under ``params``."""
        raise self._lacks("apply_gym_physics", "gymnasium bridge")

    def gym_state(self, env: Any, info: Mapping[str, Any] | None = None) -> Any:
        """The task state (float64 numpy) of gymnasium's unwrapped ``env``, whose last step
        returned ``info`` (``None`` after a reset); by default its ``state`` attribute, as
        gymnasium's classic-control envs hold it. A task whose state keeps a value gymnasium
        reports only in the step's info (a MuJoCo task's forward velocity) reads it there."""
        return np.asarray(env.state, dtype=np.float64)

    def set_gym_state(self, env: Any, state: Any) -> None:
        """Sets gymnasium's unwrapped ``env`` to the task state ``state`` (float64 numpy)."""
        env.state = state

    def gym_action(self, env: Any, control: Any) -> Any:
        """The action of gymnasium's unwrapped ``env`` that applies ``control`` (a float for a
        task of one actuator, else a float64 array of :attr:`control_dim`)."""
        raise self._lacks("gym_action", "gymnasium bridge")

    def gym_action_space(self) -> Any:
        """The gymnasium action space a policy of this task acts in."""
        raise self._lacks("gym_action_space", "gymnasium bridge")

    def action_from_gym(self, action: Any) -> torch.Tensor:
        """The action tensor (:meth:`action_spec`'s format, unbatched) of a gymnasium action."""
        raise self._lacks("action_from_gym", "gymnasium bridge")

    def provides(self, method: str) -> bool:
        """Whether this task defines the optional ``method`` (e.g. ``"pump_control"``)."""
        return getattr(type(self), method) is not getattr(Task, method)

    def label(self, name: str) -> str:
        """``name`` with its unit from :attr:`units`, for plot axes: ``"masscart [kg]"``."""
        unit = self.units.get(name)
        return f"{name} [{unit}]" if unit else name

    def _lacks(self, method: str, what: str) -> NotImplementedError:
        return NotImplementedError(
            f"task {self.name!r} ({type(self).__name__}) defines no {what}: "
            f"override Task.{method} to provide one"
        )

    # -- shared behaviour -------------------------------------------------------------------

    def observe(self, state: torch.Tensor, noise: Params | None = None) -> torch.Tensor:
        """The observation of ``state`` after the measurement model's noise ``noise``."""
        self.check_state(state)
        if noise is not None:
            state = state + self.measurement_offset(noise, state)
        return self.observe_clean(state)

    def measurement_offset(self, noise: Params, like: torch.Tensor) -> torch.Tensor:
        """What the measurement noise ``noise`` adds to each coordinate of states like ``like``."""
        offsets = [
            noise[n].to(like.dtype) if n is not None else torch.zeros_like(like[..., i])
            for i, n in enumerate(self.observation_noise)
        ]
        return stack_columns(*offsets)

    def wrap(self, state: torch.Tensor) -> torch.Tensor:
        """Maps the angle coordinates of ``state`` to [-π, π)."""
        if not self.angle_dims:
            return state
        state = state.clone()
        dims = list(self.angle_dims)
        state[..., dims] = angle_normalize(state[..., dims])
        return state

    def state_box(self, dtype: torch.dtype = torch.float32) -> tuple[torch.Tensor, torch.Tensor]:
        return (
            torch.tensor(self.state_low, dtype=dtype),
            torch.tensor(self.state_high, dtype=dtype),
        )

    def check_state(self, state: torch.Tensor, what: str = "state") -> None:
        if not isinstance(state, torch.Tensor) or not state.is_floating_point():
            raise TypeError(f"{what} must be a floating-point tensor, got {_describe(state)}")
        if state.shape[-1:] != (self.state_dim,):
            raise ValueError(
                f"{what} of {self.name} must have shape [*batch, {self.state_dim}] "
                f"({', '.join(self.state_names)}), got {tuple(state.shape)}"
            )

    def check_control(self, control: torch.Tensor) -> None:
        """Raises a clear error unless ``control`` is a float tensor of shape
        ``[*batch, control_dim]``."""
        if (
            not isinstance(control, torch.Tensor)
            or not control.is_floating_point()
            or control.shape[-1:] != (self.control_dim,)
        ):
            raise ValueError(
                f"control of {self.name} must be a float tensor of shape "
                f"[*batch, {self.control_dim}], "
                f"got {_describe(control)}"
            )

    @cached_property
    def _unbatched_action_spec(self) -> TensorSpec:
        return self.action_spec()

    def check_action(self, action: torch.Tensor) -> None:
        """Raises a clear error for an action of the wrong type or trailing shape, a one-hot
        action that is not exactly one-hot, or a continuous action that is not finite."""
        spec = self._unbatched_action_spec
        if not isinstance(action, torch.Tensor):
            raise TypeError(f"action of {self.name} must be a tensor, got {_describe(action)}")
        if isinstance(spec, OneHot):
            if action.shape[-1:] != (spec.space.n,) or action.is_complex():
                raise ValueError(
                    f"action of {self.name} must be one-hot of shape [*batch, {spec.space.n}], "
                    f"got {_describe(action)}"
                )
            # [1, 1], [0, 0] or NaN would otherwise act as a choice. Integer entries are 0 or 1
            # exactly when they lie in [0, 1]: two reductions instead of four elementwise passes
            if not action.is_floating_point() and action.numel():
                low, high = torch.aminmax(action)
                if low >= 0 and high <= 1 and bool((action.sum(-1) == 1).all()):
                    return
            valid = ((action == 0) | (action == 1)).all(-1) & (action.sum(-1) == 1)
            if not bool(valid.all()):
                bad = action[~valid][0].tolist()
                raise ValueError(
                    f"action of {self.name} must be one-hot (a single 1, the rest 0), got {bad}"
                )
        elif not action.is_floating_point() or action.shape[-1:] != spec.shape[-1:]:
            raise ValueError(
                f"action of {self.name} must be a float tensor of shape "
                f"[*batch, {spec.shape[-1]}], got {_describe(action)}"
            )
        else:
            check_finite(action, f"action of {self.name}")

    def check_uncertainty(self, uncertainty: Uncertainty) -> None:
        """Raises unless Φ holds every parameter this task's physics and noise models read."""
        needed = [*self.physics_parameters, self.control_noise]
        needed += [n for n in self.observation_noise if n is not None]
        missing = [n for n in needed if n not in uncertainty]
        if missing:
            raise ValueError(
                f"uncertainty for {self.name} lacks parameters {missing}; it must define {needed}"
            )
        for n in self.physics_parameters:
            if uncertainty[n].kind not in (Kind.PHYSICAL, Kind.ENVIRONMENTAL):
                raise ValueError(
                    f"parameter {n!r} drives the physics of {self.name} and must be physical "
                    f"or environmental, got {uncertainty[n].kind.value}"
                )
        for n in self.positive_parameters:
            d = uncertainty[n].distribution
            if not d.low > 0:
                raise ValueError(
                    f"parameter {n!r} of {self.name} must be > 0 (a mass, length or gravity); "
                    f"its distribution {d} reaches {d.low}"
                )

    def check_params(self, params: Params, what: str = "params") -> None:
        """Raises unless every physics parameter in ``params`` is finite, and > 0 where
        :attr:`positive_parameters` says so (one vectorised check, then a search on failure)."""
        missing = [n for n in self.physics_parameters if n not in params.keys()]
        if missing:
            raise KeyError(
                f"{what} of {self.name} must hold {list(self.physics_parameters)}, "
                f"missing {missing}"
            )
        values = {n: params[n] for n in self.physics_parameters}
        valid = {
            n: v.isfinite() & (v > 0) if n in self.positive_parameters else v.isfinite()
            for n, v in values.items()
        }
        if bool(torch.stack([ok.all() for ok in valid.values()]).all()):
            return
        for n, ok in valid.items():
            if not bool(ok.all()):
                allowed = "finite and > 0" if n in self.positive_parameters else "finite"
                raise ValueError(
                    f"{what} {n!r} of {self.name} must be {allowed}, got "
                    f"{values[n][~ok].flatten()[:4].tolist()}"
                )

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def check_finite(x: torch.Tensor, what: str) -> None:
    """Raises a ``ValueError`` naming ``what`` and an offending value unless ``x`` is finite.

    Args:
        x: a floating-point tensor.
        what: what ``x`` is, for the message.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks.base import check_finite
        >>> check_finite(torch.tensor([1.0, float("nan")]), "the state")
        Traceback (most recent call last):
        ...
        ValueError: the state must be finite, got [nan]
    """
    finite = x.isfinite()
    if not bool(finite.all()):
        raise ValueError(f"{what} must be finite, got {x[~finite].flatten()[:4].tolist()}")


def _describe(x: object) -> str:
    if isinstance(x, torch.Tensor):
        return f"a {x.dtype} tensor of shape {tuple(x.shape)}"
    return type(x).__name__

