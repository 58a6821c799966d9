"""CartPole as the paper poses it, with gymnasium's ``CartPole-v1`` physics in batched torch."""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium.envs.classic_control import CartPoleEnv
from torchrl.data import OneHot, TensorSpec

from torchrl_prorl.tasks.base import Params, Task, stack_columns
from torchrl_prorl.uncertainty import (
    Parameter,
    TruncatedNormal,
    Uncertainty,
    noise,
)

__all__ = ["CartPole"]

_THETA_LIMIT = 12 * 2 * math.pi / 360  # gymnasium's theta_threshold_radians
_X_LIMIT = 2.4
_SUCCESS_RETURN = 195.0  # of the paper's 200 steps


class CartPole(Task):
    """The cart-pole balancing task (discrete, two actions: push left, push right).

    State ``(x, x_dot, theta, theta_dot)``; the observation is the state plus measurement noise.
    The reward is the paper's: 1 when the state reached survives, 0 for a failure state
    (``|x| > 2.4`` m or ``|theta| > 12°``, or a non-finite coordinate); the threshold is 1, so a
    step's reliability is the probability that the next state survives. p0 draws every
    coordinate from U(-0.05, 0.05).

    An episode succeeds with a return of at least 195 of 200 (97.5% of the horizon, the
    paper's criterion); a reward-map cell passes when its mean return does.

    The LHS box is the survival region in position and angle, ``|x_dot| <= 3`` m/s and
    ``|theta_dot| <= 3.5`` rad/s in velocity: what a 200-step episode that survives reaches.
    Measured over 20,000 episodes under Φ with noise, stabilising controllers (a PD push and a
    bang-bang LQR) never exceed ``|x_dot| = 2.7`` and stay within the ``theta_dot`` bound in
    99.9% of episodes (the exceptions are poles shorter than 0.2 m, 0.5% of Φ's mass); random
    policies leave it in 5% of episodes, mostly while the pole is already falling.

    Args:
        force_mag: the magnitude of a push, N.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks import CartPole
        >>> task = CartPole()
        >>> phi = task.default_uncertainty().nominal((3,))
        >>> s = torch.zeros(3, 4)
        >>> u = task.control(torch.tensor([[1, 0], [0, 1], [0, 1]]), torch.zeros(3, 1))
        >>> task.step(s, u, phi)[:, 1]  # x_dot after one push
        tensor([-0.1951,  0.1951,  0.1951])
    """

    name = "cartpole"
    gym_id = "CartPole-v1"
    state_names = ("x", "x_dot", "theta", "theta_dot")
    observation_dim = 4
    physics_parameters = ("masscart", "masspole", "pole_length", "gravity")
    positive_parameters = physics_parameters
    observation_noise = ("noise_x", "noise_x_dot", "noise_theta", "noise_theta_dot")
    control_noise = "noise_force"
    state_low = (-_X_LIMIT, -3.0, -_THETA_LIMIT, -3.5)
    state_high = (_X_LIMIT, 3.0, _THETA_LIMIT, 3.5)
    initial_box = (-0.05, 0.05)  # gymnasium's reset
    observation_scale = state_high
    threshold = 1.0
    reward_scale = 1.0
    discrete = True
    tau = 0.02
    reward_maps = (("masscart", "masspole"), ("pole_length", "gravity"))
    units = {"masscart": "kg", "masspole": "kg", "pole_length": "m", "gravity": "m/s²"}
    lqr_state_costs = (1.0, 1.0, 10.0, 1.0)
    gym_env_class = CartPoleEnv

    def __init__(self, force_mag: float = 10.0) -> None:
        if not force_mag > 0:
            raise ValueError(f"force_mag must be > 0, got {force_mag}")
        self.force_mag = float(force_mag)
        self.control_low = (-self.force_mag,)
        self.control_high = (self.force_mag,)

    def default_uncertainty(self) -> Uncertainty:
        """The paper's Φ for CartPole.

        - ``masscart`` ~ N(1.0, 0.333²) kg, ``masspole`` ~ N(0.1, 0.0333²) kg and
          ``pole_length`` ~ N(1.0, 0.333²) m (the full pole; gymnasium's ``length`` is half of
          it), each truncated to [0.1, 1.9] × its mean (≈ ±2.7σ, symmetric so the mean stays
          nominal; a pole or cart of zero mass is not physical);
        - ``gravity`` ~ N(9.8, 0.03²) m/s² truncated to 9.8 ± 0.15 (±5σ);
        - control noise ``noise_force`` ~ N(0, 0.1²) N on the applied force;
        - observation noise N(0, 0.01²) on each state coordinate.
        """
        physical = [("masscart", 1.0), ("masspole", 0.1), ("pole_length", 1.0)]
        params = [
            Parameter(n, TruncatedNormal(m, 0.333 * m, 0.1 * m, 1.9 * m), "physical")
            for n, m in physical
        ]
        params.append(Parameter("gravity", TruncatedNormal(9.8, 0.03, 9.65, 9.95), "environmental"))
        params.append(Parameter("noise_force", noise(0.1), "control"))
        params += [Parameter(n, noise(0.01), "observation") for n in self.observation_noise]
        return Uncertainty(params)

    def action_spec(self, shape: Sequence[int] = ()) -> TensorSpec:
        return OneHot(2, shape=(*shape, 2), dtype=torch.int64)

    def control(self, action: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        self.check_action(action)
        # ±force_mag exactly (right * 2F - F, in place), then the noise, which may broadcast
        right = (action[..., 1:] > action[..., :1]).to(noise.dtype)
        return self.add_noise(right.mul_(2 * self.force_mag).sub_(self.force_mag), noise)

    def step(self, state: torch.Tensor, control: torch.Tensor, params: Params) -> torch.Tensor:
        self.check_state(state)
        self.check_control(control)
        # gymnasium classic_control/cartpole.py (Barto, Sutton & Anderson 1983), Euler integration
        x, x_dot, theta, theta_dot = state.unbind(-1)
        dt = state.dtype
        masscart = params["masscart"].to(dt)
        masspole = params["masspole"].to(dt)
        length = params["pole_length"].to(dt) / 2
        gravity = params["gravity"].to(dt)
        force = control[..., 0].to(dt)
        total_mass = masspole + masscart
        polemass_length = masspole * length
        costheta, sintheta = torch.cos(theta), torch.sin(theta)
        temp = (force + polemass_length * theta_dot**2 * sintheta) / total_mass
        thetaacc = (gravity * sintheta - costheta * temp) / (
            length * (4.0 / 3.0 - masspole * costheta**2 / total_mass)
        )
        xacc = temp - polemass_length * thetaacc * costheta / total_mass
        return stack_columns(
            x + self.tau * x_dot,
            x_dot + self.tau * xacc,
            theta + self.tau * theta_dot,
            theta_dot + self.tau * thetaacc,
        )

    def terminated(self, state: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        x, x_dot, theta, theta_dot = state.unbind(-1)
        # "not inside", so that a NaN is a failure too; the velocities' sum is NaN or inf
        # exactly when one of them is not finite, and cheaper than isfinite().all(-1)
        inside = (x.abs() <= _X_LIMIT) & (theta.abs() <= _THETA_LIMIT)
        return (~(inside & (x_dot + theta_dot).isfinite())).unsqueeze(-1)

    def outcome(
        self, state: torch.Tensor, control: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        self.check_state(state)
        self.check_control(control)
        terminated = self.terminated(state)  # the reward is survival
        return (~terminated).to(state.dtype), terminated

    def observe_clean(self, state: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        return state

    # -- evaluation, controllers and the gymnasium bridge ----------------------------------

    def success_return(self, horizon: int) -> float:
        return _SUCCESS_RETURN * horizon / 200

    def success(self, states: torch.Tensor, rewards: torch.Tensor) -> torch.Tensor:
        return rewards.sum(-1) >= self.success_return(rewards.shape[-1])

    def map_passes(
        self, returns: torch.Tensor, succeeded: torch.Tensor, horizon: int
    ) -> torch.Tensor:
        return returns.mean(-1) >= self.success_return(horizon)

    def estimate_state(self, observation: torch.Tensor) -> torch.Tensor:
        return observation

    def action_for(self, control: torch.Tensor) -> torch.Tensor:
        # two actions: push towards the sign of the desired force
        right = (control > 0).long()
        return torch.cat((1 - right, right), -1)

    def apply_gym_physics(self, env: CartPoleEnv, params: Mapping[str, float]) -> None:
        env.tau = self.tau
        env.kinematics_integrator = "euler"
        env.masscart = params["masscart"]
        env.masspole = params["masspole"]
        env.length = params["pole_length"] / 2  # gymnasium's length is half the pole's
        env.gravity = params["gravity"]
        # gymnasium computes these once, in __init__
        env.total_mass = env.masspole + env.masscart
        env.polemass_length = env.masspole * env.length

    def gym_action(self, env: CartPoleEnv, control: float) -> int:
        # gymnasium pushes with ±force_mag: a noisy force u is a push of magnitude |u|
        env.force_mag = abs(control)
        return int(control > 0)

    def gym_action_space(self) -> gym.Space:
        return gym.spaces.Discrete(2)

    def action_from_gym(self, action: Any) -> torch.Tensor:
        if np.ndim(action) != 0 or action not in (0, 1):
            raise ValueError(f"action of cartpole must be 0 (left) or 1 (right), got {action!r}")
        return torch.nn.functional.one_hot(torch.tensor(int(action)), 2)
