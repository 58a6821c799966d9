"""PPO's update step (GAE + ClipPPOLoss + Adam), collection, EPOpt's episode selection and
atomic checkpoints, shared by every recipe."""
from torchrl_prorl.training.checkpoints import (
    env_generators,
    load_checkpoint,
    rng_state,
    save_checkpoint,
    set_rng_state,
)
from torchrl_prorl.training.collection import collect, staggered_reset
from torchrl_prorl.training.epopt import worst_episodes
from torchrl_prorl.training.ppo import PPO

__all__ = [
    "PPO",
    "collect",
    "staggered_reset",
    "worst_episodes",
    "save_checkpoint",
    "load_checkpoint",
    "env_generators",
    "rng_state",
    "set_rng_state",
]
