"""The base of every transition source: one-step transitions of a task's exact physics under Φ,
in the dataset format of :mod:`torchrl_prorl.data.storage`."""
from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, ReplayBuffer

from torchrl_prorl.data.storage import load_buffer, save_dataset
from torchrl_prorl.sampling import PhiSampler
from torchrl_prorl.tasks import Task
from torchrl_prorl.uncertainty import Uncertainty

__all__ = ["TransitionSource", "make_transitions"]


def make_transitions(
    task: Task,
    state: torch.Tensor,
    action: torch.Tensor,
    control: torch.Tensor,
    params: Mapping[str, torch.Tensor],
) -> TensorDict:
    """Runs the task's exact physics one step from each state and assembles the transitions.

    Args:
        task: the task.
        state: the states ``[N, state_dim]``.
        action: the actions ``[N, *action_shape]``.
        control: the applied controls ``[N, control_dim]``, control noise included.
        params: each physics parameter of the task, ``[N]``.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.data import make_transitions
        >>> from torchrl_prorl.tasks import CartPole
        >>> task = CartPole()
        >>> action = torch.tensor([[0, 1], [1, 0]])
        >>> td = make_transitions(task, torch.zeros(2, 4), action,
        ...     task.control(action, torch.zeros(2, 1)), task.default_uncertainty().nominal((2,)))
        >>> td["next", "state"].shape, td["next", "terminated"].any().item()
        (torch.Size([2, 4]), False)
    """
    n = state.shape[:1]
    params = TensorDict({k: params[k] for k in task.physics_parameters}, batch_size=n)
    next_state = task.step(state, control, params)
    reward, terminated = task.outcome(next_state, control)
    return TensorDict(
        state=state,
        action=action,
        control=control,
        params=params,
        next=TensorDict(
            state=next_state,
            reward=reward,
            terminated=terminated,
            batch_size=n,
        ),
        batch_size=n,
    )


class TransitionSource(ABC):
    """Something that draws one-step transitions of a task's exact physics under Φ.

    Subclasses implement :meth:`sample`; this base checks the arguments, draws from Φ through
    :attr:`phi_sampler` (a :class:`~torchrl_prorl.sampling.PhiSampler` seeded with ``seed``,
    whose physics parameters and control noise the data hold; observation noise is a known
    measurement model and is not part of the data) and turns samples into replay buffers and
    saved datasets.

    Args:
        task: the task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        seed: the seed of the source's random numbers; ``None`` draws one from torch's global
            generator (so ``torch.manual_seed`` makes it reproducible) and records it.
        dtype: ``torch.float32`` or ``torch.float64``, the dtype of every floating entry.

    Examples:
        >>> from torchrl_prorl.data import LatinHypercubeSource, TransitionSource
        >>> from torchrl_prorl.tasks import CartPole
        >>> source = LatinHypercubeSource(CartPole(), seed=0)
        >>> isinstance(source, TransitionSource), source.sample(8)["state"].shape
        (True, torch.Size([8, 4]))
        >>> source.metadata()["seed"]
        0
    """

    #: recorded in the metadata of saved datasets.
    kind: str

    def __init__(
        self,
        task: Task,
        uncertainty: Uncertainty | None = None,
        *,
        seed: int | None = None,
        dtype: torch.dtype = torch.float32,
    ) -> None:
        if not isinstance(task, Task):
            raise TypeError(f"task must be a torchrl_prorl Task, got {type(task).__name__}")
        if seed is None:
            seed = int(torch.empty((), dtype=torch.int64).random_().item())
        elif isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be an int >= 0 or None, got {seed!r}")
        self.phi_sampler = PhiSampler(task, uncertainty, dtype=dtype, seed=int(seed))
        self.task = task
        self.uncertainty = self.phi_sampler.uncertainty
        self.seed = int(seed)
        self.dtype = dtype
        self._draws = 0

    @abstractmethod
    def _sample(self, n: int, progress: bool) -> TensorDict:
        """``n`` transitions (``n`` already checked)."""

    def sample(self, n: int, *, progress: bool = False) -> TensorDict:
        """Draws ``n`` transitions in the dataset format of :mod:`torchrl_prorl.data.storage`.

        Args:
            n: the number of transitions, N >= 1.

        Keyword Args:
            progress: show a progress bar over the exact-physics steps when the output is a
                terminal.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n (the number of transitions) must be an int >= 1, got {n!r}")
        td = self._sample(int(n), progress)
        self._draws += 1
        return td

    def real_transitions(self, n: int) -> int:
        """The real-simulator steps that :meth:`sample` of ``n`` transitions takes: ``n`` here,
        more for a source that also steps the simulator for data it does not keep."""
        return n

    def settings(self) -> dict[str, Any]:
        """The source's own settings that its data depend on, beyond task, seed, dtype and Φ
        (JSON values, in :meth:`metadata`); none here."""
        return {}

    def metadata(self) -> dict[str, Any]:
        """Where the last sample came from: source kind, task, seed, dtype, Φ, ``draw`` and
        :meth:`settings`.

        ``draw`` counts the samples drawn before it since seeding (0: a fresh source with the
        same seed reproduces it); ``None`` before the first sample.
        """
        return {
            "source": self.kind,
            "task": self.task.name,
            "seed": self.seed,
            "draw": self._draws - 1 if self._draws else None,
            "dtype": str(self.dtype).removeprefix("torch."),
            "uncertainty": repr(self.uncertainty),
            **self.settings(),
        }

    def make_buffer(
        self,
        n: int,
        path: str | os.PathLike | None = None,
        *,
        overwrite: bool = False,
        progress: bool = False,
        **buffer_kwargs,
    ) -> ReplayBuffer:
        """A replay buffer holding ``n`` fresh transitions.

        Args:
            n: the number of transitions.
            path: ``None`` keeps them in memory (a :class:`~torchrl.data.LazyTensorStorage`);
                a directory saves them there with :func:`save_dataset` and returns
                :func:`load_buffer` of it, a buffer over the memory-mapped files.

        Keyword Args:
            overwrite: replace a dataset already saved at ``path``.
            progress: show a progress bar when the output is a terminal.
            **buffer_kwargs: passed to :class:`~torchrl.data.ReplayBuffer`
                (``batch_size``, ``sampler``, ...).

        Examples:
            >>> import tempfile
            >>> from torchrl_prorl.data import LatinHypercubeSource, load_buffer
            >>> from torchrl_prorl.tasks import Pendulum
            >>> source = LatinHypercubeSource(Pendulum(), seed=0)
            >>> buffer = source.make_buffer(64, batch_size=32)
            >>> len(buffer), buffer.sample()["next", "state"].shape
            (64, torch.Size([32, 2]))
            >>> with tempfile.TemporaryDirectory() as tmp:
            ...     saved = source.make_buffer(64, f"{tmp}/pendulum_lhs")
            ...     len(load_buffer(f"{tmp}/pendulum_lhs"))
            64
        """
        td = self.sample(n, progress=progress)
        if path is None:
            buffer = ReplayBuffer(storage=LazyTensorStorage(td.shape[0]), **buffer_kwargs)
            buffer.extend(td)
            return buffer
        save_dataset(td, path, metadata=self.metadata(), overwrite=overwrite)
        return load_buffer(path, **buffer_kwargs)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(task={self.task!r}, seed={self.seed}, dtype={self.dtype})"
