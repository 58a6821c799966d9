"""The actor-critic networks of PRO-RL's PPO, and the policy file that ``load_policy`` reads.

The actor reads the raw ``"observation"`` of the task (the scaling to unit range is part of the
network), so a saved policy drives ``torchrl.envs.GymEnv(task.gym_id)`` with no adapter.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.envs import ExplorationType
from torchrl.modules import MLP, OneHotCategorical, ProbabilisticActor, TanhNormal, ValueOperator

from torchrl_prorl._io import atomic_torch_save, checked_torch_load
from torchrl_prorl.tasks import Task, make_task

__all__ = ["make_actor_critic", "save_policy", "load_policy"]

_FORMAT = "torchrl_prorl.policy/1"
#: The activations of the actor and critic networks, by name.
ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU}


class _Scale(nn.Module):
    """Divides the observation by a fixed per-coordinate scale; an observation of another
    size (a policy driving another task's env) is refused by name, not deep in a matmul."""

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
        return x / self.scale.to(x.dtype)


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


def make_actor_critic(
    task: Task,
    *,
    hidden: Sequence[int] = (64, 64),
    activation: str = "tanh",
    shared: bool = False,
    deterministic: bool = False,
) -> tuple[ProbabilisticActor | TensorDictSequential, ValueOperator | TensorDictSequential]:
    """The PPO actor and critic for ``task``.

    CartPole gets a categorical actor over one-hot actions, Pendulum a TanhNormal actor over
    ``[-max_torque, max_torque]``. Both read ``"observation"`` and write ``"action"`` (and
    ``"action_log_prob"``); the critic writes ``"state_value"``.

    Args:
        task: the task.

    Keyword Args:
        hidden: hidden layer sizes of each network (or of the shared trunk).
        activation: ``"tanh"``, ``"relu"`` or ``"elu"``.
        shared: share one trunk between actor and critic (heads are linear).
        deterministic: the actor's default interaction is its mode (the exported policy).

    Examples:
        >>> from tensordict import TensorDict
        >>> import torch
        >>> from torchrl_prorl.policy import make_actor_critic
        >>> from torchrl_prorl.tasks import CartPole
        >>> actor, critic = make_actor_critic(CartPole())
        >>> td = actor(TensorDict(observation=torch.zeros(5, 4), batch_size=[5]))
        >>> td["action"].shape, critic(td)["state_value"].shape
        (torch.Size([5, 2]), torch.Size([5, 1]))
    """
    obs_dim = task.observation_dim
    scale = _Scale(task.observation_scale, task.name)
    spec = task.action_spec()
    n_out = spec.space.n if task.discrete else 2 * spec.shape[-1]
    if shared:
        trunk = nn.Sequential(scale, _mlp(obs_dim, hidden[-1], hidden[:-1], activation), ACTIVATIONS[activation]())
        actor_net = TensorDictSequential(
            TensorDictModule(trunk, ["observation"], ["hidden"]),
            TensorDictModule(nn.Linear(hidden[-1], n_out), ["hidden"], ["actor_out"]),
        )
        critic_net = TensorDictSequential(
            TensorDictModule(trunk, ["observation"], ["hidden"]),
            TensorDictModule(nn.Linear(hidden[-1], 1), ["hidden"], ["state_value"]),
        )
    else:
        actor_net = TensorDictModule(
            nn.Sequential(scale, _mlp(obs_dim, n_out, hidden, activation)), ["observation"], ["actor_out"]
        )
        critic_net = TensorDictModule(
            nn.Sequential(
                _Scale(task.observation_scale, task.name), _mlp(obs_dim, 1, hidden, activation)
            ),
            ["observation"],
            ["state_value"],
        )
    interaction = ExplorationType.DETERMINISTIC if deterministic else ExplorationType.RANDOM
    if task.discrete:
        head = TensorDictModule(nn.Identity(), ["actor_out"], ["logits"])
        dist_keys, dist_class, dist_kwargs = ["logits"], _OneHotCategorical, {}
    else:
        head = TensorDictModule(NormalParamExtractor(), ["actor_out"], ["loc", "scale"])
        dist_keys, dist_class = ["loc", "scale"], TanhNormal
        dist_kwargs = {"low": spec.space.low, "high": spec.space.high}
    actor = ProbabilisticActor(
        TensorDictSequential(actor_net, head),
        in_keys=dist_keys,
        out_keys=["action"],
        spec=spec,
        distribution_class=dist_class,
        distribution_kwargs=dist_kwargs,
        return_log_prob=True,
        default_interaction_type=interaction,
    )
    critic = critic_net if shared else ValueOperator(critic_net.module, in_keys=["observation"])
    return actor, critic


def save_policy(path: str | os.PathLike, actor: nn.Module, task: Task, **network: object) -> Path:
    """Writes the actor's weights and architecture to ``path`` atomically (``policy.pt``).

    ``network`` holds the keyword arguments ``make_actor_critic`` built the actor with.

    Args:
        path: the file to write.
        actor: the actor built by :func:`make_actor_critic`.
        task: its task (a registered one, so that :func:`load_policy` can rebuild it).
        network: ``hidden``, ``activation`` and ``shared`` as given to
            :func:`make_actor_critic`.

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


def load_policy(path: str | os.PathLike) -> ProbabilisticActor:
    """Loads the deterministic policy saved by a recipe run (its ``policy.pt``).

    The policy reads ``"observation"`` and writes ``"action"`` in exactly the format of
    ``torchrl.envs.GymEnv`` for the task's gymnasium id (CartPole-v1: one-hot actions;
    Pendulum-v1: a torque in [-2, 2]); it drives ``GymEnv`` with no adapter.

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
    """
    payload = checked_torch_load(path, "policy file", map_location="cpu")
    if not isinstance(payload, dict) or payload.get("format") != _FORMAT:
        raise ValueError(f"{str(path)!r} is not a torchrl_prorl policy file (format {_FORMAT})")
    actor, _ = make_actor_critic(make_task(payload["task"]), deterministic=True, **payload["network"])
    try:
        actor.load_state_dict(payload["state_dict"])
    except RuntimeError as err:
        raise ValueError(
            f"{str(path)!r} records a {payload['task']} policy with network {payload['network']} "
            f"but holds weights of another network: {err}"
        ) from err
    return actor.eval()
