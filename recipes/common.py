"""What every PPO recipe shares: config checks, run directories, the training loop, validation.

PRO-RL (``prorl/``) and the baselines (``baselines/``) differ only in the env they train on and
in which frames of a batch an update uses; both hand those to :func:`train_ppo` and
:func:`finish_run`. Their configs compose ``ppo/<task>.yaml`` for the settings they share.
"""
from __future__ import annotations

import contextlib
import copy
import fcntl
import json
import logging
import math
import os
import shutil
import time
from pathlib import Path
from typing import IO, Any, Callable

import torch
import tqdm
from hydra import compose
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, ListConfig, OmegaConf
from tensordict import TensorDictBase
from torchrl.envs import TransformedEnv
from torchrl.record.loggers import generate_exp_name, get_logger

from torchrl_prorl import make_task
from torchrl_prorl.data import SOURCES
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
from torchrl_prorl.models.dynamics import ACTIVATIONS as SURROGATE_ACTIVATIONS
from torchrl_prorl.models.dynamics import SCHEDULES
from torchrl_prorl.policy import ACTIVATIONS, POLICIES, make_actor_critic, policy_transforms, save_policy
from torchrl_prorl.tasks import TASKS, Task
from torchrl_prorl.training import PPO, collect, load_checkpoint, rng_state, save_checkpoint, set_rng_state
from torchrl_prorl.transforms.kde import BANDWIDTH_RULES
from torchrl_prorl.transforms.reliability import ESTIMATORS, NEXT_STATE_RULES

log = logging.getLogger("recipes")

RUN_MARKERS = ("checkpoint.pt", "metrics.json", "policy.pt")
# what overwrite=true removes: the markers and everything resume=true would read back
RUN_OUTPUTS = (*RUN_MARKERS, "eval_history.json", "surrogate.pt", "surrogate.json", "data")
# settings a resumed run may change: they do not alter the result
RESUMABLE = {"resume", "overwrite", "checkpoint.stop_after", "logger.backend"}
# This process's run: the lock on its directory (held until the process exits) and its clock,
# which counts the time of the invocations a resumed run continues (time/train_s).
_RUN: dict[str, Any] = {}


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


def _at_least(low: float) -> tuple[Callable[[Any], bool], str]:
    return (lambda v: v >= low), f">= {low}"


def _above(low: float) -> tuple[Callable[[Any], bool], str]:
    return (lambda v: math.isfinite(v) and v > low), f"finite and > {low}"


def _within(
    low: float, high: float, *, open_low: bool = False
) -> tuple[Callable[[Any], bool], str]:
    if open_low:
        return (lambda v: low < v <= high), f"in ({low}, {high}]"
    return (lambda v: low <= v <= high), f"in [{low}, {high}]"


def _one_of(choices) -> tuple[Callable[[Any], bool], str]:
    choices = tuple(choices)
    return (lambda v: v in choices), f"one of {list(choices)}"


_FINITE = ((lambda v: math.isfinite(v)), "finite")
_WIDTHS = (
    (lambda v: len(v) >= 1 and all(w >= 1 for w in v)),
    "a non-empty list of layer widths >= 1",
)

#: What each recipe setting allows; a rule applies where the recipe's config has the key.
SETTINGS = {
    "task": _one_of(sorted(TASKS)),
    "seed": _at_least(0),
    "threads": _at_least(1),
    "env.num_envs": _at_least(1),
    "env.max_steps": _at_least(1),
    "env.num_realizations": _at_least(1),
    "env.realization_spread": ((lambda v: math.isfinite(v) and v >= 0), "null or finite and >= 0"),
    "policy.kind": _one_of(POLICIES),
    "policy.window": _at_least(1),
    "data.n": _at_least(3),
    "data.source": _one_of(sorted(SOURCES)),
    "surrogate.hidden": _WIDTHS,
    "surrogate.activation": _one_of(SURROGATE_ACTIVATIONS),
    "surrogate.epochs": _at_least(1),
    "surrogate.batch_size": _at_least(1),
    "surrogate.lr": _above(0),
    "surrogate.weight_decay": _at_least(0),
    "surrogate.schedule": _one_of(SCHEDULES),
    "surrogate.holdout": ((lambda v: 0 < v < 1), "in (0, 1)"),
    "reliability.threshold": _FINITE,
    "reliability.estimator": _one_of(ESTIMATORS),
    "reliability.next_state": _one_of(NEXT_STATE_RULES),
    "reliability.bandwidth": _one_of(BANDWIDTH_RULES),
    "reliability.shaping": _FINITE,
    "reliability.weight": _FINITE,
    "network.hidden": _WIDTHS,
    "network.activation": _one_of(ACTIVATIONS),
    "collector.frames_per_batch": _at_least(1),
    "collector.total_frames": _at_least(1),
    "collector.init_random_frames": _at_least(0),
    "buffer.size": _at_least(1),
    "loss.gamma": _within(0, 1, open_low=True),
    "loss.gae_lambda": _within(0, 1),
    "loss.clip_epsilon": _above(0),
    "loss.ppo_epochs": _at_least(1),
    "loss.mini_batch_size": _at_least(1),
    "loss.entropy_coeff": _at_least(0),
    "loss.critic_coeff": _at_least(0),
    "loss.loss_critic_type": _one_of(("l1", "l2", "smooth_l1")),
    "loss.loss_function": _one_of(("l1", "l2", "smooth_l1")),
    "loss.num_qvalue_nets": _at_least(1),
    "loss.alpha_init": _above(0),
    "optim.lr": _above(0),
    "optim.max_grad_norm": _above(0),
    "optim.batch_size": _at_least(1),
    "optim.updates_per_batch": _at_least(1),
    "target_update.tau": _within(0, 1, open_low=True),
    "checkpoint.every": _at_least(1),
    "checkpoint.stop_after": _at_least(0),
    "evaluation.every": _at_least(1),
    "evaluation.episodes": _at_least(1),
    "evaluation.final_episodes": _at_least(1),
    "evaluation.gym_episodes": _at_least(0),
    "evaluation.map_size": _at_least(2),
    "evaluation.map_episodes_per_cell": _at_least(1),
    "logger.backend": _one_of(("", "csv", "tensorboard", "wandb")),
}


def check_settings(cfg: DictConfig) -> None:
    """Raises at start, before any data is drawn, for a setting that makes no valid run.

    Each value must satisfy its rule in :data:`SETTINGS`, and the settings must agree with
    each other: whole batches, minibatches within a batch, a final validation distinct from
    the periodic one, an available device.
    """
    for key, (allowed, text) in SETTINGS.items():
        value = OmegaConf.select(cfg, key)
        if value is not None and not allowed(value):
            raise ValueError(f"config {key!r} must be {text}, got {value!r}")
    collector = cfg.get("collector")
    if collector is not None and collector.frames_per_batch % cfg.env.num_envs:
        raise ValueError(
            f"config 'collector.frames_per_batch' must be a multiple of 'env.num_envs' "
            f"({cfg.env.num_envs}): every env steps frames_per_batch / num_envs times a batch, "
            f"got {collector.frames_per_batch}"
        )
    if OmegaConf.select(cfg, "env.realization_spread") is not None and cfg.env.hold_realizations:
        raise ValueError(
            "config 'env.realization_spread' draws the realizations around the episode's φ at "
            "every step: it needs 'env.hold_realizations' false, got true"
        )
    if collector is not None and collector.total_frames % collector.frames_per_batch:
        raise ValueError(
            f"config 'collector.total_frames' must be a multiple of 'collector.frames_per_batch' "
            f"({collector.frames_per_batch}): a run collects whole batches, "
            f"got {collector.total_frames}"
        )
    mini = OmegaConf.select(cfg, "loss.mini_batch_size")
    if mini is not None and mini > collector.frames_per_batch:
        raise ValueError(
            f"config 'loss.mini_batch_size' must be <= 'collector.frames_per_batch' "
            f"({collector.frames_per_batch}), got {mini}"
        )
    steps = collector.frames_per_batch // cfg.env.num_envs if collector is not None else 0
    if OmegaConf.select(cfg, "policy.kind") == "recurrent" and mini % steps:
        raise ValueError(
            f"config 'loss.mini_batch_size' must be a multiple of the steps of a batch "
            f"(frames_per_batch / num_envs = {steps}) with policy.kind recurrent: its "
            f"minibatches are whole env rows, got {mini}"
        )
    evaluation = cfg.get("evaluation")
    if evaluation is not None and evaluation.final_episodes == evaluation.episodes:
        raise ValueError(
            f"config 'evaluation.final_episodes' must differ from 'evaluation.episodes' "
            f"({evaluation.episodes}): both name a static check, got {evaluation.final_episodes}"
        )
    if "device" in cfg:
        try:
            device = torch.device(cfg.device)
        except RuntimeError as err:
            raise ValueError(f"config 'device' must be a torch device, got {cfg.device!r}") from err
        if device.type == "cuda" and not torch.cuda.is_available():
            raise ValueError(
                f"config 'device' is {cfg.device!r} but this machine has no CUDA device"
            )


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


def lock_run_dir(run_dir: Path) -> IO:
    """Takes the exclusive lock of ``run_dir`` (``.lock``), held until the file is closed or
    the process ends (a killed process releases it); raises if another run holds it."""
    run_dir.mkdir(parents=True, exist_ok=True)
    lock = open(run_dir / ".lock", "a")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError as err:
        lock.close()
        raise RuntimeError(
            f"another run is using {str(run_dir)!r} (it holds {str(run_dir / '.lock')!r}); wait "
            "for it to end or choose another hydra.run.dir"
        ) from err
    return lock


def prepare_run_dir(run_dir: Path, cfg: DictConfig) -> None:
    """Refuses to reuse a directory that holds another run, unless resuming or overwriting;
    overwriting removes the other run's outputs first, so that nothing of it is resumed."""
    if not os.access(run_dir, os.W_OK):
        raise PermissionError(f"the run directory {str(run_dir)!r} is not writable")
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
    if existing:
        for name in RUN_OUTPUTS:
            path = run_dir / name
            if (path / "metadata.json").is_file():  # a dataset directory
                shutil.rmtree(path)
            elif path.is_file():
                path.unlink()


def start_run(cfg: DictConfig, run_dir: Path, defaults: DictConfig) -> tuple[Task, torch.device]:
    """Checks the config and the run directory, locks and prepares it, saves the config,
    seeds; returns the task."""
    check_config(cfg, defaults)
    if cfg.task != defaults.task:
        raise ValueError(
            f"task={cfg.task!r} given to the {defaults.task} recipe, whose settings (threshold, "
            f"PPO, network) are {defaults.task}'s: run the {cfg.task} recipe instead"
        )
    check_settings(cfg)
    _RUN.update(lock=lock_run_dir(run_dir), t_start=time.perf_counter(), resumed_s=0.0)
    prepare_run_dir(run_dir, cfg)
    OmegaConf.save(cfg, run_dir / "config.yaml", resolve=True)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    return make_task(cfg.task), torch.device(cfg.device)


def elapsed_s() -> float:
    """Seconds since the run started, its earlier invocations included when it was resumed."""
    return _RUN["resumed_s"] + time.perf_counter() - _RUN["t_start"]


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
    """The keyword arguments of ``make_actor_critic`` (and ``save_policy``) the config sets."""
    settings = {"hidden": list(cfg.network.hidden), "activation": cfg.network.activation, "shared": cfg.network.shared}
    if "policy" in cfg:  # the PPO recipes' policy class and critic (SAC builds its own critics)
        settings.update(critic_params=cfg.network.critic_params, policy=cfg.policy.kind, window=cfg.policy.window)
    return settings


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
    exp_name = generate_exp_name(name, cfg.logger.exp_name)
    checkpoint_path = run_dir / "checkpoint.pt"
    if cfg.resume:
        ckpt = load_checkpoint(checkpoint_path)
        actor.load_state_dict(ckpt["actor"])
        critic.load_state_dict(ckpt["critic"])
        ppo.load_state_dict(ckpt["ppo"])
        set_rng_state(ckpt["rng"], *generators)
        start_iter, carry = ckpt["iteration"], ckpt["carry"]
        _RUN["resumed_s"] = ckpt.get("elapsed_s", 0.0)
        exp_name = ckpt.get("exp_name", exp_name)  # log into the experiment the run continues
        log.info("resumed from iteration %d", start_iter)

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
    # logged when the checkpoint that holds them is written: after a crash the iterations since
    # the last checkpoint run again on resume, and each is logged once
    pending: list[tuple[dict[str, float], int]] = []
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
        pending.append((stats, frames))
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
    ``clock``'s stage times (this invocation's) go in as ``time/<stage>_s``. The
    times of a resumed run include those of the invocations it continues.
    """
    resumed = _RUN.get("resumed_s", 0.0)  # the invocations before a resume
    train_time = resumed + time.perf_counter() - t_start
    log.info("validation on the exact simulator and on gymnasium")
    save_policy(run_dir / "policy.pt", actor, task, **network_settings(cfg))
    with clock("validation"):
        metrics = final_validation(_on_cpu(actor), task, cfg, run_dir)
    metrics.update(extra)
    metrics.update(clock.metrics())
    metrics["time/train_s"] = train_time
    metrics["time/total_s"] = resumed + time.perf_counter() - t_start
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
