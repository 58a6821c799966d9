"""The learned dynamics f̂(s, u, φ) → s' and its training."""
from torchrl_prorl.models.dynamics import DynamicsModel
from torchrl_prorl.models.fit import FitReport

__all__ = ["DynamicsModel", "FitReport"]
