"""PPO's update step (GAE + ClipPPOLoss + Adam) and atomic checkpoints, shared by every recipe."""
from __future__ import annotations

import math
import os
import random
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.envs import (
    Compose,
    EnvBase,
    ExplorationType,
    StepCounter,
    TransformedEnv,
    set_exploration_type,
)
from torchrl.modules import GRUModule, LSTMModule, set_recurrent_mode
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from torchrl_prorl import keys
from torchrl_prorl._io import CHECKPOINT_FORMAT, atomic_torch_save, checked_torch_load, describe
from torchrl_prorl.policy import EstimatorLoss, probabilistic_actor

__all__ = [
    "PPO",
    "collect",
    "staggered_reset",
    "worst_episodes",
    "save_checkpoint",
    "load_checkpoint",
    "env_generators",
    "rng_state",
    "set_rng_state",
]


def _transforms(env: TransformedEnv) -> list:
    """The transforms a :class:`~torchrl.envs.TransformedEnv` applies itself, in order."""
    return list(env.transform) if isinstance(env.transform, Compose) else [env.transform]


def staggered_reset(env: EnvBase, generator: torch.Generator | None = None) -> TensorDictBase:
    """Resets a batched env with its episodes spread over their horizon, for :func:`collect`.

    An env whose episodes end only at the step limit (Pendulum never terminates) starts and
    truncates every episode at the same step, so each batch of T steps from :func:`collect`
    holds the same T steps of every episode: one batch only swing-ups, a later one only
    balancing. This reset draws each env's step count uniformly from ``[0, max_steps)`` of the
    env's :class:`~torchrl.envs.transforms.StepCounter`; each env's first episode is then
    truncated after a random number of steps (GAE bootstraps a truncation), and from there on
    every batch holds every phase of an episode in equal shares.

    Args:
        env: a batched env with a :class:`~torchrl.envs.transforms.StepCounter` that sets
            ``max_steps``.
        generator: a CPU generator for the draws; torch's default one if ``None``.

    Returns:
        the reset tensordict, to pass to :func:`collect` as its ``carry``.

    Examples:
        >>> import torch
        >>> from torchrl.envs import StepCounter, TransformedEnv
        >>> from torchrl_prorl.envs import ProbabilisticEnv
        >>> from torchrl_prorl.policy import make_actor_critic
        >>> from torchrl_prorl.tasks import Pendulum
        >>> env = TransformedEnv(ProbabilisticEnv(Pendulum(), batch_size=(4,), seed=0), StepCounter(200))
        >>> carry = staggered_reset(env, torch.Generator().manual_seed(0))
        >>> steps = carry["step_count"][:, 0]
        >>> bool(((steps >= 0) & (steps < 200)).all()), len(set(steps.tolist())) > 1
        (True, True)
        >>> batch, carry = collect(env, make_actor_critic(Pendulum())[0], 5, carry)
        >>> bool((carry["step_count"][:, 0] == (steps + 5) % 200).all())
        True
    """
    counters = []
    inner = env
    while isinstance(inner, TransformedEnv):
        counters += [t for t in _transforms(inner) if isinstance(t, StepCounter)]
        inner = inner.base_env
    limited = [c for c in counters if c.max_steps is not None]
    if len(limited) != 1:
        raise ValueError(
            f"staggered_reset needs an env with one StepCounter that sets max_steps (the horizon "
            f"the episodes are spread over), found {len(limited)}"
        )
    counter = limited[0]
    td = env.reset()
    for key in counter.step_count_keys:
        count = td.get(key)
        drawn = torch.randint(0, counter.max_steps, count.shape, generator=generator)
        td.set(key, drawn.to(device=count.device, dtype=count.dtype))
    return td


def collect(
    env: EnvBase, policy: nn.Module, steps: int, carry: TensorDictBase | None = None
) -> tuple[TensorDictBase, TensorDictBase]:
    """``steps`` steps of ``policy`` on a batched env, continuing from ``carry``.

    The loop of TorchRL's ``env.step_and_maybe_reset`` documentation: episodes run on across
    calls (the envs that end are reset in place), so a batch ``[*env.batch_size, steps]`` need
    not hold whole episodes. The returned carry is the root tensordict the next call starts
    from (state, observation, φ, step counts, any state the policy carries); keeping it in a
    checkpoint makes a resumed run continue exactly where it stopped, which a ``Collector``,
    whose in-flight tensordict is private, cannot. The policy samples
    (:class:`~torchrl.envs.utils.ExplorationType.RANDOM`) without gradients.

    Args:
        env: a batched env (``batch_size=(B,)``), with the transforms the policy needs.
        policy: the acting policy.
        steps: T, the steps of the batch.
        carry: where the previous call stopped; ``None`` resets the env.

    Returns:
        the batch of shape ``[B, T]`` and the carry.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.envs import ProbabilisticEnv
        >>> from torchrl_prorl.policy import make_actor_critic
        >>> from torchrl_prorl.tasks import Pendulum
        >>> actor, _ = make_actor_critic(Pendulum())
        >>> env = ProbabilisticEnv(Pendulum(), batch_size=(4,), seed=0)
        >>> batch, carry = collect(env, actor, 5)
        >>> batch.shape, carry["t"][:, 0].tolist()
        (torch.Size([4, 5]), [5, 5, 5, 5])
        >>> batch, carry = collect(env, actor, 5, carry)
        >>> batch["t"][:, 0, 0].tolist()  # the episodes run on from step 5
        [5, 5, 5, 5]
    """
    if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
        raise ValueError(f"steps must be an int >= 1, got {steps!r}")
    frames = []
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        td = env.reset() if carry is None else carry
        for _ in range(steps):
            frame, td = env.step_and_maybe_reset(policy(td))
            frames.append(frame)
    return torch.stack(frames, dim=len(env.batch_size)), td


#: the critic runs on a multiple of this many rows (see :func:`_distinct_inputs`)
_ROWS = 16


class _DistinctInputs(NamedTuple):
    """A batch's distinct critic inputs, from :func:`_distinct_inputs`.

    Attributes:
        rows: the frames' inputs, then the ``evaluated`` next inputs of ``fresh``, then padding.
        fresh: ``[*B, T]``, the steps whose next inputs are evaluated.
        same: ``[*B, T - 1]``, the steps whose next inputs are the following frame's.
        evaluated: how many steps ``fresh`` marks.
    """

    rows: TensorDictBase
    fresh: torch.Tensor
    same: torch.Tensor
    evaluated: int


def _distinct_inputs(in_keys: list, batch: TensorDictBase) -> _DistinctInputs | None:
    """The critic inputs of ``batch`` that GAE needs, each once, or ``None`` where they are not
    found that way: a ``"time"`` dim not last, or a NaN among the next inputs to evaluate
    (TorchRL's GAE replaces it by the frame's own input).

    ``batch`` is ``[*B, T]``, time last, as :func:`collect` stacks it. Within an episode a
    frame's next inputs are the following frame's own, so only the next inputs that differ
    from the following frame's (each row's last step, the steps after which an env was reset)
    join the frames': about half the rows of TorchRL's GAE, which runs the critic on every
    frame and on every next one. The rows are padded to a multiple of ``_ROWS``: a matrix
    product's last rows past a full group take another kernel and round otherwise (on the CPU
    measured, the critic's output layer past a multiple of 4 rows). The values are then
    TorchRL's bit for bit wherever its own two passes are a multiple of ``_ROWS`` rows, as the
    recipes' batches are (``tests/test_training.py``); elsewhere a few rows may differ in the
    last bit. The critic must read one frame at a time (no recurrent module).
    """
    if "time" in batch.names[:-1]:
        return None
    root, following = batch.select(*in_keys), batch.get("next").select(*in_keys)
    T, dim = batch.shape[-1], batch.ndim - 1
    same = torch.ones((*batch.shape[:-1], T - 1), dtype=torch.bool, device=batch.device)
    for k in in_keys:
        equal = following.get(k).narrow(dim, 0, T - 1) == root.get(k).narrow(dim, 1, T - 1)
        same &= equal.flatten(batch.ndim).all(-1) if equal.ndim > batch.ndim else equal
    fresh = torch.cat([~same, same.new_ones((*batch.shape[:-1], 1))], -1)
    extra = following[fresh]
    if any(v.isnan().any() for v in extra.values(True, True) if v.is_floating_point()):
        return None
    rows = [root.reshape(batch.numel()), extra]
    pad = -(batch.numel() + len(extra)) % _ROWS
    if pad:
        rows.append(rows[0][:1].expand(pad))
    return _DistinctInputs(torch.cat(rows), fresh, same, len(extra))


def _write_state_values(
    critic: nn.Module, batch: TensorDictBase, key: str, inputs: _DistinctInputs
) -> None:
    """Writes the critic's value of each frame and of its next step into ``batch`` (``key`` and
    ``("next", key)``) from one pass over the batch's distinct ``inputs``."""
    n, T, dim = batch.numel(), batch.shape[-1], batch.ndim - 1
    values = critic(inputs.rows.clone(False)).get(key)
    value = values[:n].reshape(*batch.shape, *values.shape[1:])
    next_value = torch.empty_like(value)
    next_value[inputs.fresh] = values[n : n + inputs.evaluated]
    same = inputs.same
    next_value.narrow(dim, 0, T - 1)[same] = value.narrow(dim, 1, T - 1)[same]
    batch.set(key, value)
    batch.set(("next", key), next_value)


class PPO:
    """Proximal policy optimisation over batches of collected trajectories.

    One :meth:`update` computes GAE advantages on the batch, then runs ``epochs`` passes of
    clipped-surrogate minibatch updates, with the learning rate annealed linearly to zero over
    training when ``anneal_lr``. The advantages and value targets are recomputed with the
    updated critic before each pass, as TorchRL's recipes do, or with
    ``advantage_each_epoch=False`` computed once per batch from the critic that collected it,
    as Stable-Baselines3 and CleanRL do (one critic pass over the batch instead of ``epochs``).
    GAE is TorchRL's, on values the critic gives once for each distinct input: the frames,
    and the next steps that are not the following frame (a row's last step, a reset), about
    half the rows of TorchRL's two passes, with the same advantages (bit for bit on the
    recipes' batches); a critic with a recurrent module, or a NaN among those next inputs,
    leaves the whole batch to TorchRL's GAE and its two passes.

    An actor with a recurrent module (``policy="recurrent"``) trains on sequences: the batch
    ``[B, T]`` is cut into minibatches of whole rows (``mini_batch_size // T`` of them), each run
    in TorchRL's recurrent mode from the state stored at its first frame and restarted where
    ``"is_init"`` marks a new episode; a batch without ``"is_init"`` is refused, since the
    sequences would run across episode boundaries.

    An ``auxiliary_loss`` (UP-OSI's :class:`~torchrl_prorl.policy.EstimatorLoss`, which
    :func:`~torchrl_prorl.policy.make_policy` returns for ``policy="osi"``) is added to each
    minibatch's loss under its ``key`` (``"loss_estimator"``: the squared error of the
    estimate of log φ against the episode's true φ, the batch's ``("params", name)``), and its
    parameters are trained with the others. The PPO terms read the estimate stored at
    collection, so they leave the estimator alone.

    Args:
        actor: a ``ProbabilisticActor`` built with ``return_log_prob=True``, or an actor of
            :func:`~torchrl_prorl.policy.make_actor_critic` that holds one (the loss trains
            its probabilistic part on the stored frames).
        critic: a value module writing ``"state_value"``.

    Keyword Args:
        auxiliary_loss: a loss module added to PPO's (``forward(minibatch)``, ``key``,
            ``check(batch)``), or ``None``.
        frames_per_batch: size of each collected batch.
        gamma, gae_lambda: GAE's discount and λ.
        clip_epsilon, entropy_coeff, critic_coeff, loss_critic_type: ``ClipPPOLoss`` settings.
        epochs: passes over each batch.
        advantage_each_epoch: recompute the advantages before every pass (``True``) or once
            per batch (``False``).
        mini_batch_size: minibatch size.
        lr, max_grad_norm: Adam's learning rate and the gradient-norm clip.
        anneal_lr: decay the learning rate linearly to zero over ``total_updates`` batches.
        total_updates: the number of batches of the whole run.
        device: where the losses run.
        compile: compute each minibatch's losses through ``torch.compile`` (the same losses up
            to float rounding; the first minibatch compiles, which takes seconds, and needs a
            C++ compiler on CPU). It pays where the update is long and feed-forward: on the
            CPU measured (README) it cut Pendulum's UP-OSI update by about a third, and cost
            more than it saved on CartPole's short one and on the recurrent policy's.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.envs import ProbabilisticEnv
        >>> from torchrl_prorl.policy import make_actor_critic
        >>> from torchrl_prorl.tasks import CartPole
        >>> _ = torch.manual_seed(0)
        >>> actor, critic = make_actor_critic(CartPole())
        >>> env = ProbabilisticEnv(CartPole(), batch_size=(4,), seed=0)
        >>> with torch.no_grad():  # collected data carry no graph, as a collector's
        ...     batch = env.rollout(20, actor, break_when_any_done=False)
        >>> ppo = PPO(actor, critic, frames_per_batch=80, epochs=2, mini_batch_size=40, total_updates=2,
        ...           entropy_coeff=0.01)
        >>> stats = ppo.update(batch)
        >>> sorted(stats), ppo.updates
        (['loss_critic', 'loss_entropy', 'loss_objective', 'lr'], 1)
        >>> ppo.update(batch)["lr"] == ppo.lr / 2  # annealed linearly to 0 over total_updates
        True
    """

    def __init__(
        self,
        actor: nn.Module,
        critic: nn.Module,
        *,
        auxiliary_loss: EstimatorLoss | None = None,
        frames_per_batch: int,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        clip_epsilon: float = 0.2,
        entropy_coeff: float = 0.0,
        critic_coeff: float = 0.5,
        loss_critic_type: str = "smooth_l1",
        epochs: int = 10,
        advantage_each_epoch: bool = True,
        mini_batch_size: int = 256,
        lr: float = 3e-4,
        max_grad_norm: float = 0.5,
        anneal_lr: bool = True,
        total_updates: int = 1,
        device: torch.device | str = "cpu",
        compile: bool = False,
    ) -> None:
        if mini_batch_size > frames_per_batch:
            raise ValueError(
                f"mini_batch_size ({mini_batch_size}) must be <= frames_per_batch ({frames_per_batch})"
            )
        self.recurrent = any(isinstance(m, (GRUModule, LSTMModule)) for m in actor.modules())
        # deactivate_vmap: the root and next critic passes one after the other instead of under
        # vmap; the same advantages bit for bit, in about half the time on this CPU
        self.gae = GAE(
            gamma=gamma, lmbda=gae_lambda, value_network=critic, average_gae=False,
            deactivate_vmap=True, device=device,
        )
        # the same GAE on the values _write_state_values wrote, each distinct critic input
        # evaluated once; self.gae (the critic run on every frame and every next one) where
        # there are no distinct inputs: a recurrent critic, a NaN among the next inputs
        self._gae_of_values = GAE(
            gamma=gamma, lmbda=gae_lambda, value_network=None, average_gae=False, device=device
        )
        self._critic_recurrent = any(
            isinstance(m, (GRUModule, LSTMModule, nn.RNNBase)) for m in critic.modules()
        )
        self.loss = ClipPPOLoss(
            probabilistic_actor(actor),
            critic,
            clip_epsilon=clip_epsilon,
            entropy_coeff=entropy_coeff,
            critic_coeff=critic_coeff,
            loss_critic_type=loss_critic_type,
            normalize_advantage=True,
            entropy_bonus=entropy_coeff != 0,  # TanhNormal's entropy is a sampled estimate
            # sequences: per-frame terms, averaged here over the frames a mask selects
            reduction="none" if self.recurrent else None,
            # the actor and critic called with their own parameters, not swapped-in functional
            # copies: the same updates bit for bit, and compiled, about half the guards to check
            # before each minibatch and half the compilation (README, the functional change)
            functional=False,
        ).to(device)
        self._terms = ("loss_objective", "loss_critic") + (("loss_entropy",) if entropy_coeff else ())
        self.auxiliary_loss = auxiliary_loss
        extra = []
        if auxiliary_loss is not None:
            self._terms += (auxiliary_loss.key,)
            extra = list(auxiliary_loss.parameters())
        self._parameters = [*self.loss.parameters(), *extra]  # what the optimizer steps and clips
        # foreach: one kernel per step for all the tensors, the same values as the per-tensor loop
        self.optimizer = torch.optim.Adam(self._parameters, lr=lr, eps=1e-5, foreach=True)
        self.mini_batch_size = mini_batch_size
        self.epochs = epochs
        self.advantage_each_epoch = advantage_each_epoch
        self.lr = lr
        self.max_grad_norm = max_grad_norm
        self.anneal_lr = anneal_lr
        self.total_updates = max(int(total_updates), 1)
        self.updates = 0
        self.device = torch.device(device)
        # compile: the minibatch's losses through torch.compile (their backward through
        # AOTAutograd), fused kernels for the loss's many small operations after a compilation at
        # the first minibatch; the modules stay as they are (the same state dicts, checkpoints)
        self._minibatch_terms = torch.compile(self._loss_terms) if compile else self._loss_terms

    def update(self, batch: TensorDictBase, mask: torch.Tensor | None = None) -> dict[str, float]:
        """One PPO update on a collected batch; returns mean losses and the learning rate.

        Advantages are always computed on the whole batch, whose trajectories stay intact;
        ``mask`` (a boolean tensor of the batch's shape) restricts the minibatches to the
        frames it marks, as EPOpt's :func:`worst_episodes` selection does.
        """
        if mask is not None and (mask.shape != batch.shape or mask.dtype != torch.bool):
            raise ValueError(
                f"mask must be a bool tensor of the batch's shape {list(batch.shape)}, "
                f"got {mask.dtype} of shape {list(mask.shape)}"
            )
        if mask is not None and not mask.any():
            raise ValueError("mask selects no frame of the batch")
        if self.recurrent:
            self._check_sequences(batch)
        if self.auxiliary_loss is not None:
            self.auxiliary_loss.check(batch)
        lr = self.lr * (1 - self.updates / self.total_updates) if self.anneal_lr else self.lr
        for group in self.optimizer.param_groups:
            group["lr"] = lr
        batch = batch.to(self.device)
        if mask is not None:
            mask = mask.to(batch.device)
        sums: dict[str, float] = {}
        n = 0
        # found once: the critic changes between epochs, its inputs do not
        inputs = self._distinct_inputs(batch)
        for epoch in range(self.epochs):
            if epoch == 0 or self.advantage_each_epoch:
                self._advantages(batch, inputs)
            for minibatch, weight in self._minibatches(batch, mask):
                terms = self._minibatch_terms(minibatch, weight)
                self.optimizer.zero_grad()
                sum(terms).backward()
                nn.utils.clip_grad_norm_(self._parameters, self.max_grad_norm)
                self.optimizer.step()
                for key, term in zip(self._terms, terms):
                    sums[key] = sums.get(key, 0.0) + term.detach()
                n += 1
        self.updates += 1
        out = {k: v.item() / max(n, 1) for k, v in sums.items()}
        out["lr"] = lr
        return out

    def _distinct_inputs(self, batch: TensorDictBase) -> _DistinctInputs | None:
        """The batch's distinct critic inputs, or ``None``: a recurrent critic reads more than
        its frame, and :func:`_distinct_inputs` may find none."""
        critic = self.gae.value_network  # the critic of both ways
        return None if self._critic_recurrent else _distinct_inputs(critic.in_keys, batch)

    @torch.no_grad()
    def _advantages(self, batch: TensorDictBase, inputs: _DistinctInputs | None) -> None:
        """GAE's advantages and value targets on the whole batch, from the current critic: on
        its values of the batch's distinct ``inputs``, or without them TorchRL's GAE."""
        if inputs is None:
            self.gae(batch)
        else:
            _write_state_values(self.gae.value_network, batch, self.gae.tensor_keys.value, inputs)
            self._gae_of_values(batch)

    def _loss_terms(self, minibatch: TensorDictBase, weight: torch.Tensor | None) -> list[torch.Tensor]:
        """The loss terms of one minibatch (``weight``: the frames of its sequences to average)."""
        if self.recurrent:
            with set_recurrent_mode(True):
                losses = self.loss(minibatch)
            return [_masked_mean(losses[key], weight) for key in self._terms]
        losses = self.loss(minibatch)
        if self.auxiliary_loss is not None:
            losses[self.auxiliary_loss.key] = self.auxiliary_loss(minibatch)
        return [losses[key] for key in self._terms]

    def _minibatches(self, batch: TensorDictBase, mask: torch.Tensor | None):
        """This epoch's minibatches and, for sequences, the weight of each frame.

        A fresh permutation per epoch: no sampler state outlives an update (exact resume); one
        gather per epoch, then the minibatches are slices of it. The ``"next"`` entries stay
        behind: GAE has already turned them into advantages and value targets.
        """
        batch = batch.exclude("next")
        # the entries in one order, whichever order collection wrote them in: a compiled loss
        # guards on the order and would compile again for another (the first batch's differs)
        batch = batch.select(*batch.keys(True, True, sort=True))
        if not self.recurrent:
            flat = batch.reshape(-1) if mask is None else batch[mask]
            shuffled = flat[torch.randperm(flat.shape[0], device=flat.device)]
            for start in range(0, shuffled.shape[0], self.mini_batch_size):
                yield shuffled[start : start + self.mini_batch_size], None
            return
        weight = torch.ones(batch.shape, device=batch.device) if mask is None else mask.float()
        rows = weight.any(-1).nonzero().squeeze(-1)  # rows with a selected frame
        rows = rows[torch.randperm(rows.numel(), device=rows.device)]
        per = max(1, self.mini_batch_size // batch.shape[-1])
        for start in range(0, rows.numel(), per):
            chosen = rows[start : start + per]
            yield batch[chosen], weight[chosen]

    @staticmethod
    def _check_sequences(batch: TensorDictBase) -> None:
        if batch.ndim != 2:
            raise ValueError(
                f"a recurrent policy trains on a batch of shape [B, T] (env rows of consecutive "
                f"steps), got {list(batch.shape)}"
            )
        if "is_init" not in batch.keys():
            raise ValueError(
                "a recurrent policy trains on sequences that mark each episode's first step "
                "('is_init'); without it they would run across episode boundaries: add "
                "torchrl's InitTracker() to the env (policy_transforms(actor) gives it)"
            )

    def state_dict(self) -> dict[str, Any]:
        return {
            "loss": self.loss.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "updates": self.updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        # a checkpoint of a functional loss (before the functional change) names the same
        # parameters "actor_network_params.…" and "critic_network_params.…"
        loss = {k.replace("_network_params.", "_network.", 1): v for k, v in state["loss"].items()}
        self.loss.load_state_dict(loss)
        self.optimizer.load_state_dict(state["optimizer"])
        self.updates = int(state["updates"])


def _masked_mean(term: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """The mean of a per-frame loss term over the frames of ``weight`` (``[b, T]``)."""
    weight = weight.reshape(*weight.shape, *([1] * (term.ndim - weight.ndim)))
    return (term * weight).sum() / (weight.sum() * term[0, 0].numel())


def worst_episodes(batch: TensorDictBase, epsilon: float) -> torch.Tensor:
    """The frames of the batch's worst ``epsilon`` fraction of episodes by return (EPOpt).

    EPOpt (Rajeswaran et al., 2017, Alg. 1) trains on the ε-percentile of the sampled
    trajectories' returns, a CVaR objective over Φ. The batch is ``[B, T]`` as a collector
    returns it, with ``("next", "reward")`` and ``("next", "done")``; an env row may hold
    several episodes. Only episodes that end inside the batch compete (a row's unfinished
    last episode would rank low for being cut short), unless none does; at least one episode
    is kept.

    Args:
        batch: the collected batch, of shape ``[B, T]``.
        epsilon: the fraction in ``(0, 1]`` of episodes kept.

    Returns:
        a bool mask of shape ``[B, T]``, for :meth:`PPO.update`.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> reward = torch.tensor([[1.0, 1.0, 1.0, 1.0], [0.0, 5.0, 0.0, 0.0]])
        >>> done = torch.tensor([[False, True, False, True], [False, False, False, True]])
        >>> batch = TensorDict(
        ...     {"next": {"reward": reward[..., None], "done": done[..., None]}}, batch_size=[2, 4]
        ... )
        >>> worst_episodes(batch, 0.25)  # returns 2, 2 and 5: ceil(0.25 x 3) = 1 episode kept
        tensor([[ True,  True, False, False],
                [False, False, False, False]])
    """
    if not 0 < epsilon <= 1:
        raise ValueError(f"epsilon must be in (0, 1], got {epsilon!r}")
    if batch.ndim != 2:
        raise ValueError(f"batch must have shape [B, T], got {list(batch.shape)}")
    done = batch["next", "done"].reshape(batch.shape).long()
    reward = batch["next", "reward"].reshape(batch.shape)
    rows, steps = batch.shape
    episode = done.cumsum(1) - done  # the done frame belongs to the episode it ends
    ids = episode + torch.arange(rows, device=done.device)[:, None] * (steps + 1)
    returns = torch.zeros(rows * (steps + 1), dtype=reward.dtype, device=reward.device)
    returns.scatter_add_(0, ids.reshape(-1), reward.reshape(-1))
    ended = episode < done.sum(1, keepdim=True)
    candidates = torch.unique(ids[ended] if ended.any() else ids)
    keep = max(1, math.ceil(epsilon * candidates.numel() - 1e-9))
    worst = candidates[torch.argsort(returns[candidates], stable=True)[:keep]]
    return torch.isin(ids, worst)


def env_generators(env: EnvBase) -> tuple[torch.Generator, ...]:
    """The generators of an env's own draws, whose states a checkpoint keeps: the base env's
    ``rng`` (a :class:`~torchrl_prorl.envs.base.TaskEnv`'s), then the ``generator`` of each
    transform that has one (a :class:`~torchrl_prorl.ReliabilityTransform`'s), in order.

    Examples:
        >>> from torchrl.envs import Compose, RewardSum, TransformedEnv
        >>> from torchrl_prorl import ProbabilisticEnv, ReliabilityTransform
        >>> from torchrl_prorl.tasks import CartPole
        >>> base = ProbabilisticEnv(CartPole(), batch_size=(2,), num_realizations=4, seed=0)
        >>> rel = ReliabilityTransform(1.0, seed=0)
        >>> env = TransformedEnv(base, Compose(rel, RewardSum()))
        >>> env_generators(env) == (base.rng, rel.generator)
        True
    """
    base = env.base_env if isinstance(env, TransformedEnv) else env
    found = [base.rng] if isinstance(getattr(base, "rng", None), torch.Generator) else []
    if isinstance(env, TransformedEnv):
        found += [
            t.generator
            for t in _transforms(env)
            if isinstance(getattr(t, "generator", None), torch.Generator)
        ]
    return tuple(found)


def rng_state(*generators: torch.Generator) -> dict[str, Any]:
    """The state of torch's, numpy's and Python's global RNGs and of the given generators.

    Examples:
        >>> import torch
        >>> state = rng_state(torch.Generator().manual_seed(0))
        >>> sorted(state), len(state["generators"])
        (['generators', 'numpy', 'python', 'torch'], 1)
    """
    name, keys, pos, has_gauss, cached = np.random.get_state()
    return {
        "torch": torch.get_rng_state(),
        # plain values: a checkpoint loads with weights_only=True, which rebuilds no ndarray
        "numpy": (name, torch.from_numpy(keys.astype(np.int64)), pos, has_gauss, cached),
        "python": random.getstate(),
        "generators": [g.get_state() for g in generators],
    }


def set_rng_state(state: dict[str, Any], *generators: torch.Generator) -> None:
    """Restores what :func:`rng_state` saved.

    Examples:
        >>> import torch
        >>> g = torch.Generator().manual_seed(0)
        >>> state = rng_state(g)
        >>> first = torch.rand(2), torch.rand(2, generator=g)
        >>> set_rng_state(state, g)
        >>> second = torch.rand(2), torch.rand(2, generator=g)
        >>> all(torch.equal(a, b) for a, b in zip(first, second))
        True
    """
    torch.set_rng_state(state["torch"])
    name, keys, pos, has_gauss, cached = state["numpy"]
    np.random.set_state((name, keys.numpy().astype(np.uint32), pos, has_gauss, cached))
    random.setstate(state["python"])
    if len(generators) != len(state["generators"]):
        raise ValueError(
            f"the checkpoint holds {len(state['generators'])} generator states, "
            f"{len(generators)} generators were given"
        )
    for g, s in zip(generators, state["generators"]):
        g.set_state(s)


def save_checkpoint(path: str | os.PathLike, payload: dict[str, Any]) -> Path:
    """Writes ``payload`` with ``torch.save`` atomically: a crash leaves the previous file intact.

    The file records its format and keeps a checksum of its content, which
    :func:`load_checkpoint` verifies. A payload holds tensors, tensordicts and plain values
    (the file loads with ``weights_only=True``).

    Examples:
        >>> import os, tempfile, torch
        >>> path = os.path.join(tempfile.mkdtemp(), "checkpoint.pt")
        >>> save_checkpoint(path, {"iteration": 3, "weights": torch.ones(2)}).name
        'checkpoint.pt'
        >>> load_checkpoint(path)["iteration"]
        3
    """
    return atomic_torch_save({"format": CHECKPOINT_FORMAT, **payload}, path)


def load_checkpoint(path: str | os.PathLike, expect: dict[str, Any] | None = None) -> dict[str, Any]:
    """Reads a checkpoint written by :func:`save_checkpoint`, with a clear error if it is bad
    (missing, truncated, changed since it was written, not a checkpoint, or of another run).

    The file is read with ``weights_only=True``: a pickle that would run code does not load.

    Args:
        path: the checkpoint file.
        expect: entries the checkpoint must hold with these values (e.g. the run's task and
            network settings); one that differs raises a ``ValueError`` naming both values.

    Examples:
        >>> import os, tempfile
        >>> load_checkpoint(os.path.join(tempfile.mkdtemp(), "missing.pt"))
        Traceback (most recent call last):
        ...
        FileNotFoundError: no checkpoint at '...missing.pt'; nothing to resume
        >>> path = save_checkpoint(os.path.join(tempfile.mkdtemp(), "c.pt"), {"task": "cartpole"})
        >>> load_checkpoint(path, expect={"task": "pendulum"})
        Traceback (most recent call last):
        ...
        ValueError: checkpoint '...c.pt' was written by a run with task='cartpole', this run has task='pendulum'
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {str(path)!r}; nothing to resume")
    payload = checked_torch_load(path, "checkpoint", map_location="cpu")
    if payload.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(
            f"{str(path)!r} is not a checkpoint (format {CHECKPOINT_FORMAT}): it holds "
            f"{describe(payload)}"
        )
    for key, value in (expect or {}).items():
        if payload.get(key) != value:
            raise ValueError(
                f"checkpoint {str(path)!r} was written by a run with {key}={payload.get(key)!r}, "
                f"this run has {key}={value!r}"
            )
    return payload
