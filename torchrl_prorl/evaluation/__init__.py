"""Validation of a policy on the real simulator: episodes over realizations of Φ, reward maps,
time to stabilise, the reliability certificate and plots (matplotlib, imported when plotting)."""
from torchrl_prorl.evaluation.certificate import clopper_pearson_lower
from torchrl_prorl.evaluation.episodes import Episodes, run_episodes
from torchrl_prorl.evaluation.grid import GridScores, grid_axes, grid_protocol, grid_values
from torchrl_prorl.evaluation.gym_episodes import run_gym_episodes, score_policy
from torchrl_prorl.evaluation.maps import RewardMap, default_maps, reward_map
from torchrl_prorl.evaluation.plots import plot_returns, plot_reward_map, plot_stabilisation
from torchrl_prorl.evaluation.summary import (
    first_max_step,
    stabilise_step,
    success,
    summarize,
    time_to_stabilise,
)
from torchrl_prorl.evaluation.validate import (
    CHANGE_FRACTIONS,
    CHECKS,
    DRIFT_STDS,
    drift_curve,
    run_checks,
    run_drift_curve,
    summarize_checks,
    validate,
)

__all__ = [
    "CHANGE_FRACTIONS",
    "CHECKS",
    "DRIFT_STDS",
    "Episodes",
    "RewardMap",
    "clopper_pearson_lower",
    "default_maps",
    "drift_curve",
    "first_max_step",
    "GridScores",
    "grid_axes",
    "grid_protocol",
    "grid_values",
    "plot_returns",
    "plot_reward_map",
    "plot_stabilisation",
    "reward_map",
    "run_checks",
    "run_drift_curve",
    "run_episodes",
    "run_gym_episodes",
    "score_policy",
    "stabilise_step",
    "success",
    "summarize",
    "summarize_checks",
    "time_to_stabilise",
    "validate",
]
