"""Tests of the actor-critic networks and the exported policy (torchrl_prorl.policy)."""
from __future__ import annotations

import torch
from tensordict import TensorDict
from torchrl.envs import ExplorationType, set_exploration_type

from torchrl_prorl.envs import ProbabilisticEnv
from torchrl_prorl.policy import make_actor_critic
from torchrl_prorl.tasks import CartPole


def test_a_deterministic_discrete_policy_with_tied_logits_still_makes_one_choice():
    # torchrl's mode marks both tied choices: [1, 1], which CartPole rejects (and main applied
    # silently as a push left); the first most probable choice keeps that behaviour, one-hot
    actor, _ = make_actor_critic(CartPole(), hidden=(4,), deterministic=True)
    last = actor.module[0].module[0].module.net[-1]  # the logits layer
    with torch.no_grad():
        last.weight.zero_()
        last.bias.fill_(0.3)
    td = TensorDict(observation=torch.randn(5, 4), batch_size=[5])
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        action = actor(td)["action"]
    assert action.tolist() == [[1, 0]] * 5
    env = ProbabilisticEnv(CartPole(), batch_size=(5,), seed=0)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        assert env.rollout(3, actor)["action"].sum(-1).eq(1).all()


def test_a_shared_trunk_is_one_module_of_an_actor_value_operator(tmp_path):
    from torchrl_prorl import load_policy
    from torchrl_prorl.policy import probabilistic_actor, save_policy
    from torchrl_prorl.tasks import Pendulum

    torch.manual_seed(0)
    task = Pendulum()
    actor, critic = make_actor_critic(task, shared=True, hidden=(16, 16), deterministic=True)
    common = {id(p) for p in actor.parameters()} & {id(p) for p in critic.parameters()}
    assert len(common) == 4  # the trunk's two layers, weights and biases, in both operators
    td = TensorDict(observation=torch.randn(5, 3), batch_size=[5])
    # the loss's probabilistic part holds the trunk, so PPO's gradient reaches it
    assert {id(p) for p in probabilistic_actor(actor).parameters()} >= common
    path = save_policy(tmp_path / "policy.pt", actor, task, shared=True, hidden=(16, 16))
    assert torch.equal(load_policy(path)(td.clone())["action"], actor(td.clone())["action"])
