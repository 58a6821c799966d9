"""The recipes' config schemas: dataclasses in Hydra's ConfigStore, each field with its rule.

OmegaConf checks every value's type and refuses a key the schema lacks when Hydra composes the
config, before the recipe starts; the YAML files beside the recipes only set values.
:func:`check_settings` then checks each field's range (the rule its schema field declares) and
the rules that tie settings together, before any data is drawn. This module imports neither
torch nor the library, so that a recipe refuses a bad setting within a couple of seconds.
"""
from __future__ import annotations

import functools
import importlib.util
import math
from dataclasses import dataclass, field, fields
from typing import Any, Callable, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

Rule = tuple[Callable[[Any], bool], str]  # (the test a value passes, what it allows, in words)

# The choices of the library's tables (torchrl_prorl's TASKS, SOURCES, ...), named here so that
# a bad setting fails before torch and torchrl are imported; tests/test_recipe_config.py holds
# each to its table.
TASKS = ("acrobot", "cartpole", "pendulum")
SOURCES = ("lhs", "random")
SURROGATE_ACTIVATIONS = ("elu", "tanh", "relu", "silu")
SCHEDULES = ("constant", "cosine")
ACTIVATIONS = ("tanh", "relu", "elu")
POLICIES = ("mlp", "history", "recurrent", "osi")
SEPARATE_NETWORK_POLICIES = ("recurrent", "osi")  # no shared trunk (network.shared)
ESTIMATORS = ("empirical", "kde")
NEXT_STATE_RULES = ("mode", "mean", "median", "sample", "env")
BANDWIDTH_RULES = ("scott", "silverman")
CONTROLLERS = ("lqr", "swing_up")
# the recipes' own choices
SIMULATORS = ("surrogate", "exact")
METHODS = ("nominal", "dr", "epopt")
LOGGERS = ("", "csv", "tensorboard", "wandb")
LOSSES = ("l1", "l2", "smooth_l1")


def _at_least(low: float) -> Rule:
    return (lambda v: v >= low), f">= {low}"


def _above(low: float) -> Rule:
    return (lambda v: math.isfinite(v) and v > low), f"finite and > {low}"


def _within(low: float, high: float, *, open_low: bool = False) -> Rule:
    if open_low:
        return (lambda v: low < v <= high), f"in ({low}, {high}]"
    return (lambda v: low <= v <= high), f"in [{low}, {high}]"


def _one_of(choices) -> Rule:
    choices = tuple(choices)
    return (lambda v: v in choices), f"one of {list(choices)}"


_FINITE: Rule = (lambda v: math.isfinite(v)), "finite"
_WIDTHS: Rule = (lambda v: len(v) >= 1 and all(w >= 1 for w in v)), "a non-empty list of layer widths >= 1"


def setting(rule: Rule | None = None) -> Any:
    """A schema field: its value comes from the YAML, and satisfies ``rule`` unless null."""
    return field(default=MISSING, metadata={"rule": rule} if rule else {})


def block(schema: type) -> Any:
    """A schema field that holds a group of settings."""
    return field(default_factory=schema)


# -- the blocks -----------------------------------------------------------------------------


@dataclass
class DataConfig:
    n: int = setting(_at_least(4))  # real-simulator transitions (2 held out, 2 to train at least)
    source: str = setting(_one_of(SOURCES))


@dataclass
class SurrogateConfig:
    hidden: list[int] = setting(_WIDTHS)
    activation: str = setting(_one_of(SURROGATE_ACTIVATIONS))
    epochs: int = setting(_at_least(1))
    batch_size: int = setting(_at_least(1))
    lr: float = setting(_above(0))
    weight_decay: float = setting(_at_least(0))
    schedule: str = setting(_one_of(SCHEDULES))
    holdout: float = setting(((lambda v: 0 < v < 1), "in (0, 1)"))


@dataclass
class EnvConfig:
    num_envs: int = setting(_at_least(1))
    max_steps: int = setting(_at_least(1))


@dataclass
class SurrogateEnvConfig(EnvConfig):
    num_realizations: int = setting(_at_least(1))
    hold_realizations: bool = setting()
    realization_spread: Optional[float] = setting(((lambda v: math.isfinite(v) and v >= 0), "null or finite and >= 0"))


@dataclass
class ProRLEnvConfig(SurrogateEnvConfig):
    simulator: str = setting(_one_of(SIMULATORS))  # what PPO steps: the surrogate, or the exact physics


@dataclass
class ReliabilityConfig:
    threshold: float = setting(_FINITE)
    estimator: str = setting(_one_of(ESTIMATORS))
    next_state: str = setting(_one_of(NEXT_STATE_RULES))
    bandwidth: str = setting(_one_of(BANDWIDTH_RULES))
    shaping: float = setting(_FINITE)
    weight: float = setting(_FINITE)


@dataclass
class NetworkConfig:
    hidden: list[int] = setting(_WIDTHS)
    activation: str = setting(_one_of(ACTIVATIONS))
    shared: bool = setting()


@dataclass
class PPONetworkConfig(NetworkConfig):
    critic_params: bool = setting()


@dataclass
class PolicyConfig:
    kind: str = setting(_one_of(POLICIES))
    window: int = setting(_at_least(1))


@dataclass
class PPOCollectorConfig:
    frames_per_batch: int = setting(_at_least(1))
    reset_each_batch: bool = setting()
    stagger: bool = setting()
    total_frames: int = setting(_at_least(1))


@dataclass
class PPOLossConfig:
    gamma: float = setting(_within(0, 1, open_low=True))
    gae_lambda: float = setting(_within(0, 1))
    clip_epsilon: float = setting(_above(0))
    ppo_epochs: int = setting(_at_least(1))
    advantage_each_epoch: bool = setting()
    mini_batch_size: int = setting(_at_least(1))
    entropy_coeff: float = setting(_at_least(0))
    critic_coeff: float = setting(_at_least(0))
    loss_critic_type: str = setting(_one_of(LOSSES))


@dataclass
class PPOOptimConfig:
    lr: float = setting(_above(0))
    anneal_lr: bool = setting()
    max_grad_norm: float = setting(_above(0))


@dataclass
class CheckpointConfig:
    every: int = setting(_at_least(1))
    stop_after: int = setting(_at_least(0))


@dataclass
class EvaluationConfig:
    every: int = setting(_at_least(1))
    episodes: int = setting(_at_least(1))
    final_episodes: int = setting(_at_least(1))
    gym_episodes: int = setting(_at_least(0))
    map_size: int = setting(_at_least(2))
    map_episodes_per_cell: int = setting(_at_least(1))


@dataclass
class LoggerConfig:
    backend: str = setting(_one_of(LOGGERS))
    exp_name: str = setting()


@dataclass
class EpoptConfig:
    epsilon: float = setting(_within(0, 1, open_low=True))
    warmup: int = setting(_at_least(0))


@dataclass
class SACNetworkConfig(NetworkConfig):
    shared: bool = setting(((lambda v: not v), "false (SAC's actor and Q networks read different inputs)"))


@dataclass
class SACCollectorConfig:
    frames_per_batch: int = setting(_at_least(1))
    total_frames: int = setting(_at_least(1))
    init_random_frames: int = setting(_at_least(0))


@dataclass
class BufferConfig:
    size: int = setting(_at_least(1))


@dataclass
class SACLossConfig:
    gamma: float = setting(_within(0, 1, open_low=True))
    num_qvalue_nets: int = setting(_at_least(1))
    loss_function: str = setting(_one_of(LOSSES))
    alpha_init: float = setting(_above(0))
    fixed_alpha: bool = setting()
    target_entropy: float = setting(_FINITE)


@dataclass
class SACOptimConfig:
    lr: float = setting(_above(0))
    batch_size: int = setting(_at_least(1))
    updates_per_batch: int = setting(_at_least(1))


@dataclass
class TargetUpdateConfig:
    tau: float = setting(_within(0, 1, open_low=True))


# -- the recipes ----------------------------------------------------------------------------


@dataclass
class RunConfig:
    """What every recipe run has: its task, seed, threads and run-directory policy."""

    task: str = setting(_one_of(TASKS))
    seed: int = setting(_at_least(0))
    threads: int = setting(_at_least(1))
    overwrite: bool = setting()
    evaluation: EvaluationConfig = block(EvaluationConfig)


@dataclass
class TrainConfig(RunConfig):
    device: str = setting()
    resume: bool = setting()
    logger: LoggerConfig = block(LoggerConfig)


@dataclass
class PPOConfig(TrainConfig):
    compile: bool = setting()
    env: EnvConfig = block(EnvConfig)
    policy: PolicyConfig = block(PolicyConfig)
    network: PPONetworkConfig = block(PPONetworkConfig)
    collector: PPOCollectorConfig = block(PPOCollectorConfig)
    loss: PPOLossConfig = block(PPOLossConfig)
    optim: PPOOptimConfig = block(PPOOptimConfig)
    checkpoint: CheckpointConfig = block(CheckpointConfig)


@dataclass
class ProRLConfig(PPOConfig):
    data: DataConfig = block(DataConfig)
    surrogate: SurrogateConfig = block(SurrogateConfig)
    env: ProRLEnvConfig = block(ProRLEnvConfig)
    reliability: ReliabilityConfig = block(ReliabilityConfig)


@dataclass
class BaselineConfig(PPOConfig):
    method: str = setting(_one_of(METHODS))
    epopt: EpoptConfig = block(EpoptConfig)


@dataclass
class ReferenceConfig(RunConfig):
    controller: str = setting(_one_of(CONTROLLERS))
    oracle: bool = setting()


@dataclass
class SACConfig(TrainConfig):
    resume: bool = setting(((lambda v: not v), "false (the SAC recipe keeps no checkpoint and does not support resume)"))
    data: DataConfig = block(DataConfig)
    surrogate: SurrogateConfig = block(SurrogateConfig)
    env: SurrogateEnvConfig = block(SurrogateEnvConfig)
    reliability: ReliabilityConfig = block(ReliabilityConfig)
    network: SACNetworkConfig = block(SACNetworkConfig)
    collector: SACCollectorConfig = block(SACCollectorConfig)
    buffer: BufferConfig = block(BufferConfig)
    loss: SACLossConfig = block(SACLossConfig)
    optim: SACOptimConfig = block(SACOptimConfig)
    target_update: TargetUpdateConfig = block(TargetUpdateConfig)


#: The schema of each recipe, by the name its YAML file puts first in its defaults list.
SCHEMAS = {
    "prorl_schema": ProRLConfig,
    "baseline_schema": BaselineConfig,
    "reference_schema": ReferenceConfig,
    "sac_schema": SACConfig,
}
for _name, _schema in SCHEMAS.items():
    ConfigStore.instance().store(name=_name, node=_schema)


# -- the checks -----------------------------------------------------------------------------


def _check_fields(cfg: DictConfig, prefix: str = "") -> None:
    schema = OmegaConf.get_type(cfg)
    known = {f.name for f in fields(schema)}
    for key in cfg:  # a key added with `+key=value` passes composition
        if key not in known and not (key == "hydra" and not prefix):
            raise ValueError(f"unknown config key {prefix + key!r}: {schema.__name__} has no such setting")
    for f in fields(schema):
        value, name = cfg[f.name], f"{prefix}{f.name}"
        if isinstance(value, DictConfig):
            _check_fields(value, f"{name}.")
        elif value is not None and "rule" in f.metadata:
            allowed, text = f.metadata["rule"]
            if not allowed(value):
                raise ValueError(f"config {name!r} must be {text}, got {value!r}")


def check_settings(cfg: DictConfig, recipe_task: str | None = None) -> None:
    """Raises at start, before any data is drawn, for a setting that makes no valid run.

    Each key must be a field of the config's schema and each value must satisfy the field's
    rule; the settings must agree with each other (whole batches, whole episodes where each
    batch starts new ones, minibatches within a batch, a final validation distinct from the
    periodic one), with the machine (an installed logger, an available device, a working
    ``torch.compile`` where ``compile`` is true) and with the recipe: ``recipe_task`` is the
    task its settings are for (``None``: any task).
    """
    _check_fields(cfg)
    if recipe_task is not None and cfg.task != recipe_task:
        raise ValueError(
            f"task={cfg.task!r} given to the {recipe_task} recipe, whose settings (threshold, "
            f"PPO, network) are {recipe_task}'s: run the {cfg.task} recipe instead"
        )
    collector = cfg.get("collector")
    if collector is not None and collector.frames_per_batch % cfg.env.num_envs:
        raise ValueError(
            f"config 'collector.frames_per_batch' must be a multiple of 'env.num_envs' "
            f"({cfg.env.num_envs}): every env steps frames_per_batch / num_envs times a batch, "
            f"got {collector.frames_per_batch}"
        )
    episode = cfg.env.num_envs * cfg.env.max_steps if "env" in cfg else 0
    if collector is not None and collector.get("reset_each_batch") and collector.frames_per_batch % episode:
        raise ValueError(
            f"config 'collector.frames_per_batch' must be a multiple of 'env.num_envs' x "
            f"'env.max_steps' ({episode}) with 'collector.reset_each_batch' true: every batch "
            f"starts new episodes, which must have the steps to end, got {collector.frames_per_batch}"
        )
    if collector is not None and collector.get("reset_each_batch") and collector.get("stagger"):
        raise ValueError(
            "config 'collector.stagger' spreads episodes that run on across batches over the "
            "horizon: it needs 'collector.reset_each_batch' false, got true (every batch starts "
            "whole new episodes)"
        )
    if OmegaConf.select(cfg, "env.realization_spread") is not None and cfg.env.hold_realizations:
        raise ValueError(
            "config 'env.realization_spread' draws the realizations around the episode's φ at "
            "every step: it needs 'env.hold_realizations' false, got true "
            "(env.realization_spread=null holds K realizations from all of Φ)"
        )
    if collector is not None and collector.total_frames % collector.frames_per_batch:
        raise ValueError(
            f"config 'collector.total_frames' must be a multiple of 'collector.frames_per_batch' "
            f"({collector.frames_per_batch}): a run collects whole batches, "
            f"got {collector.total_frames}"
        )
    mini = OmegaConf.select(cfg, "loss.mini_batch_size")
    if mini is not None and mini > collector.frames_per_batch:
        raise ValueError(
            f"config 'loss.mini_batch_size' must be <= 'collector.frames_per_batch' "
            f"({collector.frames_per_batch}), got {mini}"
        )
    steps = collector.frames_per_batch // cfg.env.num_envs if collector is not None else 0
    if OmegaConf.select(cfg, "policy.kind") == "recurrent" and mini % steps:
        raise ValueError(
            f"config 'loss.mini_batch_size' must be a multiple of the steps of a batch "
            f"(frames_per_batch / num_envs = {steps}) with policy.kind recurrent: its "
            f"minibatches are whole env rows, got {mini}"
        )
    network = cfg.get("network")
    if network is not None and network.get("shared"):
        kind = OmegaConf.select(cfg, "policy.kind")
        needs = None
        if network.get("critic_params"):
            needs = "'network.critic_params' true"
        elif kind in SEPARATE_NETWORK_POLICIES:
            needs = f"policy.kind {kind}"
        if needs is not None:
            raise ValueError(
                f"config 'network.shared' true shares one trunk between actor and critic, but "
                f"{needs} needs separate networks: set network.shared=false"
            )
    evaluation = cfg.evaluation
    if evaluation.final_episodes == evaluation.episodes:
        raise ValueError(
            f"config 'evaluation.final_episodes' must differ from 'evaluation.episodes' "
            f"({evaluation.episodes}): both name a static check, got {evaluation.final_episodes}"
        )
    backend = OmegaConf.select(cfg, "logger.backend")
    if backend in ("tensorboard", "wandb") and importlib.util.find_spec(backend) is None:
        raise ValueError(
            f"config 'logger.backend' is {backend!r} but the {backend} package is not installed: "
            f"pip install -e \".[{backend}]\""
        )
    if "device" in cfg and cfg.device != "cpu":
        import torch  # here only: the checks of a CPU run load no torch, and fail within a second

        try:
            device = torch.device(cfg.device)
        except RuntimeError as err:
            raise ValueError(f"config 'device' must be a torch device, got {cfg.device!r}") from err
        if device.type == "cuda" and not torch.cuda.is_available():
            raise ValueError(
                f"config 'device' is {cfg.device!r} but this machine has no CUDA device"
            )
        try:  # every kind of device (mps, meta, cuda:7): a tensor made there and read back
            (torch.ones(2, device=device) + 1).cpu()
        except Exception as err:  # whatever the backend raises
            first = (str(err).strip().splitlines() or [""])[0]
            raise ValueError(
                f"config 'device' is {cfg.device!r} but a tensor cannot be computed there and "
                f"read back on this machine ({type(err).__name__}: {first}); use cpu or a device "
                "this machine has"
            ) from err
    if cfg.get("compile"):  # last: it loads torch and compiles, a bad setting above fails first
        problem = _compile_problem(cfg.get("device", "cpu"))
        if problem is not None:
            raise ValueError(
                f"config 'compile' is true but torch.compile fails on this machine ({problem}); "
                f"on CPU it needs a C++ compiler: set compile=false"
            )


@functools.lru_cache(maxsize=None)
def _compile_problem(device: str) -> str | None:
    """Why torch.compile fails on ``device`` here (a missing C++ compiler, say), or ``None``."""
    import torch

    try:
        torch.compile(lambda x: x.sin() + 1)(torch.ones(4, device=device))
    except Exception as err:  # whatever the toolchain raises: named in the config error
        first = str(err).strip().splitlines()
        return f"{type(err).__name__}: {first[0]}" if first else type(err).__name__
    return None
