"""The PPO baselines: the PRO-RL recipe's PPO on the exact probabilistic env, task reward.

Each differs from PRO-RL only in what it swaps (docs/concepts.rst): the training env is the exact
simulator instead of the surrogate, the reward is the task's (scaled to unit range) instead of
the reliability, and EPOpt selects the episodes an update trains on. The loop, the networks,
the hyperparameters and the validation are :mod:`.ppo`'s and :mod:`.run`'s; ``recipes/baseline.py``
composes them.

- ``nominal``: φ fixed at Φ's mean, no noise; what most users train on.
- ``dr``: domain randomization, φ ~ Φ at every episode, observation and control noise on.
- ``epopt``: ``dr``, each update on the worst ``epopt.epsilon`` of the batch's episodes by
  return after ``epopt.warmup`` iterations on all of them (Rajeswaran et al., 2017).
"""
from __future__ import annotations

from omegaconf import DictConfig
from torchrl.envs import Compose, RewardScaling, RewardSum, StepCounter, TransformedEnv

from torchrl_prorl import ProbabilisticEnv
from torchrl_prorl.tasks import Task
from torchrl_prorl.training import worst_episodes

from .ppo import Selection
from .prorl import task_uncertainty, variation_settings


def make_exact_env(cfg: DictConfig, task: Task, device) -> TransformedEnv:
    """The training env: the exact simulator under Φ (uniform over its support where
    ``env.phi`` says, or at its mean for the nominal method), φ varied in time as
    ``env.variation`` says (as PRO-RL's surrogate episodes), the scaled task reward."""
    uncertainty = task_uncertainty(task, cfg.env.phi)
    if cfg.method == "nominal":
        uncertainty = uncertainty.fixed_at_nominal()
    env = ProbabilisticEnv(
        task, uncertainty, batch_size=(cfg.env.num_envs,), **variation_settings(cfg), device=device,
        seed=cfg.seed,
    )
    transforms = Compose(
        RewardScaling(loc=0.0, scale=1.0 / task.reward_scale),
        StepCounter(cfg.env.max_steps),
        RewardSum(),
    )
    return TransformedEnv(env, transforms)


def epopt_selection(cfg: DictConfig) -> Selection | None:
    """EPOpt's episode selection for :func:`~prorl_recipes.ppo.train_ppo` (``None``: the other
    methods train on every episode): the worst ``epopt.epsilon`` by return, after
    ``epopt.warmup`` iterations on all of them."""
    if cfg.method != "epopt":
        return None

    def select(batch, iteration):
        return None if iteration < cfg.epopt.warmup else worst_episodes(batch, cfg.epopt.epsilon)

    return select
