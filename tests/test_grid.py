"""The grid protocol (RRLS / M2TD3) for any task: axes, per-point means, worst case and average."""
import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule

from torchrl_prorl.evaluation import grid_axes, grid_protocol, run_episodes
from torchrl_prorl.tasks import CartPole, Pendulum
from torchrl_prorl.uncertainty import Fixed, Uniform


def _push_right():
    return TensorDictModule(lambda o: torch.tensor([0, 1]).expand(*o.shape[:-1], 2),
                            ["observation"], ["action"])


def test_axes_span_a_uniform_set_and_two_stds_of_a_gaussian():
    task = Pendulum()
    phi = task.default_uncertainty().replace(m=Uniform(0.5, 1.5), g=Fixed(10.0))
    axes = grid_axes(task, phi, values=10)
    assert list(axes) == ["m", "l"]  # a fixed parameter is no axis
    assert torch.allclose(axes["m"], torch.linspace(0.5, 1.5, 10, dtype=torch.float64))
    d = phi["l"].distribution
    assert axes["l"][0] == pytest.approx(max(d.mean - 2 * d.std, d.low))
    assert axes["l"][-1] == pytest.approx(min(d.mean + 2 * d.std, d.high))
    with pytest.raises(ValueError, match="values must be an int >= 2, got 1"):
        grid_axes(task, values=1)


def test_each_points_mean_is_that_of_its_own_episodes():
    # no noise: CartPole pushed right is deterministic given φ, so a point's mean return is that
    # of episodes run at its φ alone
    task = CartPole()
    phi = task.default_uncertainty().replace(
        noise_force=Fixed(0.0), noise_x=Fixed(0.0), noise_x_dot=Fixed(0.0),
        noise_theta=Fixed(0.0), noise_theta_dot=Fixed(0.0),
    )
    scores = grid_protocol(_push_right(), task, phi, values=3, episodes=2, horizon=60, batch=7)
    assert scores.returns.shape == (3, 3, 3, 3)
    for flat in (0, 40, 80):
        point = scores.point(flat)
        params = TensorDict({k: torch.full((2,), v) for k, v in point.items()}, batch_size=[2])
        alone = run_episodes(_push_right(), task, phi, episodes=2, horizon=60, params=params,
                             initial_state=torch.zeros(2, 4))
        index = torch.unravel_index(torch.tensor(flat), scores.returns.shape)
        # p0 differs (drawn), so compare within a step: a 1-step change of the falling time
        assert abs(scores.returns[index] - alone.returns.double().mean()) <= 3
    s = scores.summary()
    assert s["worst_return"] <= s["average_return"] and s["points"] == 81
    assert scores.returns.flatten()[torch.tensor(0)] >= 0


def test_episodes_and_the_grid_on_a_surrogate_step_the_surrogate_not_the_simulator():
    from torchrl.envs.utils import step_mdp

    from torchrl_prorl.envs import SurrogateEnv
    from torchrl_prorl.models import DynamicsModel

    task = CartPole()
    torch.manual_seed(0)
    model = DynamicsModel(task)  # untrained: its physics are far from CartPole's
    on_model = run_episodes(_push_right(), task, episodes=4, horizon=20, seed=3, model=model)
    exact = run_episodes(_push_right(), task, episodes=4, horizon=20, seed=3)
    env = SurrogateEnv(model, batch_size=(4,), seed=3)
    td = env.reset()
    with torch.no_grad():
        for t in range(3):  # the same draws, the same surrogate steps
            td = env.step(_push_right()(td))
            assert torch.equal(on_model.states[:, t], td["next", "state"])
            td = step_mdp(td)
    assert torch.equal(on_model.initial_state, exact.initial_state)  # p0 from the same seed
    assert not torch.allclose(on_model.states[:, 0], exact.states[:, 0])
    grid = grid_protocol(_push_right(), task, values=2, episodes=2, horizon=20, model=model)
    assert not torch.equal(grid.returns, grid_protocol(_push_right(), task, values=2, episodes=2,
                                                       horizon=20).returns)
    with pytest.raises(ValueError, match="model must be a DynamicsModel of task 'cartpole', got 'pendulum'"):
        run_episodes(_push_right(), task, episodes=2, horizon=5, model=DynamicsModel(Pendulum()))
