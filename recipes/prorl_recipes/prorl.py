"""The PRO-RL recipe: LHS data → surrogate → PPO on the reliability reward → validation.

``recipes/prorl/cartpole.py`` and ``pendulum.py`` are its Hydra entry points;
``recipes/prorl/config_<task>.yaml`` sets PRO-RL's own values and composes ``ppo/<task>.yaml``,
the PPO settings the baselines share. The training loop is :mod:`.ppo`'s; the stages of data and
surrogate are shared with the SAC recipe.
"""
from __future__ import annotations

import logging
import time
from pathlib import Path

from omegaconf import DictConfig
from torchrl.envs import Compose, RewardSum, StepCounter, TransformedEnv

from torchrl_prorl import DynamicsModel, ReliabilityTransform, SurrogateEnv
from torchrl_prorl._io import read_json, write_json
from torchrl_prorl.data import SOURCES, load_buffer
from torchrl_prorl.envs import ProbabilisticEnv
from torchrl_prorl.transforms import RewardShaping

from .ppo import train_ppo, training_frames
from .run import Stopwatch, finish_run, start_run

log = logging.getLogger("prorl")


# -- the pipeline's parts -------------------------------------------------------------------


def make_dataset(cfg: DictConfig, task, run_dir: Path):
    """Stage 1: the real-simulator transitions, saved in the run directory (reused on resume)."""
    path = run_dir / "data"
    source = SOURCES[cfg.data.source](task, seed=cfg.seed)
    if cfg.resume and path.exists():  # the run's own data: another dataset put there refits nothing
        expect = {"n": cfg.data.n, "source": source.kind, "seed": cfg.seed, "uncertainty": repr(source.uncertainty)}
        return load_buffer(path, task=task.name, expect=expect)
    return source.make_buffer(cfg.data.n, path, overwrite=True, progress=True)


def make_surrogate(cfg: DictConfig, task, buffer, run_dir: Path, device) -> tuple[DynamicsModel, dict]:
    """Stage 2: the dynamics network, trained on the data (reused on resume)."""
    path = run_dir / "surrogate.pt"
    if cfg.resume and path.exists():
        model = DynamicsModel.load(path, task)
        return model.to(device), read_json(run_dir / "surrogate.json", "surrogate report")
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
    write_json(stats, run_dir / "surrogate.json", indent=1)
    return model.to(device), stats


def make_train_env(cfg: DictConfig, task, model: DynamicsModel | None, device) -> TransformedEnv:
    """Stage 3's env: the surrogate (the exact physics where ``model`` is ``None``), the
    reliability reward, a step limit and episode sums."""
    settings = dict(
        batch_size=(cfg.env.num_envs,),
        num_realizations=cfg.env.num_realizations,
        hold_realizations=cfg.env.hold_realizations,
        realization_spread=cfg.env.realization_spread,
        device=device,
        seed=cfg.seed,
    )
    env = SurrogateEnv(model, **settings) if model is not None else ProbabilisticEnv(task, **settings)
    transforms = [
        ReliabilityTransform(
            cfg.reliability.threshold,
            estimator=cfg.reliability.estimator,
            next_state=cfg.reliability.next_state,
            bandwidth=cfg.reliability.bandwidth,
            seed=cfg.seed,
        )
    ]
    if cfg.reliability.shaping or cfg.reliability.weight != 1:
        transforms.append(
            RewardShaping(cfg.reliability.shaping, scale=task.reward_scale, base_weight=cfg.reliability.weight)
        )
    transforms += [StepCounter(cfg.env.max_steps), RewardSum()]
    return TransformedEnv(env, Compose(*transforms))


def run_prorl(cfg: DictConfig, run_dir: Path, recipe_task: str) -> dict[str, float]:
    """Runs the whole PRO-RL recipe for ``recipe_task`` in ``run_dir``; returns the final metrics."""
    task, device = start_run(cfg, run_dir, recipe_task)
    t_start, clock = time.perf_counter(), Stopwatch()
    exact = cfg.env.simulator == "exact"
    if exact:
        # what the surrogate costs: the same PPO and reward on the exact physics, whose K
        # realizations a step are real-simulator transitions too
        log.info("stages 1-2 skipped: env.simulator=exact, PPO steps the exact physics")
        model, surrogate_stats = None, {}
    else:
        log.info("stage 1/4: %d real-simulator transitions (%s)", cfg.data.n, cfg.data.source)
        with clock("data"):
            buffer = make_dataset(cfg, task, run_dir)
        log.info("stage 2/4: surrogate training (%d epochs, batch %d)", cfg.surrogate.epochs, cfg.surrogate.batch_size)
        with clock("fit"):
            model, surrogate_stats = make_surrogate(cfg, task, buffer, run_dir, device)
        log.info("surrogate held-out normalised RMSE: %s", {k.split("_", 1)[1]: round(v, 4) for k, v in surrogate_stats.items()})
    log.info("stage 3/4: PPO on the %s, K=%d realizations per step", "exact simulator" if exact else "surrogate", cfg.env.num_realizations)
    train_env = make_train_env(cfg, task, model, device)
    actor = train_ppo(cfg, task, train_env, run_dir, device, name="PRO-RL", clock=clock)
    if actor is None:
        return {}
    log.info("stage 4/4: validation")
    frames = training_frames(cfg)
    extra = {
        **surrogate_stats,
        "transitions/lhs": 0.0 if exact else float(cfg.data.n),
        # the exact env steps every env's own state and K realizations
        "transitions/training": float(frames * (1 + cfg.env.num_realizations)) if exact else float(cfg.data.n),
        "train/frames": float(frames),
    }
    return finish_run(cfg, task, actor, run_dir, t_start, extra, clock)
