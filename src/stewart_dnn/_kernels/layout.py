"""Every buffer segment, option slot, status code and scratch size of the kernels, declared once."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from .jit import _jit, _jit_inline
from .trajectories import TRAJ_SIZE

# Status codes shared with the Python side (simulate.py maps them to messages).
RUN_OK = 0
RUN_STROKE = 1  # a leg command would leave the stroke
RUN_FK = 2  # forward kinematics found no pose for the legs' lengths
RUN_SINGULAR = 3  # a leg reached zero length


# Float scratch of :func:`forward_kinematics_work` (its pivots are an int64 view of 6 of them).
FK_WORK = 216


@_jit
def step_size_work(n):
    """Size of the float scratch of :func:`tick_step_size` for a state of size ``n``."""
    d = min(n, 12)
    return 3 * d * d + 5 * d


@_jit
def solve_unclamped_work(n):
    """Size of the float scratch :func:`_solve_unclamped` needs for a state of size ``n``."""
    return 2 * n * n + 6 * n


@_jit
def polish_memo_size(n, n_free):
    """Size of the bool ``memo`` that makes :func:`equilibrium_into` resumable."""
    return 2 + 3 * (n - n_free) + n


@_jit
def equilibrium_work(n, n_free):
    """Size of the float scratch of :func:`equilibrium_into` (its flags, when it is given
    no ``memo``, are a bool view of the last floats)."""
    return 2 * n + solve_unclamped_work(n) + (polish_memo_size(n, n_free) + 7) // 8


TICK_OPTIMAL = 0
TICK_RELAXED = 1
TICK_MAX_ITER = 2
# A tick with no answer: the command is zero and the warm state is discarded (safe_stop).
TICK_INVALID_INPUT = 3  # its inputs are no pose or no time (a GUARD_* code says which)
TICK_FAILED = 4  # its solve left the network's state or answer non-finite (GUARD_STATE)
# A penalty network (SOLVER_PENALTY, SOLVER_KENNEDY_CHUA) at its own rest point, ‖∇E_σ‖∞ ≤
# tol: an answer O(1/σ) from the optimum, its KKT residual of eq (24) above tol.
TICK_APPROXIMATE = 5
# A relaxed tick (note 8) whose KKT residual is within what double precision allows at its
# multipliers' size (relaxed_tolerance) but above RELAXED_TOL_FACTOR × tol: the relaxed QP solved as
# well as it can be, not to its tolerance. Handled as a relaxed tick, reported apart.
TICK_INACCURATE = 6

# What a tick found wrong (the tick returns it; 0: nothing). Inputs, checked before any
# work (input_guard): t not finite; the measured position not finite, or farther from the
# base's origin than fopt[F_REACH]; the measured rotation not finite, or not a rotation
# (|RᵀR − I| above fopt[F_ORTHO_TOL], or det < 0); p_d, ṗ_d not finite. Then its own state
# and answer after the solve (x, x_rel, π̇ and the solver's τ).
GUARD_OK = 0
GUARD_TIME = 1
GUARD_POSITION = 2
GUARD_FAR = 3
GUARD_ROTATION = 4
GUARD_NOT_ROTATION = 5
GUARD_REFERENCE = 6
GUARD_STATE = 7


# fopt, iopt, tick_state, out: the small option and state vectors of a controller tick
# (F_REACH, F_ORTHO_TOL: the bounds of input_guard)
# (F_SIGMA: the penalty networks' σ, Kennedy–Chua's gain s; I_SOLVER: a SOLVER_* kind)
F_GAIN, F_TOL, F_RHO, F_COND, F_ORIENT, F_REACH, F_ORTHO_TOL, F_SIGMA = 0, 1, 2, 3, 4, 5, 6, 7
F_SIZE = 8
# (I_PREVIOUS: 1 when some limit's bounds move with the previous command, the P segment)
I_MAX_ITER, I_CHECK, I_POLISH, I_DETECT, I_PROBE, I_SOLVER, I_PREVIOUS = 0, 1, 2, 3, 4, 5, 6
I_SIZE = 7

# Which network the compiled tick runs (iopt[I_SOLVER]): the paper's dual network (eq 33,
# :func:`network_solve`), or one of the neural solvers of ``docs/neural-solvers.md``
# (:func:`~stewart_dnn._kernels.neural.neural_solve`), warm-started from the ``neural``
# segment.
SOLVER_DNN, SOLVER_PENALTY, SOLVER_KENNEDY_CHUA, SOLVER_LVI, SOLVER_SDNN = 0, 1, 2, 3, 4


# tick_state: the step bound (an upper bound of λ_max of M), whether the last tick was relaxed,
# the last extreme eigenvalues of JᵀJ (warm starts of cond(J)), whether the limits changed
# since the last tick (a fault: the next tick takes the certificate first), the power vector
D_LMAX, D_RELAXED, D_CMAX, D_CMIN, D_LIMITS, D_VEC = 0, 1, 2, 3, 4, 5
D_SIZE = D_VEC + 12
# (O_RESET: 1 when the tick found its warm state implausible and reset it, network_solve)
O_ITER, O_KKT, O_CLIP, O_STATUS, O_TASK, O_COND, O_RESET = 0, 1, 2, 3, 4, 5, 6
O_SIZE = 7


@_jit
def active_set_work(n):
    """Size of the float scratch of :func:`active_set_into` (its working set is a bool view
    of the last floats)."""
    return n + solve_unclamped_work(n) + (n + 7) // 8


@_jit
def relaxed_equilibrium_work(n, n_free):
    """Size of the float scratch of :func:`relaxed_equilibrium_into`."""
    return n + max(active_set_work(n), RELAXED_PRIMAL_WORK, equilibrium_work(n, n_free))


# its scratch: the system and its vectors for d = 6 + 6 active rows at most, then 12 pivots
RELAXED_PRIMAL_WORK = 2 * 12 * 12 + 4 * 12 + 12 + 12
# Scratch of :func:`box_task_certificate`, in order: the box's bounds lo, hi (6 each), Jᵀ
# and W (6 × 6 each), T (3 × 6), Gs (6 × 3), rhs and col (6 each), q (3), the pivots (6, an
# int64 view) and the generators' lengths (6).
CERT_LO = 0
CERT_HI = CERT_LO + 6
CERT_JT = CERT_HI + 6
CERT_W = CERT_JT + 36
CERT_T = CERT_W + 36
CERT_GS = CERT_T + 18
CERT_RHS = CERT_GS + 18
CERT_COL = CERT_RHS + 6
CERT_Q = CERT_COL + 6
CERT_PIV = CERT_Q + 3
CERT_GLEN = CERT_PIV + 6
CERT_WORK = CERT_GLEN + 6
# Scratch of :func:`speed_capability_into`, in order: three zeros (the task's p, p_d, ṗ_d),
# A2 (3 × 6), α (3), Jᵀ and W (6 × 6 each), C (3 × 6), a row (6), the pivots (6, an int64
# view).
CAP_Z3 = 0
CAP_A2 = CAP_Z3 + 3
CAP_ALPHA = CAP_A2 + 18
CAP_JT = CAP_ALPHA + 3
CAP_W = CAP_JT + 36
CAP_C = CAP_W + 36
CAP_ROW = CAP_C + 18
CAP_PIV = CAP_ROW + 6
CAPABILITY_WORK = CAP_PIV + 6
# Scratch of the certificate for a task of any number m ≤ 6 of rows
# (:func:`certificate._box_task_certificate_rows`), in order: Jᵀ and W (6 × 6 each), T (m ×
# 6), Gs (6 × m), rhs, col, q, the generators' lengths, a normal (6 each), a minor (5 × 5),
# the pivots (6, an int64 view).
CERTM_JT = CERT_LO + 12
CERTM_W = CERTM_JT + 36
CERTM_T = CERTM_W + 36
CERTM_GS = CERTM_T + 36
CERTM_RHS = CERTM_GS + 36
CERTM_COL = CERTM_RHS + 6
CERTM_Q = CERTM_COL + 6
CERTM_GLEN = CERTM_Q + 6
CERTM_N = CERTM_GLEN + 6
CERTM_MINOR = CERTM_N + 6
CERTM_PIV = CERTM_MINOR + 25
CERTM_WORK = CERTM_PIV + 6
# Scratch of :func:`_condition_warm`: JᵀJ (6 × 6), its tridiagonal form d (6) and e (5),
# two vectors (6 each).
CONDITION_WORK = 36 + 6 + 5 + 6 + 6


@_jit
def network_solve_work(n, n_free):
    """Size of the float scratch of :func:`network_solve`."""
    return 2 * n + (polish_memo_size(n, n_free) + 7) // 8 + max(
        equilibrium_work(n, n_free), relaxed_equilibrium_work(n, n_free), CERT_WORK,
        CERTM_WORK)


# Scratch of :func:`~stewart_dnn._kernels.neural.penalty_step_size`: H and a copy (12 × 12
# each), the eigenvalue's 4 × 12.
PENALTY_STEP_WORK = 2 * 144 + 48


@_jit
def lvi_work(n):
    """Floats of scratch :func:`~stewart_dnn._kernels.neural.lvi_step_size` needs for
    ``n = 18 + m + k`` states (its run, ``3 n``, fits in it)."""
    return 3 * n * n + 7 * n


@_jit
def sdnn_work(m):
    """Floats of scratch :func:`~stewart_dnn._kernels.neural.sdnn_matrices_into` needs for a
    task of ``m`` rows."""
    ne = 6 + m
    return 36 + 36 + 144 + ne * 12 + 2 * ne * ne + 24 + 2 * ne


@_jit
def sdnn_matrices_size(m, k):
    """Floats of the simplified dual network's matrices (:data:`~stewart_dnn._kernels.
    neural.SDNNMatrices`: PE, s, Ms, qs, Y, ys) for ``m`` task and ``k`` limit rows."""
    return 12 * k + 12 + k * k + k + (6 + m) * k + 6 + m


def neural_state_size(m: int, k: int) -> int:
    """Entries of the ``neural`` segment: the largest state of the neural solvers (the LVI
    network's ``18 + m + k``; the penalty networks' is 12, the simplified dual network's
    ``k``)."""
    return 18 + m + k


def neural_tick_work(kind: int, m: int, k: int) -> int:
    """Floats of the ``neural_work`` segment for solver ``kind`` (SOLVER_*): the scratch of
    :func:`~stewart_dnn._kernels.neural.neural_solve` (none for the dual network)."""
    if kind in (SOLVER_PENALTY, SOLVER_KENNEDY_CHUA):
        return 12 + PENALTY_STEP_WORK  # the gradient, then the step's scratch
    if kind == SOLVER_LVI:
        return int(lvi_work(neural_state_size(m, k)))
    if kind == SOLVER_SDNN:  # its matrices, the direction (k), then the scratch
        return int(sdnn_matrices_size(m, k)) + k + max(int(sdnn_work(m)), k * k + 4 * k)
    return 0


@_jit
def tick_work(n, n_free):
    """Size of the float scratch of :func:`controller_tick` (its steps use it in turn)."""
    return max(network_solve_work(n, n_free), 6 * n_free, step_size_work(n), CONDITION_WORK)


# An actuation's parameters (``_kernels.actuation``, one float row ``act``): its kind, then
# for a rotary one (6-RSS) the shaft points s_i, the zero-angle crank directions u_i and
# v_i = a_i × u_i (a_i the unit shaft axis), the crank lengths h_i and rod lengths d_i, the
# branch σ_i = ±1 of the inverse kinematics, then what its kernels write: the singularity
# margin |n̂_iᵀ w_i'(θ_i)| of each leg at the last evaluation, the crank tips c_i(θ_i) and
# the rod lengths that forward kinematics reads (docs/rotary.md).
ACT_PRISMATIC = 0
ACT_ROTARY = 1
ACT_KIND = 0
ACT_S = 1
ACT_U = ACT_S + 18
ACT_V = ACT_U + 18
ACT_H = ACT_V + 18
ACT_D = ACT_H + 6
ACT_BRANCH = ACT_D + 6
ACT_MARGIN = ACT_BRANCH + 6
ACT_C = ACT_MARGIN + 6
ACT_L = ACT_C + 18
ACT_SIZE = ACT_L + 6


PLANT_STEP_WORK = 18 + FK_WORK


# Layout of a kinematic plant's buffer (``plants.kinematic``): base and platform points, leg
# lengths, leg caps, the pose (position, then the rotation row by row), stroke, FK tolerance,
# the scratch of a step.
PLANT_A = 0
PLANT_BP = PLANT_A + 18
PLANT_R = PLANT_BP + 18
PLANT_CAP = PLANT_R + 6
PLANT_P = PLANT_CAP + 6  # a pose (POSE_*)
PLANT_LO = PLANT_P + 12
PLANT_HI = PLANT_LO + 1
PLANT_TOL = PLANT_HI + 1
PLANT_WORK = PLANT_TOL + 1
PLANT_ACT = PLANT_WORK + PLANT_STEP_WORK  # the actuation (ACT_*)
PLANT_SIZE = PLANT_ACT + ACT_SIZE
PLANT_FK_ITER = 50


# Layout of the running metrics ``acc`` (one row per platform).
ACC_ERR_MAX = 0
ACC_ERR_SQ = 1
ACC_ERR_MAX_AFTER = 2
ACC_ERR_FINAL = 3
ACC_TAU_SOLVER_MAX = 4
ACC_TAU_SENT_MAX = 5
ACC_ENERGY = 6
ACC_OBJ_PREV = 7
ACC_CLIPPED = 8
ACC_CLIP_MAX = 9
ACC_KKT_MAX = 10
ACC_ITER_SUM = 11
ACC_ITER_MAX = 12
ACC_TICKS = 13
ACC_AFTER_ANY = 14
ACC_ERR_MAX_SETTLE = 15
ACC_RELAXED = 16
ACC_MAX_ITER_TICKS = 17
ACC_TASK_MAX = 18
ACC_COND_MAX = 19
ACC_SINGULAR = 20
ACC_INVALID_INPUT = 21
ACC_FAILED = 22
# a task stack's angles (rad; metrics.py: degrees): its first orientation or pose task's
# |log(R_d Rᵀ)|, its first pointing task's axis angle, over the run and after the transient
ACC_ORIENT_MAX, ACC_ORIENT_AFTER, ACC_AXIS_MAX, ACC_AXIS_AFTER = 24, 25, 26, 27
ACC_INACCURATE = 28  # TICK_INACCURATE ticks
ACC_STATE_RESETS = 29  # ticks whose warm state was reset as implausible (O_RESET)
# a loop call's scratch (a task's error, the origin, its angles and their work), zeroed at
# each call: here rather than allocated, so that a run of many calls allocates nothing
ACC_SCRATCH = 30
ACC_SCRATCH_SIZE = 20
ACC_SIZE = ACC_SCRATCH + ACC_SCRATCH_SIZE
# The metrics' windows (s): errors after the transient, and after settling (metrics.py).
TRANSIENT_S = 0.1
SETTLE_S = 0.3
CLIP_ROUNDOFF = 1e-12  # metrics.CLIP_ROUNDOFF


# A leg shorter than this has no direction: the Jacobian row of eq (17) divides by r_i. In
# the geometry's length_unit (Geometry.length_unit): 1e-9 m for a metre-sized rig.
MIN_LEG_LENGTH = 1e-9


# A pose in a buffer: the position (3), then the rotation row by row (9).
POSE_P, POSE_R = 0, 3
POSE_SIZE = POSE_R + 9


# The controller's constants, warm states and scratch live in one float64 buffer ``ws`` whose
# layout is in the int64 array ``iw`` (built by :func:`controller_layout`): one call per
# tick then unboxes two arrays instead of thirty-odd, which is most of a tick's Python
# overhead, and a compiled loop runs the same tick on the same buffer. Each segment is
# declared once, below, in buffer order: its constant (its index, SEG_*), its name and its
# shape as a function of the buffer's sizes (:class:`SegmentSizes`); SEGMENTS, the offsets
# in ``iw`` and :func:`segment_shapes` are generated from these declarations.
class SegmentSizes(NamedTuple):
    """What a segment's shape depends on: ``k`` limit rows, ``m`` task rows, the network
    state's ``n = 6 + m + k``, a task program of ``program`` floats, a neural solver's
    scratch of ``neural_work`` floats."""

    k: int
    m: int
    n: int
    program: int
    neural_work: int


_SHAPES: list[Callable[[SegmentSizes], tuple[int, ...]]] = []
_NAMES: list[str] = []


def _segment(name: str, shape: Callable[[SegmentSizes], tuple[int, ...]]) -> int:
    """Declare the next segment of the buffer: its index."""
    _NAMES.append(name)
    _SHAPES.append(shape)
    return len(_NAMES) - 1


# Constants: base and platform points, the end-effector offset, Λ1, Λ2, their inverse
# factors, the limits B τ ≤ b0 + S r + P τ_prev (eq 22; τ_prev the previous command, in
# the ``tau`` segment when a tick starts) and each row's box leg, the float options.
SEG_A = _segment("a", lambda d: (6, 3))
SEG_B_PRIME = _segment("b_prime", lambda d: (6, 3))
SEG_OFFSET = _segment("offset", lambda d: (3,))
SEG_L1 = _segment("L1", lambda d: (6, 6))
SEG_L2 = _segment("L2", lambda d: (6, 6))
SEG_W1 = _segment("W1", lambda d: (6, 6))
SEG_W2 = _segment("W2", lambda d: (6, 6))
SEG_B = _segment("B", lambda d: (d.k, 6))
SEG_B0 = _segment("b0", lambda d: (d.k,))
SEG_S = _segment("S", lambda d: (d.k, 6))
SEG_P = _segment("P", lambda d: (d.k, 6))
SEG_ROWLEG = _segment("rowleg", lambda d: (d.k,))
SEG_FOPT = _segment("fopt", lambda d: (F_SIZE,))
# Warm states: the network's state and relaxed state, ``tick_state`` (D_*).
SEG_X = _segment("x", lambda d: (d.n,))
SEG_X_REL = _segment("x_rel", lambda d: (d.n,))
SEG_TICK_STATE = _segment("tick_state", lambda d: (D_SIZE,))
# Per tick: A1 = J (eq 19), the leg lengths at the measured pose, the task A2, α (eq 20),
# the bounds b (SEG_BOUND: SEG_B is the matrix B), the network's M, c, G, gram (eq 33), the
# outputs π̇, τ of the solver and the command τ, the KKT residuals, the ``out`` values (O_*).
SEG_J = _segment("J", lambda d: (6, 6))
SEG_R = _segment("r", lambda d: (6,))
SEG_A2 = _segment("A2", lambda d: (d.m, 6))
SEG_ALPHA = _segment("alpha", lambda d: (d.m,))
SEG_BOUND = _segment("b", lambda d: (d.k,))
SEG_M = _segment("M", lambda d: (d.n, d.n))
SEG_C = _segment("c", lambda d: (d.n,))
SEG_G = _segment("G", lambda d: (6, d.n))
SEG_GRAM = _segment("gram", lambda d: (12, 12))
SEG_POSE_RATE = _segment("pose_rate", lambda d: (6,))
SEG_TAU_SOLVER = _segment("tau_solver", lambda d: (6,))
SEG_TAU = _segment("tau", lambda d: (6,))
SEG_KKT = _segment("kkt", lambda d: (7,))
SEG_OUT = _segment("out", lambda d: (O_SIZE,))
# The network's constants of the limits (M_limits, gram_limits), the tick's inputs ``pin``
# (PIN_*), the reference rotation and preferred rate of note 9, the trajectory (TRAJ_*),
# the scratch of :func:`tick_work`.
SEG_M_LIMITS = _segment("M_limits", lambda d: (d.n, d.n))
SEG_GRAM_LIMITS = _segment("gram_limits", lambda d: (6, 6))
SEG_PIN = _segment("pin", lambda d: (PIN_SIZE,))
SEG_RREF = _segment("Rref", lambda d: (3, 3))
SEG_POSE_RATE_REF = _segment("pose_rate_ref", lambda d: (6,))
SEG_TRAJ = _segment("traj", lambda d: (TRAJ_SIZE,))
SEG_WORK = _segment("work", lambda d: (int(tick_work(d.n, 6 + d.m)),))
# The actuation (ACT_*: prismatic, or a rotary one whose J_a and servo angles take the
# place of A1 and r); the task program (TP_*: empty for the position task on ``traj``, the
# controller's shorthand); the state of a neural solver (SOLVER_*, sized for the largest,
# :func:`neural_state_size`; its first entries: the state's size) and its scratch
# (:func:`neural_tick_work`; empty for the dual network).
SEG_ACT = _segment("act", lambda d: (ACT_SIZE,))
SEG_TASKS = _segment("tasks", lambda d: (d.program,))
SEG_NEURAL = _segment("neural", lambda d: (neural_state_size(d.m, d.k),))
SEG_NEURAL_WORK = _segment("neural_work", lambda d: (d.neural_work,))
#: The segments' names, in buffer order (segment ``j`` is the one SEG_* = j declares).
SEGMENTS = tuple(_NAMES)

# pin: the measured pose (POSE_*), then p_d and ṗ_d of the tick.
PIN_POSE = 0
PIN_PD = PIN_POSE + POSE_SIZE
PIN_VD = PIN_PD + 3
PIN_SIZE = PIN_VD + 3

# iw: the number of limit rows k; where each segment starts (segment j is
# ``ws[iw[IW_SEG + j]:iw[IW_SEG + j + 1]]``), then the buffer's end; the integer options
# (I_*); the number of task rows m; the rows of ``b0`` that bound each leg's speed (the
# first LegSpeedLimit's, leg by leg: its upper then its lower row; -1 without one), which a
# fault rewrites.
IW_K = 0
IW_SEG = 1
IW_END = IW_SEG + len(SEGMENTS)
IW_IOPT = IW_END + 1
IW_M = IW_IOPT + I_SIZE
IW_SPEED_ROWS = IW_M + 1
IW_SIZE = IW_SPEED_ROWS + 6 * 2


def segment_shapes(k: int, m: int = 3, program: int = 0, neural_work: int = 0
                   ) -> dict[str, tuple[int, ...]]:
    """Shape of each segment of the packed buffer for ``k`` limit rows, ``m`` task rows, a
    task program of ``program`` floats (0: the position task on ``traj``) and a neural
    solver's scratch of ``neural_work`` floats (:func:`neural_tick_work`)."""
    sizes = SegmentSizes(k, m, 6 + m + k, program, neural_work)
    return {name: shape(sizes) for name, shape in zip(SEGMENTS, _SHAPES, strict=True)}


def controller_layout(k: int, m: int = 3, program: int = 0, neural_work: int = 0
                      ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """A zeroed packed controller buffer ``ws`` for ``k`` limit rows, ``m`` task rows, a
    task program of ``program`` floats and a neural solver's scratch of ``neural_work``
    floats, its layout ``iw`` (the segments' offsets and end; options zero — the solver
    SOLVER_DNN —, no speed rows) and :func:`segment_views` of the two."""
    shapes = segment_shapes(k, m, program, neural_work)
    iw = np.zeros(IW_SIZE, dtype=np.int64)
    iw[IW_K] = k
    iw[IW_M] = m
    iw[IW_SEG + 1:IW_END + 1] = np.cumsum([math.prod(shapes[name]) for name in SEGMENTS])
    iw[IW_SPEED_ROWS:IW_SIZE] = -1
    ws = np.zeros(int(iw[IW_END]))
    return ws, iw, segment_views(ws, iw)


def segment_views(ws: np.ndarray, iw: np.ndarray) -> dict[str, np.ndarray]:
    """Every segment of ``ws`` by name (shaped as :func:`segment_shapes`), and the integer
    options ``"iopt"`` (I_*) and ``"speed_rows"`` (6, 2) of ``iw``, as views."""
    program = int(iw[IW_SEG + SEG_TASKS + 1] - iw[IW_SEG + SEG_TASKS])
    neural_work = int(iw[IW_SEG + SEG_NEURAL_WORK + 1] - iw[IW_SEG + SEG_NEURAL_WORK])
    shapes = segment_shapes(int(iw[IW_K]), int(iw[IW_M]), program, neural_work)
    views = {name: ws[iw[IW_SEG + j]:iw[IW_SEG + j + 1]].reshape(shapes[name])
             for j, name in enumerate(SEGMENTS)}
    views["iopt"] = iw[IW_IOPT:IW_IOPT + I_SIZE]
    views["speed_rows"] = iw[IW_SPEED_ROWS:IW_SIZE].reshape(6, 2)
    return views


@_jit_inline
def segment(ws, iw, j):
    """Segment ``j`` (SEG_*) of the packed buffer ``ws`` whose layout is ``iw``."""
    return ws[iw[IW_SEG + j]:iw[IW_SEG + j + 1]]


# A compiled loop's faults (one row each): the tick it takes effect, the leg, its new speed
# bound (0: locked). A batch pads with tick -1. A row whose leg is FAULT_GLITCH is a sensor
# glitch instead: at its tick the controller reads the position (v, v, v), v = FAULT_ETA
# (the plant does not move there; how tests and soaks inject one into the compiled loop).
FAULT_TICK, FAULT_LEG, FAULT_ETA = 0, 1, 2
FAULT_SIZE = 3
FAULT_GLITCH = -1

# One recorded tick of a compiled loop (a row of ``rec``): the measured pose (POSE_*), the
# plant's leg lengths, the command τ, the solver's τ, the objective (eq 23a), the ``out``
# values (O_*), then the network state reported (6 + 3 + k; a batch pads to the largest).
REC_POSE = 0
REC_R = REC_POSE + POSE_SIZE
REC_TAU = REC_R + 6
REC_TAU_SOLVER = REC_TAU + 6
REC_OBJECTIVE = REC_TAU_SOLVER + 6
REC_OUT = REC_OBJECTIVE + 1
REC_X = REC_OUT + O_SIZE
# the fixed columns by the name of the series they hold: (first column, shape of a tick's)
REC_FIELDS = {"p": (REC_POSE + POSE_P, (3,)), "R": (REC_POSE + POSE_R, (3, 3)),
              "r": (REC_R, (6,)), "tau": (REC_TAU, (6,)), "tau_solver": (REC_TAU_SOLVER, (6,)),
              "objective": (REC_OBJECTIVE, ()), "out": (REC_OUT, (O_SIZE,))}

# A batch's per-platform integers (one row each): its RUN_* status (it runs while RUN_OK)
# and the ticks it has done.
BATCH_STATUS, BATCH_TICKS = 0, 1
BATCH_SIZE = 2


# The task program (segment "tasks"; empty for the controller's shorthand, the position task
# on ``traj``): the time of this tick and the number of tasks, then one record per task.
TP_T, TP_COUNT = 0, 1
TP_HEAD = 2
# A task's reference at this tick (what its paths give): p_d, ṗ_d (3 each), R_d (9, row by
# row), ω_d (3), the desired direction u_d of an axis and its rate u̇_d (3 each).
REF_P, REF_V, REF_R, REF_W, REF_U, REF_UD = 0, 3, 6, 15, 18, 21
REF_SIZE = 24
# A task record: its kind (TASK_*), rows, length (floats, the record's own), first row in
# A2, gains (1/s: of the position, of the rotation or axis), its point e' and axis a' in the
# platform frame, a unit vector b' ⊥ a' (the axis rows' basis, b' and a' × b', turned with
# the platform), the reference (REF_*), then the kind's code: its paths' codes, each
# preceded by its length (``tasks.py``: what each kind holds).
TK_KIND, TK_ROWS, TK_LEN, TK_ROW0, TK_GAIN, TK_GAIN_R = 0, 1, 2, 3, 4, 5
TK_POINT = 6
TK_AXIS = TK_POINT + 3
TK_B1 = TK_AXIS + 3
TK_REF = TK_B1 + 3
TK_CODE = TK_REF + REF_SIZE
TASK_POSITION, TASK_ORIENTATION, TASK_POSE, TASK_POINTING, TASK_HEIGHT, TASK_LINEAR = \
    1, 2, 3, 4, 5, 6
# Scratch of :func:`task_program_into` (the rotation paths' and the orientation error's).
TASK_WORK = 48
