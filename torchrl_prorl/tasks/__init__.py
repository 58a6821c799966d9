"""Tasks: the analytic side of each problem and its exact batched physics."""
from __future__ import annotations

from importlib import import_module
from typing import NamedTuple

from torchrl_prorl.tasks.acrobot import Acrobot
from torchrl_prorl.tasks.base import Task, angle_normalize, stack_columns
from torchrl_prorl.tasks.cartpole import CartPole
from torchrl_prorl.tasks.pendulum import Pendulum

#: The registered tasks by name, as :func:`make_task` and the recipes' ``task=`` look them up.
TASKS = {"cartpole": CartPole, "pendulum": Pendulum, "acrobot": Acrobot}


class ExtraTask(NamedTuple):
    """A registered task whose module needs an optional extra, imported only when named.

    Attributes:
        target: ``"module:Class"``.
        gym_id: the gymnasium id its physics reproduce (registered as ``torchrl_prorl/<id>``).
        horizon: its episode length.
        extra: the extra that brings its dependencies.

    Examples:
        >>> from torchrl_prorl.tasks import EXTRA_TASKS
        >>> EXTRA_TASKS["inverted_pendulum"].gym_id, EXTRA_TASKS["inverted_pendulum"].extra
        ('InvertedPendulum-v5', 'mujoco')
    """

    target: str
    gym_id: str
    horizon: int
    extra: str


#: The tasks behind optional extras (the MuJoCo ones, extra ``[mujoco]``), by name.
EXTRA_TASKS = {
    "inverted_pendulum": ExtraTask(
        "torchrl_prorl.tasks.mujoco_pendulums:InvertedPendulum", "InvertedPendulum-v5", 1000,
        "mujoco",
    ),
    "inverted_double_pendulum": ExtraTask(
        "torchrl_prorl.tasks.mujoco_pendulums:InvertedDoublePendulum",
        "InvertedDoublePendulum-v5", 1000, "mujoco",
    ),
}


def task_class(name: str) -> type[Task]:
    """The class of the task registered under ``name``, in :data:`TASKS` or
    :data:`EXTRA_TASKS` (whose module is imported here: without its extra, the ``ImportError``
    names the extra).

    Args:
        name: the task's name.

    Examples:
        >>> from torchrl_prorl.tasks import task_class
        >>> task_class("pendulum").__name__
        'Pendulum'
    """
    if name in TASKS:
        return TASKS[name]
    if name in EXTRA_TASKS:
        module, _, cls = EXTRA_TASKS[name].target.partition(":")
        return getattr(import_module(module), cls)
    raise ValueError(f"unknown task {name!r}; known tasks: {sorted([*TASKS, *EXTRA_TASKS])}")


def make_task(name: str, **kwargs) -> Task:
    """The task registered under ``name`` (e.g. "cartpole") in :data:`TASKS` or
    :data:`EXTRA_TASKS`.

    Args:
        name: the task's name.
        kwargs: the keyword arguments of the task's class.

    Examples:
        >>> from torchrl_prorl.tasks import make_task
        >>> make_task("pendulum", max_torque=1.0).control_high
        (1.0,)
    """
    return task_class(name)(**kwargs)


__all__ = [
    "Task", "Acrobot", "CartPole", "Pendulum", "TASKS", "EXTRA_TASKS", "ExtraTask", "make_task",
    "task_class", "angle_normalize", "stack_columns",
]
