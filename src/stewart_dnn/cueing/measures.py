"""Measures of a cue: how far the platform's motion at the head is from the vehicle's.

:func:`head_motion` turns sampled platform poses into what the head feels — the specific
force ``f_p = Rᵀ (p̈_h + (0, 0, g))`` (``p_h = p + R h`` the head point in the base frame,
``h`` the head in the platform frame; the base is an inertial frame, z up) and the angular
velocity ``ω_p = Rᵀ ω`` (``[ω]× = Ṙ Rᵀ``, from the relative rotation of neighbouring
samples), both in the platform frame at the head, as :class:`~stewart_dnn.cueing.VehicleMotion`
holds the vehicle's. :func:`cue_measures` compares the two:

- ``*_rms``, ``*_peak``: the error ``e = platform − vehicle`` per axis, RMS and largest
  ``|e|``, of the specific force (m/s²) and the angular velocity (rad/s); the
  ``perceived_*`` ones through the vestibular models (:mod:`.vestibular`), the error in the
  band the otoliths and canals pass;
- ``false_cues``: sign reversals, per axis: the onsets of the stretches where the
  platform's perceived cue is above the perception threshold and of the opposite sign to
  the vehicle's (``p v < 0``, ``|p| > threshold``); ``spurious_cues``: the onsets where it is
  above threshold while the vehicle's is below;
- ``back_to_neutral``: the time (s) from the vehicle's last cue above threshold (its
  specific force off ``(0, 0, g)`` or its angular velocity, not through the models) to the last
  instant the platform is away from neutral (translation beyond 5 % of its largest, or
  rotation beyond 5 % of its largest and 0.1°): how long the platform takes to wash out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .motion import GRAVITY, VehicleMotion
from .vestibular import THRESHOLDS, Thresholds, perceived

__all__ = ["head_motion", "CueMeasures", "cue_measures", "back_to_neutral"]

_AXES = ("x", "y", "z")


def head_motion(t: np.ndarray, positions: np.ndarray, rotations: np.ndarray,
                head: object = None, name: str = "platform") -> VehicleMotion:
    """The specific force and angular velocity at the head (module docstring) of poses
    ``positions`` (n, 3), ``rotations`` (n, 3, 3) sampled at the uniform times ``t`` (n,)
    (second-order central differences; one-sided at the ends)."""
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"{name}: the cue is measured from at least 2 samples of its motion, "
                         f"got {t.size} (a run shorter than one step of the measures' grid)")
    R = np.asarray(rotations, dtype=np.float64)
    h = np.zeros(3) if head is None else np.asarray(head, dtype=np.float64)
    ph = np.asarray(positions, dtype=np.float64) + R @ h
    dt = float(t[1] - t[0])
    acc = np.gradient(np.gradient(ph, dt, axis=0), dt, axis=0)
    f = np.einsum("nji,nj->ni", R, acc + np.array([0.0, 0.0, GRAVITY]))
    rot = Rotation.from_matrix(R)
    step = (rot[1:] * rot[:-1].inv()).as_rotvec() / dt  # base-frame ω between samples
    w = np.empty((t.size, 3))
    w[1:-1] = 0.5 * (step[1:] + step[:-1])
    w[0], w[-1] = step[0], step[-1]
    return VehicleMotion(t, f, np.einsum("nji,nj->ni", R, w), name)


@dataclass(frozen=True)
class CueMeasures:
    """The measures of the module docstring; arrays per head axis (x, y, z)."""

    f_rms: np.ndarray
    f_peak: np.ndarray
    omega_rms: np.ndarray
    omega_peak: np.ndarray
    perceived_f_rms: np.ndarray
    perceived_f_peak: np.ndarray
    perceived_omega_rms: np.ndarray
    perceived_omega_peak: np.ndarray
    false_cues: np.ndarray  # (6,): specific force x, y, z then angular velocity x, y, z
    spurious_cues: np.ndarray  # (6,)
    back_to_neutral: float

    def summary(self) -> dict[str, float]:
        """Scalars: the RMS over the axes (``√(mean over axes of rms²)``), the largest peak,
        the cue counts summed over the six channels, ``back_to_neutral``; angular ones in
        °/s (``_deg`` names)."""
        def rms(a: np.ndarray) -> float:
            return float(np.sqrt(np.mean(np.square(a))))

        deg = float(np.degrees(1.0))
        return {
            "f_rms": rms(self.f_rms), "f_peak": float(self.f_peak.max()),
            "omega_rms_deg": deg * rms(self.omega_rms),
            "omega_peak_deg": deg * float(self.omega_peak.max()),
            "perceived_f_rms": rms(self.perceived_f_rms),
            "perceived_f_peak": float(self.perceived_f_peak.max()),
            "perceived_omega_rms_deg": deg * rms(self.perceived_omega_rms),
            "perceived_omega_peak_deg": deg * float(self.perceived_omega_peak.max()),
            "false_cues": int(self.false_cues.sum()),
            "spurious_cues": int(self.spurious_cues.sum()),
            "back_to_neutral_s": self.back_to_neutral,
        }


def _onsets(mask: np.ndarray) -> np.ndarray:
    """Per column, how many stretches of ``True`` begin (n, k) -> (k,)."""
    m = mask.astype(np.int8)
    starts = np.diff(np.vstack([np.zeros((1, m.shape[1]), np.int8), m]), axis=0) == 1
    return starts.sum(axis=0)


def cue_measures(vehicle: VehicleMotion, platform: VehicleMotion, *,
                 translation: np.ndarray | None = None, angles: np.ndarray | None = None,
                 thresholds: Thresholds = THRESHOLDS) -> CueMeasures:
    """The measures of ``platform`` (its cues at the head, e.g. :func:`head_motion`)
    against ``vehicle``, on the platform's uniform grid (the vehicle's log interpolated to
    it). ``translation`` (n, 3) and ``angles`` (n, 3) of the platform from neutral, on the
    same grid, give :attr:`CueMeasures.back_to_neutral` (NaN without them)."""
    t = platform.t
    fv = np.column_stack([np.interp(t, vehicle.t, vehicle.f[:, i]) for i in range(3)])
    wv = np.column_stack([np.interp(t, vehicle.t, vehicle.omega[:, i]) for i in range(3)])
    ef, ew = platform.f - fv, platform.omega - wv
    pf_v, pw_v = perceived(t, fv, wv)
    pf_p, pw_p = perceived(t, platform.f, platform.omega)
    epf, epw = pf_p - pf_v, pw_p - pw_v
    thr = np.concatenate([thresholds.specific_force, thresholds.angular_velocity])
    pv = np.column_stack([pf_v - pf_v[0] * np.array([0, 0, 1.0]), pw_v])  # felt, gravity off
    pp = np.column_stack([pf_p - pf_p[0] * np.array([0, 0, 1.0]), pw_p])
    above = np.abs(pp) > thr
    false = _onsets(above & (pp * pv < 0))
    spurious = _onsets(above & (np.abs(pv) <= thr))
    back = float("nan")
    if translation is not None and angles is not None:
        raw = np.column_stack([fv - np.array([0.0, 0.0, GRAVITY]), wv])
        quiet = np.flatnonzero(np.any(np.abs(raw) > thr, axis=1))
        t_quiet = float(t[quiet[-1]]) if quiet.size else float(t[0])
        back = back_to_neutral(t, translation, angles, t_quiet)

    def rms(e: np.ndarray) -> np.ndarray:
        return np.sqrt(np.mean(e ** 2, axis=0))

    def peak(e: np.ndarray) -> np.ndarray:
        return np.max(np.abs(e), axis=0)

    return CueMeasures(rms(ef), peak(ef), rms(ew), peak(ew), rms(epf), peak(epf), rms(epw),
                       peak(epw), false, spurious, back)


def back_to_neutral(t: np.ndarray, translation: np.ndarray, angles: np.ndarray,
                    since: float, fraction: float = 0.05, min_angle_deg: float = 0.1) -> float:
    """The time after ``since`` (s) of the last sample away from neutral: ``|x|`` above
    ``fraction`` of its largest, or the rotation angle above ``fraction`` of its largest
    and ``min_angle_deg`` (0 if it is back by ``since``; ``inf`` if still away at the end,
    the log's last sample excepted)."""
    x = np.linalg.norm(np.asarray(translation), axis=1)
    a = Rotation.from_euler("xyz", np.asarray(angles)).magnitude()
    away = (x > fraction * x.max()) | (a > max(fraction * a.max(), np.radians(min_angle_deg)))
    idx = np.flatnonzero(away)
    if not idx.size:
        return 0.0
    if idx[-1] == t.size - 1:
        return float("inf")
    return max(0.0, float(t[idx[-1] + 1]) - since)
