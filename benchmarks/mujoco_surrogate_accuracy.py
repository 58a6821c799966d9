"""The MuJoCo pendulums' LHS box against the states a good policy visits, and the surrogate's
held-out error on each.

For ``--task`` (InvertedPendulum-v5 by default) it rolls out, on the exact simulator under φ
from Φ, two controllers built from the task's LQR (:mod:`torchrl_prorl.controllers`, the gain
of the model linearised at upright):

- ``balance``: the oracle LQR (the gain of each episode's own φ), a good policy: it holds every
  episode of InvertedPendulum's Φ for 1,000 steps;
- ``explore``: the nominal LQR with N(0, ``--explore-std``²) added to its action, which is
  what a PPO policy early in training does (it falls sooner or later);

and prints the envelope (0.1% and 99.9% quantiles) of the states each visits, next to the
task's LHS box. Then it fits the recipes' surrogate (``DynamicsModel``, hidden [32, 32], ELU,
cosine schedule) on data of ``--n`` real-simulator transitions and reports its error on a fresh
LHS sample of the box and on each controller's transitions: the RMSE of each coordinate's
predicted next state, over the std of that coordinate's one-step change in the same set
(``nrmse``), and the RMSE itself (``rmse``), so that data sources compare on the same states.

The data (``--source``) are LHS transitions of the box (``lhs``; ``--state-low``/``--state-high``
replace it), or ``visited`` (``VisitedStateSource``): ``--explore-steps`` steps of exploring
rollouts, by uniform random actions or the ``explore`` controller above (``--explore-policy``),
and LHS actions and φ at the states they visit, the rollouts' own transitions kept in the data
unless ``--no-keep-explore`` (then the LHS points are ``--n`` less the rollouts' steps).

Run: ``python benchmarks/mujoco_surrogate_accuracy.py [--task inverted_pendulum] [--n 20000]
[--source visited --explore-policy random]``
"""
from __future__ import annotations

import argparse
import time

import torch
from torchrl.data import LazyTensorStorage, ReplayBuffer

from torchrl_prorl._checks import count_arg, real_arg
from torchrl_prorl._io import json_line
from torchrl_prorl.controllers import dlqr, linearize, lqr_policy
from torchrl_prorl.data import LatinHypercubeSource, VisitedStateSource
from torchrl_prorl.models import DynamicsModel
from torchrl_prorl.tasks import make_task


def rollouts(task, gain, explore_std: float, episodes: int, seed: int) -> dict[str, torch.Tensor]:
    """The transitions of the LQR ``u = -gain·s`` (+ N(0, explore_std²)) until termination."""
    g = torch.Generator().manual_seed(seed)
    phi = task.default_uncertainty().sample((episodes,), generator=g, dtype=torch.float64)
    s = task.initial_state((episodes,), generator=g, dtype=torch.float64)
    alive = torch.ones(episodes, dtype=torch.bool)
    out = {"state": [], "control": [], "next": [], "phi": []}
    for _ in range(task.horizon):
        u = -(gain * s).sum(-1, keepdim=True)
        u = task.action_for(u + explore_std * torch.randn(u.shape, generator=g, dtype=u.dtype))
        nxt = task.step(s, u, phi)
        for k, v in (("state", s), ("control", u), ("next", nxt), ("phi", phi)):
            out[k].append(v[alive])
        alive &= ~task.terminated(nxt)[:, 0]
        s = nxt
        if not alive.any():
            break
    result = {k: torch.cat(v) for k, v in out.items()}
    result["survived"] = alive.double().mean()
    return result


def errors(model, state, control, phi, nxt, names) -> dict[str, dict[str, float]]:
    with torch.no_grad():
        pred = model(state.float(), control.float(), phi.float()).double()
    rmse = (pred - nxt).pow(2).mean(0).sqrt()
    std = (nxt - state).std(0)
    return {"nrmse": dict(zip(names, (rmse / std).tolist())), "rmse": dict(zip(names, rmse.tolist()))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--task", default="inverted_pendulum", choices=("inverted_pendulum", "inverted_double_pendulum")
    )
    parser.add_argument("--n", type=count_arg(10), default=20000,
                        help="real-simulator transitions of the data the surrogate fits")
    parser.add_argument("--source", choices=("lhs", "visited"), default="lhs")
    parser.add_argument("--explore-policy", choices=("random", "lqr"), default="random",
                        help="visited: uniform random actions, or the nominal LQR + N(0, --explore-std²)")
    parser.add_argument("--explore-steps", type=count_arg(), default=2000, help="visited: the rollouts' steps")
    parser.add_argument("--keep-explore", action=argparse.BooleanOptionalAction, default=True)
    parser.add_argument("--epochs", type=count_arg(), default=200)
    parser.add_argument("--episodes", type=count_arg(), default=256, help="episodes of each controller")
    parser.add_argument("--explore-std", type=real_arg(), default=1.0)
    parser.add_argument("--state-low", type=float, nargs="*", help="the LHS box (default: the task's)")
    parser.add_argument("--state-high", type=float, nargs="*")
    parser.add_argument("--threads", type=count_arg(), default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    task = make_task(args.task, nthread=args.threads)
    if args.state_low or args.state_high:
        low, high = tuple(args.state_low or ()), tuple(args.state_high or ())
        if len(low) != task.state_dim or len(high) != task.state_dim or not all(a < b for a, b in zip(low, high)):
            parser.error(f"--state-low and --state-high must be {task.state_dim} values each with low < high "
                         f"({task.state_names}), got {low} and {high}")
        task.state_low, task.state_high = low, high
    names = task.state_names
    nominal = task.default_uncertainty().nominal((1,), dtype=torch.float64)
    Q = torch.diag(torch.tensor(task.lqr_state_costs, dtype=torch.float64))
    R = torch.eye(task.control_dim, dtype=torch.float64)
    nominal_gain = dlqr(*linearize(task, nominal.select(*task.physics_parameters)), Q, R)[0, 0]
    report: dict = {"task": task.name, "box": {"low": list(task.state_low), "high": list(task.state_high)}}

    t0 = time.perf_counter()
    sets = {}
    g = torch.Generator().manual_seed(1)
    phi = task.default_uncertainty().sample((args.episodes,), generator=g, dtype=torch.float64)
    oracle_gain = dlqr(*linearize(task, phi.select(*task.physics_parameters)), Q, R)[:, 0]
    sets["balance"] = rollouts(task, oracle_gain, 0.0, args.episodes, seed=1)
    sets["explore"] = rollouts(task, nominal_gain, args.explore_std, args.episodes, seed=2)
    for name, data in sets.items():
        s = data["state"]
        report[f"{name}_states"] = {
            "transitions": s.shape[0], "survived": float(data["survived"]),
            "q0.1": dict(zip(names, s.quantile(0.001, 0).tolist())),
            "q99.9": dict(zip(names, s.quantile(0.999, 0).tolist())),
        }
    t_roll = time.perf_counter() - t0

    t0 = time.perf_counter()
    if args.source == "lhs":
        source, size = LatinHypercubeSource(task, seed=0), args.n
    else:
        lqr = args.explore_policy == "lqr"
        source = VisitedStateSource(task, seed=0, explore_policy=lqr_policy(task) if lqr else None,
                                    explore_std=args.explore_std if lqr else 0.0,
                                    explore_steps=args.explore_steps, keep_explore=args.keep_explore)
        size = args.n if args.keep_explore else args.n - source.explore_rows
        if size < 10:
            parser.error(f"--n ({args.n}) must exceed the rollouts' {source.explore_rows} steps by 10")
    buffer = ReplayBuffer(storage=LazyTensorStorage(size))
    buffer.extend(source.sample(size))
    t_data = time.perf_counter() - t0
    report["data"] = {"source": source.kind, "transitions": size,
                      "real_transitions": source.real_transitions(size), **source.settings()}
    model = DynamicsModel(task, hidden=(32, 32), activation="elu")
    fit = model.fit(buffer, epochs=args.epochs, batch_size=512, lr=3e-3, weight_decay=0.0,
                    schedule="cosine", seed=0, progress=False)
    report["fit_holdout_nrmse"] = fit.nrmse
    test = LatinHypercubeSource(task, seed=1).sample(5000)
    with torch.no_grad():
        pred = model(test["state"], test["control"], test["params"]).double()
    nxt, s0 = test["next", "state"].double(), test["state"].double()
    rmse = (pred - nxt).pow(2).mean(0).sqrt()
    report["box_test"] = {"nrmse": dict(zip(names, (rmse / (nxt - s0).std(0)).tolist())),
                          "rmse": dict(zip(names, rmse.tolist()))}
    for name, data in sets.items():
        idx = torch.randperm(data["state"].shape[0], generator=g)[:20000]
        report[f"{name}_test"] = errors(model, data["state"][idx], data["control"][idx],
                                        data["phi"][idx], data["next"][idx], names)
    report["seconds"] = {"rollouts": t_roll, "data": t_data, "fit": fit.seconds,
                         "fit_per_data": fit.seconds / max(t_data, 1e-9)}
    print(json_line(report))  # null, never NaN or Infinity


if __name__ == "__main__":
    main()
