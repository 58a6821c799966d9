"""Policies with memory (a window, a GRU): their state carried as TorchRL carries a recurrent
state, driven by TorchRL and by hand, and trained on sequences."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import ExplorationType, GymEnv, TransformedEnv, set_exploration_type
from torchrl.modules import set_recurrent_mode

from torchrl_prorl import load_policy
from torchrl_prorl.envs import ProbabilisticEnv
from torchrl_prorl.evaluation import run_episodes
from torchrl_prorl.history import HistoryPush, HistoryStart
from torchrl_prorl.policy import (
    ESTIMATE_KEY,
    RECURRENT_KEY,
    make_actor_critic,
    make_policy,
    phi_estimator,
    policy_transforms,
    probabilistic_actor,
    save_policy,
)
from torchrl_prorl.tasks import CartPole, Pendulum
from torchrl_prorl.training import PPO, collect

WINDOW = 4
#: what each kind with memory carries between steps
CARRIED = {"history": ["history"], "recurrent": ["history", RECURRENT_KEY], "osi": ["history"]}


@pytest.fixture(params=[(t, k) for t in ("pendulum", "cartpole") for k in CARRIED], ids=str)
def saved(request, tmp_path):
    torch.manual_seed(0)
    name, kind = request.param
    task = Pendulum() if name == "pendulum" else CartPole()
    actor, _ = make_actor_critic(task, policy=kind, window=WINDOW, hidden=(16,))
    path = save_policy(tmp_path / "policy.pt", actor, task, policy=kind, window=WINDOW, hidden=(16,))
    return task, kind, path


def test_a_loaded_policy_with_memory_drives_gymenv_and_steps_alike_by_hand(saved):
    task, kind, path = saved
    policy = load_policy(path, kind=kind)
    env = GymEnv(task.gym_id, policy=policy)
    env.set_seed(0)
    rollout = env.rollout(30, policy, break_when_any_done=False)  # episodes restart inside
    width = task.observation_dim + task.action_spec().shape[-1]
    assert rollout["history"].shape == (30, 1 if kind == "recurrent" else WINDOW, width)
    is_init, done = rollout["is_init"][:, 0], rollout["next", "done"][:, 0]
    assert is_init[0] and torch.equal(is_init[1:], done[:-1])
    # by hand: a fresh TensorDict per step with the observation, is_init and the carried entries
    carried = {}
    for t in range(30):
        td = TensorDict(observation=rollout["observation"][t], is_init=rollout["is_init"][t], **carried)
        out = policy(td)
        assert torch.equal(out["action"], rollout["action"][t]), f"step {t}"
        carried = {key: out["next", key] for key in CARRIED[kind]}
    # the window is what the policy saw: the last steps' observations and actions
    t = next(t for t in range(1, 30) if not is_init[t])
    assert torch.equal(rollout["history"][t, -1, : task.observation_dim], rollout["observation"][t - 1])


@pytest.mark.parametrize("task", [Pendulum(), CartPole()], ids=lambda t: t.name)
def test_recurrent_mode_on_collected_rows_gives_the_actions_log_probs(task):
    # PPO re-evaluates the GRU on whole rows from the state stored at each row's first frame,
    # restarting at "is_init": the log-probabilities must be those the collection sampled with
    torch.manual_seed(0)
    actor, critic = make_actor_critic(task, policy="recurrent", hidden=(16,))
    env = TransformedEnv(ProbabilisticEnv(task, batch_size=(8,), seed=0), policy_transforms(actor))
    _, carry = collect(env, actor, 30)
    batch, _ = collect(env, actor, 30, carry)  # rows that start mid-episode
    assert not batch["is_init"][:, 0].all()
    if task.name == "cartpole":
        assert batch["is_init"][:, 1:].any()  # episodes that start inside a row
    with torch.no_grad(), set_recurrent_mode(True):
        log_prob = probabilistic_actor(actor).get_dist(batch.clone()).log_prob(batch["action"])
    torch.testing.assert_close(log_prob, batch["action_log_prob"], atol=1e-4, rtol=0)
    # and training on sequences moves the GRU
    before = [p.detach().clone() for p in actor.parameters()]
    ppo = PPO(actor, critic, frames_per_batch=240, epochs=1, mini_batch_size=60, total_updates=1)
    stats = ppo.update(batch)
    assert all(torch.isfinite(torch.tensor(v)) for v in stats.values())
    assert any(not torch.equal(b, p) for b, p in zip(before, actor.parameters()))
    mask = torch.zeros(batch.shape, dtype=torch.bool)
    mask[:2, 5:] = True  # EPOpt's selection: the rows it touches, averaged over its frames
    assert torch.isfinite(torch.tensor(ppo.update(batch, mask=mask)["loss_objective"]))


def test_the_osi_estimator_learns_phi_and_the_ppo_terms_leave_it_alone():
    torch.manual_seed(0)
    task = Pendulum()
    actor, critic, estimator_loss = make_policy(task, policy="osi", window=WINDOW, hidden=(32, 32))
    estimator = phi_estimator(actor)
    assert estimator_loss.estimator is estimator  # the builder's loss trains the actor's own
    env = TransformedEnv(ProbabilisticEnv(task, batch_size=(64,), seed=0), policy_transforms(actor))
    batch, carry = collect(env, actor, 25)
    ppo = PPO(actor, critic, auxiliary_loss=estimator_loss, frames_per_batch=1600, epochs=4,
              mini_batch_size=400, total_updates=10, lr=1e-3)
    # the PPO terms read the estimate stored at collection: no gradient reaches the estimator
    losses = ppo.loss(batch.reshape(-1)[:400])
    (losses["loss_objective"] + losses["loss_critic"]).backward()
    assert all(p.grad is None or not p.grad.any() for p in estimator.parameters())
    ppo.optimizer.zero_grad()
    first = ppo.update(batch)["loss_estimator"]
    for _ in range(5):
        batch, carry = collect(env, actor, 25, carry)
        last = ppo.update(batch)["loss_estimator"]
    assert last < 0.5 * first
    assert batch[ESTIMATE_KEY].shape == (64, 25, len(task.physics_parameters))
    with pytest.raises(KeyError, match="lacks"):
        ppo.update(batch.exclude("params"))


def test_a_recurrent_policy_refuses_sequences_without_episode_starts():
    task = Pendulum()
    actor, critic = make_actor_critic(task, policy="recurrent", hidden=(16,))
    env = TransformedEnv(ProbabilisticEnv(task, batch_size=(4,), seed=0), policy_transforms(actor))
    batch, _ = collect(env, actor, 10)
    ppo = PPO(actor, critic, frames_per_batch=40, epochs=1, mini_batch_size=20, total_updates=1)
    with pytest.raises(ValueError, match="'is_init'.*across episode boundaries"):
        ppo.update(batch.exclude("is_init"))
    with pytest.raises(ValueError, match=r"shape \[B, T\]"):
        ppo.update(batch.reshape(-1))
    with pytest.raises(ValueError, match="needs separate networks"):
        make_actor_critic(task, policy="recurrent", shared=True)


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


@pytest.mark.parametrize("kind", list(CARRIED))
def test_run_episodes_adds_the_policy_transforms(kind):
    task = Pendulum()
    actor, _ = make_actor_critic(task, policy=kind, window=WINDOW)
    result = run_episodes(actor, task, episodes=4, horizon=10, seed=0, record=("state", "action"))
    again = run_episodes(actor, task, episodes=4, horizon=10, seed=0, record=("state", "action"))
    assert result.states.shape == (4, 10, 2)
    assert torch.equal(result.trajectory["action"], again.trajectory["action"])


def test_bad_history_input_is_refused_clearly(saved):
    task, kind, path = saved
    with pytest.raises(ValueError, match="window length must be an int >= 1, got 0"):
        make_actor_critic(task, policy="history", window=0)
    with pytest.raises(ValueError, match="window length must be an int >= 1, got -3"):
        HistoryPush(-3, 3, 1)
    with pytest.raises(ValueError, match="policy must be one of"):
        make_actor_critic(task, policy="lstm")
    with pytest.raises(ValueError, match=f"holds a '{kind}' policy, expected kind='mlp'"):
        load_policy(path, kind="mlp")
    start = HistoryStart(WINDOW, 3, 1)
    with pytest.raises(KeyError, match="is_init"):
        start(TensorDict(observation=torch.zeros(2, 3), batch_size=[2]))
    with pytest.raises(KeyError, match="not an episode's first"):
        start(TensorDict(is_init=torch.zeros(2, 1, dtype=torch.bool), batch_size=[2]))
    with pytest.raises(ValueError, match=r"must have shape \[2, 4, 4\].*got \[2, 3, 4\]"):
        start(TensorDict(is_init=torch.zeros(2, 1, dtype=torch.bool), history=torch.zeros(2, 3, 4), batch_size=[2]))


def _rollout(kind, steps=12):
    torch.manual_seed(0)
    task = Pendulum()
    actor, _ = make_actor_critic(task, policy=kind, window=WINDOW, hidden=(16,), deterministic=True)
    env = GymEnv(task.gym_id, policy=actor)
    env.set_seed(0)
    return actor, env.rollout(steps, actor)


def test_a_recurrent_policy_driven_by_hand_with_only_its_window_raises():
    """M05: carrying "history" alone, the GRU restarted from zeros at every step without a word
    (actions off the rollout's by up to 0.1); the by-hand loop must carry every entry the
    policy declares (CARRIED)."""
    policy, rollout = _rollout("recurrent")
    carried = {}
    with pytest.raises(KeyError, match=r"\['recurrent_state'\] missing on a step that is not an episode's first"):
        for t in range(len(rollout)):
            td = TensorDict(observation=rollout["observation"][t], is_init=rollout["is_init"][t], **carried)
            carried = {"history": policy(td)["next", "history"]}


def test_the_by_hand_loop_carrying_what_the_policy_declares_gives_the_rollout():
    """The loop for the README: each step a fresh TensorDict of the observation, is_init and
    every entry the policy carries (each ("next", key) among its out_keys)."""
    for kind, declared in CARRIED.items():
        policy, rollout = _rollout(kind)
        carried_keys = [key[1] for key in policy.out_keys if isinstance(key, tuple) and key[0] == "next"]
        assert sorted(carried_keys) == sorted(declared)
        carried = {}
        for t in range(len(rollout)):
            td = TensorDict(observation=rollout["observation"][t], is_init=rollout["is_init"][t], **carried)
            out = policy(td)
            assert torch.equal(out["action"], rollout["action"][t]), (kind, t)
            carried = {key: out["next", key] for key in carried_keys}


@pytest.mark.parametrize(
    "change, error, match",
    [
        (
            {"is_init": torch.zeros(2, dtype=torch.bool)},
            ValueError,
            r"'is_init' must be a bool tensor of shape \[2, 1\].*shape \[2\]",
        ),
        ({"is_init": torch.zeros(2, 1)}, ValueError, r"'is_init' must be a bool tensor .*got a torch.float32 tensor"),
        (
            {"observation": torch.zeros(2, 3, dtype=torch.int64)},
            TypeError,
            r"'observation' must be a floating-point tensor .*got torch.int64",
        ),
        (
            {RECURRENT_KEY: torch.zeros(2, 1, 8)},
            ValueError,
            r"'recurrent_state' must have shape \[2, 1, 16\], got \[2, 1, 8\]",
        ),
        (
            {RECURRENT_KEY: torch.full((2, 1, 16), float("nan"))},
            ValueError,
            r"carried \['recurrent_state'\] must be finite",
        ),
        ({"history": torch.full((2, 1, 4), float("inf"))}, ValueError, r"carried \['history'\] must be finite"),
    ],
    ids=["is-init-shape", "is-init-float", "observation-int", "state-shape", "state-nan", "window-inf"],
)
def test_bad_carried_input_of_a_recurrent_policy_names_it(change, error, match):
    torch.manual_seed(0)
    actor, _ = make_actor_critic(Pendulum(), policy="recurrent", hidden=(16,))
    td = TensorDict(
        observation=torch.zeros(2, 3), is_init=torch.zeros(2, 1, dtype=torch.bool),
        history=torch.zeros(2, 1, 4), recurrent_state=torch.zeros(2, 1, 16), batch_size=[2],
    )
    actor(td.clone())  # the intact input acts
    td.update(change) if "is_init" not in change else td.set("is_init", change["is_init"])
    with pytest.raises(error, match=match):
        actor(td)


@pytest.mark.parametrize("kind", ["history", "recurrent", "osi"])
def test_a_float64_observation_acts_as_its_float32_value(kind):
    """gymnasium's MuJoCo envs observe in float64: the policy acts on it in its own dtype."""
    torch.manual_seed(0)
    actor, _ = make_actor_critic(Pendulum(), policy=kind, hidden=(16,))
    obs = torch.randn(2, 3)
    td = TensorDict(observation=obs, is_init=torch.ones(2, 1, dtype=torch.bool), batch_size=[2])
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        single = actor(td.clone())["action"]
        double = actor(td.clone().set("observation", obs.double()))["action"]
    assert double.dtype == torch.float32 and torch.equal(single, double)
