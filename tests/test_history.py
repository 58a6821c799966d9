"""History policies: the window carried as a recurrent state, driven by TorchRL and by hand."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import GymEnv

from torchrl_prorl import load_policy
from torchrl_prorl.evaluation import run_episodes
from torchrl_prorl.history import HistoryPush, HistoryStart
from torchrl_prorl.policy import make_actor_critic, save_policy
from torchrl_prorl.tasks import CartPole, Pendulum

WINDOW = 4


@pytest.fixture(params=["pendulum", "cartpole"])
def saved(request, tmp_path):
    torch.manual_seed(0)
    task = Pendulum() if request.param == "pendulum" else CartPole()
    actor, _ = make_actor_critic(task, policy="history", window=WINDOW, hidden=(16,))
    path = save_policy(tmp_path / "policy.pt", actor, task, policy="history", window=WINDOW, hidden=(16,))
    return task, path


def test_a_loaded_history_policy_drives_gymenv_and_steps_alike_by_hand(saved):
    task, path = saved
    policy = load_policy(path, kind="history")
    env = GymEnv(task.gym_id, policy=policy)
    env.set_seed(0)
    rollout = env.rollout(30, policy, break_when_any_done=False)  # episodes restart inside
    assert rollout["history"].shape == (30, WINDOW, task.observation_dim + task.action_spec().shape[-1])
    is_init, done = rollout["is_init"][:, 0], rollout["next", "done"][:, 0]
    assert is_init[0] and torch.equal(is_init[1:], done[:-1])
    # by hand: a fresh TensorDict per step with the observation, is_init and the carried window
    carried = None
    for t in range(30):
        td = TensorDict(observation=rollout["observation"][t], is_init=rollout["is_init"][t])
        if carried is not None:
            td["history"] = carried
        out = policy(td)
        assert torch.equal(out["action"], rollout["action"][t]), f"step {t}"
        carried = out["next", "history"]
    # the window is what the policy saw: the last steps' observations and actions
    t = next(t for t in range(1, 30) if not is_init[t])
    assert torch.equal(rollout["history"][t, -1, : task.observation_dim], rollout["observation"][t - 1])


def test_the_history_matters_to_the_action():
    torch.manual_seed(0)
    task = Pendulum()
    actor, _ = make_actor_critic(task, policy="history", window=WINDOW, deterministic=True)
    obs = torch.zeros(2, 3)
    history = torch.stack([torch.zeros(WINDOW, 4), torch.ones(WINDOW, 4)])
    td = TensorDict(observation=obs, is_init=torch.zeros(2, 1, dtype=torch.bool), history=history, batch_size=[2])
    action = actor(td)["action"]
    assert not torch.equal(action[0], action[1])
    # at an episode's first step the carried window is ignored
    td = TensorDict(observation=obs, is_init=torch.ones(2, 1, dtype=torch.bool), history=history, batch_size=[2])
    action = actor(td)["action"]
    assert torch.equal(action[0], action[1])


def test_run_episodes_adds_the_policy_transforms():
    task = Pendulum()
    actor, _ = make_actor_critic(task, policy="history", window=WINDOW)
    result = run_episodes(actor, task, episodes=4, horizon=10, seed=0, record=("state", "action"))
    again = run_episodes(actor, task, episodes=4, horizon=10, seed=0, record=("state", "action"))
    assert result.states.shape == (4, 10, 2)
    assert torch.equal(result.trajectory["action"], again.trajectory["action"])


def test_bad_history_input_is_refused_clearly(saved):
    task, path = saved
    with pytest.raises(ValueError, match="window length must be an int >= 1, got 0"):
        make_actor_critic(task, policy="history", window=0)
    with pytest.raises(ValueError, match="window length must be an int >= 1, got -3"):
        HistoryPush(-3, 3, 1)
    with pytest.raises(ValueError, match="policy must be one of"):
        make_actor_critic(task, policy="lstm")
    with pytest.raises(ValueError, match="holds a 'history' policy, expected kind='mlp'"):
        load_policy(path, kind="mlp")
    start = HistoryStart(WINDOW, 3, 1)
    with pytest.raises(KeyError, match="is_init"):
        start(TensorDict(observation=torch.zeros(2, 3), batch_size=[2]))
    with pytest.raises(KeyError, match="not an episode's first"):
        start(TensorDict(is_init=torch.zeros(2, 1, dtype=torch.bool), batch_size=[2]))
    with pytest.raises(ValueError, match=r"must have shape \[2, 4, 4\].*got \[2, 3, 4\]"):
        start(TensorDict(is_init=torch.zeros(2, 1, dtype=torch.bool), history=torch.zeros(2, 3, 4), batch_size=[2]))
