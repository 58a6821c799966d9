"""torchrl_prorl: Proximal Reliability Optimization as TorchRL components."""
from torchrl_prorl.envs import ProbabilisticEnv
from torchrl_prorl.policy import load_policy
from torchrl_prorl.tasks import CartPole, Pendulum, Task, make_task
from torchrl_prorl.uncertainty import Fixed, Kind, Parameter, TruncatedNormal, Uncertainty, Uniform

__all__ = [
    "CartPole",
    "Fixed",
    "Kind",
    "Parameter",
    "Pendulum",
    "ProbabilisticEnv",
    "Task",
    "TruncatedNormal",
    "Uncertainty",
    "Uniform",
    "load_policy",
    "make_task",
]
