"""The registered tasks by name, as ``"module:Class"`` paths: read without importing torch.

:data:`torchrl_prorl.tasks.TASKS` and :func:`~torchrl_prorl.tasks.make_task` import a task's
module when it is asked for; the recipes read the names here to refuse an unknown ``task=``
before torch is imported. Registering a task is one line in :data:`TASK_PATHS`, and a task
behind an optional extra adds one in :data:`EXTRA_TASKS`.
"""
from __future__ import annotations

from typing import NamedTuple

__all__ = ["EXTRA_TASKS", "TASK_PATHS", "ExtraTask"]

#: Every registered task's ``"module:Class"``, by the name ``task=`` and :func:`make_task` take.
TASK_PATHS: dict[str, str] = {
    "acrobot": "torchrl_prorl.tasks.acrobot:Acrobot",
    "cartpole": "torchrl_prorl.tasks.cartpole:CartPole",
    "half_cheetah": "torchrl_prorl.tasks.mujoco_locomotion:HalfCheetah",
    "hopper": "torchrl_prorl.tasks.mujoco_locomotion:Hopper",
    "inverted_double_pendulum": "torchrl_prorl.tasks.mujoco_pendulums:InvertedDoublePendulum",
    "inverted_pendulum": "torchrl_prorl.tasks.mujoco_pendulums:InvertedPendulum",
    "pendulum": "torchrl_prorl.tasks.pendulum:Pendulum",
    "walker2d": "torchrl_prorl.tasks.mujoco_locomotion:Walker2d",
}


class ExtraTask(NamedTuple):
    """What is known of a task behind an optional extra without importing its module.

    Attributes:
        extra: the extra that brings its dependencies (``pip install "torchrl_prorl[<extra>]"``).
        gym_id: the gymnasium id its physics reproduce (registered as ``torchrl_prorl/<id>``).
        horizon: its episode length.

    Examples:
        >>> from torchrl_prorl.tasks.registry import EXTRA_TASKS
        >>> EXTRA_TASKS["inverted_pendulum"].gym_id, EXTRA_TASKS["inverted_pendulum"].extra
        ('InvertedPendulum-v5', 'mujoco')
    """

    extra: str
    gym_id: str
    horizon: int


#: The tasks of :data:`TASK_PATHS` whose module needs an optional extra (the MuJoCo ones).
EXTRA_TASKS: dict[str, ExtraTask] = {
    "half_cheetah": ExtraTask("mujoco", "HalfCheetah-v5", 1000),
    "hopper": ExtraTask("mujoco", "Hopper-v5", 1000),
    "inverted_double_pendulum": ExtraTask("mujoco", "InvertedDoublePendulum-v5", 1000),
    "inverted_pendulum": ExtraTask("mujoco", "InvertedPendulum-v5", 1000),
    "walker2d": ExtraTask("mujoco", "Walker2d-v5", 1000),
}
