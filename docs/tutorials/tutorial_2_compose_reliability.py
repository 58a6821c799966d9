"""
Compose ``ReliabilityTransform`` into your own pipeline
=======================================================

:class:`~torchrl_prorl.transforms.reliability.ReliabilityTransform` is an ordinary TorchRL
:class:`~torchrl.envs.transforms.Transform`. It reads the K realizations an env writes under
``("next", "realizations", ...)`` and replaces the reward by the step's reliability
``rel_t = Pr(r_t >= r_threshold)``. Any env that emits those keys works: the exact simulator
(reliability without model error), the learned surrogate, or an env of your own. This tutorial
shows all three, composed with TorchRL's own transforms and collector.
"""

# %%
import torch

torch.set_num_threads(1)
torch.manual_seed(0)

# %%
# The exact env, without a surrogate
# ----------------------------------
# :class:`~torchrl_prorl.ProbabilisticEnv` runs a task's exact batched physics under φ drawn
# from Φ per episode. With ``num_realizations=K`` every step also reports the K next states,
# observations, rewards and terminations for K fresh draws of Φ from the same state and action.
from torchrl.envs import Compose, RewardSum, StepCounter, TransformedEnv

from torchrl_prorl import Pendulum, ProbabilisticEnv, ReliabilityTransform

task = Pendulum()
base = ProbabilisticEnv(task, batch_size=(4,), num_realizations=128, seed=0)
td = base.rollout(3)
realizations = td["next", "realizations"]
print(realizations)
# env batch 4, 3 steps, K = 128 realizations
assert realizations["state"].shape == (4, 3, 128, task.state_dim)
assert realizations["reward"].shape == (4, 3, 128, 1)

# %%
# The transform turns the K rewards into the reliability. Here: the Gaussian-KDE estimator
# (smooth where every realization misses the threshold, it suits Pendulum's continuous reward),
# the paper's next state (the most probable realization, ``"mode"``), a Wilson interval on the
# estimate, and TorchRL's :class:`~torchrl.envs.transforms.StepCounter` and
# :class:`~torchrl.envs.transforms.RewardSum` after it.
env = TransformedEnv(
    base,
    Compose(
        ReliabilityTransform(task.threshold, estimator="kde", next_state="mode", interval="wilson"),
        StepCounter(50),
        RewardSum(),
    ),
)
td = env.rollout(50)
rel = td["next", "reward"]
print(td["next"])
assert ((rel >= 0) & (rel <= 1)).all()
assert (td["next", "reliability_low"] <= td["next", "reliability_high"]).all()
assert "realizations" not in td["next"].keys()  # dropped: a rollout would hold [B, T, K, d]

# %%
# A random policy almost never holds the pendulum within 0.1 rad of upright, so the
# reliability ``Pr(r >= -0.01)`` is near zero except when a trajectory passes the top. The task
# reward of the chosen realization stays available under ``"task_reward"``.
import matplotlib.pyplot as plt

fig, axes = plt.subplots(1, 2, figsize=(8, 3))
axes[0].plot(rel[..., 0].T)
axes[0].set_xlabel("step")
axes[0].set_ylabel("reliability")
axes[1].plot(td["next", "task_reward"][..., 0].T)
axes[1].set_xlabel("step")
axes[1].set_ylabel("task reward")
fig.suptitle("random policy on the exact Pendulum, K = 128")
fig.tight_layout()

# %%
# A sparse threshold gives PPO no gradient far from the goal;
# :class:`~torchrl_prorl.RewardShaping` adds a multiple of the normalised task reward after the
# reliability (``weight=0`` is the paper's objective).
from torchrl_prorl import RewardShaping

shaped = TransformedEnv(
    ProbabilisticEnv(task, batch_size=(4,), num_realizations=64, seed=1),
    Compose(
        ReliabilityTransform(task.threshold, next_state="env"),
        RewardShaping(0.5, scale=task.reward_scale),
    ),
)
td = shaped.rollout(5)
assert (td["next", "reward"] <= 1).all()
print(td["next", "reward"][0, :, 0])

# %%
# Your own env
# ------------
# Nothing in the transform knows about tasks. All it needs is, under ``("next", "realizations")``,
# ``"state"``, ``"observation"``, ``"reward"`` and ``"terminated"`` of shape ``[*batch, K, ...]``,
# registered in the observation spec (a child :class:`~torchrl.data.Composite` of shape
# ``(*batch, K)``). Below is a stateless one-dimensional integrator ``x' = x + g a`` whose gain
# ``g`` is uncertain, ``g ~ N(1, 0.3²)``; the reward is ``-x'²`` and the threshold ``-0.25``
# (``|x'| <= 0.5``). Because the state is read from the tensordict, the transform's choice of
# next state drives the trajectory.
from tensordict import TensorDict
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase


class UncertainIntegrator(EnvBase):
    """``x' = x + g a`` with an uncertain gain, K realizations per step."""

    batch_locked = True

    def __init__(self, batch_size: int, num_realizations: int, seed: int = 0) -> None:
        super().__init__(batch_size=(batch_size,))
        B, K = (batch_size,), (batch_size, num_realizations)
        self.num_realizations = num_realizations
        self.observation_spec = Composite(
            state=Unbounded(shape=(*B, 1)),
            observation=Unbounded(shape=(*B, 1)),
            realizations=Composite(
                state=Unbounded(shape=(*K, 1)),
                observation=Unbounded(shape=(*K, 1)),
                reward=Unbounded(shape=(*K, 1)),
                terminated=Categorical(2, shape=(*K, 1), dtype=torch.bool),
                shape=K,
            ),
            shape=B,
        )
        self.state_spec = Composite(state=Unbounded(shape=(*B, 1)), shape=B)
        self.action_spec = Bounded(-1.0, 1.0, shape=(*B, 1))
        self.reward_spec = Unbounded(shape=(*B, 1))
        self.set_seed(seed)

    def _set_seed(self, seed: int | None) -> None:
        self.rng = torch.Generator().manual_seed(int(seed))

    def _gain(self, *shape: int) -> torch.Tensor:
        return 1.0 + 0.3 * torch.randn(*shape, 1, generator=self.rng)

    def _reset(self, tensordict, **kwargs):
        B, K = self.batch_size[0], self.num_realizations
        x = 2 * torch.rand(B, 1, generator=self.rng) - 1
        rz = TensorDict(
            state=x.unsqueeze(1).expand(B, K, 1).clone(),
            observation=x.unsqueeze(1).expand(B, K, 1).clone(),
            reward=torch.zeros(B, K, 1),
            terminated=torch.zeros(B, K, 1, dtype=torch.bool),
            batch_size=(B, K),
        )
        done = torch.zeros(B, 1, dtype=torch.bool)
        return TensorDict(
            state=x, observation=x.clone(), realizations=rz, done=done, terminated=done.clone(),
            batch_size=self.batch_size,
        )

    def _step(self, tensordict):
        x, a = tensordict["state"], tensordict["action"]
        B, K = self.batch_size[0], self.num_realizations
        x_next = x + self._gain(B) * a  # this episode's own realization
        xs = x.unsqueeze(1) + self._gain(B, K) * a.unsqueeze(1)  # K fresh realizations
        done = torch.zeros(B, 1, dtype=torch.bool)
        rz = TensorDict(
            state=xs, observation=xs.clone(), reward=-xs.square(),
            terminated=torch.zeros(B, K, 1, dtype=torch.bool), batch_size=(B, K),
        )
        return TensorDict(
            state=x_next, observation=x_next.clone(), reward=-x_next.square(), realizations=rz,
            done=done, terminated=done.clone(), batch_size=self.batch_size,
        )


custom = TransformedEnv(
    UncertainIntegrator(batch_size=8, num_realizations=256),
    Compose(ReliabilityTransform(-0.25, next_state="mean"), StepCounter(20), RewardSum()),
)

# %%
# A proportional controller ``a = -k x`` with ``k = 1`` cancels the state on average; the
# reliability is then the probability that ``|x (1 - g)| <= 0.5``. A TensorDictModule is all a
# TorchRL collector needs as a policy.
from tensordict.nn import TensorDictModule
from torchrl.collectors import Collector

controller = TensorDictModule(lambda obs: (-obs).clamp(-1, 1), ["observation"], ["action"])
collector = Collector(
    custom, controller, frames_per_batch=160, total_frames=320,
    auto_register_policy_transforms=False,
)
for batch in collector:
    assert batch["next", "reward"].shape == (8, 20, 1)
    print("mean reliability of the batch:", round(batch["next", "reward"].mean().item(), 3))
collector.shutdown()
torch.set_num_threads(1)

# %%
# The transform works on stored transitions too: a replay buffer calls ``forward``, so a
# buffer of raw transitions (realizations kept) can be relabelled with another threshold.
raw = UncertainIntegrator(batch_size=8, num_realizations=256).rollout(5, controller)
strict = ReliabilityTransform(-0.01, next_state="env")
relabelled = strict(raw.clone())
assert (relabelled["next", "reward"] <= 1).all()
print("reliability at |x| <= 0.1:", round(relabelled["next", "reward"].mean().item(), 3))
