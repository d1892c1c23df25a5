"""``stewart-dnn ros2`` measured over loopback, beside the supervisor alone (``docs/ros2.md``).

For each rate (default 500 Hz and 1 kHz):

* the node: ``stewart-dnn ros2 circle --fake-hardware kinematic --rate R`` as a subprocess
  (its plant inside: the loop closes in the node). This script publishes a target 1 mm from
  the held one, waits for the first command of the step (``max|τ|`` above 1 % of η) on
  ``commands``, lets the rig settle, and steps back: ``--samples`` steps. Latency = that
  command's arrival here − the target's publication here (one monotonic clock: the same
  machine), so it holds the wait for the node's next tick (up to a period), the tick, and
  both messages' transport. The node's own tick period p50/p99 (``/diagnostics``) and its
  CPU use over the steps (``/proc/PID/stat``, user + system, per wall second);
* the supervisor alone, in this process: ``measure`` + ``tick`` + the kinematic plant's
  step, paced at R by sleeping to each tick's deadline for ``--seconds`` (as a rig's own
  loop would run it): the period p50/p99, the supervisor's calls' time p50/p99, CPU use.

Run: PYTHONPATH=src python scripts/ros2_latency.py [--rates 500 1000] [--samples 60]
     [--seconds 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import threading
import time

import numpy as np

STEP = np.array([0.001, 0.0, 0.0])  # m: the target's step
SETTLED = 1e-4  # max|τ|/η below which the rig is at rest
MOVED = 1e-2  # max|τ|/η above which a command answers the step
DEADLINE = 30.0  # s: a wait longer than this is a hang


def _percentiles(x: list[float] | np.ndarray) -> dict[str, float]:
    a = np.asarray(x, dtype=float)
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
            "max": float(a.max()), "n": int(a.size)}


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def supervisor_alone(rate: float, seconds: float) -> dict:
    from stewart_dnn import Scenario
    from stewart_dnn.plants import KinematicPlant
    from stewart_dnn.supervisor import Supervisor, SupervisorOptions

    sc = Scenario.load("circle")
    dt = 1.0 / rate
    ctrl = sc.with_overrides(gain=sc.sampled_gain).controller()
    sup = Supervisor(ctrl, SupervisorOptions(period=dt))
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    n = int(seconds * rate)
    periods, calls = np.zeros(n), np.zeros(n)
    start = time.monotonic()
    cpu0 = time.process_time()
    last = start
    for k in range(n):
        if k % int(rate / 5) == 0:  # a step every 0.2 s, as the node gets
            sup.set_target(sc.initial_pose.position + (STEP if k % int(2 * rate / 5) else 0))
        deadline = start + k * dt
        now = time.monotonic()
        if deadline > now:
            time.sleep(deadline - now)
            now = time.monotonic()
        periods[k], last = now - last, now
        c0 = time.perf_counter()
        sup.measure(now, plant.lengths)
        tau = sup.tick(now).tau
        calls[k] = time.perf_counter() - c0
        plant.apply(tau, dt)
    wall = time.monotonic() - start
    cpu = time.process_time() - cpu0
    return {"tick_period_s": _percentiles(periods[1:]), "measure_tick_s": _percentiles(calls),
            "cpu_per_wall_s": cpu / wall}


class Client:
    """This script's side of the node: targets out, commands and diagnostics in."""

    def __init__(self, domain: int, ns: str) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from std_msgs.msg import Float64MultiArray

        self._rclpy, self._PoseStamped = rclpy, PoseStamped
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node("latency_client", context=self.context)
        self.commands: list[tuple[float, float]] = []  # (arrival, max|τ|)
        self.diag: dict[str, str] = {}
        self.node.create_subscription(Float64MultiArray, f"{ns}/commands", self._on_command, 10)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)
        self.targets = self.node.create_publisher(PoseStamped, f"{ns}/target_pose", 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def _on_command(self, msg) -> None:
        self.commands.append((time.monotonic(), float(np.max(np.abs(msg.data)))))

    def _on_diag(self, msg) -> None:
        self.diag = {kv.key: kv.value for kv in msg.status[0].values}

    def target(self, p: np.ndarray) -> float:
        msg = self._PoseStamped()
        msg.header.frame_id = "base"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
        msg.pose.orientation.w = 1.0
        t = time.monotonic()
        self.targets.publish(msg)
        return t

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)


def _wait(what: str, condition) -> None:
    end = time.monotonic() + DEADLINE
    while not condition():
        if time.monotonic() > end:
            raise SystemExit(f"ros2_latency: never happened: {what}")
        time.sleep(0.002)


def node_over_ros(rate: float, samples: int, domain: int) -> dict:
    from stewart_dnn import Scenario

    sc = Scenario.load("circle")
    eta, p0 = sc.eta, sc.initial_pose.position
    ns = f"/latency{os.getpid()}"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen([sys.executable, "-m", "stewart_dnn", "ros2", "circle",
                             "--fake-hardware", "kinematic", "--rate", str(rate),
                             "--namespace", ns, "--domain-id", str(domain)],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    client = Client(domain, ns)
    latencies = []
    try:
        _wait("the node's commands", lambda: len(client.commands) > 10)
        _wait("the node's diagnostics", lambda: client.diag)
        cpu0, wall0 = _cpu_seconds(proc.pid), time.monotonic()
        for k in range(samples):
            _wait("the rig at rest", lambda: client.commands[-1][1] < SETTLED * eta)
            n = len(client.commands)
            t_pub = client.target(p0 + (STEP if k % 2 == 0 else 0.0))

            def answered(n=n) -> bool:
                return any(m > MOVED * eta for _, m in client.commands[n:])

            _wait("the step's first command", answered)
            first = next(t for t, m in client.commands[n:] if m > MOVED * eta)
            latencies.append(first - t_pub)
        cpu = (_cpu_seconds(proc.pid) - cpu0) / (time.monotonic() - wall0)
        diag = dict(client.diag)
    finally:
        client.close()
        proc.send_signal(2)
        _, err = proc.communicate(timeout=30)
    if proc.returncode != 0:
        raise SystemExit(f"ros2_latency: the node exited {proc.returncode}: {err}")
    return {"target_to_command_s": _percentiles(latencies),
            "tick_period_s": {"p50": float(diag["tick_period_p50_ms"]) / 1e3,
                              "p99": float(diag["tick_period_p99_ms"]) / 1e3},
            "cpu_per_wall_s": cpu}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", type=float, nargs="+", default=[500.0, 1000.0])
    ap.add_argument("--samples", type=int, default=60)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    domain = random.SystemRandom().randint(1, 100)
    out = {}
    for rate in args.rates:
        out[f"{rate:g}"] = {"node": node_over_ros(rate, args.samples, domain),
                            "supervisor_alone": supervisor_alone(rate, args.seconds)}
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    ms = 1e3
    print(f"{'rate':>6} {'what':<22} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8}")
    for rate, r in out.items():
        node, alone = r["node"], r["supervisor_alone"]
        rows = [("target→command", node["target_to_command_s"]),
                ("node tick period", node["tick_period_s"]),
                ("alone tick period", alone["tick_period_s"]),
                ("alone measure+tick", alone["measure_tick_s"])]
        for name, s in rows:
            top = f"{ms * s['max']:8.3f}" if "max" in s else f"{'':>8}"
            print(f"{rate:>6} {name:<22} {ms * s['p50']:8.3f} {ms * s['p99']:8.3f} {top}")
        print(f"{rate:>6} {'CPU (s per s)':<22} node {node['cpu_per_wall_s']:.2f}, "
              f"supervisor alone {alone['cpu_per_wall_s']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
