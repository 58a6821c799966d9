"""How long the gymnasium check of a validation takes: ``run_gym_episodes`` next to the old path.

The recipes' final validation runs ``validate(..., gym_episodes=100)``, whose gymnasium check is
:func:`~torchrl_prorl.evaluation.run_gym_episodes`: ``--episodes`` episodes of a classical
controller (Pendulum: the energy-pumping swing-up; CartPole: the LQR) on gymnasium's own env
under φ drawn from Φ. Two ways, in the same run:

- ``run_gym_episodes``: what the installed package does (one env per episode, stepped as a
  batch by :func:`~torchrl_prorl.envs.gym_bridge.step_batch`, one batched policy call per step);
- ``sequential``: the path it replaced, one episode after another through TorchRL's
  ``GymWrapper`` (:func:`~torchrl_prorl.envs.gym_bridge.make_gym_env` and ``env.rollout`` from a
  reset that sets the episode's φ and initial state), each step a policy call on one
  observation.

Each is run ``--repeats`` times after a warm-up; the fastest is reported, with the time per
simulated step and the success rate (the two differ only by noise). Run it against another
checkout (``PYTHONPATH=<checkout> python benchmarks/gym_validation.py``) to time that code's
``run_gym_episodes``. Prints one JSON line (and writes it to ``--out`` when given); the target
is <= 3 s for 100 Pendulum episodes.

Usage::

    python benchmarks/gym_validation.py [--task pendulum] [--episodes 100] [--threads 1]
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import gymnasium as gym
import torch
import torchrl
from torchrl.envs.utils import ExplorationType, set_exploration_type

import torchrl_prorl
from torchrl_prorl._checks import count_arg, out_path_arg
from torchrl_prorl._io import json_line, machine_record
from torchrl_prorl.controllers import lqr_policy, swing_up_policy
from torchrl_prorl.envs import ProbabilisticEnv, make_gym_env
from torchrl_prorl.evaluation import run_gym_episodes, success
from torchrl_prorl.tasks import TASKS

TARGET_S = 3.0  # 100 Pendulum episodes


def sequential(policy, task, episodes: int, seed: int) -> int:
    """The pre-vectorized gymnasium check; returns the steps simulated."""
    draws = ProbabilisticEnv(task, batch_size=(episodes,), seed=seed).reset()
    env = make_gym_env(task, seed=seed)
    steps = 0
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for i in range(episodes):
            phi = {n: float(draws["params", n][i]) for n in task.physics_parameters}
            td = env.reset(options={"params": phi, "state": draws["state"][i].tolist()})
            rollout = env.rollout(
                task.horizon, policy, auto_reset=False, tensordict=td, break_when_any_done=True
            )
            steps += rollout.shape[0]
    return steps


def timed(run: Callable[[], int], repeats: int) -> tuple[float, int]:
    """The fastest of ``repeats`` runs after a warm-up, in seconds, and the steps of a run."""
    run()
    best, steps = float("inf"), 0
    for _ in range(repeats):
        start = time.perf_counter()
        steps = run()
        best = min(best, time.perf_counter() - start)
    return best, steps


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="pendulum", choices=sorted(TASKS))
    parser.add_argument("--episodes", type=count_arg(), default=100)
    parser.add_argument("--repeats", type=count_arg(), default=3)
    parser.add_argument("--threads", type=count_arg(), default=1, help="torch intra-op threads")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--skip-sequential", action="store_true", help="time only the package")
    parser.add_argument("--out", type=out_path_arg, default=None, help="also write the JSON to this path")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    task = TASKS[args.task]()
    policy = swing_up_policy(task) if args.task == "pendulum" else lqr_policy(task)

    results, outcome = {}, {}

    def vector() -> int:
        result = run_gym_episodes(policy, task, episodes=args.episodes, seed=args.seed)
        outcome["success_rate"] = success(result, task).double().mean().item()
        return result.transitions

    cases = {"run_gym_episodes": vector}
    if not args.skip_sequential:
        cases["sequential"] = lambda: sequential(policy, task, args.episodes, args.seed)
    for name, run in cases.items():
        seconds, steps = timed(run, args.repeats)
        results[name] = {
            "seconds": round(seconds, 3),
            "ms_per_step": round(1e3 * seconds / steps, 4),
            "steps": steps,
        }
    results["run_gym_episodes"]["success_rate"] = outcome["success_rate"]
    result = {
        "benchmark": "gym_validation",
        "task": args.task,
        "episodes": args.episodes,
        "package": os.path.dirname(torchrl_prorl.__file__),
        "results": results,
        "load_average_1min": round(os.getloadavg()[0], 2),
        **machine_record(torch, torchrl, gym),
    }
    if args.task == "pendulum" and args.episodes == 100:
        seconds = results["run_gym_episodes"]["seconds"]
        result["target"] = {"seconds": TARGET_S, "met": seconds <= TARGET_S}
    if "sequential" in results:
        result["speedup"] = round(
            results["sequential"]["seconds"] / results["run_gym_episodes"]["seconds"], 2
        )
    print(json_line(result, args.out))  # null, never NaN or Infinity, for what was not measured
    return result


if __name__ == "__main__":
    main()
