"""
Quick start: a robust CartPole controller
=========================================

PRO-RL in four steps on CartPole, each one a library part:

1. draw a Latin-hypercube set of one-step transitions from the exact simulator under Φ
   (:class:`~torchrl_prorl.data.lhs.LatinHypercubeSource`);
2. learn the one-step dynamics (:class:`~torchrl_prorl.models.dynamics.DynamicsModel`);
3. run PPO on the learned surrogate (:class:`~torchrl_prorl.envs.surrogate.SurrogateEnv`),
   where each step's reward is its reliability over K sampled realizations of Φ
   (:class:`~torchrl_prorl.transforms.reliability.ReliabilityTransform`,
   :class:`~torchrl_prorl.training.PPO`);
4. validate the policy on the exact simulator and on gymnasium under many sampled φ
   (:func:`~torchrl_prorl.evaluation.validate.validate`).

The budget here is tiny so that the documentation build runs it in seconds; the recipe
``python recipes/prorl.py task=cartpole`` runs the same pipeline with the recipe's budget (5,000
transitions, 160,000 PPO frames) and reaches a success rate of 1.0.
"""

# %%
# Budget and threads
# ------------------
# These numbers are the only knobs; raise them for a real run.
import torch

torch.set_num_threads(1)
torch.manual_seed(0)

N_TRANSITIONS = 2_000  # Latin-hypercube points (the recipe: 5,000)
SURROGATE_EPOCHS = 40  # (the recipe: 600)
NUM_ENVS, HORIZON = 8, 200
NUM_REALIZATIONS = 32  # K, realizations of Φ per step (the recipe: 64)
ITERATIONS = 6  # PPO batches of NUM_ENVS x HORIZON frames (the recipe: 50)

# %%
# The task and its uncertainty Φ
# ------------------------------
# :class:`~torchrl_prorl.tasks.cartpole.CartPole` holds the analytic side of the problem:
# state layout, reward, failure, p0, the control a one-hot action applies, and the paper's Φ.
from torchrl_prorl import CartPole

task = CartPole()
phi = task.default_uncertainty()
print(phi)
print("threshold:", task.threshold, "horizon:", task.horizon)

# %%
# 1. Latin-hypercube data from the exact simulator
# ------------------------------------------------
# Each point is a joint draw of (state, action, φ, control noise); the exact physics run ONE
# step from it. The buffer is an ordinary TorchRL replay buffer.
from torchrl_prorl import LatinHypercubeSource

buffer = LatinHypercubeSource(task, phi, seed=0).make_buffer(N_TRANSITIONS)
sample = buffer.sample(4)
print(sample)
assert sample["state"].shape == (4, task.state_dim)

# %%
# 2. The surrogate
# ----------------
# A small network learns ``s' = f(s, u, φ)``. The held-out normalised RMSE of each state
# coordinate says how far to trust it (the recipe reaches 0.012 on the hardest one).
from torchrl_prorl import DynamicsModel

model = DynamicsModel(task)
report = model.fit(
    buffer, epochs=SURROGATE_EPOCHS, batch_size=256, lr=3e-3, weight_decay=0.0,
    schedule="cosine", seed=0, progress=False,
)
print({name: round(float(v), 3) for name, v in report.nrmse.items()})

# %%
# 3. PPO on the surrogate with the reliability reward
# ---------------------------------------------------
# :class:`~torchrl_prorl.SurrogateEnv` emits K realizations of every step;
# :class:`~torchrl_prorl.ReliabilityTransform` turns them into the reward
# ``rel_t = Pr(r_t >= r_threshold)``. ``next_state="env"`` keeps the episode's own φ for the
# trajectory (the recipes' default; ``"mode"`` is the paper's most probable realization).
from torchrl.collectors import Collector
from torchrl.envs import Compose, RewardSum, StepCounter, TransformedEnv

from torchrl_prorl import ReliabilityTransform, SurrogateEnv
from torchrl_prorl.policy import make_actor_critic
from torchrl_prorl.training import PPO

env = TransformedEnv(
    SurrogateEnv(model, batch_size=(NUM_ENVS,), num_realizations=NUM_REALIZATIONS, seed=0),
    Compose(
        ReliabilityTransform(task.threshold, next_state="env", seed=0),
        StepCounter(HORIZON),
        RewardSum(),
    ),
)
actor, critic = make_actor_critic(task)
frames_per_batch = NUM_ENVS * HORIZON
ppo = PPO(
    actor, critic, frames_per_batch=frames_per_batch, epochs=4, mini_batch_size=400,
    entropy_coeff=0.01, lr=1e-3, total_updates=ITERATIONS,
)
collector = Collector(
    env, actor, frames_per_batch=frames_per_batch, total_frames=frames_per_batch * ITERATIONS,
    reset_at_each_iter=True, auto_register_policy_transforms=False,
)
episode_reliability = []
for batch in collector:
    torch.set_num_threads(1)  # a finished collector resets torch's thread count
    ppo.update(batch)
    done = batch["next", "done"]
    episode_reliability.append(batch["next", "episode_reward"][done].mean().item())
collector.shutdown()
torch.set_num_threads(1)
print("mean episode reliability per batch:", [round(r, 1) for r in episode_reliability])

# %%
# The episode reliability is the sum of the step reliabilities, at most the horizon.
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(5, 3))
ax.plot(range(1, len(episode_reliability) + 1), episode_reliability, marker="o")
ax.set_xlabel("PPO batch")
ax.set_ylabel("mean episode reliability")
ax.set_title("training on the surrogate")
fig.tight_layout()

# %%
# 4. Validation on the exact simulator and on gymnasium
# -----------------------------------------------------
# :func:`~torchrl_prorl.evaluation.validate` runs the policy deterministically under freshly
# sampled φ: a static check, a drifting one, and gymnasium's own ``CartPole-v1`` with φ applied.
# ``certificate/reliability_lower`` is the 95% Clopper-Pearson lower bound on the probability of
# success (≥ 195 of 200 steps).
from torchrl_prorl.evaluation import validate

metrics = validate(actor, task, checks=[("static", 200), ("drift", 100)], gym_episodes=20)
for key in ("static_200/success_rate", "drift_100/success_rate", "gym_20/success_rate",
            "static_200/return_mean", "certificate/reliability_lower"):
    print(f"{key:32s} {metrics[key]:.3f}")

# %%
# The trained actor is an ordinary TorchRL module: it drives ``torchrl.envs.GymEnv`` with no
# adapter. :func:`~torchrl_prorl.policy.save_policy` writes it and
# :func:`~torchrl_prorl.load_policy` reads it back as a deterministic policy.
import tempfile
from pathlib import Path

from torchrl.envs import GymEnv

from torchrl_prorl import load_policy
from torchrl_prorl.policy import save_policy

path = save_policy(Path(tempfile.mkdtemp()) / "policy.pt", actor, task)
rollout = GymEnv("CartPole-v1").rollout(200, load_policy(path))
print("steps balanced on gymnasium's CartPole-v1:", rollout.shape[-1])
