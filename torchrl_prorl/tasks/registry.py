"""The registered tasks by name, as ``"module:Class"`` paths: read without importing torch.

:data:`torchrl_prorl.tasks.TASKS` and :func:`~torchrl_prorl.tasks.make_task` import a task's
module when it is asked for; the recipes read the names here to refuse an unknown ``task=``
before torch is imported. Registering a task is one line below.
"""
from __future__ import annotations

TASK_PATHS: dict[str, str] = {
    "acrobot": "torchrl_prorl.tasks.acrobot:Acrobot",
    "cartpole": "torchrl_prorl.tasks.cartpole:CartPole",
    "pendulum": "torchrl_prorl.tasks.pendulum:Pendulum",
}
