"""EnvBase classes: the exact probabilistic env, the surrogate, the gymnasium bridge."""
from torchrl_prorl.envs.base import TaskEnv
from torchrl_prorl.envs.gym_bridge import GYM_IDS, UncertainPhysics, make_gym_env
from torchrl_prorl.envs.probabilistic import ProbabilisticEnv
from torchrl_prorl.envs.surrogate import SurrogateEnv
from torchrl_prorl.sampling import VARIATIONS

__all__ = [
    "GYM_IDS",
    "TaskEnv",
    "ProbabilisticEnv",
    "SurrogateEnv",
    "UncertainPhysics",
    "VARIATIONS",
    "make_gym_env",
]
