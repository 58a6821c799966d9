"""The recipes' config schemas: dataclasses in Hydra's ConfigStore, each field with its default and rule.

OmegaConf checks every value's type and refuses a key the schema lacks when Hydra composes the
config, before the recipe starts; the YAML files under ``recipes/conf/`` hold only the values that
differ from these defaults. :func:`check_settings` then checks each field's range (the rule its
schema field declares) and the rules of :data:`CROSS_RULES`, which tie settings together, before
any data is drawn; :func:`recipe_main`, the decorator of the recipes' entry points, runs it on
the composed config. This module imports neither torch nor the library, so that a recipe refuses a
bad setting within a couple of seconds; the task names come from the library's registry file,
read without importing the package.
"""
from __future__ import annotations

import functools
import importlib.util
import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import hydra
from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

Rule = tuple[Callable[[Any], bool], str]  # (the test a value passes, what it allows, in words)


def _registered_tasks() -> tuple[str, ...]:
    """The task names of ``torchrl_prorl/tasks/registry.py``, read without importing torch."""
    package = importlib.util.find_spec("torchrl_prorl")  # finds, does not import, the package
    path = Path(package.origin).parent / "tasks" / "registry.py"
    spec = importlib.util.spec_from_file_location("_torchrl_prorl_task_registry", path)
    registry = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(registry)
    return tuple(sorted(registry.TASK_PATHS))


# The choices of the library's tables (torchrl_prorl's SOURCES, POLICIES, ...), named here so
# that a bad setting fails before torch and torchrl are imported; tests/test_recipe_config.py
# holds each to its table. The tasks are the registry's own.
TASKS = _registered_tasks()
SOURCES = ("lhs", "random", "visited")
SURROGATE_ACTIVATIONS = ("elu", "tanh", "relu", "silu")
SCHEDULES = ("constant", "cosine")
ACTIVATIONS = ("tanh", "relu", "elu")
POLICIES = ("mlp", "history", "recurrent", "osi")
SEPARATE_NETWORK_POLICIES = ("recurrent", "osi")  # no shared trunk (network.shared)
ESTIMATORS = ("empirical", "kde")
NEXT_STATE_RULES = ("mode", "mean", "median", "sample", "env")
BANDWIDTH_RULES = ("scott", "silverman")
CONTROLLERS = ("lqr", "swing_up")
VARIATIONS = ("static", "drift", "abrupt", "mixed")  # torchrl_prorl.sampling.VARIATIONS
DRIFT_STDS = (0.05, 0.1, 0.2, 0.4)  # torchrl_prorl.evaluation.DRIFT_STDS (compare.py's drift columns)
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
_FINITE_AT_LEAST_0: Rule = (lambda v: math.isfinite(v) and v >= 0), "finite and >= 0"
_WIDTHS: Rule = (lambda v: len(v) >= 1 and all(w >= 1 for w in v)), "a non-empty list of layer widths >= 1"


def setting(default: Any, rule: Rule | None = None) -> Any:
    """A schema field: ``default`` unless the YAML or the command line sets it; its value
    satisfies ``rule`` unless null."""
    metadata = {"rule": rule} if rule else {}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=metadata)
    return field(default=default, metadata=metadata)


def block(schema: type) -> Any:
    """A schema field that holds a group of settings."""
    return field(default_factory=schema)


# -- the blocks -----------------------------------------------------------------------------


@dataclass
class DataConfig:
    n: int = setting(20000, _at_least(4))  # the data's transitions, all real (2 held out, 2 to train at least)
    # lhs: the paper's box; random: random-policy rollouts, its contrast; visited: LHS actions and
    # φ at the states exploring rollouts visit (VisitedStateSource; the explore_* settings)
    source: str = setting("lhs", _one_of(SOURCES))
    explore_policy: str | None = setting(None)  # visited: random (uniform actions) or a policy.pt path
    explore_std: float = setting(0.0, _FINITE_AT_LEAST_0)  # visited: N(0, std²) on the policy's action
    explore_steps: int = setting(2000, _at_least(1))  # visited: the rollouts' real steps (whole batches of 16 envs)
    keep_explore: bool = setting(True)  # visited: the data hold the rollouts' steps, then n - explore_steps LHS points
    # the data's φ: from Φ (the paper), or uniform over Φ's truncation interval, its tails as
    # densely covered as its centre (Uncertainty.uniform_support); training draws as env.phi says
    phi: str = setting("phi", _one_of(("phi", "uniform")))


@dataclass
class SurrogateConfig:
    """The surrogate's training. The paper's: epochs 50, batch_size 32, lr 1e-3, weight_decay
    1e-4, schedule constant."""

    hidden: list[int] = setting([32, 32], _WIDTHS)
    activation: str = setting("elu", _one_of(SURROGATE_ACTIVATIONS))
    epochs: int = setting(600, _at_least(1))
    batch_size: int = setting(512, _at_least(1))
    lr: float = setting(3.0e-3, _above(0))
    weight_decay: float = setting(0.0, _at_least(0))
    schedule: str = setting("cosine", _one_of(SCHEDULES))
    holdout: float = setting(0.1, ((lambda v: 0 < v < 1), "in (0, 1)"))
    # networks in the ensemble (1: the paper's one); with E > 1 each env row and realization
    # keeps one member, so Pr(r >= threshold) counts where the members disagree (DynamicsModel)
    members: int = setting(1, _at_least(1))


@dataclass
class EnvConfig:
    num_envs: int = setting(128, _at_least(1))  # envs stepped in parallel
    max_steps: int = setting(200, _at_least(1))  # training episodes' step limit, >= the task's horizon
    # how φ moves within a training episode (PhiSampler): static | drift (a random walk of
    # drift_std σ a step) | abrupt (redrawn at change_step) | mixed (the envs split in three)
    variation: str = setting("static", _one_of(VARIATIONS))
    drift_std: float = setting(0.05, ((lambda v: math.isfinite(v) and v >= 0), "finite and >= 0"))
    change_step: int = setting(100, _at_least(1))  # the step of the abrupt change, < max_steps
    # the training episodes' φ: from Φ (the paper), or uniform over Φ's truncation interval
    # (Uncertainty.uniform_support), its tails trained on as often as its centre; the
    # validation always scores under Φ
    phi: str = setting("phi", _one_of(("phi", "uniform")))


@dataclass
class SurrogateEnvConfig(EnvConfig):
    num_realizations: int = setting(16, _at_least(1))  # K, realizations of Φ per step
    hold_realizations: bool = setting(False)  # true: K realizations fixed per episode (false: fresh each step, Eq. 6)
    # null: the K realizations from all of Φ (Eq. 6); s: around the episode's φ, s·σ
    realization_spread: float | None = setting(
        None, ((lambda v: math.isfinite(v) and v >= 0), "null or finite and >= 0")
    )


@dataclass
class ProRLEnvConfig(SurrogateEnvConfig):
    simulator: str = setting("surrogate", _one_of(SIMULATORS))  # what PPO steps: the surrogate, or the exact physics


@dataclass
class ReliabilityConfig:
    threshold: float = setting(0.0, _FINITE)  # r_threshold: the step is reliable where r_t >= this
    estimator: str = setting("empirical", _one_of(ESTIMATORS))
    next_state: str = setting("env", _one_of(NEXT_STATE_RULES))  # mode is the paper's; env: the episode's own φ
    bandwidth: str = setting("scott", _one_of(BANDWIDTH_RULES))
    shaping: float = setting(0.0, _FINITE)  # weight of the normalised task reward added (0 = the paper)
    weight: float = setting(1.0, _FINITE)  # of the reliability in the reward (0 with shaping 1: the task reward)


@dataclass
class NetworkConfig:
    hidden: list[int] = setting([64, 64], _WIDTHS)
    activation: str = setting("tanh", _one_of(ACTIVATIONS))
    shared: bool = setting(False)  # one trunk for actor and critic


@dataclass
class PPONetworkConfig(NetworkConfig):
    critic_params: bool = setting(False)  # the critic also reads the episode's true φ (asymmetric actor-critic)


@dataclass
class PolicyConfig:
    kind: str = setting("mlp", _one_of(POLICIES))  # recipes/conf/policy/: mlp | history | recurrent | osi
    window: int = setting(8, _at_least(1))  # H, past steps kept (history, osi)


@dataclass
class PPOCollectorConfig:
    frames_per_batch: int = setting(3200, _at_least(1))  # num_envs x the steps of each env per batch
    reset_each_batch: bool = setting(False)  # true: every batch starts new episodes (EPOpt ranks whole ones)
    stagger: bool = setting(False)  # the first episodes end at random steps (training.staggered_reset)
    total_frames: int = setting(960000, _at_least(1))


@dataclass
class PPOLossConfig:
    gamma: float = setting(0.99, _within(0, 1, open_low=True))
    gae_lambda: float = setting(0.95, _within(0, 1))
    clip_epsilon: float = setting(0.2, _above(0))
    ppo_epochs: int = setting(10, _at_least(1))
    advantage_each_epoch: bool = setting(True)  # GAE again with the updated critic before each epoch
    mini_batch_size: int = setting(400, _at_least(1))
    entropy_coeff: float = setting(0.01, _at_least(0))
    critic_coeff: float = setting(0.5, _at_least(0))
    loss_critic_type: str = setting("smooth_l1", _one_of(LOSSES))


@dataclass
class PPOOptimConfig:
    lr: float = setting(3.0e-4, _above(0))
    anneal_lr: bool = setting(True)
    max_grad_norm: float = setting(0.5, _above(0))


@dataclass
class CheckpointConfig:
    every: int = setting(5, _at_least(1))  # iterations between checkpoints
    stop_after: int = setting(0, _at_least(0))  # >0: stop after this many iterations of this invocation


@dataclass
class EvaluationConfig:
    """How every recipe validates its controller on the exact simulator and on gymnasium."""

    every: int = setting(10, _at_least(1))  # iterations between evaluations on the exact env
    episodes: int = setting(100, _at_least(1))
    final_episodes: int = setting(1000, _at_least(1))
    gym_episodes: int = setting(100, _at_least(0))
    map_size: int = setting(21, _at_least(2))
    map_episodes_per_cell: int = setting(4, _at_least(1))
    # episodes of each point of the drift curve (drift_std 0.05, 0.1, 0.2, 0.4 σ a step, abrupt
    # changes at 1/4 and 3/4 of the horizon: evaluation.drift_curve); 0 skips it
    curve_episodes: int = setting(200, _at_least(0))
    # the field's grid protocol (RRLS, M2TD3): 10 values per uncertain physics parameter, fewer
    # where 10^d exceeds grid_points (evaluation.grid_values); grid_episodes episodes a point
    grid_points: int = setting(100, _at_least(1))
    grid_episodes: int = setting(30, _at_least(1))


@dataclass
class LoggerConfig:
    backend: str = setting("csv", _one_of(LOGGERS))
    exp_name: str = setting("")


@dataclass
class EpoptConfig:
    epsilon: float = setting(0.1, _within(0, 1, open_low=True))  # the fraction of each batch's episodes an update uses
    warmup: int = setting(2, _at_least(0))  # iterations that use every episode first


@dataclass
class SACEnvConfig(SurrogateEnvConfig):
    num_envs: int = setting(8, _at_least(1))
    num_realizations: int = setting(64, _at_least(1))


@dataclass
class SACNetworkConfig(NetworkConfig):
    hidden: list[int] = setting([128, 128], _WIDTHS)
    activation: str = setting("relu", _one_of(ACTIVATIONS))
    shared: bool = setting(False, ((lambda v: not v), "false (SAC's actor and Q networks read different inputs)"))


@dataclass
class SACCollectorConfig:
    frames_per_batch: int = setting(400, _at_least(1))
    total_frames: int = setting(32000, _at_least(1))
    init_random_frames: int = setting(2000, _at_least(0))  # uniform random actions before the first update


@dataclass
class BufferConfig:
    size: int = setting(100000, _at_least(1))  # transitions kept (LazyTensorStorage)


@dataclass
class SACLossConfig:
    gamma: float = setting(0.99, _within(0, 1, open_low=True))
    num_qvalue_nets: int = setting(2, _at_least(1))
    loss_function: str = setting("l2", _one_of(LOSSES))
    alpha_init: float = setting(0.1, _above(0))  # the entropy temperature at the start
    fixed_alpha: bool = setting(False)  # true: keep alpha_init; false: tune it to target_entropy
    target_entropy: float = setting(-1.0, _FINITE)  # -(action dim)


@dataclass
class SACOptimConfig:
    lr: float = setting(1.0e-3, _above(0))
    batch_size: int = setting(256, _at_least(1))
    updates_per_batch: int = setting(400, _at_least(1))  # gradient steps per collected batch


@dataclass
class TargetUpdateConfig:
    tau: float = setting(0.005, _within(0, 1, open_low=True))  # SoftUpdate: target <- (1 - tau) target + tau online


# -- the recipes ----------------------------------------------------------------------------


@dataclass
class RunConfig:
    """What every recipe run has: its task, seed, threads and run-directory policy."""

    task: str = setting("cartpole", _one_of(TASKS))  # set by the task group (task=<name>)
    seed: int = setting(0, _at_least(0))
    threads: int = setting(2, _at_least(1))  # torch intra-op threads
    overwrite: bool = setting(False)  # allow reusing an output directory that holds another run
    evaluation: EvaluationConfig = block(EvaluationConfig)


@dataclass
class TrainConfig(RunConfig):
    device: str = setting("cpu")  # "cuda" moves the networks, the losses and any surrogate to the GPU
    resume: bool = setting(False)  # continue the run in the output directory from its checkpoint
    logger: LoggerConfig = block(LoggerConfig)


@dataclass
class PPOConfig(TrainConfig):
    compile: bool = setting(False)  # the PPO losses through torch.compile (needs a C++ compiler)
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
    method: str = setting("dr", _one_of(METHODS))  # set by the method group (method=<name>)
    epopt: EpoptConfig = block(EpoptConfig)


@dataclass
class ReferenceConfig(RunConfig):
    controller: str = setting("lqr", _one_of(CONTROLLERS))
    oracle: bool = setting(False)  # true: the controller reads every episode's true φ (not on gymnasium)


@dataclass
class SACConfig(TrainConfig):
    threads: int = setting(1, _at_least(1))
    resume: bool = setting(
        False, ((lambda v: not v), "false (the SAC recipe keeps no checkpoint and does not support resume)")
    )
    data: DataConfig = block(DataConfig)
    surrogate: SurrogateConfig = block(SurrogateConfig)
    env: SACEnvConfig = block(SACEnvConfig)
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
for _task in TASKS:  # the task group: ``task=<name>`` picks a registered task (recipes/conf/README.md)
    ConfigStore.instance().store(group="task", name=_task, node={"task": _task}, package="_global_")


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


#: The rules that tie settings together, each a small function of the config that returns what
#: is wrong (``None`` where the config passes, or lacks the settings it ties).
CROSS_RULES: list[Callable[[DictConfig], str | None]] = []


def cross_rule(rule: Callable[[DictConfig], str | None]) -> Callable[[DictConfig], str | None]:
    """Adds ``rule`` to :data:`CROSS_RULES`."""
    CROSS_RULES.append(rule)
    return rule


def _get(cfg: DictConfig, key: str) -> Any:
    return OmegaConf.select(cfg, key)


#: The settings of data.source=visited's exploring rollouts.
EXPLORE_SETTINGS = ("explore_policy", "explore_std", "explore_steps", "keep_explore")


@cross_rule
def explore_needs_visited(cfg: DictConfig) -> str | None:
    source = _get(cfg, "data.source")
    if source in (None, "visited"):
        return None
    defaults = {f.name: f.default for f in fields(DataConfig)}
    for name in EXPLORE_SETTINGS:  # a setting given at its default goes unnoticed, and is unused
        if cfg.data[name] != defaults[name]:
            return (
                f"config 'data.{name}' sets the exploring rollouts of data.source=visited, but "
                f"data.source is {source!r}: set data.source=visited, or leave data.{name} out "
                f"(got {cfg.data[name]!r})"
            )
    return None


@cross_rule
def visited_needs_explore_policy(cfg: DictConfig) -> str | None:
    if _get(cfg, "data.source") == "visited" and cfg.data.explore_policy is None:
        return (
            "config 'data.explore_policy' must be 'random' (uniform actions) or the path of a "
            "policy.pt with data.source=visited: the source explores with it, got null"
        )
    return None


@cross_rule
def visited_source_fits(cfg: DictConfig) -> str | None:
    if _get(cfg, "data.source") != "visited" or cfg.data.explore_policy is None:
        return None
    # here only: the checks of the other sources load no torch. The library's own checks: a
    # missing or unloadable policy file, a policy of another task, noise where none applies,
    # an n the rollouts' kept steps leave no Latin-hypercube point in
    from prorl_recipes.prorl import make_source
    from torchrl_prorl import make_task

    try:
        make_source(cfg, make_task(cfg.task)).real_transitions(cfg.data.n)
    except (FileNotFoundError, ValueError, TypeError) as err:
        return f"config data.source=visited cannot draw its data with these data settings: {err}"
    return None


@cross_rule
def whole_steps_a_batch(cfg: DictConfig) -> str | None:
    batch, envs = _get(cfg, "collector.frames_per_batch"), _get(cfg, "env.num_envs")
    if batch is not None and batch % envs:
        return (
            f"config 'collector.frames_per_batch' must be a multiple of 'env.num_envs' ({envs}): "
            f"every env steps frames_per_batch / num_envs times a batch, got {batch}"
        )
    return None


@cross_rule
def whole_episodes_a_batch(cfg: DictConfig) -> str | None:
    batch = _get(cfg, "collector.frames_per_batch")
    if not _get(cfg, "collector.reset_each_batch"):
        return None
    episode = cfg.env.num_envs * cfg.env.max_steps
    if batch % episode:
        return (
            f"config 'collector.frames_per_batch' must be a multiple of 'env.num_envs' x "
            f"'env.max_steps' ({episode}) with 'collector.reset_each_batch' true: every batch "
            f"starts new episodes, which must have the steps to end, got {batch}"
        )
    return None


@cross_rule
def stagger_needs_running_episodes(cfg: DictConfig) -> str | None:
    if _get(cfg, "collector.reset_each_batch") and _get(cfg, "collector.stagger"):
        return (
            "config 'collector.stagger' spreads episodes that run on across batches over the "
            "horizon: it needs 'collector.reset_each_batch' false, got true (every batch starts "
            "whole new episodes)"
        )
    return None


@cross_rule
def spread_needs_fresh_realizations(cfg: DictConfig) -> str | None:
    if _get(cfg, "env.realization_spread") is not None and _get(cfg, "env.hold_realizations"):
        return (
            "config 'env.realization_spread' draws the realizations around the episode's φ at "
            "every step: it needs 'env.hold_realizations' false, got true "
            "(env.realization_spread=null holds K realizations from all of Φ)"
        )
    return None


@cross_rule
def change_within_the_episode(cfg: DictConfig) -> str | None:
    step, limit = _get(cfg, "env.change_step"), _get(cfg, "env.max_steps")
    if _get(cfg, "env.variation") in ("abrupt", "mixed") and step >= limit:
        return (
            f"config 'env.change_step' must be < 'env.max_steps' ({limit}) with env.variation "
            f"{cfg.env.variation}: the change would come after the training episode ends, got {step}"
        )
    return None


@cross_rule
def drift_that_moves(cfg: DictConfig) -> str | None:
    if _get(cfg, "env.variation") in ("drift", "mixed") and _get(cfg, "env.drift_std") == 0:
        return (
            f"config 'env.drift_std' must be > 0 with env.variation {cfg.env.variation}: a drift "
            "of 0 σ a step holds φ fixed (that is env.variation=static), got 0.0"
        )
    return None


@cross_rule
def mixed_needs_three_envs(cfg: DictConfig) -> str | None:
    if _get(cfg, "env.variation") == "mixed" and cfg.env.num_envs < 3:
        return (
            "config 'env.num_envs' must be >= 3 with env.variation mixed: its envs split in "
            f"three (static, drift, abrupt), got {cfg.env.num_envs}"
        )
    return None


@cross_rule
def variation_needs_uncertain_physics(cfg: DictConfig) -> str | None:
    if _get(cfg, "method") == "nominal" and _get(cfg, "env.variation") not in (None, "static"):
        return (
            f"config 'env.variation' is {cfg.env.variation!r} but method nominal fixes every "
            "physics parameter at its nominal value: there is no φ to vary; use "
            "env.variation=static, or method dr / epopt"
        )
    return None


@cross_rule
def uniform_needs_uncertain_physics(cfg: DictConfig) -> str | None:
    if _get(cfg, "method") == "nominal" and _get(cfg, "env.phi") == "uniform":
        return (
            "config 'env.phi' is 'uniform' but method nominal fixes every physics parameter at "
            "its nominal value: there is no φ to spread; use env.phi=phi, or method dr / epopt"
        )
    return None


@cross_rule
def whole_batches(cfg: DictConfig) -> str | None:
    total, batch = _get(cfg, "collector.total_frames"), _get(cfg, "collector.frames_per_batch")
    if total is not None and total % batch:
        return (
            f"config 'collector.total_frames' must be a multiple of 'collector.frames_per_batch' "
            f"({batch}): a run collects whole batches, got {total}"
        )
    return None


@cross_rule
def minibatch_within_batch(cfg: DictConfig) -> str | None:
    mini, batch = _get(cfg, "loss.mini_batch_size"), _get(cfg, "collector.frames_per_batch")
    if mini is not None and mini > batch:
        return f"config 'loss.mini_batch_size' must be <= 'collector.frames_per_batch' ({batch}), got {mini}"
    return None


@cross_rule
def recurrent_minibatch_of_whole_rows(cfg: DictConfig) -> str | None:
    if _get(cfg, "policy.kind") != "recurrent":
        return None
    mini, steps = cfg.loss.mini_batch_size, cfg.collector.frames_per_batch // cfg.env.num_envs
    if mini % steps:
        return (
            f"config 'loss.mini_batch_size' must be a multiple of the steps of a batch "
            f"(frames_per_batch / num_envs = {steps}) with policy.kind recurrent: its "
            f"minibatches are whole env rows, got {mini}"
        )
    return None


@cross_rule
def shared_trunk_needs_one_input(cfg: DictConfig) -> str | None:
    if not _get(cfg, "network.shared"):
        return None
    kind = _get(cfg, "policy.kind")
    if _get(cfg, "network.critic_params"):
        needs = "'network.critic_params' true"
    elif kind in SEPARATE_NETWORK_POLICIES:
        needs = f"policy.kind {kind}"
    else:
        return None
    return (
        f"config 'network.shared' true shares one trunk between actor and critic, but "
        f"{needs} needs separate networks: set network.shared=false"
    )


@cross_rule
def final_check_distinct(cfg: DictConfig) -> str | None:
    evaluation = cfg.evaluation
    if evaluation.final_episodes == evaluation.episodes:
        return (
            f"config 'evaluation.final_episodes' must differ from 'evaluation.episodes' "
            f"({evaluation.episodes}): both name a static check, got {evaluation.final_episodes}"
        )
    return None


@cross_rule
def logger_installed(cfg: DictConfig) -> str | None:
    backend = _get(cfg, "logger.backend")
    if backend in ("tensorboard", "wandb") and importlib.util.find_spec(backend) is None:
        return (
            f"config 'logger.backend' is {backend!r} but the {backend} package is not installed: "
            f"pip install -e \".[{backend}]\""
        )
    return None


@cross_rule
def device_available(cfg: DictConfig) -> str | None:
    if _get(cfg, "device") in (None, "cpu"):
        return None
    import torch  # here only: the checks of a CPU run load no torch, and fail within a second

    try:
        device = torch.device(cfg.device)
    except RuntimeError:
        return f"config 'device' must be a torch device, got {cfg.device!r}"
    if device.type == "cuda" and not torch.cuda.is_available():
        return f"config 'device' is {cfg.device!r} but this machine has no CUDA device"
    try:  # every kind of device (mps, meta, cuda:7): a tensor made there and read back
        (torch.ones(2, device=device) + 1).cpu()
    except Exception as err:  # whatever the backend raises
        first = (str(err).strip().splitlines() or [""])[0]
        return (
            f"config 'device' is {cfg.device!r} but a tensor cannot be computed there and "
            f"read back on this machine ({type(err).__name__}: {first}); use cpu or a device "
            "this machine has"
        )
    return None


@cross_rule
def compile_works(cfg: DictConfig) -> str | None:  # last: it loads torch and compiles
    if not _get(cfg, "compile"):
        return None
    problem = _compile_problem(cfg.get("device", "cpu"))
    if problem is not None:
        return (
            f"config 'compile' is true but torch.compile fails on this machine ({problem}); "
            f"on CPU it needs a C++ compiler: set compile=false"
        )
    return None


def check_settings(cfg: DictConfig) -> None:
    """Raises at start, before any data is drawn, for a setting that makes no valid run.

    Each key must be a field of the config's schema and each value must satisfy the field's
    rule; then every rule of :data:`CROSS_RULES` must pass: the settings agree with each other
    (whole batches, whole episodes where each batch starts new ones, minibatches within a
    batch, a final validation distinct from the periodic one, explore settings only with
    ``data.source=visited``) and with the machine (an installed logger, an available device, a
    working ``torch.compile`` where ``compile`` is true, an exploring policy file that loads for
    the task). The recipes' entry points call it once (:func:`recipe_main`), before torch is
    imported (which only the machine's checks and ``data.source=visited`` import).
    """
    _check_fields(cfg)
    for rule in CROSS_RULES:
        problem = rule(cfg)
        if problem is not None:
            raise ValueError(problem)


@functools.cache
def _compile_problem(device: str) -> str | None:
    """Why torch.compile fails on ``device`` here (a missing C++ compiler, say), or ``None``."""
    import torch

    try:
        torch.compile(lambda x: x.sin() + 1)(torch.ones(4, device=device))
    except Exception as err:  # whatever the toolchain raises: named in the config error
        first = str(err).strip().splitlines()
        return f"{type(err).__name__}: {first[0]}" if first else type(err).__name__
    return None


def recipe_main(config_name: str) -> Callable[[Callable[[DictConfig], None]], Callable[[], None]]:
    """The decorator of a recipe's entry point: Hydra's ``main`` on ``conf/<config_name>.yaml``
    beside the script, then :func:`check_settings`, then the recipe's function, which imports
    torch only then (a bad setting fails within a second)."""

    def decorate(recipe: Callable[[DictConfig], None]) -> Callable[[], None]:
        @functools.wraps(recipe)  # Hydra unwraps it: the script's folder and name stay its own
        def checked(cfg: DictConfig) -> None:
            check_settings(cfg)
            return recipe(cfg)

        return hydra.main(config_path="conf", config_name=config_name, version_base="1.3")(checked)

    return decorate
