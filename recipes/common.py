"""What every PPO recipe shares: config checks, run directories, the training loop, validation.

PRO-RL (``prorl/``) and the baselines (``baselines/``) differ only in the env they train on and
in which frames of a batch an update uses; both hand those to :func:`train_ppo` and
:func:`finish_run`. Their configs compose ``ppo/<task>.yaml`` for the settings they share.
"""
from __future__ import annotations

import contextlib
import copy
import json
import logging
import math
import time
from pathlib import Path
from typing import Any, Callable

import torch
import tqdm
from hydra import compose
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, ListConfig, OmegaConf
from tensordict import TensorDictBase
from torchrl.envs import TransformedEnv
from torchrl.record.loggers import generate_exp_name, get_logger

from torchrl_prorl import make_task
from torchrl_prorl.evaluation import (
    default_maps,
    plot_returns,
    plot_reward_map,
    plot_stabilisation,
    reward_map,
    run_episodes,
    summarize,
    validate,
)
from torchrl_prorl.history import check_window
from torchrl_prorl.policy import POLICIES, make_actor_critic, policy_transforms, save_policy
from torchrl_prorl.tasks import Task
from torchrl_prorl.training import PPO, collect, load_checkpoint, rng_state, save_checkpoint, set_rng_state

log = logging.getLogger("recipes")

RUN_MARKERS = ("checkpoint.pt", "metrics.json", "policy.pt")
# settings a resumed run may change: they do not alter the result
RESUMABLE = {"resume", "overwrite", "checkpoint.stop_after", "logger.backend"}


# -- configuration --------------------------------------------------------------------------


def default_config() -> DictConfig:
    """The running recipe's config as composed with no command-line override."""
    return compose(HydraConfig.get().job.config_name)


def check_config(cfg: DictConfig, defaults: DictConfig, prefix: str = "") -> None:
    """Raises at start for a key the defaults lack or a value of the wrong type."""
    for key, value in cfg.items():
        name = f"{prefix}{key}"
        if key == "hydra":
            continue
        if key not in defaults:
            raise ValueError(f"unknown config key {name!r}")
        default = defaults[key]
        if isinstance(default, DictConfig):
            if not isinstance(value, DictConfig):
                raise TypeError(f"config {name!r} must be a group, got {value!r}")
            check_config(value, default, prefix=f"{name}.")
        elif isinstance(default, ListConfig):
            if not isinstance(value, ListConfig) or not all(isinstance(v, int) for v in value):
                raise TypeError(f"config {name!r} must be a list of ints, got {value!r}")
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                raise TypeError(f"config {name!r} must be true or false, got {value!r}")
        elif isinstance(default, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise TypeError(f"config {name!r} must be a number, got {value!r}")
        elif isinstance(default, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise TypeError(f"config {name!r} must be an integer, got {value!r}")
        elif isinstance(default, str) and not isinstance(value, str):
            raise TypeError(f"config {name!r} must be a string, got {value!r}")


def _flat(cfg: DictConfig, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in cfg.items():
        if key == "hydra":
            continue
        if isinstance(value, DictConfig):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = OmegaConf.to_container(value) if isinstance(value, ListConfig) else value
    return out


def prepare_run_dir(run_dir: Path, cfg: DictConfig) -> None:
    """Refuses to reuse a directory that holds another run, unless resuming or overwriting."""
    existing = [m for m in RUN_MARKERS if (run_dir / m).exists()]
    if cfg.resume:
        if not (run_dir / "checkpoint.pt").is_file():
            raise FileNotFoundError(
                f"resume=true but {str(run_dir)!r} holds no checkpoint.pt; nothing to resume"
            )
        saved, now = (_flat(OmegaConf.load(run_dir / "config.yaml")), _flat(cfg))
        changed = sorted(k for k in saved.keys() | now.keys() if saved.get(k) != now.get(k) and k not in RESUMABLE)
        if changed:
            raise ValueError(f"resume=true with settings that differ from the run's config.yaml: {changed}")
        return
    if existing and not cfg.overwrite:
        raise FileExistsError(
            f"{str(run_dir)!r} already holds a run ({', '.join(existing)}); pass resume=true to "
            "continue it, overwrite=true to replace it, or choose another hydra.run.dir"
        )


def check_ppo_settings(cfg: DictConfig) -> None:
    """Raises at start for PPO settings that make no run (before any data is drawn)."""
    if cfg.policy.kind not in POLICIES:
        raise ValueError(f"policy.kind must be one of {POLICIES}, got {cfg.policy.kind!r}")
    check_window(cfg.policy.window)
    if cfg.env.num_envs < 1 or cfg.collector.frames_per_batch % cfg.env.num_envs:
        raise ValueError(
            f"collector.frames_per_batch ({cfg.collector.frames_per_batch}) must be a multiple of "
            f"env.num_envs ({cfg.env.num_envs}): every env steps frames_per_batch / num_envs times"
        )


def start_run(
    cfg: DictConfig, run_dir: Path, defaults: DictConfig, check: Callable[[DictConfig], None] | None = None
) -> tuple[Task, torch.device]:
    """Checks the config (its types, then ``check``'s rules) and the run directory, saves the
    config, seeds; returns the task."""
    check_config(cfg, defaults)
    if check is not None:
        check(cfg)
    prepare_run_dir(run_dir, cfg)
    OmegaConf.save(cfg, run_dir / "config.yaml", resolve=True)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    return make_task(cfg.task), torch.device(cfg.device)


def _on_cpu(module: torch.nn.Module) -> torch.nn.Module:
    """The module itself on CPU, else a CPU copy (validation runs on the CPU simulators)."""
    devices = {p.device.type for p in module.parameters()}
    return module if devices <= {"cpu"} else copy.deepcopy(module).cpu()


def _scalars(prefix: str, metrics: dict[str, Any]) -> dict[str, float]:
    return {
        f"{prefix}{k}": float(v)
        for k, v in metrics.items()
        if isinstance(v, (int, float)) and math.isfinite(float(v))
    }


# -- training -------------------------------------------------------------------------------


def network_settings(cfg: DictConfig) -> dict[str, Any]:
    return {
        "hidden": list(cfg.network.hidden),
        "activation": cfg.network.activation,
        "shared": cfg.network.shared,
        "critic_params": cfg.network.critic_params,
        "policy": cfg.policy.kind,
        "window": cfg.policy.window,
    }


def iterations(cfg: DictConfig) -> int:
    """The number of collected batches (and PPO updates) of the run."""
    return cfg.collector.total_frames // cfg.collector.frames_per_batch


def training_frames(cfg: DictConfig) -> int:
    """The frames the run collects: whole batches only."""
    return iterations(cfg) * cfg.collector.frames_per_batch


def make_ppo(cfg: DictConfig, actor, critic, device) -> PPO:
    return PPO(
        actor,
        critic,
        frames_per_batch=cfg.collector.frames_per_batch,
        gamma=cfg.loss.gamma,
        gae_lambda=cfg.loss.gae_lambda,
        clip_epsilon=cfg.loss.clip_epsilon,
        entropy_coeff=cfg.loss.entropy_coeff,
        critic_coeff=cfg.loss.critic_coeff,
        loss_critic_type=cfg.loss.loss_critic_type,
        epochs=cfg.loss.ppo_epochs,
        mini_batch_size=cfg.loss.mini_batch_size,
        lr=cfg.optim.lr,
        max_grad_norm=cfg.optim.max_grad_norm,
        anneal_lr=cfg.optim.anneal_lr,
        total_updates=iterations(cfg),
        device=device,
    )


Selection = Callable[[TensorDictBase, int], "torch.Tensor | None"]


class Stopwatch:
    """Seconds spent in each named stage of a run, summed over its entries."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    @contextlib.contextmanager
    def __call__(self, stage: str):
        start = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[stage] = self.seconds.get(stage, 0.0) + time.perf_counter() - start

    def metrics(self) -> dict[str, float]:
        return {f"time/{stage}_s": s for stage, s in self.seconds.items()}


def train_ppo(
    cfg: DictConfig,
    task: Task,
    train_env: TransformedEnv,
    generators: tuple[torch.Generator, ...],
    run_dir: Path,
    device: torch.device,
    *,
    name: str,
    clock: Stopwatch,
    select: Selection | None = None,
):
    """PPO on ``train_env``, with evaluations, logging and atomic checkpoints in ``run_dir``.

    Each iteration collects ``frames_per_batch / num_envs`` steps of every env with
    :func:`~torchrl_prorl.training.collect`; episodes run on across batches unless
    ``collector.reset_each_batch`` (EPOpt ranks whole episodes). ``select(batch, iteration)``
    may return a ``[B, T]`` mask of the frames an update trains on (EPOpt's episode
    selection); ``None`` trains on the whole batch. ``generators`` are the env's own
    generators, whose states the checkpoints keep with the env's carried tensordict. Time
    goes to ``clock`` under ``collect``, ``update`` and ``evaluation``. Returns the trained
    actor, or ``None`` when ``checkpoint.stop_after`` stopped the run early.
    """
    actor, critic = make_actor_critic(task, **network_settings(cfg))
    actor, critic = actor.to(device), critic.to(device)
    needs = policy_transforms(actor)
    if needs is not None:
        train_env.append_transform(needs)
    total = iterations(cfg)
    ppo = make_ppo(cfg, actor, critic, device)
    steps = cfg.collector.frames_per_batch // cfg.env.num_envs
    start_iter, carry = 0, None
    checkpoint_path = run_dir / "checkpoint.pt"
    if cfg.resume:
        ckpt = load_checkpoint(checkpoint_path)
        actor.load_state_dict(ckpt["actor"])
        critic.load_state_dict(ckpt["critic"])
        ppo.load_state_dict(ckpt["ppo"])
        set_rng_state(ckpt["rng"], *generators)
        start_iter, carry = ckpt["iteration"], ckpt["carry"]
        log.info("resumed from iteration %d", start_iter)

    exp_name = generate_exp_name(name, cfg.logger.exp_name)
    logger = get_logger(cfg.logger.backend, logger_name=str(run_dir / "logs"), experiment_name=exp_name) if cfg.logger.backend else None
    history_path = run_dir / "eval_history.json"
    history: list[dict[str, float]] = []
    if cfg.resume and history_path.is_file():
        history = [h for h in json.loads(history_path.read_text()) if h["iteration"] <= start_iter]
    pbar = tqdm.tqdm(total=total, initial=start_iter, desc="PPO iterations", disable=None)  # silent off a terminal
    stop = total
    if cfg.checkpoint.stop_after > 0:
        stop = min(total, start_iter + cfg.checkpoint.stop_after)
    surrogate = hasattr(train_env.base_env, "nonfinite_count")
    for it in range(start_iter, stop):
        with clock("collect"):
            data, carry = collect(train_env, actor, steps, None if cfg.collector.reset_each_batch else carry)
        with clock("update"):
            mask = select(data, it) if select is not None else None
            stats = ppo.update(data, mask=mask)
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
                evaluation = summarize(run_episodes(_on_cpu(actor), task, episodes=cfg.evaluation.episodes, seed=cfg.seed + 1), task)
            stats.update(_scalars("eval/", evaluation))
            history.append({"iteration": it + 1, "frames": frames, **_scalars("", evaluation)})
            history_path.write_text(json.dumps(history, indent=1))
        if logger is not None:
            for key, value in stats.items():
                logger.log_scalar(key, value, step=frames)
        pbar.update(1)
        pbar.set_postfix({k: round(v, 3) for k, v in stats.items() if k.startswith(("train/episode", "eval/static"))})
        if (it + 1) % cfg.checkpoint.every == 0 or it + 1 in (stop, total):
            save_checkpoint(
                checkpoint_path,
                {
                    "iteration": it + 1,
                    "actor": actor.state_dict(),
                    "critic": critic.state_dict(),
                    "ppo": ppo.state_dict(),
                    "rng": rng_state(*generators),
                    "carry": carry,
                },
            )
    pbar.close()
    if stop < total:
        log.info("stopped after iteration %d of %d (checkpoint.stop_after); resume=true continues", stop, total)
        return None
    return actor


# -- validation -----------------------------------------------------------------------------


def final_validation(actor, task, cfg: DictConfig, run_dir: Path, *, gym: bool = True) -> dict[str, float]:
    """Static, drift and abrupt checks, gymnasium (unless ``gym=False``), maps, plots."""
    n = cfg.evaluation.final_episodes
    checks = [("static", cfg.evaluation.episodes)] + [(v, n) for v in ("static", "drift", "abrupt")]
    seed = cfg.seed + 2
    gym_episodes = cfg.evaluation.gym_episodes if gym else 0
    metrics = validate(actor, task, checks=checks, gym_episodes=gym_episodes, seed=seed)
    episodes = run_episodes(actor, task, episodes=n, seed=seed + 1)  # the static_{n} check again
    plot_returns(episodes, task, run_dir / "returns.png")
    if task.name == "pendulum":
        plot_stabilisation(episodes, task, run_dir / "stabilisation.png")
    for x, y in default_maps(task):
        grid = reward_map(
            actor, task, x, y, n=cfg.evaluation.map_size,
            episodes_per_cell=cfg.evaluation.map_episodes_per_cell, seed=seed,
        )
        metrics[f"map_{x}_{y}/fraction_passing"] = grid.fraction_passing
        plot_reward_map(grid, run_dir / f"map_{x}_{y}.png")
    return metrics


def finish_run(
    cfg: DictConfig, task: Task, actor, run_dir: Path, t_start: float, extra: dict[str, float],
    clock: Stopwatch,
) -> dict[str, float]:
    """Saves the policy, validates it, writes ``metrics.json``; returns the metrics.

    ``extra`` adds the recipe's own figures: its real-simulator transitions, its frames.
    ``clock``'s stage times go in as ``time/<stage>_s``, with ``time/validation_s``.
    """
    train_time = time.perf_counter() - t_start
    log.info("validation on the exact simulator and on gymnasium")
    save_policy(run_dir / "policy.pt", actor, task, **network_settings(cfg))
    with clock("validation"):
        metrics = final_validation(_on_cpu(actor), task, cfg, run_dir)
    metrics.update(extra)
    metrics.update(clock.metrics())
    metrics["time/train_s"] = train_time
    metrics["time/total_s"] = time.perf_counter() - t_start
    metrics = _scalars("", metrics)
    (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=1, sort_keys=True))
    return metrics


def print_report(metrics: dict[str, float], name: str, run_dir: Path) -> None:
    """The short human-readable summary at the end of a run (every figure is in metrics.json)."""
    print(f"\n{name}: results in {run_dir}")
    if not metrics:
        print("  stopped early (checkpoint.stop_after); continue with resume=true")
        return
    checks = sorted({k.split("/")[0] for k in metrics if k.endswith("/success_rate")})
    print(f"  {'check':<22}{'success':>9}{'return mean':>13}{'p5':>9}{'min':>9}")
    for c in checks:
        m = lambda key: metrics.get(f"{c}/{key}", float("nan"))  # noqa: E731
        print(f"  {c:<22}{m('success_rate'):>9.3f}{m('return_mean'):>13.1f}{m('return_p5'):>9.1f}{m('return_min'):>9.1f}")
    for key in sorted(k for k in metrics if k.startswith("map_")):
        print(f"  {key:<40}{metrics[key]:>9.3f}")
    for key in sorted(k for k in metrics if k.startswith(("certificate/reliability", "surrogate/", "transitions", "time/"))):
        print(f"  {key:<40}{metrics[key]:>9.4g}")
