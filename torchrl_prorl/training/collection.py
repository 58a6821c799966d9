"""Collection: steps of a policy on a batched env that run on across calls, and a reset that
spreads the first episodes over the horizon."""
from __future__ import annotations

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

__all__ = ["collect", "staggered_reset"]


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
