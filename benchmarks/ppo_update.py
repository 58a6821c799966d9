"""The PPO update alone: one recipe's update on one collected batch, timed, with where it goes.

Composes a recipe's settings (``prorl/pendulum`` by default, Hydra overrides as in the recipe),
builds its actor, critic and :class:`~torchrl_prorl.training.PPO` as the recipe does, collects
one batch of ``collector.frames_per_batch`` frames with that actor on the exact env (the update
reads the same entries whichever env gave them), and times ``ppo.update`` on fresh copies of the
batch: a warm-up, then ``--repeats`` updates. With ``--profile`` one more update runs under
``torch.profiler`` and the JSON line also gives the share of the matrix products and of the
activations in the profiled CPU time. The update is what most of a Pendulum run's time is
(``benchmarks/recipe_stages.py``); timing it alone takes seconds, not minutes.

Prints one JSON line (and writes it to ``--out`` when given): the median (and the fastest)
update in seconds, frame-epochs/s and milliseconds per minibatch of the median, the warm-up
update's seconds (with ``compile=true``, the compilation's), and the settings that set the
work. The median is the figure: another process on the machine can stretch a
single update many times over.

Usage::

    python benchmarks/ppo_update.py [recipe] [key=value ...] [--repeats 5] [--profile]
        [--out result.json]
    python benchmarks/ppo_update.py prorl/pendulum policy=mlp
    python benchmarks/ppo_update.py prorl/cartpole --profile
"""
from __future__ import annotations

import argparse
import platform
import statistics
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from prorl_recipes.config import TASKS as TASK_NAMES
from prorl_recipes.config import check_settings
from prorl_recipes.ppo import make_models, make_ppo
from prorl_recipes.run import hold_freed_memory
from torch.profiler import profile
from torchrl.envs import Compose, RewardSum, StepCounter, TransformedEnv

from torchrl_prorl._checks import count_arg, out_path_arg
from torchrl_prorl._io import json_line
from torchrl_prorl.envs import ProbabilisticEnv
from torchrl_prorl.policy import policy_transforms
from torchrl_prorl.tasks import TASKS
from torchrl_prorl.training import collect

RECIPES = Path(__file__).resolve().parents[1] / "recipes"
MATMULS = ("aten::mm", "aten::addmm", "aten::bmm")
ACTIVATIONS = ("aten::tanh", "aten::tanh_backward", "aten::elu", "aten::elu_backward")


def settings(recipe: str, overrides: list[str]):
    """The composed and checked config of ``recipe``, ``<recipe>/<task>`` (``prorl/pendulum``)."""
    name, _, task = recipe.partition("/")
    if not (RECIPES / "conf" / f"{name}.yaml").is_file() or (task and task not in TASK_NAMES):
        raise SystemExit(f"no recipe {recipe!r}: recipes/conf/{name}.yaml with a task of {list(TASK_NAMES)}")
    with initialize_config_dir(str(RECIPES / "conf"), version_base="1.3"):
        cfg = compose(name, overrides=[f"task={task}"] * bool(task) + overrides)
    check_settings(cfg)
    if "ppo_epochs" not in cfg.get("loss", {}):
        raise SystemExit(f"{recipe!r} has no PPO update (no 'loss.ppo_epochs' setting)")
    return cfg


def batch_and_update(cfg):
    """One collected batch and the recipe's PPO for it."""
    torch.manual_seed(cfg.seed)
    task = TASKS[cfg.task]()
    models = make_models(cfg, task, torch.device("cpu"))
    actor = models.actor
    env = TransformedEnv(
        ProbabilisticEnv(task, batch_size=(cfg.env.num_envs,), seed=cfg.seed),
        Compose(StepCounter(cfg.env.max_steps), RewardSum()),
    )
    needs = policy_transforms(actor)
    if needs is not None:
        env.append_transform(needs)
    batch, _ = collect(env, actor, cfg.collector.frames_per_batch // cfg.env.num_envs)
    return batch, make_ppo(cfg, models, torch.device("cpu"))


def share(events, names) -> float:
    total = sum(e.self_cpu_time_total for e in events)
    return round(sum(e.self_cpu_time_total for e in events if e.key in names) / total, 3)


def run(recipe: str, overrides: list[str], repeats: int, with_profile: bool) -> dict:
    cfg = settings(recipe, overrides)
    hold_freed_memory()  # as the recipe's start does
    torch.set_num_threads(cfg.threads)
    batch, ppo = batch_and_update(cfg)
    start = time.perf_counter()
    ppo.update(batch.clone())  # warm-up (with compile=true: the compilation)
    warmup = time.perf_counter() - start
    seconds = []
    for _ in range(repeats):
        copy = batch.clone()
        start = time.perf_counter()
        ppo.update(copy)
        seconds.append(time.perf_counter() - start)
    median = statistics.median(seconds)
    frames, epochs = batch.numel(), cfg.loss.ppo_epochs
    minibatches = epochs * -(-frames // cfg.loss.mini_batch_size)
    out = {
        "benchmark": "ppo_update",
        "recipe": recipe,
        "overrides": overrides,
        "policy": cfg.policy.kind,
        "frames": frames,
        "ppo_epochs": epochs,
        "mini_batch_size": cfg.loss.mini_batch_size,
        "compile": cfg.compile,
        "warmup_s": round(warmup, 3),
        "update_s": {"median": round(median, 6), "min": round(min(seconds), 6), "all": [round(s, 6) for s in seconds]},
        "frame_epochs_per_s": round(frames * epochs / median),
        "ms_per_minibatch": round(1e3 * median / minibatches, 3),
    }
    if with_profile:
        with profile() as prof:
            ppo.update(batch.clone())
        events = prof.key_averages()
        out["profile_share"] = {"matmuls": share(events, MATMULS), "activations": share(events, ACTIVATIONS)}
    out["machine"] = {"cpu": platform.processor() or platform.machine(), "threads": cfg.threads}
    out["versions"] = {"torch": torch.__version__}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recipe", nargs="?", default="prorl/pendulum", help="e.g. prorl/pendulum")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, key=value")
    parser.add_argument("--repeats", type=count_arg(), default=5, help="timed updates (default 5)")
    parser.add_argument("--profile", action="store_true", help="also profile one update")
    parser.add_argument("--out", type=out_path_arg, help="also write the JSON line to this file")
    args = parser.parse_args()
    print(json_line(run(args.recipe, args.overrides, args.repeats, args.profile), args.out))


if __name__ == "__main__":
    main()
