"""The stateless, batched env shared by the exact probabilistic env and the surrogate."""
from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from typing import NamedTuple

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from torchrl_prorl import keys
from torchrl_prorl.sampling import PhiSampler
from torchrl_prorl.tasks import Task
from torchrl_prorl.tasks.base import check_finite
from torchrl_prorl.uncertainty import Uncertainty

__all__ = ["TaskEnv", "Transition", "check_given_state"]


def check_given_state(task: Task, state: torch.Tensor, what: str) -> None:
    """The one check of a state a caller gives an env (the torch envs' ``reset`` and the
    gymnasium ids' ``reset(options={"state": ...})``): a float tensor of the task's state
    shape, every entry finite.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks import Pendulum
        >>> check_given_state(Pendulum(), torch.tensor([float("nan"), 0.0]), "the state")
        Traceback (most recent call last):
        ...
        ValueError: the state must be finite, got [nan]
    """
    task.check_state(state, what)
    check_finite(state, what)


class Transition(NamedTuple):
    """What :meth:`TaskEnv._transition` returns.

    Attributes:
        state: the next state ``[*batch, state_dim]``.
        valid: whether each row's next state is a valid prediction, ``[*batch, 1]`` bool, or
            ``None`` when every row is (the exact physics); see :meth:`TaskEnv._flag_invalid`.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.envs import ProbabilisticEnv
        >>> from torchrl_prorl.tasks import Pendulum
        >>> env = ProbabilisticEnv(Pendulum(), seed=0)
        >>> phi = env.phi_sampler.draw_params((2,))
        >>> state, valid = env._transition(torch.zeros(2, 2), torch.ones(2, 1), phi)
        >>> state.shape, valid  # the exact physics: every row valid
        (torch.Size([2, 2]), None)
    """

    state: torch.Tensor
    valid: torch.Tensor | None = None


class TaskEnv(EnvBase):
    """A stateless env over a :class:`~torchrl_prorl.tasks.base.Task` and its uncertainty Φ.

    The tensordict carries the true ``"state"``, the noisy ``"observation"`` the policy sees,
    the episode's physical/environmental parameters under ``"params"`` and the step index
    ``"t"``. Subclasses define :meth:`_transition`, the next state from a state, an applied
    control and parameters (the exact physics or a learned model) as a :class:`Transition`,
    and may mark the rows it flags invalid in :meth:`_flag_invalid`. Every draw from Φ goes
    through :attr:`phi_sampler` (a :class:`~torchrl_prorl.sampling.PhiSampler`).

    With ``num_realizations=K`` every step also draws K fresh parameter sets and control noises
    from Φ and writes the K next states, observations, rewards and terminations from the same
    state and action under ``("next", "realizations", ...)``, of shape ``[*batch, K, ...]``
    (the rewards as the reliability counts them, :meth:`Task.reliability_reward
    <torchrl_prorl.tasks.base.Task.reliability_reward>`). At reset those entries hold K copies
    of the initial state (zero reward, not terminated).

    Args:
        task: the task.
        uncertainty: Φ; defaults to the task's paper preset.

    Keyword Args:
        batch_size: the env batch, ``()`` or ``(B,)``.
        num_realizations: K, or ``None`` for no realizations.
        hold_realizations: keep the K realization parameter sets for the whole episode instead
            of drawing fresh ones each step (Eq. 6 draws fresh ones).
        realization_spread: where the K parameter sets come from. ``None`` (Eq. 6): from all
            of Φ, whatever the episode's φ. A float ``s >= 0``: around the episode's own φ, each
            parameter Gaussian with ``s`` times its std in Φ, clipped to its interval (the
            reliability of the plant the episode is in, give or take ``s``; 0 is that plant
            exactly, with only the control and observation noise drawn).
        variation: ``"static"`` (φ fixed per episode), ``"drift"`` (a random walk of
            ``drift_std`` σ per step, clipped to each parameter's interval) or ``"abrupt"``
            (φ redrawn from Φ once, at step ``change_step``), or ``"mixed"`` (row ``i`` of a
            batch of at least 3 varies as :data:`~torchrl_prorl.sampling.MIXED` ``[i % 3]``).
            The step's φ is written under ``"params"``; with ``realization_spread`` the K
            realizations are drawn around it, so they follow the moving φ.
        drift_std: random-walk step in units of each parameter's std.
        change_step: the step of the abrupt change.
        dtype: floating dtype of states and parameters.
        device: torch device.
        seed: seed of the env's generator.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.envs import ProbabilisticEnv, TaskEnv
        >>> from torchrl_prorl.tasks import CartPole
        >>> env = ProbabilisticEnv(CartPole(), batch_size=(3,), num_realizations=5, seed=0)
        >>> isinstance(env, TaskEnv)
        True
        >>> td = env.reset()
        >>> td["state"].shape, td["observation"].shape, sorted(td["params"].keys())
        (torch.Size([3, 4]), torch.Size([3, 4]), ['gravity', 'masscart', 'masspole', 'pole_length'])
        >>> env.rand_step(td)["next", "realizations", "state"].shape
        torch.Size([3, 5, 4])
        >>> env.phi_sampler.draw_params((2,))["masspole"].shape
        torch.Size([2])
    """

    batch_locked = True
    _supports_set_state = True
    #: whether the transition is a learned model's (:class:`~torchrl_prorl.SurrogateEnv`)
    is_surrogate = False

    def __init__(
        self,
        task: Task,
        uncertainty: Uncertainty | None = None,
        *,
        batch_size: Sequence[int] = (),
        num_realizations: int | None = None,
        hold_realizations: bool = False,
        realization_spread: float | None = None,
        variation: str = "static",
        drift_std: float = 0.05,
        change_step: int = 100,
        dtype: torch.dtype = torch.float32,
        device=None,
        seed: int | None = None,
    ) -> None:
        if num_realizations is not None and (
            not isinstance(num_realizations, int) or num_realizations < 1
        ):
            raise ValueError(f"num_realizations (K) must be an int >= 1, got {num_realizations!r}")
        if realization_spread is not None and not (
            isinstance(realization_spread, (int, float))
            and not isinstance(realization_spread, bool)
            and 0 <= realization_spread < float("inf")
        ):
            raise ValueError(
                f"realization_spread must be None or a finite float >= 0, got {realization_spread!r}"
            )
        if realization_spread is not None and hold_realizations:
            raise ValueError(
                "realization_spread draws the K realizations around the episode's φ at every "
                "step; it cannot be combined with hold_realizations=True"
            )
        batch_size = torch.Size(batch_size)
        if len(batch_size) > 1 or any(b < 1 for b in batch_size):
            raise ValueError(f"batch_size must be () or (B,) with B >= 1, got {tuple(batch_size)}")
        if variation == "mixed" and (not batch_size or batch_size[0] < 3):
            raise ValueError(
                f"variation='mixed' splits the env's rows into static, drift and abrupt ones: "
                f"it needs batch_size (B,) with B >= 3, got {tuple(batch_size)}"
            )
        super().__init__(device=device, batch_size=batch_size)
        self.phi_sampler = PhiSampler(
            task,
            uncertainty,
            variation=variation,
            drift_std=drift_std,
            change_step=change_step,
            dtype=dtype,
            device=self.device,
            seed=0,
        )
        self.task = task
        self.uncertainty = self.phi_sampler.uncertainty
        self.num_realizations = num_realizations
        self.hold_realizations = hold_realizations
        self.realization_spread = None if realization_spread is None else float(realization_spread)
        self.variation = variation
        self.drift_std = float(drift_std)
        self.change_step = int(change_step)
        self.dtype = dtype
        self._make_specs()
        if seed is None:
            seed = int(torch.empty((), dtype=torch.int64).random_().item())
        self.set_seed(seed)

    # -- specs ------------------------------------------------------------------------------

    def _make_specs(self) -> None:
        B, dev, dt = self.batch_size, self.device, self.dtype

        def params_spec(shape):
            return Composite(
                {n: Unbounded(shape=shape, dtype=dt, device=dev) for n in self.task.physics_parameters},
                shape=shape,
                device=dev,
            )

        params = params_spec(B)
        state = Composite(
            state=Unbounded(shape=(*B, self.task.state_dim), dtype=dt, device=dev),
            params=params,
            t=Unbounded(shape=(*B, 1), dtype=torch.int64, device=dev),
            shape=B,
            device=dev,
        )
        observation = state.clone()
        observation[keys.OBSERVATION] = Unbounded(
            shape=(*B, self.task.observation_dim), dtype=dt, device=dev
        )
        if self.num_realizations is not None:
            K = (*B, self.num_realizations)
            observation[keys.REALIZATIONS] = Composite(
                state=Unbounded(shape=(*K, self.task.state_dim), dtype=dt, device=dev),
                observation=Unbounded(shape=(*K, self.task.observation_dim), dtype=dt, device=dev),
                reward=Unbounded(shape=(*K, 1), dtype=dt, device=dev),
                terminated=Categorical(2, shape=(*K, 1), dtype=torch.bool, device=dev),
                shape=K,
                device=dev,
            )
            if self.hold_realizations:
                state[keys.REALIZATION_PARAMS] = params_spec(K)
                observation[keys.REALIZATION_PARAMS] = params_spec(K)
        self.observation_spec = observation
        self.state_spec = state
        self.action_spec = self.task.action_spec(B).to(dev)
        self.reward_spec = Unbounded(shape=(*B, 1), dtype=dt, device=dev)
        self.done_spec = Composite(
            done=Categorical(2, shape=(*B, 1), dtype=torch.bool, device=dev),
            terminated=Categorical(2, shape=(*B, 1), dtype=torch.bool, device=dev),
            shape=B,
            device=dev,
        )

    # -- randomness -------------------------------------------------------------------------

    def _set_seed(self, seed: int | None) -> None:
        self.phi_sampler.manual_seed(seed)

    @property
    def rng(self) -> torch.Generator:
        """The generator of every draw of the env (that of :attr:`phi_sampler`)."""
        return self.phi_sampler.rng

    def _measure(self, state: torch.Tensor) -> torch.Tensor:
        noise = self.phi_sampler.draw_observation_noise(state.shape[:-1])
        return self.task.observe(state, noise)

    # -- dynamics ---------------------------------------------------------------------------

    @abstractmethod
    def _transition(
        self, state: torch.Tensor, control: torch.Tensor, params: TensorDictBase
    ) -> Transition:
        """The next state from ``state`` ``[*batch, state_dim]`` (batch may include a
        realization dim) under ``control`` and ``params``, with the rows it is valid for."""

    def _flag_invalid(
        self, td: TensorDictBase, valid: torch.Tensor | None, realized: torch.Tensor | None
    ) -> None:
        """Marks in the step's output ``td`` the rows whose :class:`Transition` was not valid
        (``valid`` of the step, ``realized`` of its realizations, either ``None`` when all
        are). The exact physics never flags a row; a learned model does."""

    def _mark_failed(self, td: TensorDictBase, ok: torch.Tensor | None) -> torch.Tensor:
        """Marks the rows of ``td`` that are not ``ok``, or whose reward is not finite, as
        failures: ``terminated`` and ``done``, and a reward capped at ``task.threshold - 1``
        (so they count as failures for reliability). Returns those rows, ``[*batch, 1]``."""
        finite = td["reward"].isfinite()
        bad = ~finite if ok is None else ~(ok & finite)
        if bad.any():
            for key in ("terminated", "done"):
                if key in td.keys():
                    td[key] = td[key] | bad
            cap = self.task.threshold - 1
            # nan_to_num first: torch.minimum passes NaN through
            capped = td["reward"].nan_to_num(cap, cap, cap).clamp_max(cap)
            td["reward"] = torch.where(bad, capped, td["reward"])
        return bad

    def _realizations(
        self,
        state: torch.Tensor,
        action: torch.Tensor,
        params: TensorDictBase | None,
        episode_params: TensorDictBase,
        observation_noise: TensorDictBase | None,
    ) -> tuple[TensorDict, torch.Tensor | None]:
        K = self.num_realizations
        shape = (*state.shape[:-1], K)
        phi = self.phi_sampler
        if params is None and self.realization_spread is not None:
            around = phi.stack(episode_params).unsqueeze(-2).expand(*shape, -1)
            params = phi.unstack(phi.perturb(around, self.realization_spread), shape)
        elif params is None:
            params = phi.draw_params(shape)
        noise = phi.draw_control_noise(shape)
        # the action broadcasts against the K noises: its checks run once, not K times
        control = self.task.control(action.unsqueeze(-2), noise)
        states, valid = self._transition(
            state.unsqueeze(-2).expand(*shape, state.shape[-1]), control, params
        )
        noise_k = None if observation_noise is None else observation_noise.unsqueeze(-1)
        reward, terminated = self.task.outcome(states, control)
        realizations = TensorDict(
            state=states,
            observation=self.task.observe(states, noise_k),
            reward=self.task.reliability_reward(reward, terminated),
            terminated=terminated,
            batch_size=shape,
        )
        return realizations, valid

    def _check_step_input(self, tensordict: TensorDictBase) -> None:
        needed = (keys.STATE, keys.PARAMS, keys.STEP, "action")
        missing = [k for k in needed if k not in tensordict.keys()]
        if missing:
            raise KeyError(
                f"{type(self).__name__}.step needs the entries 'state', 'params', 't' (written by "
                f"reset()) and 'action', missing {missing}: step the tensordict reset() returned"
            )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        self._check_step_input(tensordict)
        state, action = tensordict[keys.STATE], tensordict["action"]
        self.task.check_state(state)
        t = tensordict[keys.STEP]
        phi = self.phi_sampler
        params = phi.vary(tensordict[keys.PARAMS], t)
        control = self.task.control(action, phi.draw_control_noise(state.shape[:-1]))
        next_state, valid = self._transition(state, control, params)
        observation_noise = phi.draw_observation_noise(state.shape[:-1])
        reward, terminated = self.task.outcome(next_state, control)
        out = TensorDict(
            state=next_state,
            observation=self.task.observe(next_state, observation_noise),
            params=params,
            t=t + 1,
            reward=reward,
            done=terminated.clone(),
            terminated=terminated,
            batch_size=tensordict.batch_size,
            device=self.device,
        )
        realized = None
        if self.num_realizations is not None:
            held = tensordict.get(keys.REALIZATION_PARAMS, None) if self.hold_realizations else None
            out[keys.REALIZATIONS], realized = self._realizations(
                state, action, held, params, observation_noise
            )
            if held is not None:
                out[keys.REALIZATION_PARAMS] = held
        self._flag_invalid(out, valid, realized)
        return out

    def _reset(self, tensordict: TensorDictBase | None, **kwargs) -> TensorDictBase:
        B = self.batch_size
        given = tensordict if tensordict is not None else TensorDict(batch_size=B)
        reset = given.get("_reset", None)
        if reset is None or not B or reset.all():
            return self._initial(given, B, kwargs.get("set_state", False))
        # EnvBase.reset keeps the rows not reset from its input: draw only the rows reset and
        # write them into zeros by index (a boolean-mask setitem took twice as long)
        index = reset.reshape(B).nonzero().squeeze(-1)
        fresh = self._initial(given[index], index.shape, kwargs.get("set_state", False))
        return fresh.apply(
            lambda x: x.new_zeros((*B, *x.shape[1:])).index_copy_(0, index, x), batch_size=B
        )

    def _step_and_maybe_reset(
        self, tensordict: TensorDictBase
    ) -> tuple[TensorDictBase, TensorDictBase]:
        """:meth:`step`, then the next root with the done rows reset, as ``EnvBase`` gives them.

        The same draws in the same order, and the same data, as ``EnvBase``'s path (``step``,
        ``step_mdp``, ``reset`` of the done rows, then a merge that in a partial reset zeroes
        what the reset does not write, such as the action); the reset rows go straight into
        copies of the root's entries, which skips the zero-filled full-batch reset and the merge.

        It overrides a private method of TorchRL's ``EnvBase`` (the one ``step_and_maybe_reset``
        calls) because the bare env's step then nearly doubles its rate (CartPole at 16,384
        envs: 4.18M → 7.85M steps/s, ``docs/performance.rst``, with the column-by-column states);
        ``tests/test_envs.py::test_step_and_maybe_reset_gives_what_envbase_gives`` holds it to
        ``EnvBase``'s own path, entry by entry. Where TorchRL's path has more to do (post-step
        hooks, native auto-reset, an unbatched env) it is TorchRL's.
        """
        if (
            not self.batch_size
            or self._post_step_mdp_hooks is not None
            or self.__dict__.get("_torchrl_native_autoreset", False)
        ):
            return super()._step_and_maybe_reset(tensordict)
        if tensordict.device != self.device:
            tensordict = tensordict.to(self.device)
        tensordict = self.step(tensordict)
        root = self._step_mdp(tensordict)
        rows = (root.get("done") | root.get("terminated")).reshape(self.batch_size)
        if rows.any():
            index = rows.nonzero().squeeze(-1)
            empty = TensorDict(batch_size=index.shape, device=self.device)
            fresh = self._initial(empty, index.shape, False)
            every = index.numel() == rows.numel()
            for key, value in root.items(True, True):
                new = fresh.get(key, None)
                if new is not None:  # clone keeps the strides (index_copy's copy does not)
                    root.set(key, new if every else value.clone().index_copy_(0, index, new))
                elif not every:  # EnvBase's partial merge zeroes what reset does not write
                    root.set(key, value.index_fill(0, index, 0))
        return tensordict, root

    def _initial(self, given: TensorDictBase, B, set_state: bool) -> TensorDictBase:
        """The reset entries of ``B`` new episodes (φ and state from ``given`` where it has
        them, else drawn)."""
        B = torch.Size(B)
        if keys.PARAMS in given.keys():
            self.task.check_params(given[keys.PARAMS], "reset params")
            params = given[keys.PARAMS].select(*self.task.physics_parameters).to(self.dtype).clone()
        else:
            params = self.phi_sampler.draw_params(B)
        if set_state and keys.STATE in given.keys():
            state = given[keys.STATE].to(self.dtype).clone()
            check_given_state(self.task, state, "the state given to reset(set_state=True)")
        else:
            state = self.phi_sampler.initial_state(B)
        out = TensorDict(
            state=state,
            observation=self._measure(state),
            params=params,
            t=torch.zeros(*B, 1, dtype=torch.int64, device=self.device),
            done=torch.zeros(*B, 1, dtype=torch.bool, device=self.device),
            terminated=torch.zeros(*B, 1, dtype=torch.bool, device=self.device),
            batch_size=B,
            device=self.device,
        )
        if self.num_realizations is not None:
            shape = (*B, self.num_realizations)
            zeros = torch.zeros(*shape, 1, dtype=self.dtype, device=self.device)
            rz_state = state.unsqueeze(-2).expand(*shape, state.shape[-1]).clone()
            out[keys.REALIZATIONS] = TensorDict(
                state=rz_state,
                observation=self.task.observe_clean(rz_state),
                reward=zeros,
                terminated=zeros.bool(),
                batch_size=shape,
            )
            if self.hold_realizations:
                out[keys.REALIZATION_PARAMS] = self.phi_sampler.draw_params(shape)
        return out
