"""Where a recipe run's time goes: one run, its stages, next to its figures.

Runs ``python recipes/<recipe>.py`` with the given Hydra overrides in a fresh output directory
(a subprocess, so imports and Hydra's start count), then reads the run's ``metrics.json`` and
``config.yaml`` and prints one JSON line: the whole wall time; ``startup`` (interpreter,
imports, Hydra: the wall time the run itself did not measure); the recipe's own stages
(``data``, ``fit``, ``collect``, ``update``, ``evaluation``, ``validation``, as the recipes
record them in ``time/<stage>_s``); collection in frames/s and the PPO update in
frame-epochs/s (frames × ``loss.ppo_epochs`` per second of update); the process's CPU time in
user and kernel mode, and its page faults (pages the kernel mapped for it: the libraries it
loads, and memory it took again after handing it back); and the run's figures (success
over the 1,000 static realizations, under drift and abrupt change, on gymnasium, surrogate
error). Stopped (Ctrl-C, SIGTERM or SIGHUP), it stops the recipe run too, so that no run goes
on alone, holding the CPU of the next timing.

Usage::

    python benchmarks/recipe_stages.py prorl task=pendulum [key=value ...] [--out result.json]
        [--run-dir DIR]
    python benchmarks/recipe_stages.py prorl seed=1
    python benchmarks/recipe_stages.py baseline task=pendulum method=dr
"""
from __future__ import annotations

import argparse
import json
import platform
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from torchrl_prorl._checks import out_path_arg
from torchrl_prorl._io import json_line

RECIPES = Path(__file__).resolve().parents[1] / "recipes"
STAGES = ("data", "fit", "collect", "update", "evaluation", "validation")
FIGURES = (
    "static_1000/success_rate", "drift_1000/success_rate", "abrupt_1000/success_rate",
    "gym_100/success_rate", "static_1000/return_p5", "certificate/reliability_lower",
)


def run(recipe: str, overrides: list[str], keep: Path | None = None) -> dict:
    """Runs the recipe once (in ``keep``, else a temporary directory); returns its figures."""
    script = RECIPES / f"{recipe}.py"
    if not script.is_file():
        raise SystemExit(f"no recipe {recipe!r}: {script} does not exist")
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = keep if keep is not None else Path(tmp) / "run"
        used = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(  # on any exception (Ctrl-C, SystemExit) it kills the run and waits
            [sys.executable, str(script), f"hydra.run.dir={run_dir}", *overrides],
            check=True, stdout=subprocess.DEVNULL,
        )
        wall = time.perf_counter() - start
        now = resource.getrusage(resource.RUSAGE_CHILDREN)
        metrics = json.loads((run_dir / "metrics.json").read_text())
        cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    seconds = {s: metrics.get(f"time/{s}_s", 0.0) for s in STAGES}
    out = {
        "recipe": recipe,
        "overrides": overrides,
        "wall_s": round(wall, 2),
        "startup_s": round(wall - metrics["time/total_s"], 2),
        **{f"{s}_s": round(v, 2) for s, v in seconds.items()},
        "cpu_user_s": round(now.ru_utime - used.ru_utime, 2),
        "cpu_system_s": round(now.ru_stime - used.ru_stime, 2),
        "page_faults": now.ru_minflt - used.ru_minflt,
    }
    frames = metrics.get("train/frames", 0.0)
    if seconds["collect"]:
        out["collect_frames_per_s"] = round(frames / seconds["collect"])
    if seconds["update"] and "loss" in cfg:
        out["update_frame_epochs_per_s"] = round(frames * cfg["loss"]["ppo_epochs"] / seconds["update"])
    out.update({k: metrics[k] for k in FIGURES if k in metrics})
    out.update({k: round(v, 4) for k, v in metrics.items() if k.startswith("surrogate/")})
    out["machine"] = {"cpu": platform.processor() or platform.machine(), "threads": cfg.get("threads")}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recipe", help="a recipe under recipes/, e.g. prorl (its task: task=<name>)")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, key=value")
    parser.add_argument("--out", type=out_path_arg, help="also write the JSON line to this file")
    parser.add_argument("--run-dir", type=Path, help="keep the run in this (new) directory")
    args = parser.parse_args()
    for stop in (signal.SIGTERM, signal.SIGHUP):  # an exception, as Ctrl-C: the run stops too
        signal.signal(stop, lambda signum, _: sys.exit(128 + signum))
    print(json_line(run(args.recipe, args.overrides, args.run_dir), args.out))


if __name__ == "__main__":
    main()
