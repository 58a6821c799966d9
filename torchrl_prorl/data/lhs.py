"""The Latin-hypercube transition source: a global, stratified one-step dataset (PRO-RL step 1)."""
from __future__ import annotations

from typing import Any

import torch
from scipy.stats import qmc
from tensordict import TensorDict

from torchrl_prorl._progress import progress_bar
from torchrl_prorl.data.source import TransitionSource, make_transitions
from torchrl_prorl.tasks import Task
from torchrl_prorl.uncertainty import Uncertainty

__all__ = ["LatinHypercubeSource"]


class LatinHypercubeSource(TransitionSource):
    """Transitions at the points of a joint Latin hypercube over (state, action, φ, control noise).

    The unit cube has one column per state coordinate (scaled to the task's LHS box
    ``state_low``/``state_high``), one per action coordinate (a discrete task's action is
    ``floor(num_actions · u)``, a continuous one is scaled to ``control_low``/``control_high``),
    one per physics parameter and one per actuator for the control noise (each mapped through
    the inverse CDF of its distribution in Φ: the noise of each actuator is its own column,
    ``noise_i``, as it is an independent draw in the envs, so its marginal is stratified too).
    Every one-dimensional marginal therefore puts exactly one of the N points in each of N
    equal-probability strata. The exact physics run ONE step from
    each point, batched in chunks. Observation noise is not part of the data: it is a known
    measurement model, not something the dynamics network learns.

    Each call of :meth:`sample` draws a fresh hypercube of its own size from the continuing
    random stream, as :class:`scipy.stats.qmc.LatinHypercube` does.

    Args:
        task: the task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        scramble: place each point uniformly inside its cell; ``False`` puts it at the centre.
        chunk_size: the number of points the physics step at once.
        source: ``seed`` (of the sampler) and ``dtype`` (of the floating entries,
            ``torch.float32`` or ``torch.float64``), as
            :class:`~torchrl_prorl.data.TransitionSource` takes them.

    Examples:
        >>> from torchrl_prorl.data import LatinHypercubeSource
        >>> from torchrl_prorl.tasks import CartPole
        >>> source = LatinHypercubeSource(CartPole(), seed=0)
        >>> source.columns[4:]  # after the state: the action, φ, the control noise
        ('action', 'masscart', 'masspole', 'pole_length', 'gravity', 'noise_force')
        >>> td = source.sample(1000)
        >>> td["action"].sum(0)  # exactly half the points push each way
        tensor([500, 500])
        >>> td["next", "state"].shape, td["params", "masspole"].shape
        (torch.Size([1000, 4]), torch.Size([1000]))
    """

    kind = "latin_hypercube"

    def __init__(
        self,
        task: Task,
        uncertainty: Uncertainty | None = None,
        *,
        scramble: bool = True,
        chunk_size: int = 2**16,
        **source: Any,
    ) -> None:
        super().__init__(task, uncertainty, **source)
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
            raise ValueError(f"chunk_size must be an int >= 1, got {chunk_size!r}")
        self.scramble = bool(scramble)
        self.chunk_size = chunk_size
        self._num_actions = task.action_spec().space.n if task.discrete else None
        self._action_dim = 1 if task.discrete else len(task.control_low)
        action_names = ("action",) if self._action_dim == 1 else tuple(
            f"action_{i}" for i in range(self._action_dim)
        )
        self._phi = self.phi_sampler.dynamics
        self._noise = self.phi_sampler.control[task.control_noise].distribution
        noise_names = (task.control_noise,) if task.control_dim == 1 else tuple(
            f"{task.control_noise}_{i}" for i in range(task.control_dim)
        )
        self.columns: tuple[str, ...] = (
            *task.state_names, *action_names, *self._phi.names, *noise_names
        )
        self.sampler = qmc.LatinHypercube(len(self.columns), scramble=self.scramble, rng=self.seed)

    def points(self, n: int) -> torch.Tensor:
        """A fresh Latin hypercube of ``n`` points in the unit cube, ``[n, len(columns)]`` float64.

        Column ``i`` is the probability level of ``columns[i]``.
        """
        return torch.from_numpy(self.sampler.random(n))

    def transitions(
        self, u: torch.Tensor, *, state: torch.Tensor | None = None, progress: bool = False
    ) -> TensorDict:
        """Maps unit-cube points ``u`` ``[n, len(columns)]`` to transitions of the exact physics.

        Keyword Args:
            state: the states ``[n, state_dim]`` the points step from, in place of their state
                columns, which go unused (the other columns of a Latin hypercube are one too);
                ``None``: the state columns scaled to the LHS box.
            progress: show a progress bar over the chunks when the output is a terminal.
        """
        if u.ndim != 2 or u.shape[1] != len(self.columns):
            raise ValueError(
                f"u must have shape [n, {len(self.columns)}] (columns {self.columns}), "
                f"got {tuple(u.shape)}"
            )
        if state is not None:
            self.task.check_state(state)
            if state.shape != (u.shape[0], self.task.state_dim):
                raise ValueError(f"state must be one state per point, [{u.shape[0]}, "
                                 f"{self.task.state_dim}], got {tuple(state.shape)}")
        chunks = []
        with progress_bar(total=u.shape[0], desc=f"LHS {self.task.name}", unit="step",
                          progress=progress) as bar:
            for start in range(0, u.shape[0], self.chunk_size):
                rows = slice(start, start + self.chunk_size)
                at = None if state is None else state[rows]
                chunks.append(self._transitions(u[rows].double(), at))
                bar.update(u[rows].shape[0])
        return torch.cat(chunks) if len(chunks) > 1 else chunks[0]

    def _transitions(self, u: torch.Tensor, state: torch.Tensor | None) -> TensorDict:
        d, k = self.task.state_dim, self._action_dim
        if state is None:
            low, high = self.task.state_box(torch.float64)
            state = low + u[:, :d] * (high - low)
        state = state.to(self.dtype)
        if self._num_actions is not None:
            index = (u[:, d] * self._num_actions).long().clamp_max(self._num_actions - 1)
            action = torch.nn.functional.one_hot(index, self._num_actions)
        else:
            low, high = (torch.tensor(b, dtype=torch.float64)
                         for b in (self.task.control_low, self.task.control_high))
            action = (low + u[:, d : d + k] * (high - low)).to(self.dtype)
        p = d + k + len(self._phi)
        phi = self._phi.icdf(u[:, d + k : p]).to(self.dtype)
        control = self.task.control(action, self._noise.icdf(u[:, p:]).to(self.dtype))
        return make_transitions(self.task, state, action, control, phi)

    def _sample(self, n: int, progress: bool) -> TensorDict:
        return self.transitions(self.points(n), progress=progress)
