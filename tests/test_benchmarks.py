"""The analysis in benchmarks/pendulum_failures.py (the true-φ swap and the breakdown's bins),
the settings and arithmetic of benchmarks/ppo_update.py, the configs of
benchmarks/surrogate_throughput.py and how benchmarks/recipe_stages.py stops."""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import runpy
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from torchrl_prorl.controllers import swing_up_policy
from torchrl_prorl.policy import load_policy, make_actor_critic
from torchrl_prorl.tasks import Pendulum

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
FAILURES = runpy.run_path(str(BENCHMARKS / "pendulum_failures.py"))
PPO_UPDATE = runpy.run_path(str(BENCHMARKS / "ppo_update.py"))
TINY_CARTPOLE = ["env.num_envs=8", "collector.frames_per_batch=80", "collector.total_frames=160",
                 "loss.mini_batch_size=30", "loss.ppo_epochs=2"]


def test_true_phi_replaces_the_estimate_by_the_episodes_log_phi():
    actor, _ = make_actor_critic(Pendulum(), policy="osi", window=4)
    params = TensorDict(
        m=torch.tensor([0.5, 2.0]),
        l=torch.tensor([1.0, 0.3]),
        g=torch.tensor([9.0, 11.0]),
        batch_size=[2],
    )
    td = TensorDict(
        observation=torch.zeros(2, 3),
        is_init=torch.ones(2, 1, dtype=torch.bool),
        params=params,
        batch_size=[2],
    )
    out = FAILURES["with_true_phi"](actor)(td.clone())
    expected = torch.stack([params["m"], params["l"], params["g"]], -1).log()
    assert torch.equal(out["phi_estimate"], expected)
    assert not torch.equal(actor(td.clone())["phi_estimate"], expected)  # the learned estimate differs
    assert out["action"].shape == (2, 1)
    with pytest.raises(ValueError, match="needs an 'osi' policy"):
        FAILURES["with_true_phi"](make_actor_critic(Pendulum())[0])


def test_breakdown_bins_partition_the_episodes():
    task = Pendulum()
    out = FAILURES["breakdown"](swing_up_policy(task, oracle=True), task, 40, 3)
    bins = [k for k in out if k.startswith("episodes_l[")]
    assert sum(out[k] for k in bins) == 40
    heavy = out["episodes_heavy"]
    mixed = (heavy * out["success_heavy"] + (40 - heavy) * out["success_light"]) / 40
    assert mixed == pytest.approx(out["success"])
    assert 0 <= out["heavy_median_first_in_step"] <= out["heavy_median_settle_step"] <= 200


def test_ppo_update_times_the_recipes_own_update():
    out = PPO_UPDATE["run"]("prorl/cartpole", [*TINY_CARTPOLE, "policy=history"], 2, True)
    # the recipe's settings, overrides included, set the work
    assert (out["frames"], out["ppo_epochs"], out["mini_batch_size"], out["policy"]) == (80, 2, 30, "history")
    assert out["compile"] is False and out["warmup_s"] > 0  # CartPole's PPO runs uncompiled
    median = out["update_s"]["median"]
    assert out["update_s"]["min"] <= median and len(out["update_s"]["all"]) == 2
    assert out["frame_epochs_per_s"] == pytest.approx(80 * 2 / median, abs=1)  # rounded to an int
    assert out["ms_per_minibatch"] == pytest.approx(1e3 * median / (2 * 3), rel=1e-3)  # 80 = 30 + 30 + 20
    shares = out["profile_share"]
    assert 0 < shares["matmuls"] < 1 and 0 < shares["activations"] < 1


@pytest.mark.parametrize(
    "recipe, overrides, match",
    [("prorl/nope", [], "no recipe 'prorl/nope'"),
     ("prorl/cartpole", [*TINY_CARTPOLE, "loss.ppo_epochs=0"], "ppo_epochs"),
     ("sac/pendulum", [], "has no PPO update")],
    ids=["missing", "bad-setting", "not-ppo"],
)
def test_ppo_update_refuses_what_it_cannot_time(recipe, overrides, match):
    with pytest.raises((SystemExit, ValueError), match=match):
        PPO_UPDATE["settings"](recipe, overrides)


def test_surrogate_throughput_steps_the_configs_asked_for(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))  # it imports env_throughput's timer
    throughput = runpy.run_path(str(BENCHMARKS / "surrogate_throughput.py"))
    for task in ("cartpole", "pendulum"):  # its default configs hold the recipes' operating points
        cfg = PPO_UPDATE["settings"](f"prorl/{task}", [])
        assert (cfg.env.num_envs, cfg.env.num_realizations) in throughput["CONFIGS"]
        assert cfg.reliability.next_state == "env"  # what --next-state env measures them with
    assert throughput["config"]("128x64") == (128, 64)
    for bad in ("128", "0x4", "4x-1", "2x3x4", "axb"):
        with pytest.raises(argparse.ArgumentTypeError, match="BxK"):
            throughput["config"](bad)
    out = throughput["main"](["--configs", "1x1", "3x2", "--duration", "0.01", "--warmup", "0",
                              "--rounds", "1"])
    configs = out["tasks"]["cartpole"]["configs"]
    assert list(configs) == ["B1_K1", "B3_K2"]
    step = configs["B3_K2"]["step"]
    assert (configs["B3_K2"]["B"], configs["B3_K2"]["K"]) == (3, 2)
    assert step["env_steps_per_s"] == pytest.approx(3e3 / step["ms_per_step"], rel=1e-2)
    assert step["realization_predictions_per_s"] == pytest.approx(2 * step["env_steps_per_s"], rel=1e-2)
    assert "target_met" not in configs["B3_K2"]  # the plumbing target starts at B·K = 65,536
    raw = configs["B3_K2"]["raw_ms"]
    assert set(raw) == {"mlp", "kde", "reliability", "total"}  # the paper's mode: a KDE a step
    assert raw["total"] == pytest.approx(raw["mlp"] + raw["kde"] + raw["reliability"], abs=2e-3)
    env_rule = throughput["main"](["--configs", "2x2", "--next-state", "env", "--duration", "0.01",
                                   "--warmup", "0", "--rounds", "1"])
    assert env_rule["next_state"] == "env" and "next_state='env'" in env_rule["env"]
    assert set(env_rule["tasks"]["cartpole"]["configs"]["B2_K2"]["raw_ms"]) == {"mlp", "reliability", "total"}


def test_recipe_stages_stopped_stops_the_recipe_run_it_started(tmp_path):
    """SIGTERM to ``benchmarks/recipe_stages.py`` (as ``kill`` or a job scheduler sends) ends
    the recipe run it started, which would otherwise go on alone, holding the CPU of the next
    timing; here the "recipe" writes its pid and sleeps."""
    (tmp_path / "recipes" / "fake").mkdir(parents=True)
    pid_file = tmp_path / "pid"
    (tmp_path / "recipes" / "fake" / "sleeper.py").write_text(
        f"import os, time\nopen({str(pid_file)!r}, 'w').write(str(os.getpid()))\ntime.sleep(120)\n"
    )
    driver = (
        "import runpy, sys\nfrom pathlib import Path\n"
        f"bench = runpy.run_path({str(BENCHMARKS / 'recipe_stages.py')!r})\n"
        f"bench['run'].__globals__['RECIPES'] = Path({str(tmp_path / 'recipes')!r})\n"
        "sys.argv = ['recipe_stages.py', 'fake/sleeper']\n"
        "bench['main']()\n"
    )
    benchmark = subprocess.Popen([sys.executable, "-c", driver])
    try:
        deadline = time.monotonic() + 60
        while not (pid_file.is_file() and pid_file.read_text()):
            assert benchmark.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        run_pid = int(pid_file.read_text())
        benchmark.send_signal(signal.SIGTERM)
        assert benchmark.wait(timeout=60) == 128 + signal.SIGTERM
        with pytest.raises(ProcessLookupError):
            os.kill(run_pid, 0)  # stopped, and reaped by the benchmark
    finally:
        benchmark.kill()
        if pid_file.is_file() and pid_file.read_text():
            with contextlib.suppress(ProcessLookupError):
                os.kill(int(pid_file.read_text()), signal.SIGKILL)


@pytest.mark.parametrize(
    "script, argv, needle",
    [
        # B13: today --rounds 0 exits 0 having timed nothing, with Infinity and NaN in its JSON
        ("surrogate_throughput.py", ["--rounds", "0"], "argument --rounds: must be an int >= 1, got '0'"),
        (
            "surrogate_throughput.py",
            ["--duration", "-1"],
            "argument --duration: must be a finite number > 0.0, got '-1'",
        ),
        ("env_throughput.py", ["--duration", "nan"], "argument --duration: must be a finite number > 0.0, got 'nan'"),
        ("gym_validation.py", ["--repeats", "0"], "argument --repeats: must be an int >= 1, got '0'"),
        (
            "gym_validation.py",
            ["--out", "/no/such/dir/r.json"],
            "the directory '/no/such/dir' of '/no/such/dir/r.json' does not exist",
        ),
        (
            "pendulum_failures.py",
            ["--episodes", "0", "--references"],
            "argument --episodes: must be an int >= 1, got '0'",
        ),
        (
            "surrogate_on_policy.py",
            ["--task", "pendulum", "--policy", "p.pt", "--cap", "0"],
            "argument --cap: must be an int >= 1, got '0'",
        ),
        (
            "surrogate_on_policy.py",
            ["--task", "pendulum", "--policy", "/no/such/policy.pt"],
            "--policy must be a policy.pt file, got '/no/such/policy.pt'",
        ),
        ("ensemble_cost.py", ["--members", "1", "0"], "argument --members: must be an int >= 1, got '0'"),
        ("surrogate_grid.py", ["/no/such/run"],
         "'/no/such/run' is not a finished PRO-RL run directory: it has no config.yaml, policy.pt, surrogate.pt"),
    ],
)
def test_a_bad_benchmark_argument_is_refused_before_anything_is_timed(capsys, monkeypatch, script, argv, needle):
    monkeypatch.syspath_prepend(str(BENCHMARKS))  # surrogate_throughput imports env_throughput's timer
    main = runpy.run_path(str(BENCHMARKS / script))["main"]
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert needle in capsys.readouterr().err


def test_every_policy_of_pendulum_failures_is_checked_before_any_runs(tmp_path, capsys):
    from torchrl_prorl.policy import save_policy
    from torchrl_prorl.tasks import CartPole

    pendulum = save_policy(tmp_path / "p.pt", make_actor_critic(Pendulum())[0], Pendulum())
    cartpole = save_policy(tmp_path / "c.pt", make_actor_critic(CartPole())[0], CartPole())
    with pytest.raises(SystemExit):
        FAILURES["main"]([str(pendulum), str(cartpole), "--episodes", "2"])
    captured = capsys.readouterr()
    assert "c.pt holds a cartpole policy" in captured.err
    assert captured.out == ""  # the Pendulum policy did not run first


def test_a_benchmark_writes_null_for_what_it_could_not_measure(tmp_path):
    from torchrl_prorl._io import json_text

    assert json_text({"steps_per_s": 0.0, "ratio": float("inf"), "x": [float("nan")]}) == (
        '{"steps_per_s": 0.0, "ratio": null, "x": [null]}'
    )


def test_surrogate_on_policy_reports_each_sources_errors_and_rollout_steps(tmp_path):
    pytest.importorskip("mujoco", reason="the benchmark runs on a MuJoCo task here")
    from torchrl_prorl.policy import save_policy
    from torchrl_prorl.tasks import make_task

    task = make_task("inverted_pendulum", nthread=1)
    policy = save_policy(tmp_path / "policy.pt", make_actor_critic(task)[0], task)
    out, cap = tmp_path / "r.json", 5
    runpy.run_path(str(BENCHMARKS / "surrogate_on_policy.py"))["main"]([
        "--task", "inverted_pendulum", "--policy", str(policy), "--n", "300", "--epochs", "2",
        "--hidden", "8", "--explore-steps", "32", "--episodes", "4", "--box-points", "64",
        "--cap", str(cap), "--out", str(out),
    ])
    report = json.loads(out.read_text())
    assert report["task"] == "inverted_pendulum" and report["surrogate"] == {"hidden": [8], "epochs": 2}
    assert report["test_set"]["episodes"] == 4 and report["test_set"]["transitions"] >= 4
    assert set(report["sources"]) == {"lhs", "visited_policy", "visited_random"}
    for source in report["sources"].values():
        assert source["real_transitions"] == 300
        for part in ("on_policy", "box"):
            errors = source[part]
            assert set(errors["nrmse"]) == set(task.state_names)
            values = [v for v in errors["nrmse"].values() if v is not None] + [errors["median_nrmse"]]
            assert values and all(math.isfinite(v) and v >= 0 for v in values)
        assert set(source["rollout"]) == {"tol_0.1", "tol_0.5"}
        for steps in source["rollout"].values():
            assert 0 <= steps["median_steps"] <= cap and 0 <= steps["reached_end"] <= 1
        loose, strict = source["rollout"]["tol_0.5"], source["rollout"]["tol_0.1"]
        assert loose["mean_steps"] >= strict["mean_steps"]  # a looser tolerance holds as long


def test_surrogate_on_policy_rollouts_of_the_exact_physics_stay_within_any_tolerance():
    pytest.importorskip("mujoco", reason="the benchmark runs on a MuJoCo task here")
    from torchrl_prorl.tasks import make_task

    bench = runpy.run_path(str(BENCHMARKS / "surrogate_on_policy.py"))
    task = make_task("inverted_double_pendulum", nthread=1)
    torch.manual_seed(0)
    policy = make_actor_critic(task)[0]
    run = bench["policy_episodes"](policy, task, 8, seed=1)
    scale = run["steps"][torch.arange(run["steps"].shape[0])[:, None] < run["length"]]["state"].std(0)

    def exact(state, control, params):
        return task.step(state, control, params)

    def biased(state, control, params):
        return exact(state, control, params) + 0.5 * scale

    # the same φ and the same noise as the real episode: only the model differs
    same = bench["rollout_steps"](exact, policy, task, run, 20, [1e-9], scale.double(), 0)["tol_1e-09"]
    assert same["reached_end"] == 1 and same["ended_by"] == {}
    off = bench["rollout_steps"](biased, policy, task, run, 20, [0.1], scale.double(), 0)["tol_0.1"]
    assert off["median_steps"] == 0 and off["reached_end"] == 0


def test_ensemble_cost_times_the_recipe_s_surrogate_and_training_env_per_member_count(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))  # it composes the recipe's settings as surrogate_on_policy does
    out = tmp_path / "r.json"
    runpy.run_path(str(BENCHMARKS / "ensemble_cost.py"))["main"]([
        "--task", "pendulum", "--n", "300", "--epochs", "1", "--steps", "3", "--rounds", "2",
        "--members", "1", "3", "--override", "env.num_envs=4", "--override", "env.num_realizations=6",
        "--out", str(out),
    ])
    report = json.loads(out.read_text())
    assert (report["envs"], report["realizations"]) == (4, 6)  # the overrides reached the training env
    assert [row["members"] for row in report["rows"]] == [1, 3]
    first, ensemble = report["rows"]
    assert first["fit_ratio"] == first["step_ratio"] == 1.0
    for row in report["rows"]:
        assert row["fit_s"] > 0 and row["step_s"] > 0 and math.isfinite(row["median_nrmse"])
    assert ensemble["step_ratio"] == ensemble["step_s"] / first["step_s"]


def test_ensemble_cost_refuses_a_bad_recipe_setting_before_any_data(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    main = runpy.run_path(str(BENCHMARKS / "ensemble_cost.py"))["main"]
    with pytest.raises(ValueError, match="'env.num_realizations' must be >= 1, got 0"):
        main(["--task", "pendulum", "--override", "env.num_realizations=0"])


def test_surrogate_grid_scores_the_run_s_policy_on_its_surrogate_and_the_exact_simulator(tmp_path):
    from omegaconf import OmegaConf

    from torchrl_prorl import DynamicsModel
    from torchrl_prorl.evaluation import grid_protocol
    from torchrl_prorl.policy import save_policy
    from torchrl_prorl.tasks import make_task

    task = make_task("pendulum")
    torch.manual_seed(0)
    actor, model = make_actor_critic(task)[0], DynamicsModel(task)  # untrained: far from the physics
    save_policy(tmp_path / "policy.pt", actor, task)
    model.save(tmp_path / "surrogate.pt")
    OmegaConf.save({"task": "pendulum", "seed": 3, "evaluation": {"grid_points": 4, "grid_episodes": 2}},
                   tmp_path / "config.yaml")
    out = tmp_path / "r.json"
    runpy.run_path(str(BENCHMARKS / "surrogate_grid.py"))["main"]([str(tmp_path), "--out", str(out)])
    report = json.loads(out.read_text())
    assert (report["values"], report["episodes"]) == (2, 2) and len(report["points"]) == 2**3  # m, l, g
    policy = load_policy(tmp_path / "policy.pt")
    for name, on in (("exact", None), ("surrogate", DynamicsModel.load(tmp_path / "surrogate.pt", task))):
        # the run's validation draws (seed + 2), on the exact simulator or the surrogate
        expected = grid_protocol(policy, task, values=2, episodes=2, seed=5, model=on).summary()
        assert report["summary"][name]["average_return"] == pytest.approx(expected["average_return"])
    returns = {(p["return_exact"], p["return_surrogate"]) for p in report["points"]}
    assert all(a != b for a, b in returns)  # the untrained surrogate is not the simulator
