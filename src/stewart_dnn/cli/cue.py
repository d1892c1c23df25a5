"""``stewart-dnn cue``: vehicle motion in, platform motion out (:mod:`stewart_dnn.cueing`).

A vehicle log (``LOG.csv``, :meth:`~stewart_dnn.cueing.VehicleMotion.from_csv`; the shipped
``car`` and ``aircraft`` by name) runs as a scenario with a ``[cueing]`` table — the rig's
washout (:func:`~stewart_dnn.cueing.task.cue_task`, the one mapping of a scenario file's
``[cueing]``) tracked by a pose task within the rig's actuator bounds, sampled at
``--rate`` on the kinematic or the MuJoCo plant (``--plant``), for the whole log or
``--seconds``. A live stream (``udp://HOST:PORT``, the datagram of
:mod:`stewart_dnn.cueing.udp`) is cued for ``--seconds`` of wall-clock ticks
(:func:`~stewart_dnn.cueing.live.run_live`). The run's metrics (``--json``: as
``simulate --json`` prints them for a log), the actuators against their bound and the cue
measures at the head are printed; with ``--out`` the series (``cue.npz``, ``cue.csv``) and a
figure (``cue.png``) are written. With ``--ros2`` a log's scenario (the same one) runs in
the ROS 2 node instead (:func:`~stewart_dnn.cli.ros2.run_from_args`, following its path
from wherever the rig is; rclpy imported then only), on a rig or ``--fake-hardware``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from . import ros2 as ros2_cli
from .common import count, geometry_arg, number, out_dir, path_arg, positive, print_json

SHIPPED_LOGS = ("car", "aircraft")  # cueing.task.SHIPPED_LOGS (not imported for --help)
VEHICLES = ("car", "aircraft")  # cueing.presets.VEHICLES (not imported for --help)
METHODS = ("classical", "predictive")  # cueing.task.METHODS (not imported for --help)
# a live run keeps every tick's pose and sample in memory: at most this long (s)
MAX_LIVE_SECONDS = 600.0


def add_parsers(sub: Any) -> None:
    cue = sub.add_parser("cue", help="motion cueing: a vehicle log or a UDP stream through the "
                         "washout and the controller, the cue measured at the head")
    cue.add_argument("log", type=path_arg,
                     help=f"vehicle log (CSV: t, ax..az or fx..fz, p..r; docs/cueing.md), a "
                     f"shipped one ({', '.join(SHIPPED_LOGS)}), or udp://HOST:PORT (a live "
                     "stream of the documented datagram; needs --seconds)")
    cue.add_argument("--geometry", type=path_arg,
                     help="a preset with a washout preset (paper, hobby); default: the paper's")
    cue.add_argument("--vehicle", choices=VEHICLES,
                     help="the rig's washout preset tuned for this vehicle (default: aircraft "
                     "for the shipped aircraft log, car otherwise; docs/cueing.md, Presets)")
    cue.add_argument("--method", choices=METHODS,
                     help="predictive: the surge, sway and tilt planned 4 s ahead by a QP "
                     "(a log's default; docs/cueing.md, Predictive cueing); classical: the "
                     "washout, sample by sample (a stream's, its only one)")
    cue.add_argument("--gain", type=positive, default=20.0,
                     help="the pose task's feedback gain K, 1/s (default 20)")
    cue.add_argument("--rate", type=count(100, 100_000), default=1000,
                     help="control rate, Hz (default 1000)")
    cue.add_argument("--plant", choices=["kinematic", "mujoco"], default="kinematic",
                     help="the plant of a log's run (default kinematic; mujoco: the physics "
                     "model, docs/mujoco.md)")
    cue.add_argument("--seconds", type=number(),
                     help="run this long (s): a log's first seconds (default: all of it); a "
                     f"stream's ticks of wall-clock time (required, at most "
                     f"{MAX_LIVE_SECONDS:g} s)")
    cue.add_argument("--wait", type=number(maximum=3600.0), default=5.0,
                     help="udp: seconds to wait for the first datagram (default 5)")
    cue.add_argument("--out", type=path_arg, help="directory for cue.npz, cue.csv, cue.png "
                     "(a new or empty one, unless --overwrite)")
    cue.add_argument("--overwrite", action="store_true",
                     help="write into an existing, non-empty --out")
    cue.add_argument("--json", action="store_true", help="print one JSON object")
    node = cue.add_argument_group(
        "on a rig (--ros2)", "a log's cue run by the ROS 2 node until Ctrl-C, its path followed "
        "from wherever the rig is (docs/ros2.md; not with udp://, --plant mujoco, --seconds, "
        "--out, --json)")
    node.add_argument("--ros2", action="store_true",
                      help="run the cue in the ROS 2 node (the 'ros' extra), not the simulation")
    ros2_cli.add_node_options(node)
    cue.set_defaults(func=_cue)


def _rig(args: argparse.Namespace) -> Any:
    from ..cueing.presets import PRESETS

    g = geometry_arg(args.geometry)
    if g.name not in PRESETS:
        raise ValueError(f"--geometry: no washout preset for {g.name!r} (presets: "
                         f"{', '.join(PRESETS)}; docs/cueing.md says how to tune one)")
    return g


def vehicle_of(args: argparse.Namespace) -> str:
    """``--vehicle``, or the shipped aircraft log's own ("aircraft"), else "car"."""
    if args.vehicle is not None:
        return str(args.vehicle)
    return "aircraft" if args.log in ("aircraft", "cue_aircraft.csv") else "car"


def cue_scenario(args: argparse.Namespace, geometry: Any) -> Any:
    """The scenario ``stewart-dnn cue LOG`` runs: the tables a file would give (its
    ``[cueing]`` the log, the rig's preset for the vehicle and the gain), the rig's speed
    bound and range, its size as the weights' length scale."""
    from ..cueing.presets import actuator_bound, preset_name
    from ..scenario import Scenario

    name = args.geometry or "paper"
    spec = {"preset": name} if name in ("paper", "hobby") and not Path(name).exists() \
        else {"file": name}
    run: dict[str, Any] = {"mode": "sampled", "rate": float(args.rate)}
    if args.seconds is not None:
        run["duration"] = args.seconds
    data = {"name": f"cue_{Path(args.log).stem}", "geometry": spec,
            "cueing": {"log": args.log, "gain": args.gain, "method": method_of(args),
                       "preset": preset_name(geometry, vehicle_of(args))},
            "controller": {"eta": actuator_bound(geometry), "length_scale": geometry.size,
                           "stroke": geometry.actuator_range is not None},
            "run": run, "plant": {"kind": args.plant}}
    return Scenario.from_dict(data, source="cue")


def _cue(args: argparse.Namespace) -> int:
    if args.ros2:
        return _cue_ros2(args)
    given = [k for k, v in ros2_cli.NODE_DEFAULTS.items() if getattr(args, k) != v]
    if given:
        raise ValueError(f"--{given[0].replace('_', '-')}: an option of the ROS 2 node, only "
                         "with --ros2")
    if args.log.startswith("udp://"):
        return _cue_udp(args)
    from ..cueing import VehicleMotion
    from ..cueing.evaluate import result_run
    from ..cueing.presets import preset_name
    from ..cueing.task import log_path
    from ..run import simulate

    g = _rig(args)
    sc = cue_scenario(args, g)  # every error of the log and the settings, before the run
    sc_preset = preset_name(g, vehicle_of(args))  # the one cue_scenario put in [cueing]
    motion = VehicleMotion.from_csv(log_path(args.log))
    with out_dir(args) as out:  # checked and locked before the run
        res = simulate(sc)
        run = result_run(g, motion, res, sc.tasks[0].offset, method=_label(args))
        report = {**res.summary(), **_report(run), "preset": sc_preset}
        report["max_bound_violation"] = res.metrics["max_bound_violation"]
        if out is not None:
            _save(out, run, motion, res)
    _print(args, report)
    return 0


# the options a node's run cannot honour, and why
_NOT_WITH_ROS2 = {
    "plant": "the node's plant is the rig, or --fake-hardware kinematic|mujoco",
    "out": "the node writes no series (record its topics: ros2 bag record)",
    "json": "the node runs until Ctrl-C and prints no summary (its /diagnostics has the counts)",
    "seconds": "the node follows the whole log, then holds its last pose until Ctrl-C (cut "
               "the log's rows to run a part of it)",
}


def _cue_ros2(args: argparse.Namespace) -> int:
    """A log's cue scenario (:func:`cue_scenario`) run by the ROS 2 node, ``--follow`` on."""
    if args.log.startswith("udp://"):
        raise ValueError(f"{args.log}: --ros2 runs a log's washout path, computed before the "
                         "node starts; a live stream has none ahead (cue it without --ros2)")
    for name, why in _NOT_WITH_ROS2.items():
        if getattr(args, name) not in (None, False, "kinematic"):
            raise ValueError(f"--{name} with --ros2: {why}")
    settings = ros2_cli.node_settings(args, float(args.rate), follow=True)  # before the work
    g = _rig(args)
    sc = cue_scenario(args, g)  # every error of the log and the settings, before rclpy starts
    return ros2_cli.run_from_args(args, sc, settings)


def _cue_udp(args: argparse.Namespace) -> int:
    from ..cueing import MotionReceiver
    from ..cueing.live import run_live
    from ..cueing.presets import preset_name

    host, _, port = args.log[len("udp://"):].rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{args.log}: expected udp://HOST:PORT (a port 1..65535)")
    if args.seconds is None:
        raise ValueError("--seconds: a live stream runs for a bounded time; give it")
    if args.seconds > MAX_LIVE_SECONDS:
        raise ValueError(f"--seconds: a live run keeps every tick in memory: at most "
                         f"{MAX_LIVE_SECONDS:g} s, got {args.seconds:g}")
    if args.plant != "kinematic":
        raise ValueError("--plant: a live stream runs on the kinematic plant")
    if args.method not in (None, "classical"):
        raise ValueError("--method predictive: plans a log's cue ahead, from its future; a "
                         "live stream is cued sample by sample by the classical washout")
    g = _rig(args)
    with out_dir(args) as out, MotionReceiver(host, int(port)) as rx:
        live = run_live(g, rx, args.seconds, rate=float(args.rate), gain=args.gain,
                        vehicle=vehicle_of(args),
                        wait=args.wait, ready=lambda: print(
                            f"stewart-dnn cue: listening on {args.log} (the first datagram "
                            f"within {args.wait:g} s)", file=sys.stderr, flush=True))
        report = {**_report(live.cue), "preset": preset_name(g, vehicle_of(args)),
                  "samples": live.samples, "dropped": live.dropped,
                  "rejected": live.rejected, "late_ticks": live.late_ticks,
                  "status": "interrupted" if live.interrupted else "ok"}
        if out is not None:
            _save(out, live.cue, live.vehicle)
    _print(args, report)
    return 130 if live.interrupted else 0


def method_of(args: argparse.Namespace) -> str:
    """``--method``, or a log's default, "predictive"."""
    return "predictive" if args.method is None else str(args.method)


def _label(args: argparse.Namespace) -> str:
    """The method as the cue measures name it (``docs/cueing.md``'s table)."""
    return ("predictive" if method_of(args) == "predictive" else "washout") + " + QP"


def _print(args: argparse.Namespace, s: dict) -> None:
    if args.json:
        print_json(s)
        return
    print(f"{s['log']} on {s['rig']} ({s['method']}, washout preset {s['preset']!r}): max "
          f"|τ|/bound "
          f"{s['max_speed_ratio']:.3f} "
          f"({'within' if s['max_bound_violation'] <= 0 else 'BEYOND'} the bound), "
          f"{s['relaxed_ticks']} of {s['ticks']} ticks relaxed; specific force error "
          f"RMS {s['cue']['f_rms']:.3f} m/s², angular velocity error RMS "
          f"{s['cue']['omega_rms_deg']:.2f} °/s, {s['cue']['false_cues']} false cues")


def _report(run: Any) -> dict:
    """The cue's part of what ``--json`` prints: the bound, relaxed ticks, cue measures."""
    return {"log": run.log, "rig": run.rig, "method": run.method, "ticks": run.ticks,
            "max_speed_ratio": run.max_speed_ratio,
            # > 0: an actuator beyond its bound (never, by construction of the QP)
            "max_bound_violation": max(0.0, run.max_speed_ratio - 1.0),
            "relaxed_ticks": run.relaxed_ticks, "inside_fraction": run.inside,
            "cue": run.measures.summary()}


def _save(out: Path, run: Any, vehicle: Any, res: Any = None) -> None:
    """The cue's files (``cueing.saved``) and figure; with a run's Result ``res``, the run's
    own files too (``stewart-dnn view OUT`` then shows the platform and the cue)."""
    from ..cueing.presets import actuator_bound
    from ..cueing.saved import cue_arrays, save_cue
    from ..outputs import staged

    if res is not None:
        res.save(out)
    speeds = None if res is None else (res.series["t"], res.series["tau"] /
                                       actuator_bound(res.scenario.geometry))
    with staged() as stage:
        save_cue(stage.path(out / "cue.npz"), stage.path(out / "cue.csv"), run, vehicle)
        _figure(stage.path(out / "cue.png"), run, cue_arrays(run, vehicle), speeds)


def _figure(path: Path, run: Any, a: dict, speeds: Any) -> None:
    """The vehicle's (dashed) and the platform's specific force and angular velocity at the
    head, and the actuators' speeds against their bound."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = 2 if speeds is None else 3
    fig, axes = plt.subplots(rows, 1, figsize=(8, 2.4 * rows + 0.6), sharex=True)
    for i, name in enumerate("xyz"):
        line = axes[0].plot(a["t"], a["f"][:, i], label=f"f{name}")[0]
        axes[0].plot(a["t"], a["f_vehicle"][:, i], "--", color=line.get_color(), lw=0.8)
        line = axes[1].plot(a["t"], a["omega"][:, i], label="pqr"[i])[0]
        axes[1].plot(a["t"], a["omega_vehicle"][:, i], "--", color=line.get_color(), lw=0.8)
    axes[0].set_ylabel("specific force at the head (m/s²)")
    axes[1].set_ylabel("angular velocity (rad/s)")
    if speeds is not None:
        axes[2].plot(speeds[0], speeds[1], lw=0.8)
        axes[2].axhline(1.0, color="k", ls=":")
        axes[2].axhline(-1.0, color="k", ls=":")
        axes[2].set_ylabel("actuator speed / bound")
    axes[-1].set_xlabel("t (s)")
    for ax in axes[:2]:
        ax.legend(loc="upper right", ncols=3)
    fig.suptitle(f"{run.log} on {run.rig}: the platform's cue (solid) and the vehicle's "
                 f"(dashed), {run.method}")
    fig.savefig(path, format="png", dpi=100)
    plt.close(fig)
