"""What does an ensemble surrogate (``surrogate.members``) cost against one network?

On one task, in one run, with the PRO-RL recipe's own stages and the task's recipe settings
(``conf/prorl.yaml`` with ``task=<task>``): the recipe's data (``make_dataset``, ``--n``
transitions, drawn once), then for each ``--members`` count (the first is the reference, 1 by
default) the recipe's surrogate fitted on them (``make_surrogate``, ``--epochs`` epochs, or the
recipe's), and the recipe's training env on it (``make_train_env``: the surrogate, the
reliability reward and its shaping) stepped for ``--steps`` steps with a fixed action, in
``--rounds`` rounds that alternate between the models, the best round kept (the machine may be
shared). Prints one JSON line: seconds of each, each as a ratio to the reference's (what a run's
``time/fit_s`` and ``time/collect_s`` grow by), and the median held-out nrmse of each fit.

Usage::

    python benchmarks/ensemble_cost.py [--task inverted_double_pendulum] [--n 20000]
        [--members 1 5] [--epochs 20] [--steps 200] [--rounds 3] [--threads 1]
        [--override env.num_envs=64 ...] [--out result.json]
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import torch
from prorl_recipes.config import TASKS as TASK_NAMES
from prorl_recipes.prorl import make_dataset, make_surrogate, make_train_env
from surrogate_on_policy import recipe_config

from torchrl_prorl._checks import count_arg, out_path_arg
from torchrl_prorl._io import json_line, machine_record
from torchrl_prorl.tasks import make_task

CPU = torch.device("cpu")


def step_seconds(env, steps: int) -> float:
    """Seconds of ``steps`` steps of ``env`` (``step_and_maybe_reset``, as a collector steps
    it) with a zero action, after 10 of warm-up."""
    td = env.reset()
    action = env.action_spec.zero()
    for i in range(10 + steps):
        if i == 10:
            start = time.perf_counter()
        td["action"] = action
        _, td = env.step_and_maybe_reset(td)
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", choices=TASK_NAMES, default="inverted_double_pendulum")
    parser.add_argument("--n", type=count_arg(4), default=20000)
    parser.add_argument("--members", type=count_arg(1), nargs="+", default=[1, 5])
    parser.add_argument("--epochs", type=count_arg(1), default=20)
    parser.add_argument("--steps", type=count_arg(1), default=200)
    parser.add_argument("--rounds", type=count_arg(1), default=3)
    parser.add_argument("--threads", type=count_arg(1), default=1)
    parser.add_argument("--override", action="append", default=[], help="a recipe setting, key=value")
    parser.add_argument("--out", type=out_path_arg, default=None)
    args = parser.parse_args(argv)
    fit = [f"data.n={args.n}", f"surrogate.epochs={args.epochs}", *args.override]
    configs = [recipe_config(args.task, [*fit, f"surrogate.members={m}"]) for m in args.members]
    torch.set_num_threads(args.threads)
    task = make_task(args.task)
    rows, envs = [], []
    with tempfile.TemporaryDirectory() as tmp:
        buffer, _ = make_dataset(configs[0], task, Path(tmp))
        for members, cfg in zip(args.members, configs):
            torch.manual_seed(cfg.seed)  # the network's initialisation, as a recipe run seeds it
            start = time.perf_counter()
            model, stats = make_surrogate(cfg, task, buffer, Path(tmp), CPU)
            fit_s = time.perf_counter() - start
            rows.append({"members": members, "fit_s": fit_s, "median_nrmse": statistics.median(stats.values())})
            envs.append(make_train_env(cfg, task, model, CPU))
    for row in rows:
        row["step_s"] = float("inf")
    for _ in range(args.rounds):
        for row, env in zip(rows, envs):
            row["step_s"] = min(row["step_s"], step_seconds(env, args.steps))
    ref = rows[0]
    for row in rows:
        row["fit_ratio"] = row["fit_s"] / ref["fit_s"]
        row["step_ratio"] = row["step_s"] / ref["step_s"]
    cfg = configs[0]
    settings = {"envs": cfg.env.num_envs, "realizations": cfg.env.num_realizations}
    names = ("task", "n", "epochs", "steps", "rounds", "threads")
    result = {"benchmark": "ensemble_cost", **{k: getattr(args, k) for k in names}, **settings, "rows": rows}
    print(json_line({**result, "machine": machine_record(torch)}, args.out))


if __name__ == "__main__":
    main()
