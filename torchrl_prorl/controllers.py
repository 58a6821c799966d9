"""Classical reference controllers: LQR balancing and energy-pumping swing-up, batched in torch.

They are the reference rows against which learned controllers are compared (no learning): an
LQR on the task linearised at the upright equilibrium, and for Pendulum an energy-pumping
swing-up (Åström & Furuta, 2000) that hands over to the LQR near the top. Each is built either
with Φ's nominal parameters, as a control engineer would design it, or as an *oracle* that reads
every episode's true φ from the tensordict's ``"params"`` (a bound on what any controller that
must first identify φ can reach; it runs on :class:`~torchrl_prorl.envs.ProbabilisticEnv`,
whose tensordicts carry ``"params"``, and not on gymnasium).
"""
from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from torch import nn

from torchrl_prorl import keys
from torchrl_prorl.tasks import Task
from torchrl_prorl.uncertainty import Uncertainty

__all__ = ["dlqr", "linearize", "lqr_policy", "swing_up_policy"]


def dlqr(
    A: torch.Tensor, B: torch.Tensor, Q: torch.Tensor, R: torch.Tensor, *, iterations: int = 60
) -> torch.Tensor:
    """The gain ``K`` of the discrete-time LQR ``u = -K s`` for ``s' = A s + B u``.

    Solves the discrete algebraic Riccati equation by the structure-preserving doubling
    algorithm (quadratic convergence), batched over any leading dimensions.

    Args:
        A: ``[*, n, n]``.
        B: ``[*, n, m]``.
        Q: ``[n, n]`` state cost (symmetric, positive semi-definite).
        R: ``[m, m]`` control cost (symmetric, positive definite).

    Keyword Args:
        iterations: the most doubling steps (each doubles the horizon).

    Returns:
        ``K`` of shape ``[*, m, n]``.

    Examples:
        >>> import torch
        >>> A = torch.tensor([[1.0, 0.1], [0.0, 1.0]], dtype=torch.float64)
        >>> B = torch.tensor([[0.0], [0.1]], dtype=torch.float64)
        >>> K = dlqr(A, B, torch.eye(2, dtype=torch.float64), torch.eye(1, dtype=torch.float64))
        >>> bool(torch.linalg.eigvals(A - B @ K).abs().max() < 1)  # the closed loop is stable
        True
    """
    if A.shape[-1] != A.shape[-2] or B.shape[-2] != A.shape[-1]:
        raise ValueError(f"A must be [*, n, n] and B [*, n, m], got {list(A.shape)} and {list(B.shape)}")
    n = A.shape[-1]
    Q, R = Q.to(A), R.to(A)
    eye = torch.eye(n, dtype=A.dtype, device=A.device)
    Ak, Hk = A, Q.expand_as(A).clone()
    Gk = B @ torch.linalg.solve(R, B.transpose(-1, -2))
    for _ in range(iterations):
        W = eye + Gk @ Hk
        WA, WG = torch.linalg.solve(W, Ak), torch.linalg.solve(W, Gk)
        H_next = Hk + Ak.transpose(-1, -2) @ Hk @ WA
        Gk = Gk + Ak @ WG @ Ak.transpose(-1, -2)
        Ak = Ak @ WA
        done = (H_next - Hk).abs().amax() <= 1e-12 * (1 + H_next.abs().amax())
        Hk = H_next
        if done:
            break
    BtP = B.transpose(-1, -2) @ Hk
    return torch.linalg.solve(R + BtP @ B, BtP @ A)


def linearize(task: Task, params: TensorDictBase, eps: float = 1e-6) -> tuple[torch.Tensor, torch.Tensor]:
    """``A = ∂s'/∂s`` and ``B = ∂s'/∂u`` of the task's exact step at the upright rest state.

    Central differences in float64 of :meth:`Task.step` at ``s = 0, u = 0``, batched over
    ``params``' batch shape: the linear model a control engineer derives by hand, taken from the
    same physics the envs run.

    Returns:
        ``A`` of shape ``[*, n, n]`` and ``B`` of shape ``[*, n, 1]``.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks import Pendulum
        >>> task = Pendulum()
        >>> phi = task.default_uncertainty().nominal((2,), dtype=torch.float64)
        >>> A, B = linearize(task, phi.select(*task.physics_parameters))
        >>> A.shape, B.shape
        (torch.Size([2, 2, 2]), torch.Size([2, 2, 1]))
        >>> round(A[0, 1, 0].item(), 4)  # dt · 3g / 2l: gravity tips the pendulum over
        0.75
    """
    batch = params.batch_size
    params = params.to(torch.float64)
    n = task.state_dim
    columns = []
    for j in range(n + 1):
        delta = torch.zeros(n + 1, dtype=torch.float64)
        delta[j] = eps
        out = []
        for sign in (1.0, -1.0):
            s = (sign * delta[:n]).expand(*batch, n)
            u = (sign * delta[n:]).expand(*batch, 1)
            out.append(task.step(s, u, params))
        columns.append((out[0] - out[1]) / (2 * eps))
    jac = torch.stack(columns, -1)
    return jac[..., :n], jac[..., n:]


def _check_task(task: Task, methods: tuple[str, ...], name: str) -> None:
    lacking = [m for m in methods if not task.provides(m)]
    if lacking:
        raise TypeError(
            f"{name} needs a task that defines {', '.join(f'Task.{m}' for m in methods)}; "
            f"{type(task).__name__} lacks {lacking}"
        )


class _Gains(nn.Module):
    """The LQR gain of the nominal φ, or of each episode's φ (cached while φ does not change)."""

    def __init__(self, task: Task, uncertainty: Uncertainty, Q: torch.Tensor, R: torch.Tensor, oracle: bool) -> None:
        super().__init__()
        self.task, self.oracle = task, oracle
        self.register_buffer("Q", Q)
        self.register_buffer("R", R)
        self.register_buffer("nominal_gain", self._gain(uncertainty.nominal((), dtype=torch.float64)))
        self._cache: tuple[torch.Tensor, torch.Tensor] | None = None

    def _gain(self, params: TensorDictBase) -> torch.Tensor:
        A, B = linearize(self.task, params.select(*self.task.physics_parameters))
        return dlqr(A, B, self.Q, self.R)[..., 0, :]

    def forward(self, params: TensorDictBase | None, batch: torch.Size) -> torch.Tensor:
        if not self.oracle:
            return self.nominal_gain.expand(*batch, -1)
        if params is None:
            raise KeyError("an oracle controller reads the episode's φ from the tensordict's 'params'")
        key = torch.stack([params[k].to(torch.float64) for k in self.task.physics_parameters], -1)
        if self._cache is None or self._cache[0].shape != key.shape or not torch.equal(self._cache[0], key):
            self._cache = (key, self._gain(params))
        return self._cache[1]


class _LQR(nn.Module):
    def __init__(self, task: Task, gains: _Gains) -> None:
        super().__init__()
        self.task, self.gains = task, gains

    def forward(self, observation: torch.Tensor, params: TensorDictBase | None = None) -> torch.Tensor:
        state = self.task.estimate_state(observation).to(torch.float64)
        u = -(self.gains(params, state.shape[:-1]) * state).sum(-1, keepdim=True)
        action = self.task.action_for(u)
        return action.to(observation.dtype) if action.is_floating_point() else action


class _SwingUp(nn.Module):
    def __init__(
        self, task: Task, lqr: _LQR, uncertainty: Uncertainty, gain: float, switch_angle: float
    ) -> None:
        super().__init__()
        self.task, self.lqr, self.gain, self.switch_angle = task, lqr, gain, switch_angle
        self.nominal = uncertainty.nominal(())

    def forward(self, observation: torch.Tensor, params: TensorDictBase | None = None) -> torch.Tensor:
        source = params if self.lqr.gains.oracle else self.nominal
        state = self.task.estimate_state(observation)
        pump = self.task.pump_control(state, source, self.gain)
        angles = state[..., list(self.task.angle_dims)]
        near = angles.abs().amax(-1) < self.switch_angle
        return torch.where(near[..., None], self.lqr(observation, params), pump[..., None])


def _module(core: nn.Module, oracle: bool) -> TensorDictModule:
    in_keys = [keys.OBSERVATION, keys.PARAMS] if oracle else [keys.OBSERVATION]
    return TensorDictModule(core, in_keys=in_keys, out_keys=["action"])


def _costs(task: Task, q: Sequence[float] | None, r: float) -> tuple[torch.Tensor, torch.Tensor]:
    if q is None:
        q = task.lqr_state_costs
    if q is None:
        raise ValueError(f"q must be given: task {task.name!r} has no default lqr_state_costs")
    if len(q) != task.state_dim or min(q) < 0:
        raise ValueError(f"q must be {task.state_dim} state costs >= 0, got {tuple(q)}")
    if not r > 0:
        raise ValueError(f"r must be > 0, got {r}")
    return torch.diag(torch.tensor(q, dtype=torch.float64)), torch.tensor([[float(r)]], dtype=torch.float64)


def lqr_policy(
    task: Task,
    uncertainty: Uncertainty | None = None,
    *,
    oracle: bool = False,
    q: Sequence[float] | None = None,
    r: float = 1.0,
) -> TensorDictModule:
    """An LQR that balances the task at its upright equilibrium.

    The gain comes from :func:`linearize` and :func:`dlqr` with the state costs ``diag(q)`` and
    the control cost ``r``. The controller sees only the (noisy) observation, as a learned
    policy does: it estimates the state with the task's
    :meth:`~torchrl_prorl.tasks.base.Task.estimate_state` and applies the LQR control through
    :meth:`~torchrl_prorl.tasks.base.Task.action_for` (CartPole:
    the push towards the sign of the LQR force, bang-bang; Pendulum: the torque clipped to its
    limit).

    Args:
        task: a task that defines ``estimate_state`` and ``action_for``.
        uncertainty: Φ, whose nominal parameters set the nominal gain; the task's preset if
            ``None``.

    Keyword Args:
        oracle: compute the gain of every episode's true φ, read from ``"params"``.
        q: the state costs; the task's ``lqr_state_costs`` if ``None`` (CartPole
            ``(1, 1, 10, 1)``, Pendulum ``(1, 0.1)``).
        r: the control cost.

    Returns:
        a ``TensorDictModule`` reading ``"observation"`` (and ``"params"`` when ``oracle``) and
        writing ``"action"`` in the task's action format.

    Examples:
        >>> from torchrl_prorl.controllers import lqr_policy
        >>> from torchrl_prorl.evaluation import run_episodes, success
        >>> from torchrl_prorl.tasks import CartPole
        >>> task = CartPole()
        >>> result = run_episodes(lqr_policy(task), task, episodes=32, seed=0)
        >>> bool(success(result, task).float().mean() > 0.9)
        True
    """
    _check_task(task, ("estimate_state", "action_for"), "lqr_policy")
    uncertainty = uncertainty if uncertainty is not None else task.default_uncertainty()
    Q, R = _costs(task, q, r)
    return _module(_LQR(task, _Gains(task, uncertainty, Q, R, oracle)), oracle)


def swing_up_policy(
    task: Task,
    uncertainty: Uncertainty | None = None,
    *,
    oracle: bool = False,
    gain: float = 2.0,
    switch_angle: float = 0.8,
    q: Sequence[float] | None = None,
    r: float = 1.0,
) -> TensorDictModule:
    """Energy-pumping swing-up that hands over to :func:`lqr_policy` near the top.

    Away from upright the task's :meth:`~torchrl_prorl.tasks.base.Task.pump_control` drives the
    energy towards that of the upright rest state (Åström & Furuta, 2000; Pendulum: the torque
    ``gain · (E* − E) · θ̇``, clipped to the torque limit, with
    ``E = θ̇²/2 + (3g / 2l)(cos θ − 1)`` and ``E* = 0``); within ``switch_angle`` of upright
    (in every angle coordinate) the LQR takes over. The energy uses the nominal φ, or each
    episode's own with ``oracle=True``.

    Args:
        task: a task that defines ``pump_control`` (Pendulum) besides what
            :func:`lqr_policy` needs.
        uncertainty: Φ, whose nominal parameters the nominal controller uses.

    Keyword Args:
        oracle: read every episode's true φ from ``"params"``.
        gain: the energy-pumping gain.
        switch_angle: the angle from upright, in rad, below which the LQR acts.
        q, r: the LQR's costs (see :func:`lqr_policy`).

    Examples:
        >>> import torch
        >>> from torchrl_prorl.controllers import swing_up_policy
        >>> from torchrl_prorl.evaluation import run_episodes
        >>> from torchrl_prorl.tasks import Pendulum
        >>> task = Pendulum()
        >>> nominal = task.default_uncertainty().fixed_at_nominal()
        >>> down = torch.tensor([[3.1, 0.0]]).expand(4, 2)
        >>> result = run_episodes(swing_up_policy(task), task, nominal, episodes=4, initial_state=down)
        >>> bool((result.states[:, -1, 0].abs() < 0.1).all())  # swung up and held upright
        True
    """
    _check_task(task, ("estimate_state", "action_for", "pump_control"), "swing_up_policy")
    if not gain > 0 or not 0 < switch_angle < 3.2:
        raise ValueError(f"gain must be > 0 and switch_angle in (0, π], got {gain} and {switch_angle}")
    uncertainty = uncertainty if uncertainty is not None else task.default_uncertainty()
    Q, R = _costs(task, q, r)
    lqr = _LQR(task, _Gains(task, uncertainty, Q, R, oracle))
    return _module(_SwingUp(task, lqr, uncertainty, gain, switch_angle), oracle)
