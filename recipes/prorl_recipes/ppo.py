"""PPO for the recipes: the update built from the config, and the training loop with its
evaluations, logging and atomic checkpoints (PRO-RL and the baselines differ only in the env)."""
from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path

import torch
import tqdm
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.envs import TransformedEnv
from torchrl.record.loggers import generate_exp_name, get_logger

from torchrl_prorl._io import read_json, write_json
from torchrl_prorl.evaluation import run_episodes, summarize
from torchrl_prorl.policy import PolicyParts, make_policy, policy_transforms
from torchrl_prorl.tasks import Task
from torchrl_prorl.training import (
    PPO,
    collect,
    env_generators,
    load_checkpoint,
    rng_state,
    save_checkpoint,
    set_rng_state,
    staggered_reset,
)

from .run import Stopwatch, continue_clock, elapsed_s, network_settings, on_cpu, scalars

log = logging.getLogger("recipes")


def iterations(cfg: DictConfig) -> int:
    """The number of collected batches (and PPO updates) of the run."""
    return cfg.collector.total_frames // cfg.collector.frames_per_batch


def training_frames(cfg: DictConfig) -> int:
    """The frames the run collects: whole batches only."""
    return iterations(cfg) * cfg.collector.frames_per_batch


def make_ppo(cfg: DictConfig, models: PolicyParts, device) -> PPO:
    """The PPO update of ``models`` (actor, critic and auxiliary loss) with the config's loss
    and optimizer settings."""
    return PPO(
        models.actor,
        models.critic,
        auxiliary_loss=models.auxiliary_loss,
        frames_per_batch=cfg.collector.frames_per_batch,
        gamma=cfg.loss.gamma,
        gae_lambda=cfg.loss.gae_lambda,
        clip_epsilon=cfg.loss.clip_epsilon,
        entropy_coeff=cfg.loss.entropy_coeff,
        critic_coeff=cfg.loss.critic_coeff,
        loss_critic_type=cfg.loss.loss_critic_type,
        epochs=cfg.loss.ppo_epochs,
        advantage_each_epoch=cfg.loss.advantage_each_epoch,
        mini_batch_size=cfg.loss.mini_batch_size,
        lr=cfg.optim.lr,
        max_grad_norm=cfg.optim.max_grad_norm,
        anneal_lr=cfg.optim.anneal_lr,
        total_updates=iterations(cfg),
        device=device,
        compile=cfg.compile,
    )


def make_models(cfg: DictConfig, task: Task, device) -> PolicyParts:
    """The actor, the critic and the auxiliary loss of the config's policy kind and network,
    on ``device``."""
    actor, critic, auxiliary_loss = make_policy(task, **network_settings(cfg))
    # an auxiliary loss's modules are the actor's own, moved with it
    return PolicyParts(actor.to(device), critic.to(device), auxiliary_loss)


Selection = Callable[[TensorDictBase, int], "torch.Tensor | None"]


def _warn_constant_reward(data: TensorDictBase, iteration: int) -> None:
    """Logs a warning when a batch's rewards carry nothing to learn from: all one value, and
    either 0 or never cut short by a termination (a reliability of 0, or of 1 at every step of
    Pendulum, for a threshold never or always reached)."""
    low, high = torch.aminmax(data["next", "reward"])
    if low == high and (low == 0 or not data["next", "terminated"].any()):
        log.warning(
            "every reward of batch %d is %.4g: PPO learns nothing from it; a reliability of 0 "
            "or 1 at every step means a reliability.threshold never or always reached",
            iteration + 1, low.item(),
        )


def train_ppo(
    cfg: DictConfig,
    task: Task,
    train_env: TransformedEnv,
    models: PolicyParts,
    run_dir: Path,
    device: torch.device,
    *,
    name: str,
    clock: Stopwatch,
    select: Selection | None = None,
):
    """PPO of ``models`` (:func:`make_models`' actor, critic and auxiliary loss) on
    ``train_env``, with evaluations, logging and atomic checkpoints in ``run_dir``.

    Each iteration collects ``frames_per_batch / num_envs`` steps of every env with
    :func:`~torchrl_prorl.training.collect`; episodes run on across batches unless
    ``collector.reset_each_batch`` (EPOpt ranks whole episodes); ``collector.stagger`` spreads
    the first episodes over the horizon (:func:`~torchrl_prorl.training.staggered_reset`).
    ``select(batch, iteration)``
    may return a ``[B, T]`` mask of the frames an update trains on (EPOpt's episode
    selection); ``None`` trains on the whole batch. The env's own generators
    (:func:`~torchrl_prorl.training.env_generators`) are kept in the checkpoints with the env's
    carried tensordict. Time
    goes to ``clock`` under ``collect``, ``update`` and ``evaluation``. Returns the trained
    actor, or ``None`` when ``checkpoint.stop_after`` stopped the run early.
    """
    actor, critic, _ = models
    network = network_settings(cfg)
    generators = env_generators(train_env)  # the env's draws, kept in every checkpoint
    needs = policy_transforms(actor)
    if needs is not None:
        train_env.append_transform(needs)
    total = iterations(cfg)
    ppo = make_ppo(cfg, models, device)
    steps = cfg.collector.frames_per_batch // cfg.env.num_envs
    start_iter, carry = 0, None
    exp_name = generate_exp_name(name, cfg.logger.exp_name)
    checkpoint_path = run_dir / "checkpoint.pt"
    if cfg.resume:
        ckpt = load_checkpoint(checkpoint_path, expect={"task": task.name, "network": network})
        actor.load_state_dict(ckpt["actor"])
        critic.load_state_dict(ckpt["critic"])
        ppo.load_state_dict(ckpt["ppo"])
        set_rng_state(ckpt["rng"], *generators)
        start_iter, carry = ckpt["iteration"], ckpt["carry"]
        continue_clock(ckpt.get("elapsed_s", 0.0))
        exp_name = ckpt.get("exp_name", exp_name)  # log into the experiment the run continues
        log.info("resumed from iteration %d", start_iter)
    elif cfg.collector.stagger:
        # a generator of its own: the env's and the policy's draws stay an unstaggered run's
        carry = staggered_reset(train_env, torch.Generator().manual_seed(cfg.seed))

    logger = (
        get_logger(cfg.logger.backend, logger_name=str(run_dir / "logs"), experiment_name=exp_name)
        if cfg.logger.backend
        else None
    )
    history_path = run_dir / "eval_history.json"
    history: list[dict[str, float]] = []
    if cfg.resume and history_path.is_file():
        history = [h for h in read_json(history_path, "evaluation history") if h["iteration"] <= start_iter]
    pbar = tqdm.tqdm(total=total, initial=start_iter, desc="PPO iterations", disable=None)  # silent off a terminal
    stop = total
    if cfg.checkpoint.stop_after > 0:
        stop = min(total, start_iter + cfg.checkpoint.stop_after)
    surrogate = train_env.base_env.is_surrogate
    # logged when the checkpoint that holds them is written: after a crash the iterations since
    # the last checkpoint run again on resume, and each is logged once
    pending: list[tuple[dict[str, float], int]] = []
    for it in range(start_iter, stop):
        with clock("collect"):
            data, carry = collect(train_env, actor, steps, None if cfg.collector.reset_each_batch else carry)
        with clock("update"):
            mask = select(data, it) if select is not None else None
            stats = ppo.update(data, mask=mask)
        if it == start_iter:  # a threshold out of reach shows at once (later, success may)
            _warn_constant_reward(data, it)
        done = data["next", "done"]
        episode_reward = data["next", "episode_reward"][done]
        stats["train/episode_reward"] = episode_reward.mean().item() if episode_reward.numel() else float("nan")
        if mask is not None:
            stats["train/selected_fraction"] = mask.float().mean().item()
        if ("next", "task_reward") in data.keys(True):
            stats["train/task_reward"] = data["next", "task_reward"].mean().item()
        if surrogate:
            stats["train/surrogate_nonfinite"] = float(train_env.base_env.nonfinite_count)
        frames = (it + 1) * cfg.collector.frames_per_batch
        if (it + 1) % cfg.evaluation.every == 0 or it + 1 == total:
            with clock("evaluation"):
                evaluation = summarize(
                    run_episodes(
                        on_cpu(actor), task, episodes=cfg.evaluation.episodes, seed=cfg.seed + 1
                    ),
                    task,
                )
            stats.update(scalars("eval/", evaluation))
            history.append({"iteration": it + 1, "frames": frames, **scalars("", evaluation)})
            write_json(history, history_path, indent=1)
        pending.append((stats, frames))
        pbar.update(1)
        pbar.set_postfix({k: round(v, 3) for k, v in stats.items() if k.startswith(("train/episode", "eval/static"))})
        if (it + 1) % cfg.checkpoint.every == 0 or it + 1 in (stop, total):
            save_checkpoint(
                checkpoint_path,
                {
                    "iteration": it + 1,
                    "task": task.name,
                    "network": network,
                    "actor": actor.state_dict(),
                    "critic": critic.state_dict(),
                    "ppo": ppo.state_dict(),
                    "rng": rng_state(*generators),
                    "carry": carry,
                    "elapsed_s": elapsed_s(),
                    "exp_name": exp_name,
                },
            )
            for logged, step in pending if logger is not None else ():
                for key, value in logged.items():
                    logger.log_scalar(key, value, step=step)
            pending.clear()
    pbar.close()
    if stop < total:
        log.info("stopped after iteration %d of %d (checkpoint.stop_after); resume=true continues", stop, total)
        return None
    return actor
