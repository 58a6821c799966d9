"""The PRO-RL recipe: LHS data → surrogate → PPO on the reliability reward → validation.

``cartpole.py`` and ``pendulum.py`` are its Hydra entry points, each with its YAML config.
"""
from __future__ import annotations

import copy
import json
import logging
import math
import time
from pathlib import Path
from typing import Any

import torch
import tqdm
from omegaconf import DictConfig, ListConfig, OmegaConf
from torchrl.collectors import Collector
from torchrl.envs import Compose, RewardSum, StepCounter, TransformedEnv
from torchrl.record.loggers import generate_exp_name, get_logger

from torchrl_prorl import (
    DynamicsModel,
    ReliabilityTransform,
    SurrogateEnv,
    make_task,
)
from torchrl_prorl.data import SOURCES, load_buffer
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
from torchrl_prorl.policy import make_actor_critic, save_policy
from torchrl_prorl.training import PPO, load_checkpoint, rng_state, save_checkpoint, set_rng_state
from torchrl_prorl.transforms import RewardShaping

log = logging.getLogger("prorl")

RUN_MARKERS = ("checkpoint.pt", "metrics.json", "policy.pt")
# settings a resumed run may change: they do not alter the result
RESUMABLE = {"resume", "overwrite", "checkpoint.stop_after", "logger.backend"}


# -- configuration --------------------------------------------------------------------------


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


# -- the pipeline's parts -------------------------------------------------------------------


def make_dataset(cfg: DictConfig, task, run_dir: Path):
    """Stage 1: the real-simulator transitions, saved in the run directory (reused on resume)."""
    path = run_dir / "data"
    if cfg.resume and path.exists():
        return load_buffer(path)
    if cfg.data.source not in SOURCES:
        raise ValueError(f"data.source must be one of {sorted(SOURCES)}, got {cfg.data.source!r}")
    source = SOURCES[cfg.data.source](task, seed=cfg.seed)
    return source.make_buffer(cfg.data.n, path, overwrite=True, progress=True)


def make_surrogate(cfg: DictConfig, task, buffer, run_dir: Path, device) -> tuple[DynamicsModel, dict]:
    """Stage 2: the dynamics network, trained on the data (reused on resume)."""
    path = run_dir / "surrogate.pt"
    if cfg.resume and path.exists():
        model = DynamicsModel.load(path, task)
        return model.to(device), json.loads((run_dir / "surrogate.json").read_text())
    model = DynamicsModel(task, hidden=tuple(cfg.surrogate.hidden), activation=cfg.surrogate.activation)
    report = model.fit(
        buffer,
        epochs=cfg.surrogate.epochs,
        batch_size=cfg.surrogate.batch_size,
        lr=cfg.surrogate.lr,
        weight_decay=cfg.surrogate.weight_decay,
        schedule=cfg.surrogate.schedule,
        holdout=cfg.surrogate.holdout,
        seed=cfg.seed,
        progress=True,
    )
    model.save(path)
    stats = {f"surrogate/nrmse_{n}": float(v) for n, v in report.nrmse.items()}
    (run_dir / "surrogate.json").write_text(json.dumps(stats, indent=1))
    return model.to(device), stats


def make_train_env(cfg: DictConfig, task, model: DynamicsModel, device) -> TransformedEnv:
    """Stage 3's env: the surrogate, the reliability reward, a step limit and episode sums."""
    env = SurrogateEnv(
        model,
        batch_size=(cfg.env.num_envs,),
        num_realizations=cfg.env.num_realizations,
        hold_realizations=cfg.env.hold_realizations,
        device=device,
        seed=cfg.seed,
    )
    transforms = [
        ReliabilityTransform(
            task.threshold,
            estimator=cfg.reliability.estimator,
            next_state=cfg.reliability.next_state,
            bandwidth=cfg.reliability.bandwidth,
            seed=cfg.seed,
        )
    ]
    if cfg.reliability.shaping:
        transforms.append(RewardShaping(cfg.reliability.shaping, scale=task.reward_scale))
    transforms += [StepCounter(cfg.env.max_steps), RewardSum()]
    return TransformedEnv(env, Compose(*transforms))


def _generators(env: TransformedEnv) -> tuple[torch.Generator, ...]:
    """The generators whose states a checkpoint keeps: the surrogate's and the transform's."""
    return env.base_env.rng, env.transform[0].generator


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


# -- the recipe -----------------------------------------------------------------------------


def run_prorl(cfg: DictConfig, run_dir: Path, defaults: DictConfig) -> dict[str, float]:
    """Runs the whole PRO-RL recipe in ``run_dir``; returns the final metrics."""
    check_config(cfg, defaults)
    prepare_run_dir(run_dir, cfg)
    OmegaConf.save(cfg, run_dir / "config.yaml", resolve=True)
    device = torch.device(cfg.device)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    task = make_task(cfg.task)
    t_start = time.perf_counter()

    log.info("stage 1/4: %d real-simulator transitions (%s)", cfg.data.n, cfg.data.source)
    buffer = make_dataset(cfg, task, run_dir)
    log.info("stage 2/4: surrogate training (%d epochs, batch %d)", cfg.surrogate.epochs, cfg.surrogate.batch_size)
    model, surrogate_stats = make_surrogate(cfg, task, buffer, run_dir, device)
    log.info("surrogate held-out normalised RMSE: %s", {k.split("_", 1)[1]: round(v, 4) for k, v in surrogate_stats.items()})

    log.info("stage 3/4: PPO on the surrogate, K=%d realizations per step", cfg.env.num_realizations)
    network = {"hidden": list(cfg.network.hidden), "activation": cfg.network.activation, "shared": cfg.network.shared}
    actor, critic = make_actor_critic(task, **network)
    actor, critic = actor.to(device), critic.to(device)
    train_env = make_train_env(cfg, task, model, device)
    iterations = cfg.collector.total_frames // cfg.collector.frames_per_batch
    ppo = PPO(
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
        total_updates=iterations,
        device=device,
    )
    collector = Collector(
        train_env,
        actor,
        frames_per_batch=cfg.collector.frames_per_batch,
        total_frames=-1,
        reset_at_each_iter=True,
        device=device,
        auto_register_policy_transforms=False,
    )
    start_iter = 0
    checkpoint_path = run_dir / "checkpoint.pt"
    if cfg.resume:
        ckpt = load_checkpoint(checkpoint_path)
        actor.load_state_dict(ckpt["actor"])
        critic.load_state_dict(ckpt["critic"])
        ppo.load_state_dict(ckpt["ppo"])
        set_rng_state(ckpt["rng"], *_generators(train_env))
        start_iter = ckpt["iteration"]
        log.info("resumed from iteration %d", start_iter)

    exp_name = generate_exp_name("PRO-RL", cfg.logger.exp_name)
    logger = get_logger(cfg.logger.backend, logger_name=str(run_dir / "logs"), experiment_name=exp_name) if cfg.logger.backend else None
    history_path = run_dir / "eval_history.json"
    history: list[dict[str, float]] = []
    if cfg.resume and history_path.is_file():
        history = [h for h in json.loads(history_path.read_text()) if h["iteration"] <= start_iter]
    pbar = tqdm.tqdm(total=iterations, initial=start_iter, desc="PPO iterations")
    data_iter = iter(collector)
    stop = iterations
    if cfg.checkpoint.stop_after > 0:
        stop = min(iterations, start_iter + cfg.checkpoint.stop_after)
    for it in range(start_iter, stop):
        data = next(data_iter)
        torch.set_num_threads(cfg.threads)
        stats = ppo.update(data)
        done = data["next", "done"]
        episode_rel = data["next", "episode_reward"][done]
        stats["train/episode_reliability"] = episode_rel.mean().item() if episode_rel.numel() else float("nan")
        stats["train/task_reward"] = data["next", "task_reward"].mean().item()
        stats["train/surrogate_nonfinite"] = float(train_env.base_env.nonfinite_count)
        frames = (it + 1) * cfg.collector.frames_per_batch
        if (it + 1) % cfg.evaluation.every == 0 or it + 1 == iterations:
            evaluation = summarize(run_episodes(_on_cpu(actor), task, episodes=cfg.evaluation.episodes, seed=cfg.seed + 1), task)
            stats.update(_scalars("eval/", evaluation))
            history.append({"iteration": it + 1, "frames": frames, **_scalars("", evaluation)})
            history_path.write_text(json.dumps(history, indent=1))
        if logger is not None:
            for key, value in stats.items():
                logger.log_scalar(key, value, step=frames)
        pbar.update(1)
        pbar.set_postfix({k: round(v, 3) for k, v in stats.items() if k.startswith(("train/episode", "eval/static"))})
        if (it + 1) % cfg.checkpoint.every == 0 or it + 1 in (stop, iterations):
            save_checkpoint(
                checkpoint_path,
                {
                    "iteration": it + 1,
                    "actor": actor.state_dict(),
                    "critic": critic.state_dict(),
                    "ppo": ppo.state_dict(),
                    "rng": rng_state(*_generators(train_env)),
                },
            )
    pbar.close()
    collector.shutdown()
    torch.set_num_threads(cfg.threads)
    train_time = time.perf_counter() - t_start
    if stop < iterations:
        log.info("stopped after iteration %d of %d (checkpoint.stop_after); resume=true continues", stop, iterations)
        return {}

    log.info("stage 4/4: validation on the exact simulator and on gymnasium")
    save_policy(run_dir / "policy.pt", actor, task, **network)
    metrics = final_validation(_on_cpu(actor), task, cfg, run_dir)
    metrics.update(surrogate_stats)
    metrics["transitions/lhs"] = float(cfg.data.n)
    metrics["time/train_s"] = train_time
    metrics["time/total_s"] = time.perf_counter() - t_start
    metrics["train/frames"] = float(iterations * cfg.collector.frames_per_batch)
    metrics = _scalars("", metrics)
    (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=1, sort_keys=True))
    return metrics


def final_validation(actor, task, cfg: DictConfig, run_dir: Path) -> dict[str, float]:
    """Stage 4: static, drift and abrupt checks, gymnasium, reward maps, certificate, plots."""
    n = cfg.evaluation.final_episodes
    checks = [("static", cfg.evaluation.episodes)] + [(v, n) for v in ("static", "drift", "abrupt")]
    seed = cfg.seed + 2
    metrics = validate(actor, task, checks=checks, gym_episodes=cfg.evaluation.gym_episodes, seed=seed)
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


def print_report(metrics: dict[str, float], task_name: str, run_dir: Path) -> None:
    """The short human-readable summary at the end of a run (every figure is in metrics.json)."""
    print(f"\nPRO-RL {task_name}: results in {run_dir}")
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
