"""Tests of the exact probabilistic env (torchrl_prorl.envs.ProbabilisticEnv)."""

from __future__ import annotations

import itertools
import math
import re

import pytest
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.envs import Compose, EnvBase, RewardSum, StepCounter, TransformedEnv
from torchrl.envs.utils import RandomPolicy, check_env_specs, step_mdp

from torchrl_prorl import CartPole, Fixed, Kind, Pendulum
from torchrl_prorl.envs import VARIATIONS, ProbabilisticEnv
from torchrl_prorl.tasks import Acrobot

TASKS = {"cartpole": CartPole, "pendulum": Pendulum, "acrobot": Acrobot}


@pytest.fixture(autouse=True)
def _seed_global_rng():
    """Random actions come from the specs' ``rand()``, which uses torch's global generator."""
    torch.manual_seed(0)


def make_env(task: str = "pendulum", **kwargs) -> ProbabilisticEnv:
    kwargs.setdefault("seed", 0)
    return ProbabilisticEnv(TASKS[task](), **kwargs)


def deterministic_policy(td: TensorDict) -> TensorDict:
    """An action that depends only on the step index, so rollouts differ only through the env:
    the action whose control is nearest sin(t) (CartPole: a push left on even steps)."""
    t = td["t"]
    task = next(cls() for cls in TASKS.values() if cls().observation_dim == td["observation"].shape[-1])
    if isinstance(task, CartPole):
        td["action"] = torch.cat((t % 2 == 0, t % 2 == 1), -1).long()
    else:
        td["action"] = task.action_for(torch.sin(t.float()))
    return td


def fixed_action(env: ProbabilisticEnv) -> torch.Tensor:
    """A constant valid action: zero torque, or a push left (a one-hot zero is no action)."""
    action = env.action_spec.zero()
    if env.task.discrete:
        action[..., 0] = 1
    return action


def run(env: ProbabilisticEnv, steps: int, td: TensorDict | None = None) -> TensorDict:
    """Random actions for ``steps`` steps without resets; the stacked step tensordicts."""
    td = env.reset() if td is None else td
    out = []
    for _ in range(steps):
        td["action"] = env.action_spec.rand()
        td = env.step(td)
        out.append(td)
        td = step_mdp(td)
    return torch.stack(out, -1)


def physics(td: TensorDict, names) -> torch.Tensor:
    return torch.stack([td[n] for n in names], -1)


def without_noise(
    task, uncertainty=None, *, physics_fixed: bool = True, control_noise: bool = False
):
    """Φ without observation noise; optionally with nominal physics and without control noise."""
    phi = uncertainty if uncertainty is not None else task.default_uncertainty()
    fixed = {n: Fixed(0.0) for n in task.observation_noise if n is not None}
    if not control_noise:
        fixed[task.control_noise] = Fixed(0.0)
    if physics_fixed:
        fixed.update({n: Fixed(phi[n].distribution.nominal) for n in task.physics_parameters})
    return phi.replace(**fixed)


# -- specs ----------------------------------------------------------------------------------

MODES = [
    (task, batch, K, hold, variation, dtype)
    for task, batch, K, hold, variation, dtype in itertools.product(
        TASKS, [(), (3,)], [None, 1, 4], [False, True], VARIATIONS, [torch.float32, torch.float64]
    )
    if not (hold and K is None) and not (variation == "mixed" and not batch)
]


@pytest.mark.parametrize("task, batch, K, hold, variation, dtype", MODES)
def test_check_env_specs_in_every_mode(task, batch, K, hold, variation, dtype):
    env = make_env(
        task,
        batch_size=batch,
        num_realizations=K,
        hold_realizations=hold,
        variation=variation,
        change_step=1,
        dtype=dtype,
    )
    check_env_specs(env, seed=0)
    td = env.rollout(3, break_when_any_done=False)
    assert td.batch_size == (*batch, 3)
    assert td["next", "state"].dtype == dtype
    if K is not None:
        assert td["next", "realizations", "state"].shape == (*batch, 3, K, env.task.state_dim)


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("batch", [1, 100_000])
def test_batch_sizes_1_and_100000(task, batch):
    env = make_env(task, batch_size=(batch,))
    td = env.reset()
    td["action"] = env.action_spec.rand()
    td = env.step(td)
    assert td["next", "state"].shape == (batch, env.task.state_dim)
    assert td["next", "observation"].shape == (batch, env.task.observation_dim)
    assert td["next", "reward"].shape == (batch, 1)
    assert torch.isfinite(td["next", "state"]).all()
    assert (td["next", "t"] == 1).all()


# -- seeding --------------------------------------------------------------------------------


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("K", [None, 3])
def test_seeding_makes_rollouts_reproducible(task, K):
    env = make_env(task, batch_size=(4,), num_realizations=K, variation="drift")

    def rollout(seed):
        env.set_seed(seed)
        return env.rollout(30, deterministic_policy, break_when_any_done=False)

    a, b, c = rollout(7), rollout(7), rollout(8)
    assert (a == b).all()
    assert not torch.equal(a["next", "state"], c["next", "state"])
    assert not torch.equal(
        a["params", env.task.physics_parameters[0]], c["params", env.task.physics_parameters[0]]
    )
    other = make_env(task, batch_size=(4,), num_realizations=K, variation="drift", seed=7)
    assert (other.rollout(30, deterministic_policy, break_when_any_done=False) == a).all()


# -- time variation of φ --------------------------------------------------------------------


@pytest.mark.parametrize("task", TASKS)
def test_static_phi_is_constant_within_an_episode(task):
    env = make_env(task, batch_size=(8,))
    td = run(env, 30)
    names = env.task.physics_parameters
    start = physics(td[:, 0]["params"], names)
    assert (physics(td["next", "params"], names) == start.unsqueeze(1)).all()
    assert (physics(td["params"], names) == start.unsqueeze(1)).all()
    assert (start.std(0) > 0).all()  # φ differs between the envs of the batch


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_drift_is_a_clipped_random_walk_in_units_of_std(task, dtype):
    names = TASKS[task].physics_parameters
    # a large step reaches the interval bounds
    env = make_env(task, batch_size=(64,), variation="drift", drift_std=1.0, dtype=dtype)
    values = physics(run(env, 200)["next", "params"], names)
    dists = [env.uncertainty[n].distribution for n in names]
    low = torch.tensor([d.low for d in dists], dtype=dtype)
    high = torch.tensor([d.high for d in dists], dtype=dtype)
    assert ((values >= low) & (values <= high)).all()
    clipped = (values == low) | (values == high)
    assert clipped.flatten(0, 1).any(0).all()  # every parameter reached a bound
    # a small step: each step away from the bounds moves φ by drift_std σ
    env = make_env(task, batch_size=(256,), variation="drift", drift_std=0.05, dtype=torch.float64)
    values = physics(run(env, 20)["next", "params"], names)
    bounds = torch.tensor([(d.low, d.high) for d in dists], dtype=torch.float64)
    inside = (values > bounds[:, 0]) & (values < bounds[:, 1])
    free = inside[:, 1:] & inside[:, :-1]
    steps = values.diff(dim=1) / torch.tensor([d.std for d in dists], dtype=torch.float64)
    for i in range(len(names)):
        s = steps[..., i][free[..., i]]
        assert (s != 0).all() and s.numel() > 4000
        assert s.std().item() == pytest.approx(0.05, rel=5 / math.sqrt(2 * s.numel()))


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("change_step", [0, 5])
def test_abrupt_change_happens_once_at_change_step(task, change_step):
    env = make_env(task, batch_size=(16,), variation="abrupt", change_step=change_step)
    td = run(env, 12)
    names = env.task.physics_parameters
    values = physics(td["next", "params"], names)  # values[:, i]: φ of the step taken at t = i
    start = physics(td[:, 0]["params"], names)
    after = values[:, change_step]
    assert (values[:, :change_step] == start.unsqueeze(1)).all()
    assert (values[:, change_step:] == after.unsqueeze(1)).all()
    assert (after != start).all()
    for i, d in enumerate(env.uncertainty[n].distribution for n in names):
        assert ((after[:, i] >= d.low - 1e-6) & (after[:, i] <= d.high + 1e-6)).all()


# -- realizations ---------------------------------------------------------------------------


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("batch", [(), (3,)])
def test_realizations_have_shape_batch_k_and_start_as_copies_of_the_state(task, batch):
    K = 5
    t = TASKS[task]()
    env = make_env(
        task,
        uncertainty=without_noise(t, physics_fixed=False),
        batch_size=batch,
        num_realizations=K,
    )
    td = env.reset()
    rz = td["realizations"]
    assert rz.batch_size == (*batch, K)
    assert (rz["state"] == td["state"].unsqueeze(-2)).all()
    assert (rz["reward"] == 0).all() and not rz["terminated"].any()
    td["action"] = env.action_spec.rand()
    nxt = env.step(td)["next"]
    for key, size in (("state", t.state_dim), ("observation", t.observation_dim), ("reward", 1)):
        assert nxt["realizations", key].shape == (*batch, K, size)
        assert nxt["realizations", key].dtype == torch.float32
    states = nxt["realizations", "state"]
    control = t.control(td["action"], torch.zeros(*batch, 1)).unsqueeze(-2)
    torch.testing.assert_close(nxt["realizations", "reward"], t.reward(states, control))
    torch.testing.assert_close(nxt["realizations", "observation"], t.observe_clean(states))
    assert torch.equal(nxt["realizations", "terminated"], t.terminated(states))


@pytest.mark.parametrize("task", TASKS)
def test_k_fresh_draws_differ_from_each_other_and_between_steps(task):
    K = 6
    env = make_env(task, batch_size=(4,), num_realizations=K)
    # from a state near rest, so that no realization reaches Pendulum's speed clip
    state = torch.zeros(4, env.task.state_dim)
    state[:, 0] = torch.tensor([-0.04, -0.01, 0.02, 0.05])
    td = env.reset(TensorDict(state=state, batch_size=(4,)), set_state=True)
    td["action"] = fixed_action(env)
    first = env.step(td.clone())["next", "realizations", "state"]
    second = env.step(td.clone())["next", "realizations", "state"]
    same = (first.unsqueeze(-2) == first.unsqueeze(-3)).all(-1)  # [B, K, K]
    assert torch.equal(same, torch.eye(K, dtype=torch.bool).expand(4, K, K))
    assert not (first == second).all(-1).any()


@pytest.mark.parametrize("task", TASKS)
def test_held_realizations_keep_their_parameters_for_the_episode(task):
    K = 4
    t = TASKS[task]()
    phi = without_noise(t, physics_fixed=False)
    env = make_env(
        task, uncertainty=phi, batch_size=(3,), num_realizations=K, hold_realizations=True
    )
    td = run(env, 5)
    held = physics(td[:, 0]["realization_params"], t.physics_parameters)  # [B, K, P]
    assert (
        physics(td["next", "realization_params"], t.physics_parameters) == held.unsqueeze(1)
    ).all()
    assert (held.std(1) > 0).all()
    # without any noise, stepping twice from the same tensordict gives the same realizations
    start = env.reset()
    start["action"] = env.action_spec.rand()
    a = env.step(start.clone())["next", "realizations", "state"]
    b = env.step(start.clone())["next", "realizations", "state"]
    assert torch.equal(a, b)


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("batch", [(), (5,)])
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_realizations_at_nominal_without_noise_equal_the_next_state(task, batch, dtype):
    K = 7
    t = TASKS[task]()
    env = make_env(
        task,
        uncertainty=t.default_uncertainty().fixed_at_nominal(),
        batch_size=batch,
        num_realizations=K,
        dtype=dtype,
    )
    td = env.rollout(10, break_when_any_done=False)
    nxt = td["next"]
    for key in ("state", "observation", "reward", "terminated"):
        expected = nxt[key].unsqueeze(-2).expand_as(nxt["realizations", key])
        torch.testing.assert_close(nxt["realizations", key], expected)
    torch.testing.assert_close(nxt["observation"], t.observe_clean(nxt["state"]))


# -- noise ----------------------------------------------------------------------------------

N = 100_000


# 5 standard errors of the sample std of N normal draws
NOISE_TOLERANCE = {"rtol": 5 / math.sqrt(2 * N), "atol": 0}


@pytest.mark.parametrize("task", TASKS)
def test_observation_noise_is_present_and_has_its_std(task):
    env = make_env(task, batch_size=(N,))
    t = env.task
    td = env.reset()
    td["action"] = env.action_spec.rand()
    for data in (td, env.step(td)["next"]):
        state, obs = data["state"].double(), data["observation"].double()
        assert (obs != t.observe_clean(state)).double().mean() > 0.999
        measured = t.estimate_state(obs)
        error = measured - state
        if t.angle_dims:
            error[:, list(t.angle_dims)] = (
                torch.remainder(error[:, list(t.angle_dims)] + math.pi, 2 * math.pi) - math.pi
            )
        stds = torch.tensor(
            [env.uncertainty[n].distribution.std for n in t.observation_noise], dtype=torch.float64
        )
        torch.testing.assert_close(error.std(0), stds, **NOISE_TOLERANCE)
        assert (error.mean(0).abs() < 5 * stds / math.sqrt(N)).all()


@pytest.mark.parametrize("task", TASKS)
def test_control_noise_has_its_std(task):
    t = TASKS[task]()
    env = make_env(
        task, uncertainty=without_noise(t, control_noise=True), batch_size=(N,), dtype=torch.float64
    )
    zero = TensorDict(state=torch.zeros(N, t.state_dim, dtype=torch.float64), batch_size=(N,))
    td = env.reset(zero, set_state=True)
    td["action"] = fixed_action(env)
    nxt = env.step(td)["next", "state"][:, 1]  # a velocity, linear in the control from rest
    params = env.uncertainty.nominal((1,), dtype=torch.float64)
    u0 = t.control(fixed_action(env)[:1], torch.zeros(1, 1, dtype=torch.float64))
    gain = (t.step(zero["state"][:1], u0 + 1, params) - t.step(zero["state"][:1], u0, params))[0, 1]
    std = env.uncertainty[t.control_noise].distribution.std
    torch.testing.assert_close((nxt.std() / gain.abs()).item(), std, **NOISE_TOLERANCE)


# -- reset ----------------------------------------------------------------------------------


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("batch", [(), (4,)])
def test_params_in_the_reset_tensordict_set_phi(task, batch):
    t = TASKS[task]()
    env = make_env(task, uncertainty=without_noise(t, physics_fixed=False), batch_size=batch)
    given = t.default_uncertainty().fixed_at_nominal().nominal(batch, dtype=torch.float64)
    for name in t.physics_parameters:
        given[name] = given[name] * 1.1
    given = given.select(*t.physics_parameters)
    td = env.reset(TensorDict(params=given, batch_size=batch))
    for name in t.physics_parameters:
        assert td["params", name].dtype == torch.float32
        torch.testing.assert_close(td["params", name], given[name].float())
    td["action"] = env.action_spec.rand()
    nxt = env.step(td)["next"]
    control = t.control(td["action"], torch.zeros(*batch, 1))
    torch.testing.assert_close(nxt["state"], t.step(td["state"], control, given.float()))
    torch.testing.assert_close(nxt["params"], td["params"])


def test_reset_with_set_state_starts_from_the_given_state():
    env = make_env("cartpole", batch_size=(3,), num_realizations=2)
    state = torch.tensor([[0.1, 0.2, 0.03, 0.4]]).expand(3, 4)
    td = env.reset(TensorDict(state=state, batch_size=(3,)), set_state=True)
    assert torch.equal(td["state"], state)
    assert (td["realizations", "state"] == state.unsqueeze(1)).all()
    assert not torch.equal(env.reset(TensorDict(state=state, batch_size=(3,)))["state"], state)


def _mid_episode(task):
    """An env of 6 and its root tensordict after 4 steps, with the names of its φ."""
    env = make_env(task, batch_size=(6,))
    return env, step_mdp(run(env, 4)[:, -1]), env.task.physics_parameters


MASK = torch.tensor([True, False, True, False, False, True])


def _check_partial_reset(before, after, mask, names):
    keep = ~mask
    for key in ("state", "observation", "t"):
        assert torch.equal(after[key][keep], before[key][keep]), key
    assert torch.equal(
        physics(after["params"], names)[keep], physics(before["params"], names)[keep]
    )
    assert (after["t"][mask] == 0).all()
    assert (after["state"][mask] != before["state"][mask]).all()
    assert not after["done"].any()


@pytest.mark.parametrize("task", TASKS)
def test_partial_reset_keeps_the_envs_not_reset(task):
    env, before, names = _mid_episode(task)
    td = before.clone()
    td["_reset"] = MASK.unsqueeze(-1)
    after = env.reset(td)
    _check_partial_reset(before, after, MASK, names)
    # the tensordict carried "params": the reset envs keep their φ
    assert torch.equal(physics(after["params"], names), physics(before["params"], names))


@pytest.mark.parametrize("task", TASKS)
def test_auto_reset_draws_a_fresh_phi_for_the_envs_reset(task):
    env, before, names = _mid_episode(task)
    td = before.clone()
    td["done"] = MASK.unsqueeze(-1).clone()
    after = env.maybe_reset(td)
    _check_partial_reset(before, after, MASK, names)
    assert (physics(after["params"], names)[MASK] != physics(before["params"], names)[MASK]).all()


@pytest.mark.parametrize(
    "task, kwargs",
    [("cartpole", {}), ("cartpole", {"num_realizations": 3}),
     ("cartpole", {"num_realizations": 3, "hold_realizations": True}),
     ("cartpole", {"variation": "drift"}), ("acrobot", {}), ("pendulum", {})],
)
def test_step_and_maybe_reset_gives_what_envbase_gives(task, kwargs):
    """TaskEnv's fused step-and-reset against EnvBase's own step, step_mdp, reset and merge:
    the same data in every entry, over partial resets, all-done steps and none."""

    def trajectory(fused: bool) -> list[TensorDict]:
        env = make_env(task, batch_size=(16,), **kwargs)
        torch.manual_seed(0)
        td, out = env.reset(), []
        for t in range(40):
            td["action"] = env.action_spec.rand()
            if t % 10 == 9:  # every env done at once: EnvBase updates instead of merging
                td["state"] = torch.full_like(td["state"], float("nan"))
            stepped, td = (env.step_and_maybe_reset(td) if fused
                           else EnvBase._step_and_maybe_reset(env, td))
            out += [stepped.clone(), td.clone()]
        return out

    fused, generic = trajectory(True), trajectory(False)
    resets = sum(int(s["next", "done"].sum()) for s in generic[::2])
    all_done = 4 * 16
    # CartPole's random pushes also end episodes one by one: partial resets
    assert resets > all_done if task == "cartpole" else resets >= all_done
    for a, b in zip(fused, generic):
        assert set(a.keys(True, True)) == set(b.keys(True, True))
        for key in b.keys(True, True):
            torch.testing.assert_close(a[key], b[key], rtol=0, atol=0, equal_nan=True, msg=str(key))


# -- collectors and transforms --------------------------------------------------------------


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("K", [None, 3])
@pytest.mark.parametrize("random_policy", [False, True])
def test_collector_with_step_counter_and_reward_sum(task, K, random_policy):
    B, T, max_steps = 4, 25, 10
    env = TransformedEnv(
        make_env(task, batch_size=(B,), num_realizations=K),
        Compose(StepCounter(max_steps=max_steps), RewardSum()),
    )
    policy = RandomPolicy(env.action_spec) if random_policy else None
    collector = Collector(
        env,
        policy=policy,
        frames_per_batch=B * T,
        total_frames=2 * B * T,
        auto_register_policy_transforms=False,
    )
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 2
    for data in batches:
        assert data.batch_size == (B, T)
        nxt = data["next"]
        assert torch.equal(nxt["step_count"], nxt["t"])
        assert (nxt["step_count"] <= max_steps).all()
        assert torch.equal(nxt["truncated"], nxt["step_count"] == max_steps)
        first = data["step_count"] == 0
        previous = torch.cat(
            (torch.zeros_like(nxt["episode_reward"][:, :1]), nxt["episode_reward"][:, :-1]), 1
        )
        expected = torch.where(first, nxt["reward"], previous + nxt["reward"])
        torch.testing.assert_close(nxt["episode_reward"][:, 1:], expected[:, 1:])
        if K is not None:
            assert nxt["realizations", "state"].shape == (B, T, K, env.base_env.task.state_dim)
    assert batches[1]["step_count"].max() > 0  # the second batch continues the episodes


# -- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"num_realizations": 0}, r"num_realizations \(K\) must be an int >= 1, got 0"),
        ({"num_realizations": -2}, r"num_realizations \(K\) must be an int >= 1, got -2"),
        ({"num_realizations": 2.0}, r"num_realizations \(K\) must be an int >= 1, got 2.0"),
        (
            {"variation": "sudden"},
            r"variation must be one of \('static', 'drift', 'abrupt', 'mixed'\), got 'sudden'",
        ),
        ({"batch_size": (2, 3)}, r"batch_size must be \(\) or \(B,\) with B >= 1, got \(2, 3\)"),
        (
            {"dtype": torch.float16},
            "dtype must be torch.float32 or torch.float64, got torch.float16",
        ),
        ({"drift_std": -0.1}, "drift_std must be a finite number >= 0.0, got -0.1"),
        ({"drift_std": float("nan")}, "drift_std must be a finite number >= 0.0, got nan"),
        ({"drift_std": float("inf")}, "drift_std must be a finite number >= 0.0, got inf"),
        ({"change_step": -1}, "change_step must be an int >= 0, got -1"),
        ({"change_step": 2.5}, "change_step must be an int >= 0, got 2.5"),
    ],
)
def test_bad_construction_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_env("cartpole", **kwargs)


def test_an_uncertainty_lacking_parameters_is_rejected():
    phi = Pendulum().default_uncertainty()
    with pytest.raises(ValueError, match=r"lacks parameters \['masscart'"):
        ProbabilisticEnv(CartPole(), phi)


@pytest.mark.parametrize("batch, wrong", [((4,), (2,)), ((4,), ()), ((), (3,))])
def test_a_tensordict_of_the_wrong_batch_is_rejected(batch, wrong):
    env = make_env("cartpole", batch_size=batch)
    other = make_env("cartpole", batch_size=wrong)
    bad = other.reset()
    bad["action"] = other.action_spec.rand()
    match = re.escape(f"shape==env.batch_size, got {torch.Size(wrong)} and {torch.Size(batch)}")
    with pytest.raises(RuntimeError, match=match):
        env.step(bad)
    with pytest.raises(RuntimeError, match=match):
        env.reset(bad)


@pytest.mark.parametrize(
    "task, action, match",
    [
        (
            "cartpole",
            torch.zeros(4, 3, dtype=torch.int64),
            r"one-hot of shape \[\*batch, 2\], got a torch.int64 tensor of shape \(4, 3\)",
        ),
        (
            "cartpole",
            torch.ones(4, 1, dtype=torch.int64),
            r"one-hot of shape \[\*batch, 2\], got a torch.int64 tensor of shape \(4, 1\)",
        ),
        (
            "pendulum",
            torch.zeros(4, 2),
            r"float tensor of shape \[\*batch, 1\], got a torch.float32 tensor of shape \(4, 2\)",
        ),
        (
            "pendulum",
            torch.zeros(4, 1, dtype=torch.int64),
            r"float tensor of shape \[\*batch, 1\], got a torch.int64 tensor",
        ),
    ],
)
def test_a_bad_action_is_rejected(task, action, match):
    env = make_env(task, batch_size=(4,))
    td = env.reset()
    td["action"] = action
    with pytest.raises(ValueError, match=match):
        env.step(td)


@pytest.mark.parametrize("task", TASKS)
def test_a_state_of_the_wrong_size_or_dtype_is_rejected(task):
    env = make_env(task, batch_size=(4,))
    d = env.task.state_dim
    td = env.reset()
    td["action"] = env.action_spec.rand()
    names = ", ".join(env.task.state_names)
    match = rf"state of {task} must have shape \[\*batch, {d}\] \({names}\), got \(4, {d + 1}\)"
    with pytest.raises(ValueError, match=match):
        env.step(td.clone().set("state", torch.zeros(4, d + 1)))
    with pytest.raises(ValueError, match=rf"state given to reset\(set_state=True\) of {task} must have shape"):
        env.reset(TensorDict(state=torch.zeros(4, d + 1), batch_size=(4,)), set_state=True)
    with pytest.raises(
        TypeError,
        match=rf"floating-point tensor, got a torch.int64 tensor of shape \(4, {d}\)",
    ):
        env.step(td.clone().set("state", torch.zeros(4, d, dtype=torch.int64)))


def test_realization_spread_draws_the_realizations_around_the_episode_phi():
    task = Pendulum()
    base = task.default_uncertainty()
    noiseless = base.replace(**{n: Fixed(0.0) for n in base.select(Kind.CONTROL, Kind.OBSERVATION).names})
    td = None
    spreads = {}
    for spread in (None, 0.0, 0.1):
        env = ProbabilisticEnv(
            task,
            noiseless,
            batch_size=(16,),
            num_realizations=32,
            realization_spread=spread,
            seed=0,
        )
        td = env.rand_step(env.reset())
        own = td["next", "state"].unsqueeze(-2)
        spreads[spread] = (td["next", "realizations", "state"] - own).abs().amax().item()
    assert spreads[0.0] == 0.0  # the episode's own plant, no noise: every realization is its own
    assert 0 < spreads[0.1] < spreads[None]


def test_realization_spread_is_checked():
    for bad in (-0.1, float("nan"), float("inf"), "wide", True):
        with pytest.raises(ValueError, match="realization_spread"):
            ProbabilisticEnv(Pendulum(), batch_size=(2,), num_realizations=4, realization_spread=bad)
    with pytest.raises(ValueError, match="hold_realizations"):
        ProbabilisticEnv(
            Pendulum(),
            batch_size=(2,),
            num_realizations=4,
            realization_spread=0.1,
            hold_realizations=True,
        )


# -- bad input at the env's boundaries (issue 13) ---------------------------------------------


def test_reset_rejects_negated_or_nonfinite_params():
    env = make_env("pendulum", batch_size=(3,))
    params = env.uncertainty.select("physical", "environmental").nominal((3,))
    params["l"] = -params["l"]
    with pytest.raises(ValueError, match=r"reset params 'l' of pendulum must be finite and > 0, got \[-1.0"):
        env.reset(TensorDict(params=params, batch_size=(3,)))
    params["l"] = torch.tensor([1.0, float("nan"), 1.0])
    with pytest.raises(ValueError, match=r"'l' of pendulum must be finite and > 0, got \[nan\]"):
        env.reset(TensorDict(params=params, batch_size=(3,)))


@pytest.mark.parametrize("task", TASKS)
def test_reset_rejects_a_nonfinite_state_to_set(task):
    env = make_env(task, batch_size=(2,))
    state = torch.zeros(2, env.task.state_dim)
    state[1, 0] = float("nan")
    with pytest.raises(ValueError, match=r"state given to reset\(set_state=True\) must be finite, got \[nan\]"):
        env.reset(TensorDict(state=state, batch_size=(2,)), set_state=True)


def test_step_before_reset_says_what_is_missing():
    env = make_env("cartpole", batch_size=(2,))
    td = TensorDict(action=fixed_action(env), batch_size=(2,))
    with pytest.raises(KeyError, match=r"missing \['state', 'params', 't'\]: step the tensordict reset"):
        env.step(td)


@pytest.mark.parametrize("batch_size", [(0,), (-1,)])
def test_an_empty_or_negative_batch_is_rejected(batch_size):
    with pytest.raises(ValueError, match=rf"B >= 1, got \({batch_size[0]},\)"):
        make_env("pendulum", batch_size=batch_size)


def test_a_nan_state_is_never_reliable_on_the_exact_env():
    from torchrl_prorl.transforms import ReliabilityTransform

    env = make_env("cartpole", batch_size=(2,), num_realizations=8)
    env = TransformedEnv(env, ReliabilityTransform(1.0, next_state="env"))
    td = env.reset()
    td["state"][0] = float("nan")  # a state reached by stepping a NaN in (today: reward 1, alive)
    td["action"] = fixed_action(env)
    nxt = env.step(td)["next"]
    assert nxt["terminated"][:, 0].tolist() == [True, False]
    assert nxt["reward"][0].item() == 0.0 and nxt["task_reward"][0].item() == 0.0


@pytest.mark.parametrize("batch", [(), (2,)])
def test_mixed_needs_a_batch_of_three_rows(batch):
    with pytest.raises(ValueError, match=rf"variation='mixed' .* B >= 3, got {re.escape(str(tuple(batch)))}"):
        make_env("pendulum", batch_size=batch, variation="mixed")


def test_the_realizations_follow_the_moving_phi():
    """Under drift the step's φ moves and is what the env writes under "params" (the UP-OSI
    estimator's target); realization_spread=0 realizes exactly that φ at every step."""
    task = Pendulum()
    phi = task.default_uncertainty().replace(**{task.control_noise: Fixed(0.0)})
    env = ProbabilisticEnv(task, phi, batch_size=(4,), num_realizations=3, variation="drift",
                           drift_std=0.5, realization_spread=0.0, seed=0)
    td = env.rollout(5, break_when_any_done=False)
    m = td["next", "params", "m"]
    assert (m[:, 1:] != m[:, :-1]).all()  # φ moved at every step
    state = td["state"][:, :, None].expand(-1, -1, 3, -1)
    action = td["action"][:, :, None].expand(-1, -1, 3, -1)
    params = td["next", "params"][:, :, None].expand(4, 5, 3)
    exact, _ = task.transition(state, task.control(action, torch.zeros(4, 5, 3, 1)), params)
    assert torch.allclose(td["next", "realizations", "state"], exact, atol=1e-6)
    assert torch.allclose(td["next", "state"], exact[:, :, 0], atol=1e-6)
