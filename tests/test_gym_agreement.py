"""The torch physics agree with gymnasium's own CartPole-v1, Pendulum-v1 and Acrobot-v1, step for step.

From N random (state, action, φ) points per task (states in the task's LHS box, φ and the control
noise drawn from the paper's Φ) one gymnasium step is taken with φ applied to the unwrapped env
(:func:`~torchrl_prorl.envs.gym_bridge.apply_physics`, derived attributes included) and the
noisy control applied (:func:`~torchrl_prorl.envs.gym_bridge.apply_control`), and compared with
one batched ``task.step`` in float64.

Rewards differ by definition, and the test pins down how:

- Pendulum: gymnasium's reward is the cost of the state it steps FROM (and the clipped torque);
  the paper applies the same function to the state reached. So gymnasium's reward equals
  ``task.reward(state, u)`` of the pre-step state, and the paper's reward of a step is
  ``task.reward(next_state, u)``.
- CartPole: gymnasium gives 1.0 on every step, the terminating one included; the paper gives 0
  to a failure state. So ``gym_reward * (1 - gym_terminated) == task.reward(next_state, u)``.
- Acrobot: gymnasium's reward is already of the state reached (0 at the goal, -1 elsewhere), so
  ``gym_reward == task.reward(next_state, u)``.
"""
import gymnasium as gym
import numpy as np
import pytest
import torch

from torchrl_prorl.envs.gym_bridge import apply_control, apply_physics
from torchrl_prorl.tasks import Acrobot, CartPole, Pendulum, angle_normalize

N = 1000
TOL = 1e-6  # float64 agreement is ~1e-12; a wrong formula or parameter is off by far more


def _points(task, seed):
    g = torch.Generator().manual_seed(seed)
    low, high = task.state_box(torch.float64)
    state = low + torch.rand(N, task.state_dim, generator=g, dtype=torch.float64) * (high - low)
    phi = task.default_uncertainty().sample((N,), generator=g, dtype=torch.float64)
    if task.discrete:
        n = task.action_spec().space.n
        action = torch.nn.functional.one_hot(torch.randint(n, (N,), generator=g), n)
    else:
        action = (torch.rand(N, 1, generator=g, dtype=torch.float64) * 2 - 1) * task.max_torque
    control = task.control(action, phi[task.control_noise].unsqueeze(-1))
    return state, phi, control


def _gym_steps(task, state, phi, control):
    env = gym.make(task.gym_id).unwrapped
    env.reset(seed=0)
    next_states, rewards, terminated = [], [], []
    for i in range(N):
        apply_physics(env, task, {n: phi[n][i].item() for n in task.physics_parameters})
        action = apply_control(env, task, control[i, 0].item())
        env.state = state[i].numpy().copy()
        env.steps_beyond_terminated = None  # each point is a fresh step, not one after a failure
        _, reward, term, _, _ = env.step(action)
        next_states.append(np.asarray(env.state, dtype=np.float64))
        rewards.append(reward)
        terminated.append(term)
    return (
        torch.as_tensor(np.stack(next_states)),
        torch.tensor(rewards, dtype=torch.float64).unsqueeze(-1),
        torch.tensor(terminated).unsqueeze(-1),
    )


def _state_error(task, a, b):
    """Max abs difference of two state batches, angles compared modulo 2π."""
    diff = a - b
    dims = list(task.angle_dims)
    diff[:, dims] = angle_normalize(diff[:, dims])
    return diff.abs().max().item()


@pytest.mark.parametrize("task", [CartPole(), Pendulum(), Acrobot()], ids=lambda t: t.name)
def test_torch_physics_agree_with_gymnasium(task):
    state, phi, control = _points(task, seed=0)
    gym_next, gym_reward, gym_term = _gym_steps(task, state, phi, control)
    ours = task.step(state, control, phi)

    assert _state_error(task, ours, gym_next) < TOL
    assert torch.equal(task.terminated(ours), gym_term)
    if task.discrete:
        paper_reward = gym_reward
        if isinstance(task, CartPole):
            paper_reward = gym_reward * (~gym_term).to(gym_reward.dtype)
        torch.testing.assert_close(task.reward(ours, control), paper_reward, rtol=0, atol=0)
        # both branches of the reward were exercised
        assert 0 < gym_term.sum() < N
    else:
        torch.testing.assert_close(task.reward(state, control), gym_reward, rtol=0, atol=TOL)
        # the noisy control left the torque range on some points: gymnasium's clip was exercised
        assert (control.abs() > task.max_torque).any()


# The largest float32 error of one step. Acrobot's one Runge-Kutta step of 0.2 s at up to 28 rad/s
# amplifies the float32 roundings inside it by up to ~1e4 (measured over these points: median
# 9e-7, 99th percentile 6e-5, largest 1.2e-3, where both links spin near their speed limits).
FLOAT32_TOL = {"cartpole": 1e-5, "pendulum": 1e-5, "acrobot": 1e-2}


@pytest.mark.parametrize("task", [CartPole(), Pendulum(), Acrobot()], ids=lambda t: t.name)
def test_float32_physics_agree_with_float64(task):
    state, phi, control = _points(task, seed=1)
    exact = task.step(state, control, phi)
    single = task.step(state.float(), control.float(), phi.float())
    assert single.dtype == torch.float32
    # a few float32 roundings (eps 1.2e-7) of terms of order |s| + tau·|acc| <= ~10
    err = _state_error(task, single.double(), exact)
    assert err < FLOAT32_TOL[task.name], err
    diff = single.double() - exact
    diff[:, list(task.angle_dims)] = angle_normalize(diff[:, list(task.angle_dims)])
    assert diff.abs().amax(-1).quantile(0.99) < 1e-4
