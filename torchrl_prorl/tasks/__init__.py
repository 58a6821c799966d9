"""Tasks: the analytic side of each problem and its exact batched physics."""
from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping

from torchrl_prorl.tasks.acrobot import Acrobot
from torchrl_prorl.tasks.base import Task, angle_normalize, stack_columns
from torchrl_prorl.tasks.cartpole import CartPole
from torchrl_prorl.tasks.pendulum import Pendulum
from torchrl_prorl.tasks.registry import TASK_PATHS


class _Registry(Mapping[str, type[Task]]):
    """The task classes of :data:`~torchrl_prorl.tasks.registry.TASK_PATHS` by name, each
    imported when it is first looked up."""

    def __getitem__(self, name: str) -> type[Task]:
        module, cls = TASK_PATHS[name].split(":")
        return getattr(importlib.import_module(module), cls)

    def __iter__(self) -> Iterator[str]:
        return iter(TASK_PATHS)

    def __len__(self) -> int:
        return len(TASK_PATHS)


#: The registered tasks by name, as :func:`make_task` and the recipes' ``task=`` look them up
#: (:mod:`torchrl_prorl.tasks.registry` lists them).
TASKS: Mapping[str, type[Task]] = _Registry()


def task_class(name: str) -> type[Task]:
    """The class of the task registered under ``name`` in :data:`TASKS` (a task behind an
    optional extra, :data:`EXTRA_TASKS`, imports its module here: without the extra, the
    ``ImportError`` names it).

    Args:
        name: the task's name.

    Examples:
        >>> from torchrl_prorl.tasks import task_class
        >>> task_class("pendulum").__name__
        'Pendulum'
    """
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; known tasks: {sorted(TASKS)}")
    return TASKS[name]


def make_task(name: str, **kwargs) -> Task:
    """The task registered under ``name`` (e.g. "cartpole") in :data:`TASKS`.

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
    "Task", "Acrobot", "CartPole", "Pendulum", "TASKS", "make_task",
    "task_class", "angle_normalize", "stack_columns",
]
