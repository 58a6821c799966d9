"""A PRO-RL run's policy under the grid protocol on its own surrogate and on the exact simulator.

Where the policy fails on the exact simulator, this tells whether the surrogate it was trained
on saw the failure coming (both fail: the policy is not robust there, even in its own model) or
hid it (the surrogate succeeds: it misled PPO), and, where the surrogate's return is far above
the exact one at every point, that PPO exploited the surrogate. It reads the run directory's
``config.yaml``, ``policy.pt`` and ``surrogate.pt`` and runs the run's own validation grid
(``prorl_recipes.run.validation_grid``: its size, episodes and draws) twice, on the exact
simulator, whose figures are then the run's own, and on the surrogate. It prints each point's
success and mean return on both, then the summaries.

Run: ``python benchmarks/surrogate_grid.py <run dir> [--grid-points 100] [--grid-episodes 30]
[--threads 1] [--out result.json]``
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch
from omegaconf import OmegaConf
from prorl_recipes.run import validation_grid

from torchrl_prorl import DynamicsModel, load_policy, make_task
from torchrl_prorl._checks import count_arg, out_path_arg
from torchrl_prorl._io import json_line, machine_record


def run_dir_arg(text: str) -> Path:
    """An ``argparse`` type: a run directory holding what the benchmark reads."""
    path = Path(text)
    missing = [n for n in ("config.yaml", "policy.pt", "surrogate.pt") if not (path / n).is_file()]
    if missing:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a finished PRO-RL run directory: it has no {', '.join(missing)}"
        )
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=run_dir_arg, help="the PRO-RL run directory")
    parser.add_argument("--grid-points", type=count_arg(1), default=None,
                        help="the grid's most points (default: the run's evaluation.grid_points)")
    parser.add_argument("--grid-episodes", type=count_arg(1), default=None,
                        help="episodes a point (default: the run's evaluation.grid_episodes)")
    parser.add_argument("--threads", type=count_arg(1), default=1)
    parser.add_argument("--out", type=out_path_arg, default=None)
    args = parser.parse_args(argv)
    cfg = OmegaConf.load(args.run / "config.yaml")
    task = make_task(cfg.task)
    policy = load_policy(args.run / "policy.pt", task=task.name)
    model = DynamicsModel.load(args.run / "surrogate.pt", task)
    for key in ("grid_points", "grid_episodes"):
        if getattr(args, key) is not None:
            cfg.evaluation[key] = getattr(args, key)
    torch.set_num_threads(args.threads)
    scores, seconds = {}, {}
    for name, on in (("exact", None), ("surrogate", model)):
        start = time.perf_counter()
        scores[name] = validation_grid(policy, task, cfg, model=on)
        seconds[name] = time.perf_counter() - start
    exact, surrogate = scores["exact"], scores["surrogate"]
    points = []
    print(f"{'point':60s} {'success exact / surrogate':>26s} {'return exact / surrogate':>26s}")
    for flat in range(exact.returns.numel()):
        point = exact.point(flat)
        row = {
            **point,
            "success_exact": float(exact.success.flatten()[flat]),
            "success_surrogate": float(surrogate.success.flatten()[flat]),
            "return_exact": float(exact.returns.flatten()[flat]),
            "return_surrogate": float(surrogate.returns.flatten()[flat]),
        }
        points.append(row)
        where = ", ".join(f"{k} {v:.3g}" for k, v in point.items())
        print(f"{where:60s} {row['success_exact']:12.3f} / {row['success_surrogate']:<11.3f}"
              f" {row['return_exact']:12.1f} / {row['return_surrogate']:<11.1f}")
    summaries = {name: s.summary() for name, s in scores.items()}
    for name, summary in summaries.items():
        print(name, ", ".join(f"{k} {v:.4g}" for k, v in summary.items() if isinstance(v, float)))
    result = {"benchmark": "surrogate_grid", "run": str(args.run), "task": task.name,
              "values": exact.returns.shape[0], "episodes": exact.episodes,
              "threads": args.threads,
              "summary": summaries, "seconds": seconds, "points": points}
    print(json_line({**result, "machine": machine_record(torch)}, args.out))


if __name__ == "__main__":
    main()
