"""Exact MuJoCo physics at scale: the task env's step against raw ``Batch.step``, a gymnasium
``SyncVectorEnv`` of the same env, and ``mujoco.rollout`` with one model per row.

All four run in one process, one after the other, on the same rows (default 4,096), with
``--threads`` MuJoCo threads (both cores by default; gymnasium's vector env is single-threaded
by construction). Each figure is the median over ``--repeats`` timings of ``--steps`` env steps.

- ``batch``: ``mujoco.batch.Batch.step(nstep=frame_skip)`` on bound state, φ fixed, nothing
  else: the floor.
- ``task_env``: ``ProbabilisticEnv(task, batch_size=(rows,))`` stepping with random actions and
  resetting finished rows (``step_and_maybe_reset``), a φ per row from Φ: everything the
  package does per step (φ writes, ``mj_setConst`` on changed rows, tensors, observation,
  reward, termination, divergence checks).
- ``task_env_K``: the same with ``num_realizations=K`` (rows × (1 + K) simulations a step).
- ``sync_vector``: ``gymnasium.vector.SyncVectorEnv`` of ``rows`` copies of the gymnasium env.
- ``rollout``: ``mujoco.rollout.rollout`` over ``rows`` model copies with φ written into each
  (a Python loop and ``mj_setConst`` per model), then one step.

Run: ``python benchmarks/mujoco_throughput.py [--task inverted_pendulum] [--rows 4096]``; it
prints a JSON object and saves it to ``--out``.
"""
from __future__ import annotations

import argparse
import copy
import statistics
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import torch
from mujoco import rollout
from mujoco.batch import Batch

from torchrl_prorl._checks import count_arg, out_path_arg
from torchrl_prorl._io import json_line
from torchrl_prorl.envs import ProbabilisticEnv
from torchrl_prorl.tasks import make_task


def _median_time(fn, steps: int, repeats: int) -> float:
    fn()  # warm up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            fn()
        times.append((time.perf_counter() - start) / steps)
    return statistics.median(times)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="inverted_pendulum")
    parser.add_argument("--rows", type=count_arg(), default=4096)
    parser.add_argument("--threads", type=count_arg(), default=2)
    parser.add_argument("--steps", type=count_arg(), default=20)
    parser.add_argument("--repeats", type=count_arg(), default=3)
    parser.add_argument("--realizations", type=count_arg(), default=4)
    parser.add_argument("--out", type=out_path_arg, default=Path("benchmarks/mujoco_throughput.json"))
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    n = args.rows
    task = make_task(args.task, nthread=args.threads, max_rows=max(n, 4096))
    model = task.model
    rng = np.random.default_rng(0)
    seconds = {}

    b = Batch(model, n, nthread=args.threads, persistent=False)
    b.bind("qpos")[:] = rng.uniform(-0.01, 0.01, (n, model.nq))
    b.bind("ctrl")[:] = rng.uniform(-1, 1, (n, model.nu))
    seconds["batch"] = _median_time(lambda: b.step(nstep=task.frame_skip), args.steps, args.repeats)

    def env_step(env):
        td = env.reset()

        def step():
            nonlocal td
            td["action"] = env.action_spec.rand()
            td = env.step_and_maybe_reset(td)[1]

        return step

    env = ProbabilisticEnv(task, batch_size=(n,), seed=0)
    seconds["task_env"] = _median_time(env_step(env), args.steps, args.repeats)
    env_k = ProbabilisticEnv(task, batch_size=(n,), num_realizations=args.realizations, seed=0)
    seconds["task_env_K"] = _median_time(env_step(env_k), max(args.steps // 4, 1), args.repeats)

    vec = gym.vector.SyncVectorEnv([lambda: gym.make(task.gym_id)] * n)
    vec.reset(seed=0)
    seconds["sync_vector"] = _median_time(
        lambda: vec.step(vec.action_space.sample()), max(args.steps // 4, 1), args.repeats
    )
    vec.close()

    models = [copy.copy(model) for _ in range(n)]
    datas = [mujoco.MjData(model) for _ in range(args.threads)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros((n, mujoco.mj_stateSize(model, spec)))
    control = rng.uniform(-1, 1, (n, task.frame_skip, model.nu))
    phi = task.default_uncertainty().sample((n,), generator=torch.Generator().manual_seed(0),
                                            dtype=torch.float64)
    first = task.model_parameters[0]
    body = model.body(first.targets[0]).id
    values = phi[first.name].numpy()

    def rollout_step():
        for m, v in zip(models, values):  # a φ per row: write it and its derived constants
            m.body_mass[body] = v
            mujoco.mj_setConst(m, datas[0])
        rollout.rollout(models, datas, state0, control, nstep=task.frame_skip)

    seconds["rollout"] = _median_time(rollout_step, max(args.steps // 4, 1), args.repeats)

    result = {
        "task": args.task, "rows": n, "threads": args.threads, "realizations": args.realizations,
        "seconds_per_step": seconds,
        "env_steps_per_second": {k: n / v for k, v in seconds.items()},
        "task_env_over_batch": seconds["task_env"] / seconds["batch"],
        "task_env_over_sync_vector": seconds["task_env"] / seconds["sync_vector"],
        "task_env_K_over_batch_rows": seconds["task_env_K"]
        / (seconds["batch"] * (1 + args.realizations)),
        "rollout_over_batch": seconds["rollout"] / seconds["batch"],
    }
    print(json_line(result, args.out))  # null, never NaN or Infinity
    return result


if __name__ == "__main__":
    main()
