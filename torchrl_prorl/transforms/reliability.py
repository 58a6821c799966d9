"""ReliabilityTransform: the step's reliability as reward and one realization as next state."""
from __future__ import annotations

import math

import torch
from tensordict import NestedKey, TensorDictBase
from torchrl.data import Composite, TensorSpec, Unbounded
from torchrl.envs.transforms import Transform

from torchrl_prorl import keys
from torchrl_prorl.tasks.base import check_finite
from torchrl_prorl.transforms.kde import check_bandwidth, kde_exceedance, kde_mode, standardize

__all__ = ["ESTIMATORS", "INTERVALS", "NEXT_STATE_RULES", "ReliabilityTransform", "reliability"]

#: The reliability estimators of :func:`reliability` and :class:`ReliabilityTransform`.
ESTIMATORS = ("empirical", "kde")
#: The rules by which :class:`ReliabilityTransform` picks the next state among the K.
NEXT_STATE_RULES = ("mode", "mean", "median", "sample", "env")
#: The uncertainty estimates :class:`ReliabilityTransform` can write beside the reliability.
INTERVALS = ("stderr", "wilson")
_REALIZATION_KEYS = (keys.STATE, keys.OBSERVATION, "reward", "terminated")
_INTERVAL_KEYS = {
    "stderr": (keys.RELIABILITY_STDERR,),
    "wilson": (keys.RELIABILITY_LOW, keys.RELIABILITY_HIGH),
}
_Z95 = 1.959963984540054  # Φ⁻¹(0.975)


def _check_choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")


def reliability(
    rewards: torch.Tensor,
    threshold: float,
    *,
    estimator: str = "empirical",
    bandwidth: str | float = "scott",
) -> torch.Tensor:
    """The reliability ``Pr(r >= r_threshold)`` (the paper's Eq. 9) estimated from K rewards.

    Args:
        rewards: the K realizations' rewards, ``[*batch, K]``.
        threshold: ``r_threshold``.

    Keyword Args:
        estimator: ``"empirical"`` (the fraction of rewards ``>= threshold``) or ``"kde"`` (the
            Gaussian-kernel estimate of :func:`~torchrl_prorl.transforms.kde.kde_exceedance`).
        bandwidth: the KDE bandwidth rule or factor.

    Returns:
        ``[*batch]``. A non-finite reward raises a ``ValueError``: it would count as a miss
        for one estimator and spread over the kernel for the other.

    Examples:
        >>> import torch
        >>> reliability(torch.tensor([[-0.5, -0.001, 0.0, -0.02]]), -0.01)
        tensor([0.5000])
    """
    _check_choice("estimator", estimator, ESTIMATORS)
    if not (isinstance(rewards, torch.Tensor) and rewards.is_floating_point()):
        got = rewards.dtype if isinstance(rewards, torch.Tensor) else type(rewards).__name__
        raise TypeError(f"rewards must be a floating-point tensor [*batch, K], got {got}")
    check_finite(rewards, "the rewards of the K realizations")
    if estimator == "kde":
        return kde_exceedance(rewards, threshold, bandwidth)
    return (rewards >= threshold).to(rewards.dtype).mean(-1)


class ReliabilityTransform(Transform):
    """Replaces the reward by the step's reliability and the next state by one realization.

    Reads the K realizations an env emits under ``("next", "realizations", ...)`` (``"state"``,
    ``"observation"``, ``"reward"``, ``"terminated"``, each ``[*batch, K, ...]``; see
    :class:`~torchrl_prorl.envs.ProbabilisticEnv` and :class:`~torchrl_prorl.SurrogateEnv`) and
    writes, under ``"next"``:

    - ``"reward"``: the reliability ``rel_t = Pr(r_t >= r_threshold)`` (Eq. 9), see
      :func:`reliability`;
    - ``"state"``, ``"observation"``, ``"terminated"`` and ``"done"`` (``terminated`` or an
      existing ``"truncated"``): those of ONE chosen realization, so the next step of a
      stateless env starts from it and state, observation, reward and termination agree;
    - ``"task_reward"``: the task reward of the chosen realization;
    - the estimate's uncertainty, treating it as a binomial proportion over K draws:
      ``"reliability_stderr"`` = ``sqrt(p (1 - p) / K)``, or the 95% Wilson score interval
      ``"reliability_low"`` / ``"reliability_high"``.

    The new keys are registered in the observation spec (a second reward-spec leaf would become
    a second reward key) and are zeros at reset. The reward it replaces is the parent env's
    reward key, resolved from its reward spec as TorchRL's ``RewardSum`` does (``"reward"``
    when the transform has no parent, e.g. in a replay buffer), unless ``reward_key`` is given.

    The next-state rules:

    - ``"mode"``: the realization with the highest Gaussian-KDE density among the K (Eq. 8),
      see :func:`~torchrl_prorl.transforms.kde.kde_mode`;
    - ``"mean"`` / ``"median"``: the realization nearest (standardised Euclidean distance) to
      the mean / the coordinate-wise median of the K. The paper's mean or median point itself
      is generally no realization: taking the nearest one keeps the next state physically
      consistent with its observation, reward and termination;
    - ``"sample"``: a uniformly drawn realization;
    - ``"env"``: keep the env's own next state, that of the episode's φ (a departure from the
      paper: the trajectory then meets the whole of Φ across episodes, as in domain
      randomization, while the reward stays the reliability over fresh realizations; with
      ``"mode"`` every trajectory follows the most probable, near-nominal, realization).

    Rules other than ``"sample"`` read ``("next", "realizations", selection_key)``, the
    observation by default: it is continuous where the state wraps (Pendulum's cos θ, sin θ,
    θ̇). Each dimension is standardised over the K realizations; a dimension without spread is
    ignored, and realizations that are all identical select index 0.

    Args:
        threshold: ``r_threshold`` (e.g. ``task.threshold``).

    Keyword Args:
        estimator: ``"empirical"`` or ``"kde"``. The KDE is smooth where every realization
            misses the threshold; it suits continuous rewards (Pendulum). On a binary reward
            with the threshold at one of its two values (CartPole) a kernel puts half its mass
            below the threshold, so use ``"empirical"`` there.
        next_state: ``"mode"``, ``"mean"``, ``"median"``, ``"sample"`` or ``"env"``.
        bandwidth: ``"scott"``, ``"silverman"`` or a float > 0, the kernel width in units of
            each dimension's std, used by ``estimator="kde"`` and ``next_state="mode"``.
        interval: ``"stderr"`` or ``"wilson"``.
        keep_realizations: keep the realization entries in the output and in the spec. They are
            dropped by default: a rollout would store ``[B, T, K, d]`` of them.
        selection_key: the realization entry the next-state rules read.
        chunk_size: kernel evaluations per chunk of the mode's K × K computation.
        seed: seed of the generator of ``next_state="sample"``; ``None`` draws one from
            torch's global generator.
        reward_key: the reward to replace; ``None`` resolves it from the parent env.

    Attributes:
        generator: the generator of ``next_state="sample"`` (save and restore its state to
            resume a run exactly).

    Examples:
        >>> from torchrl.envs import Compose, RewardSum, TransformedEnv
        >>> from torchrl_prorl.envs import ProbabilisticEnv
        >>> from torchrl_prorl.tasks import Pendulum
        >>> from torchrl_prorl.transforms import ReliabilityTransform
        >>> task = Pendulum()
        >>> base = ProbabilisticEnv(task, batch_size=(4,), num_realizations=64, seed=0)
        >>> transform = ReliabilityTransform(task.threshold, estimator="kde")
        >>> env = TransformedEnv(base, Compose(transform, RewardSum()))
        >>> td = env.rollout(3)
        >>> td["next", "reward"].shape
        torch.Size([4, 3, 1])
        >>> bool(((0 <= td["next", "reward"]) & (td["next", "reward"] <= 1)).all())
        True
        >>> "realizations" in td["next"].keys()
        False
        >>> td["next", "task_reward"].shape, td["next", "reliability_stderr"].shape
        (torch.Size([4, 3, 1]), torch.Size([4, 3, 1]))
    """

    def __init__(
        self,
        threshold: float,
        *,
        estimator: str = "empirical",
        next_state: str = "mode",
        bandwidth: str | float = "scott",
        interval: str = "stderr",
        keep_realizations: bool = False,
        selection_key: str = keys.OBSERVATION,
        chunk_size: int = 2**18,
        seed: int | None = None,
        reward_key: NestedKey | None = None,
    ) -> None:
        if isinstance(threshold, bool) or not isinstance(threshold, (int, float)):
            raise TypeError(f"threshold must be a float, got {type(threshold).__name__}")
        if not math.isfinite(threshold):
            raise ValueError(f"threshold must be finite, got {threshold}")
        _check_choice("estimator", estimator, ESTIMATORS)
        _check_choice("next_state", next_state, NEXT_STATE_RULES)
        _check_choice("interval", interval, INTERVALS)
        check_bandwidth(bandwidth)
        if not isinstance(selection_key, str):
            raise TypeError(
                f"selection_key must be the name of a realization entry (a str), "
                f"got {selection_key!r}"
            )
        if not (isinstance(chunk_size, int) and chunk_size >= 1):
            raise ValueError(f"chunk_size must be an int >= 1, got {chunk_size!r}")
        self.threshold = float(threshold)
        self.estimator = estimator
        self.next_state = next_state
        self.bandwidth = bandwidth
        self.interval = interval
        self.keep_realizations = bool(keep_realizations)
        self.selection_key = selection_key
        self.chunk_size = chunk_size
        self.interval_keys = _INTERVAL_KEYS[interval]
        self._reward_key = reward_key
        self._read_keys = tuple(dict.fromkeys((*_REALIZATION_KEYS, selection_key)))
        super().__init__(
            in_keys=[(keys.REALIZATIONS, k) for k in self._read_keys],
            out_keys=[
                reward_key or "reward", keys.STATE, keys.OBSERVATION, "terminated", "done",
                keys.TASK_REWARD,
                *self.interval_keys,
            ],
        )
        if seed is None:
            seed = int(torch.empty((), dtype=torch.int64).random_().item())
        self.generator = torch.Generator().manual_seed(int(seed))

    @property
    def reward_key(self) -> NestedKey:
        """The reward this transform replaces: given, else the parent env's reward key."""
        if self._reward_key is None:
            parent = self.parent
            if parent is None:
                return "reward"
            self._resolve_reward_key(parent.full_reward_spec)
        return self._reward_key

    def _resolve_reward_key(self, reward_spec: Composite) -> NestedKey:
        if self._reward_key is None:
            leaves = list(reward_spec.keys(True, True))
            if len(leaves) != 1:
                raise KeyError(
                    f"{type(self).__name__} replaces the env's one reward, but its reward spec "
                    f"has the keys {leaves}: pass reward_key= to choose one"
                )
            self._reward_key = leaves[0]
            self.out_keys = [self._reward_key, *self.out_keys[1:]]
        return self._reward_key

    # -- data -------------------------------------------------------------------------------

    def _realizations(self, next_tensordict: TensorDictBase) -> dict[str, torch.Tensor]:
        """The realization entries, checked against ``[*batch, K, ...]``."""
        rz = next_tensordict.get(keys.REALIZATIONS, None)
        if rz is None:
            raise KeyError(
                f"{type(self).__name__} reads ('next', 'realizations', ...), which is missing: "
                "build the env with num_realizations=K (keys found: "
                f"{sorted(next_tensordict.keys())})"
            )
        batch = tuple(next_tensordict.batch_size)
        out, K = {}, None
        for key in self._read_keys:
            value = rz.get(key, None)
            if value is None:
                raise KeyError(
                    f"('next', 'realizations', {key!r}) is missing; {type(self).__name__} needs "
                    f"{list(self._read_keys)}"
                )
            shape = tuple(value.shape)
            if key in (keys.STATE, keys.OBSERVATION):
                width = next_tensordict.get(key).shape[-1]
                expected, ok = f"[*batch, K, {width}]", shape[-1:] == (width,)
            elif key in ("reward", "terminated"):
                expected, ok = "[*batch, K, 1]", shape[-1:] == (1,)
            else:
                expected, ok = "[*batch, K, d]", True
            ok = ok and len(shape) == len(batch) + 2 and shape[: len(batch)] == batch
            if not ok:
                raise ValueError(
                    f"('next', 'realizations', {key!r}) must have shape {expected} with batch "
                    f"{list(batch)}, got {list(shape)}"
                )
            if K is None:
                K = shape[len(batch)]
            elif shape[len(batch)] != K:
                raise ValueError(
                    f"('next', 'realizations', {key!r}) holds {shape[len(batch)]} realizations, "
                    f"the others {K}"
                )
            out[key] = value
        return out

    def _select(self, rz: dict[str, torch.Tensor]) -> torch.Tensor:
        """The index of the chosen realization, ``[*batch]``."""
        points = rz[self.selection_key]
        if self.next_state == "mode":
            return kde_mode(points, self.bandwidth, chunk_size=self.chunk_size)
        if self.next_state == "sample":
            *batch, K, _ = points.shape
            index = torch.randint(K, tuple(batch), generator=self.generator)
            return index.to(points.device)
        z, _ = standardize(points)
        center = z.mean(-2) if self.next_state == "mean" else z.median(-2).values
        return (z - center.unsqueeze(-2)).square().sum(-1).argmin(-1)

    def _uncertainty(self, p: torch.Tensor, K: int) -> dict[str, torch.Tensor]:
        if self.interval == "stderr":
            return {keys.RELIABILITY_STDERR: (p * (1 - p) / K).clamp_min(0).sqrt()}
        z2 = _Z95**2
        center = (p + z2 / (2 * K)) / (1 + z2 / K)
        half = _Z95 / (1 + z2 / K) * (p * (1 - p) / K + z2 / (4 * K * K)).clamp_min(0).sqrt()
        return {keys.RELIABILITY_LOW: center - half, keys.RELIABILITY_HIGH: center + half}

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        rz = self._realizations(next_tensordict)
        reward = rz["reward"]
        K = reward.shape[-2]
        p = reliability(
            reward[..., 0], self.threshold, estimator=self.estimator, bandwidth=self.bandwidth
        ).unsqueeze(-1)
        reward_key = self.reward_key
        if self.next_state == "env":
            next_tensordict.update(
                {
                    keys.TASK_REWARD: next_tensordict.get(reward_key),
                    **self._uncertainty(p, K),
                }
            )
            next_tensordict.set(reward_key, p)
            if not self.keep_realizations:
                del next_tensordict[keys.REALIZATIONS]
            return next_tensordict
        index = self._select(rz)[..., None, None]

        def chosen(x: torch.Tensor) -> torch.Tensor:
            return x.take_along_dim(index, dim=-2).squeeze(-2)

        terminated = chosen(rz["terminated"]).bool()
        truncated = next_tensordict.get("truncated", None)
        done = terminated | truncated.bool() if truncated is not None else terminated.clone()
        next_tensordict.set(reward_key, p)
        next_tensordict.update(
            {
                keys.STATE: chosen(rz[keys.STATE]),
                keys.OBSERVATION: chosen(rz[keys.OBSERVATION]),
                "terminated": terminated,
                "done": done,
                keys.TASK_REWARD: chosen(reward),
                **self._uncertainty(p, K),
            }
        )
        if not self.keep_realizations:
            del next_tensordict[keys.REALIZATIONS]
        return next_tensordict

    def _reset(
        self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        dtype = self.parent.full_reward_spec[self.reward_key].dtype
        zero = torch.zeros(
            (*tensordict_reset.batch_size, 1), dtype=dtype, device=tensordict_reset.device
        )
        for key in (keys.TASK_REWARD, *self.interval_keys):
            tensordict_reset.set(key, zero.clone())
        if not self.keep_realizations:
            tensordict_reset.pop(keys.REALIZATIONS, None)
        return tensordict_reset

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Transforms stored transitions: the ``"next"`` entry when present, else the input.

        This is what a replay buffer calls on ``sample``; without ``keep_realizations`` the
        root realizations (carried from the previous step) are dropped too.
        """
        if "next" not in tensordict.keys():
            return self._call(tensordict)
        tensordict.set("next", self._call(tensordict.get("next")))
        if not self.keep_realizations:
            tensordict.pop(keys.REALIZATIONS, None)
        return tensordict

    # -- specs ------------------------------------------------------------------------------

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        rz = observation_spec.get(keys.REALIZATIONS, None)
        missing = [k for k in _REALIZATION_KEYS if rz is None or k not in rz.keys()]
        if missing:
            raise KeyError(
                f"{type(self).__name__} needs the realization entries {list(_REALIZATION_KEYS)} "
                f"under 'realizations' in the env's observation spec, missing {missing}: build "
                "the env with num_realizations=K"
            )
        leaf = Unbounded(
            shape=(*observation_spec.shape, 1),
            dtype=rz["reward"].dtype,
            device=observation_spec.device,
        )
        for key in (keys.TASK_REWARD, *self.interval_keys):
            observation_spec[key] = leaf.clone()
        if not self.keep_realizations:
            del observation_spec[keys.REALIZATIONS]
        return observation_spec

    def transform_reward_spec(self, reward_spec: TensorSpec) -> TensorSpec:
        # a Bounded [0, 1] reward spec would break RewardSum
        key = self._resolve_reward_key(reward_spec)
        old = reward_spec[key]
        reward_spec[key] = Unbounded(shape=old.shape, dtype=old.dtype, device=old.device)
        return reward_spec

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(threshold={self.threshold}, estimator={self.estimator!r}, "
            f"next_state={self.next_state!r}, interval={self.interval!r}, "
            f"keep_realizations={self.keep_realizations})"
        )
