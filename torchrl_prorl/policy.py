"""The actor-critic networks of PRO-RL's PPO, and the policy file that ``load_policy`` reads.

The actor reads the raw ``"observation"`` of the task (the scaling to unit range is part of the
network), so a saved policy drives ``torchrl.envs.GymEnv(task.gym_id)`` with no adapter.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import torch
from tensordict import TensorDictBase
from tensordict.nn import (
    NormalParamExtractor,
    ProbabilisticTensorDictSequential,
    TensorDictModule,
    TensorDictModuleBase,
    TensorDictSequential,
)
from torch import nn
from torchrl.envs import ExplorationType, Transform
from torchrl.modules import (
    MLP,
    ActorValueOperator,
    GRUModule,
    OneHotCategorical,
    ProbabilisticActor,
    TanhNormal,
    ValueOperator,
)
from torchrl.modules.utils import get_env_transforms_from_module, get_primers_from_module

from torchrl_prorl import keys
from torchrl_prorl._io import POLICY_FORMAT, atomic_torch_save, checked_torch_load, describe
from torchrl_prorl.history import HISTORY_KEY, HistoryPush, HistoryStart, check_window
from torchrl_prorl.tasks import Task, make_task

__all__ = [
    "POLICIES",
    "POLICY_BUILDERS",
    "PolicyParts",
    "EstimatorLoss",
    "make_policy",
    "RECURRENT_KEY",
    "ESTIMATE_KEY",
    "phi_estimator",
    "make_actor_critic",
    "probabilistic_actor",
    "policy_transforms",
    "save_policy",
    "load_policy",
]

#: The root entry holding a ``"recurrent"`` policy's GRU state ``[*batch, 1, hidden[0]]``.
RECURRENT_KEY = keys.RECURRENT_STATE
#: The entry an ``"osi"`` policy's estimator writes: the estimated log φ
#: ``[*batch, len(task.physics_parameters)]``.
ESTIMATE_KEY = keys.PHI_ESTIMATE

_FORMAT = POLICY_FORMAT
#: The activations of the actor and critic networks, by name.
ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU}


class _Scale(nn.Module):
    """Divides the observation by a fixed per-coordinate scale, in the network's dtype (an env
    of float64 observations, as gymnasium's MuJoCo envs are, drives a float32 policy); an
    observation of another size (a policy driving another task's env) is refused by name, not
    deep in a matmul."""

    def __init__(self, scale: Sequence[float], task_name: str) -> None:
        super().__init__()
        self.register_buffer("scale", torch.tensor(scale, dtype=torch.float32))
        self.task_name = task_name

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.shape[-1:] != self.scale.shape:
            raise ValueError(
                f"this policy was trained on {self.task_name} and reads observations of size "
                f"{self.scale.shape[0]}, got shape {tuple(x.shape)}"
            )
        return x.to(self.scale.dtype) / self.scale


class _OneHotCategorical(OneHotCategorical):
    """torchrl's one-hot categorical whose mode is the first most probable choice.

    torchrl's mode marks every choice tied for the maximum, and normalised logits that differ
    by less than their rounding tie: ``[1, 1]`` is no action (CartPole rejects it).
    """

    @property
    def mode(self) -> torch.Tensor:
        return nn.functional.one_hot(self.logits.argmax(-1), self.logits.shape[-1])

    @property
    def deterministic_sample(self) -> torch.Tensor:
        return self.mode


def _mlp(in_features: int, out_features: int, hidden: Sequence[int], activation: str) -> MLP:
    if activation not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {activation!r}")
    return MLP(
        in_features=in_features,
        out_features=out_features,
        num_cells=list(hidden),
        activation_class=ACTIVATIONS[activation],
    )


class _WindowFeatures(nn.Module):
    """The scaled observation beside the scaled, flattened window of past steps."""

    def __init__(
        self, observation_scale: Sequence[float], action_scale: Sequence[float], task_name: str
    ) -> None:
        super().__init__()
        self.observation = _Scale(observation_scale, task_name)
        self.row = _Scale([*observation_scale, *action_scale], task_name)

    def forward(self, observation: torch.Tensor, history: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.observation(observation), self.row(history).flatten(-2)], -1)


class _EstimateFeatures(nn.Module):
    """The scaled observation beside an estimate of log φ."""

    def __init__(self, observation_scale: Sequence[float], task_name: str) -> None:
        super().__init__()
        self.observation = _Scale(observation_scale, task_name)

    def forward(self, observation: torch.Tensor, estimate: torch.Tensor) -> torch.Tensor:
        scaled = self.observation(observation)  # in the network's dtype
        return torch.cat([scaled, estimate.to(scaled.dtype)], -1)


def log_params(*params: torch.Tensor) -> torch.Tensor:
    """Physical parameters as the networks read them and an ``"osi"`` estimator estimates
    them: their logarithms (floored at 1e-6), stacked along a last dim, one column each.

    Examples:
        >>> log_params(torch.tensor([1.0, 2.0]), torch.tensor([1.0, 0.5])).exp()
        tensor([[1.0000, 1.0000],
                [2.0000, 0.5000]])
    """
    return torch.stack(params, -1).clamp_min(1e-6).log()


class _Net(nn.Module):
    """Features of the inputs, then a network (one module, whatever the number of inputs).

    The last ``num_params`` inputs are physical parameters (a critic that reads φ), fed as
    logarithms beside the features of the others.
    """

    def __init__(self, features: nn.Module, net: nn.Module, num_params: int = 0) -> None:
        super().__init__()
        self.features, self.net, self.num_params = features, net, num_params

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        if not self.num_params:
            return self.net(self.features(*inputs))
        observed = inputs[: -self.num_params]
        params = log_params(*inputs[-self.num_params :])
        return self.net(torch.cat([self.features(*observed), params.to(observed[0].dtype)], -1))


def _action_scale(task: Task) -> list[float]:
    spec = task.action_spec()
    if task.discrete:
        return [1.0] * spec.shape[-1]
    return spec.space.high.abs().clamp_min(1e-6).reshape(-1).tolist()


class EstimatorLoss(nn.Module):
    """UP-OSI's auxiliary loss: the squared error of the estimator's log φ against the
    episodes' true φ (a batch's ``("params", name)``, which every env of this package carries).

    :class:`~torchrl_prorl.training.PPO` adds it to each minibatch's loss as :attr:`key`.

    Args:
        estimator: the module writing ``"phi_estimate"``, with its ``parameter_names``.

    Examples:
        >>> from tensordict import TensorDict
        >>> from torchrl_prorl.tasks import Pendulum
        >>> parts = make_policy(Pendulum(), policy="osi", window=2)
        >>> loss = parts.auxiliary_loss
        >>> td = TensorDict(observation=torch.zeros(4, 3), history=torch.zeros(4, 2, 4),
        ...                 params=TensorDict(m=torch.ones(4), l=torch.ones(4), g=torch.ones(4),
        ...                                   batch_size=[4]),
        ...                 batch_size=[4])
        >>> loss.key, loss(td).shape
        ('loss_estimator', torch.Size([]))
        >>> loss.check(td.exclude("params"))
        Traceback (most recent call last):
        ...
        KeyError: "an 'osi' policy learns ... lacks [('params', 'm'), ('params', 'l'), ..."
    """

    #: the name of its term among PPO's losses
    key = "loss_estimator"

    def __init__(self, estimator: TensorDictModule) -> None:
        super().__init__()
        self.estimator = estimator

    def forward(self, minibatch: TensorDictBase) -> torch.Tensor:
        names = self.estimator.parameter_names
        target = log_params(*(minibatch[keys.PARAMS, n] for n in names))
        target = target.reshape(*minibatch.shape, -1)
        estimate = self.estimator.module(*(minibatch[key] for key in self.estimator.in_keys))
        return (estimate - target.to(estimate.dtype)).pow(2).mean()

    def check(self, batch: TensorDictBase) -> None:
        """Raises a ``KeyError`` naming the entries of φ that ``batch`` lacks."""
        present = batch.keys(True)
        missing = [n for n in self.estimator.parameter_names if (keys.PARAMS, n) not in present]
        if missing:
            raise KeyError(
                f"an 'osi' policy learns its estimate from the episodes' true φ: the batch lacks "
                f"{[(keys.PARAMS, n) for n in missing]} (every env of this package writes them)"
            )


class PolicyParts(NamedTuple):
    """What a policy builder returns (:func:`make_policy`).

    Attributes:
        actor: the acting policy.
        critic: the value module writing ``"state_value"``.
        auxiliary_loss: a loss module PPO adds to its own (``forward(minibatch)``, with a
            ``key`` and a ``check(batch)``), or ``None``: UP-OSI's :class:`EstimatorLoss`.

    Examples:
        >>> from torchrl_prorl.tasks import Pendulum
        >>> parts = make_policy(Pendulum(), policy="osi", hidden=(16,))
        >>> loss = parts.auxiliary_loss
        >>> type(loss).__name__, any(m is loss.estimator for m in parts.actor.modules())
        ('EstimatorLoss', True)
    """

    actor: TensorDictModuleBase
    critic: ValueOperator
    auxiliary_loss: EstimatorLoss | None


@dataclass(frozen=True)
class _Settings:
    """The network settings a builder reads, with the task's sizes."""

    task: Task
    hidden: Sequence[int]
    activation: str
    shared: bool
    deterministic: bool
    window: int
    critic_params: bool

    @property
    def sizes(self) -> tuple[int, int]:
        """The observation's and the action's sizes."""
        return self.task.observation_dim, self.task.action_spec().shape[-1]

    def mlp(self, in_features: int, out_features: int, hidden: Sequence[int] | None = None) -> MLP:
        hidden = self.hidden if hidden is None else hidden
        return _mlp(in_features, out_features, hidden, self.activation)


class _Inputs(NamedTuple):
    """What a network reads: its keys, their size once turned to features, and the module
    that turns them (a factory: each network gets its own)."""

    keys: list
    size: int
    features: Callable[[], nn.Module]


def _observation_inputs(s: _Settings) -> _Inputs:
    def features() -> nn.Module:
        return _Scale(s.task.observation_scale, s.task.name)

    return _Inputs([keys.OBSERVATION], s.task.observation_dim, features)


def _window_inputs(s: _Settings, window: int) -> _Inputs:
    """The observation and the window of its last ``window`` steps (``torchrl_prorl.history``)."""
    obs_dim, action_dim = s.sizes
    return _Inputs(
        [keys.OBSERVATION, HISTORY_KEY],
        obs_dim + check_window(window) * (obs_dim + action_dim),
        lambda: _WindowFeatures(s.task.observation_scale, _action_scale(s.task), s.task.name),
    )


def _n_out(task: Task) -> int:
    """The actor network's outputs: a logit per action, or a location and a scale per coordinate."""
    spec = task.action_spec()
    return spec.space.n if task.discrete else 2 * spec.shape[-1]


def _probabilistic(s: _Settings, actor_net: TensorDictModuleBase) -> ProbabilisticActor:
    """The actor distribution over ``actor_net``'s ``"actor_out"``: categorical over one-hot
    actions, or TanhNormal over the action bounds."""
    spec = s.task.action_spec()
    if s.task.discrete:
        head = TensorDictModule(nn.Identity(), ["actor_out"], ["logits"])
        dist_keys, dist_class, dist_kwargs = ["logits"], _OneHotCategorical, {}
    else:
        head = TensorDictModule(NormalParamExtractor(), ["actor_out"], ["loc", "scale"])
        dist_keys, dist_class = ["loc", "scale"], TanhNormal
        dist_kwargs = {"low": spec.space.low, "high": spec.space.high}
    return ProbabilisticActor(
        TensorDictSequential(actor_net, head),
        in_keys=dist_keys,
        out_keys=["action"],
        spec=spec,
        distribution_class=dist_class,
        distribution_kwargs=dist_kwargs,
        return_log_prob=True,
        default_interaction_type=(
            ExplorationType.DETERMINISTIC if s.deterministic else ExplorationType.RANDOM
        ),
    )


def _critic(s: _Settings, inputs: _Inputs) -> ValueOperator:
    """A feed-forward critic of ``inputs`` (with ``critic_params``, also φ)."""
    params = [(keys.PARAMS, n) for n in s.task.physics_parameters] if s.critic_params else []
    net = _Net(inputs.features(), s.mlp(inputs.size + len(params), 1), len(params))
    return ValueOperator(net, in_keys=[*inputs.keys, *params])


def _feed_forward(
    s: _Settings, inputs: _Inputs, critic_inputs: _Inputs | None = None
) -> tuple[TensorDictModuleBase, ValueOperator]:
    """A feed-forward actor of ``inputs`` and a critic of ``critic_inputs`` (by default the
    same), or with ``shared`` TorchRL's :class:`~torchrl.modules.ActorValueOperator`: one
    trunk, then a linear head for each."""
    if not s.shared:
        actor_mlp = _Net(inputs.features(), s.mlp(inputs.size, _n_out(s.task)))
        actor_net = TensorDictModule(actor_mlp, inputs.keys, ["actor_out"])
        critic = _critic(s, critic_inputs or inputs)
        return _probabilistic(s, actor_net), critic
    width = s.hidden[-1]
    trunk_net = nn.Sequential(s.mlp(inputs.size, width, s.hidden[:-1]), ACTIVATIONS[s.activation]())
    trunk = TensorDictModule(_Net(inputs.features(), trunk_net), inputs.keys, ["hidden"])
    actor_net = TensorDictModule(nn.Linear(width, _n_out(s.task)), ["hidden"], ["actor_out"])
    value_head = ValueOperator(nn.Linear(width, 1), in_keys=["hidden"])
    operator = ActorValueOperator(trunk, _probabilistic(s, actor_net), value_head)
    return operator.get_policy_operator(), operator.get_value_operator()


def _windowed(
    s: _Settings,
    window: int,
    actor: TensorDictModuleBase,
    *,
    estimator: TensorDictModule | None = None,
    carried: dict | None = None,
) -> TensorDictSequential:
    """``actor`` between the start and the push of its window (and of the ``carried`` state),
    after the ``estimator`` if any."""
    obs_dim, action_dim = s.sizes
    return TensorDictSequential(
        HistoryStart(window, obs_dim, action_dim, carried),
        *([estimator] if estimator is not None else []),
        actor,
        HistoryPush(window, obs_dim, action_dim),
    )


def _mlp_policy(s: _Settings) -> PolicyParts:
    """The current observation."""
    return PolicyParts(*_feed_forward(s, _observation_inputs(s)), None)


def _history_policy(s: _Settings) -> PolicyParts:
    """The observation and a window of past steps, for both networks."""
    actor, critic = _feed_forward(s, _window_inputs(s, s.window))
    return PolicyParts(_windowed(s, s.window, actor), critic, None)


def _recurrent_policy(s: _Settings) -> PolicyParts:
    """A GRU over the observation and the previous step (a window of one); a feed-forward critic."""
    inputs = _window_inputs(s, 1)
    memory = s.hidden[0]
    actor_net = TensorDictSequential(
        TensorDictModule(inputs.features(), inputs.keys, ["memory_in"]),
        GRUModule(
            input_size=inputs.size,
            hidden_size=memory,
            in_keys=["memory_in", RECURRENT_KEY],
            out_keys=["memory", ("next", RECURRENT_KEY)],
        ),
        TensorDictModule(s.mlp(memory, _n_out(s.task), s.hidden[1:]), ["memory"], ["actor_out"]),
    )
    critic = _critic(s, inputs)
    actor = _windowed(s, 1, _probabilistic(s, actor_net), carried={RECURRENT_KEY: (1, memory)})
    return PolicyParts(actor, critic, None)


def _osi_policy(s: _Settings) -> PolicyParts:
    """UP-OSI: an estimator of log φ from a window of past steps; the actor reads the
    observation and the estimate, the critic the observation and the window."""
    window = _window_inputs(s, s.window)
    n_params = len(s.task.physics_parameters)
    estimator_net = _Net(window.features(), s.mlp(window.size, n_params))
    estimator = TensorDictModule(estimator_net, window.keys, [ESTIMATE_KEY])
    estimator.parameter_names = tuple(s.task.physics_parameters)  # the order of its outputs
    estimate = _Inputs(
        [keys.OBSERVATION, ESTIMATE_KEY],
        s.task.observation_dim + n_params,
        lambda: _EstimateFeatures(s.task.observation_scale, s.task.name),
    )
    actor, critic = _feed_forward(s, estimate, critic_inputs=window)
    actor = _windowed(s, s.window, actor, estimator=estimator)
    return PolicyParts(actor, critic, EstimatorLoss(estimator))


#: The builder of each policy kind of :func:`make_policy`.
POLICY_BUILDERS: dict[str, Callable[[_Settings], PolicyParts]] = {
    "mlp": _mlp_policy,
    "history": _history_policy,
    "recurrent": _recurrent_policy,
    "osi": _osi_policy,
}
#: The policy kinds of :func:`make_policy`.
POLICIES = tuple(POLICY_BUILDERS)
#: The policy kinds whose actor and critic read different inputs, so cannot share a trunk.
SEPARATE_NETWORK_POLICIES = ("recurrent", "osi")


def make_policy(
    task: Task,
    *,
    hidden: Sequence[int] = (64, 64),
    activation: str = "tanh",
    shared: bool = False,
    deterministic: bool = False,
    policy: str = "mlp",
    window: int = 8,
    critic_params: bool = False,
) -> PolicyParts:
    """The PPO actor and critic for ``task``, and the auxiliary loss of its policy kind.

    Each kind is a builder of :data:`POLICY_BUILDERS`.

    CartPole gets a categorical actor over one-hot actions, Pendulum a TanhNormal actor over
    ``[-max_torque, max_torque]``. Both read ``"observation"`` and write ``"action"`` (and
    ``"action_log_prob"``); the critic writes ``"state_value"``.

    With ``policy="history"`` both networks also read the last ``window`` observations and
    actions (:mod:`torchrl_prorl.history`): the actor is then ``TensorDictSequential(
    HistoryStart, ProbabilisticActor, HistoryPush)``, which reads ``"is_init"`` and carries
    ``"history"`` as TorchRL's recurrent modules carry their state; :func:`probabilistic_actor`
    gives its probabilistic part (what a PPO loss needs) and :func:`policy_transforms` the env
    transforms it needs.

    With ``policy="recurrent"`` the actor's first layer is a GRU (TorchRL's
    :class:`~torchrl.modules.GRUModule`, ``hidden[0]`` units, the rest of ``hidden`` after it)
    over the observation and the previous step's observation and action (a window of one step,
    carried as above); its state travels under ``"recurrent_state"`` the same way. PPO trains it
    on whole rows of the collected batch in recurrent mode (:class:`~torchrl_prorl.training.PPO`).
    The critic is feed-forward over the same inputs (with ``critic_params``, also φ).

    With ``policy="osi"`` (UP-OSI, Yu et al. 2017) an estimator network reads the observation
    and the window of the last ``window`` steps and writes its estimate of log φ under
    ``"phi_estimate"`` (one value per ``task.physics_parameters``); the actor and the critic read
    the observation and that estimate (the critic, the observation and the window).
    :class:`~torchrl_prorl.training.PPO`, given the :class:`EstimatorLoss` this returns, trains
    the estimator by regression on the episode's true φ, which every env of this package carries
    under ``"params"`` (on the surrogate, φ is known for free), while the actor learns to act on
    the estimate it will have when deployed; :func:`phi_estimator` finds the estimator in an actor.

    Args:
        task: the task.

    Keyword Args:
        hidden: hidden layer sizes of each network (or of the shared trunk).
        activation: ``"tanh"``, ``"relu"`` or ``"elu"``.
        shared: share one trunk between actor and critic (heads are linear), as TorchRL's
            :class:`~torchrl.modules.ActorValueOperator`, whose policy and value operators
            the actor and the critic are.
        deterministic: the actor's default interaction is its mode (the exported policy).
        policy: one of :data:`POLICIES`: ``"mlp"`` (the current observation),
            ``"history"`` (and a window of past steps), ``"recurrent"`` (a GRU) or ``"osi"``
            (an estimate of φ from a window of past steps).
        window: H, the steps of a ``"history"`` or ``"osi"`` policy's window.
        critic_params: the critic also reads the episode's true φ (``("params", name)`` for
            each of ``task.physics_parameters``), which every env of this package carries: an
            asymmetric actor-critic, whose values tell the plants apart while the actor must
            infer them. Not with ``shared``.

    Returns:
        the :class:`PolicyParts`: actor, critic and auxiliary loss (``None`` but for ``"osi"``).

    Examples:
        >>> from tensordict import TensorDict
        >>> import torch
        >>> from torchrl_prorl.policy import make_actor_critic, make_policy
        >>> from torchrl_prorl.tasks import CartPole, Pendulum
        >>> actor, critic = make_actor_critic(CartPole())
        >>> td = actor(TensorDict(observation=torch.zeros(5, 4), batch_size=[5]))
        >>> td["action"].shape, critic(td)["state_value"].shape
        (torch.Size([5, 2]), torch.Size([5, 1]))
        >>> actor, critic = make_actor_critic(Pendulum(), policy="history", window=4)
        >>> td = TensorDict(observation=torch.zeros(5, 3), is_init=torch.ones(5, 1, dtype=torch.bool),
        ...                 batch_size=[5])
        >>> actor(td)["next", "history"].shape, critic(td)["state_value"].shape
        (torch.Size([5, 4, 4]), torch.Size([5, 1]))
        >>> actor, critic = make_actor_critic(Pendulum(), policy="recurrent", hidden=(32, 32))
        >>> td = TensorDict(observation=torch.zeros(5, 3), is_init=torch.ones(5, 1, dtype=torch.bool),
        ...                 batch_size=[5])
        >>> actor(td)["next", "recurrent_state"].shape, critic(td)["state_value"].shape
        (torch.Size([5, 1, 32]), torch.Size([5, 1]))
        >>> actor, critic, estimator_loss = make_policy(Pendulum(), policy="osi", window=4)
        >>> td = TensorDict(observation=torch.zeros(5, 3), is_init=torch.ones(5, 1, dtype=torch.bool),
        ...                 batch_size=[5])
        >>> actor(td)["phi_estimate"].shape, critic(td)["state_value"].shape  # log m, l, g
        (torch.Size([5, 3]), torch.Size([5, 1]))
        >>> estimator_loss.key, make_policy(Pendulum()).auxiliary_loss is None
        ('loss_estimator', True)
    """
    if policy not in POLICY_BUILDERS:
        raise ValueError(f"policy must be one of {POLICIES}, got {policy!r}")
    if shared and (critic_params or policy in SEPARATE_NETWORK_POLICIES):
        what = "critic_params=True" if critic_params else f"policy={policy!r}"
        raise ValueError(f"{what} needs separate networks (shared=False)")
    settings = _Settings(task, hidden, activation, shared, deterministic, window, critic_params)
    return POLICY_BUILDERS[policy](settings)


def make_actor_critic(task: Task, **network: Any) -> tuple[TensorDictModuleBase, ValueOperator]:
    """The actor and the critic of :func:`make_policy` (the same keyword arguments), for a
    caller with no use for the auxiliary loss.

    Examples:
        >>> from torchrl_prorl.tasks import CartPole
        >>> actor, critic = make_actor_critic(CartPole(), hidden=(16,))
        >>> critic.in_keys
        ['observation']
    """
    actor, critic, _ = make_policy(task, **network)
    return actor, critic


def probabilistic_actor(actor: nn.Module) -> ProbabilisticTensorDictSequential:
    """The probabilistic part of an actor of :func:`make_actor_critic` (what PPO's loss reads).

    Examples:
        >>> from torchrl_prorl.tasks import Pendulum
        >>> actor, _ = make_actor_critic(Pendulum(), policy="history")
        >>> type(probabilistic_actor(actor)).__name__
        'ProbabilisticActor'
    """
    if isinstance(actor, ProbabilisticTensorDictSequential):
        return actor
    found = [m for m in actor.modules() if isinstance(m, ProbabilisticTensorDictSequential)]
    if len(found) != 1:
        raise ValueError(
            f"actor must hold exactly one probabilistic module, found {len(found)} in "
            f"{type(actor).__name__}"
        )
    return found[0]


def phi_estimator(actor: nn.Module) -> TensorDictModule | None:
    """The φ estimator of an ``"osi"`` actor (the module writing ``"phi_estimate"``), else ``None``.

    Examples:
        >>> from torchrl_prorl.tasks import Pendulum
        >>> phi_estimator(make_actor_critic(Pendulum())[0]) is None
        True
        >>> phi_estimator(make_actor_critic(Pendulum(), policy="osi")[0]).out_keys
        ['phi_estimate']
    """
    found = [
        m for m in actor.modules() if isinstance(m, TensorDictModule) and m.out_keys == [ESTIMATE_KEY]
    ]
    return found[0] if found else None


def policy_transforms(policy: nn.Module) -> Transform | None:
    """The env transforms a policy with memory needs (``InitTracker`` and its primers).

    ``None`` for a memoryless policy. ``GymEnv(id, policy=policy)`` adds the same ones itself.

    Examples:
        >>> from torchrl_prorl.tasks import Pendulum
        >>> policy_transforms(make_actor_critic(Pendulum())[0]) is None
        True
        >>> transforms = policy_transforms(make_actor_critic(Pendulum(), policy="history")[0])
        >>> [type(t).__name__ for t in transforms]
        ['InitTracker', 'TensorDictPrimer']
    """
    if get_primers_from_module(policy, warn=False) is None:
        return None
    return get_env_transforms_from_module(policy)


def save_policy(path: str | os.PathLike, actor: nn.Module, task: Task, **network: object) -> Path:
    """Writes the actor's weights and architecture to ``path`` atomically (``policy.pt``).

    ``network`` holds the keyword arguments ``make_actor_critic`` built the actor with.

    Args:
        path: the file to write.
        actor: the actor built by :func:`make_actor_critic`.
        task: its task (a registered one, so that :func:`load_policy` can rebuild it).
        network: ``hidden``, ``activation``, ``shared``, ``policy`` and ``window`` as given
            to :func:`make_actor_critic`.

    Returns:
        ``path``.

    Examples:
        >>> import tempfile, os, torch
        >>> from tensordict import TensorDict
        >>> from torchrl_prorl.policy import load_policy, make_actor_critic, save_policy
        >>> from torchrl_prorl.tasks import Pendulum
        >>> actor, _ = make_actor_critic(Pendulum(), hidden=(16,))
        >>> path = save_policy(os.path.join(tempfile.mkdtemp(), "policy.pt"), actor, Pendulum(),
        ...                    hidden=(16,))
        >>> policy = load_policy(path)
        >>> td = TensorDict(observation=torch.zeros(4, 3), batch_size=[4])
        >>> action = policy(td)["action"]
        >>> action.shape, bool((action.abs() <= 2).all())
        (torch.Size([4, 1]), True)
    """
    path = Path(path)
    payload = {
        "format": _FORMAT,
        "task": task.name,
        "network": dict(network),
        "state_dict": {k: v.detach().cpu() for k, v in actor.state_dict().items()},
    }
    return atomic_torch_save(payload, path)


def load_policy(
    path: str | os.PathLike, *, kind: str | None = None, task: str | None = None
) -> TensorDictModuleBase:
    """Loads the deterministic policy saved by a recipe run (its ``policy.pt``).

    The policy reads ``"observation"`` and writes ``"action"`` in exactly the format of
    ``torchrl.envs.GymEnv`` for the task's gymnasium id (CartPole-v1: one-hot actions;
    Pendulum-v1: a torque in [-2, 2]); it drives ``GymEnv`` with no adapter. A policy with
    memory (``"history"``, ``"recurrent"``, ``"osi"``) also reads ``"is_init"`` and carries its window
    (and GRU state) under ``"next"``, as TorchRL's recurrent modules do:
    ``GymEnv(id, policy=policy)`` adds the transforms it needs (:func:`policy_transforms`).

    Args:
        path: the policy file.

    Keyword Args:
        kind: if given, the policy kind (one of :data:`POLICIES`) the caller expects; a file of
            another kind raises.
        task: if given, the name of the task the caller acts in (``"pendulum"``); a policy
            trained on another task raises.

    Examples:
        >>> import tempfile, os
        >>> from torchrl.envs import GymEnv
        >>> from torchrl_prorl import load_policy
        >>> from torchrl_prorl.policy import make_actor_critic, save_policy
        >>> from torchrl_prorl.tasks import CartPole
        >>> actor, _ = make_actor_critic(CartPole())
        >>> path = save_policy(os.path.join(tempfile.mkdtemp(), "policy.pt"), actor, CartPole())
        >>> GymEnv("CartPole-v1").rollout(10, load_policy(path))["action"].shape[-1]
        2
        >>> load_policy(path, kind="history")
        Traceback (most recent call last):
        ...
        ValueError: ...policy.pt' holds a 'mlp' policy, expected kind='history'
        >>> load_policy(path, task="pendulum")
        Traceback (most recent call last):
        ...
        ValueError: ...policy.pt' holds a policy of task 'cartpole', expected task='pendulum'
    """
    if kind is not None and kind not in POLICIES:
        raise ValueError(f"kind must be one of {POLICIES} or None, got {kind!r}")
    payload = checked_torch_load(path, "policy file", map_location="cpu")
    if not isinstance(payload, dict) or payload.get("format") != _FORMAT:
        raise ValueError(
            f"{str(path)!r} is not a torchrl_prorl policy file (format {_FORMAT}): it holds "
            f"{describe(payload)}"
        )
    network = dict(payload["network"])
    saved = network.get("policy", "mlp")
    if kind is not None and saved != kind:
        raise ValueError(f"{str(path)!r} holds a {saved!r} policy, expected kind={kind!r}")
    if task is not None and payload["task"] != task:
        raise ValueError(
            f"{str(path)!r} holds a policy of task {payload['task']!r}, expected task={task!r}"
        )
    actor, _ = make_actor_critic(make_task(payload["task"]), deterministic=True, **network)
    try:
        actor.load_state_dict(payload["state_dict"])
    except RuntimeError as err:
        raise ValueError(
            f"{str(path)!r} records a {payload['task']} policy with network {payload['network']} "
            f"but holds weights of another network: {err}"
        ) from err
    return actor.eval()
