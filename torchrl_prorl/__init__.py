"""torchrl_prorl: Proximal Reliability Optimization as TorchRL components."""
from torchrl_prorl.data import LatinHypercubeSource, RandomRolloutSource
from torchrl_prorl.envs import ProbabilisticEnv, SurrogateEnv, UncertainPhysics, make_gym_env
from torchrl_prorl.evaluation import score_policy
from torchrl_prorl.models import DynamicsModel
from torchrl_prorl.policy import load_policy
from torchrl_prorl.tasks import CartPole, Pendulum, Task, make_task
from torchrl_prorl.transforms import ReliabilityTransform, RewardShaping
from torchrl_prorl.uncertainty import Fixed, Kind, Parameter, TruncatedNormal, Uncertainty, Uniform

__all__ = [
    "CartPole",
    "DynamicsModel",
    "Fixed",
    "Kind",
    "LatinHypercubeSource",
    "Parameter",
    "Pendulum",
    "ProbabilisticEnv",
    "RandomRolloutSource",
    "ReliabilityTransform",
    "RewardShaping",
    "SurrogateEnv",
    "Task",
    "TruncatedNormal",
    "Uncertainty",
    "UncertainPhysics",
    "Uniform",
    "load_policy",
    "make_gym_env",
    "make_task",
    "score_policy",
]
