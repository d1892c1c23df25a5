"""A cueing run on a rig, and the comparison of the QP with the "scale and clip" baseline.

:func:`run_qp`: the washout's pose path tracked by the controller (``PoseTask``, every
limit of the rig, :func:`~stewart_dnn.cueing.presets.rig_limits`) on the kinematic plant,
ticked at ``rate`` as in the README's loop; :func:`run_clipped`: a path played by
:func:`~stewart_dnn.cueing.baseline.play_clipped`. Both give a :class:`CueRun`: the actuator
speeds against their bound, the relaxed ticks (a cue the limits cannot meet), the time inside
the rig's excursion, and the cue measures at the head (:mod:`.measures`) on 100 Hz samples.
:func:`compare_rig` runs the three methods of ``docs/cueing.md`` on one log and rig;
:func:`cue_table` prints them (``scripts/cue_measures.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ..controller import Controller, ControllerOptions
from ..geometry import Geometry
from ..kinematics import actuator_coordinates
from ..paths import PoseSamples
from ..plants import KinematicPlant
from ..pose import Pose
from ..tasks import PoseTask
from .baseline import ScaleAndClip, play_clipped, scale_and_clip
from .measures import CueMeasures, cue_measures, head_motion
from .motion import VehicleMotion
from .parameters import scaled
from .presets import EXCURSION, actuator_bound, predictive_for, rig_limits, washout_for
from .washout import ClassicalWashout

__all__ = ["CueRun", "Ticks", "measured", "run_qp", "run_clipped", "result_run",
           "compare_rig", "cue_table", "CLIP_AXES"]

# samples per measure: the runs' 1 kHz ticks kept at 100 Hz (the logs' own rate)
_KEEP = 10

#: The "scale and clip" axes of each shipped rig: the washout preset's gains and limits
#: (translation limits: the washout's largest excursion on the shipped logs).
CLIP_AXES = {"paper": ScaleAndClip((0.3 / 9.81, 0.3 / 9.81, 0.5 / 9.81), (0.1, 0.1, 0.05),
                                   0.5, 0.5, 0.5, 8.0),
             "hobby": ScaleAndClip((0.045 / 9.81, 0.045 / 9.81, 0.075 / 9.81),
                                   (0.015, 0.015, 0.0075), 0.5, 0.6, 0.5, 12.0)}


@dataclass(frozen=True)
class CueRun:
    """One method on one log and rig: ``max_speed_ratio`` (largest ``|τ_i|``/bound over the
    run), ``relaxed_ticks`` of ``ticks`` (``clipped`` ticks for a clipping method), the
    ``inside`` fraction of ticks with every actuator within the rig's excursion from home,
    the cue ``measures``, and the ``platform``'s motion at the head (100 Hz) they measured."""

    log: str
    rig: str
    method: str
    ticks: int
    max_speed_ratio: float
    relaxed_ticks: int
    clipped_ticks: int
    inside: float
    measures: CueMeasures
    platform: VehicleMotion


@dataclass(frozen=True)
class Ticks:
    """A run's ticks: times ``t`` (n,), the platform's ``positions`` (n, 3) and
    ``rotations`` (n, 3, 3), actuator coordinates ``q`` (n, 6) and commands ``tau`` (n, 6)."""

    t: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    q: np.ndarray
    tau: np.ndarray


def measured(geometry: Geometry, log: VehicleMotion, method: str, ticks: Ticks,
             head: np.ndarray, relaxed: int = 0, clipped: int = 0) -> CueRun:
    """The :class:`CueRun` of a run's ``ticks`` against the vehicle's ``log`` (the measures
    at the head ``head``, platform frame, on every tenth tick), with its ``relaxed`` and
    ``clipped`` tick counts."""
    return _measure(geometry, log, method, ticks.t, ticks.positions, ticks.rotations, ticks.q,
                    ticks.tau, head, relaxed, clipped)


def _measure(geometry: Geometry, log: VehicleMotion, method: str, t: np.ndarray,
             P: np.ndarray, Rs: np.ndarray, Q: np.ndarray, tau: np.ndarray, head: np.ndarray,
             relaxed: int, clipped: int) -> CueRun:
    k = slice(None, None, _KEEP)
    platform = head_motion(t[k] + log.t[0], P[k], Rs[k], head)
    home = geometry.home()
    x = P[k] + Rs[k] @ head - (home.position + home.rotation @ head)
    angles = Rotation.from_matrix(Rs[k]).as_euler("xyz")
    m = cue_measures(log, platform, translation=x, angles=angles)
    q0 = actuator_coordinates(geometry, home)
    inside = float(np.mean(np.all(np.abs(Q - q0) <= EXCURSION[geometry.name], axis=1)))
    ratio = float(np.max(np.abs(tau)) / actuator_bound(geometry))
    return CueRun(log.name, geometry.name, method, t.size, ratio, relaxed, clipped, inside, m,
                  platform)


def run_qp(geometry: Geometry, motion: VehicleMotion, path: PoseSamples | None = None, *,
           gain: float = 20.0, rate: float = 1000.0, head: object = None,
           method: str = "washout + QP", vehicle: str = "car") -> CueRun:
    """Track ``path`` (default: the washout of ``motion`` with the rig's preset for
    ``vehicle``) with ``PoseTask(path, gain=gain, offset=head)`` and :func:`rig_limits`, the
    ``"dnn"`` solver, on the kinematic plant at ``rate`` Hz for the log's duration."""
    washout = washout_for(geometry, vehicle=vehicle, head=head, dt=1.0 / rate)
    if path is None:
        path = washout.path(motion)
    h = washout.head
    ctrl = Controller(geometry, [PoseTask(path, gain=gain, offset=h)],
                      rig_limits(geometry, rate),
                      options=ControllerOptions.of(length_scale=geometry.size))
    dt = 1.0 / rate
    n = int(round(motion.duration * rate)) + 1
    t = np.arange(n) * dt
    p0, _, R0, _ = path.pose(0.0)
    robot = KinematicPlant(geometry, Pose(p0 - R0 @ h, R0))
    P, Rs, Q, Tau = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 6)), np.zeros((n, 6))
    relaxed = 0
    pose = robot.pose
    for k in range(n):
        P[k], Rs[k], Q[k] = pose.position, pose.rotation, robot.lengths
        if k + 1 < n:
            # the path's clock starts at the log's first sample
            Tau[k] = ctrl.step_arrays(motion.t[0] + t[k], pose.position, pose.rotation)
            relaxed += ctrl.last_status != "optimal"
            pose = robot.apply(Tau[k], dt)
    return _measure(geometry, motion, method, t, P, Rs, Q, Tau, h, relaxed, 0)


def result_run(geometry: Geometry, motion: VehicleMotion, result: Any, head: object = None,
               method: str = "washout + QP") -> CueRun:
    """The :class:`CueRun` of a run's :class:`~stewart_dnn.result.Result` (a ``[cueing]``
    scenario's, as ``stewart-dnn cue`` runs it): its platform poses (``p``, and ``theta``
    read back: the inverse of :func:`~stewart_dnn.pose.paper_euler_angles`), actuator coordinates
    ``r``, commands ``tau`` and relaxed ticks; ``head`` the washout's."""
    s = result.series
    h = np.zeros(3) if head is None else np.asarray(head, dtype=np.float64)
    relaxed = int(result.metrics.get("relaxed_ticks", 0))
    return _measure(geometry, motion, method, np.asarray(s["t"]), np.asarray(s["p"]),
                    _paper_rotations(np.asarray(s["theta"])), np.asarray(s["r"]),
                    np.asarray(s["tau"]), h, relaxed, 0)


def _paper_rotations(theta: np.ndarray) -> np.ndarray:
    """``R`` (n, 3, 3) of the paper's angles ``θ`` (n, 3): ``Rz(−θz) Ry(−θy) Rx(−θx)``,
    scipy's intrinsic ``"ZYX"`` of ``−(θz, θy, θx)`` (``pose.paper_euler_angles``)."""
    return Rotation.from_euler("ZYX", -theta[:, ::-1]).as_matrix()


def run_clipped(geometry: Geometry, motion: VehicleMotion, path: PoseSamples, method: str, *,
                rate: float = 1000.0, head: object = None) -> CueRun:
    """Play ``path`` on the rig by :func:`play_clipped` (targets clipped, rates saturated at
    the rig's bound)."""
    h = np.zeros(3) if head is None else np.asarray(head, dtype=np.float64)
    shifted = PoseSamples(path.t - path.t[0], path.positions,
                          path.rotation_path(path.t)[0], position_method=path.position_method)
    played = play_clipped(geometry, shifted, actuator_bound(geometry), motion.duration, rate, h)
    return _measure(geometry, motion, method, played.t, played.positions, played.rotations,
                    played.q, played.tau, h, 0, played.clipped)


def compare_rig(geometry: Geometry, motion: VehicleMotion, rate: float = 1000.0,
                overdrive: float = 3.0, vehicle: str = "car", other: str | None = None
                ) -> list[CueRun]:
    """The methods of ``docs/cueing.md`` on one log and rig: the washout of the rig's preset
    for ``vehicle`` tracked by the QP, and the same path played with clipping; the
    predictive cueing around it (:func:`~stewart_dnn.cueing.presets.predictive_for`, with
    and without the log's future) by the QP; the rig's
    preset for the ``other`` vehicle (if given) tracked by the QP; the washout with every gain times
    ``overdrive`` (asking more than the rig can give) by the QP and by clipping; the
    scale-and-clip axes (:data:`CLIP_AXES`) played with clipping (what the hobby tools
    do)."""
    washout = washout_for(geometry, vehicle=vehicle, dt=1.0 / rate)
    path = washout.path(motion)
    runs = [run_qp(geometry, motion, path, rate=rate),
            run_clipped(geometry, motion, path, "washout + clip", rate=rate)]
    for preview, tag in ((True, "predictive + QP"), (False, "predictive, no preview + QP")):
        plan = predictive_for(geometry, vehicle=vehicle, dt=1.0 / rate, preview=preview)
        runs.append(run_qp(geometry, motion, plan.path(motion), rate=rate, method=tag))
    if other is not None:
        alt = washout_for(geometry, vehicle=other, dt=1.0 / rate)
        runs.append(run_qp(geometry, motion, alt.path(motion), rate=rate,
                           method=f"{other} preset + QP"))
    if overdrive != 1.0:
        loud = ClassicalWashout(scaled(washout.parameters, overdrive), neutral=washout.neutral,
                                dt=washout.dt)
        path2 = loud.path(motion)
        tag = f"washout ×{overdrive:g}"
        runs += [run_qp(geometry, motion, path2, rate=rate, method=f"{tag} + QP"),
                 run_clipped(geometry, motion, path2, f"{tag} + clip", rate=rate)]
    axes = scale_and_clip(motion, CLIP_AXES[geometry.name], washout.neutral)
    return [*runs, run_clipped(geometry, motion, axes, "scale and clip", rate=rate)]


def cue_table(runs: list[CueRun]) -> str:
    """A markdown table of ``runs``: one row each (columns in ``docs/cueing.md``)."""
    head = ("| log | rig | method | max \\|τ\\|/bound | relaxed ticks | clipped ticks | "
            "inside | f RMS / peak (m/s²) | perceived f RMS / peak | ω RMS / peak (°/s) | "
            "perceived ω RMS / peak | false cues | spurious cues | back to neutral (s) |")
    lines = [head, "|" + "---|" * 14]
    for r in runs:
        s = r.measures.summary()
        lines.append(
            f"| {r.log} | {r.rig} | {r.method} | {r.max_speed_ratio:.3f} | {r.relaxed_ticks} "
            f"| {r.clipped_ticks} | {100 * r.inside:.1f} % | {s['f_rms']:.3f} / "
            f"{s['f_peak']:.2f} | {s['perceived_f_rms']:.3f} / {s['perceived_f_peak']:.2f} | "
            f"{s['omega_rms_deg']:.2f} / {s['omega_peak_deg']:.1f} | "
            f"{s['perceived_omega_rms_deg']:.2f} / {s['perceived_omega_peak_deg']:.1f} | "
            f"{s['false_cues']} | {s['spurious_cues']} | {s['back_to_neutral_s']:.1f} |")
    return "\n".join(lines)
