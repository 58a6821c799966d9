"""Where a Pendulum policy fails: its success over Φ broken down by the pendulum's size.

Runs each policy (a ``policy.pt`` of any kind, or the swing-up + LQR references) over
``--episodes`` static realizations of Φ on the exact simulator, as the recipes' final
validation does, and prints one JSON line per policy: the success rate overall, by pole length
``l`` and for heavy pendulums (moment of inertia factor ``m·l² > 1.5``, about a quarter of Φ)
against the rest, and for the heavy ones how they fail: the median number of steps before the
pole first enters the target set (``|θ| < 0.1`` rad) and before it stays there to the end
(success needs the latter by step 100). ``--true-phi`` also runs every UP-OSI policy (``kind="osi"``)
with its estimate replaced by the episode's true log φ: what the policy would do if it
identified the physics perfectly.

Usage::

    python benchmarks/pendulum_failures.py outputs/pendulum/<run>/policy.pt [...] [--true-phi]
        [--references] [--episodes 1000] [--seed 7] [--threads 1]
"""

from __future__ import annotations

import argparse
import platform

import torch
from tensordict.nn import TensorDictModule, TensorDictSequential

from torchrl_prorl import keys, load_policy
from torchrl_prorl._checks import count_arg
from torchrl_prorl._io import json_text
from torchrl_prorl.controllers import swing_up_policy
from torchrl_prorl.evaluation import run_episodes, success, time_to_stabilise
from torchrl_prorl.policy import ESTIMATE_KEY, log_params, phi_estimator
from torchrl_prorl.tasks import Pendulum

LENGTH_BINS = ((0.0, 0.3), (0.3, 0.7), (0.7, 1.1), (1.1, 1.5), (1.5, float("inf")))
HEAVY = 1.5  # m·l², in kg·m²


def with_true_phi(policy: TensorDictSequential) -> TensorDictSequential:
    """The UP-OSI ``policy`` with its estimator replaced by the episode's true log φ."""
    estimator = phi_estimator(policy)
    if estimator is None:
        raise ValueError("--true-phi needs an 'osi' policy, which estimates φ")
    names = estimator.parameter_names
    # what the estimator is trained to output (PPO's regression target)
    truth = TensorDictModule(log_params, in_keys=[(keys.PARAMS, n) for n in names], out_keys=[ESTIMATE_KEY])
    return TensorDictSequential(*(truth if m is estimator else m for m in policy.module))


def breakdown(policy, task: Pendulum, episodes: int, seed: int) -> dict[str, float]:
    run = run_episodes(policy, task, episodes=episodes, seed=seed)
    ok = success(run, task).float()
    m, length = run.params["m"].reshape(-1), run.params["l"].reshape(-1)
    out = {"success": ok.mean().item()}
    for low, high in LENGTH_BINS:
        chosen = (length >= low) & (length < high)
        out[f"success_l[{low},{high})"] = ok[chosen].mean().item() if chosen.any() else float("nan")
        out[f"episodes_l[{low},{high})"] = int(chosen.sum())
    heavy = m * length**2 > HEAVY
    out["success_heavy"], out["success_light"] = ok[heavy].mean().item(), ok[~heavy].mean().item()
    out["episodes_heavy"] = int(heavy.sum())
    inside = task.in_target(run.states)[heavy]
    # both counted as time_to_stabilise's settle step: the steps taken before (T when never)
    first = torch.where(inside.any(-1), inside.float().argmax(-1), inside.shape[-1])
    settle = time_to_stabilise(run, task)[1][heavy]
    out["heavy_median_first_in_step"] = first.float().median().item()
    out["heavy_median_settle_step"] = settle.float().median().item()
    return out


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="*", help="policy.pt files of Pendulum runs")
    parser.add_argument("--true-phi", action="store_true", help="also run each osi policy on the true φ")
    parser.add_argument("--references", action="store_true", help="also the swing-up + LQR, nominal and oracle")
    parser.add_argument("--episodes", type=count_arg(), default=1000)
    parser.add_argument("--seed", type=int, default=7, help="the seed of the realizations and noises")
    parser.add_argument("--threads", type=count_arg(), default=1)
    args = parser.parse_args(argv)
    if not args.policies and not args.references:
        parser.error("give policy files, --references, or both")
    torch.set_num_threads(args.threads)
    task = Pendulum()
    runs = []
    for path in args.policies:  # every file checked before any runs
        policy = load_policy(path)
        saved_task = torch.load(path, weights_only=True)["task"]
        if saved_task != task.name:
            parser.error(f"{path} holds a {saved_task} policy; this benchmark runs Pendulum policies")
        runs.append((path, policy))
        if args.true_phi:
            runs.append((f"{path} (true φ)", with_true_phi(policy)))
    if args.references:
        runs += [("swing-up + LQR (nominal)", swing_up_policy(task)),
                 ("swing-up + LQR (oracle)", swing_up_policy(task, oracle=True))]
    lines = []
    for name, policy in runs:
        line = {"policy": name, "episodes": args.episodes, "seed": args.seed,
                **{k: round(v, 4) if isinstance(v, float) else v
                   for k, v in breakdown(policy, task, args.episodes, args.seed).items()},
                "machine": {"cpu": platform.machine(), "threads": args.threads}}
        print(json_text(line), flush=True)
        lines.append(line)
    return lines


if __name__ == "__main__":
    main()
