"""SAC on the PRO-RL training env (``recipes/sac.py`` is the entry point).

The paper's claim that the reliability reward can drive any optimizer, shown on Pendulum: the
same LHS data, surrogate and ``SurrogateEnv + ReliabilityTransform (+ RewardShaping)`` env as
``recipes/prorl.py``, but TorchRL's off-policy ``SACLoss`` (twin Q networks, tuned
entropy temperature, ``SoftUpdate`` targets, a ``ReplayBuffer`` over a ``LazyTensorStorage``)
in place of PPO. The actor is PRO-RL's TanhNormal actor, so the saved ``policy.pt`` is read by
``torchrl_prorl.load_policy`` and the validation is the PRO-RL recipe's, figure for figure.

The stages come from :mod:`prorl_recipes.prorl`, the run directory and validation from
:mod:`prorl_recipes.run`. Unlike the PRO-RL recipe this one keeps no checkpoint and cannot
resume: ``resume=true`` is refused at start, and an output directory that holds another run is
refused unless ``overwrite=true``. Settings: ``recipes/conf/sac.yaml``.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import torch
import tqdm
from omegaconf import DictConfig
from torch import nn
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.modules import MLP, ValueOperator
from torchrl.objectives import SACLoss, SoftUpdate
from torchrl.record.loggers import generate_exp_name, get_logger

from torchrl_prorl._io import write_json
from torchrl_prorl.evaluation import run_episodes, summarize
from torchrl_prorl.policy import make_actor_critic
from torchrl_prorl.tasks import Task

from .run import on_cpu, scalars

# what SACLoss reads: the replay buffer keeps only these (sampling cost grows with the keys)
SAC_KEYS = (
    "observation", "action", *(("next", k) for k in ("observation", "reward", "done", "terminated"))
)
ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU}


class QValueNet(nn.Module):
    """Q(s, a): an MLP over the observation and action, each scaled to unit range."""

    def __init__(self, task: Task, hidden: Sequence[int], activation: str) -> None:
        super().__init__()
        if activation not in ACTIVATIONS:
            raise ValueError(
                f"network.activation must be one of {sorted(ACTIVATIONS)}, got {activation!r}"
            )
        spec = task.action_spec()
        scale = [*task.observation_scale, *spec.space.high.abs().tolist()]
        self.register_buffer("scale", torch.tensor(scale, dtype=torch.float32))
        self.mlp = MLP(
            in_features=len(scale),
            out_features=1,
            num_cells=list(hidden),
            activation_class=ACTIVATIONS[activation],
        )

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.mlp(torch.cat([observation, action], -1) / self.scale)


def make_sac(cfg: DictConfig, task: Task, device) -> tuple[nn.Module, SACLoss, SoftUpdate]:
    """The PRO-RL actor, SAC's Q networks and loss, and the target-network updater."""
    hidden, activation = list(cfg.network.hidden), cfg.network.activation
    actor, _ = make_actor_critic(task, hidden=hidden, activation=activation)
    qvalue = ValueOperator(QValueNet(task, hidden, activation), in_keys=["observation", "action"])
    loss = SACLoss(
        actor.to(device),
        qvalue.to(device),
        num_qvalue_nets=cfg.loss.num_qvalue_nets,
        loss_function=cfg.loss.loss_function,
        alpha_init=cfg.loss.alpha_init,
        fixed_alpha=cfg.loss.fixed_alpha,
        target_entropy=cfg.loss.target_entropy,
        action_spec=task.action_spec(),
    )
    loss.make_value_estimator(gamma=cfg.loss.gamma)
    return actor, loss, SoftUpdate(loss, tau=cfg.target_update.tau)


def train_sac(
    cfg: DictConfig, task: Task, train_env, actor: nn.Module, loss: SACLoss, target_update: SoftUpdate,
    run_dir: Path, device,
) -> dict[str, float]:
    """SAC on ``train_env``: a ``Collector`` of ``actor``, a replay buffer, ``optim.updates_per_batch``
    updates of ``loss`` a batch, evaluations and logging; returns the frames and updates done."""
    optimizer = torch.optim.Adam(loss.parameters(), lr=cfg.optim.lr, foreach=True)  # = the per-tensor loop, faster
    replay = ReplayBuffer(
        storage=LazyTensorStorage(cfg.buffer.size, device=device), batch_size=cfg.optim.batch_size
    )
    collector = Collector(
        train_env,
        actor,
        frames_per_batch=cfg.collector.frames_per_batch,
        total_frames=cfg.collector.total_frames,
        init_random_frames=cfg.collector.init_random_frames,
        device=device,
        auto_register_policy_transforms=False,
    )
    logger = None
    if cfg.logger.backend:
        exp_name = generate_exp_name("SAC", cfg.logger.exp_name)
        logger = get_logger(
            cfg.logger.backend, logger_name=str(run_dir / "logs"), experiment_name=exp_name
        )
    history: list[dict[str, float]] = []
    iterations = -(-cfg.collector.total_frames // cfg.collector.frames_per_batch)
    frames = updates = 0
    pbar = tqdm.tqdm(total=iterations, desc="SAC batches", disable=None)  # silent off a terminal
    for it, data in enumerate(collector):
        torch.set_num_threads(cfg.threads)  # the collector's env close resets it
        replay.extend(data.select(*SAC_KEYS).reshape(-1))
        frames += data.numel()
        stats: dict[str, float] = {}
        if frames >= cfg.collector.init_random_frames:
            for _ in range(cfg.optim.updates_per_batch):
                losses = loss(replay.sample())
                (losses["loss_actor"] + losses["loss_qvalue"] + losses["loss_alpha"]).backward()
                optimizer.step()
                optimizer.zero_grad(set_to_none=True)
                target_update.step()
            updates += cfg.optim.updates_per_batch
            keys = ("loss_actor", "loss_qvalue", "alpha", "entropy")
            stats.update({f"train/{k}": losses[k].item() for k in keys})
        done = data["next", "done"]
        episode_reward = data["next", "episode_reward"][done]
        if episode_reward.numel():
            stats["train/episode_reward"] = episode_reward.mean().item()
        stats["train/reliability"] = data["next", "reward"].mean().item()
        stats["train/task_reward"] = data["next", "task_reward"].mean().item()
        if (it + 1) % cfg.evaluation.every == 0 or it + 1 == iterations:
            episodes = run_episodes(
                on_cpu(actor), task, episodes=cfg.evaluation.episodes, seed=cfg.seed + 1
            )
            evaluation = summarize(episodes, task)
            stats.update(scalars("eval/", evaluation))
            history.append({"iteration": it + 1, "frames": frames, **scalars("", evaluation)})
            write_json(history, run_dir / "eval_history.json", indent=1)
        if logger is not None:
            for key, value in stats.items():
                logger.log_scalar(key, value, step=frames)
        pbar.update(1)
        shown = ("train/episode", "train/alpha", "eval/success")
        pbar.set_postfix({k: round(v, 3) for k, v in stats.items() if k.startswith(shown)})
    pbar.close()
    collector.shutdown()
    torch.set_num_threads(cfg.threads)
    return {"train/frames": float(frames), "train/updates": float(updates)}
