"""Smoke runs of the PRO-RL recipes with tiny budgets: outputs, bad config, run directories, resume."""
from __future__ import annotations

import json
import math
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf
from prorl_recipes.config import (
    check_settings,  # (registers the recipes' config schemas with Hydra)
)
from torchrl.envs import GymEnv
from torchrl.envs.utils import step_mdp

from torchrl_prorl import DynamicsModel, load_policy, make_task
from torchrl_prorl.data import DatasetError, read_metadata

RECIPES = Path(__file__).resolve().parents[1] / "recipes"
CONF = RECIPES / "conf"

@pytest.fixture
def tiny(tiny_prorl) -> list[str]:
    """The PRO-RL run at its tiny budget over four iterations, with a checkpoint every two."""
    return [*tiny_prorl, "collector.total_frames=1600", "checkpoint.every=2", "logger.backend=csv"]


@pytest.fixture
def run_recipe(tiny):
    """``recipes/prorl.py`` in a subprocess at the ``tiny`` budget, then ``overrides``;
    uncompiled (torch.compile's seconds of compilation would dwarf a tiny run) unless
    ``compile_default`` keeps the recipe's own ``compile`` setting."""

    def run(task: str, run_dir: Path, *overrides: str, compile_default: bool = False) -> subprocess.CompletedProcess:
        env = {**os.environ, "PYTHONWARNINGS": "ignore", "HYDRA_FULL_ERROR": "1"}
        eager = [] if compile_default else ["compile=false"]
        return subprocess.run(
            [
                sys.executable, str(RECIPES / "prorl.py"), f"task={task}", f"hydra.run.dir={run_dir}",
                *tiny, *eager, *overrides,
            ],
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
        )

    return run


@pytest.mark.parametrize("task, gym_id", [("cartpole", "CartPole-v1"), ("pendulum", "Pendulum-v1")])
def test_recipe_smoke_run_writes_its_outputs(tmp_path, task, gym_id, run_recipe):
    run_dir = tmp_path / task
    proc = run_recipe(task, run_dir, compile_default=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("policy.pt", "metrics.json", "config.yaml", "checkpoint.pt", "returns.png", "surrogate.pt"):
        assert (run_dir / name).is_file(), name
    # Hydra's job is the script's (recipe_main's wrapper unwraps to it): its log is prorl.log
    assert (run_dir / "prorl.log").is_file()
    # the recipe's own default: Pendulum's PPO losses compiled, CartPole's not
    assert OmegaConf.load(run_dir / "config.yaml").compile is (task == "pendulum")
    assert list(run_dir.glob("map_*.png")), "no reward-map plot"
    assert (run_dir / "data" / "metadata.json").is_file()
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert all(isinstance(v, (int, float)) for v in metrics.values())
    assert metrics["transitions/lhs"] == 400
    assert 0.0 <= metrics["static_16/success_rate"] <= 1.0
    assert 0.0 <= metrics["certificate/reliability_lower"] <= metrics["static_16/success_rate"]
    assert "PRO-RL" in proc.stdout and "static_16" in proc.stdout and "success" in proc.stdout
    policy = load_policy(run_dir / "policy.pt")
    rollout = GymEnv(gym_id, policy=policy).rollout(20, policy)  # adds what a policy with memory needs
    spec = GymEnv(gym_id).action_spec
    assert spec.is_in(rollout["action"][0])


def test_history_policy_recipe_writes_a_policy_that_drives_gymenv(tmp_path, run_recipe):
    run_dir = tmp_path / "run"
    proc = run_recipe("pendulum", run_dir, "policy=history", "policy.window=3", "env.realization_spread=0.1")
    assert proc.returncode == 0, proc.stderr[-3000:]
    policy = load_policy(run_dir / "policy.pt", kind="history")
    rollout = GymEnv("Pendulum-v1", policy=policy).rollout(20, policy)
    assert rollout["history"].shape == (20, 3, 4) and rollout["is_init"][0].item()
    proc = run_recipe("pendulum", tmp_path / "bad", "policy=history", "policy.window=0")
    assert proc.returncode != 0 and "config 'policy.window' must be >= 1, got 0" in proc.stderr
    assert not (tmp_path / "bad" / "data").exists()  # refused before any data is drawn


def test_the_exact_simulator_run_trains_without_data_or_surrogate_and_counts_its_steps(tmp_path, run_recipe):
    run_dir = tmp_path / "run"
    proc = run_recipe("pendulum", run_dir, "env.simulator=exact", "policy=mlp")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert not (run_dir / "data").exists() and not (run_dir / "surrogate.pt").exists()
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert not any(k.startswith("surrogate/") for k in metrics)
    # 1,600 frames, each the env's own step and K = 8 realizations, all of the exact physics
    assert metrics["transitions/training"] == 1600 * 9 and metrics["transitions/lhs"] == 0
    assert 0.0 <= metrics["static_16/success_rate"] <= 1.0
    proc = run_recipe("pendulum", tmp_path / "bad", "env.simulator=gym")
    assert proc.returncode != 0
    assert "config 'env.simulator' must be one of ['surrogate', 'exact'], got 'gym'" in proc.stderr


def test_an_ensemble_surrogate_trains_the_policy_with_one_member_a_realization(tmp_path, run_recipe):
    run_dir = tmp_path / "run"
    proc = run_recipe("pendulum", run_dir, "surrogate.members=2", "policy=mlp")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert DynamicsModel.load(run_dir / "surrogate.pt").members == 2
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert all(math.isfinite(metrics[f"surrogate/nrmse_{n}"]) for n in ("theta", "theta_dot"))
    assert 0.0 <= metrics["static_16/success_rate"] <= 1.0


def test_unknown_key_and_wrong_type_fail_before_any_work(tmp_path, run_recipe):
    proc = run_recipe("cartpole", tmp_path / "a", "+data.nn=3")
    assert proc.returncode != 0
    assert "data.nn" in proc.stderr
    assert not (tmp_path / "a" / "data").exists()
    proc = run_recipe("cartpole", tmp_path / "b", "data.n=many")
    assert proc.returncode != 0
    assert "data.n" in proc.stderr and "integer" in proc.stderr.lower()
    assert not (tmp_path / "b" / "data").exists()


def test_output_directory_of_another_run_is_not_overwritten(tmp_path, run_recipe):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "metrics.json").write_text("{}")
    proc = run_recipe("cartpole", run_dir)
    assert proc.returncode != 0
    assert "already holds a run" in proc.stderr
    assert (run_dir / "metrics.json").read_text() == "{}"


def _snapshot(run_dir: Path) -> dict[str, bytes]:
    return {str(p.relative_to(run_dir)): p.read_bytes() for p in sorted(run_dir.rglob("*")) if p.is_file()}


def test_a_refused_command_leaves_the_run_it_was_refused_from_as_it_was(tmp_path, run_recipe):
    """R15: today Hydra has rewritten .hydra/*.yaml and appended to prorl.log (its job log) by the time
    the recipe refuses the command."""
    from prorl_recipes.rundir import lock_run_dir

    run_dir = tmp_path / "run"
    proc = run_recipe("cartpole", run_dir, "checkpoint.stop_after=2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    before = _snapshot(run_dir)
    assert ".hydra/config.yaml" in before and "prorl.log" in before
    refused = [
        ((), "already holds a run"),
        (("resume=true", "seed=1"), "settings that differ from the run's config.yaml: ['seed']"),
        (("resume=true", "env.num_realizations=0"), "'env.num_realizations' must be >= 1, got 0"),
        (("overwrite=true", "env.num_realizations=0"), "'env.num_realizations' must be >= 1, got 0"),
    ]
    for overrides, message in refused:
        proc = run_recipe("cartpole", run_dir, *overrides)
        assert proc.returncode != 0 and message in proc.stderr, (overrides, proc.stderr[-2000:])
        assert _snapshot(run_dir) == before, overrides
    lock = lock_run_dir(run_dir)  # as a run still going would hold it
    try:
        proc = run_recipe("cartpole", run_dir, "resume=true")
        assert proc.returncode != 0 and "another run is using" in proc.stderr
        assert _snapshot(run_dir) == before
    finally:
        lock.close()


def test_overwrite_clears_every_output_of_the_run_it_replaces(tmp_path, run_recipe):
    """R35: today another run's plots, <task>.log and logs/ stay beside the new outputs."""
    run_dir = tmp_path / "run"
    (run_dir / "logs" / "prorl_pendulum").mkdir(parents=True)
    (run_dir / "logs" / "prorl_pendulum" / "scalars.csv").write_text("old")
    for name in ("metrics.json", "pendulum.log", "stabilisation.png", "map_m_l.png"):
        (run_dir / name).write_text("old")
    proc = run_recipe("cartpole", run_dir, "overwrite=true")
    assert proc.returncode == 0, proc.stderr[-3000:]
    left = {p.name for p in run_dir.iterdir()}
    assert not left & {"pendulum.log", "stabilisation.png", "map_m_l.png"}, left
    assert [p.name for p in (run_dir / "logs").iterdir()] != ["prorl_pendulum"]
    assert not (run_dir / "logs" / "prorl_pendulum").exists()
    assert json.loads((run_dir / "metrics.json").read_text())["transitions/lhs"] == 400


def test_a_constant_reward_is_warned_of(tmp_path, run_recipe):
    # a threshold no step reaches: a reliability of 0 everywhere, which today trains on silently
    proc = run_recipe("cartpole", tmp_path / "run", "reliability.threshold=1000.0", "collector.total_frames=800")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "every reward of batch 1 is 0: PPO learns nothing from it" in proc.stdout + proc.stderr


def test_resume_without_checkpoint_says_so_and_starts_nothing(tmp_path, run_recipe):
    proc = run_recipe("cartpole", tmp_path / "none", "resume=true")
    assert proc.returncode != 0
    assert "no checkpoint" in proc.stderr
    assert not (tmp_path / "none" / "data").exists()


def test_corrupt_checkpoint_on_resume_says_so(tmp_path, hostile_pickle, run_recipe):
    run_dir = tmp_path / "run"
    proc = run_recipe("cartpole", run_dir, "checkpoint.stop_after=2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    (run_dir / "checkpoint.pt").write_bytes(b"not a checkpoint")
    proc = run_recipe("cartpole", run_dir, "resume=true")
    assert proc.returncode != 0
    assert "corrupt" in proc.stderr
    # F11: a pickle that would run code does not run on resume (today it writes the marker)
    obj, marker = hostile_pickle
    torch.save({"iteration": 1, "x": obj}, run_dir / "checkpoint.pt")
    proc = run_recipe("cartpole", run_dir, "resume=true")
    assert proc.returncode != 0 and "checkpoint.pt' is truncated, corrupt or unreadable" in proc.stderr
    assert not marker.exists()


def test_resume_on_a_truncated_history_or_config_names_the_file(tmp_path, run_recipe):
    run_dir = tmp_path / "run"
    proc = run_recipe("cartpole", run_dir, "checkpoint.stop_after=2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    history = run_dir / "eval_history.json"
    intact = history.read_bytes()
    history.write_bytes(intact[: len(intact) // 2])  # today: a raw JSONDecodeError
    proc = run_recipe("cartpole", run_dir, "resume=true")
    assert proc.returncode != 0
    assert "evaluation history '" + str(history) + "' is truncated, corrupt or unreadable" in proc.stderr
    history.write_bytes(intact)
    (run_dir / "config.yaml").write_text("seed: [unclosed\n")  # today: yaml's raw ParserError
    proc = run_recipe("cartpole", run_dir, "resume=true")
    assert proc.returncode != 0
    assert f"the run's config '{run_dir / 'config.yaml'}' is missing, truncated or unreadable" in proc.stderr


def test_resume_on_a_checkpoint_of_another_policy_kind_names_it(tmp_path, run_recipe):
    """Today: torch's raw state_dict error (missing and unexpected keys)."""
    mlp, history = tmp_path / "mlp", tmp_path / "history"
    for run_dir, kind in ((mlp, "mlp"), (history, "history")):
        proc = run_recipe("cartpole", run_dir, f"policy={kind}", "checkpoint.stop_after=2")
        assert proc.returncode == 0, proc.stderr[-3000:]
    (mlp / "checkpoint.pt").write_bytes((history / "checkpoint.pt").read_bytes())
    proc = run_recipe("cartpole", mlp, "policy=mlp", "resume=true")
    assert proc.returncode != 0
    assert "was written by a run with network={" in proc.stderr and "'policy': 'history'" in proc.stderr


def test_resume_on_a_foreign_dataset_is_refused_naming_the_setting(tmp_path, run_recipe):
    """R28: today the run refits on the 37 foreign rows, exits 0, and reports 400 transitions."""
    from torchrl_prorl import LatinHypercubeSource
    from torchrl_prorl.tasks import CartPole

    run_dir = tmp_path / "run"
    proc = run_recipe("cartpole", run_dir, "checkpoint.stop_after=2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    LatinHypercubeSource(CartPole(), seed=7).make_buffer(37, run_dir / "data", overwrite=True)
    (run_dir / "surrogate.pt").unlink()  # as if the run had stopped before fitting
    proc = run_recipe("cartpole", run_dir, "resume=true")
    assert proc.returncode != 0
    assert "holds a dataset with n=37, expected n=400" in proc.stderr


def test_visited_data_count_the_rollouts_and_explore_with_a_run_policy(tmp_path, run_recipe):
    """data.source=visited: the rollouts' steps the data do not keep are in transitions/training;
    a run's own policy.pt explores the next run's data."""
    common = ["data.source=visited", "data.explore_steps=96"]
    proc = run_recipe("pendulum", tmp_path / "random", *common, "data.explore_policy=random",
                      "data.keep_explore=false")
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads((tmp_path / "random" / "metrics.json").read_text())
    assert metrics["transitions/lhs"] == 400 and metrics["transitions/training"] == 400 + 96
    policy = tmp_path / "random" / "policy.pt"
    proc = run_recipe("pendulum", tmp_path / "policy", *common, f"data.explore_policy={policy}",
                      "data.explore_std=0.2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads((tmp_path / "policy" / "metrics.json").read_text())
    assert metrics["transitions/lhs"] == metrics["transitions/training"] == 400  # the data keep the rollouts
    meta = read_metadata(tmp_path / "policy" / "data")
    assert (meta["explore_policy"], meta["explore_std"], meta["explore_steps"]) == (str(policy), 0.2, 96)


def test_resume_refuses_visited_data_of_other_explore_settings(tmp_path):
    from hydra import compose, initialize_config_dir
    from prorl_recipes.prorl import make_dataset

    given = ["task=pendulum", "data.n=300", "data.source=visited", "data.explore_policy=random"]
    with initialize_config_dir(str(CONF), version_base="1.3"):
        cfg = compose("prorl", overrides=[*given, "data.explore_steps=64"])
        resumed = compose("prorl", overrides=[*given, "data.explore_steps=64", "resume=true"])
        other = compose("prorl", overrides=[*given, "data.explore_steps=128", "resume=true"])
    task = make_task("pendulum")
    buffer, steps = make_dataset(cfg, task, tmp_path)
    assert len(buffer) == steps == 300
    reused, _ = make_dataset(resumed, task, tmp_path)
    assert (reused[:] == buffer[:]).all()
    with pytest.raises(DatasetError, match="holds a dataset with explore_steps=64, expected explore_steps=128"):
        make_dataset(other, task, tmp_path)


@pytest.mark.parametrize("task, policy", [("cartpole", "mlp"), ("pendulum", "history")])
def test_interrupted_run_resumes_to_the_same_final_policy(tmp_path, task, policy, run_recipe):
    """Episodes run on across batches: the checkpoint's carry (states, φ, windows) resumes them."""
    straight, split = tmp_path / "straight", tmp_path / "split"
    kind = f"policy={policy}"
    assert run_recipe(task, straight, kind).returncode == 0
    proc = run_recipe(task, split, kind, "checkpoint.stop_after=2")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert not (split / "policy.pt").exists()
    first_s = torch.load(split / "checkpoint.pt", weights_only=True)["elapsed_s"]  # plain data
    assert first_s > 0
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
    # the resumed run's time counts the first invocation too (today: only the last one)
    metrics = json.loads((split / "metrics.json").read_text())
    assert metrics["time/train_s"] > first_s
    assert metrics["time/total_s"] >= metrics["time/train_s"]


def test_a_run_killed_between_checkpoints_logs_each_iteration_once(tmp_path, run_recipe, tiny):
    """Iterations after the last checkpoint run again on resume; the log holds each once."""
    run_dir, budget = tmp_path / "run", ["collector.total_frames=8000"]  # 20 iterations
    command = [sys.executable, str(RECIPES / "prorl.py"), f"hydra.run.dir={run_dir}", *tiny, *budget]
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "PYTHONWARNINGS": "ignore"})
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        logged = list(run_dir.glob("logs/*/scalars/loss_objective.csv"))
        if logged and len(logged[0].read_text().splitlines()) >= 2:
            break
        time.sleep(0.02)
    proc.kill()
    proc.wait()
    assert not (run_dir / "metrics.json").exists(), "the run ended before it was killed"
    proc = run_recipe("cartpole", run_dir, *budget, "resume=true")
    assert proc.returncode == 0, proc.stderr[-3000:]
    logged = list(run_dir.glob("logs/*/scalars/loss_objective.csv"))
    assert len(logged) == 1  # the resumed run logs into the experiment it continues
    steps = [int(line.split(",")[0]) for line in logged[0].read_text().splitlines()]
    assert steps == [400 * i for i in range(1, 21)]


@pytest.mark.slow
@pytest.mark.parametrize("task, floor", [("cartpole", 0.9), ("pendulum", 0.5)])
def test_default_recipe_learns_a_controller(tmp_path, task, floor):
    """The whole default run; the floor is far below the measured figure (README), so only a
    broken pipeline fails it."""
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.run(
        [sys.executable, str(RECIPES / "prorl.py"), f"task={task}", f"hydra.run.dir={tmp_path}"],
        capture_output=True, text=True, env=env, timeout=1800,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["static_1000/success_rate"] >= floor
    cfg = OmegaConf.load(tmp_path / "config.yaml")
    assert metrics["transitions/lhs"] == cfg.data.n >= 2000  # the recipe's own budget


# -- settings that make no run, run directories (issue 13) ------------------------------------


@pytest.fixture(scope="module")
def common():
    """The recipes' run directories and checks (``prorl_recipes.run``)."""
    from prorl_recipes import run

    return run


def _config(name: str, *overrides: str):
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(str(CONF), version_base="1.3"):
        return compose(name, overrides=list(overrides)), compose(name)


@pytest.mark.parametrize(
    "override, match",
    [
        ("env.num_realizations=0", "'env.num_realizations' must be >= 1, got 0"),
        ("surrogate.members=0", "'surrogate.members' must be >= 1, got 0"),
        ("data.phi=box", r"'data.phi' must be one of \['phi', 'uniform'\], got 'box'"),
        ("collector.total_frames=-3200", "'collector.total_frames' must be >= 1, got -3200"),
        ("evaluation.final_episodes=8", r"'evaluation.final_episodes' must differ .*\(8\).* got 8"),
    ],
)
def test_a_setting_that_makes_no_run_fails_before_any_data(tmp_path, override, match, run_recipe):
    # today these exit 0 (task, frames) or fail after data and surrogate training
    proc = run_recipe("cartpole", tmp_path / "run", override)
    assert proc.returncode != 0
    assert re.search(match, proc.stderr), proc.stderr[-2000:]
    assert not (tmp_path / "run" / "data").exists() and not (tmp_path / "run" / "config.yaml").exists()


def test_the_settings_are_checked_against_the_task_s_own_values():
    cfg, defaults = _config("prorl", "task=pendulum", "collector.total_frames=3000")
    match = r"'collector.total_frames' must be a multiple of 'collector.frames_per_batch' \(12800\).* got 3000"
    with pytest.raises(ValueError, match=match):
        check_settings(cfg)
    check_settings(defaults)


_HELD_MEMORY = """
import ctypes, torch
from prorl_recipes.run import hold_freed_memory

class Mallinfo2(ctypes.Structure):  # glibc's struct mallinfo2
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd",
                "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")]

info = ctypes.CDLL(None).mallinfo2
info.restype = Mallinfo2
applied = hold_freed_memory()
before = info()
tensor = torch.ones(4 * 2**20)  # 16 MiB
alive = info()
del tensor
print(applied, alive.hblkhd - before.hblkhd, alive.arena - before.arena, info().arena - before.arena)
"""


@pytest.mark.skipif(platform.libc_ver() < ("glibc", "2.33"), reason="glibc's mallopt and mallinfo2")
def test_a_run_keeps_the_memory_it_frees():
    # by default glibc maps a 16 MiB tensor on its own and unmaps it when freed, so the next
    # one faults its pages in again; a run's start keeps it in the heap, and the heap keeps it
    out = subprocess.run([sys.executable, "-c", _HELD_MEMORY], capture_output=True, text=True, check=True)
    applied, mapped, grown, kept = out.stdout.split()
    assert applied == "True"
    assert int(mapped) == 0, "the tensor was mapped on its own"
    assert int(kept) == int(grown), "the heap gave the freed tensor back"


def test_training_episodes_run_past_the_horizon_that_validation_scores(common, tmp_path):
    # env.max_steps limits the training episodes only: an episode that survives the task's
    # 200 steps runs on to the limit, while validation and success keep the task's horizon
    from prorl_recipes.prorl import make_train_env

    from torchrl_prorl.controllers import lqr_policy

    cfg, _ = _config("prorl", "env.max_steps=260", "env.num_envs=4", "env.num_realizations=2")
    task = common.start_run(cfg, tmp_path / "run").task  # accepted: above the horizon
    env = make_train_env(cfg, task, None, "cpu")  # the exact physics: no surrogate to fit
    with torch.no_grad():
        td = env.rollout(300, lqr_policy(task), break_when_any_done=False)
    count = td["next", "step_count"].squeeze(-1)
    truncated = td["next", "truncated"].squeeze(-1)
    assert task.horizon == 200 and (count == 200).any()  # the LQR balances past the horizon
    assert not truncated[count == 200].any()
    assert (count <= 260).all() and truncated[count == 260].all() and (count == 260).any()


def test_cuda_on_a_machine_without_it_fails_at_start(common, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    cfg, _ = _config("prorl", "device=cuda")
    with pytest.raises(ValueError, match=r"'device' is 'cuda' but this machine has no CUDA device"):
        check_settings(cfg)


def test_a_second_run_in_the_same_directory_is_refused_while_the_first_holds_it(tmp_path):
    from prorl_recipes.rundir import lock_run_dir

    first = lock_run_dir(tmp_path)
    try:
        with pytest.raises(RuntimeError, match=rf"another run is using '{tmp_path}'"):
            lock_run_dir(tmp_path)
    finally:
        first.close()
    lock_run_dir(tmp_path).close()  # released with its holder


def test_two_runs_started_in_one_directory_do_not_mix(tmp_path, run_recipe, tiny):
    # today both exit 0, leaving one run's config and data beside the other's policy
    run_dir = tmp_path / "run"
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "HYDRA_FULL_ERROR": "1"}
    first = subprocess.Popen(
        [sys.executable, str(RECIPES / "prorl.py"), f"hydra.run.dir={run_dir}", *tiny, "surrogate.epochs=40"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )
    try:
        for _ in range(600):
            if (run_dir / "config.yaml").exists() or first.poll() is not None:
                break
            time.sleep(0.05)
        second = run_recipe("cartpole", run_dir, "seed=1")
        assert second.returncode != 0
        assert "another run is using" in second.stderr, second.stderr[-2000:]
    finally:
        out, err = first.communicate(timeout=600)
    assert first.returncode == 0, err[-3000:]
    assert OmegaConf.load(run_dir / "config.yaml").seed == 0


def _fake_run(run_dir: Path, cfg) -> None:
    run_dir.mkdir(parents=True)
    for name in ("checkpoint.pt", "metrics.json", "policy.pt", "eval_history.json", "surrogate.pt"):
        (run_dir / name).write_text("old")
    (run_dir / "data").mkdir()
    (run_dir / "data" / "metadata.json").write_text("{}")
    OmegaConf.save(cfg, run_dir / "config.yaml")


def test_overwrite_removes_what_resume_would_read_back(tmp_path):
    from prorl_recipes import rundir

    # today: overwrite=true, killed before its first checkpoint, then resume=true continues
    # the old run's checkpoint (and data) under the new settings
    cfg, _ = _config("prorl", "overwrite=true")
    run_dir = tmp_path / "run"
    _fake_run(run_dir, cfg)
    (run_dir / "notes.txt").write_text("mine")
    rundir.check_run_dir(run_dir, cfg)
    rundir.clear_run_dir(run_dir, hydra_outputs=False)  # what take_run_dir does with overwrite=true
    assert sorted(p.name for p in run_dir.iterdir()) == ["notes.txt"]
    cfg.resume = True
    with pytest.raises(FileNotFoundError, match="holds no checkpoint.pt; nothing to resume"):
        rundir.check_run_dir(run_dir, cfg)


def test_a_read_only_run_directory_fails_at_start(tmp_path, monkeypatch):
    from prorl_recipes.rundir import take_run_dir

    cfg, _ = _config("prorl", "resume=true")
    _fake_run(tmp_path / "run", cfg)
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    with pytest.raises(PermissionError, match=rf"the run directory '{tmp_path}/run' is not writable"):
        take_run_dir(tmp_path / "run", cfg)


# -- φ varied in time in training -----------------------------------------------------------


@pytest.mark.parametrize("task", ["cartpole", "acrobot", "pendulum"])
@pytest.mark.parametrize("variation", ["drift", "abrupt", "mixed"])
def test_the_training_envs_vary_phi_as_env_variation_says(task, variation):
    """PRO-RL's surrogate env and the baselines' exact env both move φ within an episode."""
    from prorl_recipes.baselines import make_exact_env
    from prorl_recipes.prorl import make_train_env

    from torchrl_prorl import DynamicsModel, make_task

    settings = [
        f"task={task}", f"env.variation={variation}", "env.drift_std=0.2", "env.change_step=2",
        "env.num_envs=4",
    ]
    prorl, _ = _config("prorl", *settings)
    dr, _ = _config("baseline", *settings, "method=dr")
    check_settings(prorl), check_settings(dr)
    problem = make_task(task)
    for env in (make_train_env(prorl, problem, DynamicsModel(problem), "cpu"), make_exact_env(dr, problem, "cpu")):
        sampler = env.base_env.phi_sampler
        assert (sampler.variation, sampler.drift_std, sampler.change_step) == (variation, 0.2, 2)
        base, name = env.base_env, problem.physics_parameters[0]
        td, phi = base.reset(), []
        for _ in range(4):  # step, never reset: an episode that ends keeps its φ's course
            phi.append(td["params", name])
            td = step_mdp(base.step(base.rand_action(td)))
        phi = torch.stack([*phi, td["params", name]], 1)  # φ at reset, then after each step
        moved = phi[:, 1:] != phi[:, :-1]
        rows = {"drift": slice(None), "abrupt": slice(None), "mixed": slice(1, None, 3)}[variation]
        if variation == "abrupt":
            assert moved[:, 2].all() and not moved[:, [0, 1, 3]].any()  # once, at step 2
        else:
            assert moved[rows].all()
        if variation == "mixed":
            assert not moved[0::3].any() and moved[2::3, 2].all()


@pytest.mark.parametrize("task", ["cartpole", "acrobot"])
def test_a_tiny_run_trained_under_changing_phi_reports_its_drift_curve(tmp_path, task, run_recipe):
    proc = run_recipe(task, tmp_path, "env.variation=mixed", "env.num_envs=4", "env.change_step=20",
                      "evaluation.curve_episodes=4")
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    horizon = {"cartpole": 200, "acrobot": 500}[task]
    for prefix in ("drift_std_0.05", "drift_std_0.4", f"abrupt_at_{horizon // 4}", f"abrupt_at_{3 * horizon // 4}"):
        assert metrics[f"{prefix}/episodes"] == 4 and 0 <= metrics[f"{prefix}/success_rate"] <= 1
    assert OmegaConf.load(tmp_path / "config.yaml").env.variation == "mixed"


@pytest.mark.parametrize("phi", ["phi", "uniform"])
def test_env_phi_sets_the_distribution_training_draws_phi_from(phi):
    """PRO-RL's surrogate env and DR's exact env draw φ, and the surrogate's K realizations,
    from Φ or uniformly over its support; the data keep their own data.phi."""
    from prorl_recipes.baselines import make_exact_env
    from prorl_recipes.prorl import make_source, make_train_env

    task = make_task("pendulum")
    expected = task.default_uncertainty()
    expected = expected.uniform_support() if phi == "uniform" else expected
    prorl, _ = _config("prorl", "task=pendulum", f"env.phi={phi}", "env.num_envs=512")
    dr, _ = _config("baseline", "task=pendulum", f"env.phi={phi}", "method=dr", "env.num_envs=512")
    check_settings(prorl), check_settings(dr)
    assert make_source(prorl, task).uncertainty == task.default_uncertainty()
    for env in (make_train_env(prorl, task, DynamicsModel(task), "cpu"), make_exact_env(dr, task, "cpu")):
        assert env.base_env.uncertainty == expected
        td = env.reset()
        mass = td["params", "m"]
        # the physical parameters' draws: a Gaussian's concentrate at the centre, a uniform's not
        low, high = expected["m"].distribution.low, expected["m"].distribution.high
        tails = ((mass - low) < 0.1 * (high - low)).double().mean().item()
        assert (tails > 0.05) == (phi == "uniform"), tails


def test_env_phi_uniform_with_the_nominal_method_is_refused():
    cfg, _ = _config("baseline", "task=pendulum", "env.phi=uniform", "method=nominal")
    with pytest.raises(ValueError, match="'env.phi' is 'uniform' but method nominal"):
        check_settings(cfg)


@pytest.mark.parametrize("phi", ["phi", "uniform"])
def test_data_phi_sets_the_distribution_the_data_draw_phi_from(phi):
    from prorl_recipes.prorl import make_source

    cfg, _ = _config("prorl", "task=pendulum", f"data.phi={phi}", "data.source=visited",
                     "data.explore_policy=random")
    task = make_task("pendulum")
    expected = task.default_uncertainty()
    expected = expected.uniform_support() if phi == "uniform" else expected
    source = make_source(cfg, task)
    assert source.uncertainty == expected
    # the recorded settings tell the two apart, so a resume on the other data is refused
    assert ("Uniform" in repr(source.uncertainty)) == (phi == "uniform")
