"""PPO's update (masked, history actors), the collection loop and EPOpt's worst-episode selection."""
from __future__ import annotations

import copy
import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.envs import Compose, RewardSum, StepCounter, TransformedEnv
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from torchrl_prorl import ProbabilisticEnv, ReliabilityTransform, training
from torchrl_prorl.policy import (
    make_actor_critic,
    make_policy,
    policy_transforms,
    probabilistic_actor,
)
from torchrl_prorl.tasks import CartPole, Pendulum
from torchrl_prorl.training import PPO, collect, env_generators, staggered_reset, worst_episodes


def _batch(done: torch.Tensor, reward: torch.Tensor) -> TensorDict:
    return TensorDict({"next": {"done": done[..., None], "reward": reward[..., None]}}, batch_size=done.shape)


def _episodes(done: torch.Tensor) -> list[list[tuple[int, int]]]:
    """Each row's episodes as (start, stop) frame ranges; the last may be unfinished."""
    out = []
    for row in done:
        spans, start = [], 0
        for t, d in enumerate(row.tolist()):
            if d:
                spans.append((start, t + 1))
                start = t + 1
        if start < len(row):
            spans.append((start, len(row)))
        out.append(spans)
    return out


@pytest.mark.parametrize("seed", range(20))
@pytest.mark.parametrize("epsilon", [0.1, 0.3, 1.0])
def test_worst_episodes_keeps_the_lowest_returns_of_finished_episodes(seed, epsilon):
    g = torch.Generator().manual_seed(seed)
    done = torch.rand(4, 30, generator=g) < 0.15
    reward = torch.rand(4, 30, generator=g)
    mask = worst_episodes(_batch(done, reward), epsilon)
    finished, unfinished = [], []
    for b, spans in enumerate(_episodes(done)):
        for start, stop in spans:
            entry = (reward[b, start:stop].sum().item(), mask[b, start:stop])
            (finished if done[b, stop - 1] else unfinished).append(entry)
    for _, m in finished + unfinished:  # an episode is kept whole or not at all
        assert m.all() or not m.any()
    pool = finished or unfinished
    kept = [r for r, m in pool if m.all()]
    dropped = [r for r, m in pool if not m.any()]
    assert len(kept) == max(1, math.ceil(epsilon * len(pool) - 1e-9))
    assert not dropped or max(kept) <= min(dropped)
    if finished:
        assert not any(m.any() for _, m in unfinished)


def test_worst_episodes_rejects_bad_input():
    batch = _batch(torch.zeros(2, 5, dtype=torch.bool), torch.zeros(2, 5))
    for epsilon in (0.0, -0.1, 1.5):
        with pytest.raises(ValueError, match="epsilon"):
            worst_episodes(batch, epsilon)
    with pytest.raises(ValueError, match=r"\[B, T\]"):
        worst_episodes(batch.reshape(-1), 0.1)


def _ppo_and_batch():
    torch.manual_seed(0)
    task = CartPole()
    actor, critic = make_actor_critic(task)
    env = TransformedEnv(ProbabilisticEnv(task, batch_size=(4,), seed=0), StepCounter(50))
    env.append_transform(RewardSum())
    collector = Collector(env, actor, frames_per_batch=200, total_frames=200)
    batch = next(iter(collector))
    collector.shutdown()
    ppo = PPO(actor, critic, frames_per_batch=200, epochs=1, mini_batch_size=50)
    return ppo, actor, batch


def test_masked_update_trains_on_the_selected_frames_only():
    ppo, actor, batch = _ppo_and_batch()
    mask = worst_episodes(batch, 0.25)
    before = [p.detach().clone() for p in actor.parameters()]
    ppo.update(batch, mask=mask)
    changed = any(not torch.equal(a, p) for a, p in zip(before, actor.parameters()))
    assert changed
    # one minibatch step per 50 selected frames: the optimizer counts them
    steps = ppo.optimizer.state[next(iter(ppo.loss.parameters()))]["step"].item()
    assert steps == math.ceil(int(mask.sum()) / 50)


@pytest.mark.parametrize("each_epoch", [True, False])
def test_advantages_come_from_the_critic_of_each_epoch_or_of_the_batch(each_epoch):
    ppo, _, batch = _ppo_and_batch()
    ppo.epochs, ppo.advantage_each_epoch = 3, each_epoch
    gae, advantages = ppo._advantages, []

    def recording(td, inputs):
        gae(td, inputs)
        advantages.append(td["advantage"].clone())

    ppo._advantages = recording
    ppo.update(batch)
    assert len(advantages) == (3 if each_epoch else 1)
    if each_epoch:  # the critic trained in between: the later advantages differ
        assert not torch.equal(advantages[0], advantages[-1])


def _gae_batch(task, policy: str, critic_params: bool = False, steps: int = 24):
    """16 envs: frames a multiple of 16, so that TorchRL's passes, like PPO's, end on a full
    group of rows (``training.advantages._ROWS``)."""
    torch.manual_seed(0)
    actor, critic, auxiliary_loss = make_policy(task, policy=policy, window=4, critic_params=critic_params)
    env = TransformedEnv(ProbabilisticEnv(task, batch_size=(16,), seed=0), StepCounter(10))
    if policy_transforms(actor) is not None:
        env.append_transform(policy_transforms(actor))
    batch, _ = collect(env, actor, steps)  # episodes of at most 10 steps: resets inside the rows
    ppo = PPO(actor, critic, auxiliary_loss=auxiliary_loss, frames_per_batch=batch.numel(), epochs=1,
              mini_batch_size=16)
    return ppo, critic, batch


def _advantages(ppo, batch):
    """PPO's advantages of ``batch``, as its update computes them before an epoch."""
    ppo._advantages(batch, ppo._distinct_inputs(batch))


def _torchrl_gae(critic, batch):
    with torch.no_grad():
        GAE(gamma=0.99, lmbda=0.95, value_network=critic, average_gae=False)(batch)
    return batch


@pytest.mark.parametrize(
    "task,policy,critic_params",
    [
        (Pendulum(), "mlp", False),
        (Pendulum(), "history", False),
        (Pendulum(), "osi", True),
        (CartPole(), "mlp", False),  # terminations: episodes of a few steps
        (Pendulum(), "recurrent", False),  # the GRU actor's critic reads a window
    ],
)
def test_advantages_equal_torchrl_gae_under_vmap(task, policy, critic_params):
    """PPO's advantages, the critic run once on each distinct input: the same advantages,
    value targets and values as TorchRL's default GAE, under ``vmap``, bit for bit."""
    ppo, critic, batch = _gae_batch(task, policy, critic_params)
    ours, theirs = batch.clone(), _torchrl_gae(critic, batch.clone())
    assert ours["next", "done"][:, :-1].any()  # the values of reset steps are computed again
    _advantages(ppo, ours)
    for key in ("advantage", "value_target", "state_value", ("next", "state_value")):
        assert torch.equal(ours[key], theirs[key]), key


def test_advantages_of_a_recurrent_critic_are_torchrl_gae(monkeypatch):
    """A critic holding a recurrent module may read more than its frame: PPO leaves the
    batch to TorchRL's GAE, which runs the critic on every frame and every next one."""
    ppo, critic, batch = _gae_batch(Pendulum(), "mlp")
    critic.module.add_module("gru", torch.nn.GRU(1, 1))  # unused: only its presence counts
    ppo = PPO(ppo.loss.actor_network, critic, frames_per_batch=batch.numel(), mini_batch_size=16)

    def refused(*args):
        raise AssertionError("the values of a recurrent critic were written frame by frame")

    monkeypatch.setattr(training.ppo, "_write_state_values", refused)
    ours, theirs = batch.clone(), _torchrl_gae(critic, batch.clone())
    assert ppo._distinct_inputs(ours) is None
    _advantages(ppo, ours)
    assert torch.equal(ours["advantage"], theirs["advantage"])


def test_advantages_of_recipe_sized_batches_equal_torchrl_gae():
    """Batches of up to 1,600 frames with resets inside the rows, the recipes' critic: bit for
    bit, whatever the number of next inputs evaluated again (the rows past a matrix product's
    last full group of rows round otherwise, so the critic runs on a multiple of 16 rows; so do
    TorchRL's two passes where the batch's frames are a multiple of 16, as the recipes' are)."""
    torch.manual_seed(0)
    task = Pendulum()
    actor, critic, auxiliary_loss = make_policy(task, policy="osi", window=8, critic_params=True)
    env = TransformedEnv(ProbabilisticEnv(task, batch_size=(64,), seed=0), StepCounter(10))
    env.append_transform(policy_transforms(actor))
    ppo = PPO(actor, critic, auxiliary_loss=auxiliary_loss, frames_per_batch=1600, epochs=1, mini_batch_size=400)
    carry = staggered_reset(env, torch.Generator().manual_seed(0))
    for _ in range(2):
        batch, carry = collect(env, actor, 25, carry)
        for rows in range(16, 65, 16):  # frames a multiple of 16, as TorchRL's passes need too
            ours, theirs = batch[:rows].clone(), _torchrl_gae(critic, batch[:rows].clone())
            _advantages(ppo, ours)
            assert torch.equal(ours["next", "state_value"], theirs["next", "state_value"])
            assert torch.equal(ours["advantage"], theirs["advantage"])


def test_advantages_with_a_nan_next_input_are_torchrl_gae():
    """A NaN among the next inputs (TorchRL's GAE replaces it by the frame's own input): PPO
    leaves the whole batch to TorchRL's GAE, and gets its advantages."""
    ppo, critic, batch = _gae_batch(Pendulum(), "mlp")
    batch["next", "observation"][2, 7, 1] = float("nan")
    ours, theirs = batch.clone(), _torchrl_gae(critic, batch.clone())
    _advantages(ppo, ours)
    assert ours["advantage"].isfinite().all()
    assert torch.equal(ours["advantage"], theirs["advantage"])


def test_advantages_of_one_step_rows_and_of_a_flat_batch():
    """``[B, 1]`` (no following frame: every next input evaluated) and ``[T]`` batches."""
    ppo, critic, batch = _gae_batch(Pendulum(), "mlp", steps=1)
    ours, theirs = batch.clone(), _torchrl_gae(critic, batch.clone())
    _advantages(ppo, ours)
    assert torch.equal(ours["advantage"], theirs["advantage"])
    ppo, critic, batch = _gae_batch(Pendulum(), "mlp", steps=32)
    row = batch[1]  # time the only dim
    ours, theirs = row.clone(), _torchrl_gae(critic, row.clone())
    _advantages(ppo, ours)
    assert torch.equal(ours["advantage"], theirs["advantage"])


def test_masked_update_rejects_a_bad_mask():
    ppo, _, batch = _ppo_and_batch()
    with pytest.raises(ValueError, match="mask"):
        ppo.update(batch, mask=torch.ones(batch.shape[0], dtype=torch.bool))
    with pytest.raises(ValueError, match="no frame"):
        ppo.update(batch, mask=torch.zeros(batch.shape, dtype=torch.bool))


def test_collect_continues_episodes_across_calls_and_resets_the_ended():
    task = CartPole()
    actor, _ = make_actor_critic(task)
    env = TransformedEnv(ProbabilisticEnv(task, batch_size=(8,), seed=0), StepCounter(30))
    first, carry = collect(env, actor, 20)
    second, carry = collect(env, actor, 20, carry)
    both = torch.cat([first, second], 1)
    t, done = both["t"][..., 0], both["next", "done"][..., 0]
    # every frame's step index follows the previous frame's, or restarts at 0 after a done
    expected = torch.where(done[:, :-1], torch.zeros_like(t[:, 1:]), t[:, :-1] + 1)
    assert torch.equal(t[:, 1:], expected)
    assert done.any()  # episodes of at most 30 steps in 40 steps: some ended and restarted
    assert torch.equal(carry["t"], second["next", "t"][:, -1].masked_fill(second["next", "done"][:, -1], 0))


def test_staggered_reset_spreads_the_first_episodes_over_the_horizon():
    task = Pendulum()  # never terminates: unstaggered, every env would end its episodes together
    actor, _ = make_actor_critic(task)
    env = TransformedEnv(ProbabilisticEnv(task, batch_size=(256,), seed=0), StepCounter(20))
    carry = staggered_reset(env, torch.Generator().manual_seed(1))
    start = carry["step_count"][:, 0]
    assert set(start.tolist()) == set(range(20))  # 256 draws from [0, 20) meet every step count
    assert torch.equal(start, staggered_reset(env, torch.Generator().manual_seed(1))["step_count"][:, 0])
    batch, _ = collect(env, actor, 20, carry)
    done = batch["next", "done"][..., 0]
    # each env's first episode is truncated after the steps its count had left, then runs 20
    assert torch.equal(done.float().argmax(1), 19 - start) and torch.equal(
        done.sum(1), torch.ones(256, dtype=torch.long)
    )
    assert torch.equal(batch["next", "truncated"][..., 0], done) and not batch["next", "terminated"].any()
    # every frame of the batch holds each step count of an episode in about equal shares
    shares = torch.bincount(batch["step_count"][..., 0].flatten(), minlength=20).float() / done.numel()
    assert shares.min() > 0.5 / 20 and shares.max() < 1.5 / 20


@pytest.mark.parametrize("counters", [[], [StepCounter()], [StepCounter(10), StepCounter(20)]])
def test_staggered_reset_needs_one_step_limit(counters):
    env = ProbabilisticEnv(CartPole(), batch_size=(2,), seed=0)
    if counters:
        env = TransformedEnv(env, Compose(*counters))
    with pytest.raises(ValueError, match="one StepCounter that sets max_steps"):
        staggered_reset(env)


def test_collect_rejects_a_bad_step_count():
    task = CartPole()
    env = ProbabilisticEnv(task, batch_size=(2,), seed=0)
    for steps in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="steps"):
            collect(env, make_actor_critic(task)[0], steps)


def test_update_trains_a_history_actor_on_its_stored_windows():
    torch.manual_seed(0)
    task = Pendulum()
    actor, critic = make_actor_critic(task, policy="history", window=4)
    env = TransformedEnv(ProbabilisticEnv(task, batch_size=(4,), seed=0), policy_transforms(actor))
    batch, _ = collect(env, actor, 25)
    assert batch["history"].shape == (4, 25, 4, 4) and batch["next", "history"].shape == (4, 25, 4, 4)
    # the window a frame stores is the previous frame's next window (same episode)
    assert torch.equal(batch["history"][:, 1:], batch["next", "history"][:, :-1])
    ppo = PPO(actor, critic, frames_per_batch=100, epochs=1, mini_batch_size=50)
    before = [p.detach().clone() for p in actor.parameters()]
    ppo.update(batch)
    assert any(not torch.equal(a, p) for a, p in zip(before, actor.parameters()))


def test_compiled_update_gives_the_eager_losses_and_gradients(monkeypatch):
    """``compile=True`` runs the same losses through torch.compile: on one minibatch (the UP-OSI
    actor, so the estimator's term too) the losses and every gradient match the eager update's
    up to float rounding, and the modules' state dicts keep their keys."""
    torch.manual_seed(0)
    task = Pendulum()
    parts = make_policy(task, policy="osi", window=4, critic_params=True)
    actor, critic, _ = parts
    env = TransformedEnv(ProbabilisticEnv(task, batch_size=(8,), seed=0), StepCounter(10))
    env.append_transform(policy_transforms(actor))
    batch, _ = collect(env, actor, 25)
    compiled_calls = []
    real_compile = torch.compile
    monkeypatch.setattr(torch, "compile", lambda fn, **kw: compiled_calls.append(fn) or real_compile(fn, **kw))
    stats, grads = {}, {}
    for compiled in (False, True):
        torch.manual_seed(1)  # the same minibatch order
        copied = copy.deepcopy(parts)  # the loss's estimator stays the copied actor's
        ppo = PPO(copied.actor, copied.critic, auxiliary_loss=copied.auxiliary_loss,
                  frames_per_batch=200, epochs=1, mini_batch_size=200, compile=compiled)
        stats[compiled] = ppo.update(batch.clone())
        grads[compiled] = [p.grad.clone() for p in ppo._parameters]
        keys = list(ppo.loss.state_dict())
    assert len(compiled_calls) == 1  # the compiled PPO's losses, not the eager one's
    assert sorted(stats[True]) == sorted(stats[False]) and "loss_estimator" in stats[True]
    for key in stats[False]:
        assert stats[True][key] == pytest.approx(stats[False][key], rel=1e-5, abs=1e-6)  # the objective is ~0 here
    for eager, compiled in zip(grads[False], grads[True]):
        torch.testing.assert_close(compiled, eager, rtol=1e-4, atol=1e-6)
    eager = PPO(actor, critic, auxiliary_loss=parts.auxiliary_loss, frames_per_batch=200, mini_batch_size=200)
    assert keys == list(eager.loss.state_dict())
    # a batch whose entries come in another order (collection's first batch does) reuses the
    # compiled losses instead of compiling them again
    monkeypatch.setattr(torch._dynamo.config, "error_on_recompile", True)
    ppo.update(batch.select(*reversed(list(batch.keys()))))


def test_ppo_resumes_from_a_checkpoint_of_the_functional_loss():
    """The loss calls the actor and critic with their own parameters (``functional=False``); a
    checkpoint of the functional loss before it names the same parameters
    ``"actor_network_params.…"``: it still loads, into the actor and critic themselves."""
    torch.manual_seed(0)
    actor, critic = make_actor_critic(CartPole())
    old = ClipPPOLoss(probabilistic_actor(actor), critic, functional=True).state_dict()
    assert any(k.startswith("actor_network_params.") for k in old)
    fresh_actor, fresh_critic = make_actor_critic(CartPole())
    ppo = PPO(fresh_actor, fresh_critic, frames_per_batch=80, mini_batch_size=40)
    ppo.load_state_dict({"loss": old, "optimizer": ppo.optimizer.state_dict(), "updates": 3})
    assert ppo.updates == 3
    for module, source in ((fresh_actor, actor), (fresh_critic, critic)):
        for (name, p), q in zip(module.named_parameters(), source.parameters()):
            assert torch.equal(p, q), name
    assert list(ppo.state_dict()["loss"]) == [k.replace("_network_params.", "_network.", 1) for k in old]


def test_env_generators_finds_the_env_and_transform_generators_by_name():
    base = ProbabilisticEnv(CartPole(), batch_size=(2,), num_realizations=4, seed=0)
    rel = ReliabilityTransform(1.0, seed=0)
    # the reliability transform need not come first
    env = TransformedEnv(base, Compose(StepCounter(10), rel, RewardSum()))
    found = env_generators(env)
    assert len(found) == 2 and found[0] is base.rng and found[1] is rel.generator
    assert env_generators(base) == (base.rng,)
    assert not base.is_surrogate


def test_an_osi_actor_without_its_estimators_loss_is_refused():
    """PPO's own loss never trains UP-OSI's estimator: without the auxiliary loss, the policy
    would act on an untrained estimate of φ."""
    actor, critic, auxiliary_loss = make_policy(Pendulum(), policy="osi", window=4)
    with pytest.raises(ValueError, match="holds a φ estimator .* but no auxiliary_loss was given"):
        PPO(actor, critic, frames_per_batch=200, mini_batch_size=200)
    assert (
        PPO(
            actor, critic, auxiliary_loss=auxiliary_loss, frames_per_batch=200, mini_batch_size=200
        ).auxiliary_loss
        is auxiliary_loss
    )
