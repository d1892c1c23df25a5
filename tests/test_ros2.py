"""``stewart-dnn ros2`` against real ROS 2 over loopback (``docs/ros2.md``).

The node runs as a subprocess of the command line (shared by most tests: ``node``); a rig in
this process (``Rig``) integrates its commands and publishes joint states, as a real rig's
driver would. Discovery stays on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``)
in a domain of this run's own. Every wait is for an event, with a deadline that only turns a
hang into a failure: nothing here asserts a time.
"""

from __future__ import annotations

import math
import os
import random
import signal
import subprocess
import sys
import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from stewart_dnn import cli
from stewart_dnn.kinematics import actuator_coordinates
from stewart_dnn.ros2.messages import (
    quaternion_xyzw,
    read_joint_positions,
    read_target,
    rotation_of,
)
from stewart_dnn.ros2.names import LEG_NAMES, check_namespace
from stewart_dnn.scenario import Scenario

from .conftest import imported_by

# rosidl's parser (lark) imports sre_parse when a message type is first used: not ours
pytestmark = pytest.mark.filterwarnings("ignore:module 'sre_:DeprecationWarning")

RATE = 200.0  # Hz: the node's rate here (a rig's would be higher; this one spares the CPU)
DEADLINE = 60.0  # s: a wait longer than this is a hang
SCENARIO = Scenario.load("circle")
ETA = SCENARIO.eta
NODE = "stewart_dnn"


def wait_for(what: str, condition, deadline: float = DEADLINE, again=None) -> None:
    """Until ``condition()``; ``again()`` (a message sent) before each look, when given."""
    end = time.monotonic() + deadline
    while True:
        if again is not None:
            again()
            time.sleep(0.05)
        if condition():
            return
        if time.monotonic() > end:
            raise AssertionError(f"never happened: {what}")
        time.sleep(0.01)


def start_node(domain: int, namespace: str, *extra: str, command: tuple[str, ...] = (
        "ros2", "circle")) -> subprocess.Popen:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [sys.executable, "-m", "stewart_dnn", *command, "--namespace", namespace,
           "--rate", f"{RATE:g}", "--domain-id", str(domain), *extra]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def stop_node(proc: subprocess.Popen) -> tuple[int, str]:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return proc.returncode, err


class Ros:
    """This process's side: a context in the run's domain, one node, spun in a thread."""

    def __init__(self, domain: int) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node("test_rig", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            self.diagnostics[status.name.split(":")[0]] = values

    def diag(self, namespace: str) -> dict[str, str]:
        return self.diagnostics.get(f"{namespace}/{NODE}", {})

    def count(self, namespace: str, key: str) -> int:
        return int(self.diag(namespace).get(key, "-1"))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


class Rig:
    """Ideal velocity-controlled legs: each command held until the next one arrives
    (integrated over the time between them, so that the legs move as fast as the node asks
    and no faster), the new positions published at once. Every command is kept."""

    def __init__(self, ros: Ros, namespace: str) -> None:
        node = ros.node
        self.r = actuator_coordinates(SCENARIO.geometry, SCENARIO.initial_pose)
        self.commands: list[np.ndarray] = []
        self.poses: list[np.ndarray] = []
        self.rotations: list[np.ndarray] = []
        self.paused = False
        self._last: float | None = None
        self._tau = np.zeros(6)
        self.joints = node.create_publisher(JointState, f"{namespace}/joint_states",
                                            qos_profile_sensor_data)
        self.targets = node.create_publisher(PoseStamped, f"{namespace}/target_pose", 10)
        node.create_subscription(Float64MultiArray, f"{namespace}/commands", self._on_command,
                                 10)
        node.create_subscription(PoseStamped, f"{namespace}/pose", self._on_pose, 10)

    def _on_command(self, msg: Float64MultiArray) -> None:
        now = time.monotonic()
        tau = np.array(msg.data, dtype=float)
        self.commands.append(tau)
        if self._last is not None and tau.shape == (6,):
            self.r = self.r + self._tau * min(now - self._last, 2.0 / RATE)
        self._last, self._tau = now, tau
        if not self.paused:
            self.publish(self.r)

    def _on_pose(self, msg: PoseStamped) -> None:
        p, o = msg.pose.position, msg.pose.orientation
        self.rotations.append(rotation_of(np.array([o.x, o.y, o.z, o.w])))
        self.poses.append(np.array([p.x, p.y, p.z]))

    def publish(self, r: np.ndarray, names: tuple[str, ...] = LEG_NAMES) -> None:
        msg = JointState()
        msg.name = list(names)
        msg.position = [float(v) for v in r]
        self.joints.publish(msg)

    def target(self, p: np.ndarray, frame: str = "base", q=(0.0, 0.0, 0.0, 1.0)) -> None:
        msg = PoseStamped()
        msg.header.frame_id = frame
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = q
        self.targets.publish(msg)

    def within_bound(self, eta: float = ETA) -> bool:
        return all(c.shape == (6,) and np.all(np.isfinite(c)) and np.max(np.abs(c)) <= eta
                   * (1 + 1e-9) for c in list(self.commands))

    def near(self, p: np.ndarray, tol: float, last: int = 10) -> bool:
        """The last ``last`` poses all within ``tol`` of ``p``: settled there (the loop's
        delay and the rig's jitter may carry it through once on the way)."""
        poses = self.poses[-last:]
        return len(poses) == last and all(np.linalg.norm(q - p) < tol for q in poses)

    def reach(self, p: np.ndarray, tol: float = 1e-4) -> None:
        self.target(p)
        wait_for(f"the rig at {p}", lambda: self.near(p, tol))


@pytest.fixture(scope="module")
def domain() -> int:
    return random.SystemRandom().randint(1, 100)


@pytest.fixture(scope="module")
def ros(domain):
    before = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    r = Ros(domain)
    yield r
    r.close()
    if before is None:
        os.environ.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    else:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = before


@pytest.fixture(scope="module")
def node(ros, domain):
    """The shared node (``/t<pid>``, the circle scenario holding its start pose) and the rig
    it drives; its stderr checked at the end: no traceback, whatever the tests sent it."""
    ns = f"/t{os.getpid()}"
    proc = start_node(domain, ns, "--state-timeout", "0.1")
    rig = Rig(ros, ns)
    try:
        wait_for("the node's first command", lambda: rig.commands or proc.poll() is not None)
        assert proc.poll() is None, stop_node(proc)
        wait_for("the node's diagnostics", lambda: ros.diag(ns))
        yield SimpleNamespace(ns=ns, proc=proc, rig=rig, ros=ros)
    finally:
        code, err = stop_node(proc)
    assert code == 0 and "Traceback" not in err, err


def p0() -> np.ndarray:
    return SCENARIO.initial_pose.position.copy()


# ---------------------------------------------------------------------- the node over ROS 2
def test_it_holds_its_start_pose_then_reaches_a_target_within_the_bound(node):
    rig = node.rig
    wait_for("a pose published", lambda: rig.poses)
    assert rig.near(p0(), 1e-6, last=1)  # no target: it holds the pose it started at
    rig.reach(p0() + [0.02, -0.01, 0.01])
    assert rig.within_bound()
    assert node.ros.diag(node.ns)["status"] != "stale"


def test_a_nan_target_and_a_foreign_frame_are_dropped_and_nothing_runs_off(node):
    rig, ros, ns = node.rig, node.ros, node.ns
    goal = p0() + [-0.01, 0.01, 0.0]
    rig.reach(goal)
    before = ros.count(ns, "malformed_target")
    rig.target(np.array([math.nan, 0.0, 1.0]))
    rig.target(goal + 0.05, frame="world")
    rig.target(goal + 0.05, q=(0.0, 0.0, 0.0, 0.0))
    wait_for("three targets counted malformed",
             lambda: ros.count(ns, "malformed_target") >= before + 3)
    n = len(rig.poses)
    wait_for("more poses", lambda: len(rig.poses) > n + 20)
    assert rig.near(goal, 1e-4), (rig.poses[-1] - goal, ros.diag(ns))  # the last valid one
    assert rig.within_bound()


def test_a_glitching_measurement_is_refused_and_malformed_ones_dropped(node):
    rig, ros, ns = node.rig, node.ros, node.ns
    goal = p0() + [0.01, 0.01, -0.01]
    rig.reach(goal)
    # one at a time: joint states are kept last-only (a rig's latest is what counts), so a
    # burst of them would be dropped before the node reads them
    for glitch in ([0.05, 0, 0, 0, 0, 0], [1e20, 0, 0, 0, 0, 0]):  # 5 cm in one message; absurd
        refused = ros.count(ns, "glitches")
        wait_for("a glitch refused", lambda n=refused: ros.count(ns, "glitches") > n,
                 again=lambda g=glitch: rig.publish(rig.r + g))
    for names, r in [(("leg_0", "leg_1", "leg_2", "leg_3", "leg_4", "leg_9"), rig.r),
                     (LEG_NAMES, np.r_[rig.r, 0.0]),  # seven positions for six names
                     (LEG_NAMES, rig.r + [0, math.nan, 0, 0, 0, 0])]:
        malformed = ros.count(ns, "malformed_joint_states")
        wait_for("a malformed joint state dropped",
                 lambda n=malformed: ros.count(ns, "malformed_joint_states") > n,
                 again=lambda r=r, names=names: rig.publish(r, names))
    n = len(rig.poses)
    wait_for("more poses", lambda: len(rig.poses) > n + 20)
    assert rig.near(goal, 1e-4), (rig.poses[-1] - goal, ros.diag(ns))
    assert rig.within_bound()


def test_stale_joint_states_give_zero_commands_until_they_return(node):
    rig, ros, ns = node.rig, node.ros, node.ns
    rig.reach(p0() + [0.0, 0.02, 0.0])
    goal = p0() + [0.03, 0.0, 0.0]
    rig.paused = True
    try:
        rig.target(goal)  # the node would move: it must not, with no measurement
        wait_for("status stale", lambda: ros.diag(ns).get("status") == "stale")
        n = len(rig.commands)
        wait_for("commands while stale", lambda: len(rig.commands) > n + 10)
        assert all(np.all(c == 0.0) for c in rig.commands[n + 1:])
    finally:
        rig.paused = False
    rig.publish(rig.r)
    wait_for("the target reached once measured again", lambda: rig.near(goal, 1e-4))
    assert rig.within_bound()


def set_parameters(ros: Ros, ns: str, **values) -> list:
    client = ros.node.create_client(SetParameters, f"{ns}/{NODE}/set_parameters")
    try:
        assert client.wait_for_service(timeout_sec=DEADLINE)
        req = SetParameters.Request()
        for name, value in values.items():
            v = ParameterValue()
            if isinstance(value, str):
                v.type, v.string_value = ParameterType.PARAMETER_STRING, value
            else:
                v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, float(value)
            req.parameters.append(Parameter(name=name, value=v))
        future = client.call_async(req)
        wait_for("set_parameters answered", future.done)
        return list(future.result().results)
    finally:
        ros.node.destroy_client(client)


def get_parameter(ros: Ros, ns: str, name: str) -> float:
    client = ros.node.create_client(GetParameters, f"{ns}/{NODE}/get_parameters")
    try:
        assert client.wait_for_service(timeout_sec=DEADLINE)
        future = client.call_async(GetParameters.Request(names=[name]))
        wait_for("get_parameters answered", future.done)
        return future.result().values[0].double_value
    finally:
        ros.node.destroy_client(client)


def test_parameters_change_while_it_runs_and_bad_ones_are_refused(node):
    rig, ros, ns = node.rig, node.ros, node.ns
    rig.reach(p0())
    (ok,) = set_parameters(ros, ns, eta=0.1)
    assert ok.successful, ok.reason
    n = len(rig.commands)
    rig.reach(p0() + [0.04, 0.0, 0.0])  # far enough to need the whole bound
    slow = rig.commands[n + 5:]
    assert max(np.max(np.abs(c)) for c in slow) <= 0.1 * (1 + 1e-9)
    assert max(np.max(np.abs(c)) for c in slow) > 0.09  # it did use the new bound
    for bad, says in [({"eta": 1.0}, "above the speed bound"), ({"eta": -0.1}, "non-negative"),
                      ({"eta": 0}, "positive"),
                      ({"gain": math.nan}, "finite"), ({"gain": 1e6}, "rate"),
                      ({"orientation_gain": "fast"}, "number"),
                      ({"acceleration": math.inf}, "finite")]:
        (res,) = set_parameters(ros, ns, **bad)
        assert not res.successful and says in res.reason, (bad, res.reason)
    assert get_parameter(ros, ns, "eta") == 0.1  # as it was
    assert all(res.successful for res in set_parameters(ros, ns, eta=ETA, gain=30.0))
    assert get_parameter(ros, ns, "gain") == 30.0
    a_max = 5.0  # m/s²: a ramp of 0.025 m/s per tick at 200 Hz
    (ok,) = set_parameters(ros, ns, acceleration=a_max)
    assert ok.successful, ok.reason
    n = len(rig.commands)
    rig.reach(p0())
    ramped = rig.commands[n + 1:]
    steps = [np.max(np.abs(b - a)) for a, b in zip(ramped, ramped[1:], strict=False)
             if np.any(a) and np.any(b)]  # (a stale tick's zero is a stop, not a ramp)
    assert max(steps) <= a_max / RATE * (1 + 1e-6)
    assert max(steps) > 0.5 * a_max / RATE  # the ramp was what bounded it
    (ok,) = set_parameters(ros, ns, acceleration=0.0)
    assert ok.successful, ok.reason
    assert rig.within_bound()


def test_sigint_sends_a_zero_command_and_exits_cleanly_and_mujoco_reaches_a_target(ros,
                                                                                   domain):
    ns = f"/m{os.getpid()}"
    proc = start_node(domain, ns, "--fake-hardware", "mujoco", "--state-timeout", "0.1")
    rig = Rig(ros, ns)  # its joint states unused: the node publishes its plant's own
    rig.paused = True
    try:
        wait_for("a pose published", lambda: rig.poses or proc.poll() is not None)
        goal = p0() + [0.01, 0.0, 0.01]
        rig.target(goal)
        wait_for("the MuJoCo plant at the target", lambda: rig.near(goal, 1e-3))
        assert rig.within_bound()
    finally:
        code, err = stop_node(proc)
    assert code == 0 and "Traceback" not in err, err
    assert rig.commands and np.all(rig.commands[-1] == 0.0)


def test_follow_runs_the_scenarios_path_from_wherever_the_rig_is(ros, domain):
    ns = f"/f{os.getpid()}"
    proc = start_node(domain, ns, "--fake-hardware", "kinematic", "--follow")
    rig = Rig(ros, ns)
    rig.paused = True  # the node's own plant: its joint states
    circle = SCENARIO.trajectory
    try:
        wait_for("a pose published", lambda: rig.poses or proc.poll() is not None)
        # on the circle (a point of it, wherever: the node's clock is its own) and moving
        wait_for("the rig on the circle", lambda: len(rig.poses) > 40 and all(
            abs(np.linalg.norm(q - circle.center) - circle.radius) < 2e-3
            for q in rig.poses[-20:]))
        seen = np.array(rig.poses[-20:])
        wait_for("the rig moving along it", lambda: np.linalg.norm(
            rig.poses[-1] - seen[0]) > 0.25 * circle.radius)
        assert rig.within_bound()
    finally:
        code, err = stop_node(proc)
    assert code == 0 and "Traceback" not in err, err


def pitch_deg(R: np.ndarray) -> np.ndarray:
    """The platform's tilt about the base's y axis (°), of one rotation or (n, 3, 3)."""
    R = np.asarray(R)
    return np.degrees(np.arctan2(R[..., 0, 2], R[..., 2, 2]))


CUE_LAUNCH = (2.0, 6.0)  # s of the car log: its launch (3 m/s² from 2 s: make_cue_logs.py)


def launch_scenario(command: tuple[str, ...]) -> Scenario:
    """The scenario a cue command of the node runs (built here as its command builds it)."""
    if command[0] == "ros2":
        return Scenario.load(command[1])
    from stewart_dnn.cli.cue import cue_scenario
    from stewart_dnn.geometry import Geometry

    args = cli.build_parser().parse_args([*command, "--rate", f"{RATE:g}"])
    return cue_scenario(args, Geometry.paper())


def test_the_two_routes_of_a_log_to_the_node_build_one_path():
    # `cue car --ros2` and `ros2 cue_car --follow` give the node the same washout path, so
    # the node's run below is made once, through the first
    from stewart_dnn.cli.cue import cue_scenario
    from stewart_dnn.geometry import Geometry

    shipped = launch_scenario(("ros2", "cue_car", "--follow"))
    args = cli.build_parser().parse_args(["cue", "car", "--ros2", "--rate",
                                          f"{shipped.rate:g}"])
    t = np.linspace(*CUE_LAUNCH, 41)
    a = cue_scenario(args, Geometry.paper()).tasks[0].path.pose(t)
    b = shipped.tasks[0].path.pose(t)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)


def test_a_logs_washout_runs_in_the_node_within_the_bound(ros, domain, tmp_path):
    """The node follows a user's log's cue path on its fake kinematic plant (a launch of
    3 m/s² from 0.2 s): the platform tilts as the path does (at least half of the path's
    pitch in the launch, and never far beyond the path's largest over the whole log: the
    node follows it to the end and holds its last pose, however late the test looks) and
    surges no further than the path does, every command within η."""
    log = tmp_path / "launch.csv"
    t = np.arange(301) * 0.01
    z = 0.0 * t
    np.savetxt(log, np.column_stack([t, np.where(t >= 0.2, 3.0, 0.0), z, z, z, z, z]),
               delimiter=",", header="t,ax,ay,az,p,q,r", comments="")
    command = ("cue", str(log), "--ros2")
    launch = (0.2, 2.2)
    sc = launch_scenario(command)
    pitch_min = float(np.min(pitch_deg(sc.tasks[0].path.pose(np.linspace(*launch, 401))[2])))
    assert pitch_min < -1.0  # the launch asks for a motion at all
    p, _, R, _ = sc.tasks[0].path.pose(np.linspace(0.0, float(t[-1]), 1201))  # the whole log
    surge_max = float(np.max(p[:, 0] - sc.initial_pose.position[0]))
    pitch_all = float(np.min(pitch_deg(R)))

    ns = f"/c{os.getpid()}_{command[0]}"
    proc = start_node(domain, ns, "--fake-hardware", "kinematic", command=command)
    rig = Rig(ros, ns)
    rig.paused = True  # the node's own plant: its joint states
    x0 = sc.initial_pose.position[0]
    try:
        wait_for("a pose published", lambda: rig.poses or proc.poll() is not None)
        assert proc.poll() is None, stop_node(proc)
        wait_for("the launch's tilt", lambda: min(pitch_deg(list(rig.rotations)))
                 < 0.5 * pitch_min or proc.poll() is not None)
        assert proc.poll() is None, stop_node(proc)
        assert sc.eta == 0.25 and rig.within_bound(sc.eta)  # the paper's legs: 0.25 m/s
        seen_surge = max(q[0] - x0 for q in rig.poses)
        seen_pitch = float(np.min(pitch_deg(list(rig.rotations))))
        assert seen_surge < 1.2 * max(surge_max, 0.0) + 1e-3, (seen_surge, surge_max)
        assert seen_pitch > 1.2 * pitch_all - 0.1, (seen_pitch, pitch_all)
        assert np.max(np.abs(rig.commands)) > 0.0
    finally:
        code, err = stop_node(proc)
    assert code == 0 and "Traceback" not in err, err
    assert rig.commands and np.all(rig.commands[-1] == 0.0)


def test_cue_ros2_refuses_what_the_node_cannot_do(capsys):
    for argv, says in [(["car", "--ros2", "--plant", "mujoco"], "--plant with --ros2"),
                       (["car", "--ros2", "--json"], "--json with --ros2"),
                       (["car", "--ros2", "--out", "runs/x"], "--out with --ros2"),
                       (["car", "--ros2", "--seconds", "5"], "the whole log"),
                       (["udp://127.0.0.1:5555", "--ros2", "--seconds", "1"],
                        "a live stream has none ahead"),
                       (["car", "--fake-hardware", "kinematic"], "only with --ros2"),
                       (["car", "--ros2", "--namespace", "/1bad"], "namespace"),
                       (["car", "--ros2", "--rate", "20000"], "10000"),
                       (["no_such_log.csv", "--ros2"], "no_such_log.csv")]:
        try:
            code = cli.main(["cue", *argv])
        except SystemExit as exc:  # argparse's usage errors
            code = exc.code
        err = capsys.readouterr().err
        assert code == 2 and says in err, (argv, err)


# ---------------------------------------------------------------------- without ROS
def imported(*argv: str) -> tuple[int, list[str]]:
    """``stewart-dnn ARGV`` in a fresh interpreter: its exit code, and which of rclpy, numpy
    and numba it imported."""
    return imported_by(*argv, packages=("rclpy", "numpy", "numba"))


def test_ros2_help_imports_no_rclpy_and_no_numpy():
    assert imported("ros2", "--help") == (0, [])
    assert imported("cue", "--help") == (0, [])


def test_cue_without_ros2_imports_no_rclpy():
    code, modules = imported("cue", "car", "--seconds", "0.5", "--rate", "100", "--method",
                             "classical")  # the imports are the question, not the plan
    assert code == 0 and "numpy" in modules and "rclpy" not in modules, modules


def test_bad_options_are_usage_errors_before_rclpy_starts(capsys):
    for argv, says in [(["circle", "--namespace", "/1bad"], "namespace"),
                       (["circle", "--remap", "commands"], "FROM:=TO"),
                       (["paper", "--follow"], "no path to follow"),
                       (["no_such_thing"], "neither a scenario")]:
        try:
            code = cli.main(["ros2", *argv])
        except SystemExit as exc:  # argparse's usage errors
            code = exc.code
        err = capsys.readouterr().err
        assert code == 2 and says in err, err


def pose_msg(p=(0.0, 0.0, 1.0), q=(0.0, 0.0, 0.0, 1.0), frame="base") -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = p
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = q
    return msg


def test_target_messages_are_read_with_every_field_checked():
    (p, R), why = read_target(pose_msg(q=(0.0, 0.0, math.sin(0.25), math.cos(0.25))), "base")
    assert why == "" and np.allclose(p, [0, 0, 1])
    assert np.allclose(R, [[math.cos(0.5), -math.sin(0.5), 0], [math.sin(0.5),
                                                                 math.cos(0.5), 0], [0, 0, 1]])
    for msg, says in [(pose_msg(frame="map"), "frame_id"), (pose_msg(frame=""), "frame_id"),
                      (pose_msg(p=(math.inf, 0, 1)), "position"),
                      (pose_msg(q=(0, 0, math.nan, 1)), "orientation"),
                      (pose_msg(q=(0, 0, 0, 0)), "norm"), (pose_msg(q=(0, 0, 0, 2)), "norm"),
                      (JointState(), "not a PoseStamped")]:
        value, why = read_target(msg, "base")
        assert value is None and says in why, (msg, why)


def test_quaternions_round_trip_at_every_angle():
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        R = rotation_of(q)
        assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
        assert np.allclose(rotation_of(quaternion_xyzw(R)), R, atol=1e-12)
    for R in (np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]),
              np.diag([-1.0, -1.0, 1.0])):
        assert np.allclose(rotation_of(quaternion_xyzw(R)), R)


def joints(names, positions) -> JointState:
    msg = JointState()
    msg.name, msg.position = list(names), [float(v) for v in positions]
    return msg


def test_joint_states_are_read_in_any_order_with_every_field_checked():
    r, why = read_joint_positions(joints(reversed(LEG_NAMES), range(6)))
    assert why == "" and list(r) == [5, 4, 3, 2, 1, 0]
    r, _ = read_joint_positions(joints([*LEG_NAMES, "gripper"], [*range(6), math.nan]))
    assert list(r) == [0, 1, 2, 3, 4, 5]  # other joints are not the legs' business
    for msg, says in [(joints(LEG_NAMES[:5], range(5)), "leg_5 missing"),
                      (joints([*LEG_NAMES[:5], "leg_0"], range(6)), "named twice"),
                      (joints(LEG_NAMES, range(5)), "6 names but 5 positions"),
                      (joints(LEG_NAMES, [0, 1, math.nan, 3, 4, 5]), "not all finite"),
                      (joints(LEG_NAMES, [0, 1, 2, 3, 4, math.inf]), "not all finite"),
                      (PoseStamped(), "not a JointState")]:
        value, why = read_joint_positions(msg)
        assert value is None and says in why, why


def test_namespaces():
    assert check_namespace("stewart") == "/stewart"
    assert check_namespace("/a/b_2") == "/a/b_2"
    assert check_namespace("/") == "/"
    for bad in ("/a//b", "/1a", "/a-b", "/a/", "/a b"):
        with pytest.raises(ValueError):
            check_namespace(bad)
