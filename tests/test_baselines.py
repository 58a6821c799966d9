"""Smoke runs of the baseline recipes and the reference controllers, and their training envs."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import prorl_recipes  # noqa: F401  (registers the recipes' config schemas with Hydra)
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from tensordict import TensorDict

from torchrl_prorl import load_policy
from torchrl_prorl.tasks import make_task

RECIPES = Path(__file__).resolve().parents[1] / "recipes"

def run(script: str, run_dir: Path, *overrides: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "HYDRA_FULL_ERROR": "1"}
    return subprocess.run(
        [sys.executable, str(RECIPES / script), f"hydra.run.dir={run_dir}", *overrides],
        capture_output=True, text=True, env=env, timeout=600,
    )


@pytest.mark.parametrize("task", ["cartpole", "pendulum"])
@pytest.mark.parametrize("method", ["nominal", "dr", "epopt"])
def test_baseline_smoke_run(tmp_path, task, method, tiny_baseline):
    proc = run("baseline.py", tmp_path, f"task={task}", f"method={method}", *tiny_baseline)
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["transitions/training"] == 1200  # its budget of real-simulator frames
    assert 0 <= metrics["static_16/success_rate"] <= 1
    assert (tmp_path / "returns.png").is_file() and list(tmp_path.glob("map_*.png"))
    policy = load_policy(tmp_path / "policy.pt")
    observation = torch.zeros(3, make_task(task).observation_dim)
    is_init = torch.ones(3, 1, dtype=torch.bool)  # a first step: what a policy with memory reads
    action = policy(TensorDict(observation=observation, is_init=is_init, batch_size=[3]))["action"]
    assert make_task(task).action_spec((3,)).is_in(action)
    logged = {p.stem for p in (tmp_path / "logs").rglob("*.csv")}
    assert ("selected_fraction" in logged) == (method == "epopt")  # EPOpt's episode selection


def test_epopt_runs_in_its_own_regime_of_whole_trajectories():
    with initialize_config_dir(str(RECIPES / "conf"), version_base="1.3"):
        dr = compose("baseline", overrides=["method=dr"])
        epopt = compose("baseline", overrides=["method=epopt"])
    assert epopt.method == "epopt" and epopt.env.num_envs >= 100  # Rajeswaran et al.: 100+ a batch
    assert epopt.collector.frames_per_batch == epopt.env.num_envs * epopt.env.max_steps
    assert epopt.collector.reset_each_batch and not dr.collector.reset_each_batch
    assert epopt.collector.total_frames == dr.collector.total_frames  # the same real-simulator budget


@pytest.mark.parametrize("task", ["cartpole", "pendulum"])
def test_epopt_keeps_its_own_update_only_where_its_task_says_so(task):
    with initialize_config_dir(str(RECIPES / "conf"), version_base="1.3"):
        dr = compose("baseline", overrides=[f"task={task}", "method=dr"])
        epopt = compose("baseline", overrides=[f"task={task}", "method=epopt"])
        given = compose("baseline", overrides=[f"task={task}", "method=epopt", "loss.ppo_epochs=3"])
    differs = {k for k in dr.loss if dr.loss[k] != epopt.loss[k]}
    # CartPole's EPOpt (recipes/conf/tasks/method/epopt_cartpole.yaml) keeps 10 epochs of minibatches of 400 for
    # its updates on a tenth of each batch; on Pendulum it shares the update but for its clip
    own = {"clip_epsilon", "ppo_epochs", "mini_batch_size"} if task == "cartpole" else {"clip_epsilon"}
    assert differs == own
    assert given.loss.ppo_epochs == 3  # the command line still decides


@pytest.mark.parametrize("task", ["cartpole", "pendulum"])
def test_baselines_share_every_ppo_setting_with_prorl(task):
    with initialize_config_dir(str(RECIPES / "conf"), version_base="1.3"):
        prorl = compose("prorl", overrides=[f"task={task}"])
        baseline = compose("baseline", overrides=[f"task={task}"])
    for group in ("network", "loss", "optim", "evaluation"):
        assert prorl[group] == baseline[group], group
    # the collector's too, but for the budget: a baseline's frames are real-simulator steps,
    # PRO-RL's steps on its surrogate (its real ones are data.n), never more than a baseline's
    own, shared = (OmegaConf.to_container(c.collector) for c in (prorl, baseline))
    assert own.pop("total_frames") <= shared.pop("total_frames")
    assert own == shared
    assert prorl.env.num_envs == baseline.env.num_envs and prorl.env.max_steps == baseline.env.max_steps


def test_baseline_rejects_an_unknown_method_and_key(tmp_path, tiny_baseline):
    proc = run("baseline.py", tmp_path / "a", "method=ppo", *tiny_baseline)
    assert proc.returncode != 0 and "Could not find 'method/ppo'" in proc.stderr
    proc = run("baseline.py", tmp_path / "b", "+data.n=3", *tiny_baseline)
    assert proc.returncode != 0 and "data" in proc.stderr
    assert not (tmp_path / "b" / "checkpoint.pt").exists()


def test_nominal_env_holds_the_mean_physics_and_dr_draws_them():
    from prorl_recipes.baselines import make_exact_env

    task = make_task("pendulum")
    env = {"num_envs": 64, "max_steps": 10, "variation": "static", "drift_std": 0.05, "change_step": 100,
           "phi": "phi"}
    cfg = OmegaConf.create({"method": "nominal", "env": env, "seed": 0})
    nominal = make_exact_env(cfg, task, "cpu").reset()
    cfg.method = "dr"
    dr = make_exact_env(cfg, task, "cpu").reset()
    for name in task.physics_parameters:
        assert torch.all(nominal["params", name] == task.default_uncertainty().nominal(())[name])
        assert dr["params", name].std() > 0


@pytest.mark.parametrize(
    "task, overrides",
    [
        ("cartpole", ["controller=lqr"]),
        ("pendulum", ["controller=swing_up"]),
        ("pendulum", ["controller=swing_up", "oracle=true"]),
    ],
)
def test_reference_controller_runs_the_validation(tmp_path, task, overrides, tiny_validation):
    proc = run("reference.py", tmp_path, f"task={task}", *overrides, *tiny_validation)
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["transitions/training"] == 0
    assert ("gym_2/success_rate" in metrics) == ("oracle=true" not in overrides)
    assert "reference" in proc.stdout
    proc = run("reference.py", tmp_path, f"task={task}", *overrides, *tiny_validation)
    assert proc.returncode != 0 and "already holds a run" in proc.stderr
