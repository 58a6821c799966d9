"""The Φ sampler: one split of Φ by kind and one order of draws for envs, sources, bridge."""
import pytest
import torch

from torchrl_prorl.data import RandomRolloutSource
from torchrl_prorl.envs import ProbabilisticEnv
from torchrl_prorl.sampling import PhiSampler
from torchrl_prorl.tasks import CartPole, Pendulum
from torchrl_prorl.uncertainty import Kind


@pytest.mark.parametrize("task", [CartPole(), Pendulum()], ids=lambda t: t.name)
def test_phi_is_split_by_kind(task):
    sampler = PhiSampler(task, seed=0)
    assert sampler.dynamics.names == list(task.physics_parameters)
    assert sampler.control.names == [task.control_noise]
    assert set(sampler.observation.names) == {n for n in task.observation_noise if n}
    assert all(p.kind is Kind.OBSERVATION for p in sampler.observation.parameters.values())


@pytest.mark.parametrize("task", [CartPole(), Pendulum()], ids=lambda t: t.name)
def test_env_reset_draws_what_the_sampler_draws(task):
    td = ProbabilisticEnv(task, batch_size=(5,), seed=7).reset()
    sampler = PhiSampler(task, seed=7)
    params, state = sampler.draw_params((5,)), sampler.initial_state((5,))
    for n in task.physics_parameters:
        assert torch.equal(td["params", n], params[n])
    assert torch.equal(td["state"], state)


def test_random_rollouts_draw_with_the_same_sampler():
    task = CartPole()
    td = RandomRolloutSource(task, seed=3, num_envs=4).sample(4)
    sampler = PhiSampler(task, seed=3)
    state, params = sampler.initial_state((4,)), sampler.draw_params((4,))
    assert torch.equal(td["state"], state)
    assert torch.equal(td["params", "masspole"], params["masspole"])


def test_variations():
    task = Pendulum()
    phi = PhiSampler(task, seed=0).draw_params((64,))
    t = torch.zeros(64, 1, dtype=torch.int64)
    assert PhiSampler(task, seed=0).vary(phi, t) is phi
    drift = PhiSampler(task, variation="drift", drift_std=0.5, seed=0)
    moved = drift.vary(phi, t)
    uncertainty = task.default_uncertainty()
    for n in task.physics_parameters:
        d = uncertainty[n].distribution
        assert (moved[n] != phi[n]).any()
        assert ((moved[n] >= d.low) & (moved[n] <= d.high)).all()
    abrupt = PhiSampler(task, variation="abrupt", change_step=3, seed=0)
    assert torch.equal(abrupt.vary(phi, t + 2)["m"], phi["m"])
    assert (abrupt.vary(phi, t + 3)["m"] != phi["m"]).all()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"variation": "sudden"}, "variation must be one of"),
        ({"drift_std": -1.0}, "drift_std must be a finite number >= 0.0, got -1.0"),
        ({"change_step": -1}, "change_step must be an int >= 0, got -1"),
        ({"dtype": torch.int64}, "dtype must be"),
    ],
)
def test_bad_arguments_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PhiSampler(Pendulum(), **kwargs)
    with pytest.raises(TypeError, match="must be an Uncertainty"):
        PhiSampler(Pendulum(), {"m": 1.0})


def test_mixed_splits_the_rows_into_static_drift_and_abrupt():
    task = Pendulum()
    phi = PhiSampler(task, seed=0).draw_params((9,))
    mixed = PhiSampler(task, variation="mixed", drift_std=0.5, change_step=3, seed=0)
    static, drifting, abrupt = (torch.arange(9) % 3 == i for i in range(3))
    before = mixed.vary(phi, torch.full((9, 1), 2))
    at = mixed.vary(phi, torch.full((9, 1), 3))
    for n in task.physics_parameters:
        assert torch.equal(before[n][static | abrupt], phi[n][static | abrupt])
        assert (before[n][drifting] != phi[n][drifting]).all()
        assert torch.equal(at[n][static], phi[n][static])
        assert (at[n][abrupt] != phi[n][abrupt]).all()
    with pytest.raises(ValueError, match=r"params must have one batch dim \[B\], got batch_size \[\]"):
        mixed.vary(phi[0], torch.full((1,), 3))


@pytest.mark.parametrize("variation", ["drift", "abrupt", "mixed"])
def test_a_varying_phi_needs_a_physics_parameter_to_vary(variation):
    task = Pendulum()
    nominal = task.default_uncertainty().fixed_at_nominal()
    with pytest.raises(
        ValueError,
        match=rf"variation='{variation}' moves φ .* fixes every physics parameter of pendulum",
    ):
        PhiSampler(task, nominal, variation=variation)
    assert PhiSampler(task, nominal).variation == "static"  # a fixed Φ is fine held static
