"""Limits: bounds on the leg speeds, as ``B τ ≤ b`` (eq 22).

Every limit is a :class:`Limit`: its :meth:`~Limit.matrices` give its rows ``(B, b)`` at a
pose, and :meth:`~Limit.affine` its compiled form ``B τ ≤ b0 + S r`` (``r`` the actuator
coordinates: the leg lengths, or the servo angles of a rotary geometry) when it has one;
a limit whose bounds move with the previous command (:class:`ActuatorAccelerationLimit`)
adds ``P τ_prev`` to them (:meth:`~Limit.previous`). :func:`stack_limits` composes several
by stacking rows. ``docs/extending.md`` shows how to write one.
"""

from __future__ import annotations

from abc import ABC
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._validate import as_array, as_list_of, as_matrix, as_vector
from .geometry import Geometry
from .pose import Pose

__all__ = ["Limit", "LegSpeedLimit", "StrokeLimit", "ActuatorSpeedLimit",
           "ActuatorRangeLimit", "ActuatorAccelerationLimit", "LockedLeg", "LinearLimit",
           "stack_limits", "affine_rows", "previous_rows", "box_rows", "has_affine_form",
           "check_limits"]

Rows = tuple[np.ndarray, np.ndarray, np.ndarray]


# B024: which of the two methods a limit defines is its choice (checked when it is defined),
# so neither is abstract
class Limit(ABC):  # noqa: B024
    """A limit of eq (22): rows ``B τ ≤ b`` on the leg rates.

    Subclass it and define :meth:`matrices` (any rows, stacked in Python every tick), or
    :meth:`affine` (rows ``B τ ≤ b0 + S r`` with constant ``B``, ``b0``, ``S``: the compiled
    tick evaluates them; :meth:`matrices` then follows from them), or both. Whether a limit
    has the affine form is declared by defining :meth:`affine` (:attr:`has_affine_form`),
    never guessed. An ABC, not a ``typing.Protocol``: see :class:`~stewart_dnn.tasks.Task`.
    """

    __slots__ = ()

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if cls.matrices is Limit.matrices and cls.affine is Limit.affine:
            raise TypeError(f"{cls.__name__}: a Limit defines matrices(geometry, pose) or "
                            "affine(geometry) (or both)")

    def affine(self, geometry: Geometry) -> Rows | None:
        """``(B, b0, S)``: the rows as ``B τ ≤ b0 + S r`` for ``geometry`` (``B``, ``S`` of
        shape (k, 6), ``b0`` (k,)), or ``None`` (the default): no affine form, the rows are
        :meth:`matrices` at each tick's pose."""
        return None

    def previous(self, geometry: Geometry) -> np.ndarray | None:
        """``P`` (k, 6) of rows whose bounds move with the previous command ``τ_prev``:
        ``B τ ≤ b0 + S r + P τ_prev`` (the controller adds ``P τ_prev`` every tick, in the
        compiled tick and the Python path alike; :meth:`matrices` is the rows at
        ``τ_prev = 0``), or ``None`` (the default): the bounds do not depend on it."""
        return None

    @property
    def has_affine_form(self) -> bool:
        """Whether this limit declares the affine form (its class defines :meth:`affine`):
        then the compiled tick evaluates it."""
        return type(self).affine is not Limit.affine

    def matrices(self, geometry: Geometry, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """``(B, b)`` rows of eq (22) at ``pose``: ``B`` (k, 6), ``b`` (k,). The default
        evaluates :meth:`affine` at the pose's actuator coordinates (leg lengths)."""
        from .kinematics import actuator_coordinates

        rows = self.affine(geometry)
        if rows is None:
            raise ValueError(f"{type(self).__name__}: affine(geometry) gave no rows "
                             "and matrices(geometry, pose) is not defined")
        B, b0, S = rows
        return B, b0 + S @ actuator_coordinates(geometry, pose)


# [I6; −I6]: the rows of a per-leg box (copied out, never handed out itself)
_BOX_B = np.vstack([np.eye(6), -np.eye(6)])
_BOX_B.setflags(write=False)


@dataclass(frozen=True)
class LegSpeedLimit(Limit):
    """``|τ_i| ≤ η_i``: ``B = [I6; −I6]``, ``b = [η; η]`` (Sec. VII-B). ``eta`` scalar or (6,)."""

    eta: float | np.ndarray

    def __post_init__(self) -> None:
        eta = as_array(self.eta, "eta")
        eta = as_vector(np.full(6, eta) if eta.ndim == 0 else eta, 6, "eta")
        if np.any(eta <= 0):
            raise ValueError(f"eta: leg-speed bounds must be positive, got {eta}")
        eta = eta.copy()
        eta.setflags(write=False)  # frozen: a scenario hands out the same limit every time
        object.__setattr__(self, "eta", eta)

    def affine(self, geometry: Geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(B, b0, S)`` with ``b = b0 + S r`` (see :func:`affine_rows`)."""
        return _BOX_B.copy(), np.concatenate([self.eta, self.eta]), np.zeros((12, 6))

    def matrices(self, geometry: Geometry, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return _BOX_B.copy(), np.concatenate([self.eta, self.eta])


class ActuatorSpeedLimit(LegSpeedLimit):
    """``|τ_i| ≤ ω_max,i``: every actuator's rate bound — a servo's angular speed (rad/s) on
    a rotary geometry, a leg's speed (m/s) on a prismatic one, where it is
    :class:`LegSpeedLimit` (same rows, same answers; ``eta`` is ``omega_max``). A hobby
    servo's datasheet "0.1 s / 60°" is ``ActuatorSpeedLimit(math.radians(60) / 0.1)``
    (10.47 rad/s). Faults (locked, slow) change its bounds as a LegSpeedLimit's."""

    def __init__(self, omega_max: float | np.ndarray) -> None:
        try:
            super().__init__(omega_max)
        except ValueError as exc:
            raise ValueError("omega_max" + str(exc)[len("eta"):].replace(
                "leg-speed", "actuator-speed")) from None

    @property
    def omega_max(self) -> np.ndarray:
        """The bounds (6,)."""
        return np.asarray(self.eta)

    def __repr__(self) -> str:
        return f"ActuatorSpeedLimit(omega_max={self.eta!r})"


@dataclass(frozen=True)
class ActuatorRangeLimit(Limit):
    """The actuators' range at velocity level (eq 22 rows): ``(q_min + δ − q)/h ≤ τ ≤
    (q_max − δ − q)/h`` — ``[q_min, q_max]`` the geometry's :attr:`~Geometry.actuator_range`
    (the stroke of prismatic legs, the servo ``angle_limits`` of a rotary geometry), ``q``
    the current actuator coordinates, ``δ`` the ``margin`` (m or rad) and ``h`` the
    ``horizon`` (s): a command held for ``h`` cannot take an actuator past its range. With
    ``h`` one control period (what scenarios use) an actuator can reach its range's end
    within a tick but never cross it. Affine in ``q``: ``b = b0 + S q``."""

    horizon: float = 1e-3
    margin: float = 0.0

    def __post_init__(self) -> None:
        h = float(as_array(self.horizon, "horizon"))
        if not (np.isfinite(h) and h > 0):
            raise ValueError(f"horizon: expected a positive time (s), got {self.horizon!r}")
        d = float(as_array(self.margin, "margin"))
        if not (np.isfinite(d) and d >= 0):
            raise ValueError(f"margin: expected a non-negative length (m), got {self.margin!r}")
        object.__setattr__(self, "horizon", h)
        object.__setattr__(self, "margin", d)

    def affine(self, geometry: Geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rng = geometry.actuator_range
        if rng is None:
            raise ValueError(f"{type(self).__name__}: the geometry has no stroke (r_min, r_max)")
        lo, hi = rng
        unit = "rad" if geometry.is_rotary else "m"
        if 2 * self.margin >= hi - lo:
            what = "angle range" if geometry.is_rotary else "stroke"
            raise ValueError(f"margin: {self.margin} {unit} leaves no {what} of [{lo}, {hi}] "
                             f"{unit}")
        h = self.horizon
        I6 = np.eye(6)
        B = np.vstack([I6, -I6])
        b0 = np.concatenate([np.full(6, (hi - self.margin) / h),
                             np.full(6, -(lo + self.margin) / h)])
        S = np.vstack([-I6 / h, I6 / h])
        return B, b0, S

    def matrices(self, geometry: Geometry, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        from .kinematics import actuator_coordinates

        B, b0, S = self.affine(geometry)
        return B, b0 + S @ actuator_coordinates(geometry, pose)


@dataclass(frozen=True)
class StrokeLimit(ActuatorRangeLimit):
    """Leg stroke at velocity level (eq 22 rows): ``(r_min + δ − r)/h ≤ τ ≤ (r_max − δ − r)/h``.

    ``r`` are the current leg lengths, ``[r_min, r_max]`` the geometry's stroke, ``δ`` the
    ``margin`` (m) and ``h`` the ``horizon`` (s): a command held for ``h`` cannot take a leg
    past the stroke. With ``h`` one control period (what scenarios use) the legs can reach
    the stroke within a tick but never cross it. Affine in ``r``: ``b = b0 + S r``. The
    prismatic name of :class:`ActuatorRangeLimit` (on a rotary geometry: its angle range).
    """


@dataclass(frozen=True)
class ActuatorAccelerationLimit(Limit):
    """``|τ_i − τ_prev,i| ≤ a_max,i Δt``: each actuator's rate changes by at most ``a_max``
    (m/s² of a leg, rad/s² of a servo) over one tick of ``dt`` (s), ``τ_prev`` the previous
    tick's command (zero at a fresh controller, and after a tick that sent zero). Per-leg
    box rows ``B = [I6; −I6]`` whose bounds move with the previous command: ``b = [a Δt;
    a Δt] + [I6; −I6] τ_prev`` (:meth:`previous`), so a target that jumps is reached along
    commands that ramp at ``a_max``, never by an infinite acceleration. The command is
    clipped into these rows like into every box (``_kernels.clip_to_rows``), and the
    zonotope certificate reads them as the box of this tick. Where they contradict another
    box limit (a stroke end nearer than ``a_max`` can brake for, a leg locked while it
    moves) the rows admit no command and the tick's command is zero, as for any
    contradictory rows. ``a_max`` scalar or (6,)."""

    a_max: float | np.ndarray
    dt: float

    def __post_init__(self) -> None:
        a = as_array(self.a_max, "a_max")
        a = as_vector(np.full(6, a) if a.ndim == 0 else a, 6, "a_max")
        if not np.all(np.isfinite(a) & (a > 0)):
            raise ValueError(f"a_max: accelerations must be positive and finite, got {a}")
        dt = float(as_array(self.dt, "dt"))
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt: expected a positive tick period (s), got {self.dt!r}")
        a = a.copy()
        a.setflags(write=False)
        object.__setattr__(self, "a_max", a)
        object.__setattr__(self, "dt", dt)

    @property
    def step(self) -> np.ndarray:
        """``a_max Δt`` (6,): how far each actuator's rate may move in one tick."""
        return np.asarray(self.a_max) * self.dt

    def affine(self, geometry: Geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        step = self.step
        return _BOX_B.copy(), np.concatenate([step, step]), np.zeros((12, 6))

    def previous(self, geometry: Geometry) -> np.ndarray:
        return _BOX_B.copy()

    def matrices(self, geometry: Geometry, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        step = self.step
        return _BOX_B.copy(), np.concatenate([step, step])


@dataclass(frozen=True)
class LockedLeg(Limit):
    """A leg that cannot move: ``τ_leg = 0`` (rows ``τ_leg ≤ 0``, ``−τ_leg ≤ 0``)."""

    leg: int

    def __post_init__(self) -> None:
        if isinstance(self.leg, bool) or not isinstance(self.leg, (int, np.integer)) \
                or not 0 <= int(self.leg) <= 5:
            raise ValueError(f"leg: expected a leg index 0..5, got {self.leg!r}")
        object.__setattr__(self, "leg", int(self.leg))

    def affine(self, geometry: Geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        B = np.zeros((2, 6))
        B[0, self.leg] = 1.0
        B[1, self.leg] = -1.0
        return B, np.zeros(2), np.zeros((2, 6))

    def matrices(self, geometry: Geometry, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        B, b0, _ = self.affine(geometry)
        return B, b0


@dataclass(frozen=True)
class LinearLimit(Limit):
    """Any ``B τ ≤ b`` with ``B`` of shape (k, 6)."""

    B: np.ndarray
    b: np.ndarray

    def __post_init__(self) -> None:
        B = as_matrix(self.B, 6, "B")
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "b", as_vector(self.b, B.shape[0], "b"))

    def affine(self, geometry: Geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.array(self.B), np.array(self.b), np.zeros((self.B.shape[0], 6))

    def matrices(self, geometry: Geometry, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.B), np.array(self.b)


def box_rows(B: np.ndarray) -> np.ndarray:
    """``+(i+1)`` for a row ``e_iᵀ`` of ``B``, ``−(i+1)`` for ``−e_iᵀ``, 0 otherwise: the rows
    that bound one leg's rate, from which the command's safety clip is built."""
    B = np.asarray(B, dtype=np.float64).reshape(-1, 6)
    nz = B != 0.0
    leg = np.argmax(nz, axis=1)
    val = B[np.arange(B.shape[0]), leg]
    unit = (nz.sum(axis=1) == 1) & (np.abs(val) == 1.0)
    return np.where(unit, np.sign(val) * (leg + 1), 0.0)


def check_limits(limits: Limit | Sequence[Limit], key: str = "limits") -> list[Limit]:
    """``limits`` as a list, every entry a :class:`Limit` (a ``ValueError`` naming the first
    that is not)."""
    return as_list_of(limits, Limit, key)


def has_affine_form(limits: Sequence[Limit]) -> bool:
    """Whether every limit declares the affine form (:attr:`Limit.has_affine_form`) that the
    compiled tick uses."""
    return all(lim.has_affine_form for lim in limits)


def affine_rows(limits: Sequence[Limit], geometry: Geometry) -> Rows | None:
    """The stacked limits as ``B τ ≤ b0 + S r`` (``r`` the current leg lengths), or ``None``
    when some limit has no affine form (then they are stacked per tick).

    Every built-in limit of eq (22) is of this form, with ``B`` and ``S`` constant, so the
    per-tick path needs only ``b = b0 + S r``.
    """
    if not has_affine_form(limits):
        return None
    declared = [lim.affine(geometry) for lim in limits]
    rows = [r for r in declared if r is not None]
    if len(rows) < len(declared):  # declared, but not for this geometry
        return None
    if not rows:
        return np.zeros((0, 6)), np.zeros(0), np.zeros((0, 6))
    for lim, (B, b0, S) in zip(limits, rows, strict=True):
        k = np.shape(B)[0] if np.ndim(B) == 2 else -1
        if np.shape(B) != (k, 6) or np.shape(b0) != (k,) or np.shape(S) != (k, 6):
            raise ValueError(f"{type(lim).__name__}.affine: expected B, S of shape (k, 6) "
                             f"and b0 of shape (k,), got {np.shape(B)}, {np.shape(b0)}, "
                             f"{np.shape(S)}")
    return (np.vstack([r[0] for r in rows]), np.concatenate([r[1] for r in rows]),
            np.vstack([r[2] for r in rows]))


def previous_rows(limits: Sequence[Limit], geometry: Geometry) -> np.ndarray | None:
    """The stacked ``P`` of ``B τ ≤ b0 + S r + P τ_prev`` (zero rows for the limits that do
    not depend on ``τ_prev``: :meth:`Limit.previous`), or ``None`` when none does."""
    blocks = [lim.previous(geometry) for lim in limits]
    if all(P is None for P in blocks):
        return None
    out = []
    for lim, P in zip(limits, blocks, strict=True):
        rows = lim.affine(geometry)
        k = (rows[0] if rows is not None else lim.matrices(geometry, geometry.home())[0]
             ).shape[0]
        if P is None:
            out.append(np.zeros((k, 6)))
        elif np.shape(P) != (k, 6):
            raise ValueError(f"{type(lim).__name__}.previous: expected shape ({k}, 6), got "
                             f"{np.shape(P)}")
        else:
            out.append(np.asarray(P, dtype=np.float64))
    return np.vstack(out)


def stack_limits(
    limits: Limit | Sequence[Limit], geometry: Geometry, pose: Pose
) -> tuple[np.ndarray, np.ndarray]:
    """Stack the rows of several limits into one ``(B, b)``; no limits gives ``k = 0``."""
    rows, rhs = [np.zeros((0, 6))], [np.zeros(0)]
    for lim in check_limits(limits):
        B, b = lim.matrices(geometry, pose)
        rows.append(B)
        rhs.append(b)
    return np.vstack(rows), np.concatenate(rhs)
