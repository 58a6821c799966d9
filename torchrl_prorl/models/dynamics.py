"""The learned one-step dynamics f̂(s, u, φ) → s', an optional reward network, and training."""
from __future__ import annotations

import math
import os
import time
from abc import abstractmethod
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Iterator, Mapping, Sequence

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.data import ReplayBuffer
from torchrl.modules import MLP
from torchrl_prorl._io import atomic_torch_save, checked_torch_load
from torchrl_prorl._progress import progress_bar
from torchrl_prorl.tasks import Task, angle_normalize, make_task

__all__ = ["DynamicsModel", "RewardModel", "FitReport"]

#: The hidden-layer activations of the dynamics and reward networks, by name.
ACTIVATIONS = {"elu": nn.ELU, "tanh": nn.Tanh, "relu": nn.ReLU, "silu": nn.SiLU}
_LOSSES = {"huber": nn.functional.huber_loss, "mse": nn.functional.mse_loss}
#: The learning-rate schedules of :meth:`DynamicsModel.fit`.
SCHEDULES = ("constant", "cosine")
# The normalisation buffers that are finite in every trained model (the clamp range may be inf).
_FINITE_BUFFERS = ("in_loc", "in_scale", "out_loc", "out_scale")
# Rows per network call: larger calls fault fresh activation pages every time (TORCHRL_NOTES).
_CHUNK = 65536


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


def _state_feature_names(task: Task) -> list[str]:
    angles = set(task.angle_dims)
    names = [n for i, n in enumerate(task.state_names) if i not in angles]
    for fn in ("cos", "sin"):
        names += [f"{fn}_{task.state_names[i]}" for i in task.angle_dims]
    return names


def _state_features(task: Task, state: torch.Tensor) -> list[torch.Tensor]:
    # angles enter as (cos, sin): no jump where they wrap at ±π
    if not task.angle_dims:
        return [state]
    angles = list(task.angle_dims)
    others = [i for i in range(task.state_dim) if i not in set(angles)]
    theta = state[..., angles]
    return [state[..., others], torch.cos(theta), torch.sin(theta)]


def _control_feature(control: torch.Tensor, batch: torch.Size) -> torch.Tensor:
    if not isinstance(control, torch.Tensor) or control.shape[-1:] != (1,):
        got = tuple(control.shape) if isinstance(control, torch.Tensor) else type(control).__name__
        raise ValueError(f"control must have shape [*batch, 1], got {got}")
    return control.expand(*batch, 1)


@contextmanager
def _intra_op_threads(n: int | None) -> Iterator[None]:
    before = torch.get_num_threads()
    if n is not None:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


class _TaskRegressor(nn.Module):
    """An MLP from a task's raw features to raw targets, normalised with training statistics.

    A subclass names its inputs and outputs and says how a batch of transitions becomes
    features, targets and the offset the clamp applies to (:meth:`_examples`); fitting,
    chunked evaluation, clamping, saving and loading are shared. With ``clamp``, the quantity
    ``offset + target`` (the next state, or the reward) is clamped to its range in the training
    data, in training as in prediction, except on the :attr:`_periodic` outputs (angles).
    """

    _periodic: tuple[int, ...] = ()

    def __init__(self, task: Task, *, hidden: Sequence[int], activation: str, clamp: bool) -> None:
        super().__init__()
        if not isinstance(task, Task):
            raise TypeError(f"task must be a Task, got {type(task).__name__}")
        if activation not in ACTIVATIONS:
            raise ValueError(
                f"activation must be one of {sorted(ACTIVATIONS)}, got {activation!r}"
            )
        hidden = tuple(hidden)
        if not all(isinstance(h, int) and h >= 1 for h in hidden):
            raise ValueError(f"hidden must be a sequence of layer widths >= 1, got {hidden}")
        self.task = task
        self.hidden = hidden
        self.activation = activation
        self.clamp = bool(clamp)
        n_in, n_out = len(self.input_names), len(self.output_names)
        self.net = MLP(
            in_features=n_in,
            out_features=n_out,
            num_cells=list(hidden),
            depth=len(hidden),
            activation_class=ACTIVATIONS[activation],
        )
        self.register_buffer("in_loc", torch.zeros(n_in))
        self.register_buffer("in_scale", torch.ones(n_in))
        self.register_buffer("out_loc", torch.zeros(n_out))
        self.register_buffer("out_scale", torch.ones(n_out))
        self.register_buffer("out_low", torch.full((n_out,), -math.inf))
        self.register_buffer("out_high", torch.full((n_out,), math.inf))

    @property
    @abstractmethod
    def input_names(self) -> list[str]:
        """The names of the network's input features, in order."""

    @property
    @abstractmethod
    def output_names(self) -> list[str]:
        """The names of the network's targets, in order."""

    @abstractmethod
    def _examples(self, data: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Raw features ``[N, inputs]``, targets and clamp offsets ``[N, outputs]``."""

    def _config(self) -> dict:
        """The keyword arguments that rebuild this architecture."""
        return {"hidden": list(self.hidden), "activation": self.activation, "clamp": self.clamp}

    def _output(self, z: torch.Tensor, offset: torch.Tensor) -> torch.Tensor:
        """Raw targets from the network's normalised output ``z``, clamped if asked."""
        y = z * self.out_scale + self.out_loc
        if self.clamp:
            y = torch.minimum(torch.maximum(offset + y, self.out_low), self.out_high) - offset
        return y

    def _regress(self, x: torch.Tensor, offset: torch.Tensor) -> torch.Tensor:
        """Raw targets of raw features ``[*batch, inputs]``, evaluated in chunks of rows."""
        batch, n_out = x.shape[:-1], self.out_loc.shape[0]
        x = x.reshape(-1, x.shape[-1]).to(self.in_loc.dtype)
        offset = offset.expand(*batch, n_out).reshape(-1, n_out).to(x.dtype)
        chunks = [
            self._output(self.net((c - self.in_loc) / self.in_scale), o)
            for c, o in zip(x.split(_CHUNK), offset.split(_CHUNK))
        ]
        y = chunks[0] if len(chunks) == 1 else torch.cat(chunks)
        return y.reshape(*batch, n_out)

    @staticmethod
    def _moments(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc, scale = x.mean(0), x.std(0)
        # a constant feature (a parameter fixed in Φ) is centred, not blown up
        tiny = scale <= 1e-6 * loc.abs().clamp_min(1.0)
        return loc, torch.where(tiny, torch.ones_like(scale), scale)

    @torch.no_grad()
    def _set_statistics(self, x: torch.Tensor, y: torch.Tensor, offset: torch.Tensor) -> None:
        for prefix, values in (("in", x), ("out", y)):
            loc, scale = self._moments(values)
            getattr(self, f"{prefix}_loc").copy_(loc)
            getattr(self, f"{prefix}_scale").copy_(scale)
        bounded = offset + y
        self.out_low.copy_(bounded.amin(0))
        self.out_high.copy_(bounded.amax(0))
        periodic = list(self._periodic)
        self.out_low[periodic] = -math.inf
        self.out_high[periodic] = math.inf

    def _check_examples(self, x: torch.Tensor, y: torch.Tensor) -> None:
        """Raises, naming the rows and columns, unless every feature and target is finite."""
        checks = (("features", x, self.input_names), ("targets", y, self.output_names))
        for what, values, names in checks:
            bad = ~values.isfinite()
            if bad.any():
                rows = bad.any(-1).nonzero()[:, 0]
                columns = [n for n, b in zip(names, bad.any(0).tolist()) if b]
                raise ValueError(
                    f"the buffer holds {rows.numel()} transitions with non-finite {what} "
                    f"{columns} (rows {rows[:5].tolist()}); remove them before fitting"
                )

    def fit(
        self,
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
        """Trains the network on the transitions of a replay buffer.

        The buffer's content is split once, at random, into a training part and a held-out part
        of fraction ``holdout``. The normalisation statistics (and the clamp range) are set from
        the training part; then every epoch visits the training transitions once, in shuffled
        batches (sampled as index batches into the buffer's storage, which avoids per-sample
        buffer overhead), with Adam. Meant for a fresh model: it (re)sets the normalisation the
        weights are trained in. The defaults are the paper's.

        Args:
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
        with _intra_op_threads(num_threads):
            n = len(buffer)
            n_holdout = max(1, round(holdout * n))
            if n - n_holdout < 2:
                raise ValueError(f"buffer must hold at least 3 transitions to split, got {n}")
            start = time.perf_counter()
            x, y, offset = (v.to(self.in_loc) for v in self._examples(buffer[:]))
            self._check_examples(x, y)
            generator = torch.Generator().manual_seed(seed)
            order = torch.randperm(n, generator=generator)
            train, held = order[n_holdout:], order[:n_holdout]
            self._set_statistics(x[train], y[train], offset[train])
            xn = (x - self.in_loc) / self.in_scale
            yn = y / self.out_scale  # the losses depend on differences only: loc cancels

            def batch_loss(idx: torch.Tensor) -> torch.Tensor:
                z = self._output(self.net(xn[idx]), offset[idx])
                return criterion(z / self.out_scale, yn[idx])

            criterion = _LOSSES[loss]
            optimizer = torch.optim.Adam(
                self.net.parameters(), lr=lr, weight_decay=weight_decay, fused=True
            )
            steps_per_epoch = math.ceil(len(train) / batch_size)
            scheduler = (
                torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, epochs * steps_per_epoch)
                if schedule == "cosine"
                else None
            )
            curve, held_curve = [], []
            desc = f"fit {type(self).__name__}({self.task.name})"
            bar = progress_bar(range(epochs), desc=desc, progress=progress)
            for _ in bar:
                total = torch.zeros((), dtype=x.dtype)
                for idx in train[torch.randperm(len(train), generator=generator)].split(batch_size):
                    value = batch_loss(idx)
                    optimizer.zero_grad(set_to_none=True)
                    value.backward()
                    optimizer.step()
                    if scheduler is not None:
                        scheduler.step()
                    total += value.detach() * len(idx)
                with torch.no_grad():
                    held_curve.append(batch_loss(held).item())
                curve.append(total.item() / len(train))
                if not math.isfinite(curve[-1]):
                    raise FloatingPointError(
                        f"fitting {type(self).__name__} diverged: the loss of epoch {len(curve)} "
                        f"is {curve[-1]}; lower lr (got {lr})"
                    )
                bar.set_postfix(loss=curve[-1], holdout=held_curve[-1])
            with torch.no_grad():
                error = self._regress(x[held], offset[held]) - y[held]
                nrmse = error.pow(2).mean(0).sqrt() / y[held].std(0).clamp_min(1e-12)
            return FitReport(
                nrmse=dict(zip(self.output_names, nrmse.tolist())),
                loss=curve,
                holdout_loss=held_curve,
                num_train=len(train),
                num_holdout=n_holdout,
                steps=epochs * steps_per_epoch,
                seconds=time.perf_counter() - start,
            )

    def save(self, path: str | os.PathLike) -> None:
        """Writes weights, normalisation, architecture and task name to ``path`` atomically."""
        atomic_torch_save(
            {
                "class": type(self).__name__,
                "task": self.task.name,
                "config": self._config(),
                "inputs": self.input_names,
                "state_dict": self.state_dict(),
            },
            path,
        )

    @classmethod
    def load(cls, path: str | os.PathLike, task: Task | None = None, map_location=None):
        """Reads a model written by :meth:`save`.

        Args:
            path: the file.
            task: the task to attach; by default the saved task, rebuilt by name with its
                default arguments. A task other than the one the model was trained for raises.
            map_location: as in :func:`torch.load`.
        """
        blob = checked_torch_load(path, f"{cls.__name__} file", map_location=map_location)
        if not isinstance(blob, dict) or blob.get("class") != cls.__name__:
            found = blob.get("class") if isinstance(blob, dict) else type(blob).__name__
            raise ValueError(f"{path} holds a {found}, not a {cls.__name__}")
        task = task if task is not None else make_task(blob["task"])
        model = cls(task, **blob["config"])
        if blob["task"] != task.name or blob["inputs"] != model.input_names:
            raise ValueError(
                f"{path} holds a {cls.__name__} of task {blob['task']!r} with "
                f"{len(blob['inputs'])} inputs {blob['inputs']}; task {task.name!r} needs "
                f"{len(model.input_names)} inputs {model.input_names}"
            )
        model.to(blob["state_dict"]["in_loc"].dtype)
        model.load_state_dict(blob["state_dict"])
        tensors = [*model.named_parameters(), *((n, getattr(model, n)) for n in _FINITE_BUFFERS)]
        bad = [n for n, v in tensors if not v.isfinite().all()]
        if bad:
            raise ValueError(
                f"{path} holds a {cls.__name__} with non-finite weights {bad}: it was trained on "
                "non-finite data or diverged; train it again"
            )
        return model

    def extra_repr(self) -> str:
        return f"task={self.task.name}, inputs={self.input_names}, outputs={self.output_names}"


class DynamicsModel(_TaskRegressor):
    """The surrogate of a task's one-step physics, f̂(s, u, φ) → s'.

    A fully connected network (by default the paper's: two hidden layers of 32, ELU, identity
    output) reads the state, the applied control (control noise included) and the task's
    physics parameters, in the order of ``task.physics_parameters``. Angle coordinates
    (``task.angle_dims``) enter as their cosine and sine, so nothing jumps at ±π. The network
    predicts the state change Δs (for angles the wrapped difference); :meth:`forward` adds it
    to the state and wraps the angles. Inputs and targets are normalised with statistics of the
    training data, stored as buffers next to the weights. The forward is one batched call
    over any leading shape, evaluated in chunks of 64k rows.

    Two input/output choices, both on by default, make the small network accurate where the
    physics are stiff (short poles, light pendulums): physical parameters are positive scale
    factors that act through products and ratios, so ``log_params`` feeds their logarithms;
    and ``clamp`` clamps each predicted next-state coordinate (not the angles) to its range in
    the training data, in training and prediction, which reproduces a saturation of the
    physics (Pendulum's ±8 rad/s) exactly and keeps predictions inside the data's support.

    Args:
        task: the task whose physics the model learns.

    Keyword Args:
        hidden: widths of the hidden layers.
        activation: ``"elu"``, ``"tanh"``, ``"relu"`` or ``"silu"``.
        log_params: feed ``log(φ)`` instead of φ (every physics parameter must be > 0).
        clamp: clamp predicted next states to the training data's range.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.models import DynamicsModel
        >>> from torchrl_prorl.tasks import Pendulum
        >>> task = Pendulum()
        >>> model = DynamicsModel(task)
        >>> model.input_names
        ['theta_dot', 'cos_theta', 'sin_theta', 'control', 'log_m', 'log_l', 'log_g']
        >>> params = task.default_uncertainty().nominal((5, 3))
        >>> model(torch.zeros(5, 3, 2), torch.zeros(5, 3, 1), params).shape
        torch.Size([5, 3, 2])
    """

    def __init__(
        self,
        task: Task,
        *,
        hidden: Sequence[int] = (32, 32),
        activation: str = "elu",
        log_params: bool = True,
        clamp: bool = True,
    ) -> None:
        self.log_params = bool(log_params)
        super().__init__(task, hidden=hidden, activation=activation, clamp=clamp)

    @property
    def _periodic(self) -> tuple[int, ...]:
        return tuple(self.task.angle_dims)

    def _config(self) -> dict:
        return {**super()._config(), "log_params": self.log_params}

    @property
    def input_names(self) -> list[str]:
        prefix = "log_" if self.log_params else ""
        params = [prefix + n for n in self.task.physics_parameters]
        return [*_state_feature_names(self.task), "control", *params]

    @property
    def output_names(self) -> list[str]:
        return list(self.task.state_names)

    def _params(self, params: Mapping[str, torch.Tensor], like: torch.Tensor) -> torch.Tensor:
        names = self.task.physics_parameters
        missing = [n for n in names if n not in params.keys()]
        if missing:
            raise ValueError(
                f"params of {self.task.name} must hold the physics parameters {list(names)}, "
                f"missing {missing}"
            )
        phi = torch.stack(torch.broadcast_tensors(*(params[n] for n in names)), -1).to(like)
        return phi.log() if self.log_params else phi

    def _features(
        self, state: torch.Tensor, control: torch.Tensor, params: Mapping[str, torch.Tensor]
    ) -> torch.Tensor:
        self.task.check_state(state)
        batch = state.shape[:-1]
        phi = self._params(params, state)
        return torch.cat(
            [
                *_state_features(self.task, state),
                _control_feature(control, batch).to(state),
                phi.expand(*batch, phi.shape[-1]),
            ],
            -1,
        )

    def delta(self, state: torch.Tensor, next_state: torch.Tensor) -> torch.Tensor:
        """The state change the network predicts: ``next_state - state``, angles wrapped."""
        change = next_state - state
        if self.task.angle_dims:
            dims = list(self.task.angle_dims)
            change[..., dims] = angle_normalize(change[..., dims])
        return change

    def _examples(self, data: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        state = data["state"]
        if self.log_params:
            small = {n: float(data["params", n].min()) for n in self.task.physics_parameters}
            if not all(v > 0 for v in small.values()):
                raise ValueError(
                    "with log_params every physics parameter must be > 0, got smallest values "
                    f"{small}"
                )
        x = self._features(state, data["control"], data["params"])
        return x, self.delta(state, data["next", "state"]), state

    def forward(
        self, state: torch.Tensor, control: torch.Tensor, params: Mapping[str, torch.Tensor]
    ) -> torch.Tensor:
        """The predicted next state ``[*batch, state_dim]``.

        Args:
            state: ``[*batch, state_dim]``.
            control: the applied control ``[*batch, 1]``.
            params: every physics parameter, each broadcastable to ``[*batch]``.
        """
        change = self._regress(self._features(state, control, params), state)
        return self.task.wrap(state + change.to(state.dtype))


class RewardModel(_TaskRegressor):
    """A learned reward r̂(s', u) for a task whose reward is not analytic.

    The paper allows one; the tasks here have analytic rewards, so PRO-RL uses
    ``task.reward``. The network reads the state reached (angles as cosine and sine) and the
    applied control, and is trained on ``("next", "reward")``; with ``clamp`` its prediction
    stays within the rewards seen in training.

    Args:
        task: the task.

    Keyword Args:
        hidden: widths of the hidden layers.
        activation: ``"elu"``, ``"tanh"``, ``"relu"`` or ``"silu"``.
        clamp: clamp predicted rewards to the training data's range.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.models import RewardModel
        >>> from torchrl_prorl.tasks import Pendulum
        >>> RewardModel(Pendulum())(torch.zeros(4, 2), torch.zeros(4, 1)).shape
        torch.Size([4, 1])
    """

    def __init__(
        self,
        task: Task,
        *,
        hidden: Sequence[int] = (32, 32),
        activation: str = "elu",
        clamp: bool = True,
    ) -> None:
        super().__init__(task, hidden=hidden, activation=activation, clamp=clamp)

    @property
    def input_names(self) -> list[str]:
        return [*_state_feature_names(self.task), "control"]

    @property
    def output_names(self) -> list[str]:
        return ["reward"]

    def _features(self, state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        self.task.check_state(state)
        control = _control_feature(control, state.shape[:-1]).to(state)
        return torch.cat([*_state_features(self.task, state), control], -1)

    def _examples(self, data: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        x = self._features(data["next", "state"], data["control"])
        reward = data["next", "reward"].to(x)
        return x, reward, torch.zeros_like(reward)

    def forward(self, state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        """The predicted reward ``[*batch, 1]`` of reaching ``state`` under ``control``."""
        zero = state.new_zeros(1)
        return self._regress(self._features(state, control), zero).to(state.dtype)
