"""The tensordict keys the package's envs, transforms and evaluation write and read.

TorchRL's own keys (``"action"``, ``"reward"``, ``"done"``, ``"terminated"``, ``"truncated"``)
are not repeated here: envs declare them in their specs and transforms resolve them from there.

Examples:
    >>> from torchrl_prorl import keys
    >>> from torchrl_prorl.envs import ProbabilisticEnv
    >>> from torchrl_prorl.tasks import Pendulum
    >>> td = ProbabilisticEnv(Pendulum(), batch_size=(2,), num_realizations=3, seed=0).reset()
    >>> td[keys.REALIZATIONS, keys.STATE].shape, sorted(td[keys.PARAMS].keys())
    (torch.Size([2, 3, 2]), ['g', 'l', 'm'])
"""

__all__ = [
    "CONTROL",
    "HISTORY",
    "OBSERVATION",
    "PARAMS",
    "PHI_ESTIMATE",
    "PHYSICS_DIVERGED",
    "REALIZATIONS",
    "REALIZATION_PARAMS",
    "RECURRENT_STATE",
    "RELIABILITY_HIGH",
    "RELIABILITY_LOW",
    "RELIABILITY_STDERR",
    "STATE",
    "STEP",
    "SURROGATE_NONFINITE",
    "TASK_REWARD",
]

#: The true state of a stateless env, ``[*batch, state_dim]``.
STATE = "state"
#: What the policy sees: the task's observation of the noisy measured state.
OBSERVATION = "observation"
#: The episode's physics parameters φ, one entry per parameter, ``[*batch]``.
PARAMS = "params"
#: The step index within the episode, ``[*batch, 1]`` int64.
STEP = "t"
#: The applied control, control noise included, ``[*batch, 1]``.
CONTROL = "control"
#: The K realizations of a step (state, observation, reward, terminated), ``[*batch, K, ...]``.
REALIZATIONS = "realizations"
#: The K parameter sets held for the episode (``hold_realizations=True``), ``[*batch, K]``.
REALIZATION_PARAMS = "realization_params"
#: The task reward of the next state, kept by the reliability transform beside the reliability.
TASK_REWARD = "task_reward"
#: The standard error of the reliability estimate.
RELIABILITY_STDERR = "reliability_stderr"
#: The lower bound of the reliability's 95% Wilson score interval.
RELIABILITY_LOW = "reliability_low"
#: The upper bound of the reliability's 95% Wilson score interval.
RELIABILITY_HIGH = "reliability_high"
#: The window of past observations and actions a history policy carries (its recurrent state).
HISTORY = "history"
#: A recurrent policy's GRU state, carried between steps like the window.
RECURRENT_STATE = "recurrent_state"
#: An ``"osi"`` policy's estimate of log φ, one value per physical parameter.
PHI_ESTIMATE = "phi_estimate"
#: Whether the surrogate's prediction of a step (or of one of its realizations) was not finite.
SURROGATE_NONFINITE = "surrogate_nonfinite"
#: Whether the exact physics of a step (or of one of its realizations) diverged, ``[*batch, 1]``
#: bool: a MuJoCo row that raised a warning or gave a non-finite state (tasks that
#: ``can_diverge``); the row is terminated, keeps its input state and counts as a failure.
PHYSICS_DIVERGED = "physics_diverged"
