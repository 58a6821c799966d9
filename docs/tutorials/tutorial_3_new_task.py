"""
Add a new probabilistic task: MountainCarContinuous
===================================================

A task is the analytic side of a problem: its state layout, the physics as a batched torch step,
the reward, the failure (or goal) states, p0, the control an action applies, the box the Latin
hypercube covers, its uncertainty Φ and its reward threshold, and what validation needs of it:
its success rule (and, optionally, reward maps, units, a target set, a state estimate for
classical controllers, a gymnasium binding). Subclass :class:`~torchrl_prorl.tasks.base.Task`,
and every other part of the package (the exact env, the LHS data, the surrogate, the reliability
transform, PPO, validation) works on it unchanged. The package's own third task,
:class:`~torchrl_prorl.tasks.acrobot.Acrobot`, was added the same way: one file under ``tasks/``.

This tutorial adds gymnasium's ``MountainCarContinuous-v0``, checks its physics against
gymnasium step for step, and runs PRO-RL on it end to end at a tiny budget.
"""

# %%
from collections.abc import Sequence

import torch
from torchrl.data import Bounded, TensorSpec

from torchrl_prorl import Parameter, Task, TruncatedNormal, Uncertainty

torch.set_num_threads(1)
torch.manual_seed(0)

# %%
# The task
# --------
# The physics are gymnasium's ``classic_control/continuous_mountain_car.py``, a dozen lines of
# arithmetic, written over any leading batch shape. The two constants of the dynamics become the
# uncertain parameters of Φ:
#
# - ``power`` (physical: the motor's strength), nominal 0.0015, std a third of the mean as the
#   paper's physical parameters, truncated to [0.1, 1.9] × nominal;
# - ``hill`` (environmental: the gravity term of the slope), nominal 0.0025, std 3%;
# - control noise of std 0.1 on the force, observation noise of std 0.01 on the position and
#   0.001 on the velocity.
#
# The reward is gymnasium's, applied to the state reached: 100 on reaching the goal
# (position ≥ 0.45 moving right), minus ``0.1 u²``. Any step that does not reach the goal has a
# negative reward and any step that does has one above 90, so the threshold ``r ≥ 50`` makes the
# step's reliability the probability of reaching the goal at that step. The LHS box is the whole
# state space, so no bound has to be guessed. The horizon is shortened from gymnasium's 999 steps
# to 300, which a sensible controller needs less than half of. An episode succeeds when it
# reaches the goal within the horizon: the task's own :meth:`~torchrl_prorl.tasks.base.Task.success`,
# which validation reads. Its reward maps and units label the validation's plots.
GOAL = 0.45
MIN_POSITION, MAX_POSITION, MAX_SPEED = -1.2, 0.6, 0.07


class MountainCarContinuous(Task):
    """The continuous mountain car: drive an underpowered car up the right hill."""

    name = "mountaincar_continuous"
    gym_id = "MountainCarContinuous-v0"
    state_names = ("position", "velocity")
    observation_dim = 2
    physics_parameters = ("power", "hill")
    observation_noise = ("noise_position", "noise_velocity")
    control_noise = "noise_force"
    state_low = (MIN_POSITION, -MAX_SPEED)
    state_high = (MAX_POSITION, MAX_SPEED)
    control_low, control_high = (-1.0,), (1.0,)
    observation_scale = (1.0, MAX_SPEED)
    threshold = 50.0
    reward_scale = 100.0
    horizon = 300
    discrete = False
    reward_maps = (("power", "hill"),)

    def default_uncertainty(self) -> Uncertainty:
        return Uncertainty(
            [
                Parameter("power", TruncatedNormal(0.0015, 0.0005, 0.00015, 0.00285), "physical"),
                Parameter("hill", TruncatedNormal(0.0025, 0.000075, 0.00225, 0.00275), "environmental"),
                Parameter("noise_force", TruncatedNormal(0.0, 0.1), "control"),
                Parameter("noise_position", TruncatedNormal(0.0, 0.01), "observation"),
                Parameter("noise_velocity", TruncatedNormal(0.0, 0.001), "observation"),
            ]
        )

    def action_spec(self, shape: Sequence[int] = ()) -> TensorSpec:
        return Bounded(-1.0, 1.0, shape=(*shape, 1), dtype=torch.float32)

    def control(self, action: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        self.check_action(action)
        return self.add_noise(action.to(noise.dtype).clamp(-1.0, 1.0), noise)

    def step(self, state: torch.Tensor, control: torch.Tensor, params) -> torch.Tensor:
        self.check_state(state)
        self.check_control(control)
        position, velocity = state.unbind(-1)
        power, hill = (params[k].to(state.dtype) for k in ("power", "hill"))
        force = control[..., 0].to(state.dtype).clamp(-1.0, 1.0)
        velocity = velocity + force * power - hill * torch.cos(3 * position)
        velocity = velocity.clamp(-MAX_SPEED, MAX_SPEED)
        position = (position + velocity).clamp(MIN_POSITION, MAX_POSITION)
        velocity = torch.where((position == MIN_POSITION) & (velocity < 0), 0.0, velocity)
        return torch.stack(torch.broadcast_tensors(position, velocity), -1)

    def terminated(self, state: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        return ((state[..., 0] >= GOAL) & (state[..., 1] >= 0)).unsqueeze(-1)

    def reward(self, state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        self.check_control(control)
        u = control[..., 0].to(state.dtype).clamp(-1.0, 1.0)
        return (100.0 * self.terminated(state)[..., 0] - 0.1 * u**2).unsqueeze(-1)

    def observe_clean(self, state: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        return state

    def initial_state(self, shape, generator=None, dtype=torch.float32, device=None):
        position = -0.6 + 0.2 * torch.rand(*shape, generator=generator, dtype=dtype, device=device)
        return torch.stack([position, torch.zeros_like(position)], -1)

    def success(self, states: torch.Tensor, rewards: torch.Tensor) -> torch.Tensor:
        # the goal ends an episode, whose last state repeats after its end
        return self.terminated(states)[..., 0].any(-1)


task = MountainCarContinuous()

# %%
# The physics agree with gymnasium
# --------------------------------
# From random states and forces at the nominal φ, one torch step matches one gymnasium step (up
# to gymnasium's float32 state).
import gymnasium as gym
import numpy as np

gym_env = gym.make(task.gym_id).unwrapped
gym_env.reset(seed=0)
low, high = (torch.tensor(b, dtype=torch.float64) for b in (task.state_low, task.state_high))
states = low + torch.rand(256, 2, dtype=torch.float64) * (high - low)
forces = 2 * torch.rand(256, 1, dtype=torch.float64) - 1
nominal = task.default_uncertainty().nominal((256,), dtype=torch.float64)
ours = task.step(states, forces, nominal)
theirs = []
for s, a in zip(states.numpy(), forces.numpy()):
    gym_env.state = s.copy()
    theirs.append(gym_env.step(a.astype(np.float32))[0])
error = (ours - torch.tensor(np.stack(theirs), dtype=torch.float64)).abs().max().item()
print(f"largest difference from gymnasium: {error:.2e}")
assert error < 1e-6

# %%
# The exact env and the reliability over Φ
# ----------------------------------------
# :class:`~torchrl_prorl.ProbabilisticEnv` now runs the new task; a classical energy-pumping
# controller (push in the direction of motion) shows how reliable reaching the goal is under Φ:
# the realizations' spread of the motor's power decides when each one arrives.
from tensordict.nn import TensorDictModule
from torchrl.envs import Compose, RewardSum, StepCounter, TransformedEnv

from torchrl_prorl import ProbabilisticEnv, ReliabilityTransform

pump = TensorDictModule(
    lambda obs: torch.where(obs[..., 1:] >= 0, 1.0, -1.0), ["observation"], ["action"]
)
exact = TransformedEnv(
    ProbabilisticEnv(task, batch_size=(4,), num_realizations=256, seed=0),
    Compose(ReliabilityTransform(task.threshold, next_state="env"), StepCounter(task.horizon)),
)
td = exact.rollout(task.horizon, pump, break_when_any_done=False)
print("peak step reliability per episode:", td["next", "reward"].amax((1, 2)).tolist())

# %%
# 1. Latin-hypercube data and 2. the surrogate
# --------------------------------------------
from torchrl_prorl import DynamicsModel, LatinHypercubeSource

buffer = LatinHypercubeSource(task, seed=0).make_buffer(2_000)
model = DynamicsModel(task)
report = model.fit(
    buffer, epochs=40, batch_size=256, lr=3e-3, weight_decay=0.0, schedule="cosine",
    seed=0, progress=False,
)
print("held-out normalised RMSE:", {k: round(float(v), 3) for k, v in report.nrmse.items()})

# %%
# The velocity's error is large, and it is not spread evenly. Away from the left wall the
# velocity changes smoothly (``force · power - hill · cos 3x``); at the wall gymnasium sets a
# negative velocity to zero, a jump the small network smooths over. On fresh transitions:
fresh = LatinHypercubeSource(task, seed=1).sample(2_000)
with torch.no_grad():
    predicted = model(fresh["state"], fresh["control"], fresh["params"])
error = (predicted - fresh["next", "state"])[..., 1].abs()
wall = fresh["state"][..., 0] + fresh["state"][..., 1] < MIN_POSITION  # the step hits the wall
print(f"mean |velocity error|: at the wall {error[wall].mean():.2e}, elsewhere {error[~wall].mean():.2e}")
assert error[wall].mean() > error[~wall].mean()

# %%
# 3. PPO on the surrogate
# -----------------------
# Reaching the goal is rare for a random policy, so, as the Pendulum recipe does, the reward is
# the reliability plus a small multiple of the normalised task reward
# (:class:`~torchrl_prorl.RewardShaping`). At this budget (a few thousand frames) PPO only
# begins to learn; the point is that every part runs on the new task unchanged.
from torchrl.collectors import Collector

from torchrl_prorl import RewardShaping, SurrogateEnv
from torchrl_prorl.policy import make_actor_critic
from torchrl_prorl.training import PPO

NUM_ENVS, STEPS, ITERATIONS = 8, 200, 3
train_env = TransformedEnv(
    SurrogateEnv(model, batch_size=(NUM_ENVS,), num_realizations=32, seed=0),
    Compose(
        ReliabilityTransform(task.threshold, next_state="env", seed=0),
        RewardShaping(1.0, scale=task.reward_scale),
        StepCounter(STEPS),
        RewardSum(),
    ),
)
actor, critic = make_actor_critic(task)
ppo = PPO(
    actor, critic, frames_per_batch=NUM_ENVS * STEPS, epochs=4, mini_batch_size=400,
    total_updates=ITERATIONS,
)
collector = Collector(
    train_env, actor, frames_per_batch=NUM_ENVS * STEPS, total_frames=NUM_ENVS * STEPS * ITERATIONS,
    reset_at_each_iter=True, auto_register_policy_transforms=False,
)
for batch in collector:
    torch.set_num_threads(1)
    losses = ppo.update(batch)
    print({k: round(v, 4) for k, v in losses.items()})
collector.shutdown()
torch.set_num_threads(1)

# %%
# 4. Validation on the exact simulator
# ------------------------------------
# :func:`~torchrl_prorl.evaluation.run_episodes` runs any task under sampled φ, and
# :func:`~torchrl_prorl.evaluation.summarize` judges each episode by the task's own success rule
# (``MountainCarContinuous.success`` above: reaching the goal within the horizon). The
# certificate is the Clopper-Pearson lower bound on the probability of success under Φ.
from torchrl_prorl.evaluation import reward_map, run_episodes, success, summarize

for label, policy in (("PPO, tiny budget", actor), ("energy pumping", pump)):
    for variation in ("static", "drift"):
        result = run_episodes(policy, task, episodes=200, variation=variation, seed=1)
        summary = summarize(result, task)
        print(
            f"{label:17s} {variation:7s} success {summary['success_rate']:.3f}  "
            f"95% lower bound {summary['success_lower']:.3f}  "
            f"mean return {summary['return_mean']:7.2f}"
        )

# %%
# The task's reward map, over its own parameter pair: the fraction of each cell's episodes that
# reach the goal under the energy-pumping controller (a cell passes when all of them do).
(x, y), = task.reward_maps
grid = reward_map(pump, task, x, y, n=5, episodes_per_cell=4, seed=0)
print("cells passing:", grid.fraction_passing)

# %%
# Where the energy-pumping controller is slow: the episode length against the motor's power.
import matplotlib.pyplot as plt

result = run_episodes(pump, task, episodes=400, seed=2)
fig, ax = plt.subplots(figsize=(5, 3.2))
ax.scatter(result.params["power"] * 1e3, result.lengths, s=6, c=success(result, task), cmap="coolwarm_r")
ax.set_xlabel("power [×10⁻³]")
ax.set_ylabel("steps to the goal")
ax.set_title("energy pumping under Φ (red: goal not reached)")
fig.tight_layout()
