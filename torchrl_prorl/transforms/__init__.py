"""Transforms: the reliability reward, the realization chosen as next state, reward shaping."""
from torchrl_prorl.transforms.kde import kde_exceedance, kde_log_density, kde_mode
from torchrl_prorl.transforms.reliability import ReliabilityTransform, reliability
from torchrl_prorl.transforms.shaping import RewardShaping

__all__ = [
    "ReliabilityTransform",
    "RewardShaping",
    "kde_exceedance",
    "kde_log_density",
    "kde_mode",
    "reliability",
]
