"""How much does the env plumbing cost on top of the surrogate's arithmetic, at scale?

For each (B, K) of ``--configs`` (:data:`CONFIGS` by default), the PRO-RL training env
``TransformedEnv(SurrogateEnv(model, batch_size=(B,), num_realizations=K),
ReliabilityTransform(task.threshold, next_state=R))`` (R of ``--next-state``) is stepped
through the EnvBase API with a fixed random action tensor, two ways: ``env.step(td)`` +
``step_mdp`` (the step alone) and ``env.step_and_maybe_reset(td)`` (what a collector calls: the
envs that terminate are reset).
Next to it, in the same run, the same arithmetic is timed on plain tensors of the same shapes:

- ``mlp``: the model's network on the rows the env feeds it, B own next states and B·K
  realizations (in the model's chunks of 64k rows), already normalised;
- ``kde``: :func:`~torchrl_prorl.transforms.kde.kde_mode` on ``[B, K, obs_dim]`` with the
  transform's chunk size (the next state, Eq. 8), timed only under ``--next-state mode`` (the
  transform's default, the paper's); the recipes' ``env`` takes the episode's own next state
  and computes none;
- ``reliability``: the empirical reliability of ``[B, K]`` rewards (Eq. 9).

``raw`` is the sum of those timed; the plumbing cost is env time / raw time per step (the target
is <= 1.5 where B·K >= 65k). Everything else the env does (drawing Φ and the noises, features,
control, reward, termination, observation, TensorDicts, specs, the transform's checks and
gathers) is in the difference. The MLP's achieved GFLOP/s (2·in·out per Linear per row) is set
against a large float32 matmul timed in the same run. Each rate is timed for ``--duration``
seconds after a warm-up, in ``--rounds`` interleaved rounds, and the best round is kept (the
machine may be shared). The model is a ``DynamicsModel`` fitted for one epoch on a small LHS
buffer: its accuracy does not change its speed.

The default configs are, in order: one env with one realization (the step's fixed cost,
which no batch shares out: ``B / ms_per_step`` bounds the frames/s of B envs); the recipes'
operating points, CartPole's B = 128, K = 64 and Pendulum's B = 512, K = 16 (measure them
with ``--next-state env``, the recipes' rule); and three large ones, where the plumbing target
applies.

Prints one JSON line (and writes it to ``--out`` when given).

Usage::

    python benchmarks/surrogate_throughput.py [--task cartpole|pendulum|all] [--threads 1]
        [--configs BxK ...] [--next-state mode|env|...] [--duration 1.0] [--rounds 2]
        [--out result.json]
    python benchmarks/surrogate_throughput.py --task cartpole --threads 2 --next-state env \
        --configs 1x1 128x64
"""
from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import tensordict
import torch
import torchrl
from env_throughput import steps_per_second
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import step_mdp

from torchrl_prorl import DynamicsModel, LatinHypercubeSource, ReliabilityTransform, SurrogateEnv
from torchrl_prorl._checks import count_arg, out_path_arg, real_arg
from torchrl_prorl._io import json_line, machine_record
from torchrl_prorl.models.dynamics import _CHUNK
from torchrl_prorl.tasks import TASKS, Task
from torchrl_prorl.transforms.kde import kde_mode
from torchrl_prorl.transforms.reliability import NEXT_STATE_RULES, reliability

CONFIGS = ((1, 1), (128, 64), (512, 16), (64, 256), (64, 1024), (16, 4096))  # (B, K)
TARGET = 1.5  # env time / raw time
TARGET_MIN_REALIZATIONS = 65536  # B·K from which the target applies
MATMUL_SIZE = 2048
TRAIN_TRANSITIONS = 2000


def config(text: str) -> tuple[int, int]:
    """``"BxK"`` as ``(B, K)``, both ints >= 1 (``--configs``)."""
    try:
        B, K = (int(part) for part in text.lower().split("x"))
    except ValueError:
        B = K = 0
    if B < 1 or K < 1:
        raise argparse.ArgumentTypeError(f"a config is BxK with ints B, K >= 1 (as 128x64), got {text!r}")
    return B, K


def train_model(task: Task, seed: int) -> DynamicsModel:
    buffer = LatinHypercubeSource(task, seed=seed).make_buffer(TRAIN_TRANSITIONS)
    model = DynamicsModel(task)
    model.fit(buffer, epochs=1, seed=seed, num_threads=None, progress=False)
    return model.eval()


def mlp_flops_per_row(model: DynamicsModel) -> int:
    linears = [m for m in model.modules() if isinstance(m, torch.nn.Linear)]
    return sum(2 * m.in_features * m.out_features for m in linears)


def env_steppers(
    model: DynamicsModel, B: int, K: int, next_state: str, seed: int
) -> dict[str, Callable[[], None]]:
    """The two EnvBase ways of stepping the transformed surrogate env once."""
    base = SurrogateEnv(model, batch_size=(B,), num_realizations=K, seed=seed)
    transform = ReliabilityTransform(model.task.threshold, next_state=next_state, seed=seed)
    env = TransformedEnv(base, transform)
    action = env.action_spec.rand()
    tds = {"step": env.reset(), "step_and_maybe_reset": env.reset()}

    def step() -> None:
        tds["step"]["action"] = action
        tds["step"] = step_mdp(env.step(tds["step"]))

    def step_and_maybe_reset() -> None:
        tds["step_and_maybe_reset"]["action"] = action
        _, tds["step_and_maybe_reset"] = env.step_and_maybe_reset(tds["step_and_maybe_reset"])

    # no env.close(): it would reset torch's thread count
    return {"step": step, "step_and_maybe_reset": step_and_maybe_reset}


def raw_work(
    model: DynamicsModel, B: int, K: int, chunk_size: int, next_state: str, seed: int
) -> dict[str, Callable[[], None]]:
    """The env step's arithmetic on plain tensors of the same shapes (the KDE only where the
    next-state rule computes one)."""
    task = model.task
    g = torch.Generator().manual_seed(seed)
    n_in = len(model.input_names)
    rows = [torch.randn(B, n_in, generator=g), torch.randn(B * K, n_in, generator=g)]
    points = torch.randn(B, K, task.observation_dim, generator=g)
    rewards = torch.randn(B, K, generator=g) + task.threshold

    @torch.no_grad()
    def mlp() -> None:
        for x in rows:
            for chunk in x.split(_CHUNK):
                model.net(chunk)

    work = {"mlp": mlp, "reliability": lambda: reliability(rewards, task.threshold)}
    if next_state == "mode":
        work["kde"] = lambda: kde_mode(points, chunk_size=chunk_size)
    return work


def matmul_gflops(duration: float, warmup: float) -> float:
    a, b = torch.randn(MATMUL_SIZE, MATMUL_SIZE), torch.randn(MATMUL_SIZE, MATMUL_SIZE)
    out = torch.empty_like(a)
    calls = steps_per_second(lambda: torch.mm(a, b, out=out), 1, duration, warmup)
    return calls * 2 * MATMUL_SIZE**3 / 1e9


def best_seconds(
    work: dict[str, Callable[[], None]], duration: float, warmup: float, rounds: int
) -> dict[str, float]:
    """Seconds per call of every callable: the best of ``rounds`` interleaved timings."""
    best = {name: float("inf") for name in work}
    for _ in range(rounds):
        for name, fn in work.items():
            best[name] = min(best[name], 1.0 / steps_per_second(fn, 1, duration, warmup))
    return best


def benchmark_task(task: Task, matmul: float, args: argparse.Namespace) -> dict:
    model = train_model(task, args.seed)
    flops = mlp_flops_per_row(model)
    chunk_size = ReliabilityTransform(task.threshold).chunk_size
    results = {}
    for B, K in args.configs:
        raw_parts = raw_work(model, B, K, chunk_size, args.next_state, args.seed)
        work = {**env_steppers(model, B, K, args.next_state, args.seed), **raw_parts}
        s = best_seconds(work, args.duration, args.warmup, args.rounds)
        raw = sum(s[name] for name in raw_parts)
        entry = {"B": B, "K": K, "realizations_per_step": B * K}
        for api in ("step", "step_and_maybe_reset"):
            entry[api] = {
                "env_steps_per_s": round(B / s[api]),
                "realization_predictions_per_s": round(B * K / s[api]),
                "ms_per_step": round(1e3 * s[api], 3),
                "plumbing_ratio": round(s[api] / raw, 3),
            }
        entry["raw_ms"] = {name: round(1e3 * s[name], 3) for name in raw_parts}
        entry["raw_ms"]["total"] = round(1e3 * raw, 3)
        entry["raw_env_steps_per_s"] = round(B / raw)
        mlp_gflops = flops * B * (K + 1) / s["mlp"] / 1e9
        entry["mlp_gflops"] = round(mlp_gflops, 2)
        entry["mlp_fraction_of_matmul"] = round(mlp_gflops / matmul, 3)
        if B * K >= TARGET_MIN_REALIZATIONS:
            entry["target_met"] = {
                api: entry[api]["plumbing_ratio"] <= TARGET
                for api in ("step", "step_and_maybe_reset")
            }
        results[f"B{B}_K{K}"] = entry
    return {"mlp_flops_per_row": flops, "mlp_inputs": len(model.input_names), "configs": results}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", choices=[*TASKS, "all"], default="cartpole")
    parser.add_argument("--threads", type=count_arg(), default=1, help="torch intra-op threads")
    parser.add_argument("--duration", type=real_arg(open_low=True), default=1.0, help="seconds per rate and round")
    parser.add_argument("--warmup", type=real_arg(), default=0.2, help="seconds run before each timing")
    parser.add_argument("--rounds", type=count_arg(), default=2, help="interleaved timings, best kept")
    parser.add_argument(
        "--configs", type=config, nargs="+", default=list(CONFIGS), metavar="BxK",
        help="envs B and realizations K of each measured step (default: %(default)s)",
    )
    parser.add_argument(
        "--next-state", choices=NEXT_STATE_RULES, default="mode",
        help="the transform's next-state rule (mode: the paper's and the default; the recipes: env)",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=out_path_arg, default=None, help="also write the JSON to this path")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    tasks = list(TASKS) if args.task == "all" else [args.task]
    start = time.perf_counter()
    matmul = matmul_gflops(args.duration, args.warmup)
    per_task = {name: benchmark_task(TASKS[name](), matmul, args) for name in tasks}
    result = {
        "benchmark": "surrogate_throughput",
        "env": "TransformedEnv(SurrogateEnv(model, batch_size=(B,), num_realizations=K), "
        f"ReliabilityTransform(task.threshold, next_state={args.next_state!r}))",
        "next_state": args.next_state,
        "plumbing_ratio": "env seconds per step / raw seconds per step (mlp + kde where timed "
        "+ reliability)",
        "target": {"plumbing_ratio_max": TARGET, "from_B_times_K": TARGET_MIN_REALIZATIONS},
        "tasks": per_task,
        "matmul_gflops": round(matmul, 1),
        "matmul_size": MATMUL_SIZE,
        "duration_s": args.duration,
        "warmup_s": args.warmup,
        "rounds": args.rounds,
        **machine_record(torch, torchrl, tensordict),
        "seconds": round(time.perf_counter() - start, 1),
    }
    print(json_line(result, args.out))  # null, never NaN or Infinity, for what was not measured
    return result


if __name__ == "__main__":
    main()
