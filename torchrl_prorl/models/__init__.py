"""The dynamics network (and an optional reward network) and their training."""
from torchrl_prorl.models.dynamics import DynamicsModel, FitReport, RewardModel

__all__ = ["DynamicsModel", "FitReport", "RewardModel"]
