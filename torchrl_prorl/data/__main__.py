"""Generates a transition dataset, saves it, loads it back and prints a summary.

Example::

    python -m torchrl_prorl.data --task cartpole --n 20000 --out data/cartpole_lhs --seed 0
"""
from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import torch
from tensordict import TensorDictBase

from torchrl_prorl.data import SOURCES, load_dataset, read_metadata, save_dataset
from torchrl_prorl.tasks import TASKS, make_task


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m torchrl_prorl.data",
        description="Generate a one-step transition dataset of a task's exact physics under Φ.",
    )
    parser.add_argument("--task", choices=sorted(TASKS), required=True)
    parser.add_argument("--source", choices=sorted(SOURCES), default="lhs",
                        help="Latin hypercube (default), random-policy rollouts, or LHS actions "
                             "and φ at the states random rollouts visit")
    parser.add_argument("--n", type=int, default=20000, help="number of transitions")
    parser.add_argument("--out", type=Path, default=None,
                        help="dataset directory (default: ./data/<task>_<source>)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--dtype", choices=("float32", "float64"), default="float32")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing dataset")
    args = parser.parse_args(argv)
    if args.n < 1:
        parser.error(f"--n must be >= 1, got {args.n}")
    if args.out is None:
        args.out = Path("data") / f"{args.task}_{args.source}"
    if args.out.exists() and not args.overwrite:
        parser.error(f"{args.out} already exists; pass --overwrite to replace it")
    return args


def _column_table(td: TensorDictBase, task) -> list[str]:
    rows = []

    def add(group: str, names: Sequence[str], values: torch.Tensor) -> None:
        values = values.double()
        for name, col in zip(names, values.unbind(-1)):
            rows.append(f"  {group:<10} {name:<12} {col.min():>11.4f} {col.mean():>11.4f} "
                        f"{col.max():>11.4f}")

    add("state", task.state_names, td["state"])
    add("control", ["u"] if task.control_dim == 1 else [f"u_{i}" for i in range(task.control_dim)],
        td["control"])
    add("params", task.physics_parameters,
        torch.stack([td["params", k] for k in task.physics_parameters], -1))
    add("next", task.state_names, td["next", "state"])
    add("next", ["reward"], td["next", "reward"])
    return [f"  {'group':<10} {'column':<12} {'min':>11} {'mean':>11} {'max':>11}", *rows]


def main(argv: Sequence[str] | None = None) -> int:
    args = _parse(argv)
    task = make_task(args.task)
    source = SOURCES[args.source](task, seed=args.seed, dtype=getattr(torch, args.dtype))
    start = time.perf_counter()
    td = source.sample(args.n, progress=True)
    generated = time.perf_counter() - start
    save_dataset(td, args.out, metadata=source.metadata(), overwrite=args.overwrite)
    loaded = load_dataset(args.out)
    if not (loaded == td).all():
        raise RuntimeError(f"the dataset loaded back from {args.out} differs from the one saved")
    total = time.perf_counter() - start
    meta = read_metadata(args.out)
    terminated = loaded["next", "terminated"].double().mean().item()
    lines = [
        f"dataset     {args.out}  ({meta['source']}, task {meta['task']}, seed {meta['seed']}, "
        f"{meta['dtype']}, format v{meta['format_version']})",
        f"N           {meta['n']} transitions = {source.real_transitions(args.n)} exact-simulator "
        "steps",
        f"dims        state {task.state_dim}, action {list(loaded['action'].shape[1:])} "
        f"{loaded['action'].dtype}, control 1, params {len(task.physics_parameters)}",
        *_column_table(loaded, task),
        f"terminated  {terminated:.4f} of next states",
        f"time        {generated:.2f} s to generate, {total:.2f} s with save and load",
    ]
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
