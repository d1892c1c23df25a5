"""A physics plant on MuJoCo: mass, gravity, joint damping, servo lag and a soft loop closure.

:class:`MujocoPlant` generates an MJCF model from any :class:`~stewart_dnn.geometry.Geometry`
(no hand-written file per platform) and steps it with MuJoCo:

* a fixed base; each leg ``i`` is a *cylinder* body on a ball joint at ``a_i`` whose z axis
  points along the leg, carrying a *piston* body on a slide joint along that axis. The
  slide joint's value is the leg length ``r_i`` (its ``ref`` is the initial length, and the
  piston's tip is its body origin at distance ``r_i`` from ``a_i``);
* the platform is a free body whose frame is the platform frame (``x = p + R x'``); sites
  at its points ``b'_i`` are tied to the pistons' tips by ``connect`` equalities, which
  close the six kinematic loops;
* a velocity servo on each slide joint, ``f_i = k_v (τ_i − ṙ_i)``: the leg command ``τ`` is
  the servo's set point, so a loaded leg lags (sags at ``f_i / k_v`` with ``τ = 0``);
* gravity along −z, masses from the keyword arguments, inertias computed by MuJoCo from the
  geoms' shapes; no contacts (the base points may coincide, as in the paper's 6-3 layout).

A rotary (6-RSS) geometry (``docs/rotary.md``) gets its own model: each servo ``i`` is a
*crank* body on a hinge joint about the shaft axis ``a_i`` at ``s_i`` (the hinge's value is
the servo angle ``θ_i``: its ``ref`` is the initial angle), carrying a *rod* body on a ball
joint at the crank tip, whose tip site is tied to ``b'_i`` by the same ``connect``
equality; a velocity servo on each hinge, ``M_i = k_v (τ_i − θ̇_i)`` (N m), and
:meth:`MujocoPlant.actuator_forces` are those servo torques. Its defaults are a hobby rig's
(:data:`ROTARY_DEFAULTS`).

The pose the controller reads (:attr:`MujocoPlant.pose`) is the platform body's pose in
MuJoCo (``xpos``, ``xmat``) — the "sensor" —, never the controller's own model. The loop
closures are soft: :meth:`MujocoPlant.constraint_error` reports how far each tip is from
its ``b_i``. Why the parameters are what they are: ``docs/mujoco.md``.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from .._validate import check_value
from ..actuation import Rotary
from ..errors import KinematicsError, StewartDnnError
from ..geometry import Geometry
from ..kinematics import leg_lengths
from ..pose import Pose

__all__ = ["MujocoPlant", "MUJOCO_DEFAULTS", "MUJOCO_OPTION_KINDS", "ROTARY_DEFAULTS", "mjcf",
           "mujoco_options", "import_mujoco"]

# Defaults: measured on the paper geometry with a 5 kg payload (docs/mujoco.md).
MUJOCO_DEFAULTS: dict[str, Any] = {
    "payload_mass": 5.0,  # kg: the moving platform with its payload
    "leg_mass": 0.5,  # kg per leg, half in the cylinder, half in the piston
    "timestep": 1e-4,  # s: physics step (10 per 1 kHz control tick)
    "servo_gain": 5000.0,  # N s/m: k_v of each leg's velocity servo
    "joint_damping": 1.0,  # N s/m on the slides, N m s/rad on the ball joints
    "constraint_timeconst": None,  # s: solref[0] of the loop closures; None: 2 timesteps
    "constraint_dampratio": 1.0,  # solref[1]: critically damped loop closures
    "gravity": 9.81,  # m/s^2, along -z of the base frame
    "integrator": "implicitfast",
}
#: What each option must be (kinds of :func:`~stewart_dnn._validate.check_value`); a
#: scenario's ``[plant]`` table is checked against the same kinds.
MUJOCO_OPTION_KINDS = {
    "payload_mass": "pos", "leg_mass": "pos", "timestep": "pos", "servo_gain": "nonneg",
    "joint_damping": "nonneg", "constraint_timeconst": "pos", "constraint_dampratio": "pos",
    "gravity": "nonneg", "integrator": "str",
}
assert set(MUJOCO_OPTION_KINDS) == set(MUJOCO_DEFAULTS)
#: The defaults that differ for a rotary (6-RSS) geometry: a hobby rig's (ours).
ROTARY_DEFAULTS: dict[str, Any] = {
    "payload_mass": 0.3,  # kg: a 3-D-printed platform with a small payload
    "leg_mass": 0.02,  # kg per leg, half in the crank (horn), half in the rod
    "servo_gain": 5.0,  # N m s/rad: k_v of each servo's velocity loop
    "joint_damping": 1e-3,  # N m s/rad on the hinges and the rods' ball joints
}
# kg m²: a servo's rotor inertia seen through its gearbox (hinge armature; ours, below a
# hobby servo's ~1e-3). Without it the light cranks and the stiff velocity loop make the
# physics step diverge at the 1e-4 s timestep (docs/rotary.md).
SERVO_ARMATURE = 1e-4
_INTEGRATORS = ("implicitfast", "implicit", "RK4", "Euler")
# dt must be this close (relative) to a whole number of physics steps.
_DT_REL_TOL = 1e-9
# A loop closure open by more than this fraction of the mean leg length means the
# simulation has blown up (a stable run stays below 1e-4 of it; docs/mujoco.md).
_BROKEN_LOOP = 1e-2


def import_mujoco():
    """``import mujoco``, or a :class:`StewartDnnError` saying why not. MuJoCo picks its
    OpenGL backend from ``MUJOCO_GL`` at import, and fails to import at all when that
    backend's library is missing (e.g. ``MUJOCO_GL=osmesa`` without OSMesa)."""
    try:
        import mujoco
    except Exception as exc:  # ImportError, or the GL backend's AttributeError/OSError
        gl = os.environ.get("MUJOCO_GL")
        hint = (f" with MUJOCO_GL={gl} (unset it, or choose a backend this machine has)"
                if gl else " (pip install 'mujoco>=3.2.3')")
        raise StewartDnnError(f"cannot import mujoco{hint}: {type(exc).__name__}: {exc}"
                              ) from None
    return mujoco


def _fmt(v: float) -> str:
    return repr(float(v))


def _vec(v: np.ndarray) -> str:
    return " ".join(_fmt(x) for x in v)


def quat_z_to(u: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of the smallest rotation taking +z to the unit ``u``."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ u)
    if c < -1.0 + 1e-12:  # straight down: any half turn about a horizontal axis
        return np.array([0.0, 1.0, 0.0, 0.0])
    q = np.concatenate([[1.0 + c], np.cross(z, u)])
    return q / np.linalg.norm(q)


def _quat_from_matrix(R: np.ndarray) -> np.ndarray:
    mujoco = import_mujoco()
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).reshape(9))
    return q


def mujoco_options(options: dict[str, Any], rotary: bool = False) -> dict[str, Any]:
    """``options`` checked (each error names its key) and completed with the defaults (for
    a rotary geometry, ``rotary``, :data:`ROTARY_DEFAULTS` first)."""
    unknown = sorted(set(options) - set(MUJOCO_DEFAULTS))
    if unknown:
        raise ValueError(f"{unknown[0]}: not a MuJoCo plant option "
                         f"(allowed: {', '.join(MUJOCO_DEFAULTS)})")
    opts = {**MUJOCO_DEFAULTS, **(ROTARY_DEFAULTS if rotary else {}),
            **{k: v for k, v in options.items() if v is not None}}
    for key, kind in MUJOCO_OPTION_KINDS.items():
        if opts[key] is not None:  # constraint_timeconst: None is its default
            check_value(opts[key], kind, key)
    tc = opts["constraint_timeconst"]
    if tc is None:
        # The stiffest loop closure the integrator can resolve: MuJoCo's refsafe clamp.
        opts["constraint_timeconst"] = 2.0 * opts["timestep"]
    elif tc < 2.0 * opts["timestep"] * (1 - 1e-12):
        # MuJoCo would silently use 2 timesteps instead; refuse rather than misreport.
        raise ValueError(
            f"constraint_timeconst: {tc:g} s is below two timesteps "
            f"({2 * opts['timestep']:g} s), which MuJoCo clamps to; use at least that")
    if opts["integrator"] not in _INTEGRATORS:
        raise ValueError(f"integrator: expected one of {', '.join(_INTEGRATORS)}, "
                         f"got {opts['integrator']!r}")
    return opts


def _frame(x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The rotation whose columns are ``x``, ``z × x``, ``z`` (``x ⊥ z``, both unit)."""
    return np.stack([x, np.cross(z, x), z], axis=1)


def _rotary_parts(geometry: Geometry, pose0: Pose, o: dict[str, Any], size: float,
                  solref: str, damp: str) -> tuple[list[str], list[str], list[str]]:
    """The servo-crank-rod chains of a rotary geometry: bodies, loop closures, servos."""
    from ..kinematics import actuator_coordinates

    act = geometry.actuation
    assert isinstance(act, Rotary)
    theta0 = actuator_coordinates(geometry, pose0)
    tips = act.crank_tips(theta0)
    b = pose0.position + geometry.platform_points @ pose0.rotation.T
    radius = 0.03 * size
    lo, hi = act.angle_limits
    m = 0.5 * o["leg_mass"]
    legs, closures, servos = [], [], []
    for i in range(6):
        a = act.shaft_axes[i]
        w = np.cos(theta0[i]) * act.crank_zero[i] + np.sin(theta0[i]) * act.crank_perp[i]
        Rc = _frame(w, a)  # x along the crank at θ0, z the shaft axis: the hinge turns it
        n = (b[i] - tips[i]) / np.linalg.norm(b[i] - tips[i])
        x = w - (w @ n) * n
        x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-9 else np.cross(n, a)
        Rr = _frame(x / np.linalg.norm(x), n)  # z along the rod
        h, d = act.crank_length[i], act.rod_length[i]
        legs.append(f"""
    <body name="crank{i}" pos="{_vec(act.shaft_points[i])}" quat="{_vec(_quat_from_matrix(Rc))}">
      <joint name="hinge{i}" type="hinge" axis="0 0 1" ref="{_fmt(theta0[i])}"
             damping="{damp}" armature="{_fmt(SERVO_ARMATURE)}"
             range="{_fmt(lo)} {_fmt(hi)}" limited="true"/>
      <geom name="crank{i}" type="capsule" fromto="0 0 0 {_fmt(h)} 0 0"
            size="{_fmt(radius)}" mass="{_fmt(m)}" rgba="0.55 0.55 0.6 1"/>
      <body name="rod{i}" pos="{_fmt(h)} 0 0" quat="{_vec(_quat_from_matrix(Rc.T @ Rr))}">
        <joint name="rodball{i}" type="ball" damping="{damp}"/>
        <geom name="rod{i}" type="capsule" fromto="0 0 0 0 0 {_fmt(d)}"
              size="{_fmt(0.5 * radius)}" mass="{_fmt(m)}" rgba="0.8 0.8 0.85 1"/>
        <site name="tip{i}" pos="0 0 {_fmt(d)}" size="{_fmt(0.8 * radius)}"/>
      </body>
    </body>""")
        closures.append(f'    <connect name="loop{i}" site1="tip{i}" site2="anchor{i}" '
                        f'solref="{solref}"/>')
        servos.append(f'    <velocity name="servo{i}" joint="hinge{i}" '
                      f'kv="{_fmt(o["servo_gain"])}"/>')
    return legs, closures, servos


def mjcf(geometry: Geometry, pose0: Pose, **options: Any) -> str:
    """The MJCF text of the plant for ``geometry`` at ``pose0`` (see the module doc)."""
    o = mujoco_options(options, rotary=geometry.is_rotary)
    if geometry.is_rotary:
        return _mjcf_rotary(geometry, pose0, o)
    a, bp = geometry.base_points, geometry.platform_points
    b = pose0.position + bp @ pose0.rotation.T
    r0 = leg_lengths(geometry, pose0)
    size = float(max(np.max(np.linalg.norm(a[:, :2], axis=1)),
                     np.max(np.linalg.norm(bp[:, :2], axis=1))))
    leg_radius = 0.025 * size
    mc = mp = 0.5 * o["leg_mass"]
    solref = f'{_fmt(o["constraint_timeconst"])} {_fmt(o["constraint_dampratio"])}'
    damp = _fmt(o["joint_damping"])
    rng = ""
    if geometry.stroke is not None:
        rng = f' range="{_fmt(geometry.stroke[0])} {_fmt(geometry.stroke[1])}" limited="true"'
    legs, closures, servos = [], [], []
    for i in range(6):
        u = (b[i] - a[i]) / r0[i]
        lc = 0.55 * r0[i]  # cylinder and piston overlap around mid-stroke
        legs.append(f"""
    <body name="cylinder{i}" pos="{_vec(a[i])}" quat="{_vec(quat_z_to(u))}">
      <joint name="ball{i}" type="ball" damping="{damp}"/>
      <geom name="cylinder{i}" type="cylinder" fromto="0 0 0 0 0 {_fmt(lc)}"
            size="{_fmt(leg_radius)}" mass="{_fmt(mc)}" rgba="0.55 0.55 0.6 1"/>
      <body name="piston{i}" pos="0 0 {_fmt(r0[i])}">
        <joint name="slide{i}" type="slide" axis="0 0 1" ref="{_fmt(r0[i])}"
               damping="{damp}"{rng}/>
        <geom name="piston{i}" type="cylinder" fromto="0 0 {_fmt(-lc)} 0 0 0"
              size="{_fmt(0.6 * leg_radius)}" mass="{_fmt(mp)}" rgba="0.8 0.8 0.85 1"/>
        <site name="tip{i}" size="{_fmt(0.8 * leg_radius)}"/>
      </body>
    </body>""")
        closures.append(f'    <connect name="loop{i}" site1="tip{i}" site2="anchor{i}" '
                        f'solref="{solref}"/>')
        servos.append(f'    <velocity name="servo{i}" joint="slide{i}" '
                      f'kv="{_fmt(o["servo_gain"])}"/>')
    return _model(geometry, pose0, o, legs, closures, servos, size, leg_radius,
                  "Slide joint i's value is leg i's length r_i (m)")


def _mjcf_rotary(geometry: Geometry, pose0: Pose, o: dict[str, Any]) -> str:
    a, bp = geometry.base_points, geometry.platform_points
    size = float(max(np.max(np.linalg.norm(a[:, :2], axis=1)),
                     np.max(np.linalg.norm(bp[:, :2], axis=1))))
    solref = f'{_fmt(o["constraint_timeconst"])} {_fmt(o["constraint_dampratio"])}'
    legs, closures, servos = _rotary_parts(geometry, pose0, o, size, solref,
                                           _fmt(o["joint_damping"]))
    return _model(geometry, pose0, o, legs, closures, servos, size, 0.03 * size,
                  "Hinge joint i's value is servo i's angle θ_i (rad)")


def _model(geometry: Geometry, pose0: Pose, o: dict[str, Any], legs: list[str],
           closures: list[str], servos: list[str], size: float, leg_radius: float,
           joints: str) -> str:
    """The whole MJCF around the legs' bodies, loop closures and servos."""
    bp = geometry.platform_points
    plat_radius = float(np.max(np.linalg.norm(bp[:, :2], axis=1)))
    base_radius = float(np.max(np.linalg.norm(geometry.base_points[:, :2], axis=1)))
    anchors = "\n".join(
        f'      <site name="anchor{i}" pos="{_vec(bp[i])}" size="{_fmt(0.8 * leg_radius)}" '
        f'rgba="0.9 0.3 0.2 1"/>' for i in range(6))
    q0 = _quat_from_matrix(pose0.rotation)
    return f"""<mujoco model="stewart-{geometry.name or 'platform'}">
  <!-- Generated by stewart_dnn.plants.mujoco.mjcf from a Geometry. SI units.
       {joints}; the free body "platform" is the
       platform frame (x = p + R x'); connect equalities close the loops at b'_i. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_fmt(o['timestep'])}" integrator="{o['integrator']}"
          gravity="0 0 {_fmt(-o['gravity'])}">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0"/>
  </default>
  <visual>
    <global offwidth="1280" offheight="960"/>
  </visual>
  <worldbody>
    <light pos="0 0 {_fmt(4 * size + pose0.position[2])}" dir="0 0 -1" directional="true"/>
    <geom name="base" type="cylinder" pos="0 0 {_fmt(-0.01 * size)}"
          size="{_fmt(1.1 * base_radius)} {_fmt(0.01 * size)}" rgba="0.3 0.35 0.4 1"/>
{''.join(legs)}
    <body name="platform" pos="{_vec(pose0.position)}" quat="{_vec(q0)}">
      <freejoint name="platform"/>
      <geom name="platform" type="cylinder" size="{_fmt(plat_radius)} {_fmt(0.01 * size)}"
            mass="{_fmt(o['payload_mass'])}" rgba="0.2 0.45 0.8 0.5"/>
      <site name="end_effector" size="{_fmt(leg_radius)}" rgba="1 0.8 0 1"/>
{anchors}
    </body>
  </worldbody>
  <equality>
{chr(10).join(closures)}
  </equality>
  <actuator>
{chr(10).join(servos)}
  </actuator>
</mujoco>
"""


class MujocoPlant:
    """Six servo-driven legs (prismatic, or servo-crank-rod chains of a rotary geometry) and
    a payload, simulated by MuJoCo.

    Parameters
    ----------
    geometry, pose0
        The platform and its initial pose (at rest; the servos hold zero speed).
    payload_mass, leg_mass, timestep, servo_gain, joint_damping, constraint_timeconst,
    constraint_dampratio, gravity, integrator
        See :data:`MUJOCO_DEFAULTS` (kg, kg per leg, s, N s/m, N s/m, s, –, m/s², name).

    Same interface as :class:`~stewart_dnn.plants.KinematicPlant` (``pose``, ``lengths``,
    ``apply(tau, dt)``), plus :meth:`constraint_error`, :meth:`leg_forces` and
    :meth:`model_xml`. ``model`` and ``data`` are the MuJoCo objects.
    """

    def __init__(self, geometry: Geometry, pose0: Pose | None = None, **options: Any) -> None:
        mujoco = import_mujoco()
        if not isinstance(geometry, Geometry):
            raise ValueError(f"geometry: expected a Geometry, got {type(geometry).__name__}")
        pose0 = geometry.home() if pose0 is None else pose0
        if not isinstance(pose0, Pose):
            raise ValueError(f"pose0: expected a Pose, got {type(pose0).__name__}")
        self.geometry = geometry
        rotary = geometry.is_rotary
        self.options = mujoco_options(options, rotary=rotary)
        if rotary:
            from ..kinematics import actuator_coordinates

            r0 = actuator_coordinates(geometry, pose0)
            if not geometry.within_stroke(r0):
                raise KinematicsError(f"pose0: servo angles {np.round(r0, 4).tolist()} rad "
                                      f"are outside the angle limits {geometry.actuator_range}")
            scale = float(np.mean(geometry.actuation.rod_length))  # type: ignore[union-attr]
        else:
            r0 = leg_lengths(geometry, pose0)
            if not geometry.within_stroke(r0):
                raise KinematicsError(f"pose0: leg lengths {np.round(r0, 4).tolist()} are "
                                      f"outside the stroke {geometry.stroke}")
            scale = float(np.mean(r0))
        self._xml = mjcf(geometry, pose0, **self.options)
        self.model = mujoco.MjModel.from_xml_string(self._xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        joint = "hinge" if rotary else "slide"  # the actuated joint: its value is q_i
        self._slide_q = np.array([m.jnt_qposadr[m.joint(f"{joint}{i}").id] for i in range(6)])
        self._slide_v = np.array([m.jnt_dofadr[m.joint(f"{joint}{i}").id] for i in range(6)])
        self._body = m.body("platform").id
        self._tips = np.array([m.site(f"tip{i}").id for i in range(6)])
        self._anchors = np.array([m.site(f"anchor{i}").id for i in range(6)])
        self._mj = mujoco
        self._broken = _BROKEN_LOOP * scale
        mujoco.mj_forward(m, self.data)
        self.physics_wall_s = 0.0  # wall time spent inside MuJoCo's step
        self.physics_steps = 0

    def model_xml(self) -> str:
        """The generated MJCF (save it and open it in MuJoCo's viewer: ``python -m
        mujoco.viewer --mjcf=plant.xml``)."""
        return self._xml

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def lengths(self) -> np.ndarray:
        """The actuated joints' values: leg lengths (6,), m (slides), or a rotary
        geometry's servo angles, rad (hinges)."""
        return self.data.qpos[self._slide_q].copy()

    @property
    def leg_rates(self) -> np.ndarray:
        return self.data.qvel[self._slide_v].copy()

    @property
    def pose(self) -> Pose:
        """The platform body's pose in MuJoCo (the sensor reading)."""
        d = self.data
        return Pose(d.xpos[self._body].copy(), d.xmat[self._body].reshape(3, 3).copy())

    def constraint_error(self) -> float:
        """Max over legs of the distance (m) between the piston's tip and its ``b_i``."""
        x = self.data.site_xpos
        return float(np.max(np.linalg.norm(x[self._tips] - x[self._anchors], axis=1)))

    def leg_forces(self) -> np.ndarray:
        """The force (6,), N, each servo applied along its leg in the last step (+ extends);
        for a rotary geometry the servo torques, N m (positive the way θ grows)."""
        return self.data.actuator_force.copy()

    def actuator_forces(self) -> np.ndarray:
        """What each servo applied in the last step: leg forces (N) or, on a rotary
        geometry, servo torques (N m) — :meth:`leg_forces` by its general name."""
        return self.data.actuator_force.copy()

    def apply(self, tau: np.ndarray, dt: float) -> Pose:
        """Set the servos' speed set points to ``tau`` (6,), m/s, for ``dt`` seconds (a whole
        number of physics timesteps); return the new pose of the platform body."""
        tau = np.asarray(tau, dtype=np.float64)
        if tau.shape != (6,) or not np.all(np.isfinite(tau)):
            raise ValueError(f"tau: expected 6 finite leg rates, got {tau!r}")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt: expected a positive number, got {dt}")
        h = self.timestep
        n = int(round(dt / h))
        if n < 1 or abs(n * h - dt) > _DT_REL_TOL * dt:
            raise ValueError(f"dt: {dt:g} s is not a whole number of physics timesteps "
                             f"({h:g} s)")
        mj, m, d = self._mj, self.model, self.data
        d.ctrl[:] = tau
        bad = mj.mjtWarning.mjWARN_BADQACC
        before = int(d.warning[bad].number)
        w0 = time.perf_counter()
        mj.mj_step(m, d, nstep=n)
        # mj_step leaves xpos/site_xpos at the state before the last integration: refresh.
        mj.mj_kinematics(m, d)
        self.physics_wall_s += time.perf_counter() - w0
        self.physics_steps += n
        gap = self.constraint_error()
        if (int(d.warning[bad].number) > before or not np.all(np.isfinite(d.qpos))
                or not gap < self._broken):
            # MuJoCo resets the state on a bad acceleration, and a stiff servo can tear the
            # loops open without one: never carry on silently.
            # No time in the message: the caller knows when it sent the command (a run's
            # message says "the run stopped at t = …: " before this).
            raise KinematicsError(
                f"the MuJoCo simulation diverged while this command was held for {dt:g} s "
                f"(loop closure error {gap:.3g} m; timestep {h:g} s, servo gain "
                f"{self.options['servo_gain']:g} N s/m); see docs/mujoco.md")
        return self.pose

    def metrics(self) -> dict[str, float | int]:
        """Plant-level numbers for a run's metrics."""
        return {"physics_steps": self.physics_steps,
                "physics_wall_s": float(self.physics_wall_s),
                "physics_timestep_s": self.timestep}
