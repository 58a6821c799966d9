"""Acrobot swing-up under uncertain links, gymnasium's ``Acrobot-v1`` physics in batched torch."""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium.envs.classic_control import AcrobotEnv
from torchrl.data import OneHot, TensorSpec

from torchrl_prorl.tasks.base import Params, Task, angle_normalize, stack_columns
from torchrl_prorl.uncertainty import (
    Parameter,
    TruncatedNormal,
    Uncertainty,
    noise,
)

__all__ = ["Acrobot"]

_TORQUES = (-1.0, 0.0, 1.0)  # gymnasium's AVAIL_TORQUE
_MAX_VEL_1 = 4 * math.pi
_MAX_VEL_2 = 9 * math.pi
_MOI = 1.0  # gymnasium's LINK_MOI, of both links
_GRAVITY = 9.8  # fixed in gymnasium's dynamics


class Acrobot(Task):
    """The acrobot: two links hanging from a pivot, a torque on the joint between them only
    (discrete, three actions: torque -1, 0, +1).

    State ``(theta1, theta2, theta1_dot, theta2_dot)``, both angles wrapped to [-π, π)
    (``theta1 = 0`` hangs straight down, ``theta2`` is relative to the first link); the
    observation is ``(cos theta1, sin theta1, cos theta2, sin theta2, theta1_dot, theta2_dot)``
    of the noisy measured state, gymnasium's. The goal is to swing the tip above the bar:
    ``-cos(theta1) - cos(theta1 + theta2) > 1``, which ends the episode. The reward, of the
    state reached, is 0 at the goal and -1 elsewhere (gymnasium's, and -1 for a non-finite
    state, which is a failure); the threshold is 0, so a step's reliability is the probability
    of reaching the goal on that step. An episode succeeds when it reaches the goal within the
    horizon (gymnasium's 500 steps). p0 draws every coordinate from U(-0.1, 0.1); the LHS box
    is the whole state space (velocities within gymnasium's bounds, ±4π and ±9π rad/s).

    The dynamics are gymnasium's "book" equations (Sutton & Barto 2018), integrated by one
    fourth-order Runge-Kutta step of 0.2 s, with each link's centre of mass at half its length
    and both moments of inertia 1, as gymnasium has them.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks import Acrobot
        >>> task = Acrobot()
        >>> phi = task.default_uncertainty().nominal((3,))
        >>> push = task.control(torch.eye(3, dtype=torch.int64), torch.zeros(3, 1))
        >>> push.squeeze(-1).tolist()
        [-1.0, 0.0, 1.0]
        >>> task.step(torch.zeros(3, 4), push, phi)[[0, 2], 3]  # the joint's velocity after a push
        tensor([-0.3345,  0.3345])
    """

    name = "acrobot"
    gym_id = "Acrobot-v1"
    state_names = ("theta1", "theta2", "theta1_dot", "theta2_dot")
    angle_dims = (0, 1)
    observation_dim = 6
    physics_parameters = ("mass_1", "mass_2", "length_1", "length_2")
    positive_parameters = physics_parameters
    observation_noise = ("noise_theta1", "noise_theta2", "noise_theta1_dot", "noise_theta2_dot")
    control_noise = "noise_torque"
    state_low = (-math.pi, -math.pi, -_MAX_VEL_1, -_MAX_VEL_2)
    state_high = (math.pi, math.pi, _MAX_VEL_1, _MAX_VEL_2)
    initial_box = (-0.1, 0.1)  # gymnasium's reset
    control_low = (-1.0,)
    control_high = (1.0,)
    observation_scale = (1.0, 1.0, 1.0, 1.0, _MAX_VEL_1, _MAX_VEL_2)
    threshold = 0.0
    reward_scale = 1.0
    horizon = 500
    discrete = True
    dt = 0.2
    reward_maps = (("mass_1", "mass_2"), ("length_1", "length_2"))
    units = {"mass_1": "kg", "mass_2": "kg", "length_1": "m", "length_2": "m"}
    gym_env_class = AcrobotEnv

    def default_uncertainty(self) -> Uncertainty:
        """Φ for Acrobot, in the paper's style for physical parameters.

        - ``mass_1``, ``mass_2`` ~ N(1, 0.333²) kg and ``length_1``, ``length_2`` ~
          N(1, 0.333²) m, each truncated to [0.1, 1.9] (gravity is fixed in gymnasium's
          dynamics, so Φ has no environmental parameter);
        - control noise ``noise_torque`` ~ N(0, 0.1²) on the joint torque;
        - observation noise N(0, 0.01²) on each angle and N(0, 0.1²) on each velocity.
        """
        params = [
            Parameter(n, TruncatedNormal(1.0, 0.333, 0.1, 1.9), "physical")
            for n in self.physics_parameters
        ]
        params.append(Parameter(self.control_noise, noise(0.1), "control"))
        stds = (0.01, 0.01, 0.1, 0.1)
        params += [
            Parameter(n, noise(s), "observation") for n, s in zip(self.observation_noise, stds)
        ]
        return Uncertainty(params)

    def action_spec(self, shape: Sequence[int] = ()) -> TensorSpec:
        return OneHot(3, shape=(*shape, 3), dtype=torch.int64)

    def control(self, action: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        self.check_action(action)
        torques = torch.tensor(_TORQUES, dtype=noise.dtype, device=noise.device)
        return self.add_noise((action.to(noise.dtype) * torques).sum(-1, keepdim=True), noise)

    def _derivatives(
        self, s: torch.Tensor, torque: torch.Tensor, params: Params
    ) -> torch.Tensor:
        # gymnasium classic_control/acrobot.py, AcrobotEnv._dsdt ("book" dynamics)
        dt = s.dtype
        m1, m2 = params["mass_1"].to(dt), params["mass_2"].to(dt)
        l1 = params["length_1"].to(dt)
        lc1, lc2 = l1 / 2, params["length_2"].to(dt) / 2
        I1 = I2 = _MOI
        g = _GRAVITY
        theta1, theta2, dtheta1, dtheta2 = s.unbind(-1)
        d1 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * torch.cos(theta2)) + I1 + I2
        d2 = m2 * (lc2**2 + l1 * lc2 * torch.cos(theta2)) + I2
        phi2 = m2 * lc2 * g * torch.cos(theta1 + theta2 - math.pi / 2.0)
        phi1 = (
            -m2 * l1 * lc2 * dtheta2**2 * torch.sin(theta2)
            - 2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * torch.sin(theta2)
            + (m1 * lc1 + m2 * l1) * g * torch.cos(theta1 - math.pi / 2)
            + phi2
        )
        ddtheta2 = (
            torque + d2 / d1 * phi1 - m2 * l1 * lc2 * dtheta1**2 * torch.sin(theta2) - phi2
        ) / (m2 * lc2**2 + I2 - d2**2 / d1)
        ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
        return stack_columns(dtheta1, dtheta2, ddtheta1, ddtheta2)

    def step(self, state: torch.Tensor, control: torch.Tensor, params: Params) -> torch.Tensor:
        self.check_state(state)
        self.check_control(control)
        torque = control[..., 0].to(state.dtype)
        # one fourth-order Runge-Kutta step over [0, dt], the torque held (gymnasium's rk4)
        dt, dt2 = self.dt, self.dt / 2.0
        k1 = self._derivatives(state, torque, params)
        k2 = self._derivatives(state + dt2 * k1, torque, params)
        k3 = self._derivatives(state + dt2 * k2, torque, params)
        k4 = self._derivatives(state + dt * k3, torque, params)
        ns = state + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        theta1, theta2, dtheta1, dtheta2 = ns.unbind(-1)
        return stack_columns(
            angle_normalize(theta1),
            angle_normalize(theta2),
            dtheta1.clamp(-_MAX_VEL_1, _MAX_VEL_1),
            dtheta2.clamp(-_MAX_VEL_2, _MAX_VEL_2),
        )

    def _at_goal(self, state: torch.Tensor) -> torch.Tensor:
        theta1, theta2 = state[..., 0], state[..., 1]
        return -torch.cos(theta1) - torch.cos(theta2 + theta1) > 1.0

    @staticmethod
    def _terminated(state: torch.Tensor, at_goal: torch.Tensor) -> torch.Tensor:
        # the velocities' sum is NaN or inf exactly when one of them is not finite
        return (at_goal | ~state.sum(-1).isfinite()).unsqueeze(-1)

    def terminated(self, state: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        return self._terminated(state, self._at_goal(state))

    def outcome(
        self, state: torch.Tensor, control: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        self.check_state(state)
        self.check_control(control)
        at_goal = self._at_goal(state)  # the reward and the termination both read it
        return at_goal.to(state.dtype).unsqueeze(-1) - 1, self._terminated(state, at_goal)

    def observe_clean(self, state: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        theta1, theta2, dtheta1, dtheta2 = state.unbind(-1)
        return stack_columns(
            torch.cos(theta1),
            torch.sin(theta1),
            torch.cos(theta2),
            torch.sin(theta2),
            dtheta1,
            dtheta2,
        )

    # -- evaluation, controllers and the gymnasium bridge ----------------------------------

    def success(self, states: torch.Tensor, rewards: torch.Tensor) -> torch.Tensor:
        # an episode ends at the goal, and its last state repeats after the end
        return self._at_goal(states).any(-1)

    def estimate_state(self, observation: torch.Tensor) -> torch.Tensor:
        cos1, sin1, cos2, sin2, dtheta1, dtheta2 = observation.unbind(-1)
        return torch.stack(
            (torch.atan2(sin1, cos1), torch.atan2(sin2, cos2), dtheta1, dtheta2), -1
        )

    def action_for(self, control: torch.Tensor) -> torch.Tensor:
        # the available torque nearest the desired one
        index = control[..., 0].clamp(-1, 1).round().long() + 1
        return torch.nn.functional.one_hot(index, 3)

    def apply_gym_physics(self, env: AcrobotEnv, params: Mapping[str, float]) -> None:
        env.dt = self.dt
        env.book_or_nips = "book"
        env.torque_noise_max = 0.0  # the control noise is Φ's
        env.LINK_MASS_1, env.LINK_MASS_2 = params["mass_1"], params["mass_2"]
        env.LINK_LENGTH_1, env.LINK_LENGTH_2 = params["length_1"], params["length_2"]
        env.LINK_COM_POS_1 = params["length_1"] / 2
        env.LINK_COM_POS_2 = params["length_2"] / 2
        env.LINK_MOI = _MOI

    def gym_action(self, env: AcrobotEnv, control: float) -> int:
        # gymnasium applies AVAIL_TORQUE[action]: the noisy torque becomes its one choice
        env.AVAIL_TORQUE = [control]
        return 0

    def gym_action_space(self) -> gym.Space:
        return gym.spaces.Discrete(3)

    def action_from_gym(self, action: Any) -> torch.Tensor:
        if np.ndim(action) != 0 or action not in (0, 1, 2):
            raise ValueError(
                f"action of acrobot must be 0, 1 or 2 (torque -1, 0, +1), got {action!r}"
            )
        return torch.nn.functional.one_hot(torch.tensor(int(action)), 3)
