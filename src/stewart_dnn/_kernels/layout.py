"""Every buffer segment, option slot, status code and scratch size of the kernels, declared once."""

from __future__ import annotations

from .jit import _jit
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
def solve_free_work(n):
    """Size of the float scratch :func:`_solve_free` needs for a state of size ``n``."""
    return 2 * n * n + 6 * n


@_jit
def memo_size(n, n_free):
    """Size of the bool ``memo`` that makes :func:`equilibrium_into` resumable."""
    return 2 + 3 * (n - n_free) + n


@_jit
def equilibrium_work(n, n_free):
    """Size of the float scratch of :func:`equilibrium_into` (its flags, when it is given
    no ``memo``, are a bool view of the last floats)."""
    return 2 * n + solve_free_work(n) + (memo_size(n, n_free) + 7) // 8


TICK_OPTIMAL = 0
TICK_RELAXED = 1
TICK_MAX_ITER = 2


# fopt, iopt, dyn, out: the small option and state vectors of a controller tick
F_GAIN, F_TOL, F_RHO, F_COND, F_ORIENT = 0, 1, 2, 3, 4
F_SIZE = 5
I_MAX_ITER, I_CHECK, I_POLISH, I_DETECT, I_PROBE = 0, 1, 2, 3, 4
I_SIZE = 5


# dyn: the step bound (an upper bound of λ_max of M), whether the last tick was relaxed,
# the last extreme eigenvalues of JᵀJ (warm starts of cond(J)), whether the limits changed
# since the last tick (a fault: the next tick takes the certificate first), the power vector
D_LMAX, D_RELAXED, D_CMAX, D_CMIN, D_LIMITS, D_VEC = 0, 1, 2, 3, 4, 5
D_SIZE = D_VEC + 12
O_ITER, O_KKT, O_CLIP, O_STATUS, O_TASK, O_COND = 0, 1, 2, 3, 4, 5
O_SIZE = 6


@_jit
def active_set_work(n):
    """Size of the float scratch of :func:`active_set_into` (its working set is a bool view
    of the last floats)."""
    return n + solve_free_work(n) + (n + 7) // 8


@_jit
def relaxed_equilibrium_work(n, n_free):
    """Size of the float scratch of :func:`relaxed_equilibrium_into`."""
    return n + max(active_set_work(n), RELAXED_PRIMAL_WORK, equilibrium_work(n, n_free))


# its scratch: the system and its vectors for d = 6 + 6 active rows at most, then 12 pivots
RELAXED_PRIMAL_WORK = 2 * 12 * 12 + 4 * 12 + 12 + 12
CERT_WORK = 162  # its scratch: 150 floats, 6 pivots, 6 generator lengths


@_jit
def network_solve_work(n, n_free):
    """Size of the float scratch of :func:`network_solve`."""
    return 2 * n + (memo_size(n, n_free) + 7) // 8 + max(
        equilibrium_work(n, n_free), relaxed_equilibrium_work(n, n_free), CERT_WORK)


@_jit
def tick_work(n, n_free):
    """Size of the float scratch of :func:`controller_tick` (its steps use it in turn)."""
    return max(network_solve_work(n, n_free), 6 * n_free, step_size_work(n), 59)


PLANT_STEP_WORK = 18 + FK_WORK


# Layout of a kinematic plant's buffer (``plants.kinematic``): base and platform points, leg
# lengths, leg caps, the pose (position, then the rotation row by row), stroke, FK tolerance,
# the scratch of a step.
PLANT_A, PLANT_BP, PLANT_R, PLANT_CAP, PLANT_P = 0, 18, 36, 42, 48
PLANT_LO, PLANT_HI, PLANT_TOL, PLANT_WORK = 60, 61, 62, 63
PLANT_SIZE = PLANT_WORK + PLANT_STEP_WORK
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
ACC_SIZE = 24
TRANSIENT_S = 0.1  # metrics.TRANSIENT_S (kept equal by a test)
SETTLE_S = 0.3  # metrics.SETTLE_S (kept equal by a test)
CLIP_ROUNDOFF = 1e-12  # metrics.CLIP_ROUNDOFF


# Task residuals (m/s) below this are round-off of a met task (metrics.TASK_ROUNDOFF).
TASK_ROUNDOFF = 1e-9


# The controller's constants, warm states and scratch live in one float64 buffer ``ws`` whose
# layout is in the int64 array ``iw`` (built by ``controller.py``): one call per tick then
# unboxes six arguments instead of thirty-odd, which is most of a tick's Python overhead.
IW_K = 0
_SEGMENTS = ("a", "bp", "offset", "L1", "L2", "W1", "W2", "B", "b0", "S", "rowleg", "fopt",
             "x", "x_rel", "dyn", "J", "r", "A2", "alpha", "b", "M", "c", "G", "Gm", "pr",
             "tau_solver", "tau", "kkt", "out", "MV", "Gm22", "pin", "Rref", "pref", "traj",
             "work")
IW_IOPT = 1 + len(_SEGMENTS)
IW_SIZE = IW_IOPT + I_SIZE


def segment_shapes(k: int) -> dict[str, tuple[int, ...]]:
    """Shape of each segment of the packed buffer for ``k`` limit rows (m = 3)."""
    n = 9 + k
    return {"a": (6, 3), "bp": (6, 3), "offset": (3,), "L1": (6, 6), "L2": (6, 6),
            "W1": (6, 6), "W2": (6, 6), "B": (k, 6), "b0": (k,), "S": (k, 6),
            "rowleg": (k,), "fopt": (F_SIZE,), "x": (n,), "x_rel": (n,), "dyn": (D_SIZE,),
            "J": (6, 6), "r": (6,), "A2": (3, 6), "alpha": (3,), "b": (k,), "M": (n, n),
            "c": (n,), "G": (6, n), "Gm": (12, 12), "pr": (6,), "tau_solver": (6,),
            "tau": (6,), "kkt": (7,), "out": (O_SIZE,), "MV": (n, n), "Gm22": (6, 6),
            "pin": (18,), "Rref": (3, 3), "pref": (6,), "traj": (TRAJ_SIZE,),
            "work": (tick_work(n, 9),)}
