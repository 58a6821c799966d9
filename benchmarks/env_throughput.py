"""Env-steps per second of the batched exact simulator next to gymnasium's own envs.

The torch side is :class:`~torchrl_prorl.envs.ProbabilisticEnv` driven through the EnvBase API,
``env.step_and_maybe_reset(td)`` with a fixed random action tensor, so done envs are reset as they
would be in a collector. The gymnasium side is the single env (``gym.make``, reset on
termination or truncation), ``SyncVectorEnv`` and, for CartPole, the numpy ``CartPoleVectorEnv``
(``vectorization_mode="vector_entry_point"``); vector envs reset themselves. Every rate is
measured in the same run: a warm-up, then as many steps as fit in ``--duration`` seconds.

Prints one JSON line (and writes it to ``--out`` when given) with the rates and the ratios of the
targets: torch@16384 / CartPoleVectorEnv@16384 (target >= 1) and torch@16384 / SyncVectorEnv@64
(target >= 20).

Usage::

    python benchmarks/env_throughput.py [--duration 1.0] [--threads N] [--out result.json]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import torch
import torchrl
from tqdm import tqdm

from torchrl_prorl._checks import count_arg, out_path_arg, real_arg
from torchrl_prorl._io import json_line, machine_record
from torchrl_prorl.envs import ProbabilisticEnv
from torchrl_prorl.tasks import TASKS

TORCH_BATCHES = (1, 64, 1024, 16384)
SYNC_BATCHES = (64, 1024)
NUMPY_BATCHES = (64, 1024, 16384)  # CartPoleVectorEnv; Pendulum has no vector entry point
TARGETS = {"torch@16384 / CartPoleVectorEnv@16384": 1.0, "torch@16384 / SyncVectorEnv@64": 20.0}
TORCH_API = "ProbabilisticEnv.step_and_maybe_reset(td), fixed random action tensor, auto-reset"


Stepper = tuple[Callable[[], object], Callable[[], None]]  # (advance all envs once, close)


def steps_per_second(
    step: Callable[[], object], batch: int, duration: float, warmup: float
) -> float:
    """Env-steps per second of ``step``, which advances ``batch`` envs by one step."""
    for seconds in (warmup, duration):
        calls, start = 0, time.perf_counter()
        while True:
            step()
            calls += 1
            elapsed = time.perf_counter() - start
            if elapsed >= seconds:
                break
    return calls * batch / elapsed


def torch_env(task: str, batch: int, seed: int) -> Stepper:
    env = ProbabilisticEnv(TASKS[task](), batch_size=(batch,), seed=seed)
    action = env.action_spec.rand()
    td = env.reset()

    def step() -> None:
        nonlocal td
        td["action"] = action
        _, td = env.step_and_maybe_reset(td)

    # no env.close(): it would reset torch's thread count
    return step, lambda: None


def gym_single(gym_id: str, seed: int) -> Stepper:
    env = gym.make(gym_id)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    action = env.action_space.sample()

    def step() -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    return step, env.close


def gym_vector(gym_id: str, n: int, mode: str, seed: int) -> Stepper:
    env = gym.make_vec(gym_id, num_envs=n, vectorization_mode=mode)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    action = env.action_space.sample()
    return lambda: env.step(action), env.close


def cases():
    """(task, implementation, number of envs) of every rate measured."""
    for task in TASKS:
        yield from ((task, "torch", b) for b in TORCH_BATCHES)
        yield task, "gym_single", 1
        yield from ((task, "SyncVectorEnv", n) for n in SYNC_BATCHES)
        if task == "cartpole":
            yield from ((task, "CartPoleVectorEnv", n) for n in NUMPY_BATCHES)


def make_stepper(task: str, kind: str, n: int, seed: int) -> Stepper:
    gym_id = TASKS[task].gym_id
    if kind == "torch":
        return torch_env(task, n, seed)
    if kind == "gym_single":
        return gym_single(gym_id, seed)
    mode = {"SyncVectorEnv": "sync", "CartPoleVectorEnv": "vector_entry_point"}[kind]
    return gym_vector(gym_id, n, mode, seed)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=real_arg(open_low=True), default=1.0, help="seconds timed per rate")
    parser.add_argument("--warmup", type=real_arg(), default=0.2, help="seconds run before timing")
    parser.add_argument("--threads", type=count_arg(), default=None, help="torch intra-op threads")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=out_path_arg, default=None, help="also write the JSON to this path")
    args = parser.parse_args(argv)
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)

    rates: dict = {}
    for task, kind, n in tqdm(list(cases()), desc="env throughput", leave=False, disable=None):
        step, close = make_stepper(task, kind, n, args.seed)
        rate = steps_per_second(step, n, args.duration, args.warmup)
        close()
        rates.setdefault(task, {}).setdefault(kind, {})[str(n)] = round(rate)

    ratios = {}
    for task, r in rates.items():
        torch_16384 = r["torch"]["16384"]
        ratios[task] = {"torch@16384 / SyncVectorEnv@64": torch_16384 / r["SyncVectorEnv"]["64"]}
        if "CartPoleVectorEnv" in r:
            ratios[task]["torch@16384 / CartPoleVectorEnv@16384"] = (
                torch_16384 / r["CartPoleVectorEnv"]["16384"]
            )
    result = {
        "benchmark": "env_throughput",
        "unit": "env-steps/s",
        "torch_api": TORCH_API,
        "duration_s": args.duration,
        "warmup_s": args.warmup,
        **machine_record(torch, torchrl, gym, np),
        "rates": rates,
        "ratios": {t: {k: round(v, 3) for k, v in r.items()} for t, r in ratios.items()},
        "targets": {
            t: {k: {"target": TARGETS[k], "met": v >= TARGETS[k]} for k, v in r.items()}
            for t, r in ratios.items()
        },
    }
    print(json_line(result, args.out))  # null, never NaN or Infinity, for what was not measured
    return result


if __name__ == "__main__":
    main()
