"""Tests of the tasks: shapes, reward, termination, observation, p0, control, bad input."""

from __future__ import annotations

import math

import pytest
import torch

from torchrl_prorl import CartPole, Pendulum, make_task
from torchrl_prorl.tasks import Acrobot
from torchrl_prorl.uncertainty import Fixed, Parameter, TruncatedNormal, Uncertainty

TASKS = [CartPole(), Pendulum(), Acrobot()]
SHAPES = [(), (5,), (2, 3)]
DTYPES = [torch.float32, torch.float64]
THETA_LIMIT = 12 * 2 * math.pi / 360
PENDULUM_MIN_REWARD = -(math.pi**2 + 0.1 * 8**2 + 0.001 * 2**2)  # -16.2736


def by_name(task):
    return task.name


def gen(seed: int = 0) -> torch.Generator:
    return torch.Generator().manual_seed(seed)



def _box(u, low, high):
    return low + u * (high - low)


#: p0 of each task as written before Task drew it from a box, in gymnasium's arithmetic
P0_BEFORE = {
    "cartpole": lambda u, task: u * 0.1 - 0.05,
    "acrobot": lambda u, task: u * 0.2 - 0.1,
    "pendulum": lambda u, task: _box(u, *task.state_box(u.dtype)),
    "inverted_pendulum": lambda u, task: (u * 2 - 1) * 0.01,
}


@pytest.mark.parametrize("name", sorted(P0_BEFORE))
@pytest.mark.parametrize("dtype", DTYPES)
def test_initial_state_is_the_draw_of_each_task_before_bit_for_bit(name, dtype):
    """``Task.initial_state``'s one box draw gives each task's former draws to the last bit
    (so seeded runs keep their figures), over 100,000 draws."""
    if name == "inverted_pendulum":
        pytest.importorskip("mujoco", reason="the MuJoCo tasks need the [mujoco] extra")
    task = make_task(name)
    state = task.initial_state((1000, 100), generator=gen(3), dtype=dtype)
    u = torch.rand(1000, 100, task.state_dim, generator=gen(3), dtype=dtype)
    assert state.dtype == dtype and state.shape == (1000, 100, task.state_dim)
    assert torch.equal(state, P0_BEFORE[name](u, task))


def random_inputs(task, shape, dtype, seed=0):
    """A state from the LHS box, an action from the action spec, φ from Φ and control noise."""
    g = gen(seed)
    low, high = task.state_box(dtype)
    state = low + torch.rand(*shape, task.state_dim, generator=g, dtype=dtype) * (high - low)
    phi = task.default_uncertainty()
    params = phi.sample(shape, generator=g, dtype=dtype)
    torch.manual_seed(seed)
    action = task.action_spec(shape).rand()
    return state, action, params, params[task.control_noise].unsqueeze(-1).expand(*shape, task.control_dim)


# -- shapes and dtypes ----------------------------------------------------------------------


@pytest.mark.parametrize("task", TASKS, ids=by_name)
@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("dtype", DTYPES)
def test_shapes_and_dtypes(task, shape, dtype):
    state, action, params, noise = random_inputs(task, shape, dtype)
    control = task.control(action, noise)
    assert control.shape == (*shape, 1) and control.dtype == dtype
    next_state = task.step(state, control, params)
    assert next_state.shape == (*shape, task.state_dim) and next_state.dtype == dtype
    assert torch.isfinite(next_state).all()
    reward = task.reward(next_state, control)
    assert reward.shape == (*shape, 1) and reward.dtype == dtype
    terminated = task.terminated(next_state)
    assert terminated.shape == (*shape, 1) and terminated.dtype == torch.bool
    for observation in (task.observe_clean(next_state), task.observe(next_state, params)):
        assert observation.shape == (*shape, task.observation_dim) and observation.dtype == dtype
    p0 = task.initial_state(shape, generator=gen(), dtype=dtype)
    assert p0.shape == (*shape, task.state_dim) and p0.dtype == dtype


@pytest.mark.parametrize("task", TASKS, ids=by_name)
def test_step_broadcasts_scalar_parameters_over_the_batch(task):
    state, action, _, noise = random_inputs(task, (6,), torch.float64)
    control = task.control(action, noise)
    phi = task.default_uncertainty()
    torch.testing.assert_close(
        task.step(state, control, phi.nominal((), dtype=torch.float64)),
        task.step(state, control, phi.nominal((6,), dtype=torch.float64)),
        rtol=0,
        atol=0,
    )


@pytest.mark.parametrize("task", TASKS, ids=by_name)
def test_step_depends_on_every_physics_parameter(task):
    state, action, params, noise = random_inputs(task, (64,), torch.float64)
    control = task.control(action, noise)
    base = task.step(state, control, params)
    for name in task.physics_parameters:
        changed = params.clone()
        changed[name] = changed[name] * 1.05
        assert not torch.allclose(task.step(state, control, changed), base), name


# -- reward and termination -----------------------------------------------------------------


def test_pendulum_reward_is_the_cost_of_the_state_reached_in_its_range():
    task = Pendulum()
    g = gen(1)
    n = 100_000
    theta = (torch.rand(n, generator=g, dtype=torch.float64) - 0.5) * 20  # unwrapped angles
    theta_dot = (torch.rand(n, generator=g, dtype=torch.float64) - 0.5) * 16
    u = (torch.rand(n, 1, generator=g, dtype=torch.float64) - 0.5) * 10  # beyond the torque limit
    state = torch.stack((theta, theta_dot), -1)
    reward = task.reward(state, u)
    wrapped = torch.remainder(theta + math.pi, 2 * math.pi) - math.pi
    expected = -(wrapped**2 + 0.1 * theta_dot**2 + 0.001 * u[:, 0].clamp(-2, 2) ** 2)
    torch.testing.assert_close(reward[:, 0], expected)
    assert (reward <= 0).all() and (reward >= PENDULUM_MIN_REWARD).all()
    assert PENDULUM_MIN_REWARD == pytest.approx(-16.2736, abs=1e-4)
    worst = task.reward(torch.tensor([[math.pi, 8.0]], dtype=torch.float64), torch.tensor([[5.0]]))
    assert worst.item() == pytest.approx(PENDULUM_MIN_REWARD, abs=1e-9)
    assert task.reward(torch.zeros(1, 2), torch.zeros(1, 1)).item() == 0.0


@pytest.mark.parametrize("dtype", DTYPES)
def test_cartpole_reward_is_one_on_survival_and_exactly_zero_on_failure(dtype):
    task = CartPole()
    g = gen(2)
    scale = torch.tensor([4.0, 3.0, 0.5, 3.5], dtype=dtype)  # beyond the failure thresholds
    state = (torch.rand(50_000, 4, generator=g, dtype=dtype) * 2 - 1) * scale
    reward = task.reward(state, torch.zeros(50_000, 1, dtype=dtype))
    failed = (state[:, 0].abs() > 2.4) | (state[:, 2].abs() > THETA_LIMIT)
    assert 0.2 < failed.double().mean() < 0.9
    assert (reward[failed] == 0).all()
    assert (reward[~failed] == 1).all()
    assert torch.equal(task.terminated(state)[:, 0], failed)


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("dim, limit", [(0, 2.4), (2, THETA_LIMIT)], ids=["x", "theta"])
def test_cartpole_terminates_strictly_beyond_the_thresholds(dtype, dim, limit):
    task = CartPole()
    at = torch.tensor(limit, dtype=dtype)
    beyond = torch.nextafter(at, torch.tensor(math.inf, dtype=dtype))
    values = torch.stack((at, -at, beyond, -beyond, torch.zeros((), dtype=dtype)))
    state = torch.zeros(5, 4, dtype=dtype)
    state[:, dim] = values
    assert task.terminated(state)[:, 0].tolist() == [False, False, True, True, False]
    # velocities never terminate
    fast = torch.tensor([[0.0, 100.0, 0.0, -100.0]], dtype=dtype)
    assert not task.terminated(fast).any()


def test_pendulum_never_terminates():
    state = torch.tensor([[0.0, 0.0], [math.pi, 8.0], [100.0, -1e6]])
    assert not Pendulum().terminated(state).any()


# -- observation ----------------------------------------------------------------------------


@pytest.mark.parametrize("dtype", DTYPES)
def test_pendulum_observation_is_cos_sin_thetadot_of_the_measured_state(dtype):
    task = Pendulum()
    state = torch.tensor([[0.0, 1.0], [math.pi / 2, -2.0], [-3.0, 8.0]], dtype=dtype)
    torch.testing.assert_close(
        task.observe_clean(state),
        torch.stack((state[:, 0].cos(), state[:, 0].sin(), state[:, 1]), -1),
    )
    noise = {
        "noise_theta": torch.tensor([0.1, -0.2, 0.3], dtype=dtype),
        "noise_theta_dot": torch.full((3,), 0.5, dtype=dtype),
    }
    theta = state[:, 0] + noise["noise_theta"]
    torch.testing.assert_close(
        task.observe(state, noise),
        torch.stack((theta.cos(), theta.sin(), state[:, 1] + 0.5), -1),
    )


def test_cartpole_observation_is_the_state_plus_its_measurement_noise():
    task = CartPole()
    state = torch.randn(7, 4, generator=gen(), dtype=torch.float64)
    torch.testing.assert_close(task.observe_clean(state), state, rtol=0, atol=0)
    noise = {
        n: torch.full((7,), 0.1 * (i + 1), dtype=torch.float64)
        for i, n in enumerate(task.observation_noise)
    }
    offsets = torch.tensor([0.1, 0.2, 0.3, 0.4], dtype=torch.float64)
    torch.testing.assert_close(task.observe(state, noise), state + offsets)
    assert task.observation_noise == ("noise_x", "noise_x_dot", "noise_theta", "noise_theta_dot")


# -- p0 -------------------------------------------------------------------------------------


@pytest.mark.parametrize("dtype", DTYPES)
def test_cartpole_p0_is_uniform_in_plus_minus_005(dtype):
    s = CartPole().initial_state((20_000,), generator=gen(3), dtype=dtype)
    assert (s.abs() <= 0.05).all()
    assert (s.amin(0) < -0.049).all() and (s.amax(0) > 0.049).all()
    assert s.mean(0).abs().max() < 5 * 0.1 / math.sqrt(12 * 20_000)


@pytest.mark.parametrize("dtype", DTYPES)
def test_pendulum_p0_covers_the_whole_state_space(dtype):
    s = Pendulum().initial_state((20_000,), generator=gen(4), dtype=dtype)
    theta, theta_dot = s[:, 0], s[:, 1]
    assert (theta >= -math.pi).all() and (theta <= math.pi).all()
    assert (theta_dot >= -8).all() and (theta_dot <= 8).all()
    assert theta.min() < -3.1 and theta.max() > 3.1
    assert theta_dot.min() < -7.9 and theta_dot.max() > 7.9


@pytest.mark.parametrize("task", TASKS, ids=by_name)
def test_p0_is_reproducible_with_a_generator(task):
    a = task.initial_state((10,), generator=gen(5))
    assert torch.equal(a, task.initial_state((10,), generator=gen(5)))
    assert not torch.equal(a, task.initial_state((10,), generator=gen(6)))


# -- control --------------------------------------------------------------------------------


@pytest.mark.parametrize("dtype", [torch.int64, torch.float32, torch.bool])
def test_cartpole_control_is_plus_minus_force_plus_noise(dtype):
    task = CartPole()
    action = torch.tensor([[1, 0], [0, 1], [0, 1]]).to(dtype)
    noise = torch.tensor([[0.0], [0.0], [0.25]], dtype=torch.float64)
    control = task.control(action, noise)
    assert control.dtype == torch.float64
    torch.testing.assert_close(
        control[:, 0], torch.tensor([-10.0, 10.0, 10.25], dtype=torch.float64)
    )
    assert CartPole(force_mag=5.0).control(action, noise)[:, 0].tolist() == [-5.0, 5.0, 5.25]


def test_pendulum_control_clips_the_action_then_adds_noise():
    task = Pendulum()
    action = torch.tensor([[-5.0], [-2.0], [0.5], [3.0]])
    noise = torch.tensor([[0.0], [0.1], [0.1], [-0.1]])
    torch.testing.assert_close(
        task.control(action, noise)[:, 0], torch.tensor([-2.0, -1.9, 0.6, 1.9])
    )
    torch.testing.assert_close(
        Pendulum(max_torque=1.0).control(action, torch.zeros(4, 1))[:, 0],
        torch.tensor([-1.0, -1.0, 0.5, 1.0]),
    )


def test_pendulum_step_clips_torque_and_speed_and_wraps_the_angle():
    task = Pendulum()
    phi = task.default_uncertainty().nominal((4,), dtype=torch.float64)
    state = torch.tensor([[0.0, 0.0], [0.0, 0.0], [3.1, 7.9], [-3.1, -7.9]], dtype=torch.float64)
    control = torch.tensor([[2.0], [50.0], [2.0], [-2.0]], dtype=torch.float64)
    nxt = task.step(state, control, phi)
    torch.testing.assert_close(nxt[0], nxt[1])  # the control is clipped to [-2, 2]
    assert nxt[0, 1].item() == pytest.approx(3.0 / 1.0 * 2.0 * 0.05)  # 3/(m l²) u dt
    assert (nxt[2:, 1].abs() == 8.0).all()
    assert (nxt[:, 0] >= -math.pi).all() and (nxt[:, 0] < math.pi).all()
    assert nxt[2, 0].item() == pytest.approx(3.1 + 8.0 * 0.05 - 2 * math.pi)


def test_cartpole_push_accelerates_the_cart_in_its_direction():
    task = CartPole()
    phi = task.default_uncertainty().nominal((2,))
    control = task.control(torch.tensor([[1, 0], [0, 1]]), torch.zeros(2, 1))
    nxt = task.step(torch.zeros(2, 4), control, phi)
    assert nxt[0, 1] < 0 < nxt[1, 1]  # x_dot
    assert nxt[0, 3] > 0 > nxt[1, 3]  # the pole falls the other way


# -- presets and construction ---------------------------------------------------------------


def test_presets_follow_the_paper():
    cp = CartPole().default_uncertainty()
    for name, mean in (("masscart", 1.0), ("masspole", 0.1), ("pole_length", 1.0)):
        d = cp[name].distribution
        assert (d.mean, d.std) == pytest.approx((mean, 0.333 * mean)) and cp[
            name
        ].kind == "physical"
    assert (cp["gravity"].distribution.mean, cp["gravity"].distribution.std) == (9.8, 0.03)
    assert cp["noise_force"].distribution.std == 0.1 and cp["noise_force"].kind == "control"
    assert all(cp[n].distribution.std == 0.01 for n in CartPole.observation_noise)
    pd = Pendulum().default_uncertainty()
    assert (pd["m"].distribution.mean, pd["l"].distribution.mean, pd["g"].distribution.mean) == (
        1,
        1,
        10,
    )
    assert pd["g"].distribution.std == 0.03 and pd["noise_torque"].distribution.std == 0.1
    assert (
        pd["noise_theta"].distribution.std == 0.01 and pd["noise_theta_dot"].distribution.std == 0.1
    )


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: CartPole(force_mag=0.0), "force_mag must be > 0, got 0.0"),
        (lambda: Pendulum(max_torque=-1.0), "max_torque must be > 0, got -1.0"),
        (lambda: Pendulum(max_speed=0.0), "max_speed must be > 0, got 0.0"),
        (lambda: make_task("double_pendulum"), "unknown task 'double_pendulum'"),
    ],
)
def test_bad_construction_raises(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_make_task_builds_registered_tasks():
    assert isinstance(make_task("cartpole", force_mag=5.0), CartPole)
    assert make_task("pendulum").max_torque == 2.0


@pytest.mark.parametrize("task", TASKS, ids=by_name)
def test_check_uncertainty_names_what_is_missing_or_of_the_wrong_kind(task):
    phi = task.default_uncertainty()
    first = task.physics_parameters[0]
    missing = Uncertainty(p for n, p in phi.parameters.items() if n != first)
    with pytest.raises(ValueError, match=f"lacks parameters \\['{first}'\\]"):
        task.check_uncertainty(missing)
    wrong_kind = Uncertainty(
        Parameter(n, p.distribution, "observation" if n == first else p.kind)
        for n, p in phi.parameters.items()
    )
    with pytest.raises(ValueError, match=f"'{first}'.*must be physical or environmental"):
        task.check_uncertainty(wrong_kind)
    task.check_uncertainty(phi.replace(**{first: Fixed(1.0)}))


# -- bad input ------------------------------------------------------------------------------


def _state_methods(task, control, params):
    return {
        "step": lambda s: task.step(s, control, params),
        "reward": lambda s: task.reward(s, control),
        "terminated": task.terminated,
        "observe": task.observe,
        "observe_clean": task.observe_clean,
    }


@pytest.mark.parametrize("task", TASKS, ids=by_name)
@pytest.mark.parametrize("method", ["step", "reward", "terminated", "observe", "observe_clean"])
def test_a_state_of_the_wrong_size_is_rejected(task, method):
    _state, action, params, noise = random_inputs(task, (3,), torch.float32)
    call = _state_methods(task, task.control(action, noise), params)[method]
    for size in (task.state_dim - 1, task.state_dim + 1):
        with pytest.raises(ValueError, match=rf"\[\*batch, {task.state_dim}\].*got \(3, {size}\)"):
            call(torch.zeros(3, size))


@pytest.mark.parametrize("task", TASKS, ids=by_name)
@pytest.mark.parametrize("method", ["step", "reward", "terminated", "observe", "observe_clean"])
def test_an_integer_state_is_rejected(task, method):
    state, action, params, noise = random_inputs(task, (3,), torch.float32)
    call = _state_methods(task, task.control(action, noise), params)[method]
    with pytest.raises(TypeError, match="floating-point tensor, got a torch.int64 tensor"):
        call(state.long())


@pytest.mark.parametrize("task", TASKS, ids=by_name)
def test_a_control_without_its_trailing_dim_is_rejected(task):
    state, action, params, noise = random_inputs(task, (3,), torch.float32)
    control = task.control(action, noise)
    with pytest.raises(ValueError, match=r"control.*\[\*batch, 1\].*got .*\(3,\)"):
        task.step(state, control[:, 0], params)


@pytest.mark.parametrize(
    "task, action, match",
    [
        (
            CartPole(),
            torch.zeros(3, 3, dtype=torch.int64),
            r"one-hot of shape \[\*batch, 2\], got a torch.int64 tensor of shape \(3, 3\)",
        ),
        (
            CartPole(),
            torch.zeros(3, dtype=torch.int64),
            r"one-hot of shape \[\*batch, 2\], got .* \(3,\)",
        ),
        (CartPole(), [[1, 0]], "must be a tensor, got list"),
        (
            Pendulum(),
            torch.zeros(3, 2),
            r"float tensor of shape \[\*batch, 1\], got a torch.float32 tensor of shape \(3, 2\)",
        ),
        (
            Pendulum(),
            torch.zeros(3, 1, dtype=torch.int64),
            r"float tensor of shape \[\*batch, 1\], got a torch.int64",
        ),
        (Pendulum(), torch.zeros(3), r"float tensor of shape \[\*batch, 1\], got .* \(3,\)"),
    ],
    ids=[
        "cartpole-shape",
        "cartpole-index",
        "cartpole-list",
        "pendulum-shape",
        "pendulum-int",
        "pendulum-flat",
    ],
)
def test_a_bad_action_is_rejected_saying_what_is_expected(task, action, match):
    with pytest.raises((TypeError, ValueError), match=match):
        task.control(action, torch.zeros(3, 1))


# -- physically invalid or non-finite input (issue 13) ----------------------------------------


@pytest.mark.parametrize(
    "task, name, distribution, reaches",
    [
        (Pendulum(), "m", TruncatedNormal(-1.0, 0.1, -1.9, -0.1), "-1.9"),
        (Pendulum(), "l", Fixed(0.0), "0.0"),
        (CartPole(), "pole_length", Fixed(0.0), "0.0"),
        (CartPole(), "masscart", TruncatedNormal(1.0, 0.333), "-inf"),
    ],
    ids=["negative-mass", "zero-length", "zero-pole", "untruncated-mass"],
)
def test_a_nonpositive_physical_parameter_is_rejected(task, name, distribution, reaches):
    phi = task.default_uncertainty().replace(**{name: distribution})
    with pytest.raises(ValueError, match=rf"{name!r} of {task.name} must be > 0.*reaches {reaches}"):
        task.check_uncertainty(phi)


def test_params_must_be_finite_and_positive():
    task = Pendulum()
    params = task.default_uncertainty().nominal((3,))
    task.check_params(params)
    params["l"] = -params["l"]
    with pytest.raises(ValueError, match=r"params 'l' of pendulum must be finite and > 0, got \[-1.0"):
        task.check_params(params)
    with pytest.raises(KeyError, match=r"missing \['g'\]"):
        task.check_params(params.exclude("g"))


@pytest.mark.parametrize(
    "task, action, match",
    [
        (Pendulum(), torch.tensor([[float("nan")]]), r"action of pendulum must be finite, got \[nan\]"),
        (Pendulum(), torch.tensor([[float("inf")]]), r"must be finite, got \[inf\]"),
        (CartPole(), torch.tensor([[1, 1]]), r"must be one-hot .*, got \[1, 1\]"),
        (CartPole(), torch.tensor([[0, 0]]), r"must be one-hot .*, got \[0, 0\]"),
        # sums to 1 like a one-hot, but holds -1
        (CartPole(), torch.tensor([[1, 0], [2, -1]]), r"must be one-hot .*, got \[2, -1\]"),
        (CartPole(), torch.full((1, 2), float("nan")), r"must be one-hot .*, got \[nan, nan\]"),
        (CartPole(), torch.tensor([[0.5, 0.5]]), r"must be one-hot .*, got \[0.5, 0.5\]"),
    ],
    ids=["nan-torque", "inf-torque", "both", "none", "sum-one", "nan-onehot", "soft-onehot"],
)
def test_an_action_that_is_no_valid_choice_is_rejected(task, action, match):
    # today's main applies these: NaN torque gives a NaN state, [1, 1] or NaN pushes left
    with pytest.raises(ValueError, match=match):
        task.control(action, torch.zeros(1, 1))


@pytest.mark.parametrize("task", [CartPole(), Pendulum()], ids=["cartpole", "pendulum"])
def test_a_nonfinite_state_is_a_failure(task):
    state = torch.zeros(3, task.state_dim)
    state[0, -1] = float("nan")  # a velocity: its NaN reaches no limit test
    state[1, 0] = float("inf")
    assert task.terminated(state)[:, 0].tolist() == [True, True, False]
    if task.discrete:  # the paper's reward: 0 for a failure state, not 1
        u = torch.zeros(3, 1)
        assert task.reward(state, u)[:, 0].tolist() == [0.0, 0.0, 1.0]


@pytest.mark.parametrize("task", TASKS, ids=by_name)
def test_outcome_is_the_reward_and_the_termination(task):
    # the envs ask for both at once; a task computing them together must give the same values
    state, action, params, noise = random_inputs(task, (64,), torch.float32)
    state[0, -1], state[1, 0] = float("nan"), float("inf")
    control = task.control(action, noise)
    reached = task.step(state, control, params)
    for s in (state, reached):
        reward, terminated = task.outcome(s, control)
        torch.testing.assert_close(reward, task.reward(s, control), rtol=0, atol=0, equal_nan=True)
        assert torch.equal(terminated, task.terminated(s))
    assert task.outcome(state, control)[1][:2].all()


# -- what evaluation, maps, plots and controllers read from the task -------------------------


def test_cartpole_success_is_a_return_of_195_of_200_scaled_to_the_horizon():
    task = CartPole()
    rewards = torch.zeros(3, 200)
    rewards[0, :195] = 1
    rewards[1, :194] = 1
    states = torch.zeros(3, 200, 4)
    assert task.success(states, rewards).tolist() == [True, False, False]
    assert task.success_return(100) == 97.5
    returns = torch.tensor([[200.0, 190.0], [195.0, 194.0]])  # cell means 195 and 194.5
    assert task.map_passes(returns, returns > 0, 200).tolist() == [True, False]


def test_pendulum_success_holds_the_target_from_half_the_horizon():
    task = Pendulum()
    states = torch.zeros(3, 200, 2)
    states[1, :101, 0] = 1.0  # upright only from step 101: too late
    states[2, 150, 0] = 2 * math.pi  # wraps to upright: still inside
    assert task.success(states, torch.zeros(3, 200)).tolist() == [True, False, True]
    assert task.in_target(torch.tensor([[0.099, 0.0], [-0.101, 0.0]])).tolist() == [True, False]
    assert task.success_return(200) is None
    ok = torch.tensor([[True, True], [True, False]])
    assert task.map_passes(torch.zeros(2, 2), ok, 200).tolist() == [True, False]


def test_state_estimates_and_actions_for_a_control():
    cp, pd = CartPole(), Pendulum()
    theta = torch.tensor([0.3, -2.0])
    state = torch.stack((theta, torch.tensor([1.0, -4.0])), -1)
    assert torch.allclose(pd.estimate_state(pd.observe_clean(state)), state)
    assert torch.equal(cp.action_for(torch.tensor([[-0.1], [2.0]])), torch.tensor([[1, 0], [0, 1]]))
    assert pd.action_for(torch.tensor([[-5.0], [1.0]])).tolist() == [[-2.0], [1.0]]
    for task in (cp, pd):
        action = task.action_for(torch.ones(3, 1))
        task.check_action(action)  # in the format of the task's action spec


def test_labels_and_default_maps_come_from_the_task():
    assert CartPole().label("gravity") == "gravity [m/s²]" and CartPole().label("t") == "t"
    for task in (CartPole(), Pendulum()):
        for pair in task.reward_maps:
            assert set(pair) <= set(task.physics_parameters)


def test_a_task_without_the_optional_rules_says_which_one_is_missing():
    class Bare(Pendulum):
        name = "bare"

    for method in ("success", "in_target", "estimate_state", "pump_control"):
        setattr(Bare, method, getattr(__import__("torchrl_prorl").Task, method))
    bare = Bare()
    assert not bare.provides("success") and Pendulum().provides("success")
    with pytest.raises(NotImplementedError, match=r"'bare' \(Bare\) defines no success rule"):
        bare.success(torch.zeros(1, 2, 2), torch.zeros(1, 2))
    with pytest.raises(NotImplementedError, match="Task.estimate_state"):
        bare.estimate_state(torch.zeros(1, 3))


# -- Acrobot, the third task: nothing outside its file knows it ------------------------------


def test_acrobot_goal_is_the_tip_above_the_bar_and_ends_the_episode():
    task = Acrobot()
    up = torch.tensor([math.pi, 0.0, 0.0, 0.0])  # both links straight up: tip 2 above the pivot
    down = torch.zeros(4)
    level = torch.tensor([math.pi / 2, 0.0, 0.0, 0.0])  # horizontal: tip at the pivot's height
    nan = torch.tensor([float("nan"), 0.0, 0.0, 0.0])
    states = torch.stack([up, down, level, nan])
    u = torch.zeros(4, 1)
    assert task.terminated(states).squeeze(-1).tolist() == [True, False, False, True]
    assert task.reward(states, u).squeeze(-1).tolist() == [0.0, -1.0, -1.0, -1.0]
    episodes = states[:, None].expand(4, 3, 4)
    assert task.success(episodes, torch.zeros(4, 3)).tolist() == [True, False, False, False]
    assert make_task("acrobot").gym_id == "Acrobot-v1"


def test_acrobot_observation_state_estimate_and_actions():
    task = Acrobot()
    state = torch.tensor([[0.5, -2.5, 3.0, -7.0]])
    obs = task.observe_clean(state)
    expected = torch.tensor([[0.5, -2.5]])
    assert torch.allclose(obs[:, [0, 2]], expected.cos()) and torch.allclose(obs[:, [1, 3]], expected.sin())
    assert torch.equal(obs[:, 4:], state[:, 2:])
    assert torch.allclose(task.estimate_state(obs), state)
    torque = task.control(task.action_for(torch.tensor([[-3.0], [0.2], [0.7]])), torch.zeros(3, 1))
    assert torque.squeeze(-1).tolist() == [-1.0, 0.0, 1.0]
    with pytest.raises(ValueError, match="one-hot"):
        task.control(torch.tensor([[1, 1, 0]]), torch.zeros(1, 1))


def test_reward_defaults_to_the_outcome_and_a_task_with_neither_is_refused():
    """CartPole and Acrobot define only ``outcome``: their reward is its first part; a task that
    defines neither ``reward`` nor ``outcome`` says so instead of recursing."""
    from torchrl_prorl.tasks.base import Task

    for task in (CartPole(), Acrobot()):
        state, control = task.initial_state((5,), generator=gen()), torch.zeros(5, task.control_dim)
        assert torch.equal(task.reward(state, control), task.outcome(state, control)[0])

    class Neither(Pendulum):
        reward = Task.reward

    with pytest.raises(NotImplementedError, match="Neither defines neither reward nor outcome"):
        Neither().reward(torch.zeros(2, 2), torch.zeros(2, 1))
