"""Checkpoints: atomic, checksummed files, and the RNG states that make a resumed run exact."""
from __future__ import annotations

import os
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torchrl.envs import EnvBase, TransformedEnv

from torchrl_prorl._io import CHECKPOINT_FORMAT, atomic_torch_save, checked_torch_load, describe
from torchrl_prorl.training.collection import _transforms

__all__ = ["env_generators", "rng_state", "set_rng_state", "save_checkpoint", "load_checkpoint"]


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
