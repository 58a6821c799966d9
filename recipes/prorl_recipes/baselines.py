"""The PPO baselines: the PRO-RL recipe's PPO on the exact probabilistic env, task reward.

Each differs from PRO-RL only in what it swaps (docs/concepts.rst): the training env is the exact
simulator instead of the surrogate, the reward is the task's (scaled to unit range) instead of
the reliability, and EPOpt selects the episodes an update trains on. The loop, the networks,
the hyperparameters and the validation are :mod:`.ppo`'s and :mod:`.run`'s.

- ``nominal``: φ fixed at Φ's mean, no noise; what most users train on.
- ``dr``: domain randomization, φ ~ Φ at every episode, observation and control noise on.
- ``epopt``: ``dr``, each update on the worst ``epopt.epsilon`` of the batch's episodes by
  return after ``epopt.warmup`` iterations on all of them (Rajeswaran et al., 2017).
"""
from __future__ import annotations

import logging
import time
from pathlib import Path

from omegaconf import DictConfig
from torchrl.envs import Compose, RewardScaling, RewardSum, StepCounter, TransformedEnv

from torchrl_prorl import ProbabilisticEnv
from torchrl_prorl.tasks import Task
from torchrl_prorl.training import worst_episodes

from .ppo import train_ppo, training_frames
from .run import Stopwatch, finish_run, start_run

log = logging.getLogger("baselines")


def make_exact_env(cfg: DictConfig, task: Task, device) -> TransformedEnv:
    """The training env: the exact simulator under Φ (or at its mean), the scaled task reward."""
    uncertainty = task.default_uncertainty()
    if cfg.method == "nominal":
        uncertainty = uncertainty.fixed_at_nominal()
    env = ProbabilisticEnv(task, uncertainty, batch_size=(cfg.env.num_envs,), device=device, seed=cfg.seed)
    transforms = Compose(
        RewardScaling(loc=0.0, scale=1.0 / task.reward_scale),
        StepCounter(cfg.env.max_steps),
        RewardSum(),
    )
    return TransformedEnv(env, transforms)


def run_baseline(cfg: DictConfig, run_dir: Path, recipe_task: str) -> dict[str, float]:
    """Runs one PPO baseline for ``recipe_task`` in ``run_dir``; returns the final metrics."""
    task, device = start_run(cfg, run_dir, recipe_task)
    t_start, clock = time.perf_counter(), Stopwatch()
    log.info("PPO '%s' on the exact env, %d real-simulator frames", cfg.method, cfg.collector.total_frames)
    train_env = make_exact_env(cfg, task, device)

    def epopt(batch, iteration):
        return None if iteration < cfg.epopt.warmup else worst_episodes(batch, cfg.epopt.epsilon)

    select = epopt if cfg.method == "epopt" else None
    actor = train_ppo(cfg, task, train_env, run_dir, device, name=cfg.method, clock=clock, select=select)
    if actor is None:
        return {}
    frames = float(training_frames(cfg))  # every training frame is a real-simulator transition
    return finish_run(cfg, task, actor, run_dir, t_start, {"transitions/training": frames, "train/frames": frames}, clock)
