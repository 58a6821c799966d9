"""Smoke runs of the recipes on the MuJoCo tasks at tiny budgets: PRO-RL and the three PPO
baselines train, validate (exact simulator, gymnasium's own env, reward maps, the grid) and
write a policy that drives gymnasium's env. A locomotion run takes about a minute (its
1,000-step episodes at a batch of a few): those are marked slow, and a fast test checks their
composed settings."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mujoco", reason="the MuJoCo tasks need the [mujoco] extra")

from torchrl.envs import GymEnv  # noqa: E402

from torchrl_prorl import load_policy  # noqa: E402

RECIPES = Path(__file__).resolve().parents[1] / "recipes"
GYM_IDS = {"inverted_pendulum": "InvertedPendulum-v5", "inverted_double_pendulum": "InvertedDoublePendulum-v5",
           "hopper": "Hopper-v5", "half_cheetah": "HalfCheetah-v5", "walker2d": "Walker2d-v5"}
LOCOMOTION = ["hopper", "half_cheetah", "walker2d"]
# the uncertain physics parameters of each task (the grid's dimensions) and two state names
GRID_DIMS = {"inverted_pendulum": 2, "inverted_double_pendulum": 4, **dict.fromkeys(LOCOMOTION, 3)}
STATE_NAMES = {"inverted_pendulum": ("slider", "hinge"), "inverted_double_pendulum": ("slider", "hinge"),
               **dict.fromkeys(LOCOMOTION, ("rootz", "x_velocity"))}
# 1,000-step episodes: a batch is 2 envs x 1,000 steps (whole episodes, as EPOpt needs)
TINY = [
    "threads=1",
    "env.num_envs=2",
    "collector.frames_per_batch=2000",
    "collector.total_frames=2000",
    "loss.ppo_epochs=1",
    "loss.mini_batch_size=1000",
    "evaluation.episodes=4",
    "evaluation.final_episodes=6",
    "evaluation.gym_episodes=2",
    "evaluation.map_size=2",
    "evaluation.map_episodes_per_cell=1",
    "evaluation.grid_points=4",  # 2 values a parameter
    "evaluation.grid_episodes=2",
    "evaluation.curve_episodes=2",
]
PRORL_TINY = ["compile=false", "data.n=300", "surrogate.epochs=2", "env.num_realizations=4"]


def run(script: str, run_dir: Path, *overrides: str) -> dict:
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "HYDRA_FULL_ERROR": "1"}
    proc = subprocess.run(
        [sys.executable, str(RECIPES / script), f"hydra.run.dir={run_dir}", *overrides],
        capture_output=True, text=True, env=env, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads((run_dir / "metrics.json").read_text())


def check_outputs(run_dir: Path, metrics: dict, task: str) -> None:
    assert 0 <= metrics["static_6/success_rate"] <= 1 and 0 <= metrics["gym_2/success_rate"] <= 1
    # an untrained controller: no 1,000-step episode survives, and the return counts the steps
    assert metrics["static_6/success_rate"] < 1
    assert (run_dir / "returns.png").is_file() and list(run_dir.glob("map_*.png"))
    # the grid protocol: 2 values a parameter within evaluation.grid_points=4, 2 episodes a point
    d = GRID_DIMS[task]
    assert metrics["grid/values"] == 2 and metrics["grid/points"] == 2**d
    assert metrics["grid/episodes_per_point"] == 2
    assert 0 <= metrics["grid/worst_success"] <= metrics["grid/average_success"] <= 1
    assert metrics["grid/worst_return"] <= metrics["grid/average_return"] < 1000 * 10
    # a pendulum's untrained return counts its steps alive; a walker may fall backwards (< 0)
    assert metrics["grid/worst_return"] > 0 or task in LOCOMOTION
    policy = load_policy(run_dir / "policy.pt")
    env = GymEnv(GYM_IDS[task], policy=policy)  # adds what a policy with memory reads
    rollout = env.rollout(5, policy, break_when_any_done=False)
    assert env.action_spec.is_in(rollout["action"][0])


def _slow_if_locomotion(*cases):
    """The parameters ``cases`` (tuples, their task first), those of a locomotion task slow."""
    marks = {True: [pytest.mark.slow], False: []}
    return [pytest.param(*c, marks=marks[c[0] in LOCOMOTION]) for c in cases]


@pytest.mark.parametrize("task", _slow_if_locomotion(*((t,) for t in GYM_IDS)))
def test_prorl_recipe_runs_on_the_mujoco_task(tmp_path, task):
    metrics = run("prorl.py", tmp_path, f"task={task}", *TINY, *PRORL_TINY)
    assert metrics["transitions/lhs"] == 300
    assert all(f"surrogate/nrmse_{n}" in metrics for n in STATE_NAMES[task])
    check_outputs(tmp_path, metrics, task)


@pytest.mark.parametrize("task, method", _slow_if_locomotion(
    ("inverted_pendulum", "nominal"), ("inverted_pendulum", "epopt"), ("inverted_double_pendulum", "dr"),
    ("hopper", "nominal"), ("hopper", "dr"), ("half_cheetah", "epopt"), ("walker2d", "dr"),
))
def test_baseline_recipe_runs_on_the_mujoco_task(tmp_path, task, method):
    metrics = run("baseline.py", tmp_path, f"task={task}", f"method={method}", *TINY, "epopt.warmup=0")
    assert metrics["transitions/training"] == 2000
    check_outputs(tmp_path, metrics, task)


@pytest.mark.parametrize("task", LOCOMOTION)
@pytest.mark.parametrize("recipe, overrides", [
    ("prorl", ()), ("baseline", ("method=dr",)), ("baseline", ("method=nominal",)), ("baseline", ("method=epopt",)),
    ("sac", ()),
])
def test_a_locomotion_tasks_recipe_settings_compose_into_a_valid_run(task, recipe, overrides):
    from hydra import compose, initialize_config_dir
    from prorl_recipes import config

    from torchrl_prorl.tasks import task_class

    with initialize_config_dir(str(RECIPES / "conf"), version_base="1.3"):
        cfg = compose(recipe, overrides=[f"task={task}", *overrides])
    config.check_settings(cfg)
    assert [rule(cfg) for rule in config.CROSS_RULES] == [None] * len(config.CROSS_RULES)
    cls = task_class(task)
    assert cfg.env.max_steps == cls.horizon == 1000
    # RRLS's grid of 10 values a parameter, at one episode a point (30 would be 30 M steps)
    assert cfg.evaluation.grid_points == 10**3 and cfg.evaluation.grid_episodes == 1
    if recipe in ("prorl", "sac"):
        assert cfg.reliability.threshold == cls.threshold
    if "method=epopt" in overrides:  # whole 1,000-step episodes in each batch
        assert cfg.collector.frames_per_batch == cfg.env.num_envs * 1000
