"""A sampled velocity-level controller: task feedback plus a QP solver, state kept between ticks.

Each :meth:`Controller.step` reads the measured pose, builds the QP of eq (23) at that pose
with the position task ``α = ṗ_d + K (p_d − p)`` (or the controller's task stack:
``docs/tasks.md``), solves it, and returns the leg-rate
command ``τ`` to hold until the next tick. With ``solver="dnn"`` the network of eq (33) is
advanced from its previous state (warm start) until its KKT residual is below ``tol`` or
``max_iter`` Euler steps are spent. The command is clipped to the leg-speed box
``|τ_i| ≤ η_i`` of the :class:`~stewart_dnn.limits.LegSpeedLimit` limits, so it never leaves
it; every clip is recorded.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from . import _kernels as K
from ._kernels.layout import F_GAIN, F_ORIENT
from .geometry import Geometry
from .limits import LegSpeedLimit, Limit, LinearLimit, affine_rows, box_rows, check_limits
from .paths import path_code
from .pose import _ORTHO_TOL, Pose
from .qp import KKT_KEYS, RHO, RedundancyQP, Solution
from .solvers import METHODS, NEURAL, solve, solver_entry
from .solvers.dnn import DETECT_ITER, PROBE_ITER, DualNeuralNetwork, inverse_factor
from .solvers.exact import solve_exact
from .solvers.neural import NETWORKS, default_options
from .tasks import (
    LinearTask,
    PositionTask,
    Task,
    check_stack,
    check_tasks,
    compiled_stack,
    task_program,
)
from .trajectories import Trajectory, curve_code

__all__ = ["Controller", "Tick", "PackedController", "RHO", "DETECT_ITER", "PROBE_ITER",
           "COND_THRESHOLD", "TICK_STATUS", "length_scaled_weight", "METRE_SCALE",
           "REACH_FACTOR"]

# Jacobian condition number above which a tick is marked near-singular: past it a leg-rate
# error of 1e-9 m/s (the KKT tolerance) can mean a pose-rate error of 1e-3.
COND_THRESHOLD = 1e6
# A tick's status by its code (``_kernels.TICK_*``): solved, relaxed (note 8), out of steps;
# refused, its inputs no pose or no time; failed, its state or answer not finite (these two
# send a zero command and discard the warm state, docs/robustness.md); a penalty network at
# its own rest point, O(1/σ) from the optimum (docs/neural-solvers.md).
TICK_STATUS = ("optimal", "relaxed", "max_iter", "invalid_input", "failed", "approximate")
# The networks the compiled tick runs (``iopt[I_SOLVER]``): the paper's and the neural
# solvers of docs/neural-solvers.md; "exact", "pinv" and registered solvers tick in Python.
_COMPILED_SOLVERS = {"dnn": K.SOLVER_DNN, "penalty": K.SOLVER_PENALTY,
                     "kennedy_chua": K.SOLVER_KENNEDY_CHUA, "lvi": K.SOLVER_LVI,
                     "sdnn": K.SOLVER_SDNN}
# What the controller's own arguments set for every solver (tol, max_iter) or keeps itself
# (the warm state): not solver options.
_OWN_OPTIONS = ("state0", "tol", "max_iter")
# A measured position farther from the base's origin than this many times the platform's
# reach (:func:`reach_bound`) is no pose of it: a sensor glitch, an uninitialised buffer.
REACH_FACTOR = 1e3


@dataclass(frozen=True)
class Tick:
    """What one controller tick did."""

    t: float
    tau: np.ndarray  # command sent (after clipping)
    solution: Solution  # the solver's answer (before clipping)
    clip: float  # max amount by which the solver's τ left the box (0 if inside)
    gap_to_exact: float  # max |τ − τ_exact| of this tick's QP (nan unless compare_exact)
    # "optimal", "relaxed" (task not met: see task_residual), "max_iter"; "invalid_input"
    # (the inputs are no pose or time) and "failed" (non-finite state): τ = 0, state reset
    status: str = "optimal"
    task_residual: float = 0.0  # ‖A2 π̇ − α‖ (m/s) of the command's QP solution
    cond: float = float("nan")  # condition number of the Jacobian at the measured pose
    # a rotary rig's smallest crank margin |n̂ᵀw'| at the measured pose (docs/rotary.md;
    # 0: a crank singular), NaN for prismatic legs and ticks that solved nothing
    crank_margin: float = float("nan")


@dataclass(frozen=True)
class PackedController:
    """A controller's packed buffers, read-only views of the live ones: what a compiled loop
    copies to run the controller's ticks itself (``simulate``, ``simulate_batch``).

    ``ws`` is the float buffer (segments ``_kernels.SEGMENTS``), ``iw`` its layout, integer
    options and fault rows (``_kernels.IW_*``); ``compiled`` says whether
    :func:`~stewart_dnn._kernels.tick.controller_tick` runs this controller's ticks (the network,
    compiled tasks, affine limits), i.e. whether a compiled loop may run it.
    """

    ws: np.ndarray
    iw: np.ndarray
    compiled: bool

    @property
    def k(self) -> int:
        """The number of limit rows (the network state has ``6 + m + k`` entries)."""
        return int(self.iw[K.IW_K])

    @property
    def m(self) -> int:
        """The number of task rows (3 for the position task of the paper)."""
        return int(self.iw[K.IW_M])

    def segment(self, name: str) -> np.ndarray:
        """The segment ``name`` (one of ``_kernels.SEGMENTS``), shaped, read-only."""
        return K.segment_views(self.ws, self.iw)[name]


#: Sizes (``Geometry.size``, the largest attachment radius, m) within which the paper's
#: identity weight Λ1 = I is used without a warning. Λ1 = I weighs a rotation rate ω as the
#: linear speed it gives 1 m from the axis; on a rig of size s the weight that means the same
#: is s² (``length_scale = s``), so outside this range the default misweighs the rotation
#: more than 100-fold, one way or the other. The paper's circle scaled by 3000 (identity
#: weights) runs out of network steps on 177 of its 2001 ticks, by 10⁴ on 1887; scaled by
#: 0.01 or 100 it tracks, but solves another problem (relative errors 8.3794e-6 and
#: 8.3637e-6 where the paper's run has 8.3676e-6).
METRE_SCALE = (0.1, 10.0)


def length_scaled_weight(L1: np.ndarray | None, length_scale: float | None) -> np.ndarray:
    """The weight Λ1 of eq (23a) with the characteristic length ``L = length_scale``:
    ``S Λ1 S`` with ``S = diag(1, 1, 1, L, L, L)`` (``Λ1 = I`` when ``L1`` is None), i.e.
    the rotational block times ``L²`` and the coupling blocks times ``L``.

    ``½ π̇ᵀ (S Λ1 S) π̇ = ½ (v, Lω)ᵀ Λ1 (v, Lω)``: the objective weighs a rotation rate ``ω``
    as the linear speed ``L ω`` it gives at distance ``L``, so ``L1`` is a weight on two
    speeds of one unit and the problem is the same in any unit of length (the rig in mm
    with ``L`` in mm is the rig in m with ``L`` in m). ``length_scale`` None: ``L1`` as
    given (``I`` if None), the paper's weights (``docs/library.md``, "Units").
    """
    W = np.eye(6) if L1 is None else np.array(L1, dtype=np.float64)
    if length_scale is not None:
        S = np.array([1.0, 1.0, 1.0, length_scale, length_scale, length_scale])
        W = S[:, None] * W * S[None, :]
    return W


def warn_if_unit_dependent(geometry: Geometry, L1: np.ndarray | None,
                           length_scale: float | None) -> None:
    """Warn when the paper's identity weights meet a rig whose size is outside
    :data:`METRE_SCALE`: the objective then depends on the unit of length. Issued from this
    one line, so Python shows it once per geometry however many controllers and scenarios
    ask."""
    lo, hi = METRE_SCALE
    if L1 is None and length_scale is None and not lo <= geometry.size <= hi:
        warnings.warn(
            f"Λ1 = I on a platform of size {geometry.size:.3g} (its largest attachment radius, "
            f"outside METRE_SCALE = {lo:g}..{hi:g}): Λ1 = I weighs a rotation rate as the speed "
            "it gives one unit of length from the axis, so the problem changes with the unit "
            f"and the network may run out of steps; set length_scale (e.g. {geometry.size:.3g};"
            " [controller] length_scale in a scenario) or L1", UserWarning, stacklevel=1)


# The default weights Λ1 = Λ2 = I, validated once for every controller that uses them.
_F64 = np.dtype(np.float64)  # the one native float64 dtype: `is` is the cheapest check
_tick_packed = K.controller_tick_packed
_neural_tick_packed = K.neural_tick_packed  # the neural solvers' tick, compiled apart
_IDENTITY = RedundancyQP(np.eye(6), np.eye(3, 6), np.zeros(3), np.zeros((0, 6)), np.zeros(0))


@functools.lru_cache(maxsize=64)
def _inverse_factor(weight: bytes) -> np.ndarray:
    """:func:`~stewart_dnn.solvers.dnn.inverse_factor` of a validated 6×6 weight, by its
    bytes: controllers built by the thousand (batches, sweeps) mostly share their weights."""
    W = inverse_factor(np.frombuffer(weight, dtype=np.float64).reshape(6, 6))
    W.setflags(write=False)
    return W


class Controller:
    """Per-tick redundancy resolution for a position reference or a task stack.

    Parameters
    ----------
    geometry, trajectory
        The platform, and what it must do: the desired end-effector path ``p_d(t)`` (a
        :class:`~stewart_dnn.trajectories.Trajectory`: the shorthand for a position task
        on it, with ``gain`` and ``offset``), or a task stack (a
        :class:`~stewart_dnn.tasks.Task` or a list of them, e.g.
        ``[PoseTask(PoseSamples.from_csv(...), gain=20)]``; ``docs/tasks.md``). A stack's
        rows (at most 6, independent: checked here at the home pose) are stacked in order;
        built-in tasks on compiled paths are evaluated inside the compiled tick.
    limits
        Limits of eq (22), e.g. ``[LegSpeedLimit(0.25)]``.
    solver
        ``"dnn"`` (eq 33, warm-started), ``"exact"`` (qpsolvers), ``"pinv"`` (baseline), or
        a neural solver of ``docs/neural-solvers.md`` (``"penalty"``, ``"kennedy_chua"``,
        ``"lvi"``, ``"sdnn"``, warm-started like the network).
    gain
        ``K`` (1/s) of ``α = ṗ_d + K (p_d − p)``; 0 is the paper's open loop.
    tasks
        Extra tasks stacked below the position task (or the stack; the total must stay ≤ 6
        independent rows).
        Tasks and limits are :class:`~stewart_dnn.tasks.Task` and
        :class:`~stewart_dnn.limits.Limit` objects; whether the tick runs compiled follows
        from their declared compiled forms (see :attr:`compiled`).
    offset
        End-effector point in the platform frame (default the origin, as in Sec. VII-A).
    eps, tol, max_iter
        Network ``ε`` (s), KKT tolerance per tick and Euler-step budget per tick. ``tol``
        is in the geometry's ``length_unit`` per second, like every length tolerance: the
        residuals of eq (24) are speeds, whose round-off grows with the rig's unit, so the
        solver stops at ``tol × geometry.length_unit`` (the attribute :attr:`tol`; 1e-9 m/s
        on a metre-sized rig, 1e-6 mm/s on it in millimetres).
    polish
        Let :meth:`DualNeuralNetwork.equilibrium` solve for the rest point once the clamping
        pattern settles (default); ``False`` runs the pure dynamics.
    compare_exact
        Also solve each tick's QP exactly and record the gap (for checking the network).
    rho, detect_iter, probe_iter
        Infeasible tasks (note 8 of ``docs/paper-notes.md``): a tick whose QP the network
        has not solved within ``detect_iter`` Euler steps solves the relaxed QP (task
        penalised by ``½ρ‖A2π̇ − α‖²``) instead and reports ``"relaxed"``; while relaxed,
        each tick first tries the original QP for ``probe_iter`` steps. ``rho = 0`` turns
        the relaxation off.
    cond_threshold
        Jacobian condition number above which a tick counts as near-singular (0: not
        computed).
    L1, L2
        The weights of eq (23a), 6×6 symmetric positive definite (default ``I``, the
        paper's).
    length_scale
        The characteristic length ``L`` (m, or the rig's unit of length) that makes ``L1``
        a weight on ``(v, L ω)``: the QP's Λ1 is :func:`length_scaled_weight` of ``L1``, the
        rotational block times ``L²``. ``None`` (default) keeps ``L1`` as given, i.e. the
        paper's ``Λ1 = I``, which weighs ω as the speed 1 m from the axis; a rig whose size
        is outside :data:`METRE_SCALE` then gets a warning. A natural choice is
        ``geometry.size``; the same rig and path in any unit then give the same answers.
    solver_options
        Options of a registered solver other than the network's (e.g. ``{"sigma": 1e3}``
        for ``"penalty"``, ``docs/neural-solvers.md``).
    orientation_gain, orientation_ref
        Spend the spare degrees of freedom on holding the rotation (note 9 of
        ``docs/paper-notes.md``): the objective becomes ``½(π̇ − π̇_r)ᵀΛ1(π̇ − π̇_r) +
        ½τᵀΛ2τ`` with the preferred rate ``π̇_r = [0, −k log(R R_refᵀ)]``, ``k`` =
        ``orientation_gain`` (1/s; 0, the default, is the paper's eq 23a) and ``R_ref`` =
        ``orientation_ref`` (default: the rotation measured at the first tick). Without
        it the rotation, which the position task leaves free, wanders (velocity-level
        resolution is not repeatable).
    """

    def __init__(
        self, geometry: Geometry,
        trajectory: Trajectory | Task | Sequence[Task],
        limits: Limit | Sequence[Limit] = (),
        solver: str = "dnn",
        gain: float = 0.0,
        tasks: Sequence[Task] = (),
        offset: np.ndarray | None = None,
        L1: np.ndarray | None = None,
        L2: np.ndarray | None = None,
        eps: float = 0.01,
        tol: float = 1e-9,
        max_iter: int = 5000,
        exact_solver: str = "daqp",
        compare_exact: bool = False,
        polish: bool = True,
        rho: float = RHO,
        detect_iter: int = DETECT_ITER,
        probe_iter: int = PROBE_ITER,
        cond_threshold: float = COND_THRESHOLD,
        orientation_gain: float = 0.0,
        orientation_ref: np.ndarray | None = None,
        length_scale: float | None = None,
        solver_options: dict | None = None,
    ) -> None:
        if solver not in METHODS:
            raise ValueError(f"solver: expected one of {', '.join(METHODS)}, got {solver!r}")
        # the neural solvers of docs/neural-solvers.md (e.g. {"sigma": 1e3} for "penalty"):
        # checked once here against the solver's schema
        self.solver_options = dict(solver_options or {})
        if self.solver_options:
            solver_entry(solver).check(self.solver_options)
            own = sorted(set(self.solver_options) & set(_OWN_OPTIONS))
            if solver in NEURAL and own:
                raise ValueError(f"solver_options: {', '.join(own)} are the controller's own "
                                 "(its tol= and max_iter= arguments; the warm state is kept "
                                 "between ticks), not options of the solver")
        self._neural_state: np.ndarray | None = None
        if not (np.isfinite(gain) and gain >= 0):
            raise ValueError(f"gain: expected a non-negative number, got {gain}")
        if not (np.isfinite(eps) and eps > 0):
            raise ValueError(f"eps: expected a positive number, got {eps}")
        if not (tol > 0) or int(max_iter) < 1:
            raise ValueError(f"tol, max_iter: expected positive values, got {tol}, {max_iter}")
        for key, val in (("rho", rho), ("cond_threshold", cond_threshold),
                         ("orientation_gain", orientation_gain)):
            if not (np.isfinite(val) and val >= 0):
                raise ValueError(f"{key}: expected a non-negative number, got {val}")
        for key, val in (("detect_iter", detect_iter), ("probe_iter", probe_iter)):
            if int(val) < 1:
                raise ValueError(f"{key}: expected a positive whole number, got {val}")
        self.rho, self.cond_threshold = float(rho), float(cond_threshold)
        self.orientation_gain = float(orientation_gain)
        self._ref_pending = orientation_ref is None  # then: the first measured rotation
        self._ref0 = np.eye(3)
        if orientation_ref is not None and self.orientation_gain > 0:
            self._ref0 = Pose(np.zeros(3), orientation_ref).rotation  # validated once
        self.detect_iter, self.probe_iter = int(detect_iter), int(probe_iter)
        if not isinstance(geometry, Geometry):
            raise ValueError(f"geometry: expected a Geometry, got {type(geometry).__name__}")
        self.tasks = check_tasks(tasks)
        self._stack: list[Task] | None = None  # None: the shorthand (a position task)
        if isinstance(trajectory, Trajectory):
            self._trajectory: Trajectory | None = trajectory
        elif isinstance(trajectory, (Task, list, tuple)):
            stack = check_tasks(trajectory, "tasks")
            if not stack:
                raise ValueError("tasks: at least one task is needed")
            self._stack = [*stack, *self.tasks]
            first = getattr(stack[0], "path", None)
            self._trajectory = first if isinstance(first, Trajectory) else None
        else:
            raise ValueError(f"trajectory: expected a Trajectory or a task stack, got "
                             f"{type(trajectory).__name__}")
        self._geometry = geometry
        self.limits = check_limits(limits)
        self.solver = solver
        self.gain = float(gain)
        self.offset = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
        # Validated (symmetric positive definite) once, here, and factorised once.
        if length_scale is not None:
            if not (np.isfinite(length_scale) and length_scale > 0):
                raise ValueError(f"length_scale: expected a positive length, got "
                                 f"{length_scale!r}")
            length_scale = float(length_scale)
            L1 = length_scaled_weight(L1, length_scale)
        else:
            warn_if_unit_dependent(geometry, L1, None)
        self.length_scale = length_scale
        self.L1, self.L2 = L1, L2  # L1 as the QP weighs it (length_scale applied)
        if L1 is None and L2 is None:
            self._L1, self._L2 = _IDENTITY.L1, _IDENTITY.L2
        else:
            ref = RedundancyQP(np.eye(6), np.eye(3, 6), np.zeros(3), np.zeros((0, 6)),
                               np.zeros(0), L1, L2)
            self._L1, self._L2 = ref.L1, ref.L2
        self.eps, self.max_iter = float(eps), int(max_iter)
        self.tol = float(tol) * geometry.length_unit  # as the solver meets it (rig units)
        self.exact_solver = exact_solver
        self.compare_exact = compare_exact
        self.polish = polish
        etas = [np.asarray(lim.eta) for lim in self.limits if isinstance(lim, LegSpeedLimit)]
        self.box = np.min(etas, axis=0) if etas else None
        self._pack()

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
        with a zero velocity, then the extra tasks)."""
        if self._stack is not None:
            return list(self._stack)
        return [PositionTask(np.zeros(3), offset=self.offset), *self.tasks]

    # ------------------------------------------------------------------ set-up
    def _pack(self) -> None:
        """Lay out the constants, the warm states and the scratch in one buffer (see
        :func:`stewart_dnn._kernels.layout.controller_layout`)."""
        aff = affine_rows(self.limits, self.geometry)
        # The compiled tick handles the task stacks of tasks.compiled_stack (the shorthand's
        # position task on its trajectory, or built-in tasks on compiled paths, as a task
        # program) and limits of the form B τ ≤ b0 + S r, as each declares; anything else
        # is stacked in Python per tick.
        stack = self.stack
        # the shorthand alone is three independent rows: no check (batches build thousands)
        m = 3 if self._stack is None and not self.tasks else check_stack(stack,
                                                                         self.geometry.home())
        forms = compiled_stack(stack)
        records: list[np.ndarray] | None = None  # None: no program (the shorthand alone)
        if forms is not None and forms[0].record is None and len(forms) > 1:
            # the shorthand with extra tasks: its position task as a record on its path
            code = path_code(self._trajectory) if self._trajectory is not None else None
            if code is None:
                forms = None
            else:
                own = PositionTask(self._trajectory, gain=self.gain, offset=self.offset)
                records = [own.record, *(f.record for f in forms[1:]
                                         if f.record is not None)]
        elif forms is not None and forms[0].record is not None:
            records = [f.record for f in forms if f.record is not None]
        self._packed = aff is not None and forms is not None
        B, b0, S = aff if aff is not None else (np.zeros((0, 6)), np.zeros(0), np.zeros((0, 6)))
        k = B.shape[0]
        program = task_program(records) if records else np.zeros(0)
        kind = _COMPILED_SOLVERS.get(self.solver, K.SOLVER_DNN)
        ws, iw, views = K.controller_layout(k, m, program.size, K.neural_tick_work(kind, m, k))
        views["tasks"][:] = program
        self._programmed = program.size > 0
        views["iopt"][:] = (self.max_iter, 10, int(bool(self.polish)), self.detect_iter,
                            self.probe_iter, kind)
        g = self.geometry
        views["a"][:] = g.base_points
        views["b_prime"][:] = g.platform_points
        views["act"][:] = g.packed_actuation  # how a pose becomes J_a and q (docs/rotary.md)
        views["offset"][:] = self.offset
        views["L1"][:] = self._L1
        views["L2"][:] = self._L2
        views["W1"][:] = _inverse_factor(np.asarray(self._L1, dtype=np.float64).tobytes())
        views["W2"][:] = _inverse_factor(np.asarray(self._L2, dtype=np.float64).tobytes())
        views["B"][:] = B
        views["b0"][:] = b0
        views["S"][:] = S
        views["rowleg"][:] = box_rows(B)
        K.network_constants_into(np.ascontiguousarray(B, dtype=np.float64), views["W2"], 6 + m,
                                 views["M_limits"], views["gram_limits"])
        # the penalty networks' σ (Kennedy–Chua's gain s): the option, else the default
        sigma = self.solver_options.get("sigma", default_options(self.solver).get("sigma", 0.0))
        views["fopt"][:] = (self.gain, self.tol, self.rho, self.cond_threshold,
                            self.orientation_gain, reach_bound(g), _ORTHO_TOL, sigma)
        views["Rref"][:] = self._ref0
        traj = self.trajectory
        built_in = curve_code(traj)
        # a task stack evaluates its own references (a program), or is stacked in Python
        self._traj_compiled = built_in is not None or self._stack is not None
        if built_in is not None and self._stack is None:
            # a built-in path: the compiled tick evaluates it itself
            views["traj"][:] = built_in
        # the first LegSpeedLimit, for faults that change one leg's bound: its index, the
        # limit, its bounds in force (None: there is none), and its rows in the compiled
        # limits (a view of iw: -1 for none)
        self._speed = next(((i, lim, np.array(lim.eta)) for i, lim in enumerate(self.limits)
                            if isinstance(lim, LegSpeedLimit)), None)
        self._qp_limits = list(self.limits)  # what the per-tick Python path stacks
        self._speed_rows = views["speed_rows"]
        row = 0
        for lim in self.limits:
            rows = lim.affine(g) if aff is not None else None  # all affine when aff is
            n_rows = rows[0].shape[0] if rows is not None else 0
            if isinstance(lim, LegSpeedLimit):
                self._speed_rows[:, 0] = row + np.arange(6)
                self._speed_rows[:, 1] = row + 6 + np.arange(6)
                break
            row += n_rows
        self._ws, self._iw, self._v = ws, iw, views
        # the whole tick in one call: the network's or a neural solver's (iopt[I_SOLVER])
        self._fast = self._packed and self.solver in _COMPILED_SOLVERS
        # a neural solver's compiled tick (iopt[I_SOLVER]) and the size of its own state
        self._neural = self._fast and kind != K.SOLVER_DNN
        self._neural_size = NETWORKS[self.solver].size(m, k) if self._neural else 0
        self._tau = views["tau"]
        self._k = k
        self._m = m
        # the shorthand's path, read per tick only when there is one (not with a stack)
        self._path = cast(Trajectory, self._trajectory)
        # p_d(t), ṗ_d(t) of the tick: where the compiled tick reads them
        self._pd, self._vd = views["pin"][K.PIN_PD:K.PIN_VD], views["pin"][K.PIN_VD:K.PIN_SIZE]
        self._started = False
        self._warned = False  # a refused or failed tick warns once per controller
        self._last: Tick | None = None
        self._tick: tuple | None = None

    @property
    def packed(self) -> PackedController:
        """The packed buffers (read-only views; see :class:`PackedController`)."""
        ws, iw = self._ws.view(), self._iw.view()
        ws.flags.writeable = False
        iw.flags.writeable = False
        return PackedController(ws, iw, self._fast)

    def set_leg_speed(self, leg: int, eta: float) -> None:
        """From now on, leg ``leg``'s speed bound is ``eta`` (m/s; 0 = the leg is locked):
        what a drive reports for a failed or slowed leg. Changes the first
        :class:`LegSpeedLimit` among the limits (whatever the others are)."""
        if isinstance(leg, bool) or not isinstance(leg, (int, np.integer)) or not 0 <= leg <= 5:
            raise ValueError(f"leg: expected a leg index 0..5, got {leg!r}")
        if not (np.isfinite(eta) and eta >= 0):
            raise ValueError(f"eta: expected a non-negative speed (m/s), got {eta!r}")
        if self._speed is None:
            raise ValueError("set_leg_speed: the controller has no LegSpeedLimit among its "
                             "limits")
        index, speed_limit, speed_eta = self._speed
        speed_eta[leg] = eta
        if self._packed:
            self._v["b0"][self._speed_rows[leg]] = eta
            self._v["tick_state"][K.D_LIMITS] = 1.0  # the next tick checks feasibility first
        # The Python path (and build_qp) stacks the limits every tick: there, the same box
        # rows with the bounds in force (a LegSpeedLimit's are positive; a locked leg's is 0).
        B = speed_limit.affine(self.geometry)[0]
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
        self.gain = float(gain)
        self._v["fopt"][F_GAIN] = self.gain

    def set_orientation_gain(self, gain: float, reference: np.ndarray | None = None) -> None:
        """From the next tick on, the preferred rotation rate is ``−k log(R R_refᵀ)`` with
        ``k = gain`` (1/s; note 9 of ``docs/paper-notes.md``), and ``R_ref = reference``
        when one is given (a rotation matrix; else the one in force)."""
        if not (np.isfinite(gain) and gain >= 0):
            raise ValueError(f"orientation_gain: expected a non-negative number, got {gain!r}")
        if reference is not None:
            self._v["Rref"][:] = Pose(np.zeros(3), reference).rotation  # validated here
            self._ref_pending = False
        self.orientation_gain = float(gain)
        self._v["fopt"][F_ORIENT] = self.orientation_gain

    def hold_reference(self, task: int, position: np.ndarray | None = None,
                       rotation: np.ndarray | None = None) -> None:
        """From the next tick on, task ``task`` (its index in :attr:`stack`) holds the point
        ``position`` (its path a :class:`~stewart_dnn.paths.Point`) and the rotation
        ``rotation`` (its rotation path a :class:`~stewart_dnn.paths.FixedRotation`; a
        pointing task's direction: ``u_d = R a'``). The constants of those paths are
        rewritten in the compiled task program, which the tick reads: a reference steered
        between ticks (``stewart-dnn live``), with nothing else of the tick changed."""
        if not self._programmed:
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

    @property
    def last_status(self) -> str | None:
        """The last tick's status (``"optimal"``, ``"relaxed"``, ``"max_iter"``, ...) without
        building :attr:`last` (no copies: cheap enough to read every tick); ``None`` before
        the first tick."""
        if self._tick is None:
            return None
        if self._tick[1] is not None:  # the Python path: its solution says
            return self._tick[1][0].status
        return TICK_STATUS[int(self._v["out"][K.O_STATUS])]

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
    def compiled(self) -> bool:
        """Whether each tick's QP is assembled by the compiled tick: every task and limit has
        its compiled form (:meth:`Task.compiled_form`, :meth:`Limit.affine`). With
        ``solver="dnn"`` or a neural solver the whole tick is then one compiled call; otherwise
        the tasks and limits are stacked in Python every tick (see ``docs/extending.md`` for
        the cost)."""
        return self._packed

    def reset(self) -> None:
        """Forget the network state (the next tick starts from zero, like the paper)."""
        self._v["x"][:] = 0.0
        self._v["x_rel"][:] = 0.0
        self._v["tick_state"][:] = 0.0
        self._v["neural"][:] = 0.0
        self._neural_state = None
        self._started = False
        self._last = None
        self._tick = None

    @property
    def state(self) -> np.ndarray | None:
        """The network state ``[λ1, λ2, μ]`` kept between ticks (``None`` before the first);
        a compiled neural solver's last multipliers (its own state, the warm start, is
        ``last.solution.state``)."""
        return self._v["x"].copy() if self._started else None

    # ------------------------------------------------------------------ the QP of a tick
    def task_velocity(self, t: float, pose: Pose) -> np.ndarray:
        """``α = ṗ_d(t) + K (p_d(t) − p)`` for the end-effector point."""
        pd, vd = self._path(t)
        return vd + self.gain * (pd - pose.transform(self.offset))

    def build_qp(self, t: float, pose: Pose) -> RedundancyQP:
        """The (validated) QP of eq (23) this controller solves at ``t`` and ``pose``."""
        if self._stack is None:
            tasks: list[Task] = [PositionTask(self.task_velocity(t, pose), offset=self.offset),
                                 *(LinearTask(*task.rows_at(t, pose)) for task in self.tasks)]
        else:  # each task's rows at this time
            tasks = [LinearTask(*task.rows_at(t, pose)) for task in self._stack]
        pref = self._v["pose_rate_ref"]  # this tick's, where every path leaves it
        K.preferred_rate_into(np.ascontiguousarray(pose.rotation), self._v["Rref"],
                              self.orientation_gain, pref)
        return RedundancyQP.build(self.geometry, pose, tasks, self._qp_limits, self.L1, self.L2,
                                  pose_rate_ref=pref.copy())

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
        the next tick (copy it to keep it). With the network (or a neural solver), the
        position task and limits of the affine form (every built-in one), the whole tick is
        one compiled call that allocates nothing.

        Arrays of any dtype and layout are converted here (a wrong shape or type is a
        ValueError). Values that are no pose — a position not finite or farther than
        :func:`reach_bound` from the base, a rotation not finite or not a rotation (to
        ``pose._ORTHO_TOL``, det +1), a time not finite — are refused: the tick's status is
        ``"invalid_input"``; a solve whose state or answer is not finite is ``"failed"``.
        Either way the command is zero (every leg holds), the warm state is discarded, so
        the next good tick is solved afresh, and a warning is given (once per controller).
        """
        # (the checks are ordered cheapest first: this is the per-tick path; an array of
        # another dtype or layout would compile the tick once more)
        if not (type(position) is np.ndarray and position.dtype is _F64
                and position.shape == (3,) and position.flags.c_contiguous):
            position = _as_array(position, (3,), "position")
        if not (type(rotation) is np.ndarray and rotation.dtype is _F64
                and rotation.shape == (3, 3) and rotation.flags.c_contiguous):
            rotation = _as_array(rotation, (3, 3), "rotation")
        if not (type(t) is float and t - t == 0.0):  # a finite float: one compiled signature
            t = _as_time(t)  # NaN and inf are the tick's to refuse
        if not self._traj_compiled and t - t == 0.0:
            self._path.at_into(t, self._pd, self._vd)
        self._last = None
        if not self._started and self._ref_pending and np.all(np.isfinite(rotation)):
            self._v["Rref"][:] = rotation  # hold the rotation the controller starts from
        if self._fast:
            guard = (_neural_tick_packed if self._neural else _tick_packed)(
                self._ws, self._iw, t, position, rotation)
            self._tick = (t, None)
            if guard:
                self._refused(guard, t, position, rotation)
            else:
                self._started = True
            return self._tau
        if self._stack is None and self._traj_compiled and t - t == 0.0:
            self._path.at_into(t, self._pd, self._vd)
        return self._step_general(t, position, rotation)

    def _stop(self, status: int, iterations: int, guard: int, t: float, position: np.ndarray,
              rotation: np.ndarray) -> np.ndarray:
        """A tick of the Python path with no answer: what the compiled tick does then."""
        K.safe_stop(self._ws, self._iw, status, float(iterations))
        self._neural_state = None
        self._tick = (t, None)
        self._refused(guard, t, position, rotation, depth=5)
        return self._tau

    def _refused(self, guard: int, t: float, position: np.ndarray, rotation: np.ndarray,
                 depth: int = 3) -> None:
        """Warn (once per controller) of a tick that was refused or failed (``guard``, a
        ``_kernels.GUARD_*`` code), naming what was wrong; ``depth``: the caller's frame."""
        if self._warned:
            return
        self._warned = True
        status = "failed" if guard == K.GUARD_STATE else "invalid_input"
        reason = _guard_reason(guard, self, position, rotation)
        warnings.warn(f"Controller: the tick at t = {t!r} s {reason}: its "
                      f"command is zero (every leg holds) and the network state was reset "
                      f"(status {status!r}). Warned once per controller: later such ticks "
                      "are reported in their status (Controller.last.status; the metrics' "
                      "invalid_input_ticks, failed_ticks)", RuntimeWarning, stacklevel=depth)

    def _step_general(self, t: float, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        v = self._v
        fopt = v["fopt"]
        refs_ok = True
        if self._programmed and t - t == 0.0:  # its references at t, as the compiled tick
            v["tasks"][K.TP_T] = t
            refs_ok = K.task_references_into(v["tasks"], self._pd, self._vd, v["work"])
        guard = K.input_guard(position, rotation, self._pd, self._vd, fopt[K.F_REACH],
                              fopt[K.F_ORTHO_TOL]) if t - t == 0.0 else K.GUARD_TIME
        if guard == K.GUARD_OK and not refs_ok:
            guard = K.GUARD_REFERENCE
        if guard:
            return self._stop(K.TICK_INVALID_INPUT, 0, guard, t, position, rotation)
        qp: RedundancyQP
        if self._packed:
            K.assemble_packed(self._ws, self._iw, position, rotation, self._pd, self._vd)
            qp = _UncheckedQP(v["J"], v["A2"], v["alpha"], v["B"], v["b"], self._L1, self._L2,
                              v["pose_rate_ref"])
        else:
            qp = self.build_qp(t, Pose._trusted(position, rotation))
        if self.solver == "dnn":
            net = DualNeuralNetwork(qp, self.eps)
            x0 = self._v["x"] if (self._started and self._v["x"].size == net.size) else None
            x, it, _ = net.equilibrium(x0, tol=self.tol, max_iter=self.max_iter,
                                       polish=self.polish)
            sol = net.solution(x, it, self.tol)
            if x.size == self._v["x"].size:
                self._v["x"][:] = x
        elif self.solver == "exact":
            sol = solve_exact(qp, solver=self.exact_solver, rho=self.rho)
        elif self.solver in NEURAL:
            # the sampled network: warm from the last tick's state, at most max_iter Euler
            # steps to the tolerance (the state's size changes with the limit rows only)
            x0 = self._neural_state
            sol = solve(qp, self.solver, state0=x0, tol=self.tol, max_iter=self.max_iter,
                        **self.solver_options)
            if sol.state is not None and np.all(np.isfinite(sol.state)):
                self._neural_state = sol.state
        else:
            sol = solve(qp, self.solver)  # "pinv" or a registered solver
        if not (np.all(np.isfinite(sol.tau)) and np.all(np.isfinite(sol.pose_rate))
                and (sol.state is None or np.all(np.isfinite(sol.state)))):
            return self._stop(K.TICK_FAILED, sol.iterations, K.GUARD_STATE, t, position,
                              rotation)
        self._started = True
        tau_s = sol.tau
        tau = self._v["tau"]
        tau[:] = tau_s
        clip = 0.0
        if self._packed:
            clip = float(K.clip_to_rows(np.ascontiguousarray(tau_s), v["B"], v["b"],
                                        v["rowleg"], tau))
        elif self.box is not None:
            clip = float(max(0.0, np.max(np.abs(tau_s) - self.box)))
            np.clip(tau_s, -self.box, self.box, out=tau)
        self._tick = (float(t), (sol, qp, clip))
        return tau

    @property
    def last(self) -> Tick | None:
        """What the last tick did (built on first access, then kept)."""
        if self._last is None and self._tick is not None:
            self._last = self._build_tick(self._tick)
        return self._last

    def _build_tick(self, tick: tuple) -> Tick:
        t, general = tick
        v = self._v
        cond = np.nan
        if general is not None:
            sol, qp, clip = general
            task = sol.task_residual
        else:
            out = v["out"]
            status = TICK_STATUS[int(out[K.O_STATUS])]
            refused = status in ("invalid_input", "failed")  # no QP solved: no gap, no cond
            x = (v["x_rel"] if status == "relaxed" else v["x"]).copy()
            kkt = dict(zip(KKT_KEYS, (float(q) for q in v["kkt"]), strict=True))
            kkt["max"] = float(out[K.O_KKT])
            task = float(out[K.O_TASK])
            m = self._m
            # a neural solver's multipliers are in x, its own state in "neural"
            state = v["neural"][:self._neural_size].copy() if self._neural else x
            sol = Solution(v["tau_solver"].copy(), v["pose_rate"].copy(), x[:6].copy(),
                           x[6:6 + m].copy(),
                           x[6 + m:].copy(), status, int(out[K.O_ITER]), kkt["max"], self.solver,
                           kkt, state, task)
            qp, clip = None, float(out[K.O_CLIP])
            cond = float(out[K.O_COND]) if self.cond_threshold > 0 and not refused else np.nan
            if refused:
                return Tick(t, v["tau"].copy(), sol, clip, np.nan, status, task, cond)
        margin = np.nan
        if self.geometry.is_rotary and (general is None or self._packed):
            margin = float(np.min(v["act"][K.ACT_MARGIN:K.ACT_MARGIN + 6]))
        gap = np.nan
        if self.compare_exact:
            if qp is None:
                qp = _UncheckedQP(v["J"].copy(), v["A2"].copy(), v["alpha"].copy(), v["B"],
                                  v["b"].copy(), self._L1, self._L2, v["pose_rate_ref"].copy())
            ex = solve_exact(qp, solver=self.exact_solver, rho=self.rho)
            gap = float(np.max(np.abs(sol.tau - ex.tau))) if ex.status in (
                "optimal", "relaxed") else np.inf
        return Tick(t, v["tau"].copy(), sol, clip, gap, sol.status, task, cond, margin)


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


def _guard_reason(guard: int, ctrl: Controller, position: np.ndarray,
                  rotation: np.ndarray) -> str:
    """What a ``_kernels.GUARD_*`` code found wrong, with the values, for the warning."""
    with np.printoptions(precision=4):
        if guard == K.GUARD_TIME:
            return "was refused: t is not a finite time"
        if guard == K.GUARD_POSITION:
            return f"was refused: the measured position {position} has NaN or infinite entries"
        if guard == K.GUARD_FAR:
            return (f"was refused: the measured position {position} is "
                    f"{math.hypot(*position):.3g} m from the base's origin, beyond "
                    f"{reach_bound(ctrl.geometry):.3g} m ({REACH_FACTOR:g}× the platform's "
                    "reach): no pose of this platform")
        if guard == K.GUARD_ROTATION:
            return "was refused: the measured rotation has NaN or infinite entries"
        if guard == K.GUARD_NOT_ROTATION:
            err = float(np.max(np.abs(rotation.T @ rotation - np.eye(3))))
            return (f"was refused: the measured rotation is not a rotation (max |RᵀR − I| = "
                    f"{err:.3g}, tolerance {_ORTHO_TOL:g}; det R = "
                    f"{np.linalg.det(rotation):.3g})")
        if guard == K.GUARD_REFERENCE:
            return (f"was refused: the desired point p_d(t) = {ctrl._pd}, ṗ_d(t) = "
                    f"{ctrl._vd} is not finite")
    return ("failed: the network's state or answer became NaN or infinite, or beyond "
            f"{K.STATE_BOUND:g} in size")


def _as_time(t: Any) -> float:
    if not isinstance(t, (str, bytes)):
        try:
            return float(t)
        except (TypeError, ValueError):
            pass
    raise ValueError(f"t: expected a time (s), got {t!r}")


def _as_array(value: object, shape: tuple[int, ...], key: str) -> np.ndarray:
    try:
        arr = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{key}: expected numbers of shape {shape}, got {value!r}") from None
    if arr.shape != shape:
        raise ValueError(f"{key}: expected shape {shape}, got {arr.shape}")
    return arr


class _UncheckedQP(RedundancyQP):
    """A :class:`RedundancyQP` from arrays the controller assembled itself at construction-
    validated sizes: the per-tick path skips the rank and SPD checks (done once)."""

    def __init__(self, A1, A2, alpha, B, b, L1, L2, pose_rate_ref) -> None:  # noqa: D107
        for name, val in (("A1", A1), ("A2", A2), ("alpha", alpha), ("B", B), ("b", b),
                          ("L1", L1), ("L2", L2), ("pose_rate_ref", pose_rate_ref)):
            object.__setattr__(self, name, val)
