"""The gymnasium bridge: φ, control noise, observation noise and time variation on gymnasium."""
import importlib.util
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from torchrl.envs import GymEnv
from torchrl.envs.utils import check_env_specs

from torchrl_prorl.envs import ProbabilisticEnv
from torchrl_prorl.envs.gym_bridge import GYM_IDS, UncertainPhysics, make_gym_env, step_batch
from torchrl_prorl.tasks import Acrobot, CartPole, Pendulum, angle_normalize, make_task
from torchrl_prorl.tasks.registry import EXTRA_TASKS
from torchrl_prorl.uncertainty import Fixed

TASKS = [CartPole(), Pendulum(), Acrobot()]
ids = lambda t: t.name  # noqa: E731


def _random_actions(env, n, seed=0):
    env.action_space.seed(seed)
    return [env.action_space.sample() for _ in range(n)]


def _noise_free(task):
    phi = task.default_uncertainty().fixed_at_nominal()
    noises = [task.control_noise, *filter(None, task.observation_noise)]
    return phi.replace(**{n: Fixed(0.0) for n in noises})


def _unwrapped_params(task, env):
    """φ read back from gymnasium's attributes, and the derived attributes it must imply."""
    u = env.unwrapped
    if hasattr(task, "model_parameters"):  # a MuJoCo task: φ read back from the model
        m = u.model
        read = {
            "body_mass": lambda t: m.body(t).mass[0],
            "dof_damping": lambda t: m.joint(t).damping[0],
            "geom_friction": lambda t: m.geom(t).friction[0],
            "actuator_gear": lambda t: m.actuator(t).gear[0],
        }
        return {
            p.name: float(np.linalg.norm(m.opt.gravity)) if p.field == "gravity"
            else float(read[p.field](p.targets[0]))
            for p in task.model_parameters
        }
    if isinstance(task, CartPole):
        assert u.total_mass == u.masscart + u.masspole
        assert u.polemass_length == u.masspole * u.length
        return dict(
            masscart=u.masscart, masspole=u.masspole, pole_length=2 * u.length, gravity=u.gravity
        )
    if isinstance(task, Acrobot):
        assert u.LINK_COM_POS_1 == u.LINK_LENGTH_1 / 2 and u.LINK_COM_POS_2 == u.LINK_LENGTH_2 / 2
        return dict(
            mass_1=u.LINK_MASS_1, mass_2=u.LINK_MASS_2,
            length_1=u.LINK_LENGTH_1, length_2=u.LINK_LENGTH_2,
        )
    return dict(m=u.m, l=u.l, g=u.g)


@pytest.mark.parametrize("task", TASKS, ids=ids)
def test_reset_applies_drawn_params(task):
    env = UncertainPhysics(gym.make(task.gym_id), task, seed=0)
    phi = env.uncertainty
    drawn = []
    for i in range(20):
        _, info = env.reset(seed=i)
        assert info["params"] == _unwrapped_params(task, env)
        for n, v in info["params"].items():
            assert phi[n].distribution.low <= v <= phi[n].distribution.high
        drawn.append(info["params"])
        _, _, _, _, info = env.step(env.action_space.sample())
        assert info["params"] == drawn[-1]  # static: φ holds within the episode
    for n in task.physics_parameters:
        assert len({p[n] for p in drawn}) == len(drawn), f"{n} was not redrawn at each reset"


@pytest.mark.parametrize("task", TASKS, ids=ids)
def test_noise_free_nominal_rollout_equals_gymnasium(task):
    bridge = UncertainPhysics(gym.make(task.gym_id), task, _noise_free(task), seed=0)
    plain = gym.make(task.gym_id)
    obs_b, info = bridge.reset(seed=3)
    obs_p, _ = plain.reset(seed=3)
    np.testing.assert_array_equal(info["state"], plain.unwrapped.state)
    np.testing.assert_allclose(obs_b, obs_p, rtol=0, atol=1e-7)
    steps = 0
    for action in _random_actions(plain, 60):
        obs_b, r_b, term_b, trunc_b, info = bridge.step(action)
        # the bridge applies the control in float64, as the torch physics do; given a float32
        # torque, gymnasium would round its torque term to float32 (NumPy 2 promotion)
        if not task.discrete:
            action = np.asarray(action, dtype=np.float64)
        obs_p, r_p, term_p, trunc_p, _ = plain.step(action)
        np.testing.assert_array_equal(info["state"], plain.unwrapped.state)
        np.testing.assert_allclose(obs_b, obs_p, rtol=0, atol=1e-6)
        assert (r_b, term_b, trunc_b) == (r_p, term_p, trunc_p)
        steps += 1
        if term_p:
            break
    assert steps > 5


@pytest.mark.parametrize("task", TASKS, ids=ids)
def test_noise_has_configured_std(task):
    env = UncertainPhysics(gym.make(task.gym_id), task, seed=0)
    obs, info = env.reset(seed=0)
    measured, control = [], []
    for action in _random_actions(env, 1500):
        measured.append(_measured(task, obs) - info["state"])
        obs, _, terminated, truncated, info = env.step(action)
        control.append(info["control"] - _clean_control(task, action))
        if terminated or truncated:
            obs, info = env.reset()
    measured = np.stack(measured)
    measured[:, task.angle_dims] = angle_normalize(torch.as_tensor(measured[:, task.angle_dims]))
    samples = dict(zip(task.observation_noise, measured.T))
    samples[task.control_noise] = np.array(control)
    for name, x in samples.items():
        std, n = env.uncertainty[name].distribution.std, len(x)
        # the sample std's relative standard error is 1/sqrt(2n), the mean's std/sqrt(n): 5σ
        assert abs(x.std() / std - 1) < 5 / math.sqrt(2 * n), name
        assert abs(x.mean()) < 5 * std / math.sqrt(n), name


def _measured(task, obs):
    """The noisy state behind an observation."""
    return task.estimate_state(torch.as_tensor(obs, dtype=torch.float64)).numpy()


def _clean_control(task, action):
    # sampled from the action space: within the control limits
    return float(task.control(task.action_from_gym(action), torch.zeros(1, dtype=torch.float64)))


@pytest.mark.parametrize("task", TASKS[:2], ids=ids)
def test_noisy_control_is_what_gymnasium_applies(task):
    phi = _noise_free(task).replace(**{task.control_noise: Fixed(0.5)})
    env = UncertainPhysics(gym.make(task.gym_id), task, phi, seed=0)
    plain = gym.make(task.gym_id).unwrapped
    plain.reset(seed=0)
    state = np.array(task.state_low) / 4
    action = 0 if task.discrete else np.array([-1.0], dtype=np.float32)
    expected = -task.force_mag + 0.5 if task.discrete else -0.5
    env.reset(options={"state": state})
    _, _, _, _, info = env.step(action)
    assert info["control"] == expected
    if task.discrete:  # gymnasium pushes with -force_mag for action 0
        plain.force_mag = -expected
        plain.state = state.copy()
        plain.step(0)
    else:
        plain.state = state.copy()
        plain.step(np.array([expected]))
    np.testing.assert_array_equal(info["state"], plain.state)


def test_drift_moves_params_like_a_clipped_random_walk():
    task = Pendulum()
    nominal = dict(m=1.0, l=1.0, g=10.0)
    env = UncertainPhysics(gym.make(task.gym_id), task, variation="drift", drift_std=0.05, seed=0)
    _, info = env.reset(seed=0, options={"params": nominal})
    path = [info["params"]]
    for action in _random_actions(env, 199):
        _, _, _, _, info = env.step(action)
        path.append(info["params"])
        assert info["params"] == _unwrapped_params(task, env)
    for n in task.physics_parameters:
        steps = np.diff([p[n] for p in path])
        assert (steps != 0).all(), n
        std = 0.05 * env.uncertainty[n].distribution.std
        assert abs(steps.std() / std - 1) < 5 / math.sqrt(2 * len(steps)), n

    wild = UncertainPhysics(gym.make(task.gym_id), task, variation="drift", drift_std=3.0, seed=0)
    wild.reset(seed=0)
    values = []
    for action in _random_actions(wild, 150):
        params = wild.step(action)[-1]["params"]
        values.append([params[n] for n in task.physics_parameters])
    values = np.array(values)
    dists = [wild.uncertainty[n].distribution for n in task.physics_parameters]
    low, high = np.array([d.low for d in dists]), np.array([d.high for d in dists])
    assert ((values >= low) & (values <= high)).all()
    assert ((values == low) | (values == high)).any()  # the walk was clipped, not just lucky


def test_abrupt_changes_params_once_at_change_step_like_the_torch_env():
    task, change_step = Pendulum(), 4
    env = UncertainPhysics(
        gym.make(task.gym_id), task, variation="abrupt", change_step=change_step, seed=0
    )
    _, info = env.reset(seed=0)
    path = [info["params"]]
    for action in _random_actions(env, 8):
        path.append(env.step(action)[-1]["params"])
    changed = [i for i in range(8) if path[i + 1] != path[i]]
    assert all(path[change_step + 1][n] != path[0][n] for n in task.physics_parameters)
    assert path[-1] == _unwrapped_params(task, env)

    td = ProbabilisticEnv(task, variation="abrupt", change_step=change_step, seed=0).rollout(8)
    g = torch.cat([td["params", "g"][:1], td["next", "params", "g"]])
    assert changed == [i for i in range(8) if g[i + 1] != g[i]] == [change_step]


@pytest.mark.parametrize("task", TASKS, ids=ids)
def test_same_seed_same_draws(task):
    start = np.zeros(task.state_dim)

    def run(seed, reset_seed=None):
        env = UncertainPhysics(gym.make(task.gym_id), task, variation="drift", seed=seed)
        obs, info = env.reset(seed=reset_seed, options={"state": start})
        out = [obs, list(info["params"].values())]
        for action in _random_actions(env, 5):
            obs, _, _, _, info = env.step(action)
            out += [obs, list(info["params"].values()), info["control"]]
        return np.concatenate([np.ravel(x) for x in out])

    np.testing.assert_array_equal(run(1), run(1))
    assert not np.array_equal(run(1), run(2))
    # reset(seed=...) reseeds the draws whatever the constructor's seed
    np.testing.assert_array_equal(run(1, reset_seed=7), run(2, reset_seed=7))
    assert not np.array_equal(run(1, reset_seed=7), run(1, reset_seed=8))


@pytest.mark.parametrize("task", TASKS, ids=ids)
def test_make_gym_env_drives_like_gym_env(task):
    env = make_gym_env(task, seed=0)
    check_env_specs(env)
    assert env.action_spec == GymEnv(task.gym_id).action_spec
    td = env.reset(options={"params": dict.fromkeys(task.physics_parameters, 1.0)})
    assert td["observation"].shape == (task.observation_dim,)
    assert _unwrapped_params(task, env) == dict.fromkeys(task.physics_parameters, 1.0)
    td = env.rollout(4, break_when_any_done=False)
    assert td["next", "observation"].shape == (4, task.observation_dim)


def test_bad_pairings_and_options_raise():
    with pytest.raises(ValueError, match="gymnasium's CartPoleEnv .CartPole-v1., got PendulumEnv"):
        UncertainPhysics(gym.make("Pendulum-v1"), CartPole())
    with pytest.raises(ValueError, match="variation must be one of"):
        UncertainPhysics(gym.make("Pendulum-v1"), Pendulum(), variation="sudden")
    env = UncertainPhysics(gym.make("Pendulum-v1"), Pendulum(), seed=0)
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(np.zeros(1, dtype=np.float32))
    with pytest.raises(ValueError, match=r"exactly the physics parameters \['m', 'l', 'g'\]"):
        env.reset(options={"params": {"m": 1.0, "l": 1.0}})
    with pytest.raises(ValueError, match="options\\['state'\\] of pendulum must have shape"):
        env.reset(options={"state": [0.0, 0.0, 0.0]})
    cartpole = UncertainPhysics(gym.make("CartPole-v1"), CartPole(), seed=0)
    cartpole.reset(seed=0)
    with pytest.raises(ValueError, match="0 .left. or 1 .right., got 2"):
        cartpole.step(2)


# -- registered ids, gymnasium's checker and vector envs --------------------------------------

VARIATIONS = ("static", "drift", "abrupt")


@pytest.mark.parametrize("variation", VARIATIONS)
@pytest.mark.parametrize("env_id", sorted(GYM_IDS))
def test_check_env_passes_on_every_registered_id(env_id, variation):
    extra = EXTRA_TASKS.get(GYM_IDS[env_id])
    if extra is not None:
        pytest.importorskip(extra.extra, reason=f"{env_id} needs the [{extra.extra}] extra")
    task = make_task(GYM_IDS[env_id])
    # a Φ given as an object must survive gymnasium's recreation of the env from its spec
    phi = task.default_uncertainty().replace(**{task.control_noise: Fixed(0.2)})
    env = gym.make(env_id, uncertainty=phi, variation=variation)
    with warnings.catch_warnings():
        # expected: "is different from the unwrapped version", the unbounded noisy observation
        warnings.simplefilter("ignore", UserWarning)
        # rendering is gymnasium's own and needs pygame
        check_env(env, skip_render_check=importlib.util.find_spec("pygame") is None)
    assert env.spec.max_episode_steps == task.horizon
    again = gym.make(env.spec)
    assert isinstance(again.unwrapped, type(env.unwrapped))
    obs, info = env.reset(seed=3)
    obs_again, info_again = again.reset(seed=3)
    np.testing.assert_array_equal(obs, obs_again)
    assert info["params"] == info_again["params"] == _unwrapped_params(task, env)
    assert again.get_wrapper_attr("uncertainty") == phi
    assert again.get_wrapper_attr("phi_sampler").variation == variation


@pytest.mark.parametrize("task", TASKS, ids=ids)
def test_a_wrapped_env_is_recreated_from_its_spec(task):
    env = UncertainPhysics(gym.make(task.gym_id), task, variation="drift", seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        check_env(env, skip_render_check=True)
    again = gym.make(env.spec)
    assert isinstance(again, UncertainPhysics) and type(again.task) is type(task)
    assert again.phi_sampler.variation == "drift"
    np.testing.assert_array_equal(env.reset(seed=1)[0], again.reset(seed=1)[0])


def test_registered_episode_is_the_papers():
    env = gym.make("torchrl_prorl/CartPole-v1")
    _, info = env.reset(seed=0)
    phi = env.get_wrapper_attr("uncertainty")
    assert phi == CartPole().default_uncertainty()
    for n, v in info["params"].items():
        assert phi[n].distribution.low <= v <= phi[n].distribution.high
    steps, truncated = 0, False
    while not truncated:  # a pole held upright by hand: only the time limit ends the episode
        env.unwrapped.state = np.zeros(4)
        _, _, terminated, truncated, info = env.step(steps % 2)
        assert not terminated and "control" in info
        steps += 1
    assert steps == 200  # the paper's horizon, not CartPole-v1's 500


@pytest.mark.parametrize("n", [1, 5])
@pytest.mark.parametrize("task", TASKS, ids=ids)
def test_make_vec_gives_each_sub_env_its_own_phi(task, n):
    def distinct(info):
        return all(len(set(info["params"][p].tolist())) == n for p in task.physics_parameters)

    registered = gym.make_vec(f"torchrl_prorl/{task.gym_id}", num_envs=n, vectorization_mode="sync")
    wrapped = gym.make_vec(
        task.gym_id, num_envs=n, vectorization_mode="sync",
        wrappers=[lambda env: UncertainPhysics(env, task)],
    )
    for envs in (registered, wrapped):
        _, first = envs.reset(seed=0)
        assert distinct(first)
        for i, sub in enumerate(envs.envs):
            assert _unwrapped_params(task, sub) == {
                p: first["params"][p][i] for p in task.physics_parameters
            }
        _, later = envs.reset()  # each sub-env draws its next φ
        _, again = envs.reset(seed=0)
        for p in task.physics_parameters:
            assert (later["params"][p] != first["params"][p]).all()
            np.testing.assert_array_equal(again["params"][p], first["params"][p])
        envs.step(np.stack([envs.single_action_space.sample() for _ in range(n)]))
        envs.close()


@pytest.mark.filterwarnings("ignore:.*already returned terminated")  # the same in both
@pytest.mark.parametrize("variation", ["static", "drift"])
@pytest.mark.parametrize("task", TASKS, ids=ids)
def test_a_batched_step_is_each_envs_own_step(task, variation):
    # nine envs: enough for torch's vectorised kernels, whose last bits may differ from one row's
    def make():
        return [
            UncertainPhysics(gym.make(task.gym_id), task, variation=variation, seed=s)
            for s in range(9)
        ]

    alone, batched = make(), make()
    for one, other in zip(alone, batched):
        np.testing.assert_array_equal(one.reset(seed=4)[0], other.reset(seed=4)[0])
    actions = [_random_actions(env, 15, seed=i) for i, env in enumerate(alone)]
    for t in range(15):
        expected = [env.step(a[t]) for env, a in zip(alone, actions)]
        torch_actions = torch.stack([task.action_from_gym(a[t]) for a in actions])
        observations, controls, steps = step_batch(batched, torch_actions)
        np.testing.assert_allclose(observations, np.stack([e[0] for e in expected]), rtol=1e-6)
        assert controls[:, 0].tolist() == [e[4]["control"] for e in expected]
        assert [s[2:4] for s in steps] == [e[2:4] for e in expected]
        for one, other in zip(alone, batched):
            np.testing.assert_array_equal(one.unwrapped.state, other.unwrapped.state)
    with pytest.raises(ValueError, match="one action per env, got 8 for 9"):
        step_batch(batched, torch_actions[:8])
    with pytest.raises(RuntimeError, match="before reset"):
        step_batch(make()[:2], torch_actions[:2])


@pytest.mark.parametrize("task", TASKS, ids=ids)
def test_a_bridged_step_is_the_task_step_under_its_noisy_control_and_params(task):
    env = UncertainPhysics(gym.make(task.gym_id), task, seed=1)
    _, info = env.reset(seed=1)
    for action in _random_actions(env, 20):
        before = torch.as_tensor(np.asarray(env.unwrapped.state, dtype=np.float64))
        _, _, terminated, truncated, info = env.step(action)
        params = {n: torch.tensor(v, dtype=torch.float64) for n, v in info["params"].items()}
        control = torch.tensor([[info["control"]]], dtype=torch.float64)
        ours = task.step(before[None], control, params)[0]
        diff = ours - torch.as_tensor(info["state"], dtype=torch.float64)
        diff[list(task.angle_dims)] = angle_normalize(diff[list(task.angle_dims)])
        assert diff.abs().max() < 1e-6
        if terminated or truncated:
            break


def test_a_gymnasium_env_refuses_the_mixed_variation_of_a_batch():
    with pytest.raises(
        ValueError,
        match="variation='mixed' splits a batch of episodes .* a gymnasium env runs one episode",
    ):
        UncertainPhysics(gym.make("Pendulum-v1"), "pendulum", variation="mixed")
