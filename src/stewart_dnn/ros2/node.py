"""The ROS 2 node of ``stewart-dnn ros2`` (``docs/ros2.md``): a :class:`Supervisor` ticked
by an rclpy timer.

Topics, relative to the node's namespace ``NS``:

* in ``NS/target_pose`` (``geometry_msgs/PoseStamped``, base frame): a held target
  (:meth:`Supervisor.set_target`); ``NS/joint_states`` (``sensor_msgs/JointState``, joints
  ``leg_0..leg_5``): the measured actuator positions (:meth:`Supervisor.measure`, stamped
  with their time of arrival: the node's clock, not the sender's);
* out ``NS/commands`` (``std_msgs/Float64MultiArray``): the six actuator velocities, every
  tick; ``NS/pose`` (``geometry_msgs/PoseStamped``): forward kinematics of the last accepted
  measurement; ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``, :data:`DIAGNOSTICS_HZ`).

Every callback runs in one thread (a single-threaded executor): the timer, the two
subscriptions and the parameter service never run at once, so they share the supervisor
without a lock. A message that :mod:`.messages` refuses is counted and dropped with a
throttled warning; a command is checked once more against the speed bound in force before it
is published (a zero command in its place otherwise).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ..errors import StewartDnnError
from ..supervisor import Supervisor, SupervisorOptions
from .messages import quaternion_xyzw, read_joint_positions, read_target
from .names import LEG_NAMES
from .setup import DIAGNOSTICS_HZ, NodeSettings, RigSetup
from .stats import TickStats

__all__ = ["StewartNode", "NODE_NAME", "PARAMETERS"]

NODE_NAME = "stewart_dnn"
#: the parameters settable while the node runs (``ros2 param set``)
PARAMETERS = ("eta", "gain", "orientation_gain", "acceleration")
_WARN_EVERY = 1.0  # s between two warnings of one kind
# how far a command may be beyond the speed bound in force before it is not published: the
# round-off of a clipped value, nothing more
_BOUND_TOL = 1e-9

_LEVEL = {"stale": DiagnosticStatus.STALE, "stopped": DiagnosticStatus.WARN,
          "waiting": DiagnosticStatus.WARN}


class StewartNode(Node):
    """The supervised controller of ``rig`` on ROS 2 (the module's doc says what goes in and
    out). ``fake_hardware`` in ``settings`` runs that plant here, ticked with the commands,
    and publishes its joint states in place of a rig's."""

    def __init__(self, rig: RigSetup, settings: NodeSettings,
                 options: SupervisorOptions | None = None) -> None:
        super().__init__(NODE_NAME, namespace=settings.namespace)
        sc = rig.scenario
        self.rig, self.settings = rig, settings
        self.dt = 1.0 / float(sc.rate)
        self.options = options or SupervisorOptions(state_timeout=settings.state_timeout,
                                                    acceleration=settings.acceleration,
                                                    period=self.dt)
        self.supervisor = Supervisor(sc.controller(), options=self.options)
        #: the speed bound the node was started with: a parameter may lower it, never raise it
        self.eta_max = float(sc.eta)
        #: the node's own counts (the supervisor's: ``supervisor.counts``)
        self.counts = {"malformed_target": 0, "malformed_joint_states": 0,
                       "withheld_commands": 0, "plant_refused": 0}
        self.stats = TickStats()
        self._fresh = False  # a measurement accepted since the last tick
        self._status, self._reason = self.supervisor.status, ""  # the last tick's
        self._tau = np.zeros(6)
        self._zero = np.zeros(6)
        self.plant = self._fake_plant() if settings.fake_hardware else None
        self._plant_t: float | None = None  # the fake plant's last step (monotonic s)
        self._declare_parameters(sc)
        reliable = QoSProfile(depth=10)
        self._commands = self.create_publisher(Float64MultiArray, "commands", reliable)
        self._pose_pub = self.create_publisher(PoseStamped, "pose", reliable)
        self._diag = self.create_publisher(DiagnosticArray, "/diagnostics", reliable)
        self._command_msg = Float64MultiArray()
        self._command_msg.layout.dim = [MultiArrayDimension(label="leg", size=6, stride=6)]
        self.create_subscription(PoseStamped, "target_pose", self._on_target, reliable)
        if self.plant is None:
            self.create_subscription(JointState, "joint_states", self._on_joint_states,
                                     qos_profile_sensor_data)
        else:
            self._joints_pub = self.create_publisher(JointState, "joint_states",
                                                     qos_profile_sensor_data)
            self._measure_plant(time.monotonic())
        if settings.follow:
            self.supervisor.follow()
        self.create_timer(self.dt, self._tick)
        self.create_timer(1.0 / DIAGNOSTICS_HZ, self._publish_diagnostics)

    # ------------------------------------------------------------------ parameters
    def _declare_parameters(self, sc: Any) -> None:
        any_number = ParameterDescriptor(dynamic_typing=True)  # 1 as well as 1.0
        self.declare_parameter("eta", float(sc.eta), _described(
            any_number, f"actuator speed bound (m/s or rad/s), at most {sc.eta:g}"))
        ctrl = self.supervisor.controller
        self.declare_parameter("gain", float(sc.gain), _described(
            any_number, f"task feedback gain K (1/s), positive, at most the rate {sc.rate:g}"))
        self.declare_parameter("orientation_gain", float(ctrl.orientation_gain),
                               _described(any_number, "orientation feedback gain (1/s)"))
        a = self.supervisor.acceleration
        self.declare_parameter("acceleration", 0.0 if a is None else float(np.max(a)), _described(
            any_number, "actuator acceleration limit (m/s² or rad/s²; 0: none)"))
        self.add_on_set_parameters_callback(self._on_parameters)

    def _on_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Every parameter of the request checked first, then all applied: a bad one changes
        nothing, and says why."""
        checked = []
        for param in params:
            if param.name not in PARAMETERS:
                continue  # not ours (e.g. use_sim_time): another callback's to judge
            value, reason = self._check_parameter(param.name, param.value)
            if value is None:
                return SetParametersResult(successful=False, reason=f"{param.name}: {reason}")
            checked.append((param.name, value))
        for name, value in checked:
            try:
                self._apply_parameter(name, value)
            except (ValueError, StewartDnnError) as exc:
                return SetParametersResult(successful=False, reason=f"{name}: {exc}")
        return SetParametersResult(successful=True)

    def _check_parameter(self, name: str, value: object) -> tuple[float | None, str]:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return None, f"expected a number, got {value!r}"
        x = float(value)
        if not (math.isfinite(x) and x >= 0.0):
            return None, f"expected a non-negative finite number, got {value!r}"
        if x == 0.0 and name in ("eta", "gain"):
            return None, ("0 would stop every actuator for good (eta) or never reach a "
                          "target (gain): expected a positive number")
        if name == "eta" and x > self.eta_max:
            return None, (f"{x:g} is above the speed bound the node started with "
                          f"({self.eta_max:g}): it can be lowered at run time, not raised")
        if name == "gain" and x > self.rig.scenario.rate:
            return None, (f"{x:g} 1/s is above the control rate {self.rig.scenario.rate:g} Hz "
                          "(K·dt > 1 overshoots every tick)")
        return x, ""

    def _apply_parameter(self, name: str, value: float) -> None:
        sup = self.supervisor
        if name == "eta":
            sup.set_eta(value)
        elif name == "gain":
            sup.set_gain(value)
        elif name == "orientation_gain":
            sup.set_orientation_gain(value)
        else:
            sup.set_acceleration(value if value > 0 else None)

    # ------------------------------------------------------------------ inputs
    def _on_target(self, msg: PoseStamped) -> None:
        target, reason = read_target(msg, self.settings.frame)
        if target is None:
            self.counts["malformed_target"] += 1
            self.get_logger().warning(f"target_pose dropped: {reason}",
                                      throttle_duration_sec=_WARN_EVERY)
            return
        refused = self.supervisor.set_target(*target)
        if refused is not None:
            self.get_logger().warning(f"target_pose refused: {refused}",
                                      throttle_duration_sec=_WARN_EVERY)

    def _on_joint_states(self, msg: JointState) -> None:
        r, reason = read_joint_positions(msg)
        if r is None:
            self.counts["malformed_joint_states"] += 1
            self.get_logger().warning(f"joint_states dropped: {reason}",
                                      throttle_duration_sec=_WARN_EVERY)
            return
        self._measure(time.monotonic(), r)

    def _measure(self, t: float, r: np.ndarray) -> None:
        refused = self.supervisor.measure(t, r)
        if refused is not None:
            self.get_logger().warning(f"joint_states refused: {refused}",
                                      throttle_duration_sec=_WARN_EVERY)
            return
        self._fresh = True

    # ------------------------------------------------------------------ the tick
    def _tick(self) -> None:
        now = time.monotonic()
        self.stats.tick(now)
        out = self.supervisor.tick(now)
        self._status, self._reason = out.status, out.reason
        tau = self._within_bound(out.tau)
        self.publish_command(tau)
        if self.plant is not None:
            self._step_plant(tau, now)
        if self._fresh:
            self._fresh = False
            self._publish_pose()

    def _within_bound(self, tau: np.ndarray) -> np.ndarray:
        """``tau`` when it is finite and within the speed bound in force, else a zero
        command (counted): the last check before anything leaves the node."""
        box = self.supervisor.controller.box
        if box is None:
            box = np.full(6, self.eta_max)
        ok = bool(np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= box * (1 + _BOUND_TOL)))
        if not ok:
            self.counts["withheld_commands"] += 1
            self.get_logger().error(f"command {np.asarray(tau).tolist()} is beyond the speed "
                                    f"bound {box.tolist()}: a zero command sent instead",
                                    throttle_duration_sec=_WARN_EVERY)
            return self._zero
        self.stats.command(float(np.max(np.abs(tau) / np.where(box > 0, box, np.inf))))
        return tau

    def publish_command(self, tau: np.ndarray) -> None:
        """Publish ``tau`` (6,) on ``commands``."""
        self._command_msg.data = [float(v) for v in tau]
        self._commands.publish(self._command_msg)

    def stop(self, timeout: float = 0.5) -> None:
        """A zero command published (:meth:`Supervisor.stop`) and, up to ``timeout`` s,
        acknowledged by every reliable subscriber: what the node does before it exits."""
        self.supervisor.stop("the node stopped")
        self.publish_command(self._zero)
        self._commands.wait_for_all_acked(Duration(seconds=timeout))

    # ------------------------------------------------------------------ fake hardware
    def _fake_plant(self) -> Any:
        from ..plants import make_plant

        sc = self.rig.scenario
        options = dict(sc.plant_options) if sc.plant == "mujoco" else {}
        return make_plant(self.settings.fake_hardware or "kinematic", sc.geometry, sc.initial_pose,
                          **options)

    def _held_for(self, now: float) -> float:
        """How long the last command was held (s): the time since the last tick, at most two
        periods (a rig moves for as long as a command is held, not for the nominal period:
        else the jump test would see a late timer's catch-up ticks as glitches); a whole
        number of physics timesteps, at least one, for MuJoCo."""
        last, self._plant_t = self._plant_t, now
        held = self.dt if last is None else min(now - last, 2.0 * self.dt)
        step = getattr(self.plant, "timestep", None)
        if step is not None:
            held = max(1, round(held / step)) * step
        return held

    def _step_plant(self, tau: np.ndarray, now: float) -> None:
        assert self.plant is not None
        held = self._held_for(now)
        try:
            if held > 0.0:
                self.plant.apply(tau, held)
        except StewartDnnError as exc:  # e.g. a leg at the end of its stroke: it stays put
            self.counts["plant_refused"] += 1
            self.get_logger().warning(f"the fake plant refused the command: {exc}",
                                      throttle_duration_sec=_WARN_EVERY)
        self._measure_plant(now)

    def _measure_plant(self, now: float) -> None:
        assert self.plant is not None
        r = np.asarray(self.plant.lengths, dtype=np.float64)
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.name = list(LEG_NAMES)
        msg.position = [float(v) for v in r]
        self._joints_pub.publish(msg)
        self._measure(now, r)

    # ------------------------------------------------------------------ outputs
    def _publish_pose(self) -> None:
        pose = self.supervisor.pose
        if pose is None:
            return
        msg = PoseStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.settings.frame
        p, q = pose.position, quaternion_xyzw(pose.rotation)
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q)
        self._pose_pub.publish(msg)

    def diagnostics(self) -> dict[str, str]:
        """The values of the next ``/diagnostics`` status, by key."""
        sup = self.supervisor
        measured = sup.measured_at
        stale = math.inf if measured is None else time.monotonic() - measured
        p50, p99 = self.stats.periods()
        values = {"status": self._status, "reason": self._reason,
                  "last_refusal": sup.last_refusal,
                  "max_abs_tau_over_eta": f"{self.stats.take_max_ratio():.6g}",
                  "tick_period_p50_ms": f"{1e3 * p50:.4g}",
                  "tick_period_p99_ms": f"{1e3 * p99:.4g}",
                  "stale_time_s": f"{stale:.4g}"}
        values.update({k: str(v) for k, v in sup.counts.items()})
        values.update({k: str(v) for k, v in self.counts.items()})
        return values

    def _publish_diagnostics(self) -> None:
        values = self.diagnostics()
        status = DiagnosticStatus()
        status.name = f"{self.get_fully_qualified_name()}: supervisor"
        status.hardware_id = self.rig.geometry.name
        status.level = _LEVEL.get(values["status"], DiagnosticStatus.OK)
        status.message = values["status"] + (f" ({values['reason']})" if values["reason"]
                                             else "")
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [status]
        self._diag.publish(msg)


def _described(descriptor: ParameterDescriptor, text: str) -> ParameterDescriptor:
    return ParameterDescriptor(dynamic_typing=descriptor.dynamic_typing, description=text)


def init_context(args: list[str] | None, domain_id: int | None) -> None:
    """rclpy initialised without its signal handlers: a SIGINT is then Python's
    ``KeyboardInterrupt`` in the spinning thread, and the node can still publish its zero
    command before the context shuts down."""
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=args, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
