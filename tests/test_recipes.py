"""Smoke runs of the PRO-RL recipes with tiny budgets: outputs, bad config, run directories, resume."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from torchrl.envs import GymEnv

from torchrl_prorl import load_policy

RECIPES = Path(__file__).resolve().parents[1] / "recipes" / "prorl"

TINY = [
    "data.n=400",
    "surrogate.epochs=1",
    "surrogate.batch_size=64",
    "env.num_envs=2",
    "env.num_realizations=8",
    "collector.frames_per_batch=400",
    "collector.total_frames=1600",
    "loss.ppo_epochs=1",
    "loss.mini_batch_size=200",
    "evaluation.every=2",
    "evaluation.episodes=8",
    "evaluation.final_episodes=16",
    "evaluation.gym_episodes=2",
    "evaluation.map_size=3",
    "evaluation.map_episodes_per_cell=1",
    "checkpoint.every=2",
    "threads=1",
    "logger.backend=csv",
]


def run_recipe(task: str, run_dir: Path, *overrides: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "HYDRA_FULL_ERROR": "1"}
    return subprocess.run(
        [sys.executable, str(RECIPES / f"{task}.py"), f"hydra.run.dir={run_dir}", *TINY, *overrides],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )


@pytest.mark.parametrize("task, gym_id", [("cartpole", "CartPole-v1"), ("pendulum", "Pendulum-v1")])
def test_recipe_smoke_run_writes_its_outputs(tmp_path, task, gym_id):
    run_dir = tmp_path / task
    proc = run_recipe(task, run_dir)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("policy.pt", "metrics.json", "config.yaml", "checkpoint.pt", "returns.png", "surrogate.pt"):
        assert (run_dir / name).is_file(), name
    assert list(run_dir.glob("map_*.png")), "no reward-map plot"
    assert (run_dir / "data" / "metadata.json").is_file()
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert all(isinstance(v, (int, float)) for v in metrics.values())
    assert metrics["transitions/lhs"] == 400
    assert 0.0 <= metrics["static_16/success_rate"] <= 1.0
    assert 0.0 <= metrics["certificate/reliability_lower"] <= metrics["static_16/success_rate"]
    assert "PRO-RL" in proc.stdout and "static_16" in proc.stdout and "success" in proc.stdout
    policy = load_policy(run_dir / "policy.pt")
    rollout = GymEnv(gym_id).rollout(20, policy)
    spec = GymEnv(gym_id).action_spec
    assert spec.is_in(rollout["action"][0])


def test_history_policy_recipe_writes_a_policy_that_drives_gymenv(tmp_path):
    run_dir = tmp_path / "run"
    proc = run_recipe("pendulum", run_dir, "policy=history", "policy.window=3", "env.realization_spread=0.1")
    assert proc.returncode == 0, proc.stderr[-3000:]
    policy = load_policy(run_dir / "policy.pt", kind="history")
    rollout = GymEnv("Pendulum-v1", policy=policy).rollout(20, policy)
    assert rollout["history"].shape == (20, 3, 4) and rollout["is_init"][0].item()
    proc = run_recipe("pendulum", tmp_path / "bad", "policy=history", "policy.window=0")
    assert proc.returncode != 0 and "window length must be an int >= 1, got 0" in proc.stderr


def test_unknown_key_and_wrong_type_fail_before_any_work(tmp_path):
    proc = run_recipe("cartpole", tmp_path / "a", "+data.nn=3")
    assert proc.returncode != 0
    assert "data.nn" in proc.stderr
    assert not (tmp_path / "a" / "data").exists()
    proc = run_recipe("cartpole", tmp_path / "b", "data.n=many")
    assert proc.returncode != 0
    assert "data.n" in proc.stderr and "integer" in proc.stderr
    assert not (tmp_path / "b" / "data").exists()


def test_output_directory_of_another_run_is_not_overwritten(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "metrics.json").write_text("{}")
    proc = run_recipe("cartpole", run_dir)
    assert proc.returncode != 0
    assert "already holds a run" in proc.stderr
    assert (run_dir / "metrics.json").read_text() == "{}"


def test_resume_without_checkpoint_says_so_and_starts_nothing(tmp_path):
    proc = run_recipe("cartpole", tmp_path / "none", "resume=true")
    assert proc.returncode != 0
    assert "no checkpoint" in proc.stderr
    assert not (tmp_path / "none" / "data").exists()


def test_corrupt_checkpoint_on_resume_says_so(tmp_path):
    run_dir = tmp_path / "run"
    proc = run_recipe("cartpole", run_dir, "checkpoint.stop_after=2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    (run_dir / "checkpoint.pt").write_bytes(b"not a checkpoint")
    proc = run_recipe("cartpole", run_dir, "resume=true")
    assert proc.returncode != 0
    assert "corrupt" in proc.stderr


@pytest.mark.parametrize("task, policy", [("cartpole", "mlp"), ("pendulum", "history")])
def test_interrupted_run_resumes_to_the_same_final_policy(tmp_path, task, policy):
    """Episodes run on across batches: the checkpoint's carry (states, φ, windows) resumes them."""
    straight, split = tmp_path / "straight", tmp_path / "split"
    kind = f"policy={policy}"
    assert run_recipe(task, straight, kind).returncode == 0
    proc = run_recipe(task, split, kind, "checkpoint.stop_after=2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert not (split / "policy.pt").exists()
    proc = run_recipe(task, split, kind, "resume=true", "seed=1")
    assert proc.returncode != 0 and "seed" in proc.stderr  # a resumed run keeps its settings
    other = "mlp" if policy == "history" else "history"
    proc = run_recipe(task, split, f"policy={other}", "resume=true")
    assert proc.returncode != 0 and "policy.kind" in proc.stderr  # and its policy kind
    proc = run_recipe(task, split, kind, "resume=true")
    assert proc.returncode == 0, proc.stderr[-3000:]
    a = torch.load(straight / "policy.pt", weights_only=True)["state_dict"]
    b = torch.load(split / "policy.pt", weights_only=True)["state_dict"]
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key


@pytest.mark.slow
@pytest.mark.parametrize("task, floor", [("cartpole", 0.9), ("pendulum", 0.5)])
def test_default_recipe_learns_a_controller(tmp_path, task, floor):
    """The whole default run; the floor is far below the measured figure (README), so only a
    broken pipeline fails it."""
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.run(
        [sys.executable, str(RECIPES / f"{task}.py"), f"hydra.run.dir={tmp_path}"],
        capture_output=True, text=True, env=env, timeout=1800,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["static_1000/success_rate"] >= floor
    assert metrics["transitions/lhs"] == 20000
