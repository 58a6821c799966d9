"""The MuJoCo task family: parity with gymnasium v5, bad inputs, divergence, the gym ids.

Parity: from N random (state, action, φ) points per task (the pendulums' states in the task's
LHS box; the locomotion tasks' those that random-action episodes of gymnasium's own env reach
under random φ, perturbed, since most of their box is no physical state; actions a tenth beyond
the control range so MuJoCo's clamp is exercised, φ and the control noise drawn from the task's
Φ) one step of gymnasium's own env, with φ written into its model
(:func:`~torchrl_prorl.envs.gym_bridge.apply_physics`) and its state set by the task
(``mj_resetData`` then ``set_state``), is compared with one batched ``task.step`` in float64:
the state (its kept forward velocity from gymnasium's step info), observation, reward and
termination of the state reached.
"""
import subprocess
import sys

import numpy as np
import pytest
import torch

pytest.importorskip("mujoco", reason="the MuJoCo tasks need the [mujoco] extra")
gym = pytest.importorskip("gymnasium")

from torchrl_prorl import keys  # noqa: E402
from torchrl_prorl.envs import ProbabilisticEnv  # noqa: E402
from torchrl_prorl.envs.gym_bridge import apply_physics  # noqa: E402
from torchrl_prorl.tasks import make_task  # noqa: E402
from torchrl_prorl.tasks.mujoco import ModelParameter  # noqa: E402
from torchrl_prorl.tasks.mujoco_locomotion import Locomotion  # noqa: E402
from torchrl_prorl.tasks.mujoco_pendulums import InvertedPendulum  # noqa: E402
from torchrl_prorl.uncertainty import Uniform  # noqa: E402

N = 1000
TOL = 1e-9  # the same MuJoCo on the same inputs: a wrong field or order is off by far more
NAMES = ["inverted_pendulum", "inverted_double_pendulum", "hopper", "half_cheetah", "walker2d"]
NEVER_TERMINATES = {"half_cheetah"}


@pytest.fixture(scope="module", params=NAMES)
def task(request):
    return make_task(request.param, nthread=1)


def _visited_states(task, g):
    """States of random-action episodes (60 steps at most) of gymnasium's env, each episode
    under its own φ, perturbed: N(0, 0.01²) on qpos, N(0, 0.1²) on qvel."""
    env = gym.make(task.gym_id).unwrapped
    phi = task.default_uncertainty().sample((N,), generator=g, dtype=torch.float64)
    states, episode = [], 0
    while len(states) < N:
        apply_physics(env, task, {n: phi[n][episode].item() for n in task.physics_parameters})
        env.reset(seed=episode)
        episode += 1
        for _ in range(60):
            action = torch.rand(task.control_dim, generator=g, dtype=torch.float64) * 2 - 1
            *_, terminated, _, info = env.step(action.numpy())
            states.append(task.gym_state(env, info))
            if terminated:
                break
    state = torch.as_tensor(np.stack(states[:N]))
    nq, nv = task.nq, task.model.nv
    state[:, :nq] += 0.01 * torch.randn(N, nq, generator=g, dtype=torch.float64)
    state[:, nq : nq + nv] += 0.1 * torch.randn(N, nv, generator=g, dtype=torch.float64)
    return state


def _points(task, seed):
    g = torch.Generator().manual_seed(seed)
    if isinstance(task, Locomotion):
        state = _visited_states(task, g)
    else:
        low, high = task.state_box(torch.float64)
        state = low + torch.rand(N, task.state_dim, generator=g, dtype=torch.float64) * (high - low)
    phi = task.default_uncertainty().sample((N,), generator=g, dtype=torch.float64)
    lo, hi = (torch.tensor(b, dtype=torch.float64) for b in (task.control_low, task.control_high))
    u = torch.rand(N, task.control_dim, generator=g, dtype=torch.float64) * 1.2 - 0.1
    noise = task.default_uncertainty()[task.control_noise].distribution.sample(
        (N, task.control_dim), g, torch.float64, "cpu")  # one draw per actuator
    control = task.control(lo + u * (hi - lo), noise)
    return state, phi, control


def test_parity_with_gymnasium(task):
    state, phi, control = _points(task, seed=0)
    env = gym.make(task.gym_id).unwrapped
    env.reset(seed=0)
    states, observations, rewards, terminated = [], [], [], []
    for i in range(N):
        apply_physics(env, task, {n: phi[n][i].item() for n in task.physics_parameters})
        task.set_gym_state(env, state[i].numpy())
        obs, reward, term, _, info = env.step(task.gym_action(env, control[i].numpy()))
        states.append(task.gym_state(env, info))
        observations.append(obs)
        rewards.append(reward)
        terminated.append(term)
    next_state = task.step(state, control, phi)
    assert next_state.isfinite().all()
    torch.testing.assert_close(next_state, torch.as_tensor(np.stack(states)), rtol=0, atol=TOL)
    torch.testing.assert_close(
        task.observe_clean(next_state), torch.as_tensor(np.stack(observations)), rtol=0, atol=TOL
    )
    torch.testing.assert_close(
        task.reward(next_state, control)[:, 0], torch.tensor(rewards, dtype=torch.float64),
        rtol=0, atol=TOL,
    )
    assert task.terminated(next_state)[:, 0].tolist() == terminated
    # the points reach both outcomes, so the termination rule is tested on each side
    assert 0 < sum(terminated) < N or task.name in NEVER_TERMINATES


def test_initial_state_is_gymnasiums_reset_observation(task):
    env = gym.make(task.gym_id).unwrapped
    env.reset(seed=0)
    g = torch.Generator().manual_seed(1)
    state = task.initial_state((50,), generator=g, dtype=torch.float64)
    for s in state:
        task.set_gym_state(env, s.numpy())
        np.testing.assert_allclose(task.gym_state(env), s.numpy(), atol=1e-12)
        np.testing.assert_allclose(env._get_obs(), task.observe_clean(s).numpy(), atol=1e-12)


def test_batch_of_any_size_matches_rows_stepped_alone(task):
    # more rows than the batch holds (chunks) and fewer (a prefix), against each row alone
    small = make_task(task.name, nthread=2, max_rows=64)
    state, phi, control = _points(task, seed=1)
    state, control = state[:150], control[:150]
    phi = phi[:150]
    together = small.step(state, control, phi)
    alone = torch.cat([small.step(state[i : i + 1], control[i : i + 1], phi[i : i + 1])
                       for i in range(0, 150, 7)])
    assert torch.equal(together[::7], alone)
    # [envs, K] rows, as the realizations step them
    shaped = small.step(state[:120].reshape(8, 15, -1), control[:120].reshape(8, 15, -1),
                        phi[:120].reshape(8, 15))
    assert torch.equal(shaped.reshape(120, -1), together[:120])


def test_diverged_rows_are_flagged_never_passed_on():
    task = InvertedPendulum(nthread=1)
    env = ProbabilisticEnv(task, batch_size=(3,), num_realizations=4, dtype=torch.float64, seed=0)
    td = env.reset()
    start = torch.tensor([[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1e12], [0.1, 0.0, 0.0, 0.0]],
                         dtype=torch.float64)
    td["state"] = start
    td["action"] = torch.zeros(3, 1)
    out = env.step(td)["next"]
    assert out[keys.PHYSICS_DIVERGED][:, 0].tolist() == [False, True, False]
    assert out["terminated"][:, 0].tolist() == [False, True, False]
    assert torch.equal(out["state"][1], start[1])  # its input state, not MuJoCo's reset state
    assert out["reward"][1, 0] == task.threshold - 1
    assert out[keys.REALIZATIONS, "terminated"][1].all()
    assert not out[keys.REALIZATIONS, "terminated"][0].any()
    assert env.diverged_count == 1 + 4
    # task.step alone gives NaN rows, which terminate
    nxt = task.step(start, torch.zeros(3, 1, dtype=torch.float64), td["params"])
    assert nxt[1].isnan().all() and nxt[[0, 2]].isfinite().all()
    assert task.terminated(nxt)[:, 0].tolist() == [False, True, False]


def test_mjcf_naming_a_missing_body_or_geom_fails_at_construction():
    class Missing(InvertedPendulum):
        model_parameters = (ModelParameter("m", "body_mass", ("no_such_body",)),)

    with pytest.raises(ValueError, match="body 'no_such_body', which the model lacks.*'pole'"):
        Missing()

    class MissingGeom(InvertedPendulum):
        model_parameters = (ModelParameter("mu", "geom_friction", ("rail", "floor")),)

    with pytest.raises(ValueError, match="geom 'floor', which the model lacks"):
        MissingGeom()


def test_invalid_phi_is_refused_before_stepping():
    task = InvertedPendulum(nthread=1)
    phi = task.default_uncertainty().nominal((2,), dtype=torch.float64)
    phi["polemass"] = torch.tensor([5.0, -1.0], dtype=torch.float64)
    with pytest.raises(ValueError, match="'polemass'.*> 0.*-1.0"):
        zeros = torch.zeros(2, 4, dtype=torch.float64)
        task.step(zeros, zeros[:, :1], phi)
    with pytest.raises(ValueError, match="polemass.*> 0"):
        ProbabilisticEnv(task, task.default_uncertainty().replace(polemass=Uniform(-1.0, 31.0)))

    class Friction(InvertedPendulum):
        model_parameters = (*InvertedPendulum.model_parameters,
                            ModelParameter("mu", "geom_friction", ("cpole",)))

        def default_uncertainty(self):
            from torchrl_prorl.uncertainty import Parameter, Uncertainty
            return Uncertainty([*super().default_uncertainty().parameters.values(),
                                Parameter("mu", Uniform(-0.5, 1.0), "physical")])

    with pytest.raises(ValueError, match="'mu'.*geom_friction.*>= 0"):
        ProbabilisticEnv(Friction(nthread=1))


def test_mujoco_imported_only_when_a_mujoco_task_is_named():
    # torchrl imports mujoco itself where it is installed: run as if the extra were missing
    code = (
        "import sys; sys.modules['mujoco'] = None\n"
        "import gymnasium as gym, torchrl_prorl, torchrl_prorl.envs, torchrl_prorl.tasks\n"
        "assert not [m for m in sys.modules if m.startswith('torchrl_prorl.tasks.mujoco')]\n"
        "assert 'torchrl_prorl/InvertedPendulum-v5' in gym.registry\n"
        "from torchrl_prorl.tasks import make_task\n"
        "try:\n    make_task('inverted_pendulum')\n"
        "except ImportError as e:\n    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "[mujoco]" in out.stdout


@pytest.mark.parametrize("name", NAMES)
def test_registered_gym_id_takes_params(name):
    task = make_task(name, nthread=1)
    env = gym.make(f"torchrl_prorl/{task.gym_id}")
    params = {n: task.default_uncertainty()[n].distribution.high for n in task.physics_parameters}
    _, info = env.reset(seed=0, options={"params": params})
    assert info["params"] == params
    model = env.unwrapped.model
    for p in task.model_parameters:  # every target of every parameter holds its value
        read = {"body_mass": lambda t: model.body(t).mass[0],
                "geom_friction": lambda t: model.geom(t).friction[0],
                "dof_damping": lambda t: model.joint(t).damping[0]}.get(p.field)
        values = [read(t) for t in p.targets] if read else [np.linalg.norm(model.opt.gravity)]
        np.testing.assert_allclose(values, params[p.name], rtol=1e-15)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert obs.shape == (task.observation_dim,) and np.isfinite(obs).all()
    assert env.spec.max_episode_steps == 1000


# -- policies, score_policy and the grid protocol ---------------------------------------------

def _pd(obs):  # push the cart under the pole: a crude balance, enough to outlast falling
    return np.clip(np.array([3.0 * obs[1] + 0.5 * obs[3] + 0.3 * obs[2]]), -3, 3)


def test_score_policy_on_the_registered_id_counts_gymnasium_success():
    from torchrl_prorl.evaluation import score_policy

    idle = score_policy(lambda obs: np.zeros(1), "torchrl_prorl/InvertedPendulum-v5",
                        episodes=4, horizon=100)
    assert idle["success_rate"] == 0.0  # the pole falls long before 100 steps
    held = score_policy(_pd, "torchrl_prorl/InvertedPendulum-v5", episodes=4, horizon=100)
    assert held["return_mean"] > idle["return_mean"]


@pytest.mark.parametrize("name", ["hopper", "half_cheetah"])
def test_score_policy_on_a_locomotion_id_scores_as_the_exact_simulator(name):
    # the paper's reward of the state gymnasium reaches, its forward velocity from the step
    # info: the same returns as the exact simulator's from the same φ and initial states
    from tensordict.nn import TensorDictModule

    from torchrl_prorl.evaluation import run_episodes, score_policy

    task = make_task(name, nthread=1)
    push = np.linspace(-0.5, 0.5, task.control_dim)
    scores = score_policy(lambda obs: push, f"torchrl_prorl/{task.gym_id}", episodes=3,
                          horizon=30)
    policy = TensorDictModule(lambda o: torch.as_tensor(push).expand(*o.shape[:-1], -1),
                              ["observation"], ["action"])
    exact = run_episodes(policy, task, episodes=3, horizon=30, seed=0, dtype=torch.float64)
    assert scores["return_mean"] == pytest.approx(exact.returns.mean().item(), rel=1e-4)
    assert scores["success_rate"] == 0.0  # a constant push goes nowhere at the success speed


def test_load_policy_drives_torchrls_gymenv_with_no_adapter(tmp_path):
    from torchrl.envs import GymEnv

    from torchrl_prorl import load_policy
    from torchrl_prorl.policy import make_actor_critic, save_policy

    for name in NAMES:
        task = make_task(name, nthread=1)
        actor, _ = make_actor_critic(task, hidden=(16,))
        path = save_policy(tmp_path / f"{name}.pt", actor, task, hidden=(16,))
        env = GymEnv(task.gym_id)
        td = env.rollout(5, load_policy(path), break_when_any_done=False)  # an untrained pole falls
        assert td["action"].shape == (5, task.control_dim)
        assert env.action_spec.is_in(td["action"])


def test_grid_protocol_on_the_pendulum_counts_each_points_episodes():
    from tensordict.nn import TensorDictModule

    from torchrl_prorl.evaluation import grid_protocol

    task = InvertedPendulum(nthread=1)
    idle = TensorDictModule(lambda o: torch.zeros(*o.shape[:-1], 1), ["observation"], ["action"])
    scores = grid_protocol(idle, task, values=3, episodes=2, horizon=60, batch=5)
    assert scores.returns.shape == (3, 3)
    assert scores.axes["polemass"].tolist() == [1.0, 16.0, 31.0]
    # an idle cart: the return counts the steps alive; the heaviest pole (its inertia kept, as
    # RRLS keeps it: more torque, no more inertia) falls first, within 60 steps
    assert (scores.returns <= 60).all() and (scores.success[-1] == 0).all()
    assert (scores.returns[-1] < scores.returns[0]).all()
    assert scores.success.mean() < 0.5
    s = scores.summary()
    assert s["worst_return"] == scores.returns.min() and s["points"] == 9
