"""A policy's memory of its last H observations and actions, carried like a recurrent state.

A policy that sees only the current observation cannot tell which physics φ it is in; one that
sees how the plant answered its recent actions can. The window is the simplest such memory: the
last H (observation, action) pairs, fed to a feed-forward network beside the observation. It
travels between steps the way TorchRL's :class:`~torchrl.modules.LSTMModule` carries its hidden
state: :class:`HistoryStart` reads ``"history"`` at the root (empty at an episode's first step,
``"is_init"``), the actor acts, :class:`HistoryPush` writes the shifted window under
``("next", "history")``, and ``step_mdp`` moves it to the root for the next step.
:meth:`HistoryPush.make_tensordict_primer` declares the entry to the env, so
``GymEnv(id, policy=...)`` and :func:`~torchrl.modules.utils.get_env_transforms_from_module` add
the ``InitTracker`` and the primer themselves.

Because the window the actor saw is stored at the root of every collected frame, PPO trains the
actor on stored frames as it trains a memoryless one: no recurrence, no sequence minibatches.
"""
from __future__ import annotations

from collections.abc import Mapping

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import Unbounded
from torchrl.envs import TensorDictPrimer

from torchrl_prorl import keys

__all__ = ["HISTORY_KEY", "HistoryStart", "HistoryPush", "check_window"]

#: The root entry holding the window ``[*batch, H, observation_dim + action_dim]``.
HISTORY_KEY = keys.HISTORY
INIT_KEY = "is_init"


def check_window(length: object) -> int:
    """Returns ``length`` if it is a valid window length (an int >= 1), else raises.

    Examples:
        >>> check_window(8)
        8
        >>> check_window(0)
        Traceback (most recent call last):
        ...
        ValueError: history window length must be an int >= 1, got 0
    """
    if isinstance(length, bool) or not isinstance(length, int) or length < 1:
        raise ValueError(f"history window length must be an int >= 1, got {length!r}")
    return length


class _Window(TensorDictModuleBase):
    def __init__(self, length: int, observation_dim: int, action_dim: int) -> None:
        super().__init__()
        self.length = check_window(length)
        self.observation_dim = int(observation_dim)
        self.action_dim = int(action_dim)

    @property
    def width(self) -> int:
        return self.observation_dim + self.action_dim

    def _check(self, history: torch.Tensor, batch: torch.Size) -> None:
        expected = (*batch, self.length, self.width)
        if tuple(history.shape) != expected:
            raise ValueError(
                f"{HISTORY_KEY!r} must have shape {list(expected)} (batch, H, observation + "
                f"action), got {list(history.shape)}"
            )


class HistoryStart(_Window):
    """Reads the carried window, empty (zeros) at an episode's first step.

    Reads ``"is_init"`` ``[*batch, 1]`` and, where present, ``"history"``; writes ``"history"``
    with the rows of new episodes zeroed. At an episode's first step the window may be absent
    (a fresh TensorDict holding only ``"observation"`` and ``"is_init"``); on any later step
    it must be there, as must every entry of ``carried`` (a GRU's state, which its module would
    otherwise restart from zeros without a word). What is carried must have its shape and be
    finite; ``"is_init"`` must be a bool of shape ``[*batch, 1]`` and the observation of the
    window's dtype.

    Args:
        length: H, the number of past steps kept.
        observation_dim: the width of an observation.
        action_dim: the width of an action.
        carried: the other entries the policy carries between steps, each with its shape after
            the batch dimensions (e.g. ``{"recurrent_state": (1, hidden)}``).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> start = HistoryStart(4, observation_dim=3, action_dim=1)
        >>> td = TensorDict(is_init=torch.ones(2, 1, dtype=torch.bool), batch_size=[2])
        >>> start(td)["history"].shape
        torch.Size([2, 4, 4])
    """

    def __init__(
        self,
        length: int,
        observation_dim: int,
        action_dim: int,
        carried: Mapping[str, tuple[int, ...]] | None = None,
    ) -> None:
        super().__init__(length, observation_dim, action_dim)
        self.carried = {HISTORY_KEY: (self.length, self.width), **dict(carried or {})}
        self.in_keys = [*self.carried, INIT_KEY]
        self.out_keys = [HISTORY_KEY]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        is_init = tensordict.get(INIT_KEY, None)
        if is_init is None:
            raise KeyError(
                f"a history policy reads {INIT_KEY!r} (True at an episode's first step): add "
                "torchrl's InitTracker() to the env, or build it as GymEnv(id, policy=policy)"
            )
        observation = tensordict.get(keys.OBSERVATION, None)
        batch = observation.shape[:-1] if observation is not None else is_init.shape[:-1]
        if is_init.dtype != torch.bool or is_init.shape != (*batch, 1):
            raise ValueError(
                f"{INIT_KEY!r} must be a bool tensor of shape {[*batch, 1]} (True at an "
                f"episode's first step), got a {is_init.dtype} tensor of shape "
                f"{list(is_init.shape)}"
            )
        given = {key: tensordict.get(key, None) for key in self.carried}
        missing = [key for key, value in given.items() if value is None]
        if missing and not is_init.all():
            raise KeyError(
                f"{missing} missing on a step that is not an episode's first: this policy "
                f"carries {list(self.carried)}; carry ('next', key) of the previous step to the "
                "root for each (step_mdp does), or add the policy's primer to the env"
            )
        present = {key: value for key, value in given.items() if value is not None}
        for key, value in present.items():
            expected = (*batch, *self.carried[key])
            if tuple(value.shape) != expected:
                raise ValueError(
                    f"{key!r} must have shape {list(expected)}"
                    f"{' (batch, H, observation + action)' if key == HISTORY_KEY else ''}, "
                    f"got {list(value.shape)}"
                )
        # one reduction for all: a check on every step of a rollout must stay cheap
        if present and not bool(torch.stack([v.isfinite().all() for v in present.values()]).all()):
            bad = [key for key, value in present.items() if not bool(value.isfinite().all())]
            raise ValueError(f"the carried {bad} must be finite: the previous step diverged or was corrupted")
        history = present.get(HISTORY_KEY)
        if history is None:
            history = torch.zeros(
                (*batch, self.length, self.width), dtype=torch.get_default_dtype(),
                device=is_init.device,
            )
        else:
            history = torch.where(is_init.unsqueeze(-1), torch.zeros_like(history), history)
        # a float64 observation (gymnasium's MuJoCo envs) enters the window and the networks in
        # their own dtype; an integer one is no measurement of a continuous state
        if observation is not None and not observation.is_floating_point():
            raise TypeError(
                f"{keys.OBSERVATION!r} must be a floating-point tensor (it enters the policy's "
                f"{history.dtype} window), got {observation.dtype}"
            )
        tensordict.set(HISTORY_KEY, history)
        return tensordict


class HistoryPush(_Window):
    """Writes ``("next", "history")``: the window shifted by one step, this step's pair last.

    Reads ``"observation"``, ``"action"`` (a one-hot or continuous vector) and ``"history"``.
    :meth:`make_tensordict_primer` gives the primer an env needs for the entry.

    Args:
        length: H, the number of past steps kept.
        observation_dim: the width of an observation.
        action_dim: the width of an action.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> push = HistoryPush(2, observation_dim=1, action_dim=1)
        >>> td = TensorDict(observation=torch.ones(1, 1), action=torch.full((1, 1), 2.0),
        ...                 history=torch.zeros(1, 2, 2), batch_size=[1])
        >>> push(td)["next", "history"]
        tensor([[[0., 0.],
                 [1., 2.]]])
        >>> push.make_tensordict_primer().primers["history"].shape
        torch.Size([2, 2])
    """

    def __init__(self, length: int, observation_dim: int, action_dim: int) -> None:
        super().__init__(length, observation_dim, action_dim)
        self.in_keys = [keys.OBSERVATION, "action", HISTORY_KEY]
        self.out_keys = [("next", HISTORY_KEY)]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        history = tensordict.get(HISTORY_KEY)
        observation = tensordict.get(keys.OBSERVATION)
        self._check(history, observation.shape[:-1])
        action = tensordict.get("action").to(history.dtype)
        step = torch.cat([observation.to(history.dtype), action], -1).unsqueeze(-2)
        tensordict.set(("next", HISTORY_KEY), torch.cat([history[..., 1:, :], step], -2))
        return tensordict

    def make_tensordict_primer(self) -> TensorDictPrimer:
        """The env transform that declares ``"history"`` and zeroes it at reset."""
        return TensorDictPrimer(
            {HISTORY_KEY: Unbounded(shape=(self.length, self.width))}, expand_specs=True
        )
