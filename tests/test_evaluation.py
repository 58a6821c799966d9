import json
import math
import warnings

import pytest
import torch
from scipy.stats import binom
from tensordict import TensorDict
from tensordict.nn import TensorDictModule, TensorDictModuleBase
from torch import nn

from torchrl_prorl.controllers import lqr_policy, swing_up_policy
from torchrl_prorl.evaluation import (
    Episodes,
    clopper_pearson_lower,
    default_maps,
    first_max_step,
    plot_returns,
    plot_reward_map,
    plot_stabilisation,
    reward_map,
    run_checks,
    run_episodes,
    run_gym_episodes,
    score_policy,
    stabilise_step,
    success,
    summarize,
    summarize_checks,
    time_to_stabilise,
    validate,
)
from torchrl_prorl.tasks import Acrobot, CartPole, Pendulum
from torchrl_prorl.uncertainty import Fixed, Kind


class CartPoleFeedback(nn.Module):
    """Pushes right when ``gain · (x, x_dot, theta, theta_dot) > 0``; one-hot actions."""

    def __init__(self, gain):
        super().__init__()
        self.register_buffer("gain", torch.tensor(gain))

    def forward(self, obs):
        right = obs @ self.gain.to(obs.dtype) > 0
        return torch.stack([~right, right], -1).long()


class PendulumSwingUp(nn.Module):
    """Energy pumping towards the upright energy, PD within 0.4 rad of the top, saturated."""

    def forward(self, obs):
        cos, sin, speed = obs.unbind(-1)
        a = 15.0  # 3 g / (2 l) at nominal physics
        energy = 0.5 * speed**2 + a * cos
        pump = (0.5 * (a - energy) * speed).clamp(-2, 2)
        pd = (-(10 * torch.atan2(sin, cos) + 2 * speed)).clamp(-2, 2)
        return torch.where(cos > math.cos(0.4), pd, pump).unsqueeze(-1)


class Constant(nn.Module):
    def __init__(self, action):
        super().__init__()
        self.register_buffer("action", torch.tensor(action))

    def forward(self, obs):
        return self.action.expand(*obs.shape[:-1], -1)


def policy(module):
    return TensorDictModule(module, ["observation"], ["action"])


GOOD_CARTPOLE = policy(CartPoleFeedback([0.02, 0.1, 1.0, 0.3]))
WEAK_CARTPOLE = policy(CartPoleFeedback([0.0, 0.0, 1.0, 0.0]))  # fails at varied steps
PUSH_RIGHT = policy(Constant([0, 1]))
SWING_UP = policy(PendulumSwingUp())
IDLE = policy(Constant([0.0]))
FULL_TORQUE = policy(Constant([2.0]))


def nominal_physics(task):
    phi = task.default_uncertainty()
    return phi.replace(**{n: Fixed(phi[n].distribution.nominal) for n in task.physics_parameters})


def without_noise(task):
    phi = task.default_uncertainty()
    noises = phi.select(Kind.OBSERVATION, Kind.CONTROL).names
    return phi.replace(**{n: Fixed(0.0) for n in noises})


# -- episodes and success ----------------------------------------------------------------------


def test_cartpole_controllers_under_phi():
    task = CartPole()
    good = summarize(run_episodes(GOOD_CARTPOLE, task, episodes=1000), task)
    assert good["success_rate"] >= 0.95
    assert good["return_p5"] >= 195
    assert good["episodes"] == 1000 and good["transitions"] <= 1000 * 200
    bad = summarize(run_episodes(PUSH_RIGHT, task, episodes=200), task)
    assert bad["success_rate"] == 0.0 and bad["success_lower"] == 0.0
    assert bad["return_max"] < 195
    assert bad["transitions"] == pytest.approx(200 * bad["length_mean"])


def test_pendulum_controllers():
    task = Pendulum()
    good = run_episodes(SWING_UP, task, nominal_physics(task), episodes=200)
    summary = summarize(good, task)
    assert summary["success_rate"] >= 0.95
    assert summary["stabilise_step_median"] < 100
    assert summary["length_mean"] == 200
    for bad in (IDLE, FULL_TORQUE):
        assert summarize(run_episodes(bad, task, episodes=100), task)["success_rate"] == 0.0


def test_returns_are_masked_after_termination():
    task = CartPole()
    result = run_episodes(PUSH_RIGHT, task, episodes=64, seed=1)
    failed = task.terminated(result.states)[..., 0]
    assert failed.any(-1).all()
    first = failed.int().argmax(-1)  # the step whose reached state fails, counted from 0
    # the k-th step (from 1) fails: length k, return k - 1 (the failure state earns 0)
    assert torch.equal(result.lengths, first + 1)
    assert torch.equal(result.returns, first.float())
    steps = torch.arange(result.horizon)
    assert torch.equal(result.alive, steps <= first[:, None])
    assert (result.rewards[steps >= first[:, None]] == 0).all()
    for i, k in enumerate(first.tolist()):
        assert (result.states[i, k:] == result.states[i, k]).all()


def test_batch_equals_one_by_one():
    task = CartPole()
    phi = without_noise(task)
    batch = run_episodes(WEAK_CARTPOLE, task, phi, episodes=10, seed=3, dtype=torch.float64)
    assert batch.returns.unique().numel() > 1
    for i in range(10):
        one = run_episodes(
            WEAK_CARTPOLE,
            task,
            phi,
            episodes=1,
            seed=100 + i,
            params=batch.params[i : i + 1],
            initial_state=batch.initial_state[i : i + 1],
            dtype=torch.float64,
        )
        assert torch.equal(one.params["masspole"], batch.params["masspole"][i : i + 1])
        assert one.returns.item() == batch.returns[i].item()
        torch.testing.assert_close(one.states[0], batch.states[i], rtol=0, atol=1e-9)


def test_seed_and_params_reproduce():
    task = CartPole()
    a = run_episodes(WEAK_CARTPOLE, task, episodes=50, seed=7)
    b = run_episodes(WEAK_CARTPOLE, task, episodes=50, seed=7)
    c = run_episodes(WEAK_CARTPOLE, task, episodes=50, seed=8)
    assert torch.equal(a.returns, b.returns) and torch.equal(a.states, b.states)
    assert not torch.equal(a.params["masscart"], c.params["masscart"])
    given = run_episodes(WEAK_CARTPOLE, task, episodes=50, seed=8, params=a.params)
    assert torch.equal(given.params["masscart"], a.params["masscart"])


def test_time_variation_reaches_the_episodes():
    task = CartPole()
    record = ("state", "params")
    drift = run_episodes(GOOD_CARTPOLE, task, episodes=8, variation="drift", record=record)
    masscart = drift.trajectory["params", "masscart"]
    assert (masscart[:, 1:] != masscart[:, :-1]).any(-1).all()
    abrupt = run_episodes(
        GOOD_CARTPOLE, task, episodes=8, variation="abrupt", record=record, change_step=50
    )
    masscart = abrupt.trajectory["params", "masscart"]
    changes = (masscart[:, 1:] != masscart[:, :-1]).nonzero()[:, 1]
    assert changes.numel() > 0 and (changes == 49).all()


def test_run_episodes_rejects_bad_arguments():
    task = CartPole()
    with pytest.raises(ValueError, match="variation"):
        run_episodes(GOOD_CARTPOLE, task, episodes=2, variation="sudden")
    with pytest.raises(ValueError, match="params lacks"):
        params = TensorDict(masscart=torch.ones(2), batch_size=[2])
        run_episodes(GOOD_CARTPOLE, task, episodes=2, params=params)
    with pytest.raises(ValueError, match="batch_size"):
        params = task.default_uncertainty().nominal((3,))
        run_episodes(GOOD_CARTPOLE, task, episodes=2, params=params)
    with pytest.raises(ValueError, match="'state'"):
        run_episodes(GOOD_CARTPOLE, task, episodes=2, record=("observation",))
    with pytest.raises(ValueError, match="'velocity'"):
        run_episodes(GOOD_CARTPOLE, task, episodes=2, horizon=3, record=("state", "velocity"))
    with pytest.raises(ValueError, match="episodes"):
        run_episodes(GOOD_CARTPOLE, task, episodes=0)


# -- Pendulum's time to stabilise ----------------------------------------------------------------


def test_stabilise_and_first_max_step_on_synthetic_trajectories():
    T = 200
    theta = torch.full((5, T), 0.02)
    theta[1, :37] = 1.0  # upright from step 37
    theta[1, 20] = 0.05
    theta[2, -1] = -0.2  # the last step is out
    theta[3] = 3.0  # never upright
    theta[4] = 2 * math.pi - 0.05  # upright once wrapped
    assert stabilise_step(theta).tolist() == [0, 37, T, T, 0]
    rewards = torch.tensor([[-3.0, -1.0, -2.0, -1.0], [-0.5, -0.6, -0.7, -0.8]])
    assert first_max_step(rewards).tolist() == [1, 0]


def synthetic_pendulum(stabilise):
    E, T = len(stabilise), 200
    theta = torch.full((E, T), 0.01)
    for i, s in enumerate(stabilise):
        theta[i, :s] = 1.0
    rewards = -theta**2
    states = torch.stack([theta, torch.zeros_like(theta)], -1)
    return Episodes(
        returns=rewards.sum(-1),
        lengths=torch.full((E,), T),
        rewards=rewards,
        alive=torch.ones(E, T, dtype=torch.bool),
        trajectory=TensorDict(state=states, batch_size=[E, T]),
        params=Pendulum().default_uncertainty().nominal((E,)),
        initial_state=states[:, 0],
    )


def test_pendulum_success_and_summary_on_synthetic_trajectories():
    task = Pendulum()
    result = synthetic_pendulum([0, 100, 101, 200])
    assert success(result, task).tolist() == [True, True, False, False]
    first_max, stabilise = time_to_stabilise(result, task)
    assert stabilise.tolist() == [0, 100, 101, 200]
    assert first_max.tolist() == [0, 100, 101, 0]
    summary = summarize(result, task)
    assert summary["success_rate"] == 0.5
    assert summary["stabilise_step_mean"] == pytest.approx(100.25)
    assert summary["stabilise_step_median"] == pytest.approx(100.5)
    assert summary["stabilise_step_p95"] == pytest.approx(101 + 0.85 * 99)
    with pytest.raises(ValueError, match="'cartpole' has none"):
        time_to_stabilise(result, CartPole())


# -- gymnasium -----------------------------------------------------------------------------------


def test_gymnasium_matches_the_exact_env():
    pytest.importorskip(
        "torchrl_prorl.envs.gym_bridge", reason="envs/gym_bridge.py (make_gym_env) is missing"
    )
    for task, controller, horizon in (
        (CartPole(), WEAK_CARTPOLE, 200),
        (CartPole(), GOOD_CARTPOLE, 200),
        (Pendulum(), SWING_UP, 100),
    ):
        phi = without_noise(task)
        gym = run_gym_episodes(controller, task, phi, episodes=3, horizon=horizon, seed=5)
        exact = run_episodes(
            controller,
            task,
            phi,
            episodes=3,
            horizon=horizon,
            params=gym.params,
            initial_state=gym.initial_state,
            dtype=torch.float64,  # gymnasium's precision
        )
        assert torch.equal(gym.lengths, exact.lengths)
        torch.testing.assert_close(gym.returns, exact.returns.float(), rtol=1e-5, atol=1e-4)
        torch.testing.assert_close(gym.states, exact.states, rtol=0, atol=1e-6)
        torch.testing.assert_close(gym.rewards, exact.rewards.float(), rtol=0, atol=1e-5)
    with warnings.catch_warnings():
        # gymnasium warns on a step after termination: an ended episode is not stepped again
        warnings.simplefilter("error")
        noisy = run_gym_episodes(PUSH_RIGHT, CartPole(), episodes=4, seed=2)
    exact = run_episodes(PUSH_RIGHT, CartPole(), episodes=4, seed=2)
    assert torch.equal(noisy.params["pole_length"], exact.params["pole_length"])
    assert torch.equal(noisy.initial_state, exact.initial_state)
    # every episode fails early: the steps after the last one are masked, not cut
    assert noisy.rewards.shape == (4, 200) and bool((noisy.lengths < 100).all())
    assert torch.equal(noisy.returns, noisy.lengths.float() - 1)
    assert summarize(noisy, CartPole())["success_rate"] == 0.0
    with pytest.raises(ValueError, match="record keys \\['params'\\] are not recorded on gym"):
        run_gym_episodes(PUSH_RIGHT, CartPole(), episodes=2, record=("state", "params"))


class Alternate(TensorDictModuleBase):
    """Pushes right, left, right, ...: the side pushed last is a state carried between steps."""

    in_keys = ["observation", "is_init", "side"]
    out_keys = ["action", ("next", "side")]

    def forward(self, td):
        previous = td.get("side", None)
        right = td["is_init"].clone() if previous is None else td["is_init"] | ~previous
        td["action"] = torch.cat([~right, right], -1).long()
        td["next", "side"] = right
        return td


def test_gym_episodes_carry_a_recurrent_state():
    record = ("state", "action")
    result = run_gym_episodes(Alternate(), CartPole(), episodes=5, seed=0, record=record)
    right = result.trajectory["action"][..., 1].bool()
    expected = (torch.arange(200) % 2 == 0).expand(5, 200)
    assert torch.equal(right[result.alive], expected[result.alive])
    assert result.lengths.min() > 2


def numpy_controller(controller, task):
    """A TorchRL controller as a gymnasium user's batched numpy policy."""

    def act(obs):
        td = TensorDict(observation=torch.as_tensor(obs), batch_size=[len(obs)])
        return task.action_spec((len(obs),)).to_numpy(controller(td)["action"])

    return act


@pytest.mark.parametrize(
    "task, controller",
    [(CartPole(), lqr_policy(CartPole())), (Pendulum(), swing_up_policy(Pendulum()))],
    ids=["cartpole-lqr", "pendulum-swing-up"],
)
def test_score_policy_reproduces_the_validation_of_the_same_controller(task, controller):
    n = 100
    scores = score_policy(
        numpy_controller(controller, task), f"torchrl_prorl/{task.gym_id}", episodes=n, batched=True
    )
    exact = summarize(run_episodes(controller, task, episodes=n, seed=0), task)
    assert scores.keys() == exact.keys() and scores["episodes"] == n
    # the same φ and initial states, other noise: within 3σ of the difference of two estimates
    p = exact["success_rate"]
    assert abs(scores["success_rate"] - p) <= 3 * math.sqrt(2 * p * (1 - p) / n) + 1 / n
    assert scores["success_lower"] == clopper_pearson_lower(round(n * scores["success_rate"]), n)
    spread = 3 * math.sqrt(2 / n) * max(exact["return_std"], 1.0)
    assert abs(scores["return_mean"] - exact["return_mean"]) <= spread
    if isinstance(task, Pendulum):
        assert 0.5 < scores["success_rate"] < 1  # a figure that can move
        assert abs(scores["stabilise_step_median"] - exact["stabilise_step_median"]) <= 10


def test_score_policy_one_observation_at_a_time_equals_batched():
    task = Pendulum()
    batched = numpy_controller(SWING_UP, task)
    env_id, kwargs = "torchrl_prorl/Pendulum-v1", {"episodes": 6, "horizon": 40, "seed": 3}
    one = score_policy(lambda obs: batched(obs[None])[0], env_id, variation="drift", **kwargs)
    assert one == score_policy(batched, env_id, batched=True, variation="drift", **kwargs)
    assert one != score_policy(batched, env_id, batched=True, **kwargs)  # static
    with pytest.raises(ValueError, match=r"env_id must be one of \[.*'torchrl_prorl/CartPole-v1'"):
        score_policy(batched, "Pendulum-v1")


# -- validate ------------------------------------------------------------------------------------


def test_validate_keys_certificate_and_transitions():
    task = CartPole()
    checks = [("static", 10), ("static", 40), ("drift", 40), ("abrupt", 40)]
    metrics = validate(WEAK_CARTPOLE, task, checks=checks, gym_episodes=0)
    json.dumps(metrics)
    assert all(isinstance(v, (int, float)) for v in metrics.values())
    prefixes = ["static_10", "static_40", "drift_40", "abrupt_40"]
    for prefix in prefixes:
        for key in ("success_rate", "return_mean", "return_p5", "return_min", "episodes"):
            assert f"{prefix}/{key}" in metrics
    assert not any(k.startswith("gym_") for k in metrics)
    assert metrics["certificate/episodes"] == 40
    successes = metrics["certificate/successes"]
    assert successes == round(40 * metrics["static_40/success_rate"])
    assert metrics["certificate/reliability_lower"] == clopper_pearson_lower(successes, 40)
    assert metrics["transitions"] == sum(metrics[f"{p}/transitions"] for p in prefixes)
    assert metrics["static_10/transitions"] == 10 * metrics["static_10/length_mean"]
    with pytest.raises(ValueError, match="distinct"):
        validate(WEAK_CARTPOLE, task, checks=[("static", 5), ("static", 5)], gym_episodes=0)
    with pytest.raises(ValueError, match="static check"):
        validate(WEAK_CARTPOLE, task, checks=[("drift", 5)], gym_episodes=0)


def test_run_checks_are_the_episodes_validate_summarizes():
    task = CartPole()
    checks = [("static", 10), ("static", 40), ("drift", 40)]
    results = run_checks(WEAK_CARTPOLE, task, checks=checks, gym_episodes=6, seed=5)
    assert list(results) == ["static_10", "static_40", "drift_40", "gym_6"]
    # the i-th check is run_episodes with seed + i: what a recipe plots is the check it scored
    again = run_episodes(WEAK_CARTPOLE, task, episodes=40, seed=6)
    assert torch.equal(results["static_40"].returns, again.returns)
    assert torch.equal(results["static_40"].params["masscart"], again.params["masscart"])
    assert not torch.equal(results["static_40"].returns, results["drift_40"].returns)
    metrics = summarize_checks(results, task)
    assert metrics == validate(WEAK_CARTPOLE, task, checks=checks, gym_episodes=6, seed=5)
    assert metrics["certificate/episodes"] == 40  # the largest static check, not the gym one
    assert metrics["static_40/success_rate"] == summarize(again, task)["success_rate"]
    with pytest.raises(ValueError, match="static check"):
        summarize_checks({"drift_40": results["drift_40"]}, task)


# -- reward maps ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cartpole_map():
    return reward_map(
        GOOD_CARTPOLE, CartPole(), "pole_length", "masspole", n=5, episodes_per_cell=3
    )


def test_reward_map_grid(cartpole_map):
    task, phi = CartPole(), CartPole().default_uncertainty()
    rmap = cartpole_map
    assert rmap.mean_return.shape == rmap.passing.shape == rmap.success_rate.shape == (5, 5)
    for name, axis in (("pole_length", rmap.x_values), ("masspole", rmap.y_values)):
        d = phi[name].distribution
        assert axis.min() >= d.low and axis.max() <= d.high
        assert axis[2].item() == pytest.approx(d.nominal)
    x_axis, y_axis, _ = phi.grid("pole_length", "masspole", 5)
    assert torch.equal(rmap.x_values, x_axis) and torch.equal(rmap.y_values, y_axis)
    assert torch.equal(rmap.params["pole_length"][:, 0], x_axis)
    for name in ("masscart", "gravity"):
        assert (rmap.params[name] == phi[name].distribution.nominal).all()
    assert torch.equal(rmap.passing, rmap.mean_return >= 195)
    assert rmap.fraction_passing == rmap.passing.double().mean().item()
    assert rmap.passing[2, 2]  # the nominal cell
    assert rmap.mean_return.unique().numel() > 1  # each cell's φ reached its episodes
    assert default_maps(task) == (("masscart", "masspole"), ("pole_length", "gravity"))
    with pytest.raises(ValueError, match="physics parameters"):
        reward_map(GOOD_CARTPOLE, task, "noise_force", "masspole", n=3)


def test_pendulum_map_passes_cells_whose_episodes_all_succeed():
    rmap = reward_map(SWING_UP, Pendulum(), *default_maps(Pendulum())[0], n=3, episodes_per_cell=2)
    assert torch.equal(rmap.passing, rmap.success_rate == 1)
    assert rmap.passing[1, 1]


# -- certificate ---------------------------------------------------------------------------------


def _lower_by_bisection(k, n, confidence):
    # the p at which k or more successes have probability 1 - confidence
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = (lo + hi) / 2
        if binom.sf(k - 1, n, mid) < 1 - confidence:
            lo = mid
        else:
            hi = mid
    return lo


@pytest.mark.parametrize(
    "k,n,confidence",
    [(1000, 1000, 0.95), (999, 1000, 0.95), (97, 100, 0.99), (1, 10, 0.9), (50, 100, 0.95)],
)
def test_clopper_pearson_lower(k, n, confidence):
    assert clopper_pearson_lower(k, n, confidence) == pytest.approx(
        _lower_by_bisection(k, n, confidence), abs=1e-10
    )


def test_clopper_pearson_edges():
    assert clopper_pearson_lower(1000, 1000) == pytest.approx(0.05 ** (1 / 1000), abs=1e-12)
    assert clopper_pearson_lower(0, 100) == 0.0
    assert clopper_pearson_lower(3, 10, 0.99) < clopper_pearson_lower(3, 10, 0.9)
    for args, match in (((1, 0), "n must"), ((11, 10), "successes"), ((1, 10, 1.0), "confidence")):
        with pytest.raises(ValueError, match=match):
            clopper_pearson_lower(*args)


# -- plots ---------------------------------------------------------------------------------------


def _is_png(path):
    data = path.read_bytes()
    return data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000


def test_plots_write_pngs(tmp_path, cartpole_map):
    pytest.importorskip("matplotlib")
    task = Pendulum()
    result = run_episodes(SWING_UP, task, episodes=20)
    cartpole = run_episodes(WEAK_CARTPOLE, CartPole(), episodes=20)
    paths = [
        plot_reward_map(cartpole_map, tmp_path / "maps" / "map.png"),
        plot_returns(result, task, tmp_path / "returns.png"),
        plot_returns(cartpole, CartPole(), tmp_path / "cp.png"),
        plot_stabilisation(result, task, tmp_path / "stabilise.png"),
    ]
    assert all(_is_png(p) for p in paths)
    with pytest.raises(ValueError, match="target set"):
        plot_stabilisation(result, CartPole(), tmp_path / "no.png")


def test_a_third_task_validates_with_its_own_success_rule():
    task = Acrobot()
    # pump energy through the actuated joint: torque along its velocity
    pump = TensorDictModule(
        lambda obs: task.action_for(torch.sign(obs[..., 5:6])), ["observation"], ["action"]
    )
    idle = TensorDictModule(
        lambda obs: task.action_for(torch.zeros_like(obs[..., :1])), ["observation"], ["action"]
    )
    metrics = validate(pump, task, checks=[("static", 40)], gym_episodes=8, horizon=300)
    assert metrics["static_40/success_rate"] > 0.8
    assert metrics["gym_8/success_rate"] > 0.5
    assert metrics["static_40/length_mean"] < 300  # episodes end at the goal
    still = run_episodes(idle, task, episodes=8, horizon=300)
    assert not success(still, task).any() and (still.lengths == 300).all()
    assert default_maps(task) == (("mass_1", "mass_2"), ("length_1", "length_2"))
    assert "stabilise_step_mean" not in summarize(still, task)  # no target set to stay in


# -- the drift curve ------------------------------------------------------------------------


def test_the_drift_curve_points_share_their_draws_and_differ_in_the_rate_of_change():
    from torchrl_prorl.evaluation import DRIFT_STDS, drift_curve, run_drift_curve

    task = Pendulum()
    policy = lqr_policy(task)
    results = run_drift_curve(policy, task, episodes=32, seed=3)
    assert list(results) == [f"drift_std_{s:g}" for s in DRIFT_STDS] + ["abrupt_at_50", "abrupt_at_150"]
    first = results["drift_std_0.05"]
    for result in results.values():  # common random numbers: the same φ and initial states
        assert torch.equal(result.initial_state, first.initial_state)
        assert torch.equal(result.params["m"], first.params["m"])
    metrics = drift_curve(policy, task, episodes=32, seed=3)
    for prefix, result in results.items():
        assert metrics[f"{prefix}/success_rate"] == summarize(result, task)["success_rate"]
    assert metrics["drift_curve/transitions"] == 6 * 32 * task.horizon


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"drift_stds": [0.1, -0.1]}, r"drift_stds must be a finite number > 0.0, got -0.1"),
        ({"drift_stds": [float("nan")]}, r"drift_stds must be a finite number > 0.0, got nan"),
        ({"drift_stds": [0.0]}, r"drift_stds must be a finite number > 0.0, got 0.0"),
        ({"change_steps": [50, 200]}, r"change_steps must be < horizon \(200\).* got \[200\]"),
        ({"change_steps": [0]}, r"change_steps must be an int >= 1, got 0"),
        ({"drift_stds": [0.1, 0.1]}, r"drift_stds and change_steps must be distinct"),
    ],
)
def test_a_drift_curve_that_cannot_be_drawn_is_refused_before_any_episode(kwargs, match):
    from torchrl_prorl.evaluation import run_drift_curve

    def never_called(td):
        raise AssertionError("an episode ran")

    with pytest.raises(ValueError, match=match):
        run_drift_curve(never_called, Pendulum(), episodes=4, **kwargs)
