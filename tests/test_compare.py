"""The comparison driver at tiny budgets: it runs, collects, tabulates and plots over seeds."""
from __future__ import annotations

import json
import math
import os
import runpy
import statistics
import subprocess
import sys
from pathlib import Path

RECIPES = Path(__file__).resolve().parents[1] / "recipes"

TINY = [
    "data.n=300", "surrogate.epochs=1", "env.num_envs=2", "env.num_realizations=4",
    "collector.frames_per_batch=400", "collector.total_frames=800", "loss.ppo_epochs=1",
    "loss.mini_batch_size=200", "evaluation.every=1", "evaluation.episodes=4",
    "evaluation.final_episodes=8", "evaluation.gym_episodes=1", "evaluation.map_size=2",
    "evaluation.map_episodes_per_cell=1", "evaluation.grid_points=4", "evaluation.grid_episodes=2",
    "compile=false",  # torch.compile's seconds would dwarf these runs (test_recipes runs it compiled)
]


def compare(root: Path, *args: str) -> subprocess.CompletedProcess:
    overrides = [a for o in TINY for a in ("--override", o)]
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    return subprocess.run(
        [sys.executable, str(RECIPES / "compare.py"), "--root", str(root), "--threads", "1", *args, *overrides],
        capture_output=True, text=True, env=env, timeout=900,
    )


def test_methods_study_tabulates_every_seed_of_every_method(tmp_path):
    proc = compare(tmp_path, "--tasks", "cartpole", "--seeds", "0", "1", "--methods", "PRO-RL", "PPO DR", "references")
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads((tmp_path / "methods.json").read_text())
    rows = {r["row"]: r for r in report["rows"]}
    assert set(rows) == {"PRO-RL", "PPO DR", "LQR (nominal)", "LQR (oracle)"}
    for name in ("PRO-RL", "PPO DR"):
        runs = sorted(tmp_path.glob(f"runs/cartpole/{name.replace(' ', '_')}/seed*/metrics.json"))
        assert len(runs) == 2
        success = [json.loads(p.read_text())["static_8/success_rate"] for p in runs]
        assert rows[name]["static_{n}/success_rate"]["mean"] == statistics.fmean(success)
        worst = [json.loads(p.read_text())["grid/worst_success"] for p in runs]  # the grid protocol's
        assert rows[name]["grid/worst_success"]["mean"] == statistics.fmean(worst)
    assert rows["PRO-RL"]["transitions/training"]["mean"] == 300
    assert rows["PPO DR"]["transitions/training"]["mean"] == 800
    table = (tmp_path / "methods.md").read_text()
    assert all(f"| {name} | " in table for name in rows)
    assert "| grid success, worst point | grid success, average |" in table
    assert (tmp_path / "methods_cartpole.png").stat().st_size > 0
    # a second call collects the finished runs instead of rerunning them
    stamp = runs[0].stat().st_mtime_ns
    proc = compare(tmp_path, "--tasks", "cartpole", "--seeds", "0", "1", "--methods", "PRO-RL", "PPO DR", "references")
    assert proc.returncode == 0 and runs[0].stat().st_mtime_ns == stamp


def test_ablations_study_shares_the_default_run_and_plots(tmp_path):
    proc = compare(tmp_path, "--study", "ablations", "--tasks", "pendulum", "--seeds", "0",
                   "--groups", "window", "reward")
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = json.loads((tmp_path / "ablations.json").read_text())["rows"]
    window = [r["row"] for r in rows if r["group"] == "window"]
    assert window == ["mlp (no history)", "osi, H = 4", "osi, H = 8 (default)", "osi, H = 16", "osi, H = 32"]
    ABLATIONS = runpy.run_path(str(RECIPES / "compare.py"))["ABLATIONS"]  # noqa: N806

    groups = ("window", "reward")
    default_rows = {(g, row) for g, row, task, overrides in ABLATIONS
                    if task == "pendulum" and not overrides and g in groups}
    # the default row is the methods study's run of Pendulum's default policy class, UP-OSI
    assert runpy.run_path(str(RECIPES / "compare.py"))["default_policy"]("pendulum") == "osi"
    defaults = [r for r in rows if (r["group"], r["row"]) in default_rows]
    assert len(defaults) == len({g for g, _ in default_rows}) > 1
    assert len({json.dumps(r["static_{n}/success_rate"]) for r in defaults}) == 1  # one shared run
    directories = {p.name for p in tmp_path.glob("runs/pendulum/*")}
    assert "PRO-RL__osi_" in directories and len(directories) == len(rows) - len(defaults) + 1
    assert "kind: osi" in (tmp_path / "runs/pendulum/PRO-RL__osi_/seed0/config.yaml").read_text()
    config = (tmp_path / "runs/pendulum/reward__task_reward_on_the_surrogate/seed0/config.yaml").read_text()
    assert "weight: 0.0" in config and "shaping: 1.0" in config
    assert (tmp_path / "ablations.png").stat().st_size > 0
    config = (tmp_path / "runs/pendulum/window__osi__H___4/seed0/config.yaml").read_text()
    assert "kind: osi" in config and "window: 4" in config
    config = (tmp_path / "runs/pendulum/window__mlp__no_history_/seed0/config.yaml").read_text()
    assert "kind: mlp" in config


def test_methods_study_trains_every_method_with_each_policy_class(tmp_path):
    proc = compare(tmp_path, "--tasks", "pendulum", "--seeds", "0", "--methods", "PRO-RL", "PPO DR",
                   "--policies", "mlp", "history")
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = {r["row"] for r in json.loads((tmp_path / "methods.json").read_text())["rows"]}
    assert rows == {"PRO-RL", "PRO-RL (history)", "PPO DR", "PPO DR (history)"}
    for row, kind in (("PRO-RL", "mlp"), ("PPO_DR__history_", "history")):
        assert f"kind: {kind}" in (tmp_path / f"runs/pendulum/{row}/seed0/config.yaml").read_text()


def test_unknown_method_and_group_are_refused():
    proc = subprocess.run([sys.executable, str(RECIPES / "compare.py"), "--methods", "SAC"],
                          capture_output=True, text=True)
    assert proc.returncode != 0 and "unknown methods" in proc.stderr
    proc = subprocess.run([sys.executable, str(RECIPES / "compare.py"), "--study", "ablations", "--groups", "lr"],
                          capture_output=True, text=True)
    assert proc.returncode != 0 and "unknown ablation groups ['lr']" in proc.stderr


def test_the_drift_columns_show_the_drift_curve_of_each_run():
    compare_module = runpy.run_path(str(RECIPES / "compare.py"))
    Row, markdown, value = compare_module["Row"], compare_module["markdown"], compare_module["_value"]
    columns = compare_module["COLUMN_SETS"]["drift"]

    def metrics(success_at_0_2: float, early: float) -> dict:
        out = {"certificate/episodes": 1000, "static_1000/success_rate": 0.97}
        for std in (0.05, 0.1, 0.2, 0.4):
            out[f"drift_std_{std:g}/success_rate"] = success_at_0_2 if std == 0.2 else 0.5
            out[f"drift_std_{std:g}/return_p5"] = -300.0
        for step, success in ((50, early), (150, 0.25)):
            out[f"abrupt_at_{step}/episodes"] = 200
            out[f"abrupt_at_{step}/success_rate"] = success
        return out

    runs = [{"metrics": metrics(0.9, 0.8)}, {"metrics": metrics(0.7, 0.6)}]
    assert value(runs[0]["metrics"], "abrupt_at_{early}/success_rate") == 0.8
    assert value(runs[0]["metrics"], "abrupt_at_{late}/success_rate") == 0.25
    assert math.isnan(value({}, "abrupt_at_{early}/success_rate"))  # a run without the curve
    table = markdown([Row("PRO-RL", "pendulum", "", runs)], "drift", columns)
    header = next(line for line in table.splitlines() if line.startswith("| method"))
    cells = next(line for line in table.splitlines() if line.startswith("| PRO-RL")).split(" | ")
    names = header.split(" | ")
    assert cells[names.index("success, drift 0.2σ")] == f"0.800 ± {statistics.stdev([0.9, 0.7]):.3f}"
    assert cells[names.index("success, abrupt early")] == f"0.700 ± {statistics.stdev([0.8, 0.6]):.3f}"
    assert cells[names.index("return p5, drift 0.4σ")] == "-300.0 ± 0.0"
