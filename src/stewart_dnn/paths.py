"""Rotation and pose references ``R_d(t)``, ``ω_d(t)`` (SE(3) paths), evaluated in compiled code.

A :class:`RotationPath` is called as ``path(t) -> (R_d, ω_d)``: for a scalar ``t`` a (3, 3)
rotation and a (3,) angular velocity, for a (n,) array of times (n, 3, 3) and (n, 3).
``Ṙ_d = [ω_d]× R_d`` with ``ω_d`` in the base frame (the conventions of ``π̇ = (v, ω)``).
A :class:`PosePath` pairs a position path (a :class:`~stewart_dnn.trajectories.Trajectory`)
with a rotation path; it is itself a trajectory (its position), so it serves a position task
too. :class:`PoseSamples` interpolates sampled poses, from arrays or a CSV file
(:meth:`PoseSamples.from_csv`; the columns are documented in ``docs/tasks.md``).

Every path here is held as the plain numbers of its compiled code
(``_kernels.paths.rotation_path_at_into``, ``_kernels.trajectories.position_path_at_into``),
precomputed once at construction with scipy (``CubicSpline``, ``RotationSpline``): the one
formula serves the Python call, the compiled tick and the compiled loop.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ._kernels.paths import rotation_path_eval_into
from ._kernels.trajectories import (
    PATH_POINT,
    PATH_SPLINE,
    ROT_CONST,
    ROT_SINE,
    ROT_SPLINE,
    position_path_at_into,
    position_path_eval_into,
)
from ._validate import as_vector, read_text_file
from .pose import as_rotation_matrix, is_scipy_rotation
from .trajectories import Trajectory, as_times

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

# scipy's splines and rotations are imported where a path is built from samples: a command
# whose paths are the built-in ones does not pay for importing them

__all__ = ["RotationPath", "FixedRotation", "SineRotation", "RotationSamples", "Point",
           "PosePath", "PoseSamples", "POSITION_METHODS", "ROTATION_METHODS", "path_code",
           "rotation_code", "SampleError", "MAX_OVERSHOOT"]

#: How :class:`RotationSamples` interpolates between its knots: ``"cubic"``, the C² spline in
#: so(3) of scipy's ``RotationSpline`` (continuous angular velocity); ``"slerp"``, constant
#: angular velocity on each interval (the angular velocity jumps at the knots).
ROTATION_METHODS = ("cubic", "slerp")
#: How :class:`PoseSamples` interpolates its positions between the knots: ``"cubic"``, the
#: not-a-knot C² spline of scipy's ``CubicSpline`` (smooth, but it rings at a step in the
#: samples); ``"pchip"``, scipy's ``PchipInterpolator`` (C¹, each piece monotone, so between
#: its two samples: no overshoot at a step); ``"linear"``, constant velocity on each interval
#: (the velocity jumps at the knots).
POSITION_METHODS = ("cubic", "pchip", "linear")
#: How far a :class:`PoseSamples` spline may leave its samples' bounding box, in multiples of
#: the box's size (its largest side): beyond it the samples are refused.
MAX_OVERSHOOT = 10.0


class SampleError(ValueError):
    """A sampled path refused at one of its samples (:attr:`sample`, its index), so that a
    reader of a file can name that sample's line (:meth:`PoseSamples.from_csv`)."""

    def __init__(self, key: str, sample: int, what: str) -> None:
        super().__init__(f"{key}: sample {sample}: {what}")
        self.sample, self.what = sample, what


def _first_steep(t: np.ndarray, values: np.ndarray) -> int:
    """The first sample whose step from the one before is no finite rate (else 1)."""
    with np.errstate(all="ignore"):
        rates = np.diff(values, axis=0) / np.diff(t)[:, None]
    bad = np.flatnonzero(~np.all(np.isfinite(rates), axis=1))
    return int(bad[0]) + 1 if bad.size else 1


def _cubic_ranges(t: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The least and largest value of each piece of a piecewise cubic (scipy's ``c``, (4,
    n − 1, 3): ``c0 s³ + c1 s² + c2 s + c3`` for ``s`` in ``[0, h]``), per axis: at the ends
    and where its derivative vanishes inside."""
    a, b, cc, d = c
    h = np.diff(t)[:, None]
    with np.errstate(all="ignore"):
        A, B = 3.0 * a, 2.0 * b
        m = np.maximum(np.maximum(np.abs(A), np.abs(B)), np.abs(cc))
        m = np.where(m > 0, m, 1.0)  # the roots of A s² + B s + C are those scaled by 1/m
        A, B, C = A / m, B / m, cc / m
        sq = np.sqrt(np.maximum(B * B - 4.0 * A * C, 0.0))
        q = -0.5 * (B + np.where(B < 0, -sq, sq))  # the roots without cancellation
        roots = [q / A, C / q]
        s = np.stack([np.zeros_like(a), np.broadcast_to(h, a.shape),
                      *(np.clip(np.nan_to_num(r, nan=0.0), 0.0, h) for r in roots)])
        vals = ((a * s + b) * s + cc) * s + d
    return vals.min(axis=0), vals.max(axis=0)


def _check_position_method(method: object) -> None:
    if method not in POSITION_METHODS:
        raise ValueError(f"position_method: expected one of {', '.join(POSITION_METHODS)}, "
                         f"got {method!r}")


def _position_coefficients(t: np.ndarray, p: np.ndarray, method: str) -> np.ndarray:
    """The piecewise cubic of the positions ``p`` (n, 3) at the knots ``t``, as scipy's
    ``PPoly.c`` (4, n − 1, 3): ``c0 s³ + c1 s² + c2 s + c3``, ``s = t − t_i`` on interval i
    (the one form ``_kernels.trajectories.position_path_at_into`` evaluates). ``"pchip"``:
    the Hermite cubic on each interval with the slopes of Fritsch and Butland's harmonic mean
    (scipy's ``PchipInterpolator``); ``"linear"``: ``c2`` the interval's slope, ``c0 = c1 =
    0``. NaN where the rates overflow (refused by :func:`_check_spline`)."""
    from scipy.interpolate import CubicSpline, PchipInterpolator

    n = t.size
    try:
        with np.errstate(all="ignore"):
            if method == "cubic":
                return np.asarray(CubicSpline(t, p, axis=0).c)
            if method == "pchip":
                return np.asarray(PchipInterpolator(t, p, axis=0).c)
            c = np.zeros((4, n - 1, 3))
            c[2] = np.diff(p, axis=0) / np.diff(t)[:, None]
            c[3] = p[:-1]
            return c
    except ValueError:  # scipy's words name no sample
        return np.full((4, n - 1, 3), np.nan)


def _check_spline(t: np.ndarray, p: np.ndarray, c: np.ndarray, key: str) -> None:
    """Refuse a position spline that leaves the samples' bounding box by more than
    MAX_OVERSHOOT times its size, naming the sample its piece starts at: knots too close in
    time for those around them make it swing far (samples at 0, 10⁻¹² s and 1 s put it
    10⁹ m away)."""
    if not np.all(np.isfinite(c)):
        raise SampleError(key, _first_steep(t, p), "the spline to it is not finite (the "
                          "step is too steep for its time)")
    unit = max(float(np.max(np.abs(p))), 1.0)  # in units of the samples: nothing overflows
    p, c = p / unit, c / unit
    lo, hi = p.min(axis=0), p.max(axis=0)
    size = max(float(np.max(hi - lo)), 1e-9 * (1.0 + float(np.max(np.abs(p)))))
    vmin, vmax = _cubic_ranges(t, c)
    over = np.maximum(vmax - hi, lo - vmin).max(axis=1)
    bad = np.flatnonzero(~(over <= MAX_OVERSHOOT * size))
    if bad.size:
        i = int(bad[0])
        raise SampleError(key, i, f"the spline from it to the next sample leaves the samples' "
                          f"bounding box by {over[i] * unit:.3g} m, more than "
                          f"{MAX_OVERSHOOT:g} × its size {size * unit:.3g} m "
                          "(samples too close in time for those around them?)")


def _shown(text: str, most: int = 20) -> str:
    """``text`` quoted for an error, shortened (a file that is no CSV is not echoed)."""
    return repr(text if len(text) <= most else text[:most] + "…")


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


def _sample_times(t: object, key: str = "t") -> np.ndarray:
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"{key}: expected at least 2 sample times, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"{key}: entry {int(np.argmin(np.isfinite(t)))} is NaN or infinite")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{key}: sample times must be strictly increasing; entry {i + 1} "
                         f"({t[i + 1]:g}) follows {t[i]:g}")
    return t


class RotationPath:
    """Base class of the rotation references: its compiled code (ROT_*) in ``_code``
    (:func:`rotation_code`)."""

    _code: np.ndarray

    def __call__(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ts, scalar = as_times(t)
        Rs = np.empty((len(ts), 3, 3))
        W = np.empty((len(ts), 3))
        rotation_path_eval_into(self._code, ts, Rs, W)
        return (Rs[0], W[0]) if scalar else (Rs, W)

    def rotation(self, t: float | np.ndarray) -> np.ndarray:
        return self(t)[0]

    def angular_velocity(self, t: float | np.ndarray) -> np.ndarray:
        return self(t)[1]


class FixedRotation(RotationPath):
    """A constant rotation ``R_d`` (``ω_d = 0``); a matrix, a quaternion ``[x, y, z, w]``
    or a scipy ``Rotation``."""

    def __init__(self, rotation: object = None) -> None:
        R = np.eye(3) if rotation is None else _rotation(rotation, "rotation")
        self.R = _readonly(R)
        self._code = _readonly(np.concatenate([[ROT_CONST], R.ravel()]))


class SineRotation(RotationPath):
    """Sinusoidal roll, pitch and yaw about the fixed base axes x, y, z composed on ``base``:
    ``R_d = Rz(γ) Ry(β) Rx(α) R0``, each angle ``a sin(2π f t + φ)`` (a motion seat's
    rotational cues). ``amplitude_deg`` and ``phase_deg`` in degrees, ``frequency`` in Hz,
    each three numbers (roll, pitch, yaw) or one for all."""

    def __init__(self, amplitude_deg: object, frequency: object = 1.0,
                 phase_deg: object = 0.0, base: object = None) -> None:
        amp = _three(amplitude_deg, "amplitude_deg")
        freq = _three(frequency, "frequency")
        phase = _three(phase_deg, "phase_deg")
        if np.any(freq < 0):
            raise ValueError(f"frequency: expected non-negative numbers (Hz), got {freq}")
        R0 = np.eye(3) if base is None else _rotation(base, "base")
        self.amplitude_deg, self.frequency, self.phase_deg = (_readonly(amp), _readonly(freq),
                                                              _readonly(phase))
        self._code = _readonly(np.concatenate([[ROT_SINE], R0.ravel(), np.radians(amp), freq,
                                               np.radians(phase)]))


class RotationSamples(RotationPath):
    """Interpolated sampled rotations at increasing times ``t`` (n,): ``rotations`` as
    (n, 3, 3) matrices, (n, 4) quaternions ``[x, y, z, w]`` or a scipy ``Rotation``.

    ``method="cubic"``: scipy's ``RotationSpline`` (a cubic in so(3) on each interval,
    ``R = R_i exp([v(t)]×)``, continuous angular acceleration); ``"slerp"``: ``v`` linear
    (constant angular velocity on each interval). Held, with ``ω_d = 0``, outside the knots.
    """

    def __init__(self, t: object, rotations: object, method: str = "cubic") -> None:
        if method not in ROTATION_METHODS:
            raise ValueError(f"method: expected one of {', '.join(ROTATION_METHODS)}, "
                             f"got {method!r}")
        ts = _sample_times(t)
        rot = _rotations(rotations, ts.size, "rotations")
        n = ts.size
        steps = (rot[:-1].inv() * rot[1:]).as_rotvec()
        try:
            with np.errstate(all="ignore"):
                if method == "cubic":
                    from scipy.spatial.transform import RotationSpline

                    c = np.asarray(RotationSpline(ts, rot).interpolator.c)  # (4, n − 1, 3)
                else:
                    c = np.zeros((4, n - 1, 3))
                    c[2] = steps / np.diff(ts)[:, None]
        except ValueError:  # scipy's words name no sample
            c = np.full((4, n - 1, 3), np.nan)
        if not np.all(np.isfinite(c)):
            raise SampleError("rotations", _first_steep(ts, np.vstack([np.zeros(3),
                                                                       np.cumsum(steps, 0)])),
                              "the rotation spline to it is not finite (the turn is too "
                              "fast for its time)")
        Ri = rot[:-1].as_matrix()
        self.t, self.method = _readonly(ts), method
        self._code = _readonly(np.concatenate([[ROT_SPLINE, n], ts, Ri.ravel(), c.ravel()]))


class Point(Trajectory):
    """A fixed point ``p_d`` (``ṗ_d = 0``)."""

    def __init__(self, point: object) -> None:
        self.point = _readonly(as_vector(point, 3, "point"))
        self._code = _readonly(np.concatenate([[PATH_POINT], self.point]))

    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _position_eval(self._code, t)

    def _path_code(self) -> np.ndarray:
        return self._code


def _position_eval(code: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.empty((len(t), 3))
    v = np.empty((len(t), 3))
    position_path_eval_into(code, t, p, v)
    return p, v


class PosePath(Trajectory):
    """A pose reference: the position path ``position`` (a Trajectory: ``p_d``, ``ṗ_d`` of
    the task's point) and the rotation path ``rotation`` (default: the identity)."""

    def __init__(self, position: Trajectory, rotation: RotationPath | None = None) -> None:
        if not isinstance(position, Trajectory):
            raise ValueError(f"position: expected a Trajectory, got {type(position).__name__}")
        if rotation is None:
            rotation = FixedRotation()
        if not isinstance(rotation, RotationPath):
            raise ValueError(f"rotation: expected a RotationPath, got "
                             f"{type(rotation).__name__}")
        self.position_path, self.rotation_path = position, rotation

    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.position_path(t)

    def _path_code(self) -> np.ndarray | None:
        return path_code(self.position_path)

    def at_into(self, t: float, p: np.ndarray, v: np.ndarray) -> None:
        self.position_path.at_into(t, p, v)

    def pose(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                    np.ndarray]:
        """``(p_d, ṗ_d, R_d, ω_d)`` at ``t``."""
        p, v = self.position_path(t)
        R, w = self.rotation_path(t)
        return p, v, R, w


class PoseSamples(PosePath):
    """Interpolated sampled poses: ``positions`` (n, 3) and ``rotations`` (n, 3, 3 matrices,
    n, 4 quaternions ``[x, y, z, w]``, or a scipy ``Rotation``) at strictly increasing
    times ``t`` (n,). The position is a piecewise cubic in time (``position_method``, one of
    :data:`POSITION_METHODS`: the not-a-knot cubic spline, ``"pchip"``'s shape-preserving
    Hermite cubic — the one for measured data with steps — or ``"linear"``), its velocity the
    piecewise cubic's derivative; the rotation a :class:`RotationSamples`
    (``rotation_method``: ``"cubic"`` or ``"slerp"``). Held, with zero velocities, outside
    ``[t[0], t[-1]]``. At the knots both reproduce the samples."""

    _source: tuple[str, list[int]] | None = None  # from_csv's file and sample lines

    def __init__(self, t: object, positions: object, rotations: object,
                 rotation_method: str = "cubic", position_method: str = "cubic") -> None:
        _check_position_method(position_method)
        ts = _sample_times(t)
        p = np.asarray(positions, dtype=np.float64)
        if p.shape != (ts.size, 3):
            raise ValueError(f"positions: expected shape ({ts.size}, 3), got {p.shape}")
        if not np.all(np.isfinite(p)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(p), axis=1))[0])
            raise ValueError(f"positions: sample {bad} has NaN or infinite entries")
        self.t = _readonly(ts)
        self.positions = _readonly(p)
        self.position_method = position_method
        c = _position_coefficients(ts, p, position_method)
        _check_spline(ts, p, c, "positions")
        self._code = _readonly(np.concatenate([[PATH_SPLINE, ts.size], ts, c.ravel()]))
        super().__init__(_Spline(self._code), RotationSamples(ts, rotations, rotation_method))

    def position_range(self) -> tuple[np.ndarray, np.ndarray]:
        """The least and largest ``p_d`` (n − 1, 3) of each piece of the spline, from sample
        ``i`` to ``i + 1`` (beyond ``[t[0], t[-1]]`` the path is held)."""
        n = self.t.size
        c = self._code[2 + n:].reshape(4, n - 1, 3)
        return _cubic_ranges(np.asarray(self.t), c)

    def where(self, sample: int) -> str:
        """Where sample ``sample`` came from: its file and line (:meth:`from_csv`), or its
        index."""
        src = self._source
        return f"{src[0]}, line {src[1][sample]}" if src else f"sample {sample}"

    @classmethod
    def from_csv(cls, path: str | Path, rotation_method: str = "cubic",
                 position_method: str = "cubic") -> PoseSamples:
        """Read sampled poses from a CSV file with a header row naming its columns:
        ``t, x, y, z`` (s, m) and either ``qx, qy, qz, qw`` (a unit quaternion) or
        ``roll_deg, pitch_deg, yaw_deg`` (degrees: ``R = Rz(yaw) Ry(pitch) Rx(roll)``, about
        the fixed base axes). Lines starting with ``#`` and blank lines are skipped. A bad
        file raises a ``ValueError`` naming the file, line and column; ``rotation_method`` and
        ``position_method`` as in :class:`PoseSamples`."""
        _check_position_method(position_method)
        text = read_text_file(path, "file")
        rows = [(i + 1, line) for i, line in enumerate(text.splitlines())
                if line.strip() and not line.lstrip().startswith("#")]
        where = str(path)
        if not rows:
            raise ValueError(f"{where}: no header row (t, x, y, z, then qx, qy, qz, qw or "
                             "roll_deg, pitch_deg, yaw_deg)")
        hline, header = rows[0]
        names = [h.strip() for h in next(csv.reader([header]))]
        quat, rpy = ["qx", "qy", "qz", "qw"], ["roll_deg", "pitch_deg", "yaw_deg"]
        for option in (["t", "x", "y", "z", *quat], ["t", "x", "y", "z", *rpy]):
            if set(option) <= set(names):
                cols = option
                break
        else:
            missing = [c for c in ["t", "x", "y", "z"] if c not in names]
            what = f"missing {', '.join(missing)}" if missing else \
                "no rotation columns (qx, qy, qz, qw or roll_deg, pitch_deg, yaw_deg)"
            raise ValueError(f"{where}, line {hline}: the header row: {what}")
        unknown = [c for c in names if c not in cols]
        if unknown:
            raise ValueError(f"{where}, line {hline}: unknown column {_shown(unknown[0])} "
                             f"(the columns are {', '.join(cols)})")
        index = [names.index(c) for c in cols]
        data = np.empty((len(rows) - 1, len(cols)))
        for r, (line_no, line) in enumerate(rows[1:]):
            fields = next(csv.reader([line]))
            if len(fields) != len(names):
                raise ValueError(f"{where}, line {line_no}: {len(fields)} fields, the header "
                                 f"has {len(names)}")
            for q, (c, j) in enumerate(zip(cols, index, strict=True)):
                try:
                    val = float(fields[j])
                except ValueError:
                    raise ValueError(f"{where}, line {line_no}, column {c!r}: expected a "
                                     f"number, got {_shown(fields[j].strip())}") from None
                if not np.isfinite(val):
                    raise ValueError(f"{where}, line {line_no}, column {c!r}: {val} is not "
                                     "a finite number")
                data[r, q] = val
        lines = [ln for ln, _ in rows[1:]]
        if data.shape[0] < 2:
            raise ValueError(f"{where}: expected at least 2 samples, got {data.shape[0]}")
        bad = np.flatnonzero(np.diff(data[:, 0]) <= 0)
        if bad.size:
            i = int(bad[0]) + 1
            raise ValueError(f"{where}, line {lines[i]}, column 't': times must be strictly "
                             f"increasing ({data[i, 0]:g} follows {data[i - 1, 0]:g})")
        from scipy.spatial.transform import Rotation

        if cols[4] == "qx":
            quats = data[:, 4:8]
            norms = np.linalg.norm(quats, axis=1)
            off = np.flatnonzero(np.abs(norms - 1.0) > 1e-3)
            if off.size:
                i = int(off[0])
                raise ValueError(f"{where}, line {lines[i]}: the quaternion (qx, qy, qz, qw) "
                                 f"has norm {norms[i]:.6g}, not 1 (a rotation's is)")
            rot = Rotation.from_quat(quats / norms[:, None])
        else:
            rot = Rotation.from_euler("xyz", data[:, 4:7], degrees=True)
        try:
            samples = cls(data[:, 0], data[:, 1:4], rot, rotation_method, position_method)
            samples._source = (where, lines)
            return samples
        except SampleError as exc:
            raise ValueError(f"{where}, line {lines[exc.sample]}: {exc.what}") from None
        except ValueError as exc:
            raise ValueError(f"{where}, lines {lines[0]}-{lines[-1]}: {exc}") from None


class _Spline(Trajectory):
    """The position spline of a :class:`PoseSamples` (its PATH_SPLINE code)."""

    def __init__(self, code: np.ndarray) -> None:
        self._code = code

    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _position_eval(self._code, t)

    def at_into(self, t: float, p: np.ndarray, v: np.ndarray) -> None:
        position_path_at_into(self._code, float(t), p, v)

    def _path_code(self) -> np.ndarray:
        return self._code


def path_code(path: Trajectory) -> np.ndarray | None:
    """The compiled code of the position path ``path`` (``None``: a path evaluated in
    Python, e.g. :class:`~stewart_dnn.trajectories.FromFunction`)."""
    getter = getattr(path, "_path_code", None)
    return getter() if getter is not None else None


def rotation_code(path: RotationPath) -> np.ndarray:
    """The compiled code of the rotation path ``path`` (``ROT_*``: what
    ``_kernels.paths.rotation_path_at_into`` evaluates; every rotation path has one)."""
    return path._code


def _three(value: object, key: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    return as_vector(arr, 3, key)


def _rotation(value: object, key: str) -> np.ndarray:
    if is_scipy_rotation(value):
        if not value.single:
            raise ValueError(f"{key}: expected one rotation, got {len(value)}")
        return value.as_matrix()
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape == (4,):
        nq = float(np.linalg.norm(arr))
        if not (np.isfinite(nq) and abs(nq - 1.0) <= 1e-3):
            raise ValueError(f"{key}: a quaternion [x, y, z, w] of norm 1 expected, norm {nq:g}")
        from scipy.spatial.transform import Rotation

        return Rotation.from_quat(arr / nq).as_matrix()
    try:
        return as_rotation_matrix(arr)
    except ValueError as exc:
        raise ValueError(f"{key}: {exc}") from None


def _rotations(value: object, n: int, key: str) -> Rotation:
    from scipy.spatial.transform import Rotation

    if isinstance(value, Rotation):
        if value.single or len(value) != n:
            raise ValueError(f"{key}: expected {n} rotations")
        return value
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape == (n, 4):
        norms = np.linalg.norm(arr, axis=1)
        bad = np.flatnonzero(~(np.abs(norms - 1.0) <= 1e-3))
        if bad.size:
            raise ValueError(f"{key}: sample {int(bad[0])} is a quaternion of norm "
                             f"{norms[bad[0]]:.6g}, not 1")
        return Rotation.from_quat(arr / norms[:, None])
    if arr.shape == (n, 3, 3):
        for i in range(n):
            try:
                as_rotation_matrix(arr[i])
            except ValueError as exc:
                raise ValueError(f"{key}: sample {i}: {exc}") from None
        return Rotation.from_matrix(arr)
    raise ValueError(f"{key}: expected ({n}, 3, 3) matrices or ({n}, 4) quaternions, "
                     f"got shape {arr.shape}")
