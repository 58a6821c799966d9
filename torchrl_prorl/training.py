"""PPO's update step (GAE + ClipPPOLoss + Adam) and atomic checkpoints, shared by every recipe."""
from __future__ import annotations

import os
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from torchrl_prorl._io import atomic_torch_save

__all__ = ["PPO", "save_checkpoint", "load_checkpoint", "rng_state", "set_rng_state"]


class PPO:
    """Proximal policy optimisation over batches of collected trajectories.

    One :meth:`update` computes GAE advantages on the batch, then runs ``epochs`` passes of
    clipped-surrogate minibatch updates (advantages recomputed each pass, as TorchRL's recipes
    do), with the learning rate annealed linearly to zero over training when ``anneal_lr``.

    Args:
        actor: a ``ProbabilisticActor`` built with ``return_log_prob=True``.
        critic: a value module writing ``"state_value"``.

    Keyword Args:
        frames_per_batch: size of each collected batch.
        gamma, gae_lambda: GAE's discount and λ.
        clip_epsilon, entropy_coeff, critic_coeff, loss_critic_type: ``ClipPPOLoss`` settings.
        epochs: passes over each batch.
        mini_batch_size: minibatch size.
        lr, max_grad_norm: Adam's learning rate and the gradient-norm clip.
        anneal_lr: decay the learning rate linearly to zero over ``total_updates`` batches.
        total_updates: the number of batches of the whole run.
        device: where the losses run.
    """

    def __init__(
        self,
        actor: nn.Module,
        critic: nn.Module,
        *,
        frames_per_batch: int,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        clip_epsilon: float = 0.2,
        entropy_coeff: float = 0.0,
        critic_coeff: float = 0.5,
        loss_critic_type: str = "smooth_l1",
        epochs: int = 10,
        mini_batch_size: int = 256,
        lr: float = 3e-4,
        max_grad_norm: float = 0.5,
        anneal_lr: bool = True,
        total_updates: int = 1,
        device: torch.device | str = "cpu",
    ) -> None:
        if mini_batch_size > frames_per_batch:
            raise ValueError(
                f"mini_batch_size ({mini_batch_size}) must be <= frames_per_batch ({frames_per_batch})"
            )
        self.gae = GAE(gamma=gamma, lmbda=gae_lambda, value_network=critic, average_gae=False, device=device)
        self.loss = ClipPPOLoss(
            actor,
            critic,
            clip_epsilon=clip_epsilon,
            entropy_coeff=entropy_coeff,
            critic_coeff=critic_coeff,
            loss_critic_type=loss_critic_type,
            normalize_advantage=True,
        ).to(device)
        self.optimizer = torch.optim.Adam(self.loss.parameters(), lr=lr, eps=1e-5)
        self.mini_batch_size = mini_batch_size
        self.epochs = epochs
        self.lr = lr
        self.max_grad_norm = max_grad_norm
        self.anneal_lr = anneal_lr
        self.total_updates = max(int(total_updates), 1)
        self.updates = 0
        self.device = torch.device(device)

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """One PPO update on a collected batch; returns mean losses and the learning rate."""
        lr = self.lr * (1 - self.updates / self.total_updates) if self.anneal_lr else self.lr
        for group in self.optimizer.param_groups:
            group["lr"] = lr
        batch = batch.to(self.device)
        sums: dict[str, float] = {}
        n = 0
        for _ in range(self.epochs):
            with torch.no_grad():
                self.gae(batch)
            flat = batch.reshape(-1)
            # a fresh permutation per epoch: no sampler state outlives an update (exact resume)
            for index in torch.randperm(flat.shape[0], device=flat.device).split(self.mini_batch_size):
                losses = self.loss(flat[index])
                total = losses["loss_objective"] + losses["loss_critic"] + losses["loss_entropy"]
                self.optimizer.zero_grad()
                total.backward()
                nn.utils.clip_grad_norm_(self.loss.parameters(), self.max_grad_norm)
                self.optimizer.step()
                for key in ("loss_objective", "loss_critic", "loss_entropy"):
                    sums[key] = sums.get(key, 0.0) + losses[key].item()
                n += 1
        self.updates += 1
        out = {k: v / max(n, 1) for k, v in sums.items()}
        out["lr"] = lr
        return out

    def state_dict(self) -> dict[str, Any]:
        return {
            "loss": self.loss.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "updates": self.updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.loss.load_state_dict(state["loss"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.updates = int(state["updates"])


def rng_state(*generators: torch.Generator) -> dict[str, Any]:
    """The state of torch's, numpy's and Python's global RNGs and of the given generators."""
    return {
        "torch": torch.get_rng_state(),
        "numpy": np.random.get_state(),
        "python": random.getstate(),
        "generators": [g.get_state() for g in generators],
    }


def set_rng_state(state: dict[str, Any], *generators: torch.Generator) -> None:
    """Restores what :func:`rng_state` saved."""
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])
    if len(generators) != len(state["generators"]):
        raise ValueError(
            f"the checkpoint holds {len(state['generators'])} generator states, "
            f"{len(generators)} generators were given"
        )
    for g, s in zip(generators, state["generators"]):
        g.set_state(s)


def save_checkpoint(path: str | os.PathLike, payload: dict[str, Any]) -> Path:
    """Writes ``payload`` with ``torch.save`` atomically: a crash leaves the previous file intact."""
    return atomic_torch_save(payload, path)


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Reads a checkpoint written by :func:`save_checkpoint`, with a clear error if it is bad."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {str(path)!r}; nothing to resume")
    try:
        return torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:
        raise ValueError(f"checkpoint {str(path)!r} is corrupt or unreadable: {err}") from err
