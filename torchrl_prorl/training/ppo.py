"""PPO's update step: GAE, then ClipPPOLoss and Adam over minibatches."""
from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.modules import GRUModule, LSTMModule, set_recurrent_mode
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from torchrl_prorl.policy import EstimatorLoss, phi_estimator, probabilistic_actor
from torchrl_prorl.training.advantages import _distinct_inputs, _DistinctInputs, _write_state_values

__all__ = ["PPO"]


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
        if auxiliary_loss is None and phi_estimator(actor) is not None:
            # PPO's loss alone never trains the estimator: a UP-OSI policy would act on a random φ
            raise ValueError(
                "actor holds a φ estimator (policy 'osi') but no auxiliary_loss was given: pass "
                "auxiliary_loss=make_policy(...).auxiliary_loss so the estimator is trained"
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
