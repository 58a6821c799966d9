"""Pendulum swing-up as the paper poses it, with gymnasium's ``Pendulum-v1`` physics in torch."""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium.envs.classic_control import PendulumEnv
from torchrl.data import Bounded, TensorSpec

from torchrl_prorl.tasks.base import Params, Task, angle_normalize, settle_step, stack_columns
from torchrl_prorl.uncertainty import (
    Parameter,
    TruncatedNormal,
    Uncertainty,
    noise,
)

__all__ = ["Pendulum"]

# The paper's success: upright within 0.1 rad from step 100 of 200 to the end.
_UPRIGHT = 0.1  # rad
_HOLD_FROM = 100


class Pendulum(Task):
    """The pendulum swing-up task (continuous torque in [-2, 2]).

    State ``(theta, theta_dot)`` with ``theta`` wrapped to [-π, π) (0 is upright); the
    observation is ``(cos theta, sin theta, theta_dot)`` of the noisy measured state. The reward
    is gymnasium's cost ``-(theta² + 0.1 theta_dot² + 0.001 u²)``, in [-16.2736, 0], applied by
    the paper to the state *reached* (gymnasium applies it to the state left); the threshold is
    -0.01. The only failure state is a non-finite one. p0 covers the whole state space,
    U(-π, π) × U(-8, 8).
    The LHS box is that same whole state space, so no bound has to be guessed.
    An episode succeeds when ``|theta| < 0.1`` rad (its target set) holds from step 100 of 200
    (half the horizon) to the end; a reward-map cell passes when all its episodes succeed (a
    threshold on the return would rank a slow swing-up below a fast one that never settles).

    Args:
        max_torque: the torque limit.
        max_speed: the angular-velocity clip.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks import Pendulum
        >>> task = Pendulum()
        >>> phi = task.default_uncertainty().nominal((1,))
        >>> s = torch.tensor([[0.0, 0.0]])
        >>> task.step(s, task.control(torch.tensor([[2.0]]), torch.zeros(1, 1)), phi)
        tensor([[0.0150, 0.3000]])
    """

    name = "pendulum"
    gym_id = "Pendulum-v1"
    state_names = ("theta", "theta_dot")
    angle_dims = (0,)
    observation_dim = 3
    physics_parameters = ("m", "l", "g")
    positive_parameters = physics_parameters
    observation_noise = ("noise_theta", "noise_theta_dot")
    control_noise = "noise_torque"
    threshold = -0.01
    discrete = False
    dt = 0.05
    reward_maps = (("m", "l"),)
    units = {"m": "kg", "l": "m", "g": "m/s²"}
    target = "|θ| < 0.1 rad"
    lqr_state_costs = (1.0, 0.1)
    gym_env_class = PendulumEnv

    def __init__(self, max_torque: float = 2.0, max_speed: float = 8.0) -> None:
        for name, value in (("max_torque", max_torque), ("max_speed", max_speed)):
            if not value > 0:
                raise ValueError(f"{name} must be > 0, got {value}")
        self.max_torque = float(max_torque)
        self.max_speed = float(max_speed)
        self.observation_scale = (1.0, 1.0, self.max_speed)
        self.reward_scale = math.pi**2 + 0.1 * self.max_speed**2 + 0.001 * self.max_torque**2
        self.state_low = (-math.pi, -self.max_speed)
        self.state_high = (math.pi, self.max_speed)
        self.control_low = (-self.max_torque,)
        self.control_high = (self.max_torque,)

    def default_uncertainty(self) -> Uncertainty:
        """The paper's Φ for Pendulum.

        - ``m`` ~ N(1, 0.333²) kg and ``l`` ~ N(1, 0.333²) m, truncated to [0.1, 1.9];
        - ``g`` ~ N(10, 0.03²) m/s² truncated to 10 ± 0.15 (±5σ);
        - control noise ``noise_torque`` ~ N(0, 0.1²) on the torque;
        - observation noise N(0, 0.01²) on theta and N(0, 0.1²) on theta_dot.
        """
        return Uncertainty(
            [
                Parameter("m", TruncatedNormal(1.0, 0.333, 0.1, 1.9), "physical"),
                Parameter("l", TruncatedNormal(1.0, 0.333, 0.1, 1.9), "physical"),
                Parameter("g", TruncatedNormal(10.0, 0.03, 9.85, 10.15), "environmental"),
                Parameter("noise_torque", noise(0.1), "control"),
                Parameter("noise_theta", noise(0.01), "observation"),
                Parameter("noise_theta_dot", noise(0.1), "observation"),
            ]
        )

    def action_spec(self, shape: Sequence[int] = ()) -> TensorSpec:
        return Bounded(-self.max_torque, self.max_torque, shape=(*shape, 1), dtype=torch.float32)

    def control(self, action: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        self.check_action(action)
        return self.add_noise(action.to(noise.dtype).clamp(-self.max_torque, self.max_torque), noise)

    def step(self, state: torch.Tensor, control: torch.Tensor, params: Params) -> torch.Tensor:
        self.check_state(state)
        self.check_control(control)
        # gymnasium classic_control/pendulum.py; the angle is wrapped afterwards (gymnasium never
        # wraps it), which changes no trajectory: the dynamics read theta only through sin.
        th, thdot = state.unbind(-1)
        dt = state.dtype
        g, m, l = (params[k].to(dt) for k in ("g", "m", "l"))
        u = control[..., 0].to(dt).clamp(-self.max_torque, self.max_torque)
        newthdot = thdot + (3 * g / (2 * l) * torch.sin(th) + 3.0 / (m * l**2) * u) * self.dt
        newthdot = newthdot.clamp(-self.max_speed, self.max_speed)
        newth = angle_normalize(th + newthdot * self.dt)
        return stack_columns(newth, newthdot)

    def terminated(self, state: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        # the sum is NaN or inf exactly when a coordinate is not finite (cheaper than all(-1))
        return ~(state[..., 0] + state[..., 1]).isfinite().unsqueeze(-1)

    def reward(self, state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        self.check_control(control)
        th, thdot = state[..., 0], state[..., 1]
        u = control[..., 0].to(state.dtype).clamp(-self.max_torque, self.max_torque)
        cost = angle_normalize(th) ** 2 + 0.1 * thdot**2 + 0.001 * u**2
        return -cost.unsqueeze(-1)

    def observe_clean(self, state: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        th, thdot = state[..., 0], state[..., 1]
        return stack_columns(torch.cos(th), torch.sin(th), thdot)

    # -- evaluation, controllers and the gymnasium bridge ----------------------------------

    def in_target(self, state: torch.Tensor) -> torch.Tensor:
        return angle_normalize(state[..., 0]).abs() < _UPRIGHT

    def success(self, states: torch.Tensor, rewards: torch.Tensor) -> torch.Tensor:
        hold_from = _HOLD_FROM * rewards.shape[-1] // 200
        return settle_step(self.in_target(states)) <= hold_from

    def estimate_state(self, observation: torch.Tensor) -> torch.Tensor:
        cos, sin, theta_dot = observation.unbind(-1)
        return torch.stack((torch.atan2(sin, cos), theta_dot), -1)

    def action_for(self, control: torch.Tensor) -> torch.Tensor:
        return control.clamp(-self.max_torque, self.max_torque)

    def pump_control(self, state: torch.Tensor, params: Params, gain: float) -> torch.Tensor:
        # Åström & Furuta (2000): energy per unit inertia, zero upright at rest, with
        # dE/dt = 3 u θ̇ / (m l²): push along θ̇ while E < 0
        theta, theta_dot = state.unbind(-1)
        g, l = (params[k].to(state.dtype) for k in ("g", "l"))
        energy = 0.5 * theta_dot**2 + 1.5 * g / l * (torch.cos(theta) - 1)
        return (gain * -energy * theta_dot).clamp(-self.max_torque, self.max_torque)

    def apply_gym_physics(self, env: PendulumEnv, params: Mapping[str, float]) -> None:
        env.dt = self.dt
        env.max_speed = self.max_speed
        env.max_torque = self.max_torque
        env.m, env.l, env.g = params["m"], params["l"], params["g"]

    def gym_action(self, env: PendulumEnv, control: float) -> np.ndarray:
        # gymnasium clips the torque to ±max_torque itself, as Pendulum.step does
        return np.array([control], dtype=np.float64)

    def gym_action_space(self) -> gym.Space:
        # gymnasium copies max_torque into its action space once, at construction
        return gym.spaces.Box(-self.max_torque, self.max_torque, shape=(1,), dtype=np.float32)

    def action_from_gym(self, action: Any) -> torch.Tensor:
        return torch.as_tensor(np.asarray(action, dtype=np.float64)).reshape(-1)
