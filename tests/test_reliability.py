import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Composite, LazyTensorStorage, ReplayBuffer, Unbounded
from torchrl.envs import RewardSum, StepCounter, TransformedEnv
from torchrl.envs.utils import check_env_specs

from torchrl_prorl.envs import ProbabilisticEnv
from torchrl_prorl.tasks import CartPole, Pendulum
from torchrl_prorl.transforms import ReliabilityTransform, reliability

UPRIGHT = [0.0, 0.0, 0.0, 0.0]
FALLING = [0.0, 0.0, 0.2, 2.0]  # θ + τ θ̇ = 0.24 rad > 12°, whatever φ and the action


def _env(task, transform, batch=2, K=256, seed=0, **kwargs):
    base = ProbabilisticEnv(task, batch_size=(batch,), num_realizations=K, seed=seed, **kwargs)
    return TransformedEnv(base, transform)


def _reset_at(env, states):
    td = TensorDict(state=torch.tensor(states), batch_size=env.batch_size)
    return env.reset(td, set_state=True)


def _constant_policy(action):
    return lambda td: td.set("action", action.expand(*td.batch_size, action.shape[-1]).clone())


def _coded_transitions(B=3, K=5):
    """A "next"-nested transition whose realization k is recognisable from every entry."""
    k = torch.arange(K, dtype=torch.float32).expand(B, K)
    state = torch.stack([k, torch.randn(B, K), k * 10, torch.randn(B, K)], -1)
    rz = TensorDict(
        state=state,
        observation=state + 100,
        reward=(k / 10).unsqueeze(-1),
        terminated=(k % 2 == 1).unsqueeze(-1),
        batch_size=(B, K),
    )
    nxt = TensorDict(
        state=torch.zeros(B, 4),
        observation=torch.zeros(B, 4),
        reward=torch.zeros(B, 1),
        done=torch.zeros(B, 1, dtype=torch.bool),
        terminated=torch.zeros(B, 1, dtype=torch.bool),
        realizations=rz,
        batch_size=(B,),
    )
    return TensorDict(state=torch.zeros(B, 4), next=nxt, batch_size=(B,))


# -- the estimate ---------------------------------------------------------------------------


@pytest.mark.parametrize("estimator", ["empirical", "kde"])
def test_reliability_matches_closed_form(estimator):
    # r ~ N(mu, 1): Pr(r >= thr) = Φ(mu - thr); the KDE's expected value widens σ² by h²
    g = torch.Generator().manual_seed(0)
    B, K = 32, 4096
    mu = torch.linspace(-2.0, 2.0, B, dtype=torch.float64)
    rewards = mu[:, None] + torch.randn(B, K, generator=g, dtype=torch.float64)
    scale = math.sqrt(1 + K ** (-2 / 5)) if estimator == "kde" else 1.0
    for threshold in (-0.5, 0.0, 1.0):
        expected = torch.special.ndtr((mu - threshold) / scale)
        got = reliability(rewards, threshold, estimator=estimator)
        assert ((got - expected).abs() <= 4 * (expected * (1 - expected) / K).sqrt() + 1e-3).all()


def test_empirical_reliability_counts_ties_as_reliable():
    rewards = torch.tensor([[1.0, 0.0, 1.0, 1.0]])
    assert reliability(rewards, 1.0).item() == 0.75


# -- construction ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"threshold": float("nan")}, ValueError, "threshold must be finite, got nan"),
        ({"threshold": "1"}, TypeError, "threshold must be a float, got str"),
        ({"estimator": "parzen"}, ValueError, r"estimator must be one of \('empirical', 'kde'\)"),
        (
            {"next_state": "max"},
            ValueError,
            r"next_state must be one of \('mode', 'mean', 'median', 'sample', 'env'\), got 'max'",
        ),
        ({"bandwidth": "scot"}, ValueError, r"bandwidth must be one of \('scott', 'silverman'\)"),
        ({"bandwidth": -0.5}, ValueError, "bandwidth must be a finite float > 0, got -0.5"),
        ({"interval": "clopper"}, ValueError, r"interval must be one of \('stderr', 'wilson'\)"),
        ({"chunk_size": 0}, ValueError, "chunk_size must be an int >= 1, got 0"),
        ({"selection_key": ("a", "b")}, TypeError, "selection_key must be the name"),
    ],
)
def test_bad_arguments_raise(kwargs, error, message):
    kwargs = {"threshold": 1.0, **kwargs}
    with pytest.raises(error, match=message):
        ReliabilityTransform(kwargs.pop("threshold"), **kwargs)


# -- specs ----------------------------------------------------------------------------------


@pytest.mark.parametrize("task", [CartPole(), Pendulum()], ids=["cartpole", "pendulum"])
@pytest.mark.parametrize("keep", [False, True])
@pytest.mark.parametrize(
    "rule, interval, estimator",
    [
        ("mode", "stderr", "empirical"),
        ("mean", "wilson", "kde"),
        ("median", "stderr", "kde"),
        ("sample", "wilson", "empirical"),
    ],
)
def test_check_env_specs(task, keep, rule, interval, estimator):
    transform = ReliabilityTransform(
        task.threshold, estimator=estimator, next_state=rule, interval=interval,
        keep_realizations=keep, seed=0,
    )
    env = _env(task, transform, batch=3, K=16)
    env.append_transform(StepCounter(4))
    env.append_transform(RewardSum())
    check_env_specs(env, seed=0)
    assert env.reward_keys == ["reward"]
    assert isinstance(env.full_reward_spec["reward"], Unbounded)
    assert ("realizations" in env.observation_spec.keys()) == keep
    td = env.rollout(6, break_when_any_done=False)
    assert ("realizations" in td["next"].keys()) == keep
    assert ("realizations" in td.keys()) == keep


def test_reset_output():
    env = _env(Pendulum(), ReliabilityTransform(-0.01, interval="wilson"), K=8)
    td = env.reset()
    assert "realizations" not in td.keys()
    for key in ("task_reward", "reliability_low", "reliability_high"):
        assert td[key].shape == (2, 1) and (td[key] == 0).all()


def test_env_without_realizations_raises():
    base = ProbabilisticEnv(CartPole(), batch_size=(2,), seed=0)
    env = TransformedEnv(base, ReliabilityTransform(1.0))
    with pytest.raises(KeyError, match="build the env with num_realizations=K"):
        env.reset()


# -- over the exact env ---------------------------------------------------------------------


@pytest.mark.parametrize("estimator", ["empirical", "kde"])
def test_cartpole_reliability_upright_and_falling(estimator):
    env = _env(CartPole(), ReliabilityTransform(1.0, estimator=estimator), K=256)
    td = _reset_at(env, [UPRIGHT, FALLING])
    td["action"] = torch.tensor([[1, 0], [0, 1]])
    out = env.step(td)["next"]
    assert out["reward"].squeeze(-1).tolist() == [1.0, 0.0]
    assert out["terminated"].squeeze(-1).tolist() == [False, True]
    assert out["done"].squeeze(-1).tolist() == [False, True]
    assert out["task_reward"].squeeze(-1).tolist() == [1.0, 0.0]
    assert (out["reliability_stderr"] == 0).all()


def test_same_seed_same_reliabilities():
    task = Pendulum()
    start = [[0.08, 0.0], [-0.05, 0.3]]

    def run(seed):
        env = _env(task, ReliabilityTransform(task.threshold, estimator="kde"), seed=seed)
        td = _reset_at(env, start)
        policy = _constant_policy(torch.zeros(1))
        return env.rollout(8, policy, auto_reset=False, tensordict=td)

    first, again, other = run(0), run(0), run(1)
    p = first["next", "reward"]
    assert ((p > 0.01) & (p < 0.99)).any()  # the sequence is not trivially 0 or 1
    assert torch.equal(p, again["next", "reward"])
    assert torch.equal(first["next", "state"], again["next", "state"])
    assert not torch.equal(p, other["next", "reward"])


@pytest.mark.parametrize("rule", ["mode", "mean", "median", "sample"])
def test_trajectory_follows_the_chosen_realization(rule):
    task = CartPole()
    transform = ReliabilityTransform(1.0, next_state=rule, keep_realizations=True, seed=0)
    env = _env(task, transform, K=32)
    td = env.rollout(10, _constant_policy(torch.tensor([1, 0])), break_when_any_done=False)
    nxt = td["next"]
    # the next state is one of the K realizations, whole
    match = (nxt["realizations", "state"] == nxt["state"].unsqueeze(-2)).all(-1)
    assert match.any(-1).all()
    carried = ~nxt["done"][:, :-1, 0]  # a done step is followed by a reset
    assert carried.any()
    assert torch.equal(td["state"][:, 1:][carried], nxt["state"][:, :-1][carried])
    # and the env stepped from it: Euler's x update does not depend on φ or the action
    x, x_dot = td["state"][..., 0], td["state"][..., 1]
    expected = (x + task.tau * x_dot).unsqueeze(-1).expand_as(nxt["realizations", "state"][..., 0])
    torch.testing.assert_close(nxt["realizations", "state"][..., 0], expected)


def test_env_rule_keeps_the_episode_trajectory_and_rewards_reliability():
    task = Pendulum()
    policy = _constant_policy(torch.tensor([0.5]))
    plain = ProbabilisticEnv(task, batch_size=(3,), num_realizations=16, seed=4)
    kept = _env(task, ReliabilityTransform(task.threshold, next_state="env"), batch=3, K=16, seed=4)
    a = plain.rollout(6, policy)
    b = kept.rollout(6, policy)
    assert torch.equal(a["next", "state"], b["next", "state"])
    assert torch.equal(a["next", "reward"], b["next", "task_reward"])
    expected = (a["next", "realizations", "reward"] >= task.threshold).float().mean(-2)
    torch.testing.assert_close(b["next", "reward"], expected)


@pytest.mark.parametrize("rule", ["mode", "mean", "median", "sample"])
def test_chosen_entries_come_from_one_realization(rule):
    transform = ReliabilityTransform(0.25, next_state=rule, selection_key="state", seed=0)
    out = transform(_coded_transitions())
    nxt = out["next"]
    k = nxt["state"][:, 0]
    torch.testing.assert_close(nxt["state"][:, 2], k * 10)
    torch.testing.assert_close(nxt["observation"], nxt["state"] + 100)
    torch.testing.assert_close(nxt["task_reward"][:, 0], k / 10)
    assert torch.equal(nxt["terminated"][:, 0], k % 2 == 1)
    assert torch.equal(nxt["done"], nxt["terminated"])
    # rewards 0, .1, .2, .3, .4 against 0.25: 2 of 5 reach it
    torch.testing.assert_close(nxt["reward"], torch.full((3, 1), 0.4))
    torch.testing.assert_close(nxt["reliability_stderr"], torch.full((3, 1), math.sqrt(0.24 / 5)))
    assert "realizations" not in nxt.keys()


def test_mean_median_and_mode_rules():
    # mean 2.38 (nearest 2.5), median 2.0, and the densest cluster around 0.05
    values = torch.tensor([0.0, 0.05, 0.1, 2.0, 2.5, 3.0, 9.0])
    td = _coded_transitions(B=1, K=7)
    td["next", "realizations", "position"] = values.reshape(1, 7, 1)
    chosen = {}
    for rule in ("mean", "median", "mode"):
        t = ReliabilityTransform(1.0, next_state=rule, selection_key="position", bandwidth=0.2)
        chosen[rule] = int(t(td.clone())["next", "state"][0, 0])
    assert chosen == {"mean": 4, "median": 3, "mode": 1}


def test_sample_rule_is_seeded_and_uniform():
    td = _coded_transitions(B=4000, K=4)

    def draw(seed):
        transform = ReliabilityTransform(1.0, next_state="sample", seed=seed)
        return transform(td.clone())["next", "state"][:, 0]

    first = draw(3)
    assert torch.equal(first, draw(3))
    assert not torch.equal(first, draw(4))
    counts = torch.bincount(first.long(), minlength=4).float()
    assert ((counts - 1000).abs() < 4 * math.sqrt(4000 * 0.25 * 0.75)).all()


def test_wilson_interval():
    td = _coded_transitions(B=1, K=5)
    z2 = 1.959963984540054**2
    for threshold, p in ((-1.0, 1.0), (0.25, 0.4), (1.0, 0.0)):
        nxt = ReliabilityTransform(threshold, interval="wilson")(td.clone())["next"]
        low, high = nxt["reliability_low"].item(), nxt["reliability_high"].item()
        assert low <= p <= high and 0 <= low and high <= 1 + 1e-6
        if p == 0.0:
            assert low == pytest.approx(0.0, abs=1e-7) and high == pytest.approx(z2 / (5 + z2))
        if p == 1.0:
            assert high == pytest.approx(1.0) and low == pytest.approx(5 / (5 + z2))


def test_done_keeps_truncation_from_an_earlier_step_counter():
    env = TransformedEnv(
        ProbabilisticEnv(CartPole(), batch_size=(2,), num_realizations=8, seed=0), StepCounter(3)
    )
    env.append_transform(ReliabilityTransform(1.0))
    td = _reset_at(env, [UPRIGHT, UPRIGHT])
    td = env.rollout(3, _constant_policy(torch.tensor([1, 0])), auto_reset=False, tensordict=td)
    assert td["next", "done"].squeeze(-1).tolist() == [[False, False, True]] * 2
    assert not td["next", "terminated"].any()


# -- offline: replay buffers ----------------------------------------------------------------


def test_forward_on_stored_transitions():
    task = Pendulum()
    rollout = ProbabilisticEnv(task, batch_size=(3,), num_realizations=64, seed=1).rollout(5)
    transform = ReliabilityTransform(task.threshold, estimator="kde")
    out = transform(rollout.clone())
    rewards = rollout["next", "realizations", "reward"][..., 0]
    expected = reliability(rewards, task.threshold, estimator="kde")
    torch.testing.assert_close(out["next", "reward"][..., 0], expected)
    assert "realizations" not in out.keys() and "realizations" not in out["next"].keys()

    buffer = ReplayBuffer(storage=LazyTensorStorage(64), transform=transform, batch_size=6)
    buffer.extend(rollout.reshape(-1))
    sample = buffer.sample()
    match = (sample["next", "state"].unsqueeze(1) == out["next", "state"].reshape(1, -1, 2)).all(-1)
    assert match.any(-1).all()
    assert sample["next", "task_reward"].shape == (6, 1)


def _with_realization(td, key, value, batch_size):
    """``td`` whose realizations hold ``value`` under ``key``, in a tensordict of ``batch_size``."""
    td = td.clone()
    td["next", "realizations"] = TensorDict(
        {**td["next", "realizations"].to_dict(), key: value}, batch_size=batch_size
    )
    return td


def test_bad_realizations_raise():
    transform = ReliabilityTransform(1.0)
    td = _coded_transitions()
    rz = td["next", "realizations"]
    with pytest.raises(
        ValueError,
        match=r"'reward'\) must have shape \[\*batch, K, 1\] with batch \[3\], got \[3, 5\]",
    ):
        transform(_with_realization(td, "reward", torch.zeros(3, 5), (3,)))
    with pytest.raises(ValueError, match=r"'observation'\) holds 4 realizations, the others 5"):
        transform(_with_realization(td, "observation", rz["observation"][:, :4], (3,)))
    with pytest.raises(ValueError, match=r"'state'\) must have shape \[\*batch, K, 4\]"):
        transform(_with_realization(td, "state", rz["state"][..., :2], (3, 5)))
    with pytest.raises(KeyError, match=r"'terminated'\) is missing"):
        transform(td.clone().exclude(("next", "realizations", "terminated")))
    with pytest.raises(KeyError, match="build the env with num_realizations=K"):
        transform(td.clone().exclude(("next", "realizations")))


@pytest.mark.parametrize("estimator", ["empirical", "kde"])
def test_a_nonfinite_reward_is_an_error_not_a_probability(estimator):
    # today the KDE gives 0.5 for [nan, 0, 0, -1]
    rewards = torch.tensor([[float("nan"), 0.0, 0.0, -1.0]])
    with pytest.raises(ValueError, match=r"rewards of the K realizations must be finite, got \[nan\]"):
        reliability(rewards, -0.01, estimator=estimator)


def test_reward_shaping_names_what_it_reads():
    from torchrl_prorl.transforms import RewardShaping

    shaping = RewardShaping(0.5)
    with pytest.raises(KeyError, match=r"missing \['task_reward'\]: put it after a ReliabilityTransform"):
        shaping(TensorDict(reward=torch.ones(2, 1), batch_size=[2]))
    td = TensorDict(reward=torch.ones(2, 1), task_reward=torch.tensor([[0.0], [float("nan")]]), batch_size=[2])
    with pytest.raises(ValueError, match=r"'task_reward' must be finite, got \[nan\]"):
        shaping(td)


def test_reward_key_is_resolved_from_the_parent_env():
    from torchrl.envs import Compose, RenameTransform

    base = ProbabilisticEnv(CartPole(), batch_size=(3,), num_realizations=8, seed=0)
    rel = ReliabilityTransform(1.0)
    assert rel.reward_key == "reward"  # no parent yet
    env = TransformedEnv(
        base, Compose(RenameTransform(["reward"], ["score"], create_copy=False), rel, RewardSum())
    )
    assert rel.reward_key == "score" and env.reward_keys == ["score"]
    check_env_specs(env)
    td = env.rollout(4)
    assert "reward" not in td["next"].keys()
    score = td["next", "score"]
    assert ((score >= 0) & (score <= 1)).all() and score.dtype == torch.float32
    # the task reward kept beside it is the chosen realization's, 0 or 1 for CartPole
    assert set(td["next", "task_reward"].unique().tolist()) <= {0.0, 1.0}


def test_reward_key_given_and_ambiguous():
    spec = Composite(
        a=Unbounded(shape=(2, 1)), b=Unbounded(shape=(2, 1)), shape=(2,)
    )
    with pytest.raises(KeyError, match="pass reward_key"):
        ReliabilityTransform(1.0).transform_reward_spec(spec.clone())
    out = ReliabilityTransform(1.0, reward_key="b").transform_reward_spec(spec.clone())
    assert set(out.keys()) == {"a", "b"}
