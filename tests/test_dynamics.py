import math

import pytest
import torch
from torchrl.data import LazyTensorStorage, ReplayBuffer

from torchrl_prorl._io import atomic_torch_save
from torchrl_prorl.data import LatinHypercubeSource
from torchrl_prorl.models import DynamicsModel, FitReport
from torchrl_prorl.policy import make_actor_critic, save_policy
from torchrl_prorl.tasks import CartPole, Pendulum, angle_normalize

# Acrobot is left out of the fitted tests: one 0.2 s Runge-Kutta step of two coupled links is far
# harder for the small network than these budgets (20 epochs on 2,000 points leave its
# theta2 error at 0.95 of predicting no change).
TASKS = {"cartpole": CartPole, "pendulum": Pendulum}


def _buffer(td) -> ReplayBuffer:
    buffer = ReplayBuffer(storage=LazyTensorStorage(td.shape[0]))
    buffer.extend(td)
    return buffer


# Short training for a small data set: a larger rate, decayed, no weight decay.
FAST = {"epochs": 20, "lr": 3e-3, "schedule": "cosine", "weight_decay": 0.0}


def _fit(model, buffer, **kwargs) -> FitReport:
    torch.manual_seed(0)
    return model.fit(buffer, progress=False, **{**FAST, **kwargs})


@pytest.fixture(scope="module", params=sorted(TASKS))
def fitted(request):
    """A dynamics model fitted on 2,000 LHS points, its report, and fresh test transitions."""
    task = TASKS[request.param]()
    torch.manual_seed(0)
    model = DynamicsModel(task)
    report = _fit(model, LatinHypercubeSource(task, seed=0).make_buffer(2000))
    return model, report, LatinHypercubeSource(task, seed=1).sample(1000)


def test_fit_beats_predicting_no_change(fitted):
    model, report, test = fitted
    task = model.task
    with torch.no_grad():
        predicted = model(test["state"], test["control"], test["params"])
    model_rmse = model.delta(test["next", "state"], predicted).pow(2).mean(0).sqrt()
    still_rmse = model.delta(test["next", "state"], test["state"]).pow(2).mean(0).sqrt()
    assert (model_rmse < 0.5 * still_rmse).all(), (model_rmse, still_rmse)
    assert list(report.nrmse) == list(task.state_names)
    assert all(0 <= v < 0.5 for v in report.nrmse.values()), report.nrmse
    assert len(report.loss) == len(report.holdout_loss) == 20
    assert report.loss[-1] < report.loss[0]
    assert (report.num_train, report.num_holdout) == (1800, 200)
    assert report.steps == 20 * math.ceil(1800 / 32)


def test_save_load_round_trip_is_exact(fitted, tmp_path):
    model = fitted[0]
    path = tmp_path / "dynamics.pt"
    model.save(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dynamics.pt"]
    loaded = DynamicsModel.load(path)
    assert loaded.task.name == model.task.name
    assert (loaded.hidden, loaded.activation, loaded.log_params, loaded.clamp) == (
        model.hidden, model.activation, model.log_params, model.clamp
    )
    for name, value in model.state_dict().items():
        assert torch.equal(loaded.state_dict()[name], value), name
    test = fitted[2]
    with torch.no_grad():
        args = (test["state"], test["control"], test["params"])
        assert torch.equal(loaded(*args), model(*args))


def test_save_load_keeps_dtype(tmp_path):
    model = DynamicsModel(Pendulum(), hidden=(8,), activation="tanh").double()
    model.save(tmp_path / "m.pt")
    loaded = DynamicsModel.load(tmp_path / "m.pt")
    assert loaded.in_loc.dtype == torch.float64 and loaded.hidden == (8,)
    assert all(torch.equal(a, b) for a, b in zip(loaded.parameters(), model.parameters()))


def test_angles_do_not_jump_at_pi():
    torch.manual_seed(0)
    task = Pendulum()
    model = DynamicsModel(task)
    _fit(model, LatinHypercubeSource(task, seed=0).make_buffer(500), epochs=2)
    theta_dot = torch.linspace(-8, 8, 9)
    below = torch.stack([torch.full_like(theta_dot, math.pi - 1e-6), theta_dot], -1)
    above = torch.stack([torch.full_like(theta_dot, -math.pi + 1e-6), theta_dot], -1)
    control = torch.linspace(-2, 2, 9).unsqueeze(-1)
    params = task.default_uncertainty().nominal((9,))
    with torch.no_grad():
        a, b = model(below, control, params), model(above, control, params)
    assert angle_normalize(a[:, 0] - b[:, 0]).abs().max() < 1e-4
    assert (a[:, 1] - b[:, 1]).abs().max() < 1e-4
    assert ((a[:, 0] >= -math.pi) & (a[:, 0] < math.pi)).all()


def test_clamp_keeps_predictions_in_the_training_range():
    torch.manual_seed(0)
    task = Pendulum()
    model = DynamicsModel(task)
    _fit(model, LatinHypercubeSource(task, seed=0).make_buffer(500), epochs=1)
    assert model.out_high[1] <= task.max_speed and model.out_low[1] >= -task.max_speed
    assert math.isinf(model.out_high[0]) and math.isinf(model.out_low[0])  # the angle wraps
    state = torch.tensor([[0.0, 7.9], [0.0, -7.9]])
    params = task.default_uncertainty().nominal((2,))
    params["l"] = torch.full((2,), 0.1)  # a short pendulum: a huge acceleration
    with torch.no_grad():
        predicted = model(state, torch.tensor([[2.0], [-2.0]]), params)
    assert (predicted[:, 1] <= model.out_high[1]).all()
    assert (predicted[:, 1] >= model.out_low[1]).all()


def test_forward_chunks_huge_batches():
    model = DynamicsModel(CartPole())
    n = 70_000  # more than one chunk of 65,536 rows
    generator = torch.Generator().manual_seed(0)
    state = torch.rand(n, 4, generator=generator) - 0.5
    control = torch.rand(n, 1, generator=generator)
    params = CartPole().default_uncertainty().sample((n,), generator=generator)
    with torch.no_grad():
        whole = model(state, control, params)
        parts = torch.cat([model(s, c, params[i]) for s, c, i in zip(
            state.split(1000), control.split(1000), torch.arange(n).split(1000))])
    torch.testing.assert_close(whole, parts)


def test_mismatched_task_raises(tmp_path):
    cartpole = DynamicsModel(CartPole())
    cartpole.save(tmp_path / "cartpole.pt")
    with pytest.raises(ValueError, match="'cartpole' with 9 inputs.*'pendulum' needs 7 inputs"):
        DynamicsModel.load(tmp_path / "cartpole.pt", task=Pendulum())
    atomic_torch_save({"class": "PolicyModule"}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="holds a PolicyModule file, not a DynamicsModel"):
        DynamicsModel.load(tmp_path / "other.pt")
    actor, _ = make_actor_critic(CartPole())
    save_policy(tmp_path / "policy.pt", actor, CartPole())
    with pytest.raises(ValueError, match=r"holds a policy file \(save_policy\), not a DynamicsModel"):
        DynamicsModel.load(tmp_path / "policy.pt")
    params = CartPole().default_uncertainty().nominal((2,)).exclude("gravity")
    with pytest.raises(ValueError, match=r"missing \['gravity'\]"):
        cartpole(torch.zeros(2, 4), torch.zeros(2, 1), params)
    with pytest.raises(ValueError, match=r"shape \[\*batch, 4\]"):
        cartpole(torch.zeros(2, 2), torch.zeros(2, 1), params)
    params = CartPole().default_uncertainty().nominal((2,))
    with pytest.raises(ValueError, match=r"control must have shape \[\*batch, 1\]"):
        cartpole(torch.zeros(2, 4), torch.zeros(2, 2), params)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"holdout": 0.0}, "holdout must lie in"),
        ({"loss": "l1"}, "loss must be one of"),
        ({"epochs": 0}, "epochs must be an int >= 1"),
        ({"schedule": "step"}, "schedule must be one of"),
    ],
)
def test_fit_checks_its_arguments(kwargs, match):
    buffer = LatinHypercubeSource(Pendulum(), seed=0).make_buffer(16)
    with pytest.raises(ValueError, match=match):
        DynamicsModel(Pendulum()).fit(buffer, progress=False, **kwargs)


def test_log_params_needs_positive_parameters():
    td = LatinHypercubeSource(Pendulum(), seed=0).sample(16)
    td["params", "m"][0] = 0.0
    with pytest.raises(ValueError, match="must be > 0"):
        DynamicsModel(Pendulum()).fit(_buffer(td), progress=False)
    DynamicsModel(Pendulum(), log_params=False).fit(_buffer(td), epochs=1, progress=False)


def test_a_parameter_fixed_in_phi_stays_finite():
    task = CartPole()
    phi = task.default_uncertainty().fixed_at_nominal()
    model = DynamicsModel(task)
    report = _fit(model, LatinHypercubeSource(task, phi, seed=0).make_buffer(300), epochs=2)
    assert all(math.isfinite(v) for v in report.nrmse.values())
    assert torch.equal(model.in_scale[-4:], torch.ones(4))  # constant φ inputs: centred only
    with torch.no_grad():
        out = model(torch.zeros(3, 4), torch.ones(3, 1), task.default_uncertainty().sample((3,)))
    assert out.isfinite().all()


@pytest.mark.parametrize("key", [("state",), ("next", "state"), ("control",)])
def test_fit_refuses_a_nonfinite_transition_naming_it(key):
    # today one NaN row trains the whole network to NaN weights without an error
    td = LatinHypercubeSource(Pendulum(), seed=0).sample(64)
    td[key][17, 0] = float("nan")
    with pytest.raises(ValueError, match=r"1 transitions with non-finite (features|targets) \[.*\] \(rows \[17\]\)"):
        DynamicsModel(Pendulum()).fit(_buffer(td), epochs=1, progress=False)


def test_fit_stops_when_training_diverges():
    buffer = LatinHypercubeSource(Pendulum(), seed=0).make_buffer(64)
    with pytest.raises(
        FloatingPointError,
        match=r"diverged: the loss of epoch 1 is (nan|inf); lower lr \(got 1e\+30\)",
    ):
        DynamicsModel(Pendulum()).fit(buffer, epochs=3, lr=1e30, progress=False)


def test_a_model_with_nonfinite_weights_does_not_load(tmp_path):
    model = DynamicsModel(Pendulum())
    with torch.no_grad():
        model.net[0].weight[0, 0] = float("nan")
    model.save(tmp_path / "surrogate.pt")
    with pytest.raises(
        ValueError,
        match=r"surrogate.pt holds a DynamicsModel with non-finite weights \['net.0.weight'\]",
    ):
        DynamicsModel.load(tmp_path / "surrogate.pt")


def test_a_tiny_dataset_holds_out_two_rows_and_reports_a_finite_error():
    """Today 10 rows at holdout=0.1 hold out one, whose std is NaN: nrmse NaN, and its keys
    then vanish from metrics.json."""
    td = LatinHypercubeSource(Pendulum(), seed=0).sample(10)
    buffer = ReplayBuffer(storage=LazyTensorStorage(10))
    buffer.extend(td)
    report = DynamicsModel(Pendulum(), hidden=(8,)).fit(buffer, epochs=1, progress=False)
    assert report.num_holdout == 2
    assert all(math.isfinite(v) for v in report.nrmse.values()), report.nrmse


@pytest.fixture(scope="module")
def ensemble():
    """A 3-member ensemble fitted on 2,000 Pendulum LHS points, and fresh test transitions."""
    torch.manual_seed(0)
    model = DynamicsModel(Pendulum(), members=3)
    report = _fit(model, LatinHypercubeSource(Pendulum(), seed=0).make_buffer(2000))
    return model, report, LatinHypercubeSource(Pendulum(), seed=1).sample(600)


def _member(model: DynamicsModel, e: int, test) -> torch.Tensor:
    """The next states that member ``e`` alone predicts for ``test``."""
    x = model._features(test["state"], test["control"], test["params"])
    z = model.net(((x - model.in_loc) / model.in_scale).expand(model.members, -1, -1))[e]
    return model.task.wrap(test["state"] + model._output(z, test["state"]))


def test_an_ensemble_row_is_predicted_by_the_member_of_its_index(ensemble):
    model, _, test = ensemble
    with torch.no_grad():
        predicted = model(test["state"], test["control"], test["params"])
        members = [_member(model, e, test) for e in range(3)]
    for e in range(3):
        torch.testing.assert_close(predicted[e::3], members[e][e::3])
    # the members were drawn and trained apart: they disagree, yet each has learned the physics
    assert (members[0] - members[1]).abs().max() > 1e-3
    still = model.delta(test["next", "state"], test["state"]).pow(2).mean(0).sqrt()
    for prediction in members:
        error = model.delta(test["next", "state"], prediction).pow(2).mean(0).sqrt()
        assert (error < 0.5 * still).all(), (error, still)


def test_an_ensemble_keeps_a_row_s_member_across_shapes_and_chunks(ensemble, monkeypatch):
    model, _, test = ensemble
    args = (test["state"], test["control"], test["params"])
    with torch.no_grad():
        flat = model(*args)
        # [200, 3] rows flatten to the same order: the same member for every row
        folded = model(*(a.reshape(200, 3, *a.shape[1:]) for a in args[:2]),
                       test["params"].reshape(200, 3))
        monkeypatch.setattr("torchrl_prorl.models.dynamics._CHUNK", 100)  # chunks of 99 rows
        chunked = model(*args)
    assert torch.equal(folded.reshape(600, -1), flat)
    torch.testing.assert_close(chunked, flat)  # members differ by far more than rounding


def test_an_ensemble_round_trips_and_reports_its_members(ensemble, tmp_path):
    model, report, test = ensemble
    assert all(0 <= v < 0.5 for v in report.nrmse.values()), report.nrmse
    model.save(tmp_path / "ensemble.pt")
    loaded = DynamicsModel.load(tmp_path / "ensemble.pt")
    assert loaded.members == 3 and "members=3" in repr(loaded)
    with torch.no_grad():
        args = (test["state"], test["control"], test["params"])
        assert torch.equal(loaded(*args), model(*args))


@pytest.mark.parametrize("members", [0, -1, 1.5, True])
def test_members_must_be_a_positive_int(members):
    with pytest.raises(ValueError, match="members must be an int >= 1"):
        DynamicsModel(Pendulum(), members=members)
