import logging

import pytest
import torch
from tensordict.nn import TensorDictModule
from torchrl.collectors import Collector
from torchrl.envs import Compose, ObservationNorm, RewardSum, StepCounter, TransformedEnv
from torchrl.envs.utils import check_env_specs

from torchrl_prorl.data import LatinHypercubeSource
from torchrl_prorl.envs.surrogate import SurrogateEnv
from torchrl_prorl.models import DynamicsModel
from torchrl_prorl.tasks import Acrobot, CartPole, Pendulum
from torchrl_prorl.uncertainty import Fixed

TASKS = {"cartpole": CartPole, "pendulum": Pendulum, "acrobot": Acrobot}


@pytest.fixture(scope="module", params=sorted(TASKS))
def model(request) -> DynamicsModel:
    """A dynamics model fitted briefly on 1,000 LHS points."""
    task = TASKS[request.param]()
    torch.manual_seed(0)
    model = DynamicsModel(task)
    buffer = LatinHypercubeSource(task, seed=0).make_buffer(1000)
    model.fit(buffer, epochs=5, lr=3e-3, weight_decay=0.0, progress=False)
    return model


def _rollout(env, steps=5, seed=0):
    torch.manual_seed(seed)  # rollout()'s random actions come from torch's global generator
    return env.rollout(steps, break_when_any_done=False)


@pytest.mark.parametrize(
    "batch_size, num_realizations, hold",
    [((3,), None, False), ((3,), 4, False), ((3,), 4, True), ((), 5, True)],
)
def test_check_env_specs(model, batch_size, num_realizations, hold):
    env = SurrogateEnv(
        model,
        batch_size=batch_size,
        num_realizations=num_realizations,
        hold_realizations=hold,
        seed=0,
    )
    check_env_specs(env, seed=0)
    td = _rollout(env)
    assert td["next", "surrogate_nonfinite"].shape == (*batch_size, 5, 1)
    assert not td["next", "surrogate_nonfinite"].any() and env.nonfinite_count == 0
    assert env.is_surrogate
    if num_realizations is not None:
        rz = td["next", "realizations", "state"]
        assert rz.shape == (*batch_size, 5, num_realizations, model.task.state_dim)
        assert (rz.std(-2) > 0).any()  # K different φ (and control noises) per step


def test_the_transition_is_one_model_call_per_step_and_per_realization_set(model, monkeypatch):
    task = model.task
    quiet = task.default_uncertainty().replace(**{task.control_noise: Fixed(0.0)})
    env = SurrogateEnv(model, quiet, batch_size=(3,), num_realizations=4, hold_realizations=True)
    shapes = []
    forward = model.forward

    def recording(state, control, params):
        shapes.append(tuple(state.shape))
        return forward(state, control, params)

    monkeypatch.setattr(model, "forward", recording)
    td = env.reset()
    td["action"] = env.action_spec.rand()
    out = env.step(td)["next"]
    assert shapes == [(3, task.state_dim), (3, 4, task.state_dim)]
    control = task.control(td["action"], torch.zeros(3, 1))
    with torch.no_grad():
        expected = forward(td["state"], control, td["params"])
        expected_k = forward(
            td["state"].unsqueeze(1).expand(3, 4, -1),
            control.unsqueeze(1).expand(3, 4, 1),
            td["realization_params"],
        )
    assert torch.equal(out["state"], expected)
    assert torch.equal(out["realizations", "state"], expected_k)


def test_realizations_are_reproducible_under_a_seed(model):
    def realizations(seed):
        env = SurrogateEnv(model, batch_size=(2,), num_realizations=6, seed=seed)
        return _rollout(env)

    a, b, c = realizations(3), realizations(3), realizations(4)
    assert (a == b).all()
    assert not torch.equal(a["next", "realizations", "state"], c["next", "realizations", "state"])


def test_nonfinite_predictions_are_flagged_counted_and_made_safe(monkeypatch, caplog):
    torch.manual_seed(0)
    task = Pendulum()  # no failure state: every termination below comes from a NaN
    model = DynamicsModel(task)
    forward = model.forward

    def poisoned(state, control, params):
        out = forward(state, control, params).clone()
        out[..., 0, :] = float("nan")  # env 0 of a step, realization 0 of every env
        return out

    monkeypatch.setattr(model, "forward", poisoned)
    env = SurrogateEnv(model, batch_size=(3,), num_realizations=4, seed=0)
    with caplog.at_level(logging.WARNING, logger="torchrl_prorl.envs.surrogate"):
        td = _rollout(env, steps=2)
    warnings = [r for r in caplog.records if "non-finite" in r.getMessage()]
    assert len(warnings) == 1
    assert env.nonfinite_count == 2 * (1 + 3)  # per step: env 0, and realization 0 of 3 envs
    nxt = td["next"]
    assert nxt["surrogate_nonfinite"].all()  # each env had a non-finite realization
    for _, value in nxt.items(True, True):
        if value.is_floating_point():
            assert value.isfinite().all()
    # env 0 keeps its state and fails; the others step on
    assert torch.equal(nxt["state"][0, 0], td["state"][0, 0])
    assert nxt["terminated"][0].all() and nxt["done"][0].all()
    assert not nxt["terminated"][1:].any()
    assert (nxt["reward"][0] <= task.threshold - 1).all()
    rz = nxt["realizations"]
    assert rz["terminated"][:, :, 0].all() and not rz["terminated"][:, :, 1:].any()
    assert (rz["reward"][:, :, 0] <= task.threshold - 1).all()
    assert torch.equal(rz["state"][:, :, 0], td["state"])


@pytest.mark.parametrize("with_policy", [False, True])
def test_runs_under_a_collector_with_transforms(model, with_policy):
    task = model.task
    base = SurrogateEnv(model, batch_size=(4,), num_realizations=8, seed=0)
    env = TransformedEnv(
        base,
        Compose(
            StepCounter(max_steps=200),
            RewardSum(),
            ObservationNorm(in_keys=["observation"], standard_normal=True),
        ),
    )
    env.transform[-1].init_stats(num_iter=20, reduce_dim=(0, 1), cat_dim=1)
    check_env_specs(env, seed=0)
    policy = None
    if with_policy:  # reads the normalised observation
        actor = torch.nn.Linear(task.observation_dim, env.action_spec.shape[-1])
        policy = TensorDictModule(actor, in_keys=["observation"], out_keys=["action"])
        if task.discrete:
            policy = TensorDictModule(
                lambda obs: torch.nn.functional.one_hot(actor(obs).argmax(-1), actor.out_features),
                in_keys=["observation"],
                out_keys=["action"],
            )
    collector = Collector(
        env,
        policy,
        frames_per_batch=40,
        total_frames=120,
        auto_register_policy_transforms=False,
    )
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 3
    for batch in batches:
        assert batch.batch_size == (4, 10)
        assert batch["next", "realizations", "state"].shape == (4, 10, 8, task.state_dim)
        assert batch["next", "episode_reward"].isfinite().all()
        assert (batch["next", "step_count"] <= 200).all()
    assert batches[-1]["next", "observation"].abs().mean() < 10  # normalised


def test_the_model_must_be_a_dynamics_model():
    with pytest.raises(TypeError, match="model must be a DynamicsModel, got Linear"):
        SurrogateEnv(torch.nn.Linear(2, 2))


def _poisoned_model(value: float) -> DynamicsModel:
    """A Pendulum model whose prediction for env 0 (and realization 0) is ``value``."""
    torch.manual_seed(0)
    model = DynamicsModel(Pendulum())
    forward = model.forward

    def poisoned(state, control, params):
        out = forward(state, control, params).clone()
        out[..., 0, :] = value
        return out

    model.forward = poisoned
    return model


def test_a_finite_but_absurd_prediction_whose_reward_is_infinite_is_flagged():
    env = SurrogateEnv(_poisoned_model(1e30), batch_size=(3,), num_realizations=4, seed=0)
    nxt = _rollout(env, steps=1)["next"]
    # today: reward -inf, neither terminated nor flagged
    assert nxt["surrogate_nonfinite"][:, 0, 0].all()
    assert nxt["terminated"][0].all() and nxt["done"][0].all()
    assert nxt["reward"][0, 0].item() == pytest.approx(Pendulum.threshold - 1)
    assert nxt["reward"].isfinite().all() and nxt["realizations", "reward"].isfinite().all()


def test_a_nan_input_state_gets_the_capped_reward_through_reliability_and_shaping():
    from torchrl_prorl.transforms import ReliabilityTransform, RewardShaping

    task = Pendulum()
    env = SurrogateEnv(DynamicsModel(task), batch_size=(2,), num_realizations=4, seed=0)
    env = TransformedEnv(
        env,
        Compose(
            ReliabilityTransform(task.threshold, next_state="env"),
            RewardShaping(1.0, scale=task.reward_scale),
        ),
    )
    td = env.reset()
    td["state"][0] = float("nan")
    td["action"] = torch.zeros(2, 1)
    nxt = env.step(td)["next"]
    # today: flagged, but torch.minimum lets the NaN reward through and RewardShaping carries it
    assert nxt["surrogate_nonfinite"][0].item() and nxt["done"][0].item()
    assert nxt["task_reward"][0].item() == pytest.approx(task.threshold - 1)
    assert nxt["reward"].isfinite().all()
