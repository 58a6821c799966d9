"""The MuJoCo locomotion tasks (Hopper, HalfCheetah, Walker2d): what their parameters act on,
their state and reward, the success rule, per-actuator control noise and bad inputs. Parity
with gymnasium, the gym ids and the policies are tested with the pendulums in test_mujoco.py."""
import numpy as np
import pytest
import torch

pytest.importorskip("mujoco", reason="the MuJoCo tasks need the [mujoco] extra")
gym = pytest.importorskip("gymnasium")

from torchrl_prorl import keys  # noqa: E402
from torchrl_prorl.data import LatinHypercubeSource  # noqa: E402
from torchrl_prorl.envs import ProbabilisticEnv  # noqa: E402
from torchrl_prorl.sampling import PhiSampler  # noqa: E402
from torchrl_prorl.tasks import make_task  # noqa: E402
from torchrl_prorl.tasks.mujoco import ModelParameter  # noqa: E402
from torchrl_prorl.tasks.mujoco_locomotion import HalfCheetah, Hopper  # noqa: E402
from torchrl_prorl.uncertainty import Fixed, TruncatedNormal, Uniform  # noqa: E402

NAMES = ["hopper", "half_cheetah", "walker2d"]
F64 = torch.float64


@pytest.fixture(scope="module", params=NAMES)
def task(request):
    return make_task(request.param, nthread=1)


def _contact_state(task):
    """A state of gymnasium's env with a foot on the floor: its nominal model settled for 30
    idle steps from its reset."""
    env = gym.make(task.gym_id).unwrapped
    env.reset(seed=0)
    for _ in range(30):
        *_, info = env.step(np.zeros(task.control_dim))
    assert env.data.ncon > 0
    return torch.as_tensor(task.gym_state(env, info))


def _phi(task, n, **values):
    phi = task.default_uncertainty().nominal((n,), dtype=F64)
    for k, v in values.items():
        phi[k] = torch.as_tensor(v, dtype=F64)
    return phi


def test_state_names_follow_the_models_joints(task):
    # the root's x position is left out, its step's velocity kept last
    assert task.state_names == (*task.joint_state_names(), "x_velocity")
    assert task.state_names[0] == "rootz" and task.nq == task.model.nq - 1
    assert task.observation_dim == task.state_dim - 1 == len(task.observation_scale)
    assert len(task.state_low) == len(task.state_high) == task.state_dim
    assert all(lo < hi for lo, hi in zip(task.state_low, task.state_high))


def test_world_friction_acts_on_every_contact_where_the_floors_alone_would_not():
    # Hopper's foot has friction 2.0 and MuJoCo takes the larger of two geoms' frictions: a
    # floor friction below 2 changes no foot contact, the package's world friction does
    task = Hopper(nthread=1)
    state = _contact_state(task).expand(2, -1)
    push = torch.full((2, 3), 0.8, dtype=F64)
    ours = task.step(state, push, _phi(task, 2, worldfriction=[0.3, 1.5]))
    assert (ours[0] - ours[1]).abs().max() > 1e-3

    class FloorOnly(Hopper):
        model_parameters = (ModelParameter("worldfriction", "geom_friction", ("floor",)),
                            *Hopper.model_parameters[1:])

    rrls = FloorOnly(nthread=1).step(state, push, _phi(task, 2, worldfriction=[0.3, 1.5]))
    assert torch.equal(rrls[0], rrls[1])


@pytest.mark.parametrize("name, mass", [("hopper", "torsomass"), ("hopper", "thighmass"),
                                        ("half_cheetah", "backthighmass")])
def test_a_mass_changes_the_step_with_its_inertia_kept(name, mass):
    task = make_task(name, nthread=1)
    state = _contact_state(task).expand(2, -1)
    nominal = task.nominal_value(mass)
    nxt = task.step(state, torch.zeros(2, task.control_dim, dtype=F64),
                    _phi(task, 2, **{mass: [0.5 * nominal, 1.5 * nominal]}))
    assert (nxt[0] - nxt[1]).abs().max() > 1e-4
    env = gym.make(task.gym_id).unwrapped
    inertia = env.model.body_inertia.copy()
    task.apply_gym_physics(env, {n: 2.0 for n in task.physics_parameters})
    body = next(p for p in task.model_parameters if p.name == mass).targets[0]
    assert env.model.body(body).mass[0] == 2.0
    np.testing.assert_array_equal(env.model.body_inertia, inertia)  # as RRLS: the mass alone


def test_the_step_keeps_the_forward_velocity_of_the_displacement(task):
    # gymnasium's (x_after - x_before) / dt, with x (left out of the state) starting at 0
    state = _contact_state(task)[None]
    env = gym.make(task.gym_id).unwrapped
    phi = _phi(task, 1)
    task.apply_gym_physics(env, {n: phi[n].item() for n in task.physics_parameters})
    task.set_gym_state(env, state[0].numpy())
    action = np.linspace(-1, 1, task.control_dim)
    *_, info = env.step(action)
    nxt = task.step(state, torch.as_tensor(action)[None], phi)
    assert nxt[0, -1].item() == info["x_velocity"] == env.data.qpos[0] / task.dt
    # the kept value does not enter the step
    other = state.clone()
    other[0, -1] = 5.0
    assert torch.equal(task.step(other, torch.as_tensor(action)[None], phi), nxt)


def test_initial_states_lie_in_gymnasiums_reset_distribution(task):
    env = gym.make(task.gym_id).unwrapped
    resets = []
    for seed in range(300):
        env.reset(seed=seed)
        resets.append(task.gym_state(env))
    theirs = torch.as_tensor(np.stack(resets))
    ours = task.initial_state((300,), generator=torch.Generator().manual_seed(0), dtype=F64)
    s = task.reset_noise_scale
    assert (ours[:, -1] == 0).all() and (theirs[:, -1] == 0).all()
    qpos0 = torch.as_tensor(task.model.qpos0[1:])
    for states in (ours, theirs):
        assert ((states[:, : task.nq] - qpos0).abs() <= s).all()
    # the qvel's spread: U(-s, s) (std s/√3) or HalfCheetah's s·N(0, 1) (std s)
    v = task.nq + np.arange(task.model.nv)
    torch.testing.assert_close(ours[:, v].std(), theirs[:, v].std(), rtol=0.1, atol=0)


def test_the_reward_is_forward_velocity_plus_health_minus_control_cost():
    task = Hopper(nthread=1)
    healthy = torch.tensor([1.25, 0.0, -0.1, -0.2, 0.1, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.5], dtype=F64)
    fallen = healthy.clone()
    fallen[0] = 0.6  # below the healthy height 0.7
    u = torch.tensor([[1.0, -1.0, 0.5]], dtype=F64)
    r = task.reward(torch.stack([healthy, fallen]), u.expand(2, -1))[:, 0]
    torch.testing.assert_close(r, torch.tensor([1.5 + 1 - 2.25e-3, 1.5 - 2.25e-3], dtype=F64))
    assert task.terminated(torch.stack([healthy, fallen]))[:, 0].tolist() == [False, True]
    # HalfCheetah: no health, a larger control cost, never terminated (but non-finite)
    cheetah = HalfCheetah(nthread=1)
    state = torch.zeros(2, cheetah.state_dim, dtype=F64)
    state[:, 1] = 3.0  # upside down: gymnasium does not end it
    state[:, -1] = 2.0
    state[1, 5] = float("nan")
    u = torch.ones(2, 6, dtype=F64)
    torch.testing.assert_close(cheetah.reward(state[:1], u[:1]), torch.tensor([[2.0 - 0.6]], dtype=F64))
    assert cheetah.terminated(state)[:, 0].tolist() == [False, True]


def test_success_is_healthy_throughout_at_the_success_speed(task):
    T = 50
    states = _contact_state(task).expand(4, T, -1).clone()
    v = task.success_velocity
    states[:, :, -1] = torch.tensor([v + 0.2, v - 0.2, v + 0.2, v])[:, None]
    states[2, 10:, 0] = float("nan")  # diverged (terminated) at step 10
    states[3, ::2, -1] = 0.0  # the mean of a hop: fast and slow steps
    states[3, 1::2, -1] = 2 * v
    rewards = torch.zeros(4, T)
    assert task.success(states, rewards).tolist() == [True, False, False, True]
    # a step that meets the threshold is a healthy step at v* or faster: an episode whose
    # every step meets it succeeds
    assert task.threshold == task.healthy_reward + task.forward_reward_weight * v
    alive = states[:1].clone()
    alive[..., -1] = v + 0.01
    u = torch.full((1, T, task.control_dim), 0.1, dtype=F64)
    assert (task.reward(alive, u) >= task.threshold).all() and task.success(alive, rewards[:1])


def test_control_noise_is_one_draw_per_actuator(task):
    phi = task.default_uncertainty()
    assert phi[task.control_noise].distribution == Fixed(0.0)  # RRLS's: none
    noisy = phi.replace(**{task.control_noise: TruncatedNormal(0.0, 0.1)})
    noise = PhiSampler(task, noisy, seed=0, dtype=F64).draw_control_noise((2000,))
    assert noise.shape == (2000, task.control_dim)
    corr = torch.corrcoef(noise.T)
    assert (corr - torch.eye(task.control_dim, dtype=F64)).abs().max() < 0.1  # independent
    torch.testing.assert_close(noise.std(0), torch.full((task.control_dim,), 0.1, dtype=F64),
                               rtol=0.1, atol=0)
    control = task.control(torch.zeros(2000, task.control_dim), noise)
    assert torch.equal(control, noise)
    with pytest.raises(ValueError, match=rf"control noise of {task.name} must be .*\[\*batch, "
                                         rf"{task.control_dim}\].*\(2000,\)"):
        task.control(torch.zeros(2000, task.control_dim), noise[:, 0])


def test_the_latin_hypercube_gives_each_actuators_noise_its_own_column():
    task = Hopper(nthread=1)
    noisy = task.default_uncertainty().replace(noise_control=Uniform(-0.1, 0.1))
    source = LatinHypercubeSource(task, noisy, seed=0, dtype=F64)
    assert source.columns[-5:] == ("torsomass", "thighmass",
                                   *(f"noise_control_{i}" for i in range(3)))
    td = source.sample(200)
    noise = td["control"] - td["action"]
    for i in range(3):  # each actuator's noise: one point in each of the 200 strata
        strata = ((noise[:, i] + 0.1) / 0.2 * 200).floor().long()
        assert sorted(strata.tolist()) == list(range(200))


# -- bad input ----------------------------------------------------------------------------------

@pytest.mark.parametrize("name, value, match", [
    ("worldfriction", -0.1, r"'worldfriction'.*geom_friction.*>= 0.*-0.1"),
    ("worldfriction", float("nan"), r"'worldfriction'.*finite.*nan"),
    ("torsomass", 0.0, r"'torsomass'.*> 0.*0.0"),
    ("thighmass", float("inf"), r"'thighmass'.*finite.*inf"),
])
def test_a_friction_or_mass_the_model_cannot_simulate_is_refused(name, value, match):
    task = Hopper(nthread=1)
    phi = _phi(task, 2, **{name: [1.0, value]})
    with pytest.raises(ValueError, match=match):
        task.step(torch.zeros(2, task.state_dim, dtype=F64) + _contact_state(task),
                  torch.zeros(2, 3, dtype=F64), phi)


@pytest.mark.parametrize("name, distribution, match", [
    ("worldfriction", Uniform(-0.5, 3.0), r"'worldfriction'.*geom_friction.*>= 0.*-0.5"),
    ("worldfriction", TruncatedNormal(1.0, 0.5), r"'worldfriction'.*reaches \[-inf, inf\]"),
    ("torsomass", Uniform(0.0, 3.0), r"'torsomass'.*> 0"),
])
def test_a_distribution_reaching_what_the_model_cannot_simulate_is_refused(name, distribution,
                                                                           match):
    task = Hopper(nthread=1)
    with pytest.raises(ValueError, match=match):
        ProbabilisticEnv(task, task.default_uncertainty().replace(**{name: distribution}))


def test_frictionless_contacts_are_simulated():
    # friction 0 is a model MuJoCo simulates (no tangential force), unlike a negative one
    task = Hopper(nthread=1)
    nxt, ok = task.transition(_contact_state(task)[None], torch.zeros(1, 3, dtype=F64),
                              _phi(task, 1, worldfriction=[0.0]))
    assert ok.all() and nxt.isfinite().all()
    ProbabilisticEnv(task, task.default_uncertainty().replace(worldfriction=Uniform(0.0, 3.0)))


def test_a_diverging_hopper_row_is_flagged_and_counted_never_passed_on():
    task = Hopper(nthread=1)
    env = ProbabilisticEnv(task, batch_size=(3,), num_realizations=2, dtype=F64, seed=0)
    td = env.reset()
    start = _contact_state(task).expand(3, -1).clone()
    start[1, 7] = 1e12  # rootz's velocity: MuJoCo warns and resets the row
    td["state"] = start
    td["action"] = torch.zeros(3, 3)
    out = env.step(td)["next"]
    assert out[keys.PHYSICS_DIVERGED][:, 0].tolist() == [False, True, False]
    assert out["terminated"][:, 0].tolist() == [False, True, False]
    assert torch.equal(out["state"][1], start[1])  # its input state, not MuJoCo's reset
    assert out["reward"][1, 0] < task.threshold
    assert env.diverged_count == 1 + 2


def test_a_fast_fall_misses_the_threshold_while_its_return_stays_gymnasiums():
    # gymnasium's reward keeps an unhealthy step's forward velocity: a fall at 5 m/s earns
    # about 5 >= 2, yet the step fails, so it must count as a miss for the reliability
    from torchrl.envs import TransformedEnv

    from torchrl_prorl.transforms import ReliabilityTransform

    task = Hopper(nthread=1)
    base = ProbabilisticEnv(task, batch_size=(2,), num_realizations=8, dtype=F64, seed=0)
    env = TransformedEnv(base, ReliabilityTransform(task.threshold, next_state="env"))
    td = env.reset()
    start = _contact_state(task).expand(2, -1).clone()
    start[0, 0], start[0, 5], start[0, 6] = 0.705, 5.0, -10.0  # rootz, its x and z velocity
    td["state"], td["action"] = start, torch.zeros(2, 3, dtype=F64)
    out = env.step(td)["next"]
    assert out["terminated"][:, 0].tolist() == [True, False]
    assert out[keys.TASK_REWARD][0, 0] >= task.threshold  # gymnasium's reward of the fall
    assert out["reward"][0, 0] == 0  # the reliability: every realization falls
    rz = base.step(td)["next", keys.REALIZATIONS]
    assert rz["terminated"][0].all() and (rz["reward"][0] < task.threshold).all()
