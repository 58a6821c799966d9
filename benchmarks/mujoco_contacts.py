"""The contact facts of a MuJoCo locomotion task: what its world friction acts on, what the warm
start the task's step leaves out changes, and the envelope of the states random actions reach.

For ``--task`` (a :class:`~torchrl_prorl.tasks.mujoco_locomotion.Locomotion` task; Hopper-v5
by default) it reports, as one JSON line:

- ``friction``: from ``--contacts`` states of random-action episodes of gymnasium's env in
  which a geom touches another, one step at each of 30 world frictions spread over Φ's
  interval, with the friction written to the floor alone (RRLS's Hopper and Walker2d) or to
  every geom (this package): the median over the states of the largest spread of the next
  qvel over the frictions, over the whole interval and over its part below 1.9 (where a foot's
  own friction hides the floor's);
- ``warm_start``: gymnasium's env stepped normally (the solver's warm start carried over, the
  root's x as it is) for ``--episodes`` episodes of 200 random-action steps, each under its own
  φ from Φ, falls included, against the task's step from gymnasium's state (warm start zero,
  x at 0) and against the same step with x as it is (the warm start alone): the largest,
  99.9% and median absolute difference of the next qpos and qvel;
- ``envelope``: the 0.1% and 99.9% quantiles, and the extremes, of every state coordinate that
  ``--envelope-episodes`` random-action episodes from p0, each under its own φ, visit before
  they end (termination or the horizon), next to the task's LHS box.

Run: ``python benchmarks/mujoco_contacts.py [--task hopper]``
"""
from __future__ import annotations

import argparse

import gymnasium as gym
import mujoco
import numpy as np
import torch

from torchrl_prorl._checks import count_arg
from torchrl_prorl._io import json_line
from torchrl_prorl.envs.gym_bridge import apply_physics
from torchrl_prorl.tasks import make_task
from torchrl_prorl.tasks.mujoco import BatchPhysics, ModelParameter
from torchrl_prorl.tasks.mujoco_locomotion import Locomotion


def contact_states(task, count: int, rng: np.random.Generator) -> list[tuple]:
    """(qpos, qvel, action) of gymnasium steps that start in contact."""
    env = gym.make(task.gym_id).unwrapped
    env.reset(seed=0)
    states = []
    while len(states) < count:
        action = rng.uniform(-1, 1, task.control_dim)
        if env.data.ncon > 0:
            states.append((env.data.qpos.copy(), env.data.qvel.copy(), action))
        _, _, terminated, _, _ = env.step(action)
        if terminated or rng.random() < 0.01:
            env.reset(seed=int(rng.integers(2**30)))
    return states


def friction_spread(task, states: list[tuple]) -> dict[str, dict[str, float]]:
    model, world = task.model, task.model_parameters[0]
    d = task.default_uncertainty()[world.name].distribution
    frictions = np.linspace(d.low, d.high, 30)
    k, n = len(frictions), len(states)
    qpos, qvel, action = (np.repeat(np.stack([s[i] for s in states]), k, 0) for i in range(3))
    report = {}
    for label, targets in (("floor_only", ("floor",)), ("every_geom", world.targets)):
        physics = BatchPhysics(model, [ModelParameter("mu", "geom_friction", targets)],
                               task.frame_skip, (), nthread=1)
        _, next_qvel, _, ok = physics.step(qpos, qvel, action, {"mu": np.tile(frictions, n)})
        v = next_qvel.reshape(n, k, -1)
        below = frictions < 1.9
        report[label] = {
            "all_rows_ok": bool(ok.all()),
            "median_spread": float(np.median((v.max(1) - v.min(1)).max(1))),
            "median_spread_below_1.9": float(np.median(
                (v[:, below].max(1) - v[:, below].min(1)).max(1))),
        }
    return report


def warm_start(task, episodes: int, rng: np.random.Generator) -> dict[str, dict[str, float]]:
    env, fresh = gym.make(task.gym_id).unwrapped, gym.make(task.gym_id).unwrapped
    phi = task.default_uncertainty().sample(
        (episodes,), generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    task_diff, warm_diff = [], []
    for e in range(episodes):
        params = {n: phi[n][e].item() for n in task.physics_parameters}
        apply_physics(env, task, params)
        apply_physics(fresh, task, params)
        env.reset(seed=e)
        info = None
        for _ in range(200):
            state, qpos, qvel = task.gym_state(env, info), env.data.qpos.copy(), env.data.qvel.copy()
            action = rng.uniform(-1, 1, task.control_dim)
            *_, info = env.step(action)
            reached = task.gym_state(env, info)[:-1]
            phi_row = {n: torch.tensor([v], dtype=torch.float64) for n, v in params.items()}
            ours = task.step(torch.as_tensor(state)[None], torch.as_tensor(action)[None], phi_row)
            task_diff.append(np.abs(ours[0, :-1].numpy() - reached).max())
            mujoco.mj_resetData(fresh.model, fresh.data)  # the warm start at zero, x kept
            fresh.set_state(qpos, qvel)
            fresh.step(action)
            warm_diff.append(np.abs(task.gym_state(fresh, info)[:-1] - reached).max())
    return {name: {"steps": len(d), "max": float(np.max(d)), "q99.9": float(np.quantile(d, 0.999)),
                   "median": float(np.median(d))}
            for name, d in (("task_step", task_diff), ("warm_start_alone", warm_diff))}


def envelope(task, episodes: int) -> dict:
    g = torch.Generator().manual_seed(1)
    phi = task.default_uncertainty().sample((episodes,), generator=g, dtype=torch.float64)
    state = task.initial_state((episodes,), generator=g, dtype=torch.float64)
    alive = torch.ones(episodes, dtype=torch.bool)
    visited = []
    for _ in range(task.horizon):
        visited.append(state[alive])
        action = torch.rand(episodes, task.control_dim, generator=g, dtype=torch.float64) * 2 - 1
        state = task.step(state, action, phi)
        alive &= ~task.terminated(state)[:, 0]
        if not alive.any():
            break
    s = torch.cat(visited)
    names = task.state_names
    return {
        "states": s.shape[0],
        "q0.1": dict(zip(names, s.quantile(0.001, 0).tolist())),
        "q99.9": dict(zip(names, s.quantile(0.999, 0).tolist())),
        "min": dict(zip(names, s.amin(0).tolist())),
        "max": dict(zip(names, s.amax(0).tolist())),
        "box_low": dict(zip(names, task.state_low)),
        "box_high": dict(zip(names, task.state_high)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="hopper", help="a MuJoCo locomotion task's name")
    parser.add_argument("--contacts", type=count_arg(), default=300, help="contact states")
    parser.add_argument("--episodes", type=count_arg(), default=50, help="warm-start episodes")
    parser.add_argument("--envelope-episodes", type=count_arg(), default=256)
    args = parser.parse_args()
    task = make_task(args.task, nthread=1)
    if not isinstance(task, Locomotion):
        parser.error(f"--task must be a MuJoCo locomotion task, got {args.task!r}")
    rng = np.random.default_rng(0)
    report = {
        "task": task.name,
        "friction": friction_spread(task, contact_states(task, args.contacts, rng)),
        "warm_start": warm_start(task, args.episodes, rng),
        "envelope": envelope(task, args.envelope_episodes),
    }
    print(json_line(report))  # null, never NaN or Infinity


if __name__ == "__main__":
    main()
