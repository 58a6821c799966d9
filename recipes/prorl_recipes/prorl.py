"""The PRO-RL recipe's stages: the real-simulator data, the surrogate and the training env.

``recipes/prorl.py`` composes them with :mod:`.ppo`'s loop; the stages of data and surrogate
(:func:`fit_surrogate`) are shared with the SAC recipe (``recipes/sac.py``).
"""
from __future__ import annotations

import logging
from pathlib import Path

from omegaconf import DictConfig
from torchrl.data import ReplayBuffer
from torchrl.envs import Compose, RewardSum, StepCounter, TransformedEnv

from torchrl_prorl import DynamicsModel, ReliabilityTransform, SurrogateEnv
from torchrl_prorl._io import read_json, write_json
from torchrl_prorl.data import SOURCES, TransitionSource, load_buffer
from torchrl_prorl.envs import ProbabilisticEnv
from torchrl_prorl.transforms import RewardShaping

from .run import Run

log = logging.getLogger("recipes")

# -- the pipeline's parts -------------------------------------------------------------------


def task_uncertainty(task, draw: str):
    """The task's Φ where ``draw`` (``data.phi``, ``env.phi``) is ``phi``; where it is
    ``uniform``, Φ with its physical and environmental parameters uniform over their
    truncation intervals (:meth:`~torchrl_prorl.uncertainty.Uncertainty.uniform_support`)."""
    phi = task.default_uncertainty()
    return phi.uniform_support() if draw == "uniform" else phi


def make_source(cfg: DictConfig, task) -> TransitionSource:
    """Stage 1's transition source: ``data.source``, its φ drawn as ``data.phi`` says, with
    the exploring rollouts' settings where it is ``visited``."""
    phi = task_uncertainty(task, cfg.data.phi)
    if cfg.data.source != "visited":
        return SOURCES[cfg.data.source](task, phi, seed=cfg.seed)
    policy = cfg.data.explore_policy
    return SOURCES["visited"](
        task,
        phi,
        seed=cfg.seed,
        explore_policy=None if policy == "random" else policy,
        explore_std=cfg.data.explore_std,
        explore_steps=cfg.data.explore_steps,
        keep_explore=cfg.data.keep_explore,
    )


def make_dataset(cfg: DictConfig, task, run_dir: Path) -> tuple[ReplayBuffer, int]:
    """Stage 1: the real-simulator transitions, saved in the run directory (reused on resume),
    and the real-simulator steps they took (``data.n``, and the exploring rollouts' steps that
    ``data.source=visited`` does not keep)."""
    path = run_dir / "data"
    source = make_source(cfg, task)
    steps = source.real_transitions(cfg.data.n)
    if cfg.resume and path.exists():  # the run's own data: another dataset put there refits nothing
        expect = {"n": cfg.data.n, "source": source.kind, "seed": cfg.seed,
                  "uncertainty": repr(source.uncertainty), **source.settings()}
        return load_buffer(path, task=task.name, expect=expect), steps
    return source.make_buffer(cfg.data.n, path, overwrite=True, progress=True), steps


def make_surrogate(cfg: DictConfig, task, buffer, run_dir: Path, device) -> tuple[DynamicsModel, dict]:
    """Stage 2: the dynamics network, trained on the data (reused on resume)."""
    path = run_dir / "surrogate.pt"
    if cfg.resume and path.exists():
        model = DynamicsModel.load(path, task)
        return model.to(device), read_json(run_dir / "surrogate.json", "surrogate report")
    model = DynamicsModel(
        task,
        hidden=tuple(cfg.surrogate.hidden),
        activation=cfg.surrogate.activation,
        members=cfg.surrogate.members,
    )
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


def fit_surrogate(cfg: DictConfig, run: Run) -> tuple[DynamicsModel, dict, int]:
    """Stages 1 and 2, each timed in ``run.clock``: the real-simulator data
    (:func:`make_dataset`) and the surrogate fitted to it (:func:`make_surrogate`); returns
    the surrogate on ``run.device``, its report and the real-simulator steps the data took."""
    log.info("stage 1/4: %d real-simulator transitions (%s)", cfg.data.n, cfg.data.source)
    with run.clock("data"):
        buffer, steps = make_dataset(cfg, run.task, run.dir)
    log.info("stage 2/4: surrogate training (%d epochs)", cfg.surrogate.epochs)
    with run.clock("fit"):
        model, stats = make_surrogate(cfg, run.task, buffer, run.dir, run.device)
    return model, stats, steps


def variation_settings(cfg: DictConfig) -> dict:
    """The training env's time variation of φ (``env.variation``, ``env.drift_std``,
    ``env.change_step``), as :class:`~torchrl_prorl.envs.TaskEnv`'s keyword arguments."""
    return {k: cfg.env[k] for k in ("variation", "drift_std", "change_step")}


def make_train_env(cfg: DictConfig, task, model: DynamicsModel | None, device) -> TransformedEnv:
    """Stage 3's env: the surrogate (the exact physics where ``model`` is ``None``) with φ
    drawn as ``env.phi`` says and varied in time as ``env.variation`` says, the reliability
    reward, a step limit and episode sums."""
    settings = dict(
        uncertainty=task_uncertainty(task, cfg.env.phi),
        batch_size=(cfg.env.num_envs,),
        num_realizations=cfg.env.num_realizations,
        hold_realizations=cfg.env.hold_realizations,
        realization_spread=cfg.env.realization_spread,
        **variation_settings(cfg),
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
