"""Training a task's dynamics network on one-step transitions: a split, epochs of Adam, a report."""
from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING

import torch
from torch import nn
from torchrl.data import ReplayBuffer

from torchrl_prorl._progress import progress_bar

if TYPE_CHECKING:
    from torchrl_prorl.models.dynamics import DynamicsModel

__all__ = ["FitReport", "SCHEDULES"]

_LOSSES = {"huber": nn.functional.huber_loss, "mse": nn.functional.mse_loss}
#: The learning-rate schedules of :meth:`DynamicsModel.fit <torchrl_prorl.DynamicsModel.fit>`.
SCHEDULES = ("constant", "cosine")


@dataclass
class FitReport:
    """What :meth:`DynamicsModel.fit` measured.

    Attributes:
        nrmse: per output coordinate, the held-out RMSE divided by the std of the true target
            (for the dynamics, the true state change); 0 is perfect, 1 is no better than
            predicting the mean change.
        loss: the mean training loss of every epoch, in normalised units.
        holdout_loss: the held-out loss after every epoch, in normalised units.
        num_train: transitions trained on.
        num_holdout: transitions held out.
        steps: optimiser steps taken.
        seconds: wall-clock training time.

    Examples:
        >>> from torchrl_prorl import DynamicsModel, LatinHypercubeSource
        >>> from torchrl_prorl.tasks import Pendulum
        >>> buffer = LatinHypercubeSource(Pendulum(), seed=0).make_buffer(200)
        >>> report = DynamicsModel(Pendulum()).fit(buffer, epochs=2, progress=False)
        >>> sorted(report.nrmse), len(report.loss), report.num_train + report.num_holdout
        (['theta', 'theta_dot'], 2, 200)
    """

    nrmse: dict[str, float]
    loss: list[float]
    holdout_loss: list[float]
    num_train: int
    num_holdout: int
    steps: int
    seconds: float


@contextmanager
def _intra_op_threads(n: int | None) -> Iterator[None]:
    before = torch.get_num_threads()
    if n is not None:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def _check_settings(epochs, batch_size, lr, weight_decay, loss, schedule, holdout, num_threads):
    for name, value in (("epochs", epochs), ("batch_size", batch_size)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be an int >= 1, got {value!r}")
    if loss not in _LOSSES:
        raise ValueError(f"loss must be one of {sorted(_LOSSES)}, got {loss!r}")
    if schedule not in SCHEDULES:
        raise ValueError(f"schedule must be one of {SCHEDULES}, got {schedule!r}")
    if not 0 < holdout < 1:
        raise ValueError(f"holdout must lie in (0, 1), got {holdout}")
    if not lr > 0 or not weight_decay >= 0:
        raise ValueError(f"lr must be > 0 and weight_decay >= 0, got {lr} and {weight_decay}")
    if num_threads is not None and (
        isinstance(num_threads, bool) or not isinstance(num_threads, int) or num_threads < 1
    ):
        raise ValueError(f"num_threads must be an int >= 1 or None, got {num_threads!r}")


@dataclass
class _Split:
    """The buffer's examples (raw features, targets, clamp offsets), split once at random."""

    x: torch.Tensor
    y: torch.Tensor
    offset: torch.Tensor
    train: torch.Tensor
    held: torch.Tensor


def _split(
    model: DynamicsModel, buffer: ReplayBuffer, holdout: float, generator: torch.Generator
) -> _Split:
    n = len(buffer)
    # two held-out rows at least: the std of one (nrmse's scale) is NaN
    n_holdout = max(2, round(holdout * n))
    if n - n_holdout < 2:
        raise ValueError(
            f"buffer must hold at least 4 transitions to split (2 held out, 2 to train), got {n}"
        )
    x, y, offset = (v.to(model.in_loc) for v in model._examples(buffer[:]))
    model._check_examples(x, y)
    order = torch.randperm(n, generator=generator)
    return _Split(x, y, offset, train=order[n_holdout:], held=order[:n_holdout])


def _epoch(
    batches: Iterator[tuple[torch.Tensor, ...]],
    batch_loss: Callable[..., torch.Tensor],
    optimizer: torch.optim.Optimizer,
    scheduler: torch.optim.lr_scheduler.LRScheduler | None,
    like: torch.Tensor,
    num_train: int,
) -> float:
    """One pass of Adam over the training batches; the epoch's mean loss."""
    total = torch.zeros((), dtype=like.dtype)
    for batch in batches:
        value = batch_loss(*batch)
        optimizer.zero_grad(set_to_none=True)
        value.backward()
        optimizer.step()
        if scheduler is not None:
            scheduler.step()
        total += value.detach() * batch[0].shape[1]
    return total.item() / num_train


def fit(
    model: DynamicsModel,
    buffer: ReplayBuffer,
    *,
    epochs: int = 50,
    batch_size: int = 32,
    lr: float = 1e-3,
    weight_decay: float = 1e-4,
    loss: str = "huber",
    schedule: str = "constant",
    holdout: float = 0.1,
    seed: int = 0,
    num_threads: int | None = 1,
    progress: bool = True,
) -> FitReport:
    """Trains ``model``'s network on the transitions of a replay buffer: the method
    :meth:`DynamicsModel.fit <torchrl_prorl.DynamicsModel.fit>` (``model.fit(buffer, ...)``).

    The buffer's content is split once, at random, into a training part and a held-out part
    of fraction ``holdout``. The normalisation statistics (and the clamp range) are set from
    the training part; then in every epoch each member of the model (one, unless
    ``members > 1``) visits the training transitions once, in its own shuffled batches
    (sampled as index batches into the buffer's storage, which avoids per-sample buffer
    overhead), with Adam; the members train side by side in one batched call. Meant for a
    fresh model: it (re)sets the normalisation the weights are trained in. The defaults are the
    paper's.

    Args:
        model: the dynamics model.
        buffer: transitions in the format of :class:`~torchrl_prorl.data.LatinHypercubeSource`.

    Keyword Args:
        epochs: passes over the training transitions.
        batch_size: transitions per optimiser step.
        lr: Adam's learning rate.
        weight_decay: Adam's L2 penalty.
        loss: ``"huber"`` or ``"mse"``, on normalised targets.
        schedule: ``"constant"`` learning rate, or ``"cosine"`` decay to zero over training.
        holdout: the fraction of transitions held out for the report, in (0, 1).
        seed: seed of the split and of the batch order.
        num_threads: torch's intra-op threads while training (restored afterwards);
            ``None`` keeps the current setting. Small batches through a small network gain
            nothing from more threads and, on cores shared with other processes, run many
            times slower with them.
        progress: show a progress bar over epochs when the output is a terminal.

    Returns:
        a :class:`FitReport`, with the held-out normalised RMSE of every target.

    Raises:
        ValueError: if a transition has a non-finite feature or target.
        FloatingPointError: if the training loss becomes non-finite.
    """
    _check_settings(epochs, batch_size, lr, weight_decay, loss, schedule, holdout, num_threads)
    with _intra_op_threads(num_threads):
        start = time.perf_counter()
        generator = torch.Generator().manual_seed(seed)
        data = _split(model, buffer, holdout, generator)
        model._set_statistics(data.x[data.train], data.y[data.train], data.offset[data.train])
        xn = (data.x - model.in_loc) / model.in_scale
        yn = data.y / model.out_scale  # the losses depend on differences only: loc cancels
        criterion = _LOSSES[loss]

        def batch_loss(x: torch.Tensor, y: torch.Tensor, offset: torch.Tensor) -> torch.Tensor:
            z = model._output(model.net(x), offset)
            return criterion(z / model.out_scale, y)

        def rows(idx: torch.Tensor) -> tuple[torch.Tensor, ...]:
            return xn[idx], yn[idx], data.offset[idx]

        optimizer = torch.optim.Adam(
            model.net.parameters(), lr=lr, weight_decay=weight_decay, fused=True
        )
        num_train = len(data.train)
        steps_per_epoch = math.ceil(num_train / batch_size)
        scheduler = (
            torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, epochs * steps_per_epoch)
            if schedule == "cosine"
            else None
        )
        curve, held_curve = [], []
        held_rows = rows(data.held.expand(model.members, -1))  # every member's held-out loss
        desc = f"fit {type(model).__name__}({model.task.name})"
        bar = progress_bar(range(epochs), desc=desc, progress=progress)
        for _ in bar:
            # one gather an epoch, [members, num_train, ...], each member in its own order;
            # the minibatches are slices of it
            shuffled = [torch.randperm(num_train, generator=generator) for _ in range(model.members)]
            order = rows(data.train[torch.stack(shuffled)])
            batches = zip(*(t.split(batch_size, dim=1) for t in order))
            curve.append(_epoch(batches, batch_loss, optimizer, scheduler, data.x, num_train))
            with torch.no_grad():
                held_curve.append(batch_loss(*held_rows).item())
            if not math.isfinite(curve[-1]):
                raise FloatingPointError(
                    f"fitting {type(model).__name__} diverged: the loss of epoch {len(curve)} "
                    f"is {curve[-1]}; lower lr (got {lr})"
                )
            bar.set_postfix(loss=curve[-1], holdout=held_curve[-1])
        with torch.no_grad():
            held = data.held
            error = model._regress(data.x[held], data.offset[held]) - data.y[held]
            nrmse = error.pow(2).mean(0).sqrt() / data.y[held].std(0).clamp_min(1e-12)
        return FitReport(
            nrmse=dict(zip(model.output_names, nrmse.tolist())),
            loss=curve,
            holdout_loss=held_curve,
            num_train=num_train,
            num_holdout=len(held),
            steps=epochs * steps_per_epoch,
            seconds=time.perf_counter() - start,
        )
