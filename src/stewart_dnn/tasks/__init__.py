"""Tasks: what the platform must do, as ``A2 π̇ = α`` (eq 20).

Every task is a :class:`Task`: its :meth:`~Task.rows_at` give its rows ``(A2, α)`` at a time
and pose (:meth:`~Task.matrices` at a pose, for a task that does not follow a path),
:meth:`~Task.compiled_form` says whether the compiled tick evaluates it (and as what), and
its other methods what a run reads of it (its reference, its errors, its tool);
:func:`stack_tasks` composes several by stacking rows. ``π̇ = (v, ω)``: linear velocity of
the platform origin, then angular velocity, both in the base frame. ``docs/extending.md``
shows how to write one, ``docs/tasks.md`` describes the built-in kinds, one a module here
(``position``, ``height``, ``orientation``, ``pose``, ``pointing``, ``linear``; their common
part and the task record in ``base``, the stack in ``stack``).

Each built-in kind takes its path first and its gains and offset by keyword, in one order
(``gain``, then ``rotation_gain`` or ``axis_gain``, then ``offset``). Given a path
(``PositionTask(Circle(...), gain=10)``), it tracks it with feedback,
``α = feed-forward + K × error``, and is evaluated inside the compiled tick (the path's
reference, the rows and ``α``): a :class:`~stewart_dnn.controller.Controller` takes a stack
of them. Given a constant rate instead (``PositionTask([vx, vy, vz])``), it is one
instant's velocity task, ``α`` that rate (what :class:`~stewart_dnn.qp.RedundancyQP`
takes).
"""

from .base import COMPILED_KINDS, CompiledTask, Task
from .height import HeightTask
from .linear import LinearTask
from .orientation import OrientationTask
from .pointing import PointingTask, roll_held
from .pose import PoseTask
from .position import PositionTask
from .stack import (
    DEPENDENT_ROWS,
    check_stack,
    check_tasks,
    compiled_stack,
    reference_pose,
    stack_tasks,
    task_errors,
    task_program,
)

__all__ = [
    "Task",
    "CompiledTask",
    "COMPILED_KINDS",
    "PositionTask",
    "HeightTask",
    "OrientationTask",
    "PoseTask",
    "LinearTask",
    "PointingTask",
    "stack_tasks",
    "compiled_stack",
    "check_tasks",
    "check_stack",
    "task_program",
    "reference_pose",
    "task_errors",
    "roll_held",
    "DEPENDENT_ROWS",
]
