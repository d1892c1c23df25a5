"""Platform geometry: attachment points, stroke, actuation, home pose; presets; TOML/JSON
files (Sec. III-A).

``a_i`` (``base_points``) are in the base frame, ``b'_i`` (``platform_points``) in the platform
frame; leg ``i`` joins ``a_i`` to ``b_i = p + R b'_i`` (eq 9-10). Legs are indexed 0..5 in the
paper's order. A rotary geometry (:class:`~stewart_dnn.actuation.Rotary`, 6-RSS) has its
servo shaft points as ``a_i``; its legs are a crank and a rod (``docs/rotary.md``).
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import SupportsFloat

import numpy as np
from numpy.typing import ArrayLike

from . import _kernels as K
from ._validate import as_matrix, is_number, read_text_file, toml_loads
from .actuation import HOBBY_SERVO_SPEED, PAPER_LEG_SPEED, Actuation, Prismatic, Rotary
from .pose import Pose

__all__ = ["Geometry", "GEOMETRY_PRESETS"]

#: The shipped geometries by name (:meth:`Geometry.preset`): the paper's platform (Sec.
#: VII-A) and a hobby-size rotary rig (:meth:`Geometry.hobby`).
GEOMETRY_PRESETS = ("paper", "hobby")

_KEYS = ("name", "base_points", "platform_points", "stroke", "home_height", "actuation")
# Lengths below are relative: multiples of the geometry's length_unit (1 m for the paper's).
# Points closer than this count as the same point when checking for repeated legs.
_SAME_POINT = 1e-9
# The lowest home height the stroke's bisection tries (above the base plane).
_LOWEST_HOME = 1e-6
# A home-pose Jacobian with a condition number above this is treated as singular.
SINGULAR_COND = 1e8
_SINGULAR_COND = SINGULAR_COND  # the former name, for the modules not yet moved to the public one
# A rotary leg whose singularity margin |n̂ᵀw'| at home is below this is singular there
# (crank and rod nearly in one plane with the shaft axis: docs/rotary.md).
CRANK_SINGULAR_MARGIN = 1e-6


def _collinear(points: np.ndarray) -> bool:
    """All six points on one line: the second singular value of the centred points is
    round-off of the first (a ratio, so in any unit of length)."""
    centred = points - points.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    return bool(s[1] <= 1e-9 * s[0])


@dataclass(frozen=True, eq=False)
class Geometry:
    """A six-leg Stewart platform.

    Parameters
    ----------
    base_points : (6, 3) array
        ``a_i`` in the base frame (m).
    platform_points : (6, 3) array
        ``b'_i`` in the platform frame (m).
    stroke : (r_min, r_max), optional
        Leg length range (m), ``0 < r_min < r_max``.
    name : str
        A label.
    home_height : float, optional
        Height of the home pose ``(0, 0, h)``, ``R = I``. When omitted: the height at which
        the mean leg length is mid-stroke if a stroke is given, else the largest base radius;
        for a rotary actuation, the height at which the cranks are at mid-range (the mean
        over the legs of the height that puts each crank at the middle of ``angle_limits``
        with ``R = I``).
    actuation : Prismatic or Rotary, optional
        How the legs are driven (default :class:`~stewart_dnn.actuation.Prismatic`). A
        :class:`~stewart_dnn.actuation.Rotary` one's ``shaft_points`` must be the
        ``base_points`` (see :meth:`rotary`); it takes no stroke. Its home pose must be
        reachable, within ``angle_limits`` and not crank-singular.

    Lengths may be given in any unit (metres by convention, or millimetres for a machine
    drawing) as long as every length of a run (η, the path, strokes) uses the same one:
    every length tolerance of the package is a multiple of :attr:`length_unit`, and
    ``ControllerOptions.of(length_scale=...)`` makes the objective's weights unit-free
    (``docs/library.md``, "Units").
    """

    # stored as validated: the arrays (6, 3), the stroke as two floats, the home height
    # always a number (computed when not given): hence the explicit __init__
    base_points: np.ndarray
    platform_points: np.ndarray
    stroke: tuple[float, float] | None
    name: str
    home_height: float
    actuation: Actuation

    def __init__(self, base_points: ArrayLike, platform_points: ArrayLike,
                 stroke: Sequence[SupportsFloat] | None = None, name: str = "",
                 home_height: SupportsFloat | None = None,
                 actuation: Actuation | None = None) -> None:
        a = as_matrix(base_points, 3, "base_points", rows=6)
        b = as_matrix(platform_points, 3, "platform_points", rows=6)
        if actuation is None:
            actuation = _PRISMATIC
        if not isinstance(actuation, (Prismatic, Rotary)):
            raise ValueError(f"actuation: expected Prismatic() or Rotary(...), got "
                             f"{type(actuation).__name__}")
        if isinstance(actuation, Rotary):
            if stroke is not None:
                raise ValueError("stroke: a rotary geometry has no stroke (its range is the "
                                 "actuation's angle_limits)")
            if not np.array_equal(a, actuation.shaft_points):
                raise ValueError("base_points: a rotary geometry's base points are its "
                                 "actuation's shaft_points (use Geometry.rotary)")
        object.__setattr__(self, "actuation", actuation)
        object.__setattr__(self, "base_points", a)
        object.__setattr__(self, "platform_points", b)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "stroke", None)
        unit = self.length_unit
        if not isinstance(self.name, str):
            raise ValueError(f"name: expected a string, got {type(self.name).__name__}")
        if stroke is not None:
            try:
                lo, hi = (float(v) for v in stroke)
            except (TypeError, ValueError, OverflowError):
                raise ValueError(
                    f"stroke: expected (r_min, r_max), got {stroke!r}"
                ) from None
            if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 < lo < hi):
                raise ValueError(f"stroke: need 0 < r_min < r_max, got ({lo}, {hi})")
            object.__setattr__(self, "stroke", (lo, hi))
        if _collinear(b):
            raise ValueError("platform_points: all six points are collinear (degenerate layout)")
        if _collinear(a):
            raise ValueError("base_points: all six points are collinear (degenerate layout)")
        for i in range(6):
            for j in range(i + 1, 6):
                if (
                    np.linalg.norm(a[i] - a[j]) < _SAME_POINT * unit
                    and np.linalg.norm(b[i] - b[j]) < _SAME_POINT * unit
                ):
                    raise ValueError(f"legs {i} and {j} are the same leg (same a_i and b'_i)")
        if home_height is not None:
            try:
                h = float(home_height)
            except (TypeError, ValueError, OverflowError):
                raise ValueError(
                    f"home_height: expected a positive number, got {home_height!r}"
                ) from None
            if not np.isfinite(h) or h <= 0.0:
                raise ValueError(f"home_height: expected a positive number, got {h}")
            object.__setattr__(self, "home_height", h)
        else:
            object.__setattr__(self, "home_height", self._default_home_height())
        self._check_home()

    @functools.cached_property
    def size(self) -> float:
        """The geometry's characteristic length: its largest attachment radius, the largest
        ``|a_i|`` or ``|b'_i|`` from the origin of its frame (0.75 m for the paper's)."""
        return float(max(np.max(np.linalg.norm(self.base_points, axis=1)),
                         np.max(np.linalg.norm(self.platform_points, axis=1))))

    @functools.cached_property
    def length_unit(self) -> float:
        """The power of ten nearest :attr:`size` (in log scale): 1.0 for every size from 0.32
        to 3.2 m (the paper's among them), 1000.0 for a metre-sized rig given in mm. Every
        length tolerance (forward kinematics, a leg's round-off past its stroke, the shortest
        leg with a direction) is a fixed multiple of it, so a rig given in other units
        behaves as the same rig in metres; a power of ten, so that the paper's tolerances are
        exactly the numbers they were before this existed."""
        if not self.size > 0.0:
            return 1.0  # every point at the origin (refused: collinear)
        return 10.0 ** round(math.log10(self.size))

    def _default_home_height(self) -> float:
        act = self.actuation
        if isinstance(act, Rotary):
            lo, hi = act.angle_limits
            c = act.crank_tips(np.full(6, 0.5 * (lo + hi)))
            horiz = self.platform_points[:, :2] - c[:, :2]
            rise2 = act.rod_length ** 2 - np.sum(horiz * horiz, axis=1)
            if np.any(rise2 <= 0):
                i = int(np.argmin(rise2))
                raise ValueError(f"home_height: leg {i}'s rod ({act.rod_length[i]:g}) is "
                                 "shorter than the horizontal distance from its mid-range "
                                 "crank tip to its platform point: give home_height")
            z = c[:, 2] + np.sqrt(rise2) - self.platform_points[:, 2]
            return float(np.mean(z))
        if self.stroke is None:
            return float(np.max(np.linalg.norm(self.base_points[:, :2], axis=1)))
        target = 0.5 * (self.stroke[0] + self.stroke[1])
        # Mean leg length is increasing in h above the base; bisection is robust and cheap.
        lo, hi = _LOWEST_HOME * self.length_unit, 10.0 * self.stroke[1]
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            d = self.platform_points + np.array([0.0, 0.0, mid]) - self.base_points
            if np.mean(np.linalg.norm(d, axis=1)) < target:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def _check_home(self) -> None:
        home = self.home()
        if isinstance(self.actuation, Rotary):
            self._check_rotary_home(home)
            return
        J, r = K.jacobian_lengths(self.base_points, self.platform_points, home.position,
                                  home.rotation)
        if np.min(r) <= K.MIN_LEG_LENGTH * self.length_unit:
            raise ValueError("home_height: a leg has zero length at the home pose")
        cond = self.condition(J)
        if not np.isfinite(cond) or cond > _SINGULAR_COND:
            raise ValueError(
                f"the layout is singular at its home pose (Jacobian condition {cond:.3g})"
            )

    def _check_rotary_home(self, home: Pose) -> None:
        act = self.actuation
        assert isinstance(act, Rotary)
        row = act.packed()
        J = np.empty((6, 6))
        theta = np.empty(6)
        K.rotary_jacobian_into(row, self.platform_points, np.array(home.position),
                               np.array(home.rotation), J, theta)
        for i in range(6):
            if not np.isfinite(theta[i]):
                raise ValueError(f"home pose unreachable: leg {i}'s rod cannot reach its "
                                 f"platform point at home_height {self.home_height:g}")
        lo, hi = act.angle_limits
        for i in range(6):
            if not lo <= theta[i] <= hi:
                raise ValueError(
                    f"home pose: leg {i}'s servo angle {math.degrees(theta[i]):.4g}° is outside "
                    f"angle_limits [{math.degrees(lo):.4g}°, {math.degrees(hi):.4g}°] (or "
                    "the branch picks the other crank solution)")
        margin = row[K.ACT_MARGIN:K.ACT_MARGIN + 6]
        i = int(np.argmin(margin))
        if not margin[i] > CRANK_SINGULAR_MARGIN:
            raise ValueError(f"home pose: leg {i}'s crank is singular (margin |n̂ᵀw'| = "
                             f"{margin[i]:.3g}: crank and rod in one plane with the shaft "
                             "axis)")
        cond = self.condition(J)
        if not np.isfinite(cond) or cond > _SINGULAR_COND:
            raise ValueError(
                f"the layout is singular at its home pose (Jacobian condition {cond:.3g})"
            )

    @functools.cached_property
    def packed_actuation(self) -> np.ndarray:
        """The actuation's row of the kernels (ACT_*), read-only."""
        row = self.actuation.packed()
        row.setflags(write=False)
        return row

    @property
    def is_rotary(self) -> bool:
        """Whether the legs are servos with cranks and rods (:class:`Rotary`)."""
        return isinstance(self.actuation, Rotary)

    @property
    def actuator_range(self) -> tuple[float, float] | None:
        """The range of the actuator coordinates: the stroke ``(r_min, r_max)`` (m) of a
        prismatic geometry (None without one), the servo ``angle_limits`` (rad) of a rotary
        one."""
        if isinstance(self.actuation, Rotary):
            return self.actuation.angle_limits
        return self.stroke

    @property
    def default_speed(self) -> float:
        """The actuator speed bound ``η`` assumed when none is given (``ik``, ``analyze``,
        ``workspace``): a rotary rig's servos at a hobby servo's "0.1 s / 60°"
        (:data:`~stewart_dnn.actuation.HOBBY_SERVO_SPEED`, rad/s), a prismatic rig's legs
        at the paper's 0.25 m/s (:data:`~stewart_dnn.actuation.PAPER_LEG_SPEED`) in its
        own unit of length (:attr:`length_unit`)."""
        if isinstance(self.actuation, Rotary):
            return HOBBY_SERVO_SPEED
        return PAPER_LEG_SPEED * self.length_unit

    @property
    def speed_unit(self) -> str:
        """The unit of an actuator rate ``τ`` and of ``η``: ``"rad/s"`` for servos,
        ``"m/s"`` for legs (lengths in metres by convention)."""
        return "rad/s" if isinstance(self.actuation, Rotary) else "m/s"

    def condition(self, J: np.ndarray) -> float:
        """The condition number of a Jacobian ``A1`` (eq 19) of this geometry in its own
        unit: of ``A1 diag(1, 1, 1, 1/u, 1/u, 1/u)``, ``u`` = :attr:`length_unit`, whose
        rotational columns (length × rad⁻¹) then count in units of the rig. ``A1`` itself for
        a metre-sized rig; the same number for the rig in any unit of length."""
        u = self.length_unit
        return float(np.linalg.cond(J if u == 1.0 else J * np.array([1.0] * 3 + [1 / u] * 3)))

    # ------------------------------------------------------------------ presets
    @classmethod
    def paper(cls) -> Geometry:
        """The platform of Sec. VII-A, points exactly as listed.

        The paper says the platform circle has radius 1.0 m, but the listed ``b'_i`` lie on
        radius 0.75 m (errata 4); the base points come in coincident pairs (a 6-3 layout).
        The home height 1.0 m is ours (the paper gives no initial pose).
        """
        a = [
            [0.3750, 0.6495, 0.0],
            [0.3750, -0.6495, 0.0],
            [-0.7500, 0.0000, 0.0],
            [0.3750, 0.6495, 0.0],
            [0.3750, -0.6495, 0.0],
            [-0.7500, 0.0000, 0.0],
        ]
        b = [
            [0.7386, 0.1302, 0.0],
            [0.7386, -0.1302, 0.0],
            [-0.4821, 0.5745, 0.0],
            [-0.2565, 0.7048, 0.0],
            [-0.2565, -0.7048, 0.0],
            [-0.4821, -0.5745, 0.0],
        ]
        return cls(a, b, name="paper", home_height=1.0)

    @classmethod
    def symmetric(
        cls,
        base_radius: float,
        platform_radius: float,
        base_spread_deg: float,
        platform_spread_deg: float,
        stroke: tuple[float, float] | None = None,
        home_height: float | None = None,
        name: str = "symmetric",
    ) -> Geometry:
        """The common 6-6 hexapod: three pairs of points on each circle.

        With ``k = i // 2`` and ``s = -1`` for even ``i``, ``+1`` for odd ``i``, leg ``i`` has::

            a_i  at angle 120°·k        + s·β/2        on the base circle (radius R_b)
            b'_i at angle 120°·k + s·60° − s·γ/2      on the platform circle (radius R_p)

        ``β = base_spread_deg`` is the angle between the two base points of a pair (pairs
        centred at 0°, 120°, 240°), ``γ = platform_spread_deg`` the angle between the two
        platform points of a pair (pairs centred at 60°, 180°, 300°). Each leg runs from a
        base pair to the neighbouring platform pair, so legs cross in the familiar zig-zag::

                     b'1  b'2              platform pair at 60°: b'_1 (odd leg 1, k=0)
                    /        \\                                  b'_2 (even leg 2, k=1)
                  a0 a1    a2 a3           base pairs at 0° (a0, a1), 120° (a2, a3)

        Both spreads must lie in ``[0°, 120°)``; ``β = 0`` gives a 3-6 layout.
        """
        for key, val in (("base_radius", base_radius), ("platform_radius", platform_radius)):
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"{key}: expected a positive number, got {val}")
        for key, val in (
            ("base_spread_deg", base_spread_deg),
            ("platform_spread_deg", platform_spread_deg),
        ):
            if not (np.isfinite(val) and 0.0 <= val < 120.0):
                raise ValueError(f"{key}: expected a value in [0, 120), got {val}")
        i = np.arange(6)
        k = i // 2
        s = np.where(i % 2 == 0, -1.0, 1.0)
        beta = np.deg2rad(base_spread_deg)
        gamma = np.deg2rad(platform_spread_deg)
        ang_a = np.deg2rad(120.0) * k + s * beta / 2
        ang_b = np.deg2rad(120.0) * k + s * (np.deg2rad(60.0) - gamma / 2)
        a = np.stack([base_radius * np.cos(ang_a), base_radius * np.sin(ang_a), 0 * ang_a], 1)
        b = np.stack(
            [platform_radius * np.cos(ang_b), platform_radius * np.sin(ang_b), 0 * ang_b], 1
        )
        return cls(a, b, stroke=stroke, name=name, home_height=home_height)

    @classmethod
    def preset(cls, name: str) -> Geometry:
        """A shipped geometry by name (one of :data:`GEOMETRY_PRESETS`)."""
        if name == "paper":
            return cls.paper()
        if name == "hobby":
            return cls.hobby()
        raise ValueError(f"preset: expected one of {', '.join(GEOMETRY_PRESETS)}, got {name!r}")

    @classmethod
    def rotary(cls, actuation: Rotary, platform_points: ArrayLike, name: str = "rotary",
               home_height: SupportsFloat | None = None) -> Geometry:
        """A rotary (6-RSS) platform: servos of ``actuation`` (:class:`Rotary`) on the base,
        rods to ``platform_points`` (``b'_i``, platform frame)."""
        if not isinstance(actuation, Rotary):
            raise ValueError(f"actuation: expected a Rotary, got {type(actuation).__name__}")
        return cls(actuation.shaft_points, platform_points, name=name, home_height=home_height,
                   actuation=actuation)

    @classmethod
    def rotary_symmetric(
        cls,
        base_radius: float,
        platform_radius: float,
        base_spread_deg: float,
        platform_spread_deg: float,
        crank_length: float,
        rod_length: float,
        angle_range_deg: tuple[float, float] = (-60.0, 60.0),
        home_height: float | None = None,
        branch: float = 1.0,
        name: str = "rotary symmetric",
    ) -> Geometry:
        """The hobby 6-RSS rig: three pairs of servos on the base, three pairs of ball
        joints on the platform, the pairs centred at the same angles 0°, 120°, 240°.

        With ``k = i // 2`` and ``s = -1`` for even ``i``, ``+1`` for odd ``i``, leg ``i`` has
        its servo shaft ``s_i`` at angle ``120°·k + s·β/2`` on the base circle (radius
        ``base_radius``, ``β = base_spread_deg`` the angle between a pair's servos) and its
        platform point ``b'_i`` at ``120°·k + s·γ/2`` on the platform circle
        (``γ = platform_spread_deg``). The shaft is horizontal and radial-ish: its crank
        turns in the vertical plane tangent to the base circle, at ``θ = 0`` pointing along
        the tangent away from its pair's partner (``u_i = s·(−sin ψ, cos ψ, 0)``), ``θ > 0``
        lifting it (``a_i = u_i × ẑ``, so ``a_i × u_i = ẑ``). ``crank_length`` (the horn),
        ``rod_length``; ``angle_range_deg`` every servo's range; ``home_height`` when
        omitted: every crank horizontal at home for a symmetric range (mid-range in
        general: see :class:`Geometry`). ``branch`` (``σ = ±1``): +1 for the usual rig, the
        rod above the crank (``docs/rotary.md``).
        """
        for key, val in (("base_radius", base_radius), ("platform_radius", platform_radius),
                         ("crank_length", crank_length), ("rod_length", rod_length)):
            if not (is_number(val) and np.isfinite(val) and val > 0):
                raise ValueError(f"{key}: expected a positive number, got {val}")
        for key, val in (("base_spread_deg", base_spread_deg),
                         ("platform_spread_deg", platform_spread_deg)):
            if not (is_number(val) and np.isfinite(val) and 0.0 <= val < 120.0):
                raise ValueError(f"{key}: expected a value in [0, 120), got {val}")
        i = np.arange(6)
        k = i // 2
        sgn = np.where(i % 2 == 0, -1.0, 1.0)
        psi_b = np.deg2rad(120.0 * k + sgn * base_spread_deg / 2)
        psi_p = np.deg2rad(120.0 * k + sgn * platform_spread_deg / 2)
        zero = np.zeros(6)
        shaft = np.stack([base_radius * np.cos(psi_b), base_radius * np.sin(psi_b), zero], 1)
        b = np.stack([platform_radius * np.cos(psi_p), platform_radius * np.sin(psi_p), zero], 1)
        u = sgn[:, None] * np.stack([-np.sin(psi_b), np.cos(psi_b), zero], 1)
        axes = np.cross(u, np.array([0.0, 0.0, 1.0]))
        try:
            lo, hi = (math.radians(float(v)) for v in angle_range_deg)
        except (TypeError, ValueError):
            raise ValueError(f"angle_range_deg: expected (min, max) in degrees, got "
                             f"{angle_range_deg!r}") from None
        act = Rotary(shaft, axes, crank_length, rod_length, (lo, hi), branch, u)
        return cls.rotary(act, b, name=name, home_height=home_height)

    @classmethod
    def hobby(cls) -> Geometry:
        """A typical hobby-size 6-RSS rig (ours, the shipped rotary preset): servos in pairs
        30° apart on a 75 mm base radius, ball joints in pairs 40° apart on a 55 mm
        platform radius, 25 mm horns, 120 mm rods, servo range ±60°; home height solved
        with the horns horizontal. In metres (the package's length unit for it is 0.1 m)."""
        return cls.rotary_symmetric(0.075, 0.055, 30.0, 40.0, 0.025, 0.12, (-60.0, 60.0),
                                    name="hobby")

    # ------------------------------------------------------------------ poses
    def home(self) -> Pose:
        """Home pose: ``p = (0, 0, home_height)``, ``R = I``."""
        return Pose(np.array([0.0, 0.0, self.home_height]), np.eye(3))

    def within_stroke(self, lengths: np.ndarray, tol: float = 0.0) -> bool:
        """True when every actuator coordinate lies in its range widened by ``tol``: every
        length in ``[r_min - tol, r_max + tol]`` (always without stroke), or for a rotary
        geometry every servo angle in ``angle_limits`` widened by ``tol`` (rad)."""
        rng = self.actuator_range
        if rng is None:
            return True
        lengths = np.asarray(lengths)
        lo, hi = rng
        return bool(np.all(lengths >= lo - tol) and np.all(lengths <= hi + tol))

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict:
        d: dict = {
            "name": self.name,
            "base_points": self.base_points.tolist(),
            "platform_points": self.platform_points.tolist(),
            "home_height": self.home_height,
        }
        if self.stroke is not None:
            d["stroke"] = list(self.stroke)
        if isinstance(self.actuation, Rotary):  # a prismatic file stays as it was
            d["actuation"] = self.actuation.to_dict()
        return d

    @classmethod
    def from_dict(cls, data: dict, source: str = "geometry") -> Geometry:
        """Build from a mapping with keys ``name, base_points, platform_points, stroke,
        home_height, actuation``; unknown or missing keys are errors naming the key.
        ``actuation`` (optional, default prismatic) is a table ``{kind = "prismatic"}`` or
        ``{kind = "rotary", shaft_axes, crank_zero (optional), crank_length, rod_length,
        angle_limits_deg, branch (optional)}`` whose shaft points are ``base_points``."""
        if not isinstance(data, dict):
            raise ValueError(f"{source}: expected a table of keys, got {type(data).__name__}")
        unknown = sorted(set(data) - set(_KEYS))
        if unknown:
            raise ValueError(f"{source}: unknown key {unknown[0]!r} (allowed: {', '.join(_KEYS)})")
        for key in ("base_points", "platform_points"):
            if key not in data:
                raise ValueError(f"{source}: missing key {key!r}")
        name = data.get("name", "")
        if not isinstance(name, str):
            raise ValueError(f"{source}: name: expected a string, got {type(name).__name__}")
        stroke = data.get("stroke")
        if stroke is not None and not (isinstance(stroke, (list, tuple)) and len(stroke) == 2
                                       and all(is_number(v) for v in stroke)):
            raise ValueError(f"{source}: stroke: expected [r_min, r_max] (two numbers, m), "
                             f"got {stroke!r}")
        home_height = data.get("home_height")
        if home_height is not None and not is_number(home_height):
            raise ValueError(f"{source}: home_height: expected a number (m), got {home_height!r}")
        actuation = _actuation_from(data.get("actuation"), data["base_points"], source)
        try:
            return cls(data["base_points"], data["platform_points"], stroke=stroke, name=name,
                       home_height=home_height, actuation=actuation)
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None

    @classmethod
    def load(cls, path: str | Path) -> Geometry:
        """Read a ``.toml`` or ``.json`` file written by :meth:`save` (or by hand).

        Anything wrong with the file (missing, not a regular file, larger than 1 MiB, not
        UTF-8, not valid TOML/JSON, wrong keys, types or shapes, NaN) is a ``ValueError``
        whose message names the path and the key.
        """
        path = Path(path)
        if path.suffix not in (".toml", ".json"):
            raise ValueError(f"{path}: expected a .toml or .json file")
        return cls.from_text(read_text_file(path, "geometry file"), path.suffix, str(path))

    @classmethod
    def from_text(cls, text: str, suffix: str, source: str = "geometry") -> Geometry:
        """A geometry from the text of a ``.toml`` or ``.json`` file (``suffix``), checked as
        :meth:`load` checks a file (errors name ``source`` and the key)."""
        if suffix not in (".toml", ".json"):
            raise ValueError(f"{source}: expected a .toml or .json file")
        try:
            data = json.loads(text) if suffix == ".json" else toml_loads(text)
        except RecursionError:
            raise ValueError(f"{source}: nested too deeply to be a geometry file") from None
        except ValueError as exc:  # JSONDecodeError, TOMLDecodeError, over-long integers
            kind = "JSON" if suffix == ".json" else "TOML"
            raise ValueError(f"{source}: not valid {kind} ({exc})") from None
        return cls.from_dict(data, source=source)

    def to_text(self, suffix: str) -> str:
        """The text of this geometry's ``.toml`` or ``.json`` file (``suffix``): what
        :meth:`save` writes and :meth:`from_text` reads back."""
        d = self.to_dict()
        if suffix == ".json":
            return json.dumps(d, indent=2) + "\n"
        if suffix == ".toml":
            return _to_toml(d)
        raise ValueError(f"{suffix or 'no suffix'}: expected a .toml or .json file")

    def save(self, path: str | Path) -> None:
        """Write to ``.toml`` or ``.json`` (chosen by the suffix); :meth:`load` reads it back."""
        path = Path(path)
        if path.suffix not in (".toml", ".json"):
            raise ValueError(f"{path}: expected a .toml or .json file")
        path.write_text(self.to_text(path.suffix))

    def __repr__(self) -> str:
        kind = ", actuation='rotary'" if isinstance(self.actuation, Rotary) else ""
        return (f"Geometry(name={self.name!r}, stroke={self.stroke}, "
                f"home_height={self.home_height:.4g}{kind})")


_PRISMATIC = Prismatic()


def _actuation_from(spec: object, base_points: object, source: str) -> Actuation | None:
    """The ``actuation`` table of a geometry file (None: prismatic)."""
    if spec is None:
        return None
    if not isinstance(spec, dict):
        raise ValueError(f"{source}: actuation: expected a table with kind = \"prismatic\" or "
                         f"\"rotary\", got {type(spec).__name__}")
    kind = spec.get("kind")
    if kind == "prismatic":
        if set(spec) != {"kind"}:
            extra = sorted(set(spec) - {"kind"})[0]
            raise ValueError(f"{source}: actuation.{extra}: not allowed for kind = prismatic")
        return _PRISMATIC
    if kind != "rotary":
        raise ValueError(f"{source}: actuation.kind: expected \"prismatic\" or \"rotary\", "
                         f"got {kind!r}")
    try:
        shaft = as_matrix(base_points, 3, "base_points", rows=6)
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    return Rotary.from_dict(spec, shaft, source)


def _to_toml(d: dict) -> str:
    lines = []
    tables = {key: val for key, val in d.items() if isinstance(val, dict)}
    for key, val in d.items():
        if isinstance(val, dict):
            continue
        if isinstance(val, str):
            lines.append(f"{key} = {json.dumps(val)}")
        elif isinstance(val, list) and val and isinstance(val[0], list):
            rows = ",\n".join("  [" + ", ".join(repr(float(x)) for x in row) + "]" for row in val)
            lines.append(f"{key} = [\n{rows},\n]")
        elif isinstance(val, list):
            lines.append(f"{key} = [" + ", ".join(repr(float(x)) for x in val) + "]")
        else:
            lines.append(f"{key} = {float(val)!r}")
    for key, val in tables.items():
        lines.append(f"\n[{key}]")
        lines.append(_to_toml(val).rstrip("\n"))
    return "\n".join(lines) + "\n"
