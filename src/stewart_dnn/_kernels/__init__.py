"""Every per-tick equation once, on plain arrays, compiled by numba (``cache=True``).

Nothing here imports the rest of the package and nothing here validates: the public
functions and classes check their inputs once and then call these kernels. Kernels whose
name ends ``_into`` write into arrays the caller owns, so a control loop that holds its
buffers allocates nothing per tick. Their scratch comes in one float ``work`` array sized
by a ``*_work`` function or constant (integer pivots and boolean flags are views of it);
where ``work`` may be ``None`` it is allocated, for callers outside the tick. The tick
(:func:`controller_tick`, :func:`plant_step`) always passes it: no tick calls malloc,
feasible, relaxed or faulted (the one exception: LAPACK's least squares in
:func:`_solve_unclamped`, when even the shifted Cholesky fails).

The package re-exports, by name, what the rest of the package uses. Modules, by concern
(equation numbers are the paper's; each imports only numpy, numba and its siblings):

* ``jit``: the numba decorators every kernel uses; the cheap matrix view of a segment.
* ``layout``: every buffer segment, option slot, status code and scratch size, declared once.
* ``linalg``: Cholesky, LU, the symmetric eigenvalue and condition code.
* ``actuation``: actuations (prismatic, rotary 6-RSS): ``q(pose)``, ``J_a``, the residual
  forward kinematics drives to zero (``docs/rotary.md``).
* ``kinematics``: leg vectors and lengths (eq 10-11), the Jacobian ``A1`` read with ``ω``
  (eq 19, errata 2), so(3), forward kinematics (Newton on the twist with backtracking, then
  Levenberg-Marquardt, sharing :func:`fk_residual_into`).
* ``trajectories``: the built-in position paths, evaluated in compiled code.
* ``tasks``: the position task's rows and feedback (eq 20); the preferred rate of note 9.
* ``qp``: eq (23): affine limits ``B τ ≤ b0 + S r`` (eq 22), KKT residuals (eq 24), the
  weighted pseudo-inverse baseline.
* ``network``: the dual network (eq 33 / 43-45): ``M``, ``c``, ``G``, Euler steps in
  ``φ = t/ε``, the step size, the polish of note 7, the warm-started equilibrium.
* ``relaxed``: infeasible tasks (note 8): the relaxed QP, its active set, its primal.
* ``neural``: the neural solvers the paper argues against (Sec. IV, VI): the penalty
  network, the LVI-based primal-dual network, Liu-Wang's simplified dual network.
* ``certificate``: the zonotope certificate of a per-leg box against the task.
* ``tick``: one sampled controller tick, packed: the QP assembled (:func:`assemble_packed`),
  then solved (:func:`solve_packed`: the network degrading gracefully, the clip, the checks).
* ``plant``: the kinematic plant's step (legs move by ``τ dt``, the pose by FK).
* ``loops``: whole sampled loops (controller + kinematic plant), one platform or a batch in
  parallel (``prange``).
* ``analysis``: batched design analysis: singular values, speed capability, workspace.
* ``washout``: the classical washout's per-sample step (motion cueing, ``docs/cueing.md``).
"""

from __future__ import annotations

from .actuation import (  # noqa: F401
    actuator_coordinates_into,
    actuator_fk_work,
    actuator_jacobian_batch,
    actuator_jacobian_into,
    crank_tips_into,
    rotary_angles_into,
    rotary_fk_residual_into,
    rotary_jacobian_into,
)
from .analysis import (  # noqa: F401
    WS_ABOVE,
    WS_STROKE,
    singular_values_batch,
    speed_capability_batch,
    workspace_batch,
)
from .certificate import (  # noqa: F401
    CERT_FEASIBLE,
    CERT_INFEASIBLE,
    CERT_UNKNOWN,
    box_task_certificate,
)
from .kinematics import (  # noqa: F401
    forward_kinematics_into,
    jacobian_batch,
    jacobian_into,
    jacobian_lengths,
    leg_vectors,
    so3_exp_into,
    so3_log_into,
)
from .layout import (  # noqa: F401
    ACC_AFTER_ANY,
    ACC_AXIS_AFTER,
    ACC_AXIS_MAX,
    ACC_CLIP_MAX,
    ACC_CLIPPED,
    ACC_COND_MAX,
    ACC_ENERGY,
    ACC_ERR_FINAL,
    ACC_ERR_MAX,
    ACC_ERR_MAX_AFTER,
    ACC_ERR_MAX_SETTLE,
    ACC_ERR_SQ,
    ACC_FAILED,
    ACC_INACCURATE,
    ACC_INVALID_INPUT,
    ACC_ITER_MAX,
    ACC_ITER_SUM,
    ACC_KKT_MAX,
    ACC_MAX_ITER_TICKS,
    ACC_ORIENT_AFTER,
    ACC_ORIENT_MAX,
    ACC_RELAXED,
    ACC_SINGULAR,
    ACC_SIZE,
    ACC_STATE_RESETS,
    ACC_TASK_MAX,
    ACC_TAU_SENT_MAX,
    ACC_TAU_SOLVER_MAX,
    ACC_TICKS,
    ACT_BRANCH,
    ACT_D,
    ACT_H,
    ACT_KIND,
    ACT_MARGIN,
    ACT_PRISMATIC,
    ACT_ROTARY,
    ACT_S,
    ACT_SIZE,
    ACT_U,
    ACT_V,
    BATCH_SIZE,
    BATCH_STATUS,
    BATCH_TICKS,
    CLIP_ROUNDOFF,
    D_LIMITS,
    D_LMAX,
    D_SIZE,
    F_ORTHO_TOL,
    F_REACH,
    F_SIGMA,
    FAULT_ETA,
    FAULT_GLITCH,
    FAULT_LEG,
    FAULT_SIZE,
    FAULT_TICK,
    FK_WORK,
    GUARD_FAR,
    GUARD_NOT_ROTATION,
    GUARD_OK,
    GUARD_POSITION,
    GUARD_REFERENCE,
    GUARD_ROTATION,
    GUARD_STATE,
    GUARD_TIME,
    I_MAX_ITER,
    I_PREVIOUS,
    I_SIZE,
    I_SOLVER,
    IW_IOPT,
    IW_K,
    IW_M,
    IW_SIZE,
    MIN_LEG_LENGTH,
    O_CLIP,
    O_COND,
    O_ITER,
    O_KKT,
    O_RESET,
    O_SIZE,
    O_STATUS,
    O_TASK,
    PIN_PD,
    PIN_SIZE,
    PIN_VD,
    PLANT_A,
    PLANT_ACT,
    PLANT_BP,
    PLANT_CAP,
    PLANT_FK_ITER,
    PLANT_HI,
    PLANT_LO,
    PLANT_P,
    PLANT_R,
    PLANT_SIZE,
    PLANT_TOL,
    PLANT_WORK,
    REC_FIELDS,
    REC_X,
    REF_P,
    REF_R,
    REF_SIZE,
    REF_U,
    REF_UD,
    REF_V,
    REF_W,
    RUN_FK,
    RUN_OK,
    RUN_STROKE,
    SEG_NEURAL,
    SEG_NEURAL_WORK,
    SEG_POSE_RATE_REF,
    SEG_TASKS,
    SEGMENTS,
    SETTLE_S,
    SOLVER_DNN,
    SOLVER_KENNEDY_CHUA,
    SOLVER_LVI,
    SOLVER_PENALTY,
    SOLVER_SDNN,
    TASK_HEIGHT,
    TASK_LINEAR,
    TASK_ORIENTATION,
    TASK_POINTING,
    TASK_POSE,
    TASK_POSITION,
    TASK_WORK,
    TICK_APPROXIMATE,
    TICK_FAILED,
    TICK_INACCURATE,
    TICK_INVALID_INPUT,
    TICK_MAX_ITER,
    TICK_OPTIMAL,
    TICK_RELAXED,
    TK_AXIS,
    TK_B1,
    TK_CODE,
    TK_GAIN,
    TK_GAIN_R,
    TK_KIND,
    TK_LEN,
    TK_POINT,
    TK_REF,
    TK_ROW0,
    TK_ROWS,
    TP_COUNT,
    TP_HEAD,
    TP_T,
    TRANSIENT_S,
    controller_layout,
    neural_state_size,
    neural_tick_work,
    polish_memo_size,
    segment_shapes,
    segment_views,
    solve_unclamped_work,
    step_size_work,
)
from .linalg import (  # noqa: F401
    jacobian_condition,
    max_eigenvalue,
)
from .loops import (  # noqa: F401
    batch_loop,
    neural_batch_loop,
    neural_sampled_loop,
    sampled_loop,
)
from .network import (  # noqa: F401
    STEP_BRACKET,
    _solve_unclamped,
    equilibrium_into,
    euler_step_size,
    euler_steps_into,
    kkt_at_state,
    network_constants_into,
    network_derivative_into,
    network_matrices_into,
    network_output_into,
    polish_into,
    tick_step_size,
)
from .paths import (  # noqa: F401
    rotation_path_at_into,
    rotation_path_eval_into,
)
from .plant import (  # noqa: F401
    plant_apply_packed,
    plant_step,
    plant_step_packed,
)
from .qp import (  # noqa: F401
    Answer,
    NetworkConstants,
    QPArrays,
    TickQP,
    kkt_residuals_into,
    pinv_into,
    previous_command_into,
)
from .relaxed import (  # noqa: F401
    RELAXED_TOL_FACTOR,
    STATE_RESET_FACTOR,
    active_set_into,
    relaxed_equilibrium_into,
    relaxed_primal_into,
    relaxed_tolerance,
)
from .tasks import (  # noqa: F401
    point_task_error_into,
    position_task_into,
    preferred_rate_into,
    task_angle_errors_into,
    task_reference_into,
    task_references_into,
    task_rows_into,
    task_stack_into,
)
from .tick import (  # noqa: F401
    STATE_BOUND,
    assemble_packed,
    clip_to_rows,
    controller_tick_packed,
    input_guard,
    neural_solve_packed,
    neural_tick_packed,
    prepare_packed,
    safe_stop,
    solve_packed,
)
from .trajectories import (  # noqa: F401
    PATH_NONE,
    PATH_POINT,
    PATH_SPLINE,
    ROT_CONST,
    ROT_SINE,
    ROT_SPLINE,
    TRAJ_CIRCLE,
    TRAJ_INFINITY,
    TRAJ_NONE,
    TRAJ_SQUARE,
    position_path_at_into,
    position_path_eval_into,
    trajectory_at_into,
    trajectory_eval_into,
)
from .washout import (  # noqa: F401
    WO_CONSTS,
    WO_GRAVITY,
    WO_MAX_STEP,
    WO_OUT,
    WO_SIN_MAX,
    WO_TILT,
    WO_TILT_GAIN,
    washout_step_into,
    washout_steps_into,
)
