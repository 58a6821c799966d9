"""Tasks: the analytic side of each problem and its exact batched physics."""
from torchrl_prorl.tasks.acrobot import Acrobot
from torchrl_prorl.tasks.base import Task, angle_normalize, stack_columns
from torchrl_prorl.tasks.cartpole import CartPole
from torchrl_prorl.tasks.pendulum import Pendulum

#: The registered tasks by name, as :func:`make_task` and the recipes' ``task=`` look them up.
TASKS = {"cartpole": CartPole, "pendulum": Pendulum, "acrobot": Acrobot}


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
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; known tasks: {sorted(TASKS)}")
    return TASKS[name](**kwargs)


__all__ = ["Task", "Acrobot", "CartPole", "Pendulum", "TASKS", "make_task", "angle_normalize", "stack_columns"]
