"""How accurate is the learned dynamics model? One-step held-out error and trajectory drift.

For each task: draw N Latin-hypercube transitions, fit :class:`~torchrl_prorl.DynamicsModel`
with the paper's training settings and with tuned ones, and report the held-out normalised
RMSE of every state coordinate (RMSE / std of the true change; the target is <= 0.05). Then
run a fixed controller (CartPole: a linear state-feedback push; Pendulum: a saturated PD
torque) for ``--steps`` steps from p0 under sampled φ on the exact physics, and run the
surrogate from the same start with the same φ and control noise, both replaying the exact
run's controls (open loop) and under the same controller (closed loop): the mean absolute
state error at a few steps measures how the surrogate drifts. Errors average over the
trajectories whose exact run has not failed yet.

Prints one JSON line; ``--out`` also saves it.

    python benchmarks/surrogate_accuracy.py --out surrogate_accuracy.json
"""
from __future__ import annotations

import argparse
import logging

import torch

from torchrl_prorl._checks import count_arg, out_path_arg
from torchrl_prorl._io import json_line
from torchrl_prorl.data import LatinHypercubeSource
from torchrl_prorl.models import DynamicsModel
from torchrl_prorl.tasks import Task, make_task

TARGET = 0.05
SETTINGS = {
    "paper": {},  # fit's defaults: batch 32, 50 epochs, lr 1e-3, weight decay 1e-4, Huber
    "tuned": {
        "batch_size": 512,
        "epochs": 600,
        "lr": 3e-3,
        "schedule": "cosine",
        "weight_decay": 0.0,
    },
}
# Raw inputs and no clamp: the paper's input layout, to measure what log_params/clamp buy.
RAW = {"log_params": False, "clamp": False}
REPORT_STEPS = (1, 10, 50, 200)


def controller(task: Task, state: torch.Tensor) -> torch.Tensor:
    """A fixed stabilising controller: a linear state-feedback push, or a saturated PD torque."""
    if task.name == "cartpole":
        gains = torch.tensor([1.0, 1.5, 20.0, 3.0], dtype=state.dtype)
        return torch.nn.functional.one_hot((state @ gains > 0).long(), 2)
    theta, theta_dot = state.unbind(-1)
    torque = -(10.0 * theta + 2.0 * theta_dot)
    return torque.clamp(-task.max_torque, task.max_torque).unsqueeze(-1)


@torch.no_grad()
def trajectory_error(model: DynamicsModel, n: int, steps: int, seed: int) -> dict[str, dict]:
    """Mean and median |surrogate - exact| per state coordinate at :data:`REPORT_STEPS`, two ways.

    ``open_loop`` replays the exact run's controls through the surrogate (the same control
    sequence; an unstable plant amplifies any one-step error); ``closed_loop`` runs the same
    controller on the surrogate's own state with the same control noise.
    """
    task = model.task
    phi = task.default_uncertainty()
    generator = torch.Generator().manual_seed(seed)
    params = phi.sample((n,), generator=generator).select(*task.physics_parameters)
    exact = task.initial_state((n,), generator=generator)
    runs = {"open_loop": exact, "closed_loop": exact}
    alive = torch.ones(n, dtype=torch.bool)
    out = {k: {} for k in runs}
    for t in range(1, steps + 1):
        noise = phi.sample((n,), generator=generator)[task.control_noise].unsqueeze(-1)
        control = task.control(controller(task, exact), noise)
        closed = task.control(controller(task, runs["closed_loop"]), noise)
        runs["open_loop"] = model(runs["open_loop"], control, params)
        runs["closed_loop"] = model(runs["closed_loop"], closed, params)
        exact = task.step(exact, control, params)
        alive &= ~task.terminated(exact)[:, 0]
        if t not in REPORT_STEPS:
            continue
        for kind, state in runs.items():
            error = model.delta(exact, state)[alive].abs()
            out[kind][str(t)] = {"alive": int(alive.sum())}
            for stat, value in (("mean", error.mean(0)), ("median", error.median(0).values)):
                if alive.any():
                    out[kind][str(t)][stat] = dict(zip(task.state_names, value.tolist()))
    return out


def run_task(name: str, args: argparse.Namespace) -> dict:
    task = make_task(name)
    buffer = LatinHypercubeSource(task, seed=args.seed).make_buffer(args.n)
    runs = dict(SETTINGS)
    if args.ablation:
        runs["tuned_raw"] = {**SETTINGS["tuned"], **RAW}
    result = {}
    for label, settings in runs.items():
        settings = dict(settings)
        features = {k: settings.pop(k) for k in RAW if k in settings}
        torch.manual_seed(args.seed)
        model = DynamicsModel(task, **features)
        report = model.fit(buffer, seed=args.seed, progress=args.progress, **settings)
        worst = max(report.nrmse.values())
        result[label] = {
            "settings": {**settings, **features},
            "nrmse": report.nrmse,
            "max_nrmse": worst,
            "meets_target": worst <= TARGET,
            "train_seconds": report.seconds,
            "steps": report.steps,
            "trajectory_error": trajectory_error(
                model, args.trajectories, args.steps, args.seed + 1
            ),
        }
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=["cartpole", "pendulum"])
    parser.add_argument("--n", type=count_arg(4), default=20_000, help="LHS transitions")
    parser.add_argument("--trajectories", type=count_arg(), default=100)
    parser.add_argument("--steps", type=count_arg(), default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=count_arg(), default=1)
    parser.add_argument(
        "--ablation", action="store_true", help="also fit with raw inputs and no clamp"
    )
    parser.add_argument("--progress", action="store_true")
    parser.add_argument("--out", type=out_path_arg, default=None)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    logging.getLogger("torchrl").setLevel(logging.WARNING)  # it logs to stdout: keep one line
    record = {
        "benchmark": "surrogate_accuracy",
        "n": args.n,
        "seed": args.seed,
        "threads": args.threads,
        "target_nrmse": TARGET,
        "tasks": {name: run_task(name, args) for name in args.tasks},
    }
    print(json_line(record, args.out))  # null, never NaN or Infinity


if __name__ == "__main__":
    main()
