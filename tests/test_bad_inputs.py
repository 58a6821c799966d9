"""Bad input over the public API and the recipes' settings, one table (issue 13).

Each row gives a call, the error it must raise, and a piece of text the message must hold: the
offending value as given (or the key it lacks), so that the user sees what to change.
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch
from hydra.errors import ConfigCompositionException
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, ReplayBuffer

from torchrl_prorl import (
    DynamicsModel,
    Fixed,
    LatinHypercubeSource,
    Parameter,
    ProbabilisticEnv,
    ReliabilityTransform,
    SurrogateEnv,
    TruncatedNormal,
    Uncertainty,
    Uniform,
    load_policy,
    make_task,
)
from torchrl_prorl.data import DatasetError, VisitedStateSource, load_buffer
from torchrl_prorl.policy import make_actor_critic, save_policy
from torchrl_prorl.tasks import CartPole, Pendulum
from torchrl_prorl.training import load_checkpoint, save_checkpoint
from torchrl_prorl.transforms import RewardShaping, reliability

RECIPES = Path(__file__).resolve().parents[1] / "recipes"
NAN, INF = math.nan, math.inf

PENDULUM, CARTPOLE = Pendulum(), CartPole()
PHI = PENDULUM.default_uncertainty()


def _phi(**distributions):
    return PENDULUM.default_uncertainty().replace(**distributions)


def _params(**values):
    params = PHI.select("physical", "environmental").nominal((2,))
    for name, value in values.items():
        params[name] = torch.tensor([1.0, value])
    return TensorDict(params=params, batch_size=(2,))


def _state(value):
    state = torch.zeros(2, 2)
    state[1, 1] = value
    return TensorDict(state=state, batch_size=(2,))


def _gym_reset(**options):
    """``reset(options=...)`` of the gymnasium id ``torchrl_prorl/Pendulum-v1``."""
    return _gym_make().reset(options=options)


def _gym_make(**kwargs):
    import gymnasium as gym

    return gym.make("torchrl_prorl/Pendulum-v1", **kwargs)


def _gym_params(**values):
    return {"m": 1.0, "l": 1.0, "g": 10.0, **values}


def _never_called(observation):
    raise AssertionError("the policy ran before the settings were checked")


def _score(policy=_never_called, **kwargs):
    from torchrl_prorl.evaluation import score_policy

    return score_policy(policy, "torchrl_prorl/Pendulum-v1", **{"episodes": 4, **kwargs})


def _run_episodes(**kwargs):
    from torchrl_prorl.evaluation import run_episodes

    return run_episodes(_never_called, PENDULUM, **{"episodes": 4, **kwargs})


def _buffer(td):
    buffer = ReplayBuffer(storage=LazyTensorStorage(td.shape[0]))
    buffer.extend(td)
    return buffer


def _nan_row_buffer():
    td = LatinHypercubeSource(PENDULUM, seed=0).sample(32)
    td["next", "state"][5, 1] = NAN
    return _buffer(td)


def _write(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def _truncated(save, path: Path) -> Path:
    save(path)
    return _write(path, path.read_bytes()[:100])


def _policy_file(path: Path) -> Path:
    actor, _ = make_actor_critic(CARTPOLE, hidden=(4,))
    return save_policy(path, actor, CARTPOLE, hidden=(4,))


def _other_task_dataset(path: Path) -> Path:
    LatinHypercubeSource(CARTPOLE, seed=0).make_buffer(10, path)
    return path


def _settings(recipe: str, override):
    """``start_run`` on a recipe's config with its override(s) (or those a function of the
    test's directory gives, for settings that name a file it writes), in a fresh directory."""
    from hydra import compose, initialize_config_dir
    from prorl_recipes.config import check_settings
    from prorl_recipes.run import start_run

    name, task = recipe.split("/")

    def start(tmp: Path):
        given = override(tmp) if callable(override) else override
        with initialize_config_dir(str(RECIPES / "conf"), version_base="1.3"):
            overrides = [given] if isinstance(given, str) else list(given)
            cfg = compose(name, overrides=[f"task={task}", *overrides])
        # what an entry point does: the settings checked, then the run started
        check_settings(cfg)
        start_run(cfg, tmp / "run")

    return start


_VISITED = ["data.source=visited", "data.explore_steps=500"]


def _explore_with(save):
    """The overrides of data.source=visited exploring with the policy file ``save`` writes."""
    return lambda tmp: [*_VISITED, f"data.explore_policy={save(tmp / 'explore.pt')}"]


# (id, call of tmp_path, error type, text the message must contain)
CASES = [
    # -- Φ ----------------------------------------------------------------------------------
    ("std-negative", lambda t: TruncatedNormal(1.0, -0.1).validate("m"), ValueError, "-0.1"),
    ("mean-nan", lambda t: TruncatedNormal(NAN, 0.1).validate("m"), ValueError, "nan"),
    ("mean-str", lambda t: TruncatedNormal("1.0", 0.1).validate("m"), TypeError, "'1.0'"),
    ("std-tensor", lambda t: TruncatedNormal(1.0, torch.tensor(0.5)).validate("m"), TypeError, "tensor(0.5"),
    ("uniform-reversed", lambda t: Uniform(2.0, 1.0).validate("m"), ValueError, "[2.0, 1.0]"),
    ("fixed-inf", lambda t: Fixed(INF).validate("m"), ValueError, "inf"),
    ("kind-unknown", lambda t: Parameter("m", Fixed(1.0), "bogus"), ValueError, "'bogus'"),
    ("parameter-twice", lambda t: Uncertainty([PHI["m"], PHI["m"]]), ValueError, "'m'"),
    ("parameter-unknown", lambda t: PHI["mass"], ValueError, "'mass'"),
    ("sample-int-dtype", lambda t: PHI.sample((2,), dtype=torch.int64), TypeError, "torch.int64"),
    ("grid-one-point", lambda t: PHI.grid("m", "l", n=1), ValueError, "got 1"),
    ("grid-same-axis", lambda t: PHI.grid("m", "m"), ValueError, "'m' twice"),
    ("icdf-columns", lambda t: PHI.icdf(torch.rand(4, 2)), ValueError, "(4, 2)"),
    # -- tasks ------------------------------------------------------------------------------
    ("torque-limit", lambda t: Pendulum(max_torque=-1.0), ValueError, "-1.0"),
    ("force-zero", lambda t: CartPole(force_mag=0), ValueError, "got 0"),
    ("task-unknown", lambda t: make_task("double_pendulum"), ValueError, "'double_pendulum'"),
    ("mass-negative", lambda t: PENDULUM.check_uncertainty(_phi(m=TruncatedNormal(-1, 0.1, -1.9, -0.1))), ValueError, "-1.9"),
    ("length-zero", lambda t: PENDULUM.check_uncertainty(_phi(l=Fixed(0.0))), ValueError, "reaches 0.0"),
    ("mass-untruncated", lambda t: PENDULUM.check_uncertainty(_phi(m=TruncatedNormal(1.0, 0.3))), ValueError, "-inf"),
    ("phi-lacks-g", lambda t: PENDULUM.check_uncertainty(PHI.select("physical")), ValueError, "'g'"),
    ("torque-nan", lambda t: PENDULUM.control(torch.tensor([[NAN]]), torch.zeros(1, 1)), ValueError, "[nan]"),
    ("onehot-both", lambda t: CARTPOLE.control(torch.tensor([[1, 1]]), torch.zeros(1, 1)), ValueError, "[1, 1]"),
    ("onehot-nan", lambda t: CARTPOLE.control(torch.full((1, 2), NAN), torch.zeros(1, 1)), ValueError, "[nan, nan]"),
    ("state-width", lambda t: PENDULUM.observe(torch.zeros(3, 3)), ValueError, "(3, 3)"),
    ("state-int", lambda t: PENDULUM.observe(torch.zeros(3, 2, dtype=torch.int64)), TypeError, "torch.int64"),
    ("p0-int-dtype", lambda t: CARTPOLE.initial_state((2,), dtype=torch.int32), TypeError, "torch.int32"),
    ("params-negative", lambda t: PENDULUM.check_params({"m": torch.tensor([-2.0]), "l": torch.ones(1), "g": torch.ones(1)}), ValueError, "-2.0"),
    # -- envs -------------------------------------------------------------------------------
    ("batch-zero", lambda t: ProbabilisticEnv(PENDULUM, batch_size=(0,)), ValueError, "(0,)"),
    ("batch-negative", lambda t: ProbabilisticEnv(PENDULUM, batch_size=(-1,)), ValueError, "(-1,)"),
    ("batch-2d", lambda t: ProbabilisticEnv(PENDULUM, batch_size=(2, 3)), ValueError, "(2, 3)"),
    ("realizations-zero", lambda t: ProbabilisticEnv(PENDULUM, num_realizations=0), ValueError, "got 0"),
    ("realizations-float", lambda t: ProbabilisticEnv(PENDULUM, num_realizations=2.0), ValueError, "2.0"),
    ("variation-unknown", lambda t: ProbabilisticEnv(PENDULUM, variation="wobble"), ValueError, "'wobble'"),
    ("env-int-dtype", lambda t: ProbabilisticEnv(PENDULUM, dtype=torch.int64), ValueError, "torch.int64"),
    ("drift-negative", lambda t: ProbabilisticEnv(PENDULUM, drift_std=-1.0), ValueError, "-1.0"),
    ("env-negative-mass", lambda t: ProbabilisticEnv(PENDULUM, _phi(m=TruncatedNormal(-1, 0.1, -1.9, -0.1))), ValueError, "-1.9"),
    ("reset-length-negated", lambda t: ProbabilisticEnv(PENDULUM, batch_size=(2,)).reset(_params(l=-1.0)), ValueError, "-1.0"),
    ("reset-gravity-nan", lambda t: ProbabilisticEnv(PENDULUM, batch_size=(2,)).reset(_params(g=NAN)), ValueError, "nan"),
    ("set-state-nan", lambda t: ProbabilisticEnv(PENDULUM, batch_size=(2,)).reset(_state(NAN), set_state=True), ValueError, "nan"),
    ("set-state-inf", lambda t: ProbabilisticEnv(PENDULUM, batch_size=(2,)).reset(_state(INF), set_state=True), ValueError, "inf"),
    ("step-before-reset", lambda t: ProbabilisticEnv(PENDULUM, batch_size=(2,)).step(TensorDict(action=torch.zeros(2, 1), batch_size=(2,))), KeyError, "'params'"),
    ("surrogate-no-model", lambda t: SurrogateEnv("model.pt"), TypeError, "str"),
    ("drift-nan", lambda t: ProbabilisticEnv(PENDULUM, drift_std=NAN), ValueError, "drift_std must be a finite number >= 0.0, got nan"),
    ("drift-inf", lambda t: ProbabilisticEnv(PENDULUM, drift_std=INF), ValueError, "got inf"),
    # -- the gymnasium ids (issue 45: G08, G14, G15, G19) -------------------------------------
    ("gym-reset-mass-negative", lambda t: _gym_reset(params=_gym_params(m=-1.0)), ValueError, "options['params'] 'm' of pendulum must be finite and > 0, got [-1.0]"),
    ("gym-reset-mass-nan", lambda t: _gym_reset(params=_gym_params(m=NAN)), ValueError, "'m' of pendulum must be finite and > 0, got [nan]"),
    ("gym-reset-mass-str", lambda t: _gym_reset(params=_gym_params(m="heavy")), TypeError, "options['params']['m'] must be a number, got 'heavy'"),
    ("gym-reset-state-nan", lambda t: _gym_reset(state=[NAN, 0.0]), ValueError, "options['state'] must be finite, got [nan]"),
    ("gym-drift-nan", lambda t: _gym_make(drift_std=NAN), ValueError, "got nan"),
    # -- evaluation (G08, N12 and the late errors of score_policy) ---------------------------
    ("episodes-drift-nan", lambda t: _run_episodes(variation="drift", drift_std=NAN), ValueError, "drift_std must be a finite number >= 0.0, got nan"),
    ("episodes-true", lambda t: _run_episodes(episodes=True), ValueError, "episodes must be an int >= 1, got True"),
    ("episodes-change-after-end", lambda t: _run_episodes(variation="abrupt", change_step=200), ValueError, "change_step must be < horizon (200)"),
    ("score-drift-nan", lambda t: _score(variation="drift", drift_std=NAN), ValueError, "drift_std must be a finite number >= 0.0, got nan"),
    ("score-drift-inf", lambda t: _score(variation="drift", drift_std=INF), ValueError, "got inf"),
    ("score-confidence-before-episodes", lambda t: _score(confidence=1.5), ValueError, "confidence must be a finite number in (0.0, 1.0), got 1.5"),
    ("score-episodes-true", lambda t: _score(episodes=True), ValueError, "episodes must be an int >= 1, got True"),
    ("score-change-after-end", lambda t: _score(variation="abrupt", change_step=250), ValueError, "change_step must be < horizon (200)"),
    ("score-batched-too-few", lambda t: _score(lambda obs: [[0.0]], batched=True), ValueError, "returned 1 actions for 4 observations"),
    # -- transforms -------------------------------------------------------------------------
    ("threshold-inf", lambda t: ReliabilityTransform(INF), ValueError, "inf"),
    ("threshold-nan", lambda t: ReliabilityTransform(NAN), ValueError, "nan"),
    ("threshold-str", lambda t: ReliabilityTransform("1"), TypeError, "str"),
    ("estimator-unknown", lambda t: ReliabilityTransform(1.0, estimator="bayes"), ValueError, "'bayes'"),
    ("next-state-unknown", lambda t: ReliabilityTransform(1.0, next_state="middle"), ValueError, "'middle'"),
    ("bandwidth-negative", lambda t: ReliabilityTransform(1.0, bandwidth=-1.0), ValueError, "-1.0"),
    ("reliability-nan", lambda t: reliability(torch.tensor([[NAN, 0.0]]), 0.0, estimator="kde"), ValueError, "[nan]"),
    ("reliability-int", lambda t: reliability(torch.ones(2, 4, dtype=torch.int64), 1.0), TypeError, "torch.int64"),
    ("shaping-weight-nan", lambda t: RewardShaping(NAN), ValueError, "nan"),
    ("shaping-scale-zero", lambda t: RewardShaping(1.0, scale=0.0), ValueError, "0.0"),
    ("shaping-no-task-reward", lambda t: RewardShaping(1.0)(TensorDict(reward=torch.ones(2, 1), batch_size=[2])), KeyError, "'task_reward'"),
    ("shaping-nan", lambda t: RewardShaping(1.0)(TensorDict(reward=torch.ones(1, 1), task_reward=torch.full((1, 1), NAN), batch_size=[1])), ValueError, "[nan]"),
    # -- models and files -------------------------------------------------------------------
    ("activation-unknown", lambda t: DynamicsModel(PENDULUM, activation="gelu"), ValueError, "'gelu'"),
    ("hidden-zero", lambda t: DynamicsModel(PENDULUM, hidden=(0,)), ValueError, "(0,)"),
    ("fit-epochs-zero", lambda t: DynamicsModel(PENDULUM).fit(_nan_row_buffer(), epochs=0), ValueError, "0"),
    ("fit-holdout", lambda t: DynamicsModel(PENDULUM).fit(_nan_row_buffer(), holdout=1.5), ValueError, "1.5"),
    ("fit-three-rows", lambda t: DynamicsModel(PENDULUM).fit(_buffer(LatinHypercubeSource(PENDULUM, seed=0).sample(3))), ValueError, "at least 4 transitions to split (2 held out, 2 to train), got 3"),
    ("fit-nan-row", lambda t: DynamicsModel(PENDULUM).fit(_nan_row_buffer(), progress=False), ValueError, "rows [5]"),
    ("surrogate-missing", lambda t: DynamicsModel.load(t / "none.pt"), FileNotFoundError, "none.pt"),
    ("surrogate-truncated", lambda t: DynamicsModel.load(_truncated(DynamicsModel(PENDULUM).save, t / "s.pt")), ValueError, "s.pt"),
    ("policy-missing", lambda t: load_policy(t / "none.pt"), FileNotFoundError, "none.pt"),
    ("policy-garbage", lambda t: load_policy(_write(t / "p.pt", b"not a policy")), ValueError, "p.pt"),
    ("policy-truncated", lambda t: load_policy(_truncated(_policy_file, t / "p.pt")), ValueError, "p.pt"),
    ("policy-other-task", lambda t: load_policy(_policy_file(t / "p.pt"))(TensorDict(observation=torch.zeros(2, 3), batch_size=[2])), ValueError, "(2, 3)"),
    ("checkpoint-truncated", lambda t: load_checkpoint(_truncated(lambda p: save_checkpoint(p, {"w": torch.ones(99)}), t / "c.pt")), ValueError, "c.pt"),
    ("dataset-other-task", lambda t: load_buffer(_other_task_dataset(t / "d"), task="pendulum"), DatasetError, "'cartpole'"),
    # -- the visited-state source (issue 44) -------------------------------------------------
    ("explore-steps-zero", lambda t: VisitedStateSource(PENDULUM, explore_steps=0), ValueError, "explore_steps must be an int >= 1, got 0"),
    ("explore-steps-float", lambda t: VisitedStateSource(PENDULUM, explore_steps=2.5), ValueError, "explore_steps must be an int >= 1, got 2.5"),
    ("explore-std-nan", lambda t: VisitedStateSource(PENDULUM, explore_std=NAN), ValueError, "explore_std must be a finite number >= 0.0, got nan"),
    ("explore-std-negative", lambda t: VisitedStateSource(PENDULUM, explore_std=-0.5), ValueError, "explore_std must be a finite number >= 0.0, got -0.5"),
    ("explore-std-random-actions", lambda t: VisitedStateSource(PENDULUM, explore_std=0.5), ValueError, "random actions take no noise: it must be 0, got 0.5"),
    ("explore-std-one-hot", lambda t: VisitedStateSource(CARTPOLE, explore_policy=_policy_file(t / "p.pt"), explore_std=0.5), ValueError, "cartpole's actions are one-hot choices"),
    ("explore-policy-missing", lambda t: VisitedStateSource(PENDULUM, explore_policy=t / "none.pt"), FileNotFoundError, "none.pt"),
    ("explore-policy-other-task", lambda t: VisitedStateSource(PENDULUM, explore_policy=_policy_file(t / "p.pt")), ValueError, "holds a policy of task 'cartpole', expected task='pendulum'"),
    ("explore-policy-other-observation", lambda t: VisitedStateSource(PENDULUM, explore_policy=load_policy(_policy_file(t / "p.pt"))), ValueError, "must read 'observation' [*batch, 3] of pendulum"),
    ("explore-policy-not-a-module", lambda t: VisitedStateSource(PENDULUM, explore_policy=lambda td: td), TypeError, "got function"),
    ("explore-keeps-all-of-n", lambda t: VisitedStateSource(PENDULUM, explore_steps=64, num_envs=8).sample(64), ValueError, "n (the number of transitions) must be > the 64 exploring steps"),
]

# (id, recipe config, override, error type, text the message must contain)
SETTINGS = [
    ("num-realizations-zero", "prorl/cartpole", "env.num_realizations=0", ValueError, "got 0"),
    ("next-state-unknown", "prorl/cartpole", "reliability.next_state=middle", ValueError, "'middle'"),
    ("threshold-nan", "prorl/pendulum", "reliability.threshold=nan", ValueError, "nan"),
    ("estimator-unknown", "prorl/pendulum", "reliability.estimator=bayes", ValueError, "'bayes'"),
    ("device-unknown", "prorl/cartpole", "device=tpu9", ValueError, "'tpu9'"),
    ("device-meta", "prorl/cartpole", "device=meta", ValueError, "'device' is 'meta' but a tensor cannot be computed there"),
    ("device-mps", "prorl/cartpole", "device=mps", ValueError, "'device' is 'mps' but a tensor cannot be computed there"),
    ("mini-batch-above-batch", "prorl/cartpole", "loss.mini_batch_size=4000", ValueError, "4000"),
    ("max-steps-zero", "prorl/cartpole", "env.max_steps=0", ValueError, "got 0"),
    ("evaluation-every-zero", "prorl/pendulum", "evaluation.every=0", ValueError, "got 0"),
    ("checkpoint-every-zero", "prorl/pendulum", "checkpoint.every=0", ValueError, "got 0"),
    ("final-episodes-zero", "prorl/cartpole", "evaluation.final_episodes=0", ValueError, "got 0"),
    ("final-equals-periodic", "prorl/cartpole", "evaluation.final_episodes=100", ValueError, "got 100"),
    ("map-size-one", "prorl/cartpole", "evaluation.map_size=1", ValueError, "got 1"),
    ("gym-episodes-negative", "prorl/cartpole", "evaluation.gym_episodes=-1", ValueError, "got -1"),
    ("total-frames-negative", "prorl/cartpole", "collector.total_frames=-1", ValueError, "got -1"),
    ("total-frames-below-batch", "prorl/cartpole", "collector.total_frames=1600", ValueError, "got 1600"),
    ("data-n-three", "prorl/cartpole", "data.n=3", ValueError, "'data.n' must be >= 4, got 3"),
    ("data-source-unknown", "prorl/cartpole", "data.source=grid", ValueError, "'grid'"),
    ("surrogate-schedule", "prorl/cartpole", "surrogate.schedule=step", ValueError, "'step'"),
    ("surrogate-holdout-one", "prorl/pendulum", "surrogate.holdout=1.0", ValueError, "1.0"),
    ("gamma-above-one", "prorl/cartpole", "loss.gamma=1.5", ValueError, "1.5"),
    ("logger-unknown", "prorl/cartpole", "logger.backend=mlflow", ValueError, "'mlflow'"),
    ("lr-zero", "prorl/cartpole", "optim.lr=0.0", ValueError, "0.0"),
    ("network-activation", "prorl/pendulum", "network.activation=gelu", ValueError, "'gelu'"),
    ("baseline-max-steps", "baseline/pendulum", "env.max_steps=-5", ValueError, "got -5"),
    ("max-steps-not-the-horizon", "baseline/cartpole", "env.max_steps=150", ValueError, "episode length (cartpole: 200"),
    ("baseline-frames", "baseline/cartpole", "collector.total_frames=100", ValueError, "got 100"),
    ("sac-map-size", "sac/pendulum", "evaluation.map_size=0", ValueError, "got 0"),
    ("sac-tau", "sac/pendulum", "target_update.tau=2.0", ValueError, "2.0"),
    ("policy-kind-unknown", "prorl/pendulum", "policy.kind=lstm", ValueError, "'lstm'"),
    ("window-zero", "prorl/pendulum", "policy.window=0", ValueError, "'policy.window' must be >= 1, got 0"),
    ("recurrent-minibatch-cuts-rows", "prorl/pendulum", ["policy=recurrent", "loss.mini_batch_size=1610"], ValueError, "multiple of the steps of a batch"),
    ("baseline-window-negative", "baseline/pendulum", "policy.window=-2", ValueError, "got -2"),
    ("shared-trunk-with-critic-params", "prorl/pendulum", "network.shared=true", ValueError,
     "'network.critic_params' true needs separate networks"),
    ("shared-trunk-with-osi", "baseline/pendulum", ["network.shared=true", "network.critic_params=false"],
     ValueError, "policy.kind osi needs separate networks"),
    ("spread-negative", "prorl/pendulum", "env.realization_spread=-0.5", ValueError, "got -0.5"),
    ("spread-held", "prorl/pendulum", "env.hold_realizations=true", ValueError,
     "env.realization_spread=null holds K realizations"),
    ("batch-not-whole-steps", "prorl/cartpole", "collector.frames_per_batch=3300", ValueError,
     "multiple of 'env.num_envs' (128)"),
    ("batch-not-whole-episodes", "baseline/cartpole", "collector.reset_each_batch=true", ValueError,
     "'env.max_steps' (51200) with 'collector.reset_each_batch' true"),
    ("stagger-whole-episodes", "baseline/pendulum", ["method=epopt", "collector.stagger=true"], ValueError,
     "'collector.stagger' spreads episodes that run on across batches"),
    # -- data.source=visited (issue 44) ------------------------------------------------------
    ("visited-without-explore-policy", "prorl/pendulum", "data.source=visited", ValueError,
     "config 'data.explore_policy' must be 'random' (uniform actions) or the path of a policy.pt with data.source=visited"),
    ("explore-policy-missing", "prorl/pendulum", [*_VISITED, "data.explore_policy=no/such/policy.pt"], ValueError,
     "no policy file at 'no/such/policy.pt'"),
    ("explore-policy-unloadable", "prorl/pendulum", _explore_with(lambda p: _write(p, b"not a policy")), ValueError,
     "explore.pt' is truncated, corrupt or unreadable"),
    ("explore-policy-other-task", "prorl/pendulum", _explore_with(_policy_file), ValueError,
     "holds a policy of task 'cartpole', expected task='pendulum'"),
    ("explore-std-of-random-actions", "prorl/pendulum", [*_VISITED, "data.explore_policy=random", "data.explore_std=0.3"],
     ValueError, "random actions take no noise: it must be 0, got 0.3"),
    ("explore-std-negative", "prorl/pendulum", [*_VISITED, "data.explore_std=-0.1"], ValueError,
     "config 'data.explore_std' must be finite and >= 0, got -0.1"),
    ("explore-std-nan", "prorl/pendulum", "data.explore_std=nan", ValueError, "config 'data.explore_std' must be finite and >= 0, got nan"),
    ("explore-steps-zero", "prorl/pendulum", [*_VISITED, "data.explore_steps=0"], ValueError,
     "config 'data.explore_steps' must be >= 1, got 0"),
    ("explore-steps-not-an-int", "prorl/pendulum", "data.explore_steps=2.5", ConfigCompositionException,
     "data.explore_steps=2.5"),
    ("explore-steps-fill-n", "prorl/pendulum", [*_VISITED, "data.explore_policy=random", "data.explore_steps=2000"],
     ValueError, "n (the number of transitions) must be > the 2000 exploring steps the data keep"),
    ("explore-std-without-visited", "prorl/pendulum", "data.explore_std=0.5", ValueError,
     "config 'data.explore_std' sets the exploring rollouts of data.source=visited, but data.source is 'lhs'"),
    ("explore-policy-without-visited", "sac/pendulum", "data.explore_policy=random", ValueError,
     "config 'data.explore_policy' sets the exploring rollouts of data.source=visited, but data.source is 'lhs'"),
]


def test_the_table_is_large_enough():
    assert len(CASES) + len(SETTINGS) >= 60


@pytest.mark.parametrize("call, error, needle", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_library_input_raises_naming_the_value(tmp_path, call, error, needle):
    with pytest.raises(error) as info:
        call(tmp_path)
    assert needle in str(info.value), str(info.value)


@pytest.mark.parametrize(
    "recipe, override, error, needle", [c[1:] for c in SETTINGS], ids=[c[0] for c in SETTINGS]
)
def test_bad_recipe_setting_raises_at_start_naming_the_value(tmp_path, recipe, override, error, needle):
    start = _settings(recipe, override)
    with pytest.raises(error) as info:
        start(tmp_path)
    message = str(info.value)
    assert needle in message, message
    assert not (tmp_path / "run").exists()  # nothing written, nothing drawn


def test_compile_on_a_machine_where_torch_compile_fails_is_refused_at_start(tmp_path, monkeypatch):
    """``compile=true`` is checked with a tiny compiled function before anything is drawn: where
    torch.compile fails (here made to, as with no C++ compiler) the run refuses to start."""
    import torch
    from prorl_recipes import config

    def broken(fn, **kwargs):
        def call(*args):
            raise RuntimeError("InvalidCxxCompiler: No working C++ compiler found")
        return call

    monkeypatch.setattr(torch, "compile", broken)
    config._compile_problem.cache_clear()
    try:
        start = _settings("prorl/pendulum", "compile=true")
        with pytest.raises(ValueError, match="compile=false") as info:
            start(tmp_path)
        assert "No working C++ compiler" in str(info.value)
        assert not (tmp_path / "run").exists()
    finally:
        config._compile_problem.cache_clear()  # the real torch.compile's answer next time
