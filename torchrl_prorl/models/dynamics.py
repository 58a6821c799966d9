"""The learned one-step dynamics f̂(s, u, φ) → s' (its training: :mod:`.fit`)."""
from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.modules import MLP

from torchrl_prorl import keys
from torchrl_prorl._io import atomic_torch_save, checked_torch_load, describe
from torchrl_prorl.models import fit as _fit
from torchrl_prorl.models.fit import SCHEDULES, FitReport  # noqa: F401 (SCHEDULES: see below)
from torchrl_prorl.tasks import Task, angle_normalize, make_task

__all__ = ["DynamicsModel", "EnsembleMLP"]

#: The hidden-layer activations of the dynamics network, by name.
ACTIVATIONS = {"elu": nn.ELU, "tanh": nn.Tanh, "relu": nn.ReLU, "silu": nn.SiLU}
# SCHEDULES lives in models.fit; recipes import it from here, which keeps working one release
# The normalisation buffers that are finite in every trained model (the clamp range may be inf).
_FINITE_BUFFERS = ("in_loc", "in_scale", "out_loc", "out_scale")
# Rows per network call: larger calls fault fresh activation pages every time (TORCHRL_NOTES).
_CHUNK = 65536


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


class EnsembleMLP(nn.Module):
    """``members`` fully connected networks of one architecture, evaluated in one batched call.

    Each layer holds a weight ``[members, in, out]`` and a bias ``[members, 1, out]``, drawn as
    :class:`torch.nn.Linear` draws its own, independently for every member; :meth:`forward`
    maps ``[members, rows, in]`` to ``[members, rows, out]`` with one ``baddbmm`` a layer.

    Examples:
        >>> import torch
        >>> net = EnsembleMLP(3, 2, hidden=(8,), activation="elu", members=4)
        >>> net(torch.zeros(4, 5, 3)).shape
        torch.Size([4, 5, 2])
    """

    def __init__(
        self, n_in: int, n_out: int, *, hidden: Sequence[int], activation: str, members: int
    ) -> None:
        super().__init__()
        widths = [n_in, *hidden, n_out]
        self.weights, self.biases = nn.ParameterList(), nn.ParameterList()
        for fan_in, fan_out in zip(widths[:-1], widths[1:]):
            bound = 1 / math.sqrt(fan_in)  # nn.Linear's default bound, weights and biases alike
            for params, shape in ((self.weights, (fan_in, fan_out)), (self.biases, (1, fan_out))):
                params.append(nn.Parameter(torch.empty(members, *shape).uniform_(-bound, bound)))
        self.activation = ACTIVATIONS[activation]()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        last = len(self.weights) - 1
        for i, (weight, bias) in enumerate(zip(self.weights, self.biases)):
            x = torch.baddbmm(bias, x, weight)
            x = self.activation(x) if i < last else x
        return x


def _control_feature(control: torch.Tensor, batch: torch.Size, dim: int) -> torch.Tensor:
    if not isinstance(control, torch.Tensor) or control.shape[-1:] != (dim,):
        got = tuple(control.shape) if isinstance(control, torch.Tensor) else type(control).__name__
        raise ValueError(f"control must have shape [*batch, {dim}], got {got}")
    return control.expand(*batch, dim)


class DynamicsModel(nn.Module):
    """The surrogate of a task's one-step physics, f̂(s, u, φ) → s'.

    A fully connected network (by default the paper's: two hidden layers of 32, ELU, identity
    output) reads the state, the applied control (control noise included) and the task's
    physics parameters, in the order of ``task.physics_parameters``. Angle coordinates
    (``task.angle_dims``) enter as their cosine and sine, so nothing jumps at ±π. The network
    predicts the state change Δs (for angles the wrapped difference); :meth:`forward` adds it
    to the state and wraps the angles. Inputs and targets are normalised with statistics of the
    training data, stored as buffers next to the weights. The forward is one batched call
    over any leading shape, evaluated in chunks of 64k rows. With ``clamp``, the next state
    ``state + Δs`` is clamped to its range in the training data, in training as in prediction,
    except on the angles.

    Two input/output choices, both on by default, make the small network accurate where the
    physics are stiff (short poles, light pendulums): physical parameters are positive scale
    factors that act through products and ratios, so ``log_params`` feeds their logarithms;
    and ``clamp`` clamps each predicted next-state coordinate (not the angles) to its range in
    the training data, in training and prediction, which reproduces a saturation of the
    physics (Pendulum's ±8 rad/s) exactly and keeps predictions inside the data's support.

    With ``members=E > 1`` the model is an ensemble of E such networks (:class:`EnsembleMLP`),
    each drawn and trained on its own (own initial weights, own order of the data), sharing the
    normalisation. A call evaluates row ``i`` of its flattened batch with member ``i mod E``:
    in :class:`~torchrl_prorl.envs.SurrogateEnv` every env row and each of its K realizations
    keeps one member, so the K realizations of a step span the members, and where they
    disagree the estimated ``Pr(r ≥ r_threshold)`` falls: the policy is paid to stay where the
    data pins the dynamics down, rather than to exploit one network's errors.

    Args:
        task: the task whose physics the model learns.

    Keyword Args:
        hidden: widths of the hidden layers.
        activation: ``"elu"``, ``"tanh"``, ``"relu"`` or ``"silu"``.
        log_params: feed ``log(φ)`` instead of φ (every physics parameter must be > 0).
        clamp: clamp predicted next states to the training data's range.
        members: networks in the ensemble (1: one network, the paper's).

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
        members: int = 1,
    ) -> None:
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
        if isinstance(members, bool) or not isinstance(members, int) or members < 1:
            raise ValueError(f"members must be an int >= 1, got {members!r}")
        self.task = task
        self.hidden = hidden
        self.activation = activation
        self.clamp = bool(clamp)
        self.log_params = bool(log_params)
        self.members = members
        n_in, n_out = len(self.input_names), len(self.output_names)
        self.net = (
            MLP(
                in_features=n_in,
                out_features=n_out,
                num_cells=list(hidden),
                depth=len(hidden),
                activation_class=ACTIVATIONS[activation],
            )
            if members == 1
            else EnsembleMLP(n_in, n_out, hidden=hidden, activation=activation, members=members)
        )
        self.register_buffer("in_loc", torch.zeros(n_in))
        self.register_buffer("in_scale", torch.ones(n_in))
        self.register_buffer("out_loc", torch.zeros(n_out))
        self.register_buffer("out_scale", torch.ones(n_out))
        self.register_buffer("out_low", torch.full((n_out,), -math.inf))
        self.register_buffer("out_high", torch.full((n_out,), math.inf))

    def _config(self) -> dict:
        """The keyword arguments that rebuild this architecture."""
        return {
            "hidden": list(self.hidden),
            "activation": self.activation,
            "clamp": self.clamp,
            "log_params": self.log_params,
            "members": self.members,
        }

    @property
    def input_names(self) -> list[str]:
        prefix = "log_" if self.log_params else ""
        params = [prefix + n for n in self.task.physics_parameters]
        k = self.task.control_dim
        controls = ["control"] if k == 1 else [f"control_{i}" for i in range(k)]
        return [*_state_feature_names(self.task), *controls, *params]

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
                _control_feature(control, batch, self.task.control_dim).to(state),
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
        state = data[keys.STATE]
        if self.log_params:
            small = {n: float(data[keys.PARAMS, n].min()) for n in self.task.physics_parameters}
            if not all(v > 0 for v in small.values()):
                raise ValueError(
                    "with log_params every physics parameter must be > 0, got smallest values "
                    f"{small}"
                )
        x = self._features(state, data[keys.CONTROL], data[keys.PARAMS])
        return x, self.delta(state, data["next", keys.STATE]), state

    def forward(
        self, state: torch.Tensor, control: torch.Tensor, params: Mapping[str, torch.Tensor]
    ) -> torch.Tensor:
        """The predicted next state ``[*batch, state_dim]``.

        Args:
            state: ``[*batch, state_dim]``.
            control: the applied control ``[*batch, task.control_dim]``.
            params: every physics parameter, each broadcastable to ``[*batch]``.
        """
        change = self._regress(self._features(state, control, params), state)
        return self.task.wrap(state + change.to(state.dtype))

    def _output(self, z: torch.Tensor, offset: torch.Tensor) -> torch.Tensor:
        """Raw targets from the network's normalised output ``z``, clamped if asked."""
        y = z * self.out_scale + self.out_loc
        if self.clamp:
            y = torch.minimum(torch.maximum(offset + y, self.out_low), self.out_high) - offset
        return y

    def _rows_forward(self, x: torch.Tensor) -> torch.Tensor:
        """Normalised outputs of normalised features ``[rows, inputs]``, row ``i`` by member
        ``i mod members``."""
        E, rows = self.members, x.shape[0]
        if E == 1:
            return self.net(x)
        x = torch.cat([x, x.new_zeros(-rows % E, x.shape[1])])  # rows padded to a multiple of E
        z = self.net(x.reshape(-1, E, x.shape[1]).transpose(0, 1))
        return z.transpose(0, 1).reshape(-1, z.shape[-1])[:rows]

    def _regress(self, x: torch.Tensor, offset: torch.Tensor) -> torch.Tensor:
        """Raw targets of raw features ``[*batch, inputs]``, evaluated in chunks of rows."""
        batch, n_out = x.shape[:-1], self.out_loc.shape[0]
        x = x.reshape(-1, x.shape[-1]).to(self.in_loc.dtype)
        offset = offset.expand(*batch, n_out).reshape(-1, n_out).to(x.dtype)
        chunk = _CHUNK - _CHUNK % self.members  # a row's member is the same in its chunk
        chunks = [
            self._output(self._rows_forward((c - self.in_loc) / self.in_scale), o)
            for c, o in zip(x.split(chunk), offset.split(chunk))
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
        periodic = list(self.task.angle_dims)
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

    # the method's body and docstring live in models/fit.py, so no argument list is repeated here
    fit = _fit.fit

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
        if blob.get("class") != cls.__name__:
            raise ValueError(f"{path} holds {describe(blob)}, not a {cls.__name__}")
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
        members = f", members={self.members}" if self.members > 1 else ""
        names = f"inputs={self.input_names}, outputs={self.output_names}"
        return f"task={self.task.name}, {names}{members}"
