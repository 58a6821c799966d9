"""gymnasium's MuJoCo pendulums as PRO-RL tasks: ``InvertedPendulum-v5`` and
``InvertedDoublePendulum-v5``, declared on :class:`~torchrl_prorl.tasks.mujoco.MujocoTask`."""
from __future__ import annotations

from collections.abc import Sequence

import torch

# first: without the [mujoco] extra its ImportError names the extra (gymnasium's MuJoCo envs
# would raise their own error, naming gymnasium[mujoco])
from torchrl_prorl.tasks.mujoco import ModelParameter, MujocoTask  # isort: skip
from gymnasium.envs.mujoco.inverted_double_pendulum_v5 import InvertedDoublePendulumEnv
from gymnasium.envs.mujoco.inverted_pendulum_v5 import InvertedPendulumEnv

from torchrl_prorl.tasks.base import stack_columns
from torchrl_prorl.uncertainty import (
    Fixed,
    Parameter,
    TruncatedNormal,
    Uncertainty,
    Uniform,
    check_float_dtype,
    noise,
)

__all__ = ["InvertedDoublePendulum", "InvertedPendulum"]


class InvertedPendulum(MujocoTask):
    """gymnasium's ``InvertedPendulum-v5`` (a cart on a rail balancing a pole, force in [-3, 3])
    under RRLS's uncertainty set.

    State ``(slider, hinge, slider_vel, hinge_vel)``: qpos and qvel, which is also gymnasium's
    observation. The reward is gymnasium's, 1 while the state reached survives and 0 when it
    terminates (``|hinge| > 0.2`` rad or a non-finite state); the threshold is 1, so a step's
    reliability is the probability that the next state survives, as for CartPole. p0 is
    gymnasium's: qpos and qvel each U(-0.01, 0.01).

    Φ is RRLS's 2-D set (Zouitine et al. 2024) under its names: ``polemass`` U(1, 31) kg and
    ``cartmass`` U(1, 11) kg, each the ``body_mass`` of the model's ``pole`` and ``cart``
    bodies with their inertia left as compiled (RRLS writes the mass alone). The model's own
    masses are the nominal values (pole 5.019, cart 10.472 kg). RRLS adds no noise; the control
    noise ``noise_force`` and the exact observation keep that (replace ``noise_force`` in Φ to
    add some).

    An episode succeeds as gymnasium defines it: no termination in 1,000 steps (the horizon); a
    reward-map cell passes when all its episodes do.

    The LHS box was measured (``benchmarks/mujoco_surrogate_accuracy.py``) on the states of an
    exploring controller, the nominal LQR with N(0, 1) added to its force, whose 99.9%
    envelope under Φ is ``|slider| <= 0.82``, ``|hinge| <= 0.198``, ``|slider_vel| <= 2.85``,
    ``|hinge_vel| <= 6.7``; an oracle LQR that holds every episode stays within 0.05 of
    upright in each. The box is the rail ``|slider| <= 1`` m, ``|hinge| <= 0.2`` rad (the
    termination), ``|slider_vel| <= 3`` m/s and ``|hinge_vel| <= 7`` rad/s. The rail stays in:
    a surrogate fitted short of it (``|slider| <= 0.9``, where it errs 3 times less) never
    sees the cart stop and the pole fall, and PPO on it learned to drift into the rail.
    :attr:`lqr_state_costs` ``(1, 10, 1, 1)``.

    Keyword Args:
        nthread, max_rows: those of :class:`~torchrl_prorl.tasks.mujoco.MujocoTask`.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks.mujoco_pendulums import InvertedPendulum
        >>> task = InvertedPendulum()
        >>> task.nominal_value("polemass"), task.nominal_value("cartmass")  # doctest: +ELLIPSIS
        (5.01..., 10.47...)
        >>> phi = task.default_uncertainty().nominal((2,))
        >>> s = torch.zeros(2, 4, dtype=torch.float64)
        >>> nxt = task.step(s, torch.tensor([[3.0], [-3.0]], dtype=torch.float64), phi)
        >>> bool(nxt[0, 2] > 0 > nxt[1, 2]), task.reward(nxt, None).squeeze(-1).tolist()
        (True, [1.0, 1.0])
    """

    name = "inverted_pendulum"
    gym_id = "InvertedPendulum-v5"
    gym_env_class = InvertedPendulumEnv
    frame_skip = 2
    model_parameters = (
        ModelParameter("polemass", "body_mass", ("pole",), scale_inertia=False),
        ModelParameter("cartmass", "body_mass", ("cart",), scale_inertia=False),
    )
    state_names = ("slider", "hinge", "slider_vel", "hinge_vel")
    observation_dim = 4
    observation_noise = (None, None, None, None)
    control_noise = "noise_force"
    state_low = (-1.0, -0.2, -3.0, -7.0)
    state_high = (1.0, 0.2, 3.0, 7.0)
    observation_scale = (1.0, 0.2, 3.0, 7.0)
    threshold = 1.0
    reward_scale = 1.0
    horizon = 1000
    reward_maps = (("polemass", "cartmass"),)
    units = {"polemass": "kg", "cartmass": "kg"}
    positive_parameters = ("polemass", "cartmass")
    lqr_state_costs = (1.0, 10.0, 1.0, 1.0)

    def default_uncertainty(self) -> Uncertainty:
        """RRLS's InvertedPendulum set: ``polemass`` U(1, 31), ``cartmass`` U(1, 11); no noise."""
        return Uncertainty(
            [
                Parameter("polemass", Uniform(1.0, 31.0), "physical"),
                Parameter("cartmass", Uniform(1.0, 11.0), "physical"),
                Parameter("noise_force", Fixed(0.0), "control"),
            ]
        )

    def terminated_clean(self, state: torch.Tensor) -> torch.Tensor:
        return state[..., 1:2].abs() > 0.2

    def reward(self, state: torch.Tensor, control: torch.Tensor | None) -> torch.Tensor:
        return (~self.terminated(state)).to(state.dtype)

    def observe_clean(self, state: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        return state

    def initial_of_unit(self, u: torch.Tensor) -> torch.Tensor:
        return (u * 2 - 1) * 0.01  # gymnasium's uniform(-0.01, 0.01), in its own arithmetic

    def estimate_state(self, observation: torch.Tensor) -> torch.Tensor:
        return observation

    def success_return(self, horizon: int) -> float:
        return float(horizon)


class InvertedDoublePendulum(MujocoTask):
    """gymnasium's ``InvertedDoublePendulum-v5`` (a cart balancing two poles in a chain, control
    in [-1, 1] on a gear of 500) under a Φ in the paper's style.

    State ``(slider, hinge, hinge2, slider_vel, hinge_vel, hinge2_vel, tip_x, tip_y,
    slider_constraint)``: qpos, qvel, and the three MjData values gymnasium reads after
    ``mj_step`` (the tip site's x and height, ``site_xpos[0]``, and the slider's constraint
    force ``qfrc_constraint[0]``), which describe the state before the last substep and so are
    kept, not recomputed from qpos; they do not enter the next step. The observation is
    gymnasium's ``(slider, sin hinge, sin hinge2, cos hinge, cos hinge2, clip(qvel, ±10),
    clip(slider_constraint, ±10))``; the reward gymnasium's ``10·alive − 0.01 tip_x² −
    (tip_y − 2)² − 0.001 hinge_vel² − 0.005 hinge2_vel²``, of the state reached;
    termination
    ``tip_y <= 1`` (or a non-finite state). p0 is gymnasium's: qpos U(-0.1, 0.1), qvel
    N(0, 0.1²).

    The threshold is 0: a state that survives earns at least 8.99 minus its velocity penalty
    (``|tip_x| <= 1.6`` and ``tip_y <= 1.2``), which reaches 9 only beyond 42 rad/s on the
    upper pole, and a terminated one at most −1, so ``Pr(r >= 0)`` is the probability that
    the next state survives. An episode succeeds as gymnasium defines it: no termination in
    1,000 steps (the horizon).

    Φ, in the paper's style (std a third of the mean, truncated to [0.1, 1.9] × mean): the two
    poles' masses ``pole_mass`` and ``pole2_mass`` around the model's 4.199 kg each (inertia
    scaled with the mass: a denser pole of the same shape), the hinges' damping
    ``hinge_damping`` around the model's 0.05 N·m·s/rad, and gravity ``gravity`` N(9.81, 0.03²)
    truncated to ±5σ; control noise N(0, 0.01²) on the [-1, 1] control (the paper's 1% of the
    range) and observation noise N(0, 0.01²) on qpos, N(0, 0.1²) on qvel.

    The LHS box: the rail ``|slider| <= 1``, ``|hinge| <= 0.6``, ``|hinge2| <= 0.9`` rad
    (``tip_y > 1`` needs smaller angles), ``|slider_vel| <= 3``, ``|hinge_vel| <= 6``,
    ``|hinge2_vel| <= 10``, and the kept values over their ranges. Measured
    (``benchmarks/mujoco_surrogate_accuracy.py --task inverted_double_pendulum
    --explore-std 0.3``): an oracle LQR (:attr:`lqr_state_costs`) holds every episode of Φ
    within 0.48, 0.13, 0.06, 0.78, 0.74, 0.46 (99.9%), inside the box with room in every
    coordinate; the nominal LQR with N(0, 0.3²) on its control, which falls, reaches the rail,
    0.74 and 1.0 rad and 7.7, 11, 11 in velocity. Widening the velocities to that envelope
    (±6, ±9, ±12) cut the surrogate's error on the falling states by up to 1.9× but raised it
    2 to 4 times near upright, so the box keeps them.

    Keyword Args:
        nthread, max_rows: those of :class:`~torchrl_prorl.tasks.mujoco.MujocoTask`.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks.mujoco_pendulums import InvertedDoublePendulum
        >>> task = InvertedDoublePendulum()
        >>> s = task.initial_state((3,), generator=torch.Generator().manual_seed(0))
        >>> s.shape, task.observe(s).shape, task.terminated(s).any().item()
        (torch.Size([3, 9]), torch.Size([3, 9]), False)
    """

    name = "inverted_double_pendulum"
    gym_id = "InvertedDoublePendulum-v5"
    gym_env_class = InvertedDoublePendulumEnv
    frame_skip = 5
    model_parameters = (
        ModelParameter("pole_mass", "body_mass", ("pole",)),
        ModelParameter("pole2_mass", "body_mass", ("pole2",)),
        ModelParameter("hinge_damping", "dof_damping", ("hinge", "hinge2")),
        ModelParameter("gravity", "gravity"),
    )
    data_fields = (
        ("tip_x", "site_xpos", (0, 0)),
        ("tip_y", "site_xpos", (0, 2)),
        ("slider_constraint", "qfrc_constraint", (0,)),
    )
    state_names = ("slider", "hinge", "hinge2", "slider_vel", "hinge_vel", "hinge2_vel",
                   "tip_x", "tip_y", "slider_constraint")
    observation_dim = 9
    observation_noise = ("noise_slider", "noise_hinge", "noise_hinge2", "noise_slider_vel",
                         "noise_hinge_vel", "noise_hinge2_vel", None, None, None)
    control_noise = "noise_control"
    state_low = (-1.0, -0.6, -0.9, -3.0, -6.0, -10.0, -1.6, 1.0, -10.0)
    state_high = (1.0, 0.6, 0.9, 3.0, 6.0, 10.0, 1.6, 1.2, 10.0)
    observation_scale = (1.0, 1.0, 1.0, 1.0, 1.0, 3.0, 6.0, 10.0, 10.0)
    threshold = 0.0
    reward_scale = 10.0
    horizon = 1000
    reward_maps = (("pole_mass", "pole2_mass"), ("hinge_damping", "gravity"))
    units = {"pole_mass": "kg", "pole2_mass": "kg", "hinge_damping": "N·m·s/rad",
             "gravity": "m/s²"}
    positive_parameters = ("pole_mass", "pole2_mass", "gravity")
    lqr_state_costs = (1.0, 10.0, 10.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0)  # the kept values: none

    def default_uncertainty(self) -> Uncertainty:
        """The poles' masses, hinge damping and gravity, with sensor and actuator noise."""
        def third(mean: float) -> TruncatedNormal:
            return TruncatedNormal(mean, mean / 3, 0.1 * mean, 1.9 * mean)

        mass = self.nominal_value("pole_mass")
        damping = self.nominal_value("hinge_damping")
        return Uncertainty(
            [
                Parameter("pole_mass", third(mass), "physical"),
                Parameter("pole2_mass", third(mass), "physical"),
                Parameter("hinge_damping", third(damping), "physical"),
                Parameter("gravity", TruncatedNormal(9.81, 0.03, 9.66, 9.96), "environmental"),
                Parameter("noise_control", noise(0.01), "control"),
                *(Parameter(f"noise_{n}", noise(0.01), "observation")
                  for n in ("slider", "hinge", "hinge2")),
                *(Parameter(f"noise_{n}", noise(0.1), "observation")
                  for n in ("slider_vel", "hinge_vel", "hinge2_vel")),
            ]
        )

    def terminated_clean(self, state: torch.Tensor) -> torch.Tensor:
        return state[..., 7:8] <= 1

    def reward(self, state: torch.Tensor, control: torch.Tensor | None) -> torch.Tensor:
        alive = (~self.terminated(state)).to(state.dtype)
        tip_x, tip_y = state[..., 6:7], state[..., 7:8]
        v1, v2 = state[..., 4:5], state[..., 5:6]
        return 10 * alive - (0.01 * tip_x**2 + (tip_y - 2) ** 2) - (1e-3 * v1**2 + 5e-3 * v2**2)

    def observe_clean(self, state: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        x, a1, a2, v0, v1, v2, _, _, f = state.unbind(-1)
        return stack_columns(x, a1.sin(), a2.sin(), a1.cos(), a2.cos(), v0.clamp(-10, 10),
                             v1.clamp(-10, 10), v2.clamp(-10, 10), f.clamp(-10, 10))

    def initial_state(
        self,
        shape: Sequence[int],
        generator: torch.Generator | None = None,
        dtype: torch.dtype = torch.float32,
        device=None,
    ) -> torch.Tensor:
        check_float_dtype(dtype)
        qpos = (torch.rand(*shape, 3, generator=generator, dtype=torch.float64) * 2 - 1) * 0.1
        qvel = torch.randn(*shape, 3, generator=generator, dtype=torch.float64) * 0.1
        # what gymnasium's reset observes after mj_forward: the tip and the constraint force
        # (zero: the slider's limit at ±1 is inactive within p0's |slider| <= 0.1)
        a1, a12 = qpos[..., 1], qpos[..., 1] + qpos[..., 2]
        tip_x = qpos[..., 0] + 0.6 * (a1.sin() + a12.sin())
        tip_y = 0.6 * (a1.cos() + a12.cos())
        kept = torch.stack([tip_x, tip_y, torch.zeros_like(tip_x)], -1)
        state = torch.cat([qpos, qvel, kept], -1)
        return state.to(dtype=dtype, device=device)
