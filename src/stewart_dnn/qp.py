"""The redundancy-resolution QP of eq (23) and the solution type every solver returns.

::

    min_(π̇, τ)  ½ π̇ᵀ Λ1 π̇ + ½ τᵀ Λ2 τ          (23a)
                 [½ (π̇ − π̇_r)ᵀ Λ1 (π̇ − π̇_r) + ½ τᵀ Λ2 τ with a preferred rate π̇_r: note 9]
    s.t.         τ = A1 π̇                        (23b)
                 α = A2 π̇                        (23c)
                 B τ ≤ b                          (23d)

with the KKT conditions of eq (24)::

    Λ1 (π̇ − π̇_r) − A1ᵀ λ1 − A2ᵀ λ2 = 0         (24a; π̇_r = 0 in the paper)
    Λ2 τ + λ1 + Bᵀ μ = 0                         (24b)
    τ = A1 π̇,  α = A2 π̇                          (24c, 24d)
    μ ≥ 0,  B τ ≤ b,  μᵢ (B τ − b)ᵢ = 0          (24e)
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from . import _kernels as K
from ._validate import as_matrix, as_vector
from .geometry import Geometry
from .kinematics import jacobian
from .limits import Limit, stack_limits
from .pose import Pose
from .tasks import Task, stack_tasks

__all__ = ["RedundancyQP", "Solution", "KKT_KEYS", "kkt_residuals", "RHO",
           "COND_THRESHOLD", "METRE_SCALE", "length_scaled_weight", "warn_if_unit_dependent",
           "spd_weight"]

# ρ of the relaxed QP (note 8 of docs/paper-notes.md): eq (23a) + ½ρ‖A2π̇ − α‖² subject to
# the limits only. With Λ ~ I a task residual of 1 mm/s costs as much as a leg rate of
# 1 m/s, so the relaxed answer keeps every limit and meets the task as far as they allow.
RHO = 1e6
# Jacobian condition number above which a tick is marked near-singular: past it a leg-rate
# error of 1e-9 m/s (the KKT tolerance) can mean a pose-rate error of 1e-3.
COND_THRESHOLD = 1e6

#: Sizes (``Geometry.size``, the largest attachment radius, m) within which the paper's
#: identity weight Λ1 = I is used without a warning. Λ1 = I weighs a rotation rate ω as the
#: linear speed it gives 1 m from the axis; on a rig of size s the weight that means the same
#: is s² (``length_scale = s``), so outside this range the default misweighs the rotation
#: more than 100-fold, one way or the other (docs/library.md, "Units").
METRE_SCALE = (0.1, 10.0)

KKT_KEYS = (
    "stationarity_pose",  # (24a)
    "stationarity_tau",  # (24b)
    "leg_equality",  # (24c)
    "task_equality",  # (24d)
    "inequality",  # (23d) violation
    "dual_feasibility",  # μ ≥ 0 violation
    "complementarity",  # μᵢ (Bτ − b)ᵢ
)


def kkt_residuals(qp: RedundancyQP, pose_rate: np.ndarray, tau: np.ndarray,
                  lambda1: np.ndarray, lambda2: np.ndarray, mu: np.ndarray,
                  inv_rho: float = 0.0) -> np.ndarray:
    """The seven KKT residuals of eq (24) of ``qp`` at an answer, as max-norms, in the order
    of :data:`KKT_KEYS` (the compiled :func:`~stewart_dnn._kernels.kkt_residuals_into`, with
    the preferred rate ``π̇_r`` of note 9); ``inv_rho = 1/ρ`` checks the relaxed problem
    (task condition ``α − A2 π̇ = λ2/ρ``)."""
    out = np.zeros(7)
    K.kkt_residuals_into(K.QPArrays(qp.A1, qp.A2, qp.alpha, qp.pose_rate_ref, qp.B, qp.b,
                                    qp.L1, qp.L2), pose_rate, tau, lambda1, lambda2, mu,
                         float(inv_rho), out)
    return out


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


def spd_weight(value: object, key: str) -> np.ndarray:
    """A weight of eq (23a) checked: 6×6, symmetric and positive definite (read-only; the
    identity when ``value`` is None)."""
    return _spd(value, key)


def _frozen(arr: np.ndarray) -> np.ndarray:
    """``arr`` read-only, as every array of a QP (one array type to the kernels)."""
    arr.setflags(write=False)
    return arr


def _spd(value: object, key: str) -> np.ndarray:
    if value is None:
        arr = np.eye(6)
        arr.setflags(write=False)
        return arr
    arr = as_matrix(value, 6, key, rows=6)
    if np.max(np.abs(arr - arr.T)) > 1e-12 * max(1.0, np.max(np.abs(arr))):
        raise ValueError(f"{key}: weight matrix is not symmetric")
    try:
        np.linalg.cholesky(arr)
    except np.linalg.LinAlgError:
        raise ValueError(f"{key}: weight matrix is not positive definite") from None
    return arr


@dataclass(frozen=True, eq=False, init=False)
class RedundancyQP:
    """One instant's QP (eq 23). ``L1``, ``L2`` are ``Λ1``, ``Λ2`` (default identity).

    Shapes: ``A1`` (6, 6), ``A2`` (m, 6) with 0 < m ≤ 6 and full row rank, ``alpha`` (m,),
    ``B`` (k, 6), ``b`` (k,) with k ≥ 0. ``pose_rate_ref`` (6,) is the preferred pose rate
    ``π̇_r`` of note 9 (``docs/paper-notes.md``): the objective becomes
    ``½ (π̇ − π̇_r)ᵀ Λ1 (π̇ − π̇_r) + ½ τᵀ Λ2 τ``; default zero, the paper's eq (23a).
    All arrays are copied read-only.
    """

    A1: np.ndarray
    A2: np.ndarray
    alpha: np.ndarray
    B: np.ndarray
    b: np.ndarray
    L1: np.ndarray
    L2: np.ndarray
    pose_rate_ref: np.ndarray

    # written out (not the dataclass's) so that the attributes are arrays, never None
    def __init__(self, A1: ArrayLike, A2: ArrayLike, alpha: ArrayLike, B: ArrayLike,
                 b: ArrayLike, L1: ArrayLike | None = None, L2: ArrayLike | None = None,
                 pose_rate_ref: ArrayLike | None = None) -> None:
        A1 = as_matrix(A1, 6, "A1", rows=6)
        A2 = as_matrix(A2, 6, "A2", max_rows=6)
        m = A2.shape[0]
        if np.linalg.matrix_rank(A2) < m:
            raise ValueError(f"A2: the {m} task rows are linearly dependent")
        B = np.asarray(B)
        B = _frozen(np.zeros((0, 6))) if B.size == 0 else as_matrix(B, 6, "B")
        object.__setattr__(self, "A1", A1)
        object.__setattr__(self, "A2", A2)
        object.__setattr__(self, "alpha", as_vector(alpha, m, "alpha"))
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "b", as_vector(b, B.shape[0], "b") if B.shape[0]
                           else _frozen(np.zeros(0)))
        object.__setattr__(self, "L1", _spd(L1, "L1"))
        object.__setattr__(self, "L2", _spd(L2, "L2"))
        pref = np.zeros(6) if pose_rate_ref is None else \
            as_vector(pose_rate_ref, 6, "pose_rate_ref")
        pref.setflags(write=False)
        object.__setattr__(self, "pose_rate_ref", pref)

    @classmethod
    def assembled(cls, A1: np.ndarray, A2: np.ndarray, alpha: np.ndarray, B: np.ndarray,
                  b: np.ndarray, L1: np.ndarray, L2: np.ndarray,
                  pose_rate_ref: np.ndarray) -> RedundancyQP:
        """The QP of arrays a controller assembled itself at sizes and weights it validated
        at construction (its buffer's segments): no rank or SPD check and no copy, for the
        per-tick path."""
        qp = object.__new__(cls)
        for name, val in (("A1", A1), ("A2", A2), ("alpha", alpha), ("B", B), ("b", b),
                          ("L1", L1), ("L2", L2), ("pose_rate_ref", pose_rate_ref)):
            object.__setattr__(qp, name, val)
        return qp

    @property
    def m(self) -> int:
        """Task dimension."""
        return self.A2.shape[0]

    @property
    def k(self) -> int:
        """Number of inequality rows."""
        return self.B.shape[0]

    @classmethod
    def build(
        cls, geometry: Geometry,
        pose: Pose,
        tasks: Task | Sequence[Task],
        limits: Limit | Sequence[Limit] = (),
        L1: np.ndarray | None = None,
        L2: np.ndarray | None = None,
        pose_rate_ref: np.ndarray | None = None,
    ) -> RedundancyQP:
        """The QP at ``pose``: ``A1`` from eq (19), tasks and limits stacked."""
        A2, alpha = stack_tasks(tasks, pose)
        B, b = stack_limits(limits, geometry, pose)
        return cls(jacobian(geometry, pose), A2, alpha, B, b, L1, L2, pose_rate_ref)

    def objective(self, pose_rate: np.ndarray, tau: np.ndarray) -> float:
        """Eq (23a) (with the preferred rate of note 9, ``π̇ − π̇_r`` in place of ``π̇``)."""
        d = np.asarray(pose_rate) - self.pose_rate_ref
        return float(0.5 * d @ self.L1 @ d + 0.5 * tau @ self.L2 @ tau)

    def kkt_residual(self, solution: Solution) -> dict[str, float]:
        """The KKT residuals of eq (24) for ``solution`` (max-norms), plus ``"max"``."""
        vals = kkt_residuals(self, solution.pose_rate, solution.tau, solution.lambda1,
                             solution.lambda2, solution.mu)
        out = dict(zip(KKT_KEYS, (float(v) for v in vals), strict=True))
        out["max"] = float(np.max(vals))
        return out

    def to_qpsolvers(self):
        """The QP over ``z = (π̇, τ)`` as a ``qpsolvers.Problem``.

        ``P = diag(Λ1, Λ2)``, ``q = [−Λ1 π̇_r; 0]`` (0 without a preferred rate),
        ``A z = [0; α]`` with ``A = [[A1, −I], [A2, 0]]``,
        ``G z ≤ h`` with ``G = [0, B]``, ``h = b``. Dual map to the paper's multipliers:
        ``λ1 = −y[:6]``, ``λ2 = −y[6:]``, ``μ = z``.
        """
        from qpsolvers import Problem

        m, k = self.m, self.k
        P = np.zeros((12, 12))
        P[:6, :6] = self.L1
        P[6:, 6:] = self.L2
        A = np.zeros((6 + m, 12))
        A[:6, :6] = self.A1
        A[:6, 6:] = -np.eye(6)
        A[6:, :6] = self.A2
        beq = np.concatenate([np.zeros(6), self.alpha])
        q = np.concatenate([-self.L1 @ self.pose_rate_ref, np.zeros(6)])
        if k:
            G = np.zeros((k, 12))
            G[:, 6:] = self.B
            return Problem(P, q, G, np.array(self.b), A, beq)
        return Problem(P, q, None, None, A, beq)


@dataclass(frozen=True, eq=False)
class Solution:
    """What every solver returns for a :class:`RedundancyQP`.

    ``status`` is ``"optimal"``, ``"relaxed"`` (the task could not be met within the limits:
    this is the relaxed problem's optimum, ``task_residual = ‖A2 π̇ − α‖``), ``"inaccurate"``
    (relaxed, its KKT residual above ``_kernels.RELAXED_TOL_FACTOR`` × the tick's
    tolerance), ``"max_iter"``,
    ``"infeasible"``, ``"failed"`` or, for the baseline that ignores limits,
    ``"unconstrained"``. ``kkt_residual`` is the max of
    :meth:`RedundancyQP.kkt_residual`; ``kkt`` holds its parts.
    """

    tau: np.ndarray
    pose_rate: np.ndarray
    lambda1: np.ndarray
    lambda2: np.ndarray
    mu: np.ndarray
    status: str
    iterations: int
    kkt_residual: float
    method: str = ""
    kkt: dict[str, float] = field(default_factory=dict)
    state: np.ndarray | None = None  # the network state [λ1, λ2, μ] where one exists
    task_residual: float = 0.0  # ‖A2 π̇ − α‖ (m/s for a position task), computed against the QP

    @property
    def ok(self) -> bool:
        return self.status == "optimal"


    @classmethod
    def make(
        cls, qp: RedundancyQP, tau, pose_rate, lambda1, lambda2, mu, status: str,
        iterations: int, method: str, rho: float = 0.0,
    ) -> Solution:
        """A solution whose residuals are computed against ``qp`` (so they are never claimed);
        for a ``"relaxed"`` one (``rho > 0``) against the relaxed problem. A network's own
        state is given by :meth:`with_state`."""
        tau, pose_rate, lambda1, lambda2, mu = (np.ascontiguousarray(v, dtype=np.float64)
                                                for v in (tau, pose_rate, lambda1, lambda2, mu))
        arrays = (tau, pose_rate, lambda1, lambda2, mu)
        vals = kkt_residuals(qp, pose_rate, tau, lambda1, lambda2, mu,
                             1.0 / rho if rho > 0 else 0.0)
        kkt = dict(zip(KKT_KEYS, (float(v) for v in vals), strict=True))
        kkt["max"] = float(np.max(vals))
        task = float(np.linalg.norm(qp.A2 @ pose_rate - qp.alpha))
        if not all(np.all(np.isfinite(a)) for a in arrays):
            # an overflow somewhere (extreme data): never a NaN answer claimed as solved
            status, kkt["max"], task = "failed", float("inf"), float("inf")
        return cls(tau, pose_rate, lambda1, lambda2, mu, status, int(iterations), kkt["max"],
                   method, kkt, None, task)

    def with_state(self, state: np.ndarray | None) -> Solution:
        """This solution with the network state ``state`` (its warm start for the next)."""
        return dataclasses.replace(self, state=state)
