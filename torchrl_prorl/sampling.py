"""The Φ sampler: a task's uncertainty split by kind, drawn with one generator, varied in time.

Every part that draws from Φ uses it, so that they split Φ the same way and draw in the same
order: the envs (:class:`~torchrl_prorl.envs.base.TaskEnv`), the data sources
(:class:`~torchrl_prorl.data.TransitionSource`), the gymnasium bridge and the evaluation.
"""
from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDict, TensorDictBase

from torchrl_prorl._checks import check_count, check_real
from torchrl_prorl.tasks import Task
from torchrl_prorl.uncertainty import Kind, Uncertainty

__all__ = ["MIXED", "PhiSampler", "VARIATIONS"]

#: How φ may change within an episode (see :class:`PhiSampler`'s ``variation``).
VARIATIONS = ("static", "drift", "abrupt", "mixed")
#: The rows of a batch under ``variation="mixed"``: row ``i`` varies as ``MIXED[i % 3]``.
MIXED = ("static", "drift", "abrupt")


class PhiSampler:
    """Draws φ, control noise and observation noise from a task's Φ with one generator.

    Φ is split by kind: the physics parameters the task's step reads (physical and
    environmental, :attr:`dynamics`), the noise added to the applied control
    (:attr:`control`) and the measurement noise of the observed coordinates
    (:attr:`observation`). Every draw uses :attr:`rng`, in the order of the calls.

    Args:
        task: the task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        variation: how :meth:`vary` moves φ within an episode: ``"static"`` (fixed),
            ``"drift"`` (a random walk of ``drift_std`` σ per step, clipped to each parameter's
            interval), ``"abrupt"`` (φ redrawn from Φ once, at step ``change_step``) or
            ``"mixed"`` (the batch's rows split in three: row ``i`` varies as
            ``MIXED[i % 3]``, static, drift or abrupt, so a training batch sees all three). A
            variation other than ``"static"`` needs a physics parameter that Φ does not fix.
        drift_std: random-walk step in units of each parameter's std.
        change_step: the step of the abrupt change.
        dtype: floating dtype of the draws.
        device: torch device of the draws.
        seed: seed of :attr:`rng`; ``None`` draws one from torch's global generator.

    Attributes:
        dynamics, control, observation: the parts of Φ, each an
            :class:`~torchrl_prorl.Uncertainty`.
        rng: the generator of every draw.

    Examples:
        >>> from torchrl_prorl.sampling import PhiSampler
        >>> from torchrl_prorl.tasks import Pendulum
        >>> sampler = PhiSampler(Pendulum(), variation="drift", seed=0)
        >>> phi = sampler.draw_params((3,))
        >>> sorted(phi.keys()), sampler.draw_control_noise((3,)).shape
        (['g', 'l', 'm'], torch.Size([3, 1]))
        >>> moved = sampler.vary(phi, torch.zeros(3, 1, dtype=torch.int64))
        >>> bool((moved["m"] != phi["m"]).all())
        True
    """

    def __init__(
        self,
        task: Task,
        uncertainty: Uncertainty | None = None,
        *,
        variation: str = "static",
        drift_std: float = 0.05,
        change_step: int = 100,
        dtype: torch.dtype = torch.float32,
        device=None,
        seed: int | None = None,
    ) -> None:
        uncertainty = uncertainty if uncertainty is not None else task.default_uncertainty()
        if not isinstance(uncertainty, Uncertainty):
            raise TypeError(f"uncertainty must be an Uncertainty, got {type(uncertainty).__name__}")
        task.check_uncertainty(uncertainty)
        if variation not in VARIATIONS:
            raise ValueError(f"variation must be one of {VARIATIONS}, got {variation!r}")
        drift_std = check_real(drift_std, "drift_std", low=0.0)
        change_step = check_count(change_step, "change_step", 0)
        if dtype not in (torch.float32, torch.float64):
            raise ValueError(f"dtype must be torch.float32 or torch.float64, got {dtype}")
        self.task = task
        self.uncertainty = uncertainty
        self.variation = variation
        self.drift_std = float(drift_std)
        self.change_step = int(change_step)
        self.dtype = dtype
        self.device = device
        self.dynamics = Uncertainty(uncertainty[n] for n in task.physics_parameters)
        self.control = Uncertainty([uncertainty[task.control_noise]])
        self.observation = uncertainty.select(Kind.OBSERVATION)
        dists = [p.distribution for p in self.dynamics.parameters.values()]
        self._std = torch.tensor([d.std for d in dists], dtype=dtype, device=device)
        self._low = torch.tensor([d.low for d in dists], dtype=dtype, device=device)
        self._high = torch.tensor([d.high for d in dists], dtype=dtype, device=device)
        if variation != "static" and not any(d.std > 0 for d in dists):
            raise ValueError(
                f"variation={variation!r} moves φ within an episode, but Φ fixes every physics "
                f"parameter of {task.name} ({', '.join(task.physics_parameters)}): there is "
                "nothing to vary; use variation='static' or a Φ with uncertain physics"
            )
        if seed is None:
            seed = int(torch.empty((), dtype=torch.int64).random_().item())
        self.manual_seed(seed)

    def manual_seed(self, seed: int | None) -> None:
        """Starts :attr:`rng` afresh from ``seed`` (``None``: 0)."""
        self.rng = torch.Generator(device=self.device)
        self.rng.manual_seed(int(seed) if seed is not None else 0)

    # -- draws ------------------------------------------------------------------------------

    def _draw(self, phi: Uncertainty, shape: Sequence[int]) -> TensorDict:
        return phi.sample(shape, generator=self.rng, dtype=self.dtype, device=self.device)

    def draw_params(self, shape: Sequence[int]) -> TensorDict:
        """Draws the physics parameters φ, a TensorDict of batch ``shape``."""
        return self._draw(self.dynamics, shape)

    def draw_control_noise(self, shape: Sequence[int]) -> torch.Tensor:
        """Draws the noise added to the applied control, ``[*shape, task.control_dim]``: the
        control-noise parameter's distribution drawn independently for each actuator (with one
        actuator, the draws of a tensor of ``shape``)."""
        noise = self.control[self.task.control_noise].distribution  # one tensor: no TensorDict
        shape = torch.Size((*shape, self.task.control_dim))
        return noise.sample(shape, self.rng, self.dtype, self.device)

    def draw_observation_noise(self, shape: Sequence[int]) -> TensorDict:
        """Draws the measurement noise of every observed state coordinate."""
        return self._draw(self.observation, shape)

    def initial_state(self, shape: Sequence[int]) -> torch.Tensor:
        """Draws states from the task's p0 with :attr:`rng`."""
        return self.task.initial_state(
            shape, generator=self.rng, dtype=self.dtype, device=self.device
        )

    # -- φ as one tensor, and its moves -----------------------------------------------------

    def stack(self, params: TensorDictBase) -> torch.Tensor:
        """φ as one tensor ``[*batch, len(task.physics_parameters)]``."""
        return torch.stack([params[n] for n in self.task.physics_parameters], -1)

    def unstack(self, values: torch.Tensor, batch_size: Sequence[int]) -> TensorDict:
        """The inverse of :meth:`stack`."""
        return TensorDict(
            dict(zip(self.task.physics_parameters, values.unbind(-1))), batch_size=batch_size
        )

    def perturb(self, values: torch.Tensor, scale: float) -> torch.Tensor:
        """``values`` (:meth:`stack`'s) plus Gaussian steps of ``scale`` σ of each parameter,
        clipped to Φ's intervals."""
        step = torch.randn(values.shape, generator=self.rng, dtype=self.dtype, device=self.device)
        moved = values + scale * self._std * step
        return torch.minimum(torch.maximum(moved, self._low), self._high)

    def vary(self, params: TensorDictBase, t: torch.Tensor) -> TensorDictBase:
        """φ for the coming step ``t`` (``[*batch, 1]``) under :attr:`variation`; with
        ``"mixed"`` the batch is ``[B]`` and row ``i`` varies as ``MIXED[i % 3]``."""
        if self.variation == "static":
            return params
        values = self.stack(params)
        if self.variation in ("drift", "mixed"):
            drifted = self.perturb(values, self.drift_std)
        if self.variation in ("abrupt", "mixed"):
            fresh = self.stack(self.draw_params(values.shape[:-1]))
            changed = torch.where(t == self.change_step, fresh, values)
        if self.variation == "drift":
            values = drifted
        elif self.variation == "abrupt":
            values = changed
        else:
            if params.batch_dims != 1:
                raise ValueError(
                    f"variation='mixed' splits a batch of episodes by row: params must have "
                    f"one batch dim [B], got batch_size {list(params.batch_size)}"
                )
            mode = (torch.arange(values.shape[0], device=values.device) % 3).unsqueeze(-1)
            values = torch.where(mode == 1, drifted, torch.where(mode == 2, changed, values))
        return self.unstack(values, params.batch_size)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(task={self.task!r}, variation={self.variation!r}, "
            f"dtype={self.dtype})"
        )
