"""Seed sweeps through Hydra's multirun and its launchers (the ``[launchers]`` extra), and the
comparison driver on top of them: one run directory per seed, a study that continues."""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

RECIPES = Path(__file__).resolve().parents[1] / "recipes"
ENV = {**os.environ, "PYTHONWARNINGS": "ignore"}


def _plugin(name: str):
    try:
        found = importlib.util.find_spec(f"hydra_plugins.hydra_{name}_launcher") is not None
    except ModuleNotFoundError:  # no Hydra plugin at all: not even the hydra_plugins package
        found = False
    return pytest.mark.skipif(not found, reason=f'needs hydra-{name}-launcher: pip install -e ".[launchers]"')


@pytest.mark.parametrize(
    "launcher",
    [
        pytest.param("joblib", marks=_plugin("joblib")),
        pytest.param("submitit_local", marks=_plugin("submitit")),
    ],
)
def test_multirun_writes_one_run_directory_per_seed(tmp_path, tiny_prorl, launcher):
    proc = subprocess.run(
        [sys.executable, str(RECIPES / "prorl.py"), "-m", "task=cartpole", "seed=0,1", f"hydra/launcher={launcher}",
         f"hydra.sweep.dir={tmp_path}", *tiny_prorl],
        capture_output=True, text=True, env=ENV, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    runs = sorted(p.parent for p in tmp_path.glob("*/metrics.json"))
    assert [OmegaConf.load(r / "config.yaml").seed for r in runs] == [0, 1]
    for run in runs:
        assert (run / "policy.pt").is_file()
        assert json.loads((run / "metrics.json").read_text())["transitions/lhs"] == 400


def _compare(root: Path, tiny: list[str], *args: str) -> subprocess.CompletedProcess:
    overrides = [a for o in tiny for a in ("--override", o)]
    return subprocess.run(
        [sys.executable, str(RECIPES / "compare.py"), "--root", str(root), "--threads", "1", "--tasks", "cartpole",
         "--methods", "PRO-RL", "--seeds", "0", "1", *args, *overrides],
        capture_output=True, text=True, env=ENV, timeout=600,
    )


@pytest.mark.slow  # three compare calls (~1 min); test_compare covers collecting finished runs
@_plugin("joblib")
def test_an_interrupted_study_continues_with_the_missing_seeds_only(tmp_path, tiny_prorl):
    launcher = ("--launcher", "joblib", "--override", "hydra.launcher.n_jobs=2")
    assert _compare(tmp_path, tiny_prorl, *launcher).returncode == 0
    seed0, seed1 = (tmp_path / "runs/cartpole/PRO-RL" / f"seed{s}" / "metrics.json" for s in (0, 1))
    stamp = seed0.stat().st_mtime_ns
    seed1.unlink()  # the study stopped before seed 1 finished
    proc = _compare(tmp_path, tiny_prorl, "--collect")
    assert proc.returncode != 0 and "PRO-RL seed 1: no metrics.json" in proc.stderr  # nothing launched
    assert not seed1.exists()
    proc = _compare(tmp_path, tiny_prorl, *launcher)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert seed1.is_file() and seed0.stat().st_mtime_ns == stamp  # only the missing seed ran again
    rows = json.loads((tmp_path / "methods.json").read_text())["rows"]
    assert [(r["row"], r["seeds"]) for r in rows] == [("PRO-RL", 2)]
