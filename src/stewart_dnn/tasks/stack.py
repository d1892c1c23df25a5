"""A stack of tasks: rows stacked in order (:func:`stack_tasks`), checked
(:func:`check_stack`), compiled (:func:`compiled_stack`, :func:`task_program`), and what a
run of it reads: where it starts (:func:`reference_pose`) and its errors
(:func:`task_errors`). Every answer is the tasks' own (their methods); none asks a task's
class."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._kernels import TK_ROW0, TK_ROWS
from .._validate import as_list_of
from ..pose import Pose
from .base import CompiledTask, PointReference, Task

#: Rows of a stack above which :func:`check_stack` calls them dependent: the smallest
#: singular value of the stacked ``A2`` (rows of unit scale) relative to the largest.
DEPENDENT_ROWS = 1e-6


def check_tasks(tasks: Task | Sequence[Task], key: str = "tasks") -> list[Task]:
    """``tasks`` as a list, every entry a :class:`Task` (a ``ValueError`` naming the first
    that is not)."""
    return as_list_of(tasks, Task, key)


def stack_tasks(tasks: Task | Sequence[Task], pose: Pose,
                t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Stack the rows of several tasks (:meth:`Task.rows_at` at time ``t``) into one
    ``(A2, α)``; 0 < m ≤ 6 overall."""
    tasks = check_tasks(tasks)
    if not tasks:
        raise ValueError("tasks: at least one task is needed")
    rows, rhs = [], []
    for task in tasks:
        A2, alpha = task.rows_at(t, pose)
        rows.append(A2)
        rhs.append(alpha)
    A2 = np.vstack(rows)
    if A2.shape[0] > 6:
        raise ValueError(f"tasks: {A2.shape[0]} rows in all; at most 6 fit a six-DOF platform")
    return A2, np.concatenate(rhs)


def check_stack(tasks: Sequence[Task], pose: Pose, t: float = 0.0) -> int:
    """The number of rows ``m`` of the stack ``tasks`` at ``pose``, after checking that it
    fits a six-DOF platform: at most 6 rows, and independent ones (the smallest singular
    value of ``A2`` above :data:`DEPENDENT_ROWS` × the largest). A ``ValueError`` says which
    tasks' rows depend on the others."""
    A2, _ = stack_tasks(tasks, pose, t)
    sv = np.linalg.svd(A2, compute_uv=False)
    if not sv[-1] > DEPENDENT_ROWS * sv[0]:
        names, end, first = [], 0, None
        for task in tasks:
            m = task.rows_at(t, pose)[0].shape[0]
            sub = A2[:end + m]
            if first is None and np.linalg.matrix_rank(sub, DEPENDENT_ROWS * sv[0]) < end + m:
                first = type(task).__name__
            names.append(type(task).__name__)
            end += m
        raise ValueError(f"tasks: the rows of {first} depend on those before it in the stack "
                         f"({', '.join(names)}): {A2.shape[0]} rows of rank "
                         f"{int(np.sum(sv > DEPENDENT_ROWS * sv[0]))}; a task cannot ask "
                         "twice for one motion")
    return A2.shape[0]


def compiled_stack(tasks: Sequence[Task]) -> tuple[CompiledTask, ...] | None:
    """The compiled forms of ``tasks`` (a controller's whole stack) when the compiled tick
    evaluates that stack; ``None`` when some task is a Python one (then it is stacked in
    Python every tick). The first may be the controller's own position task on its
    trajectory (a form without a record, the shorthand); every other needs its record."""
    forms = [task.compiled_form() for task in tasks]
    if any(f is None for f in forms):
        return None
    compiled = tuple(f for f in forms if f is not None)
    if any(f.record is None for f in compiled[1:]) or not compiled:
        return None
    if compiled[0].record is None and compiled[0].kind != "position":
        return None
    return compiled


def task_program(records: Sequence[np.ndarray]) -> np.ndarray:
    """The task program (``_kernels.TP_*``) of the task ``records``, their rows stacked in
    order (each record's TK_ROW0 set)."""
    head = [0.0, float(len(records))]
    body, row = [], 0
    for rec in records:
        r = np.array(rec, dtype=np.float64)
        r[TK_ROW0] = row
        row += int(r[TK_ROWS])
        body.append(r)
    return np.concatenate([head, *body])


def reference_pose(tasks: Sequence[Task], t: float = 0.0,
                   start: Pose | None = None) -> Pose:
    """The pose at which the stack ``tasks`` has no error at time ``t`` (where a run on it
    starts by default): each task in turn sets what it controls (:meth:`Task.reference`) —
    a pose task both, an orientation task the rotation, a pointing task the smallest turn
    of its axis (from the rotation so far) onto the desired direction — then the first
    task with a point reference its point. ``start`` (default: the identity at the
    origin) gives what none sets."""
    p = np.zeros(3) if start is None else np.array(start.position)
    R = np.eye(3) if start is None else np.array(start.rotation)
    point: PointReference | None = None  # the point task that sets the position: (p_d, e')
    for task in tasks:
        R, own = task.reference(t, R)
        if point is None:
            point = own
    if point is not None:
        p = point[0] - R @ point[1]
    return Pose(p, R)


def task_errors(tasks: Sequence[Task], t: np.ndarray, P: np.ndarray,
                Rs: np.ndarray) -> dict[str, np.ndarray]:
    """The errors of a run of the stack ``tasks`` at times ``t`` (n,) and poses ``P``
    (n, 3), ``Rs`` (n, 3, 3) (:meth:`Task.errors`), each of the first task that has it:
    ``p_d``, ``v_d`` and ``error`` = ``p_d − (p + R e')`` of its first point task
    (position, pose or pointing), ``orientation_error_deg`` (the angle of ``R_d Rᵀ``) of
    its first orientation or pose task, ``axis_error_deg`` (the angle between ``R a'`` and
    ``u_d``) of its first pointing task; only those the stack has."""
    out: dict[str, np.ndarray] = {}
    Rs = np.asarray(Rs).reshape(-1, 3, 3)
    for task in tasks:
        if set(task.error_names) - set(out):
            for name, value in task.errors(t, P, Rs).items():
                out.setdefault(name, value)
    return out
