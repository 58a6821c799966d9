"""Smoke runs of the recipes on the MuJoCo tasks at tiny budgets: PRO-RL and the three PPO
baselines train, validate (exact simulator, gymnasium's own env, reward maps, the grid) and
write a policy that drives gymnasium's env."""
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
GYM_IDS = {"inverted_pendulum": "InvertedPendulum-v5", "inverted_double_pendulum": "InvertedDoublePendulum-v5"}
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
    d = {"inverted_pendulum": 2, "inverted_double_pendulum": 4}[task]
    assert metrics["grid/values"] == 2 and metrics["grid/points"] == 2**d
    assert metrics["grid/episodes_per_point"] == 2
    assert 0 <= metrics["grid/worst_success"] <= metrics["grid/average_success"] <= 1
    assert 0 < metrics["grid/worst_return"] <= metrics["grid/average_return"] < 1000 * 10
    policy = load_policy(run_dir / "policy.pt")
    env = GymEnv(GYM_IDS[task], policy=policy)  # adds what a policy with memory reads
    rollout = env.rollout(5, policy, break_when_any_done=False)
    assert env.action_spec.is_in(rollout["action"][0])


@pytest.mark.parametrize("task", list(GYM_IDS))
def test_prorl_recipe_runs_on_the_mujoco_task(tmp_path, task):
    metrics = run("prorl.py", tmp_path, f"task={task}", *TINY, *PRORL_TINY)
    assert metrics["transitions/lhs"] == 300
    assert all(f"surrogate/nrmse_{n}" in metrics for n in ("slider", "hinge"))
    check_outputs(tmp_path, metrics, task)


@pytest.mark.parametrize("task, method", [
    ("inverted_pendulum", "nominal"), ("inverted_pendulum", "epopt"), ("inverted_double_pendulum", "dr"),
])
def test_baseline_recipe_runs_on_the_mujoco_task(tmp_path, task, method):
    metrics = run("baseline.py", tmp_path, f"task={task}", f"method={method}", *TINY, "epopt.warmup=0")
    assert metrics["transitions/training"] == 2000
    check_outputs(tmp_path, metrics, task)
