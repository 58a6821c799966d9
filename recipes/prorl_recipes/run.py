"""A recipe run's life: its start (its directory taken by :mod:`prorl_recipes.rundir`), its end.

:func:`start_run` checks the config and takes the run directory before anything is drawn;
:func:`finish_run` saves the policy, validates it and writes ``metrics.json``. Every recipe
(PRO-RL, the baselines, SAC, the reference controllers) starts and ends its runs here.
"""
from __future__ import annotations

import contextlib
import copy
import ctypes
import logging
import math
import sys
import time
from pathlib import Path
from typing import Any, NamedTuple

import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from torchrl_prorl import make_task
from torchrl_prorl._io import atomic_write_bytes, write_json
from torchrl_prorl.evaluation import (
    GridScores,
    default_maps,
    drift_curve,
    grid_protocol,
    grid_values,
    plot_returns,
    plot_reward_map,
    plot_stabilisation,
    reward_map,
    run_checks,
    summarize_checks,
)
from torchrl_prorl.policy import save_policy
from torchrl_prorl.tasks import Task
from torchrl_prorl.tasks.registry import EXTRA_TASKS

from .rundir import take_run_dir

log = logging.getLogger("recipes")

# This process's run: its clock, which counts the time of the invocations a resumed run
# continues (time/train_s). Its directory's lock is rundir's.
_RUN: dict[str, Any] = {}
# glibc's mallopt parameters (malloc.h); 32 MiB is mallopt(3)'s ceiling on the mmap threshold
# (64-bit); a trim threshold of 1 GiB means the heap is in effect never trimmed
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_MMAP_THRESHOLD_MAX, _TRIM_THRESHOLD = 32 * 2**20, 2**30


def save_config(cfg: DictConfig, run_dir: Path) -> Path:
    """Writes the run's resolved config to ``run_dir / "config.yaml"`` atomically."""
    return atomic_write_bytes(OmegaConf.to_yaml(cfg, resolve=True).encode(), run_dir / "config.yaml")


def hold_freed_memory() -> bool:
    """Keeps the memory this process frees for its next tensors instead of handing it back to
    the OS (glibc's ``mallopt``); returns whether it applied (``False`` off glibc).

    By default glibc hands large freed blocks back, so the next tensor of that size faults its
    pages in again, zeroed by the kernel: a Pendulum run made 5 to 7 million page faults and
    spent 19 to 24 CPU-seconds in the kernel, against 0.2 million and 3 s with this. Blocks of
    up to 32 MiB then come from the process's heap, which keeps its peak size until the process
    exits. Where the memory comes from changes, no value does.
    """
    mallopt = getattr(ctypes.CDLL(None), "mallopt", None) if sys.platform.startswith("linux") else None
    if mallopt is None:
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_MAX)) and bool(mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD))


class Run(NamedTuple):
    """What :func:`start_run` returns: the run's task, device, directory and stage clock."""

    task: Task
    device: torch.device
    dir: Path
    clock: Stopwatch


def start_run(cfg: DictConfig, run_dir: Path | None = None) -> Run:
    """Checks the config against its task and the run directory (``run_dir``, by default the
    output directory of Hydra's job), locks and prepares it, saves the config, keeps freed
    memory (:func:`hold_freed_memory`), seeds and starts the run's clock. The settings
    themselves were checked by :func:`~prorl_recipes.config.check_settings` before torch was
    imported."""
    run_dir = Path(HydraConfig.get().runtime.output_dir) if run_dir is None else run_dir
    # a MuJoCo task steps its batch on `threads` threads too (its default: every CPU)
    mujoco = cfg.task in EXTRA_TASKS and EXTRA_TASKS[cfg.task].extra == "mujoco"
    task = make_task(cfg.task, **({"nthread": cfg.threads} if mujoco else {}))
    # training episodes may run on past the horizon (they then see where a slow drift ends);
    # shorter ones would never train the steps that validation scores
    max_steps = OmegaConf.select(cfg, "env.max_steps")
    if max_steps is not None and max_steps < task.horizon:
        raise ValueError(
            f"config 'env.max_steps' (the step limit of training episodes) must be at least the "
            f"task's episode length ({task.name}: {task.horizon} steps, Task.horizon), which "
            f"validation and success use, got {max_steps}"
        )
    take_run_dir(run_dir, cfg)  # done already where Hydra's RunDirGuard took it
    _RUN.update(t_start=time.perf_counter(), resumed_s=0.0)
    save_config(cfg, run_dir)
    hold_freed_memory()
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    return Run(task, torch.device(cfg.device), run_dir, Stopwatch())


def continue_clock(seconds: float) -> None:
    """Counts ``seconds``, the time of the invocations a resumed run continues, in its clock."""
    _RUN["resumed_s"] = seconds


def elapsed_s() -> float:
    """Seconds since the run started, its earlier invocations included when it was resumed."""
    return _RUN["resumed_s"] + time.perf_counter() - _RUN["t_start"]


def on_cpu(module: torch.nn.Module) -> torch.nn.Module:
    """The module itself on CPU, else a CPU copy (validation runs on the CPU simulators)."""
    devices = {p.device.type for p in module.parameters()}
    return module if devices <= {"cpu"} else copy.deepcopy(module).cpu()


def scalars(prefix: str, metrics: dict[str, Any]) -> dict[str, float]:
    """The finite numbers of ``metrics`` as floats, their keys prefixed with ``prefix``."""
    return {
        f"{prefix}{k}": float(v)
        for k, v in metrics.items()
        if isinstance(v, (int, float)) and math.isfinite(float(v))
    }


def network_settings(cfg: DictConfig) -> dict[str, Any]:
    """The keyword arguments of ``make_actor_critic`` (and ``save_policy``) the config sets."""
    settings = {"hidden": list(cfg.network.hidden), "activation": cfg.network.activation, "shared": cfg.network.shared}
    if "policy" in cfg:  # the PPO recipes' policy class and critic (SAC builds its own critics)
        settings.update(critic_params=cfg.network.critic_params, policy=cfg.policy.kind, window=cfg.policy.window)
    return settings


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


# -- validation -----------------------------------------------------------------------------


def validation_seed(cfg: DictConfig) -> int:
    """The seed of the final validation's draws: apart from training's (``seed``) and the
    training-time evaluations'."""
    return cfg.seed + 2


def final_validation(actor, task, cfg: DictConfig, run_dir: Path, *, gym: bool = True) -> dict[str, float]:
    """Static, drift and abrupt checks, the drift curve (``evaluation.curve_episodes`` a point),
    gymnasium (unless ``gym=False``), maps, plots, and the grid protocol (:func:`grid_metrics`)."""
    n = cfg.evaluation.final_episodes
    checks = [("static", cfg.evaluation.episodes)] + [(v, n) for v in ("static", "drift", "abrupt")]
    seed = validation_seed(cfg)
    gym_episodes = cfg.evaluation.gym_episodes if gym else 0
    results = run_checks(actor, task, checks=checks, gym_episodes=gym_episodes, seed=seed)
    metrics = summarize_checks(results, task)
    if cfg.evaluation.curve_episodes:  # success against the rate of change of φ
        metrics.update(drift_curve(actor, task, episodes=cfg.evaluation.curve_episodes, seed=seed + len(checks)))
    episodes = results[f"static_{n}"]
    plot_returns(episodes, task, run_dir / "returns.png")
    if task.target is not None:  # a task with a target set to settle in (Pendulum's upright)
        plot_stabilisation(episodes, task, run_dir / "stabilisation.png")
    for x, y in default_maps(task):
        grid = reward_map(
            actor, task, x, y, n=cfg.evaluation.map_size,
            episodes_per_cell=cfg.evaluation.map_episodes_per_cell, seed=seed,
        )
        metrics[f"map_{x}_{y}/fraction_passing"] = grid.fraction_passing
        plot_reward_map(grid, run_dir / f"map_{x}_{y}.png")
    metrics.update(grid_metrics(validation_grid(actor, task, cfg)))
    return metrics


def validation_grid(actor, task, cfg: DictConfig, *, model=None) -> GridScores:
    """The final validation's grid protocol (``evaluation.grid_points``, ``evaluation.grid_episodes``,
    the validation's draws), on the exact simulator or, with ``model``, on that surrogate."""
    values = grid_values(task, max_points=cfg.evaluation.grid_points)
    return grid_protocol(actor, task, values=values, episodes=cfg.evaluation.grid_episodes,
                         seed=validation_seed(cfg), model=model)


def grid_metrics(scores: GridScores) -> dict[str, float]:
    """The grid protocol's figures as ``grid/<name>``: the worst and average point's mean
    return and success, the grid's size, and the φ of the worst points
    (``grid/worst_success_at/<parameter>``)."""
    summary = scores.summary()
    metrics = {f"grid/{k}": v for k, v in summary.items() if not isinstance(v, dict)}
    for which in ("worst_return_at", "worst_success_at"):
        metrics.update({f"grid/{which}/{n}": v for n, v in summary[which].items()})
    metrics["grid/values"] = len(next(iter(scores.axes.values())))
    return metrics


def finish_run(cfg: DictConfig, run: Run, actor, extra: dict[str, float]) -> dict[str, float]:
    """Saves the policy, validates it, writes ``metrics.json``; returns the metrics.

    ``extra`` adds the recipe's own figures: its real-simulator transitions, its frames. The
    stage times of ``run.clock`` (this invocation's) go in as ``time/<stage>_s``; the times
    since :func:`start_run` (``time/train_s``, ``time/total_s``) of a resumed run include those
    of the invocations it continues.
    """
    task, run_dir, clock = run.task, run.dir, run.clock
    train_time = elapsed_s()
    log.info("validation on the exact simulator and on gymnasium")
    save_policy(run_dir / "policy.pt", actor, task, **network_settings(cfg))
    with clock("validation"):
        metrics = final_validation(on_cpu(actor), task, cfg, run_dir)
    metrics.update(extra)
    metrics.update(clock.metrics())
    metrics["time/train_s"] = train_time
    metrics["time/total_s"] = elapsed_s()
    metrics = scalars("", metrics)
    write_json(metrics, run_dir / "metrics.json", indent=1, sort_keys=True)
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
        row = [
            metrics.get(f"{c}/{key}", float("nan"))
            for key in ("success_rate", "return_mean", "return_p5", "return_min")
        ]
        print(f"  {c:<22}{row[0]:>9.3f}{row[1]:>13.1f}{row[2]:>9.1f}{row[3]:>9.1f}")
    for key in sorted(k for k in metrics if k.startswith("map_") or k.startswith("grid/") and "_at/" not in k):
        print(f"  {key:<40}{metrics[key]:>9.3f}")
    counts = ("certificate/reliability", "surrogate/", "transitions", "time/")
    for key in sorted(k for k in metrics if k.startswith(counts)):
        print(f"  {key:<40}{metrics[key]:>9.4g}")

