"""What does an ensemble surrogate (``surrogate.members``) cost against one network?

On one task, in one run: a :class:`~torchrl_prorl.DynamicsModel` of each ``--members`` count
(the first is the reference, 1 by default) is fitted on the same LHS buffer with the recipe's
settings (batch 512, cosine schedule) for ``--epochs`` epochs, and the PRO-RL training env on it
(``SurrogateEnv`` with ``--envs`` envs and ``--realizations`` K, under the task's reliability
transform) is stepped for ``--steps`` steps with a fixed action. Prints one JSON line: seconds
of each, and each as a ratio to the reference's (what a run's ``time/fit_s`` and
``time/collect_s`` grow by), plus the held-out error of each fit.

Usage::

    python benchmarks/ensemble_cost.py [--task inverted_double_pendulum] [--n 20000]
        [--members 1 5] [--epochs 20] [--envs 128] [--realizations 16] [--steps 200]
        [--rounds 3] [--threads 1] [--out result.json]
"""
from __future__ import annotations

import argparse
import statistics
import time

import torch
from torchrl.envs import TransformedEnv

from torchrl_prorl import DynamicsModel, LatinHypercubeSource, ReliabilityTransform, SurrogateEnv
from torchrl_prorl._checks import count_arg, out_path_arg
from torchrl_prorl._io import json_line, machine_record
from torchrl_prorl.tasks import make_task


def fit_seconds(task, buffer, members: int, epochs: int) -> tuple[DynamicsModel, float, float]:
    """A fitted model, the seconds its fit took and its median held-out nrmse."""
    torch.manual_seed(0)
    model = DynamicsModel(task, hidden=(64, 64), members=members)
    start = time.perf_counter()
    report = model.fit(buffer, epochs=epochs, batch_size=512, lr=3e-3, weight_decay=0.0,
                       schedule="cosine", progress=False)
    return model, time.perf_counter() - start, statistics.median(report.nrmse.values())


def step_seconds(model: DynamicsModel, envs: int, realizations: int, steps: int) -> float:
    """Seconds of ``steps`` steps of the training env on ``model``, after 10 of warm-up."""
    env = TransformedEnv(
        SurrogateEnv(model, batch_size=(envs,), num_realizations=realizations, seed=0),
        ReliabilityTransform(model.task.threshold, next_state="env"),
    )
    td = env.reset()
    td["action"] = torch.zeros(envs, *env.action_spec.shape[1:])
    for i in range(10 + steps):
        if i == 10:
            start = time.perf_counter()
        _, td = env.step_and_maybe_reset(td)
        td["action"] = torch.zeros(envs, *env.action_spec.shape[1:])
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="inverted_double_pendulum")
    parser.add_argument("--n", type=count_arg(4), default=20000)
    parser.add_argument("--members", type=count_arg(1), nargs="+", default=[1, 5])
    parser.add_argument("--epochs", type=count_arg(1), default=20)
    parser.add_argument("--envs", type=count_arg(1), default=128)
    parser.add_argument("--realizations", type=count_arg(1), default=16)
    parser.add_argument("--steps", type=count_arg(1), default=200)
    parser.add_argument("--rounds", type=count_arg(1), default=3)
    parser.add_argument("--threads", type=count_arg(1), default=1)
    parser.add_argument("--out", type=out_path_arg, default=None)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    task = make_task(args.task)
    buffer = LatinHypercubeSource(task, seed=0).make_buffer(args.n)
    rows, models = [], []
    for members in args.members:
        model, fit_s, nrmse = fit_seconds(task, buffer, members, args.epochs)
        rows.append({"members": members, "fit_s": fit_s, "median_nrmse": nrmse})
        models.append(model)
    for row in rows:
        row["step_s"] = float("inf")
    for _ in range(args.rounds):
        for row, model in zip(rows, models):
            seconds = step_seconds(model, args.envs, args.realizations, args.steps)
            row["step_s"] = min(row["step_s"], seconds)
    ref = rows[0]
    for row in rows:
        row["fit_ratio"] = row["fit_s"] / ref["fit_s"]
        row["step_ratio"] = row["step_s"] / ref["step_s"]
    names = ("task", "n", "epochs", "envs", "realizations", "steps", "rounds", "threads")
    result = {"benchmark": "ensemble_cost", **{k: getattr(args, k) for k in names}, "rows": rows}
    print(json_line({**result, "machine": machine_record(torch)}, args.out))


if __name__ == "__main__":
    main()
