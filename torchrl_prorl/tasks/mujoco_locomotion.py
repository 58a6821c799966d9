"""gymnasium's planar MuJoCo locomotion as PRO-RL tasks: ``Hopper-v5``, ``HalfCheetah-v5`` and
``Walker2d-v5`` under RRLS's uncertainty sets, declared on
:class:`~torchrl_prorl.tasks.mujoco.MujocoTask`.

What the three share (:class:`Locomotion`), with the figures of ``python
benchmarks/mujoco_contacts.py --task <name>`` (measured on a 2-core CPU):

**The state** is ``(qpos[1:], qvel, x_velocity)``. The root's x position is left out: the floor
is an infinite plane, so the physics are invariant to it (each step starts it at 0), gymnasium's
observation leaves it out, and the reward reads the step's displacement instead, kept as
``x_velocity = (x_after - x_before) / dt``, gymnasium's forward velocity of the step just taken
(0 at p0; gymnasium reports it in the step's info, where the bridge reads it). It does not
enter the next step: it is a value of the transition, not of MuJoCo's state. The observation
is gymnasium's ``(qpos[1:], qvel)`` (Hopper and Walker2d clip qvel to ±10); the reward is
gymnasium's ``forward_reward_weight · x_velocity + healthy_reward · healthy − ctrl_cost_weight ·
Σ u²`` of the state reached and the applied control ``u`` before MuJoCo clamps it to the
ctrlrange; termination is gymnasium's ``not healthy``. p0 is gymnasium's reset: ``qpos0 +
U(−s, s)`` and qvel ``U(−s, s)`` (HalfCheetah: ``s · N(0, 1)``), ``s`` its
``reset_noise_scale``.

**Φ** is RRLS's 3-D set (Zouitine et al. 2024) under its names: ``worldfriction``,
``torsomass`` and a thigh's mass, each uniform. The masses are the ``body_mass`` of one body,
its inertia left as compiled, as RRLS writes them (``mj_setConst`` then recomputes the derived
constants, which RRLS does not): a mass acts through gravity and the joints' torques, and a
0.1 kg torso keeps the rotational inertia of the model's 3.67 kg one. RRLS has no noise:
``noise_control`` is Fixed(0) (replace it in Φ to add some; it is drawn independently for
each actuator) and the observation is exact.

**World friction** sets the sliding friction of EVERY geom of the model, so that every
contact's friction equals the parameter (MuJoCo takes the element-wise maximum of the two
geoms'). RRLS does that for HalfCheetah; for Hopper and Walker2d it writes the floor's alone,
and their feet have 2.0 and 1.9, so below those values its parameter acts on no foot contact.
Measured from 300 contact states of random-action episodes, one step each at 30 frictions over
Φ's interval, the median (over the states) of the largest spread of the next qvel over the
frictions: with the floor alone it is exactly 0 over 0.1 to 1.9 on Hopper and Walker2d (two
thirds and half of RRLS's interval is one environment), with every geom 0.22 (Hopper) and 0.78
(Walker2d); over the whole interval 0.41 and 2.3 against 0.16 and 1.2 for the floor alone.
HalfCheetah's geoms all have 0.4: 1.6 against 1.0 below 1.9, 2.5 against 2.2 over its interval.

**Warm start**: :class:`~torchrl_prorl.tasks.mujoco.BatchPhysics` starts each step with the
solver's warm start at zero (and the state at x = 0), where gymnasium carries the warm start
over (and its x). Measured on gymnasium's own env stepped normally, episodes of 200
random-action steps each under its own φ (falls included), against the task's step from
gymnasium's state: over 40,000 Hopper steps the largest difference of the next qpos and qvel
is 4e-13 (99.9%: 2e-14, median 4e-16); over 10,000 steps, 2.7e-12 on HalfCheetah and 2.5e-12
on Walker2d (medians 3e-15 and 7e-15). That is float precision, as MuJoCo's Newton solver
converges from either start; rare steps, where the solver stops at its tolerance, differ
more (one Hopper step in 2,000 of another sample, by 1.4e-7). The parity test starts
gymnasium from the task's state (``mj_resetData``), so it compares like with like.

**Reliability and success.** The per-step threshold is the reward of a healthy step at the
success speed ``v*``: ``threshold = healthy_reward + forward_reward_weight · v*`` (Hopper and
Walker2d: 1 + 1 = 2; HalfCheetah: 2), so ``Pr(r_t >= threshold)`` is the probability that the
step stays healthy and moves forward at ``v*`` net of its control cost. An episode succeeds
when it is healthy for the whole horizon (1,000 steps: no termination) and its mean forward
velocity (the mean of ``x_velocity``: the distance covered over the time) is at least ``v*``;
an episode whose every step meets the threshold succeeds. ``v*`` is 1 m/s for Hopper and
Walker2d, 2 m/s for HalfCheetah: above what standing still (Hopper's and Walker2d's healthy
reward alone: a return of 1,000 at speed 0) or random actions (mean speeds −0.1, −1.0 and
−0.1 m/s) make, below rl-baselines3-zoo's 1M-step PPO (Hopper-v3 2,410, Walker2d-v3 3,479,
HalfCheetah-v3 5,819: about 1.4, 2.5 and 5.8 m/s). A step that terminates misses the threshold
(:attr:`~torchrl_prorl.tasks.base.Task.termination_misses`): gymnasium's reward keeps the
forward velocity of an unhealthy step, so a fast fall would meet it (Hopper: 23 of 2,048
random-action falls, Walker2d none); the reported returns stay gymnasium's. Random actions
meet it at only 7% (Hopper), 0.3% (Walker2d) and 1% (HalfCheetah) of their steps, so the
recipes add the task reward (``reliability.shaping``) as they do for Pendulum. Returns are
reported as the field reports them: the grid protocol's mean return per point, worst and average
(:func:`~torchrl_prorl.evaluation.grid_protocol`).

**The LHS box** of each task: the healthy ranges of the root's height and angle where gymnasium
has them, each joint's range, and the envelope (0.1% and 99.9% quantiles, rounded outward;
velocities symmetric at the larger side) of the states 256 random-action episodes from p0,
each under its own φ, visit before they end, which the ranges are widened to where MuJoCo's
soft joint limits let the joints past them. It is a first box, not a measured fit: random
actions fall within about 20 steps (Hopper, Walker2d), and a walking policy reaches other
states (faster, taller strides).
"""
from __future__ import annotations

from collections.abc import Sequence

import torch

# first: without the [mujoco] extra its ImportError names the extra (gymnasium's MuJoCo envs
# would raise their own error, naming gymnasium[mujoco])
from torchrl_prorl.tasks.mujoco import ModelParameter, MujocoTask  # isort: skip
from gymnasium.envs.mujoco.half_cheetah_v5 import HalfCheetahEnv
from gymnasium.envs.mujoco.hopper_v5 import HopperEnv
from gymnasium.envs.mujoco.walker2d_v5 import Walker2dEnv

from torchrl_prorl.uncertainty import Fixed, Parameter, Uncertainty, Uniform, check_float_dtype

__all__ = ["HalfCheetah", "Hopper", "Locomotion", "Walker2d"]


class Locomotion(MujocoTask):
    """A gymnasium v5 planar locomotion env (a root sliding in x, z and rotating about y) under
    RRLS's uncertainty set: the module's docstring describes the state, Φ, the friction and
    the success rule.

    A subclass declares the model parameters and Φ, gymnasium's default weights and ranges,
    :attr:`success_velocity` and the threshold it gives, and the LHS box.

    Attributes:
        forward_reward_weight, ctrl_cost_weight, healthy_reward: gymnasium's reward weights.
        healthy_z_range, healthy_angle_range: gymnasium's healthy ranges of the root's height
            and angle (``None``: the env never terminates).
        healthy_state_range: the range every qpos[2:] and qvel must lie in (Hopper's), or
            ``None``.
        velocity_clip: gymnasium's clip of qvel in the observation, or ``None``.
        reset_noise_scale: gymnasium's p0 half-width ``s``.
        normal_reset_velocity: whether p0's qvel is ``s · N(0, 1)`` (HalfCheetah) rather than
            ``U(−s, s)``.
        success_velocity: ``v*``, the mean forward velocity (m/s) of a successful episode.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks.mujoco_locomotion import Hopper, Locomotion
        >>> task = Hopper(nthread=1)
        >>> isinstance(task, Locomotion), task.state_names[-1], task.success_velocity
        (True, 'x_velocity', 1.0)
        >>> steady = torch.zeros(2, 1000, task.state_dim)
        >>> steady[..., 0] = 1.25  # upright
        >>> steady[..., -1] = torch.tensor([[1.2], [0.3]])  # forward at 1.2 and at 0.3 m/s
        >>> task.success(steady, torch.zeros(2, 1000)).tolist()
        [True, False]
    """

    invariant_qpos = (0,)
    velocity_fields = (("x_velocity", 0),)
    control_noise = "noise_control"
    horizon = 1000
    forward_reward_weight: float = 1.0
    ctrl_cost_weight: float
    healthy_reward: float = 0.0
    healthy_z_range: tuple[float, float] | None = None
    healthy_angle_range: tuple[float, float] | None = None
    healthy_state_range: tuple[float, float] | None = None
    velocity_clip: float | None = None
    reset_noise_scale: float
    normal_reset_velocity: bool = False
    success_velocity: float
    termination_misses = True
    reward_maps = (("worldfriction", "torsomass"),)
    #: RRLS's 3-D set: each parameter's name and its uniform interval
    rrls_set: tuple[tuple[str, tuple[float, float]], ...]

    def default_uncertainty(self) -> Uncertainty:
        """RRLS's 3-D set (:attr:`rrls_set`), uniform, and no control noise."""
        return Uncertainty(
            [
                *(Parameter(n, Uniform(lo, hi), "physical") for n, (lo, hi) in self.rrls_set),
                Parameter("noise_control", Fixed(0.0), "control"),
            ]
        )

    def healthy(self, state: torch.Tensor) -> torch.Tensor:
        """gymnasium's ``is_healthy`` of each finite state, ``[*batch, 1]`` bool (always True
        for a task without healthy ranges; :meth:`terminated` also ends a non-finite one)."""
        z, angle = state[..., 0:1], state[..., 1:2]
        ok = torch.ones_like(z, dtype=torch.bool)
        if self.healthy_z_range is not None:
            (z_low, z_high), (a_low, a_high) = self.healthy_z_range, self.healthy_angle_range
            ok = (z_low < z) & (z < z_high) & (a_low < angle) & (angle < a_high)
        if self.healthy_state_range is not None:
            low, high = self.healthy_state_range
            rest = state[..., 1 : self.nq + self.model.nv]  # gymnasium's state_vector()[2:]
            ok = ok & ((low < rest) & (rest < high)).all(-1, keepdim=True)
        return ok

    def terminated_clean(self, state: torch.Tensor) -> torch.Tensor:
        return ~self.healthy(state)

    def reward(self, state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        self.check_control(control)
        forward = self.forward_reward_weight * state[..., -1:]
        if self.healthy_reward:
            forward = forward + self.healthy_reward * self.healthy(state).to(state.dtype)
        cost = self.ctrl_cost_weight * control.to(state.dtype).square().sum(-1, keepdim=True)
        return forward - cost

    def observe_clean(self, state: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        nq, nv = self.nq, self.model.nv
        qvel = state[..., nq : nq + nv]
        if self.velocity_clip is not None:
            qvel = qvel.clamp(-self.velocity_clip, self.velocity_clip)
        return torch.cat([state[..., :nq], qvel], -1)

    def initial_state(
        self,
        shape: Sequence[int],
        generator: torch.Generator | None = None,
        dtype: torch.dtype = torch.float32,
        device=None,
    ) -> torch.Tensor:
        check_float_dtype(dtype)
        s, nv = self.reset_noise_scale, self.model.nv
        qpos0 = torch.as_tensor(self.model.qpos0[self._qpos], dtype=torch.float64)
        u = torch.rand(*shape, self.nq, generator=generator, dtype=torch.float64)
        qpos = qpos0 + (u * 2 - 1) * s
        if self.normal_reset_velocity:
            qvel = s * torch.randn(*shape, nv, generator=generator, dtype=torch.float64)
        else:
            qvel = (torch.rand(*shape, nv, generator=generator, dtype=torch.float64) * 2 - 1) * s
        state = torch.cat([qpos, qvel, torch.zeros(*shape, 1, dtype=torch.float64)], -1)
        return state.to(dtype=dtype, device=device)

    def success(self, states: torch.Tensor, rewards: torch.Tensor) -> torch.Tensor:
        """Healthy for the whole episode (no termination) and a mean forward velocity of at
        least :attr:`success_velocity`."""
        alive = ~self.terminated(states)[..., 0].any(-1)
        return alive & (states[..., -1].mean(-1) >= self.success_velocity)


class Hopper(Locomotion):
    """gymnasium's ``Hopper-v5`` (a one-legged hopper, 3 actuators in [-1, 1] on gears of 200)
    under RRLS's Hopper set: ``worldfriction`` U(0.1, 3.0) on every geom, ``torsomass``
    U(0.1, 3.0) kg and ``thighmass`` U(0.1, 4.0) kg (the model's own: 1 and 0.9 (foot 2.0),
    3.67 and 4.06 kg).

    State ``(rootz, rooty, thigh, leg, foot, *their and rootx's velocities, x_velocity)``:
    gymnasium's healthy ranges (``0.7 < rootz``, ``|rooty| < 0.2``, every qpos[2:] and qvel in
    (−100, 100)) terminate; the reward is ``x_velocity + healthy − 0.001 Σ u²``. The threshold
    is 2 and success a mean velocity of 1 m/s in 1,000 healthy steps (the module's docstring).

    The LHS box (the module's docstring says how it was chosen): the healthy ``0.7 <= rootz``
    up to the envelope's 1.34, ``|rooty| <= 0.2``, the joints' ranges (thigh and leg [−2.62, 0],
    foot ±0.79, each past them as far as the envelope goes: 0.05), and velocities ±3.5, ±2.5,
    ±6.5 (root x, z, angle), ±6.5, ±7.5, ±8 (joints), ±3.5 (``x_velocity``). The random-action
    envelope (5,505 states, 21 steps an episode): rootz [0.83, 1.34], thigh [−1.0, 0.02], leg
    [−0.95, 0.04], foot [−0.59, 0.83], root velocities [−3.0, 3.1], [−2.1, 1.0], [−6.1, 4.4].

    Keyword Args:
        nthread, max_rows: those of :class:`~torchrl_prorl.tasks.mujoco.MujocoTask`.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks.mujoco_locomotion import Hopper
        >>> task = Hopper(nthread=1)
        >>> task.state_dim, task.observation_dim, task.control_dim, task.physics_parameters
        (12, 11, 3, ('worldfriction', 'torsomass', 'thighmass'))
        >>> s = task.initial_state((2,), generator=torch.Generator().manual_seed(0))
        >>> phi = task.default_uncertainty().nominal((2,))
        >>> u = torch.tensor([[1.0, 1.0, 1.0], [-1.0, -1.0, -1.0]])
        >>> nxt = task.step(s, u, phi)
        >>> task.terminated(nxt).any().item(), task.reward(nxt, u).shape
        (False, torch.Size([2, 1]))
    """

    name = "hopper"
    gym_id = "Hopper-v5"
    gym_env_class = HopperEnv
    frame_skip = 4
    model_parameters = (
        ModelParameter("worldfriction", "geom_friction",
                       ("floor", "torso_geom", "thigh_geom", "leg_geom", "foot_geom")),
        ModelParameter("torsomass", "body_mass", ("torso",), scale_inertia=False),
        ModelParameter("thighmass", "body_mass", ("thigh",), scale_inertia=False),
    )
    rrls_set = (("worldfriction", (0.1, 3.0)), ("torsomass", (0.1, 3.0)),
                ("thighmass", (0.1, 4.0)))
    positive_parameters = ("torsomass", "thighmass")
    units = {"worldfriction": "", "torsomass": "kg", "thighmass": "kg"}
    state_names = ("rootz", "rooty", "thigh_joint", "leg_joint", "foot_joint",
                   "rootx_vel", "rootz_vel", "rooty_vel", "thigh_joint_vel", "leg_joint_vel",
                   "foot_joint_vel", "x_velocity")
    observation_dim = 11
    observation_noise = (None,) * 12
    ctrl_cost_weight = 1e-3
    healthy_reward = 1.0
    healthy_z_range = (0.7, float("inf"))
    healthy_angle_range = (-0.2, 0.2)
    healthy_state_range = (-100.0, 100.0)
    velocity_clip = 10.0
    reset_noise_scale = 5e-3
    success_velocity = 1.0
    threshold = 2.0  # healthy_reward + success_velocity
    reward_scale = 4.0
    state_low = (0.7, -0.2, -2.65, -2.65, -0.8, -3.5, -2.5, -6.5, -6.5, -7.5, -8.0, -3.5)
    state_high = (1.35, 0.2, 0.05, 0.05, 0.85, 3.5, 2.5, 6.5, 6.5, 7.5, 8.0, 3.5)
    observation_scale = (1.35, 0.2, 2.65, 2.65, 0.85, 3.5, 2.5, 6.5, 6.5, 7.5, 8.0)


class HalfCheetah(Locomotion):
    """gymnasium's ``HalfCheetah-v5`` (a planar cheetah, 6 actuators in [-1, 1]) under RRLS's
    HalfCheetah set: ``worldfriction`` U(0.1, 4.0) on every geom (as RRLS sets it), ``torsomass``
    U(0.1, 7.0) kg and ``backthighmass`` U(0.1, 3.0) kg (the model's own: 0.4, 6.25 and
    1.54 kg).

    State ``(rootz, rooty, bthigh, bshin, bfoot, fthigh, fshin, ffoot, *their and rootx's
    velocities, x_velocity)``; it never terminates (but on a non-finite state); the reward is
    ``x_velocity − 0.1 Σ u²``. The threshold is 2 and success a mean velocity of 2 m/s over
    1,000 steps (the module's docstring).

    The LHS box is the random-action envelope (256 episodes of 1,000 steps, under Φ), rounded
    outward and widened to the joints' ranges: rootz [−0.6, 0.3], rooty [−3.15, 3.45] (random
    actions flip it on its back; gymnasium does not end that), root velocities ±4, ±3, ±5, the
    joints' velocities ±17 to ±20, ``x_velocity`` ±3.5.

    Keyword Args:
        nthread, max_rows: those of :class:`~torchrl_prorl.tasks.mujoco.MujocoTask`.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks.mujoco_locomotion import HalfCheetah
        >>> task = HalfCheetah(nthread=1)
        >>> task.state_dim, task.observation_dim, task.control_dim
        (18, 17, 6)
        >>> s = task.initial_state((4,), generator=torch.Generator().manual_seed(0))
        >>> nxt = task.step(s, torch.zeros(4, 6), task.default_uncertainty().nominal((4,)))
        >>> task.terminated(nxt).any().item()
        False
    """

    name = "half_cheetah"
    gym_id = "HalfCheetah-v5"
    gym_env_class = HalfCheetahEnv
    frame_skip = 5
    model_parameters = (
        ModelParameter("worldfriction", "geom_friction",
                       ("floor", "torso", "head", "bthigh", "bshin", "bfoot", "fthigh", "fshin",
                        "ffoot")),
        ModelParameter("torsomass", "body_mass", ("torso",), scale_inertia=False),
        ModelParameter("backthighmass", "body_mass", ("bthigh",), scale_inertia=False),
    )
    rrls_set = (("worldfriction", (0.1, 4.0)), ("torsomass", (0.1, 7.0)),
                ("backthighmass", (0.1, 3.0)))
    positive_parameters = ("torsomass", "backthighmass")
    units = {"worldfriction": "", "torsomass": "kg", "backthighmass": "kg"}
    state_names = ("rootz", "rooty", "bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot",
                   "rootx_vel", "rootz_vel", "rooty_vel", "bthigh_vel", "bshin_vel",
                   "bfoot_vel", "fthigh_vel", "fshin_vel", "ffoot_vel", "x_velocity")
    observation_dim = 17
    observation_noise = (None,) * 18
    ctrl_cost_weight = 0.1
    reset_noise_scale = 0.1
    normal_reset_velocity = True
    success_velocity = 2.0
    threshold = 2.0  # success_velocity
    reward_scale = 10.0
    state_low = (-0.6, -3.15, -0.6, -0.8, -0.5, -1.0, -1.2, -0.6,
                 -4.0, -3.0, -5.0, -17.0, -20.0, -20.0, -20.0, -20.0, -17.0, -3.5)
    state_high = (0.3, 3.45, 1.05, 0.8, 0.8, 0.75, 0.9, 0.6,
                  4.0, 3.0, 5.0, 17.0, 20.0, 20.0, 20.0, 20.0, 17.0, 3.5)
    observation_scale = (0.6, 3.45, 1.05, 0.8, 0.8, 1.0, 1.2, 0.6,
                         4.0, 3.0, 5.0, 17.0, 20.0, 20.0, 20.0, 20.0, 17.0)


class Walker2d(Locomotion):
    """gymnasium's ``Walker2d-v5`` (a planar biped, 6 actuators in [-1, 1] on gears of 100)
    under RRLS's Walker2d set: ``worldfriction`` U(0.1, 4.0) on every geom, ``torsomass``
    U(0.1, 5.0) kg and ``thighmass`` U(0.1, 6.0) kg, the right thigh's as RRLS writes it (the
    model's own: 0.7 (feet 1.9, legs 0.9), 3.67 and 4.06 kg).

    State ``(rootz, rooty, thigh, leg, foot, thigh_left, leg_left, foot_left, *their and
    rootx's velocities, x_velocity)``: gymnasium's healthy ranges (``0.8 < rootz < 2``,
    ``|rooty| < 1``) terminate; the reward is ``x_velocity + healthy − 0.001 Σ u²``. The
    threshold is 2 and success a mean velocity of 1 m/s in 1,000 healthy steps (the module's
    docstring).

    The LHS box: the healthy ``0.8 <= rootz`` up to the envelope's 1.35 and ``|rooty| <= 1``,
    the joints' ranges widened to the envelope (the feet reach ±1.1 past their ±0.79), and the
    random-action envelope's velocities, which are large (5,199 states, 20 steps an episode:
    root velocities ±5, ±7, ±31, joints up to ±44; the observation clips them at ±10).

    Keyword Args:
        nthread, max_rows: those of :class:`~torchrl_prorl.tasks.mujoco.MujocoTask`.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks.mujoco_locomotion import Walker2d
        >>> task = Walker2d(nthread=1)
        >>> task.state_dim, task.control_dim, task.threshold
        (18, 6, 2.0)
    """

    name = "walker2d"
    gym_id = "Walker2d-v5"
    gym_env_class = Walker2dEnv
    frame_skip = 4
    model_parameters = (
        ModelParameter("worldfriction", "geom_friction",
                       ("floor", "torso_geom", "thigh_geom", "leg_geom", "foot_geom",
                        "thigh_left_geom", "leg_left_geom", "foot_left_geom")),
        ModelParameter("torsomass", "body_mass", ("torso",), scale_inertia=False),
        ModelParameter("thighmass", "body_mass", ("thigh",), scale_inertia=False),
    )
    rrls_set = (("worldfriction", (0.1, 4.0)), ("torsomass", (0.1, 5.0)),
                ("thighmass", (0.1, 6.0)))
    positive_parameters = ("torsomass", "thighmass")
    units = {"worldfriction": "", "torsomass": "kg", "thighmass": "kg"}
    state_names = ("rootz", "rooty", "thigh_joint", "leg_joint", "foot_joint",
                   "thigh_left_joint", "leg_left_joint", "foot_left_joint",
                   "rootx_vel", "rootz_vel", "rooty_vel", "thigh_joint_vel", "leg_joint_vel",
                   "foot_joint_vel", "thigh_left_joint_vel", "leg_left_joint_vel",
                   "foot_left_joint_vel", "x_velocity")
    observation_dim = 17
    observation_noise = (None,) * 18
    ctrl_cost_weight = 1e-3
    healthy_reward = 1.0
    healthy_z_range = (0.8, 2.0)
    healthy_angle_range = (-1.0, 1.0)
    velocity_clip = 10.0
    reset_noise_scale = 5e-3
    success_velocity = 1.0
    threshold = 2.0  # healthy_reward + success_velocity
    reward_scale = 5.0
    state_low = (0.8, -1.0, -2.65, -2.65, -1.05, -2.65, -2.65, -0.9,
                 -5.0, -7.0, -31.0, -37.0, -26.0, -44.0, -35.0, -26.0, -40.0, -5.0)
    state_high = (1.35, 1.0, 0.2, 0.15, 1.15, 0.25, 0.15, 1.1,
                  5.0, 7.0, 31.0, 37.0, 26.0, 44.0, 35.0, 26.0, 40.0, 5.0)
    observation_scale = (1.35, 1.0, 2.65, 2.65, 1.15, 2.65, 2.65, 1.1,
                         5.0, 7.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0)
