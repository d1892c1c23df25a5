"""A sampled velocity-level controller: task feedback plus a QP solver, state kept between ticks.

Each :meth:`Controller.step` reads the measured pose, builds the QP of eq (23) at that pose
with the position task ``α = ṗ_d + K (p_d − p)`` (or the controller's task stack:
``docs/tasks.md``), solves it, and returns the leg-rate command ``τ`` to hold until the next
tick. With ``solver="dnn"`` the network of eq (33) is advanced from its previous state (warm
start) until its KKT residual is below ``tol`` or ``max_iter`` Euler steps are spent. The
command is clipped to the leg-speed box ``|τ_i| ≤ η_i`` of the
:class:`~stewart_dnn.limits.LegSpeedLimit` limits, so it never leaves it; every clip is
recorded.

A tick is the QP assembled into the controller's packed buffer (:mod:`.program`), then
solved there. Tasks and limits with a compiled form are assembled by the compiled tick;
others are stacked in Python into the same segments, and the same compiled solve follows
(warm start, relaxation, faults): the Python path is slower, never different.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _kernels as K
from .._kernels import layout as L
from ..geometry import Geometry
from ..limits import LegSpeedLimit, Limit, LinearLimit, box_rows, check_limits, stack_limits
from ..pose import ORTHO_TOL, Pose
from ..qp import KKT_KEYS, RedundancyQP, Solution, warn_if_unit_dependent
from ..solvers import solver_entry
from ..solvers.exact import solve_exact
from ..tasks import LinearTask, PositionTask, Task, check_tasks
from ..trajectories import Trajectory
from .options import ControllerOptions
from .program import REACH_FACTOR, build_program, reach_bound
from .tick import TICK_STATUS, PackedController, Tick

__all__ = ["Controller"]

_F64 = np.dtype(np.float64)  # the one native float64 dtype: `is` is the cheapest check
# What the controller's own settings give a warm-started network every tick (tol,
# max_iter) or keep themselves (the warm state): not solver options.
_OWN_OPTIONS = ("state0", "tol", "max_iter")


@dataclass(frozen=True)
class _Solved:
    """A tick solved from Python (a solver without a compiled tick): its answer, its QP
    and how far the answer was outside the box."""

    solution: Solution
    qp: RedundancyQP
    clip: float


class Controller:
    """Per-tick redundancy resolution for a position reference or a task stack.

    Parameters
    ----------
    geometry, tasks
        The platform, and what it must do: the desired end-effector path ``p_d(t)`` (a
        :class:`~stewart_dnn.trajectories.Trajectory`: the shorthand for a position task
        on it, with ``gain`` and ``offset``), or a task stack (a
        :class:`~stewart_dnn.tasks.Task` or a list of them, e.g.
        ``[PoseTask(PoseSamples.from_csv(...), gain=20)]`` or
        ``[PositionTask(path, gain=50), *extra]``; ``docs/tasks.md``). A stack's rows (at
        most 6, independent: checked here at the home pose) are stacked in order.
    limits
        Limits of eq (22), e.g. ``[LegSpeedLimit(0.25)]``.
    solver
        A registered solver (:func:`~stewart_dnn.solvers.register_solver`): ``"dnn"`` (eq
        33, warm-started), ``"exact"`` (qpsolvers), ``"pinv"`` (baseline), or a neural
        solver of ``docs/neural-solvers.md`` (``"penalty"``, ``"kennedy_chua"``, ``"lvi"``,
        ``"sdnn"``, warm-started like the network).
    gain
        ``K`` (1/s) of the shorthand's ``α = ṗ_d + K (p_d − p)``; 0 is the paper's open loop.
    offset
        The shorthand's end-effector point in the platform frame (default the origin, as in
        Sec. VII-A).
    options
        Every other setting (:class:`~stewart_dnn.controller.ControllerOptions`: the
        network's ``eps``, ``tol``, ``max_iter``, ``polish``; the safety settings ``rho``,
        ``detect_iter``, ``probe_iter``, ``cond_threshold``; the weights ``L1``, ``L2``,
        ``length_scale``; the orientation hold of note 9; the exact comparison), e.g.
        ``ControllerOptions.of(length_scale=g.size)``.
    solver_options
        Options of the solver beyond the controller's (e.g. ``{"sigma": 1e3}`` for
        ``"penalty"``, ``docs/neural-solvers.md``), checked against its schema.

    Whether a tick is one compiled call follows from the tasks', limits' and solver's
    compiled forms (:attr:`compiled`, :attr:`reason`).
    """

    def __init__(self, geometry: Geometry, tasks: Trajectory | Task | Sequence[Task],
                 limits: Limit | Sequence[Limit] = (), solver: str = "dnn", *,
                 gain: float = 0.0, offset: np.ndarray | None = None,
                 options: ControllerOptions | None = None,
                 solver_options: dict | None = None) -> None:
        try:
            self._entry = solver_entry(solver)
        except ValueError as exc:
            raise ValueError(f"solver: {exc}".replace("method: ", "")) from None
        self.solver_options = dict(solver_options or {})
        if self.solver_options:
            self._entry.check(self.solver_options)
            own = sorted(set(self.solver_options) & set(_OWN_OPTIONS))
            if self._entry.kernel is not None and own:
                raise ValueError(f"solver_options: {', '.join(own)} are the controller's own "
                                 "(its options' tol and max_iter; the warm state is kept "
                                 "between ticks), not options of the solver")
        if not (np.isfinite(gain) and gain >= 0):
            raise ValueError(f"gain: expected a non-negative number, got {gain}")
        options = ControllerOptions() if options is None else options
        if not isinstance(options, ControllerOptions):
            raise ValueError(f"options: expected a ControllerOptions, got "
                             f"{type(options).__name__}")
        if not isinstance(geometry, Geometry):
            raise ValueError(f"geometry: expected a Geometry, got {type(geometry).__name__}")
        self._options = options
        shorthand: Trajectory | None = None
        self._trajectory: Trajectory | None
        self._stack: list[Task] | None
        if isinstance(tasks, Trajectory):
            shorthand, self._trajectory = tasks, tasks
            self._stack = None
        elif isinstance(tasks, (Task, list, tuple)):
            self._stack = check_tasks(tasks, "tasks")
            if not self._stack:
                raise ValueError("tasks: at least one task is needed")
            first = getattr(self._stack[0], "path", None)
            self._trajectory = first if isinstance(first, Trajectory) else None
        else:
            raise ValueError(f"tasks: expected a Trajectory or a task stack, got "
                             f"{type(tasks).__name__}")
        self._geometry = geometry
        self.limits = check_limits(limits)
        self.offset = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
        self._gain = float(gain)
        weights = options.weights
        if weights.length_scale is None:
            warn_if_unit_dependent(geometry, weights.L1, None)
        self._program = prog = build_program(geometry, self.stack, shorthand, self.limits,
                                             self._entry, options, self._gain, self.offset)
        if "sigma" in self.solver_options:  # the penalty networks' σ, Kennedy–Chua's gain s
            prog.views["fopt"][L.F_SIGMA] = float(self.solver_options["sigma"])
        self._call_options = {**self._entry.controller_options(options),
                              **self.solver_options}
        self.compare_exact = options.compare_exact
        self._orientation_gain = options.orientation.gain
        self._ref_pending = options.orientation.reference is None  # the first rotation
        # the first LegSpeedLimit's bounds in force (faults change them), and the limits
        # the Python path (and build_qp) stacks
        speed = None if prog.speed is None else self.limits[prog.speed]
        self._speed_eta = np.array(speed.eta, dtype=np.float64) \
            if isinstance(speed, LegSpeedLimit) else None
        self._qp_limits = list(self.limits)
        etas = [np.asarray(lim.eta) for lim in self.limits if isinstance(lim, LegSpeedLimit)]
        self.box = np.min(etas, axis=0) if etas else None
        self._ws, self._iw, self._v = prog.ws, prog.iw, prog.views
        # the whole tick in one call, or the compiled solve after a Python assembly
        neural = prog.kernel not in (None, K.SOLVER_DNN)
        self._neural = neural
        self._tick_packed = K.neural_tick_packed if neural else K.controller_tick_packed
        self._solve: Callable[[np.ndarray, np.ndarray], int] | None = None
        if prog.kernel is not None:
            self._solve = K.neural_solve_packed if neural else K.solve_packed
        self._fast = prog.fast
        self._tau = self._v["tau"]
        self._in_position, self._in_rotation = np.empty(3), np.empty((3, 3))
        # constants of the Tick built from the buffer (read once here, not per tick)
        self._m, self._state_size = prog.m, prog.state_size
        self._cond_on = options.safety.cond_threshold > 0
        self._rotary = geometry.is_rotary
        # p_d(t), ṗ_d(t) of the tick: where the compiled tick reads them
        pin = self._v["pin"]
        self._pd, self._vd = pin[K.PIN_PD:K.PIN_VD], pin[K.PIN_VD:K.PIN_SIZE]
        self._started = False
        self._warned = False  # a refused or failed tick warns once per controller
        self._last: Tick | None = None
        self._t: float | None = None  # the last tick's time (None: no tick yet)
        self._solved: _Solved | None = None  # the last tick's answer, when solved in Python

    # ------------------------------------------------------------------ what it is
    # The geometry and the path are laid into the compiled buffer once, at construction:
    # read-only, so that the buffer cannot silently disagree with them.
    @property
    def geometry(self) -> Geometry:
        return self._geometry

    @property
    def trajectory(self) -> Trajectory | None:
        """The shorthand's path; with a task stack, its first task's position path (None
        when it has none)."""
        return self._trajectory

    @property
    def stack(self) -> list[Task]:
        """Every task of this controller, in row order (the shorthand: its position task
        with a zero velocity)."""
        if self._stack is not None:
            return list(self._stack)
        return [PositionTask(np.zeros(3), offset=self.offset)]

    @property
    def solver(self) -> str:
        """The registered solver's name."""
        return self._entry.name

    @property
    def options(self) -> ControllerOptions:
        """The settings it was built with (the gains in force: :attr:`gain`,
        :attr:`orientation_gain`)."""
        return self._options

    @property
    def gain(self) -> float:
        """``K`` (1/s) of the shorthand's position task, in force (:meth:`set_gain`)."""
        return self._gain

    @property
    def orientation_gain(self) -> float:
        """``k`` (1/s) of the orientation hold, in force (:meth:`set_orientation_gain`)."""
        return self._orientation_gain

    @property
    def tol(self) -> float:
        """The KKT tolerance as the solver meets it: ``options.network.tol ×
        geometry.length_unit`` (rig units per second)."""
        return float(self._v["fopt"][L.F_TOL])

    @property
    def L1(self) -> np.ndarray:
        """Λ1 of eq (23a) as the QP weighs it (``length_scale`` applied)."""
        return self._program.L1

    @property
    def L2(self) -> np.ndarray:
        """Λ2 of eq (23a)."""
        return self._program.L2

    @property
    def compiled(self) -> bool:
        """Whether each tick's QP is assembled by the compiled tick: every task and limit has
        its compiled form (:meth:`Task.compiled_form`, :meth:`Limit.affine`). With a
        solver that has a compiled tick (``"dnn"``, the neural ones) the whole tick is then
        one compiled call; otherwise the rows are stacked in Python every tick, into the
        same buffer, and solved alike (``docs/extending.md`` for the cost). :attr:`reason`
        says what keeps a tick from being one compiled call."""
        return self._program.assembled

    @property
    def reason(self) -> str:
        """Why a tick is not one compiled call ("" when it is): the first task without a
        compiled form, limit without an affine one, or a solver called from Python."""
        return self._program.reason

    @property
    def packed(self) -> PackedController:
        """The packed buffers (read-only views; see :class:`PackedController`)."""
        ws, iw = self._ws.view(), self._iw.view()
        ws.flags.writeable = False
        iw.flags.writeable = False
        return PackedController(ws, iw, self._fast, self._program.reason)

    @property
    def crank_margins(self) -> np.ndarray | None:
        """A rotary rig's crank margins ``|n̂_iᵀ w_i'|`` (6,) at the last tick's measured pose
        (``docs/rotary.md``: 0 where a crank and its rod line up with the shaft axis, where
        ``J_a`` blows up), as the tick computed them with ``J_a``; ``None`` for prismatic
        legs."""
        if not self.geometry.is_rotary:
            return None
        return self._v["act"][K.ACT_MARGIN:K.ACT_MARGIN + 6].copy()

    @property
    def state(self) -> np.ndarray | None:
        """The network state ``[λ1, λ2, μ]`` kept between ticks (``None`` before the first);
        a compiled neural solver's last multipliers (its own state, the warm start, is
        ``last.solution.state``)."""
        return self._v["x"].copy() if self._started else None

    # ------------------------------------------------------------------ changed between ticks
    def set_leg_speed(self, leg: int, eta: float) -> None:
        """From now on, leg ``leg``'s speed bound is ``eta`` (m/s; 0 = the leg is locked):
        what a drive reports for a failed or slowed leg. Changes the first
        :class:`LegSpeedLimit` among the limits (whatever the others are)."""
        if isinstance(leg, bool) or not isinstance(leg, (int, np.integer)) or not 0 <= leg <= 5:
            raise ValueError(f"leg: expected a leg index 0..5, got {leg!r}")
        if not (np.isfinite(eta) and eta >= 0):
            raise ValueError(f"eta: expected a non-negative speed (m/s), got {eta!r}")
        index, speed_eta = self._program.speed, self._speed_eta
        if index is None or speed_eta is None:
            raise ValueError("set_leg_speed: the controller has no LegSpeedLimit among its "
                             "limits")
        speed_eta[leg] = eta
        if self._program.python_limits is None:  # the compiled rows
            self._v["b0"][self._v["speed_rows"][leg]] = eta
        self._v["tick_state"][K.D_LIMITS] = 1.0  # the next tick checks feasibility first
        # Python's limit rows (and build_qp's): the same box rows with the bounds in force (a
        # LegSpeedLimit's are positive; a locked leg's is 0).
        B = self.limits[index].matrices(self.geometry, self.geometry.home())[0]
        self._qp_limits[index] = LinearLimit(B, np.concatenate([speed_eta, speed_eta]))
        # the clipping box: the bounds in force of every LegSpeedLimit (a raised bound too:
        # a leg unlocked or sped up again)
        self.box = np.min([speed_eta, *(np.asarray(lim.eta) for i, lim in enumerate(self.limits)
                                        if isinstance(lim, LegSpeedLimit) and i != index)],
                          axis=0)

    def set_gain(self, gain: float) -> None:
        """From the next tick on, ``K`` (1/s) of ``α = ṗ_d + K (p_d − p)`` is ``gain``."""
        if not (np.isfinite(gain) and gain >= 0):
            raise ValueError(f"gain: expected a non-negative number, got {gain!r}")
        self._gain = float(gain)
        self._v["fopt"][L.F_GAIN] = self._gain

    def set_orientation_gain(self, gain: float, reference: np.ndarray | None = None) -> None:
        """From the next tick on, the preferred rotation rate is ``−k log(R R_refᵀ)`` with
        ``k = gain`` (1/s; note 9 of ``docs/paper-notes.md``), and ``R_ref = reference``
        when one is given (a rotation matrix; else the one in force)."""
        if not (np.isfinite(gain) and gain >= 0):
            raise ValueError(f"orientation_gain: expected a non-negative number, got {gain!r}")
        if reference is not None:
            self._v["Rref"][:] = Pose(np.zeros(3), reference).rotation  # validated here
            self._ref_pending = False
        self._orientation_gain = float(gain)
        self._v["fopt"][L.F_ORIENT] = self._orientation_gain

    def hold_reference(self, task: int, position: np.ndarray | None = None,
                       rotation: np.ndarray | None = None) -> None:
        """From the next tick on, task ``task`` (its index in :attr:`stack`) holds the point
        ``position`` (its path a :class:`~stewart_dnn.paths.Point`) and the rotation
        ``rotation`` (its rotation path a :class:`~stewart_dnn.paths.FixedRotation`; a
        pointing task's direction: ``u_d = R a'``). The constants of those paths are
        rewritten in the compiled task program, which the tick reads: a reference steered
        between ticks (``stewart-dnn live``), with nothing else of the tick changed."""
        if not self._program.programmed:
            raise ValueError("task: this controller has no compiled task program (a stack "
                             "of built-in tasks on compiled paths has one)")
        prog = self._v["tasks"]
        n = int(prog[K.TP_COUNT])
        if not (isinstance(task, (int, np.integer)) and 0 <= task < n):
            raise ValueError(f"task: expected an index in [0, {n}), got {task!r}")
        o = K.TP_HEAD
        for _ in range(int(task)):
            o += int(prog[o + K.TK_LEN])
        kind, end = prog[o + K.TK_KIND], o + int(prog[o + K.TK_LEN])
        blocks, b = [], o + K.TK_CODE  # each path's code: [length, code...]
        while b < end and kind != K.TASK_LINEAR:
            blocks.append(b + 1)
            b += 1 + int(prog[b])
        pos = None if kind == K.TASK_ORIENTATION or not blocks else blocks[0]
        rot = (blocks[0] if kind == K.TASK_ORIENTATION else blocks[1]
               if kind in (K.TASK_POSE, K.TASK_POINTING) else None)
        writes = []
        if position is not None:
            if pos is None or prog[pos] != K.PATH_POINT:
                raise ValueError(f"position: task {task}'s position path is not a fixed "
                                 "point (paths.Point)")
            p = np.asarray(position, dtype=np.float64)
            if p.shape != (3,) or not np.all(np.isfinite(p)):
                raise ValueError(f"position: expected a finite 3-vector, got {position!r}")
            writes.append((pos + 1, p))
        if rotation is not None:
            if rot is None or prog[rot] != K.ROT_CONST:
                raise ValueError(f"rotation: task {task}'s rotation path is not a fixed "
                                 "rotation (paths.FixedRotation)")
            writes.append((rot + 1, Pose(np.zeros(3), rotation).rotation.ravel()))
        for at, values in writes:  # validated all first: a bad one changes nothing
            prog[at:at + values.size] = values

    def set_previous_command(self, tau: np.ndarray) -> None:
        """The command the rig was sent last, ``τ_prev`` (6,) of the limits whose bounds
        move with it (:class:`~stewart_dnn.limits.ActuatorAccelerationLimit`): the
        controller's own last command unless the caller sent another (a supervisor's zero
        on a stale state). The last :class:`Tick` keeps its command."""
        prev = _as_array(tau, (6,), "tau")
        if not np.all(np.isfinite(prev)):
            raise ValueError(f"tau: expected finite rates, got {tau!r}")
        _ = self.last  # built from the buffers before they change
        self._tau[:] = prev

    def replace(self, *, tasks: Trajectory | Task | Sequence[Task] | None = None,
                limits: Limit | Sequence[Limit] | None = None) -> Controller:
        """A new controller of the same geometry, solver, gains in force, offset, options
        and solver options, with ``tasks`` and ``limits`` in place of this one's (None:
        this one's); its warm state fresh."""
        own: Trajectory | list[Task] | None = self._stack if self._stack is not None else \
            self._trajectory
        assert own is not None  # the shorthand's path, or the stack
        new = Controller(self.geometry, own if tasks is None else tasks,
                         self.limits if limits is None else limits, self.solver,
                         gain=self._gain, offset=self.offset, options=self._options,
                         solver_options=self.solver_options)
        new.set_orientation_gain(self._orientation_gain)
        return new

    def reset(self) -> None:
        """Forget the network state (the next tick starts from zero, like the paper)."""
        for name in ("x", "x_rel", "tick_state", "neural"):
            self._v[name][:] = 0.0
        self._started = False
        self._last = None
        self._t = None
        self._solved = None

    # ------------------------------------------------------------------ the QP of a tick
    def task_velocity(self, t: float, pose: Pose) -> np.ndarray:
        """``α = ṗ_d(t) + K (p_d(t) − p)`` for the end-effector point."""
        if self._trajectory is None:
            raise ValueError("task_velocity: this controller's stack follows no position path")
        pd, vd = self._trajectory(t)
        return vd + self._gain * (pd - pose.transform(self.offset))

    def build_qp(self, t: float, pose: Pose) -> RedundancyQP:
        """The (validated) QP of eq (23) this controller solves at ``t`` and ``pose``."""
        if self._stack is None:
            tasks: list[Task] = [PositionTask(self.task_velocity(t, pose), offset=self.offset)]
        else:  # each task's rows at this time
            tasks = [LinearTask(*task.rows_at(t, pose)) for task in self._stack]
        pref = self._v["pose_rate_ref"]  # this tick's, where every path leaves it
        K.preferred_rate_into(np.ascontiguousarray(pose.rotation), self._v["Rref"],
                              self._orientation_gain, pref)
        limits: list[Limit] = self._qp_limits
        if self._program.previous:  # the rows at the previous command (b + P τ_prev)
            B, b = stack_limits(limits, self.geometry, pose)
            K.previous_command_into(self._v["P"], self._tau, b)
            limits = [LinearLimit(B, b)]
        return RedundancyQP.build(self.geometry, pose, tasks, limits, self.L1,
                                  self.L2, pose_rate_ref=pref.copy())

    # ------------------------------------------------------------------ ticks
    def step(self, t: float, pose: Pose) -> np.ndarray:
        """One tick at time ``t`` (s) with measured ``pose``: the leg-rate command (6,), m/s."""
        if not isinstance(pose, Pose):
            raise ValueError(f"pose: expected a Pose, got {type(pose).__name__}")
        tau = self.step_arrays(t, pose.position, pose.rotation).copy()
        _ = self.last  # the Tick is built once, now, from this tick's buffers
        return tau

    def step_arrays(self, t: float, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """One tick from arrays: ``position`` (3,), ``rotation`` (3, 3) of the measured pose.

        Returns the command ``τ`` (6,) in the controller's own buffer: it is overwritten by
        the next tick (copy it to keep it). With the network (or a neural solver), tasks and
        limits of compiled forms (every built-in one), the whole tick is one compiled call
        that allocates nothing.

        Arrays of any dtype and layout are converted here (a wrong shape or type is a
        ValueError). Values that are no pose — a position not finite or farther than
        :func:`~stewart_dnn.controller.reach_bound` from the base, a rotation not finite or
        not a rotation (to ``pose.ORTHO_TOL``, det +1), a time not finite — are refused: the
        tick's status is ``"invalid_input"``; a solve whose state or answer is not finite is
        ``"failed"``. Either way the command is zero (every leg holds), the warm state is
        discarded, so the next good tick is solved afresh, and a warning is given (once per
        controller).
        """
        # (the checks are ordered cheapest first: this is the per-tick path; an array of
        # another dtype or layout would compile the tick once more)
        if not (type(position) is np.ndarray and position.dtype is _F64
                and position.shape == (3,) and position.flags.c_contiguous):
            position = _as_array(position, (3,), "position")
        if not (type(rotation) is np.ndarray and rotation.dtype is _F64
                and rotation.shape == (3, 3) and rotation.flags.c_contiguous):
            rotation = _as_array(rotation, (3, 3), "rotation")
        # read-only arrays (a Pose's) are another type to numba: the tick is compiled for
        # both arrays read-only (`stewart-dnn compile` does it) or both writable; a mix
        # is made writable in the controller's own buffers rather than compiled a third time
        if position.flags.writeable is not rotation.flags.writeable:
            position, rotation = _writable(position, self._in_position), \
                _writable(rotation, self._in_rotation)
        if not (type(t) is float and t - t == 0.0):  # a finite float: one compiled signature
            t = _as_time(t)  # NaN and inf are the tick's to refuse
        path = self._program.path
        if path is not None and t - t == 0.0:  # a shorthand's path evaluated in Python
            path.at_into(t, self._pd, self._vd)
        self._last = None
        self._solved = None
        self._t = t
        if not self._started and self._ref_pending and np.all(np.isfinite(rotation)):
            self._v["Rref"][:] = rotation  # hold the rotation the controller starts from
        if self._fast:
            guard = self._tick_packed(self._ws, self._iw, t, position, rotation)
        else:
            guard = K.prepare_packed(self._ws, self._iw, t, position, rotation)
            if not guard:
                guard = self._python_tick(t, position, rotation)
        if guard:
            self._refused(guard, t, position, rotation)
        else:
            self._started = True
        return self._tau

    def _python_tick(self, t: float, position: np.ndarray, rotation: np.ndarray) -> int:
        """The rest of a tick whose QP the compiled code did not wholly assemble or whose
        solver it does not run: the rows of Python's tasks and limits into the buffer, then
        the compiled solve (the same as the fast tick's), or the registry entry's solver.
        Returns a GUARD_* code."""
        prog, v = self._program, self._v
        if prog.python_tasks is not None or prog.python_limits is not None:
            pose = Pose(position, rotation)
            if prog.python_tasks is not None:
                _write_task_rows(prog.python_tasks, t, pose, v["A2"], v["alpha"])
            if prog.python_limits is not None:
                self._write_limit_rows(pose)
        if self._solve is not None:
            return self._solve(self._ws, self._iw)
        qp = RedundancyQP.assembled(v["J"], v["A2"], v["alpha"], v["B"], v["b"], self.L1,
                                    self.L2, v["pose_rate_ref"])
        sol = self._entry.fn(qp, **self._call_options)
        if not (np.all(np.isfinite(sol.tau)) and np.all(np.isfinite(sol.pose_rate))
                and (sol.state is None or np.all(np.isfinite(sol.state)))):
            K.safe_stop(self._ws, self._iw, K.TICK_FAILED, float(sol.iterations))
            return K.GUARD_STATE
        tau = self._tau
        tau[:] = sol.tau
        clip = float(K.clip_to_rows(np.ascontiguousarray(sol.tau), v["B"], v["b"],
                                    v["rowleg"], tau))
        self._solved = _Solved(sol, qp, clip)
        return K.GUARD_OK

    def _write_limit_rows(self, pose: Pose) -> None:
        """The limits' rows at ``pose`` (eq 22), stacked in Python into ``B``, ``b``, with
        their box legs and the network's constants of ``B``."""
        v = self._v
        B, b = stack_limits(self._qp_limits, self.geometry, pose)
        if B.shape[0] != self._program.k:
            raise ValueError(f"limits: {B.shape[0]} rows at this pose, {self._program.k} at "
                             "the home pose: a limit's rows must keep their number")
        v["B"][:] = B
        v["b"][:] = b
        if self._program.previous:
            K.previous_command_into(v["P"], self._tau, v["b"])
        v["rowleg"][:] = box_rows(B)
        K.network_constants_into(np.ascontiguousarray(B, dtype=np.float64), v["W2"],
                                 6 + self._program.m, v["M_limits"], v["gram_limits"])

    def _refused(self, guard: int, t: float, position: np.ndarray, rotation: np.ndarray
                 ) -> None:
        """Warn (once per controller) of a tick that was refused or failed (``guard``, a
        ``_kernels.GUARD_*`` code), naming what was wrong."""
        if self._warned:
            return
        self._warned = True
        status = "failed" if guard == K.GUARD_STATE else "invalid_input"
        reason = self._guard_reason(guard, position, rotation)
        warnings.warn(f"Controller: the tick at t = {t!r} s {reason}: its "
                      f"command is zero (every leg holds) and the network state was reset "
                      f"(status {status!r}). Warned once per controller: later such ticks "
                      "are reported in their status (Controller.last.status; the metrics' "
                      "invalid_input_ticks, failed_ticks)", RuntimeWarning, stacklevel=3)

    def _guard_reason(self, guard: int, position: np.ndarray, rotation: np.ndarray) -> str:
        """What a ``_kernels.GUARD_*`` code found wrong, with the values, for the warning."""
        with np.printoptions(precision=4):
            if guard == K.GUARD_TIME:
                return "was refused: t is not a finite time"
            if guard == K.GUARD_POSITION:
                return (f"was refused: the measured position {position} has NaN or infinite "
                        "entries")
            if guard == K.GUARD_FAR:
                return (f"was refused: the measured position {position} is "
                        f"{math.hypot(*position):.3g} m from the base's origin, beyond "
                        f"{reach_bound(self.geometry):.3g} m ({REACH_FACTOR:g}× the "
                        "platform's reach): no pose of this platform")
            if guard == K.GUARD_ROTATION:
                return "was refused: the measured rotation has NaN or infinite entries"
            if guard == K.GUARD_NOT_ROTATION:
                err = float(np.max(np.abs(rotation.T @ rotation - np.eye(3))))
                return (f"was refused: the measured rotation is not a rotation (max |RᵀR − I| "
                        f"= {err:.3g}, tolerance {ORTHO_TOL:g}; det R = "
                        f"{np.linalg.det(rotation):.3g})")
            if guard == K.GUARD_REFERENCE:
                return (f"was refused: the desired point p_d(t) = {self._pd}, ṗ_d(t) = "
                        f"{self._vd} is not finite")
        return ("failed: the network's state or answer became NaN or infinite, or beyond "
                f"{K.STATE_BOUND:g} in size")

    # ------------------------------------------------------------------ what a tick did
    @property
    def last_status(self) -> str | None:
        """The last tick's status (``"optimal"``, ``"relaxed"``, ``"max_iter"``, ...) without
        building :attr:`last` (no copies: cheap enough to read every tick); ``None`` before
        the first tick."""
        if self._t is None:
            return None
        if self._solved is not None:  # a solver called from Python: its solution says
            return self._solved.solution.status
        return TICK_STATUS[int(self._v["out"][K.O_STATUS])]

    @property
    def last(self) -> Tick | None:
        """What the last tick did (built on first access, then kept)."""
        if self._last is None and self._t is not None:
            self._last = self._build_tick(self._t)
        return self._last

    def _buffer_solution(self) -> Solution:
        """The answer the compiled solve wrote into the buffer, as a :class:`Solution`."""
        v, m = self._v, self._m
        out = v["out"].tolist()  # one conversion: the scalars below are Python numbers
        status = TICK_STATUS[int(out[K.O_STATUS])]
        # one private copy of the state; the multipliers are views of it (never of the buffer)
        x = (v["x_rel"] if status in ("relaxed", "inaccurate") else v["x"]).copy()
        kkt = dict(zip(KKT_KEYS, v["kkt"].tolist(), strict=True))
        kkt["max"] = out[K.O_KKT]
        # a neural solver's multipliers are in x, its own state in "neural"
        state = v["neural"][:self._state_size].copy() if self._neural else x
        return Solution(v["tau_solver"].copy(), v["pose_rate"].copy(), x[:6], x[6:6 + m],
                        x[6 + m:], status, int(out[K.O_ITER]), out[K.O_KKT], self.solver, kkt,
                        state, out[K.O_TASK])

    def _build_tick(self, t: float) -> Tick:
        v = self._v
        solved = self._solved
        qp: RedundancyQP | None = None
        if solved is not None:
            sol, qp, clip, cond = solved.solution, solved.qp, solved.clip, np.nan
            reset = False
        else:
            sol = self._buffer_solution()
            out = v["out"].tolist()
            clip = out[K.O_CLIP]
            if sol.status in ("invalid_input", "failed"):  # no QP solved: no gap, no cond
                return Tick(t, v["tau"].copy(), sol, clip, np.nan, sol.status,
                            sol.task_residual, np.nan)
            cond = out[K.O_COND] if self._cond_on else np.nan
            reset = bool(out[K.O_RESET])
        margin = float(np.min(v["act"][K.ACT_MARGIN:K.ACT_MARGIN + 6])) if self._rotary \
            else np.nan
        gap = np.nan
        if self.compare_exact:
            if qp is None:
                qp = RedundancyQP.assembled(v["J"].copy(), v["A2"].copy(), v["alpha"].copy(),
                                            v["B"], v["b"].copy(), self.L1, self.L2,
                                            v["pose_rate_ref"].copy())
            ex = solve_exact(qp, solver=self._options.exact_solver,
                             rho=self._options.safety.rho)
            gap = float(np.max(np.abs(sol.tau - ex.tau))) if ex.status in (
                "optimal", "relaxed") else np.inf
        return Tick(t, v["tau"].copy(), sol, clip, gap, sol.status, sol.task_residual, cond,
                    margin, reset)


def _write_task_rows(tasks: Sequence[Task], t: float, pose: Pose, A2: np.ndarray,
                     alpha: np.ndarray) -> None:
    """Every task's rows at ``t`` and ``pose`` (:meth:`Task.rows_at`), stacked into ``A2``,
    ``α`` in order; as many as at the home pose."""
    row = 0
    for task in tasks:
        rows, rhs = task.rows_at(t, pose)
        n = rows.shape[0]
        if row + n > A2.shape[0]:
            break
        A2[row:row + n] = rows
        alpha[row:row + n] = rhs
        row += n
    if row != A2.shape[0]:
        raise ValueError(f"tasks: the stack gave {row + n} rows at t = {t}, {A2.shape[0]} at "
                         "the home pose: a task's rows must keep their number")


def _as_time(t: Any) -> float:
    if not isinstance(t, (str, bytes)):
        try:
            return float(t)
        except (TypeError, ValueError, OverflowError):  # 10**400: no float
            pass
    raise ValueError(f"t: expected a time (s), got {t!r}")


def _writable(a: np.ndarray, buffer: np.ndarray) -> np.ndarray:
    """``a`` itself when writable, else ``a`` copied into ``buffer`` (of its shape)."""
    if a.flags.writeable:
        return a
    buffer[...] = a
    return buffer


def _as_array(value: object, shape: tuple[int, ...], key: str) -> np.ndarray:
    try:
        arr = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{key}: expected numbers of shape {shape}, got {value!r}") from None
    if arr.shape != shape:
        raise ValueError(f"{key}: expected shape {shape}, got {arr.shape}")
    return arr
