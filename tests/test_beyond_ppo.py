"""Smoke runs of the beyond-PPO recipes (SAC on the PRO-RL env) with tiny budgets."""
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

RECIPES = Path(__file__).resolve().parents[1] / "recipes"


@pytest.fixture
def run_sac(tiny_sac):
    """``recipes/sac.py`` in a subprocess at the tiny budget, then ``overrides``."""

    def run(run_dir: Path, *overrides: str) -> subprocess.CompletedProcess:
        env = {**os.environ, "PYTHONWARNINGS": "ignore", "HYDRA_FULL_ERROR": "1", "OMP_NUM_THREADS": "1"}
        return subprocess.run(
            [sys.executable, str(RECIPES / "sac.py"), f"hydra.run.dir={run_dir}", *tiny_sac, *overrides],
            capture_output=True, text=True, env=env, timeout=300,
        )

    return run


def test_sac_smoke_run_writes_its_outputs(tmp_path, run_sac):
    run_dir = tmp_path / "sac"
    proc = run_sac(run_dir)
    assert proc.returncode == 0, proc.stderr[-3000:]
    outputs = ("policy.pt", "metrics.json", "config.yaml", "returns.png", "stabilisation.png")
    for name in (*outputs, "surrogate.pt"):
        assert (run_dir / name).is_file(), name
    assert list(run_dir.glob("map_*.png")), "no reward-map plot"
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics and all(isinstance(v, (int, float)) for v in metrics.values())
    assert metrics["transitions/lhs"] == 400
    assert metrics["train/frames"] == 400
    assert metrics["train/updates"] == 4 * 5  # from the batch that reaches init_random_frames
    rates = {k: v for k, v in metrics.items() if k.endswith("/success_rate")}
    assert {"static_8/success_rate", "static_16/success_rate"} <= set(rates)
    assert all(0.0 <= v <= 1.0 for v in rates.values())
    assert 0.0 <= metrics["certificate/reliability_lower"] <= metrics["static_16/success_rate"]
    assert "SAC" in proc.stdout and "static_16" in proc.stdout and "success" in proc.stdout
    policy = load_policy(run_dir / "policy.pt")
    env = GymEnv("Pendulum-v1")
    rollout = env.rollout(20, policy)
    assert rollout.shape == torch.Size([20])
    assert all(env.action_spec.is_in(a) for a in rollout["action"])


def test_sac_unknown_key_fails_before_any_work(tmp_path, run_sac):
    proc = run_sac(tmp_path / "a", "+optim.lrr=3")
    assert proc.returncode != 0
    assert "optim.lrr" in proc.stderr
    assert not (tmp_path / "a" / "data").exists()


def test_sac_refuses_resume_and_another_runs_directory(tmp_path, run_sac):
    proc = run_sac(tmp_path / "r", "resume=true")
    assert proc.returncode != 0
    assert "does not support resume" in proc.stderr
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "metrics.json").write_text("{}")
    proc = run_sac(run_dir)
    assert proc.returncode != 0
    assert "already holds a run" in proc.stderr
    assert (run_dir / "metrics.json").read_text() == "{}"
