"""The classical reference controllers: the Riccati solution, the linearisation, closed loops."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import torch
from tensordict import TensorDict

from torchrl_prorl.controllers import dlqr, linearize, lqr_policy, swing_up_policy
from torchrl_prorl.evaluation import run_episodes, success
from torchrl_prorl.tasks import CartPole, Pendulum


@pytest.mark.parametrize("seed", range(5))
def test_dlqr_matches_scipy_on_random_systems(seed):
    rng = np.random.default_rng(seed)
    n, m, batch = 4, 2, 3
    A = rng.normal(size=(batch, n, n))
    B = rng.normal(size=(batch, n, m))
    Q = np.diag(rng.uniform(0.5, 2, n))
    R = np.diag(rng.uniform(0.5, 2, m))
    K = dlqr(*(torch.as_tensor(x) for x in (A, B, Q, R))).numpy()
    for b in range(batch):
        P = scipy.linalg.solve_discrete_are(A[b], B[b], Q, R)
        expected = np.linalg.solve(R + B[b].T @ P @ B[b], B[b].T @ P @ A[b])
        np.testing.assert_allclose(K[b], expected, rtol=1e-7, atol=1e-9)


def test_cartpole_linearisation_is_the_textbook_one():
    task = CartPole()
    phi = task.default_uncertainty().nominal((), dtype=torch.float64).select(*task.physics_parameters)
    A, B = linearize(task, phi)
    mc, mp, half, g, tau = 1.0, 0.1, 0.5, 9.8, task.tau
    total = mc + mp
    denom = half * (4 / 3 - mp / total)
    expected_A = torch.eye(4, dtype=torch.float64)
    expected_A[0, 1] = expected_A[2, 3] = tau
    expected_A[3, 2] = tau * g / denom
    expected_A[1, 2] = -tau * mp * half * (g / denom) / total
    expected_B = torch.tensor([[0.0], [1 / total + mp * half / (total**2 * denom)], [0.0], [-1 / (total * denom)]])
    torch.testing.assert_close(A, expected_A, atol=1e-7, rtol=1e-6)
    torch.testing.assert_close(B, tau * expected_B.double(), atol=1e-7, rtol=1e-6)


def test_lqr_balances_nominal_cartpole_and_reads_only_the_observation():
    task = CartPole()
    policy = lqr_policy(task)
    assert policy.in_keys == ["observation"]
    result = run_episodes(policy, task, task.default_uncertainty().fixed_at_nominal(), episodes=64, seed=0)
    assert success(result, task).all()


def test_oracle_gains_follow_the_episode_physics():
    task = Pendulum()
    policy = lqr_policy(task, oracle=True)
    nominal = lqr_policy(task)
    obs = torch.tensor([[np.cos(0.1), np.sin(0.1), 0.0]] * 2, dtype=torch.float32)
    params = TensorDict(
        {
            "m": torch.tensor([1.0, 1.9]),
            "l": torch.tensor([1.0, 1.0]),
            "g": torch.tensor([10.0, 10.0]),
        },
        [2],
    )
    action = policy(TensorDict(observation=obs, params=params, batch_size=[2]))["action"]
    reference = nominal(TensorDict(observation=obs[:1], batch_size=[1]))["action"]
    torch.testing.assert_close(action[:1], reference)  # at the nominal φ, the nominal gain
    assert action[1].abs() > action[0].abs()  # a heavier pendulum needs more torque
    with pytest.raises(KeyError, match="params"):
        policy.module(obs)


def test_oracle_swing_up_beats_the_nominal_one_under_uncertainty():
    task = Pendulum()
    rates = {}
    for oracle in (False, True):
        result = run_episodes(swing_up_policy(task, oracle=oracle), task, episodes=300, seed=0)
        rates[oracle] = success(result, task).float().mean().item()
    assert rates[True] > rates[False]


def test_controllers_reject_the_wrong_task_and_bad_settings():
    with pytest.raises(TypeError, match=r"CartPole lacks \['pump_control'\]"):
        swing_up_policy(CartPole())
    with pytest.raises(ValueError, match="q must be"):
        lqr_policy(CartPole(), q=(1.0, 1.0))
    with pytest.raises(ValueError, match="r must be"):
        lqr_policy(Pendulum(), r=0.0)
    with pytest.raises(ValueError, match="gain"):
        swing_up_policy(Pendulum(), gain=-1.0)
