"""The one-step transition datasets the dynamics model learns from, and their replay buffers."""
from torchrl_prorl.data.lhs import LatinHypercubeSource
from torchrl_prorl.data.rollout import RandomRolloutSource
from torchrl_prorl.data.source import TransitionSource, make_transitions
from torchrl_prorl.data.storage import (
    FORMAT_VERSION,
    TRANSITION_KEYS,
    DatasetError,
    load_buffer,
    load_dataset,
    read_metadata,
    save_dataset,
)
from torchrl_prorl.data.visited import VisitedStateSource

#: The transition sources by name (the recipes' ``data.source``).
SOURCES = {"lhs": LatinHypercubeSource, "random": RandomRolloutSource, "visited": VisitedStateSource}

__all__ = [
    "FORMAT_VERSION",
    "SOURCES",
    "TRANSITION_KEYS",
    "DatasetError",
    "LatinHypercubeSource",
    "RandomRolloutSource",
    "TransitionSource",
    "VisitedStateSource",
    "load_buffer",
    "load_dataset",
    "make_transitions",
    "read_metadata",
    "save_dataset",
]
