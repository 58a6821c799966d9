"""The surrogate's error on the states a good policy visits, next to its error on the LHS box,
for three data sources at the same real-transition budget, and how many steps its rollouts
follow the real simulator's.

For any registered ``--task`` and a ``--policy`` (a ``policy.pt``, memoryless, driven
deterministically):

1. **On-distribution test set**: ``--episodes`` episodes of the policy on the exact simulator
   from p0, each under its own φ drawn from Φ, with Φ's observation and control noise drawn
   every step, until they terminate or reach the task's horizon.
2. **Data and fit** as the PRO-RL recipe makes them (``make_dataset`` and ``make_surrogate`` of
   ``recipes/prorl_recipes/prorl.py`` on the recipe's config for the task, ``data.n=--n``; the
   surrogate's ``hidden`` and ``epochs`` are the task's recipe settings unless given), from each
   source: ``lhs`` (the paper's box), ``visited_policy`` (``data.source=visited`` exploring with
   the same policy plus N(0, ``--explore-std``²) on its action) and ``visited_random``
   (``data.source=visited`` with uniform random actions).
3. **One-step error** of each surrogate on the test set's transitions and on a fresh LHS sample
   of the box (``--box-points``): per state coordinate, the RMSE of the predicted next state over
   the std of that coordinate's one-step change in the same set (``nrmse``), and its median over
   the coordinates (a coordinate whose change has no spread in the set has none).
4. **Rollout error**: from one start state of each test episode (a step drawn uniformly among
   those that leave ``--cap`` steps of it, else its first), the surrogate is rolled under the
   episode's true φ and the same observation and control noise as the real episode, the policy
   acting on the surrogate's own states, side by side with the real continuation. A rollout
   stays within ``tol`` at a step while its normalised state error (the root mean square over
   the coordinates of the error over that coordinate's std among the test set's states, an
   angle's difference wrapped, over ``--coordinates``, a coordinate constant there left out)
   is at most ``tol`` and both rollouts agree on termination. A rollout's steps count until the
   first that is not within, capped at ``--cap`` or at the real episode's end (a real
   termination that the surrogate also predicts is an agreement to the end). Reported: the
   median, the mean, the fraction of starts that reached the cap (or the episode's end), and
   what ended the others (``ended_by``: the coordinate of the largest error at that step, or
   ``termination``).

Prints a table (one row a coordinate, then the medians and the rollout steps) and one JSON
line (null where a value could not be measured), also written to ``--out``.

Run: ``python benchmarks/surrogate_on_policy.py --task inverted_double_pendulum
--policy /path/to/policy.pt [--n 20000] [--threads 1] [--out result.json]``
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from prorl_recipes.config import TASKS as TASK_NAMES
from prorl_recipes.config import check_settings
from prorl_recipes.prorl import make_dataset, make_surrogate
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_prorl import keys, load_policy
from torchrl_prorl._checks import count_arg, out_path_arg, real_arg
from torchrl_prorl._io import json_line
from torchrl_prorl.data import LatinHypercubeSource, make_transitions
from torchrl_prorl.policy import policy_transforms
from torchrl_prorl.sampling import PhiSampler
from torchrl_prorl.tasks import angle_normalize, make_task

RECIPES = Path(__file__).resolve().parents[1] / "recipes"
F64 = torch.float64


def source_overrides(policy: Path, explore_std: float, explore_steps: int | None,
                     keep_explore: bool) -> dict[str, list[str]]:
    """The recipe's ``data.*`` settings of each data source compared."""
    visited = ["data.source=visited", f"data.keep_explore={keep_explore}"]
    visited += [f"data.explore_steps={explore_steps}"] * (explore_steps is not None)
    return {
        "lhs": ["data.source=lhs"],
        "visited_policy": [*visited, f"data.explore_policy={policy}", f"data.explore_std={explore_std}"],
        "visited_random": [*visited, "data.explore_policy=random"],
    }


def recipe_config(task: str, overrides: list[str]):
    with initialize_config_dir(str(RECIPES / "conf"), version_base="1.3"):
        cfg = compose("prorl", overrides=[f"task={task}", *overrides])
    check_settings(cfg)
    return cfg


def act(policy, task, state: torch.Tensor, obs_noise, control_noise) -> tuple[torch.Tensor, torch.Tensor]:
    """The policy's deterministic action on the noisy observation of ``state``, and the control
    it applies with ``control_noise``."""
    dtype = next(policy.parameters()).dtype
    td = TensorDict(observation=task.observe(state, obs_noise).to(dtype), batch_size=state.shape[:1])
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        action = policy(td)["action"]
    action = action.to(torch.int64) if task.discrete else action.to(state.dtype)
    return action, task.control(action, control_noise)


def policy_episodes(policy, task, episodes: int, seed: int) -> dict:
    """The policy's episodes on the exact simulator, time-major ``[T, E, ...]``, with the noise
    each step drew (so that a surrogate rollout can replay it) and each episode's length."""
    sampler = PhiSampler(task, seed=seed, dtype=F64)
    E = (episodes,)
    state, params = sampler.initial_state(E), sampler.draw_params(E)
    params = TensorDict({k: params[k] for k in task.physics_parameters}, batch_size=E)
    alive = torch.ones(episodes, dtype=torch.bool)
    length = torch.zeros(episodes, dtype=torch.int64)
    steps, obs_noise, control_noise = [], [], []
    for _ in range(task.horizon):
        o, c = sampler.draw_observation_noise(E), sampler.draw_control_noise(E)
        action, control = act(policy, task, state, o, c)
        steps.append(make_transitions(task, state, action, control, params))
        obs_noise.append(o)
        control_noise.append(c)
        length += alive
        alive &= ~steps[-1]["next", "terminated"][:, 0]
        if not alive.any():
            break
        state = steps[-1]["next", keys.STATE]
    return {"steps": torch.stack(steps), "obs_noise": None if o is None else torch.stack(obs_noise),
            "control_noise": torch.stack(control_noise), "length": length, "params": params}


def one_step_error(model, data: TensorDict, names) -> dict:
    """Each coordinate's RMSE and ``nrmse`` (``None`` where its one-step change has no spread
    in ``data``), and the median ``nrmse`` over the others."""
    with torch.no_grad():
        pred = model(data[keys.STATE], data[keys.CONTROL], data[keys.PARAMS]).to(F64)
    nxt, state = data["next", keys.STATE].to(F64), data[keys.STATE].to(F64)
    rmse, spread = (pred - nxt).pow(2).mean(0).sqrt(), (nxt - state).std(0)
    nrmse = [r / s if s > 0 else None for r, s in zip(rmse.tolist(), spread.tolist())]
    return {"nrmse": dict(zip(names, nrmse)), "rmse": dict(zip(names, rmse.tolist())),
            "median_nrmse": statistics.median(v for v in nrmse if v is not None)}


def state_error(task, a: torch.Tensor, b: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    """Each coordinate's ``(a - b) / scale`` (an angle's difference wrapped), 0 where
    ``scale`` is 0 (a coordinate left out), inf where ``a`` is not finite."""
    d = a - b
    if task.angle_dims:
        d[..., list(task.angle_dims)] = angle_normalize(d[..., list(task.angle_dims)])
    z = torch.where(scale > 0, d / torch.where(scale > 0, scale, 1.0), 0.0)
    return z.nan_to_num(float("inf"), float("inf"), float("inf"))


def rollout_steps(model, policy, task, run: dict, cap: int, tolerances, scale, seed: int) -> dict:
    """Steps each surrogate rollout stays within each tolerance of the real episode, and what
    ended each one first: the coordinate of the largest error, or ``"termination"``."""
    steps, length = run["steps"], run["length"]
    E = length.shape[0]
    rows = torch.arange(E)
    g = torch.Generator().manual_seed(seed)
    room = (length - cap).clamp_min(0)
    t0 = (torch.rand(E, generator=g, dtype=F64) * (room + 1)).long()
    horizon = torch.minimum(length - t0, torch.full_like(length, cap))  # the real steps compared
    state = steps[keys.STATE][t0, rows].to(F64)
    within = {tol: torch.full((E,), -1, dtype=torch.int64) for tol in tolerances}
    cause = {tol: torch.full((E,), -1, dtype=torch.int64) for tol in tolerances}
    used = int((scale > 0).sum())
    for k in range(cap):
        live = k < horizon
        if not live.any():
            break
        t = (t0 + k).clamp_max(steps.shape[0] - 1)
        o = None if run["obs_noise"] is None else run["obs_noise"][t, rows]
        _, control = act(policy, task, state, o, run["control_noise"][t, rows])
        with torch.no_grad():
            state = model(state, control, run["params"]).to(F64)
        real = steps["next", keys.STATE][t, rows].to(F64)
        agree = task.terminated(state)[:, 0] == steps["next", "terminated"][t, rows, 0]
        z = state_error(task, state, real, scale)
        err = (z.square().sum(-1) / used).sqrt()  # the RMS over the coordinates used
        worst = torch.where(agree, z.abs().argmax(-1), task.state_dim)
        for tol, w in within.items():
            off = (w < 0) & live & ~(agree & (err <= tol))
            w[off], cause[tol][off] = k, worst[off]
        state = torch.where(state.isfinite(), state, real)  # a diverged row is counted, not stepped
    out, labels = {}, [*task.state_names, "termination"]
    for tol, w in within.items():
        w = torch.where(w < 0, horizon, w)
        ended = cause[tol][cause[tol] >= 0].tolist()
        out[f"tol_{tol:g}"] = {
            "median_steps": float(w.double().median()), "mean_steps": w.double().mean().item(),
            "reached_end": (w == horizon).double().mean().item(),
            "ended_by": {labels[i]: ended.count(i) for i in sorted(set(ended))},
        }
    return out


def print_table(report: dict, names) -> None:
    sources = list(report["sources"])
    head = f"{'coordinate':<16}" + "".join(f"{s + ' ' + part:>24}" for s in sources for part in ("on", "box"))
    print("one-step nrmse (RMSE / std of the one-step change), on: the policy's states, box: LHS")
    print(head)
    for name in [*names, "median"]:
        cells = []
        for s in sources:
            for part in ("on_policy", "box"):
                e = report["sources"][s][part]
                cells.append(e["median_nrmse"] if name == "median" else e["nrmse"][name])
        print(f"{name:<16}" + "".join(f"{'-' if c is None else f'{c:.3g}':>24}" for c in cells))
    print(f"rollout steps within tol (median over {report['test_set']['episodes']} starts, cap {report['cap']})")
    for s in sources:
        cells = ", ".join(
            f"{tol}: {v['median_steps']:g} (mean {v['mean_steps']:.1f}, {v['reached_end']:.0%} to the "
            f"end; ended by {v['ended_by']})"
            for tol, v in report["sources"][s]["rollout"].items()
        )
        print(f"  {s:<16} {cells}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", required=True, choices=sorted(TASK_NAMES))
    parser.add_argument("--policy", type=Path, required=True, help="the good policy's policy.pt")
    parser.add_argument("--n", type=count_arg(10), default=20000, help="real transitions of each source's data")
    parser.add_argument("--epochs", type=count_arg(), help="the surrogate's epochs (default: the recipe's)")
    parser.add_argument("--hidden", type=count_arg(), nargs="+", help="its widths (default: the recipe's)")
    parser.add_argument("--explore-std", type=real_arg(), default=0.3,
                        help="visited_policy: N(0, std²) added to the policy's action")
    parser.add_argument("--explore-steps", type=count_arg(),
                        help="visited: the rollouts' steps (default: the recipe's)")
    parser.add_argument("--keep-explore", action=argparse.BooleanOptionalAction, default=True,
                        help="visited: the data hold the rollouts' steps (else n LHS points at their states, "
                             "which cost n + the rollouts' steps)")
    parser.add_argument("--episodes", type=count_arg(), default=64, help="episodes of the test set")
    parser.add_argument("--box-points", type=count_arg(), default=5000)
    parser.add_argument("--cap", type=count_arg(), default=200, help="the rollouts' most steps")
    parser.add_argument("--tolerances", type=real_arg(open_low=True), nargs="+", default=[0.1, 0.5],
                        help="in units of each coordinate's std over the test set's states")
    parser.add_argument("--coordinates", nargs="+",
                        help="the state coordinates the rollout error is measured on (default: all)")
    parser.add_argument("--seed", type=count_arg(0), default=0)
    parser.add_argument("--threads", type=count_arg(), default=1)
    parser.add_argument("--out", type=out_path_arg, help="also write the JSON line to this file")
    args = parser.parse_args(argv)
    if not args.policy.is_file():
        parser.error(f"--policy must be a policy.pt file, got {str(args.policy)!r}")
    torch.set_num_threads(args.threads)
    start = time.perf_counter()
    task = make_task(args.task, nthread=args.threads)
    policy = load_policy(args.policy, task=task.name)
    if policy_transforms(policy) is not None:
        parser.error("--policy must be memoryless (an 'mlp' policy): a rollout from mid-episode "
                     "would start its memory empty")
    fit = [f"seed={args.seed}", f"threads={args.threads}", f"data.n={args.n}"]
    if args.epochs is not None:
        fit.append(f"surrogate.epochs={args.epochs}")
    if args.hidden is not None:
        fit.append(f"surrogate.hidden=[{','.join(map(str, args.hidden))}]")
    configs = {s: recipe_config(args.task, fit + o)
               for s, o in source_overrides(args.policy.resolve(), args.explore_std, args.explore_steps,
                                       args.keep_explore).items()}
    names = task.state_names
    unknown = sorted(set(args.coordinates or ()) - set(names))
    if unknown:
        parser.error(f"--coordinates must name coordinates of {task.name}'s state {list(names)}, got {unknown}")

    run = policy_episodes(policy, task, args.episodes, seed=args.seed + 1)
    alive = torch.arange(run["steps"].shape[0])[:, None] < run["length"]
    test = run["steps"][alive]
    scale = test[keys.STATE].to(F64).std(0)
    measured = torch.tensor([args.coordinates is None or n in args.coordinates for n in names])
    box = LatinHypercubeSource(task, seed=args.seed + 2).sample(args.box_points)
    cfg = configs["lhs"]
    report = {
        "benchmark": "surrogate_on_policy", "task": task.name, "policy": str(args.policy), "n": args.n,
        "surrogate": {"hidden": list(cfg.surrogate.hidden), "epochs": cfg.surrogate.epochs},
        "explore_std": args.explore_std, "explore_steps": configs["visited_random"].data.explore_steps,
        "keep_explore": args.keep_explore, "cap": args.cap,
        "test_set": {"episodes": args.episodes, "transitions": test.shape[0],
                     "median_length": float(run["length"].double().median()),
                     "state_std": dict(zip(names, scale.tolist())),
                     "constant_coordinates": [n for n, v in zip(names, scale.tolist()) if v == 0]},
        "rollout_coordinates": [n for n, m, v in zip(names, measured.tolist(), scale.tolist()) if m and v > 0],
        "box_points": args.box_points, "sources": {},
    }
    for name, cfg in configs.items():
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            buffer, real = make_dataset(cfg, task, Path(tmp))
            t_data = time.perf_counter() - t0
            torch.manual_seed(cfg.seed)  # the network's initialisation, as a recipe run seeds it
            model, stats = make_surrogate(cfg, task, buffer, Path(tmp), torch.device("cpu"))
        t_fit = time.perf_counter() - t0 - t_data
        report["sources"][name] = {
            "real_transitions": real,
            "holdout_nrmse": {k.removeprefix("surrogate/nrmse_"): v for k, v in stats.items()},
            "on_policy": one_step_error(model, test, names),
            "box": one_step_error(model, box, names),
            "rollout": rollout_steps(model, policy, task, run, args.cap, args.tolerances,
                                     torch.where(measured, scale, 0.0), args.seed),
            "seconds": {"data": t_data, "fit": t_fit},
        }
    report["seconds"] = time.perf_counter() - start
    print_table(report, names)
    print(json_line(report, args.out))


if __name__ == "__main__":
    main()
