"""(geometry, tasks, limits, solver) → the packed program of a controller, or why it is not
compiled.

A controller's constants, warm states and scratch live in one buffer
(:func:`~stewart_dnn._kernels.layout.controller_layout`). :func:`build_program` lays it out
once: the geometry and actuation, the weights, the limits' affine rows ``B τ ≤ b0 + S r``
(eq 22; ``+ P τ_prev`` for rows that move with the previous command), the task program of
the stack's compiled forms (or the shorthand's path), the options by name. What has no
compiled form is named in :attr:`Program.reason` and stacked in Python every tick into the
same segments (:class:`Program.python_tasks`, :attr:`Program.python_limits`), so that one
solve serves both paths.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .. import _kernels as K
from .._kernels import layout as L
from ..geometry import Geometry
from ..limits import LegSpeedLimit, Limit, affine_rows, box_rows, previous_rows
from ..paths import path_code
from ..pose import ORTHO_TOL
from ..qp import length_scaled_weight, spd_weight
from ..solvers import SolverEntry
from ..solvers.dnn import inverse_factor
from ..tasks import Task, check_stack, compiled_stack, task_program
from ..trajectories import Trajectory
from .options import ControllerOptions

__all__ = ["Program", "build_program", "compiled_reason", "reach_bound", "REACH_FACTOR"]

# A measured position farther from the base's origin than this many times the platform's
# reach (:func:`reach_bound`) is no pose of it: a sensor glitch, an uninitialised buffer.
REACH_FACTOR = 1e3
# The built-in curves' codes, which the shorthand's ``traj`` segment evaluates itself.
_TRAJ_KINDS = (K.TRAJ_CIRCLE, K.TRAJ_INFINITY, K.TRAJ_SQUARE)


def reach_bound(g: Geometry) -> float:
    """How far from the base's origin (m) a measured position may be: :data:`REACH_FACTOR`
    × the platform's reach ``max|a_i| + max|b'_i| + r_max``, beyond which no pose of it puts
    its origin (``p = a_i + l_i − R b'_i``, eq 10, with every leg ``|l_i| ≤ r_max``); ``r_max``
    is the stroke's longest leg (without a stroke, or a shorter one: the home height, the
    scale of its workspace). Relative to the geometry's size, so a rig in millimetres gets
    the same bound in its units."""
    r_max = max(g.stroke[1], g.home_height) if g.stroke is not None else g.home_height
    reach = float(np.max(np.linalg.norm(g.base_points, axis=1))
                  + np.max(np.linalg.norm(g.platform_points, axis=1)) + r_max)
    return REACH_FACTOR * reach


@functools.lru_cache(maxsize=64)
def _inverse_factor(weight: bytes) -> np.ndarray:
    """:func:`~stewart_dnn.solvers.dnn.inverse_factor` of a validated 6×6 weight, by its
    bytes: controllers built by the thousand (batches, sweeps) mostly share their weights."""
    W = inverse_factor(np.frombuffer(weight, dtype=np.float64).reshape(6, 6))
    W.setflags(write=False)
    return W


def _task_reason(tasks: Sequence[Task]) -> str:
    """Why the compiled tick does not evaluate the stack ``tasks`` ("" when it does: each
    task has its record in the task program)."""
    for i, task in enumerate(tasks):
        form = task.compiled_form()
        if form is None:
            return (f"task {i} ({type(task).__name__}) has no compiled form "
                    "(its compiled_form() is None)")
        if form.record is None:
            return (f"task {i} ({type(task).__name__}) is given one instant's rate, not a path "
                    "with a compiled code")
    return "" if compiled_stack(tasks) is not None else "the stack has no compiled form"


def _limit_reason(limits: Sequence[Limit], geometry: Geometry) -> str:
    """Why the compiled tick does not assemble ``limits`` ("" when it does)."""
    for i, lim in enumerate(limits):
        if lim.affine(geometry) is None:
            return (f"limit {i} ({type(lim).__name__}) has no affine form for this geometry "
                    "(its affine(geometry) is None)")
    return ""


def compiled_reason(geometry: Geometry, tasks: Trajectory | Sequence[Task],
                    limits: Sequence[Limit], entry: SolverEntry) -> str:
    """Why a controller of these would not run its whole tick as one compiled call ("" when
    it would): a task without a compiled form, a limit without an affine one, or a solver
    the compiled tick does not run. Cheap (no buffer is laid out): what a run checks before
    it picks the compiled loop."""
    if not isinstance(tasks, Trajectory):
        reason = _task_reason(list(tasks))
        if reason:
            return reason
    return _limit_reason(limits, geometry) or _solver_reason(entry)


def _solver_reason(entry: SolverEntry) -> str:
    """Why the compiled tick does not run the solver of ``entry`` ("" when it does)."""
    if entry.kernel is None:
        return f"solver {entry.name!r} is called from Python (it has no compiled tick)"
    return ""


@dataclass(frozen=True, eq=False)
class Program:
    """A controller's packed program: the buffer ``ws``, its layout ``iw`` and their named
    views, ``m`` task and ``k`` limit rows, the weights ``L1``, ``L2`` of eq (23a) as the QP
    weighs them (validated; ``length_scale`` applied), and how each tick is made of it.

    ``assembled``: the compiled code assembles the QP (every task and limit has its compiled
    form); else ``python_tasks`` (the stack, when its rows are stacked in Python) and
    ``python_limits`` (the limits, when theirs are) are written into the same segments
    every tick. ``kernel``: the compiled solve of the solver (``_kernels.SOLVER_*``; None: the
    registry entry's ``fn`` from Python). ``reason``: why the whole tick is not one compiled
    call ("" when it is, :attr:`fast`). ``path``: the shorthand's path when Python evaluates
    it every tick (None otherwise). ``speed``: the first :class:`LegSpeedLimit`'s index
    among the limits (None: there is none), which faults change. ``previous``: some limit's
    bounds move with the previous command (``b = b0 + S r + P τ_prev``: the ``P`` segment,
    :meth:`~stewart_dnn.limits.Limit.previous`).
    """

    ws: np.ndarray
    iw: np.ndarray
    views: dict[str, np.ndarray]
    m: int
    k: int
    L1: np.ndarray
    L2: np.ndarray
    assembled: bool
    kernel: int | None
    reason: str
    python_tasks: tuple[Task, ...] | None
    python_limits: tuple[Limit, ...] | None
    path: Trajectory | None
    programmed: bool
    speed: int | None
    state_size: int
    previous: bool = False

    @property
    def fast(self) -> bool:
        """Whether the whole tick is one compiled call."""
        return self.assembled and self.kernel is not None


def _task_records(stack: list[Task], shorthand: Trajectory | None
                  ) -> list[np.ndarray] | None:
    """The compiled records of the stack (None: stacked in Python); [] for the shorthand,
    whose position task the ``traj`` segment evaluates."""
    if shorthand is not None:
        return []
    forms = compiled_stack(stack)
    if forms is None:
        return None
    if forms[0].record is None:  # a position task given one instant's rate: on no path
        return None
    return [f.record for f in forms if f.record is not None]


def _write_constants(views: dict[str, np.ndarray], geometry: Geometry, offset: np.ndarray,
                     L1: np.ndarray, L2: np.ndarray) -> None:
    views["a"][:] = geometry.base_points
    views["b_prime"][:] = geometry.platform_points
    views["act"][:] = geometry.packed_actuation  # how a pose becomes J_a and q (docs/rotary.md)
    views["offset"][:] = offset
    views["L1"][:] = L1
    views["L2"][:] = L2
    views["W1"][:] = _inverse_factor(np.asarray(L1, dtype=np.float64).tobytes())
    views["W2"][:] = _inverse_factor(np.asarray(L2, dtype=np.float64).tobytes())


def _write_options(views: dict[str, np.ndarray], options: ControllerOptions, kernel: int,
                   gain: float, tol: float, reach: float, sigma: float) -> None:
    """The integer (I_*) and float (F_*) options, each by its slot's name."""
    net, safety = options.network, options.safety
    iopt, fopt = views["iopt"], views["fopt"]
    iopt[L.I_MAX_ITER] = net.max_iter
    iopt[L.I_CHECK] = 10  # Euler steps between two checks of the stopping rule
    iopt[L.I_POLISH] = int(net.polish)
    iopt[L.I_DETECT] = safety.detect_iter
    iopt[L.I_PROBE] = safety.probe_iter
    iopt[L.I_SOLVER] = kernel
    fopt[L.F_GAIN] = gain
    fopt[L.F_TOL] = tol
    fopt[L.F_RHO] = safety.rho
    fopt[L.F_COND] = safety.cond_threshold
    fopt[L.F_ORIENT] = options.orientation.gain
    fopt[L.F_REACH] = reach
    fopt[L.F_ORTHO_TOL] = ORTHO_TOL
    fopt[L.F_SIGMA] = sigma


def _write_limits(views: dict[str, np.ndarray], rows: tuple[np.ndarray, ...] | None,
                  limits: Sequence[Limit], geometry: Geometry, m: int) -> None:
    """The affine rows ``B τ ≤ b0 + S r`` (zeros for limits stacked in Python), their box
    legs, the network's constants of them, and the rows a fault rewrites."""
    if rows is None:
        return
    B, b0, S = rows
    views["B"][:] = B
    views["b0"][:] = b0
    views["S"][:] = S
    views["rowleg"][:] = box_rows(B)
    K.network_constants_into(np.ascontiguousarray(B, dtype=np.float64), views["W2"], 6 + m,
                             views["M_limits"], views["gram_limits"])
    row = 0
    for lim in limits:
        if isinstance(lim, LegSpeedLimit):
            views["speed_rows"][:, 0] = row + np.arange(6)
            views["speed_rows"][:, 1] = row + 6 + np.arange(6)
            break
        B_i = lim.affine(geometry)
        row += B_i[0].shape[0] if B_i is not None else 0


def build_program(geometry: Geometry, stack: list[Task], shorthand: Trajectory | None,
                  limits: list[Limit], entry: SolverEntry, options: ControllerOptions,
                  gain: float, offset: np.ndarray) -> Program:
    """The packed program of a controller (see :class:`Program`): ``stack`` its tasks (the
    shorthand's: its position task on ``shorthand``, with ``gain`` and ``offset``),
    ``limits`` its limits, ``entry`` its solver, ``options`` its settings (validated)."""
    # the shorthand alone is three independent rows: no check (batches build thousands)
    m = 3 if shorthand is not None else check_stack(stack, geometry.home())
    records = _task_records(stack, shorthand)
    rows = affine_rows(limits, geometry)
    python_limits = None
    if rows is None:  # stacked in Python: their row count at the home pose
        python_limits = tuple(limits)
        k = sum(lim.matrices(geometry, geometry.home())[0].shape[0] for lim in limits)
    else:
        k = rows[0].shape[0]
    program = task_program(records) if records else \
        (np.zeros(0) if records is not None else task_program([]))
    kind = entry.kernel if entry.kernel is not None else K.SOLVER_DNN
    ws, iw, views = K.controller_layout(k, m, program.size, K.neural_tick_work(kind, m, k))
    views["tasks"][:] = program
    weights = options.weights
    L1 = weights.L1 if weights.length_scale is None else \
        length_scaled_weight(weights.L1, weights.length_scale)
    L1, L2 = spd_weight(L1, "L1"), spd_weight(weights.L2, "L2")
    _write_constants(views, geometry, offset, L1, L2)
    _write_limits(views, rows, limits, geometry, m)
    P = previous_rows(limits, geometry)
    if P is not None:  # the compiled assembly and the Python path both add P τ_prev
        views["P"][:] = P
    sigma = float(entry.defaults.get("sigma", 0.0))
    _write_options(views, options, kind, gain, options.network.tol * geometry.length_unit,
                   reach_bound(geometry), sigma)
    views["iopt"][L.I_PREVIOUS] = P is not None
    views["Rref"][:] = np.eye(3) if options.orientation.reference is None or \
        options.orientation.gain <= 0 else options.orientation.reference
    path = None
    if shorthand is not None:
        code = path_code(shorthand)
        if code is not None and code.size == L.TRAJ_SIZE and code[0] in _TRAJ_KINDS:
            views["traj"][:] = code  # a built-in path: the compiled tick evaluates it itself
        else:
            path = shorthand
    # what compiled_reason says, from what is known by now
    reason = _task_reason(stack) if records is None else \
        _limit_reason(limits, geometry) if python_limits is not None else \
        _solver_reason(entry)
    speed = next((i for i, lim in enumerate(limits) if isinstance(lim, LegSpeedLimit)), None)
    return Program(ws, iw, views, m, k, L1, L2, records is not None and python_limits is None,
                   entry.kernel, reason, None if records is not None else tuple(stack),
                   python_limits, path, bool(records), speed,
                   entry.state_size(m, k) if entry.state_size is not None else 0,
                   P is not None)

