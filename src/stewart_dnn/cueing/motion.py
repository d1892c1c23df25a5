"""Vehicle motion at the driver's head: specific force and angular velocity, from a CSV log.

Frames and signs (every module of :mod:`stewart_dnn.cueing` follows them):

- the vehicle's **body frame at the head**: origin at the driver's (pilot's) head, ``x``
  forward, ``y`` left, ``z`` up (right-handed; ISO 8855 for cars, the aircraft body axes
  with ``y`` and ``z`` reversed);
- the **specific force** ``f = a − g`` (m/s²): the head's acceleration ``a`` minus gravity
  ``g`` (``g = (0, 0, −9.81)`` in a level frame), in the body frame. It is what the
  otoliths and the seat feel: a level vehicle at rest reads ``f = (0, 0, +9.81)``, a car
  accelerating forward at 3 m/s² reads ``f_x = +3`` (the seat pushes the driver forward);
- the **angular velocity** ``ω = (p, q, r)`` (rad/s) of the body, in the body frame:
  ``p`` roll rate about ``x``, ``q`` pitch rate about ``y`` (positive: nose *down*, since
  ``y`` points left), ``r`` yaw rate about ``z`` (positive: turning left).

A log gives either ``ax, ay, az`` (the acceleration ``a`` without gravity; the vehicle is
taken level, so ``f = a + (0, 0, 9.81)``) or ``fx, fy, fz`` (``f`` itself, what an IMU
reads), and ``p, q, r`` (rad/s) or ``p_deg, q_deg, r_deg`` (degrees per second).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._validate import MAX_MAGNITUDE, as_number, read_text_file
from ..errors import ScenarioError

__all__ = ["GRAVITY", "VehicleMotion", "MotionError"]

#: Standard gravity (m/s²), the magnitude of ``g`` in ``f = a − g``.
GRAVITY = 9.81

#: The error of a bad motion log or datagram: a ``ValueError`` (the package's
#: :class:`~stewart_dnn.errors.ScenarioError`: the log is a run's input file) whose message
#: names the file (or datagram), the line and the column.
MotionError = ScenarioError

_LINEAR = (("ax", "ay", "az"), ("fx", "fy", "fz"))
_ANGULAR = (("p", "q", "r"), ("p_deg", "q_deg", "r_deg"))
_HEADER_HELP = ("t, then ax, ay, az (m/s², gravity excluded) or fx, fy, fz (specific force, "
                "gravity included), then p, q, r (rad/s) or p_deg, q_deg, r_deg (°/s)")


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class VehicleMotion:
    """A vehicle's motion at the head, sampled: times ``t`` (n,) strictly increasing (s),
    specific force ``f`` (n, 3) (m/s², gravity included) and angular velocity ``omega``
    (n, 3) (rad/s), both in the body frame at the head (module docstring). ``name``: where
    it came from (a file name), for messages and tables."""

    t: np.ndarray
    f: np.ndarray
    omega: np.ndarray
    name: str = ""

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=np.float64)
        where = self.name or "motion"
        if t.ndim != 1 or t.size < 2:
            raise MotionError(f"{where}: t: expected at least 2 samples, got shape {t.shape}")
        for key in ("f", "omega"):
            a = np.asarray(getattr(self, key), dtype=np.float64)
            if a.shape != (t.size, 3):
                raise MotionError(f"{where}: {key}: expected shape ({t.size}, 3), got {a.shape}")
            if not np.all(np.isfinite(a)):
                row = int(np.flatnonzero(~np.all(np.isfinite(a), axis=1))[0])
                raise MotionError(f"{where}: {key}: sample {row} is NaN or infinite")
            object.__setattr__(self, key, _readonly(a))
        if not np.all(np.isfinite(t)):
            raise MotionError(f"{where}: t: sample {int(np.argmin(np.isfinite(t)))} is NaN or "
                              "infinite")
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            i = int(bad[0]) + 1
            raise MotionError(f"{where}: t: times must be strictly increasing ({t[i]:g} "
                              f"follows {t[i - 1]:g})")
        object.__setattr__(self, "t", _readonly(t))

    @classmethod
    def at_rest(cls, duration: float, dt: float = 0.01) -> VehicleMotion:
        """A level vehicle at rest for ``duration`` s: ``f = (0, 0, g)``, ``ω = 0``."""
        t = np.arange(0.0, duration + 0.5 * dt, dt)
        f = np.tile([0.0, 0.0, GRAVITY], (t.size, 1))
        return cls(t, f, np.zeros((t.size, 3)), "at rest")

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def resample(self, dt: float) -> VehicleMotion:
        """The motion on the uniform grid ``t0, t0 + dt, …`` up to ``t[-1]``, each channel
        interpolated linearly (the washout filters run at a fixed rate)."""
        dt = as_number(dt, "dt", "pos")
        t = self.t[0] + dt * np.arange(int(np.floor(self.duration / dt + 1e-9)) + 1)
        f = np.column_stack([np.interp(t, self.t, self.f[:, i]) for i in range(3)])
        w = np.column_stack([np.interp(t, self.t, self.omega[:, i]) for i in range(3)])
        return VehicleMotion(t, f, w, self.name)

    @classmethod
    def from_csv(cls, path: str | Path) -> VehicleMotion:
        """Read a motion log: a header row naming ``t`` then the linear columns ``ax, ay,
        az`` (gravity excluded: ``f = a + (0, 0, 9.81)``) or ``fx, fy, fz`` (specific force)
        then the angular ones ``p, q, r`` (rad/s) or ``p_deg, q_deg, r_deg`` (°/s), in any
        order. Lines starting with ``#`` and blank lines are skipped. A bad file raises
        :data:`MotionError` (a ``ValueError``) naming the file, the line and the column: a
        missing, duplicate or unknown column, a field that is no finite number (NaN, inf,
        beyond ±1e6), a row with too few or too many fields, times not strictly increasing,
        fewer than 2 samples."""
        where = str(path)
        try:
            text = read_text_file(path, "file")
        except ValueError as exc:
            raise MotionError(str(exc)) from None
        rows = [(i + 1, line) for i, line in enumerate(text.splitlines())
                if line.strip() and not line.lstrip().startswith("#")]
        if not rows:
            raise MotionError(f"{where}: no header row ({_HEADER_HELP})")
        hline, header = rows[0]
        names = [h.strip() for h in next(csv.reader([header]))]
        cols = _columns(names, f"{where}, line {hline}")
        data = np.empty((len(rows) - 1, 7))
        index = [names.index(c) for c in cols]
        for r, (line_no, line) in enumerate(rows[1:]):
            fields = next(csv.reader([line]))
            if len(fields) != len(names):
                raise MotionError(f"{where}, line {line_no}: {len(fields)} fields, the header "
                                  f"(line {hline}) has {len(names)}")
            for q, (c, j) in enumerate(zip(cols, index, strict=True)):
                data[r, q] = _number(fields[j], f"{where}, line {line_no}, column {c!r}")
        if data.shape[0] < 2:
            raise MotionError(f"{where}: expected at least 2 samples, got {data.shape[0]}")
        lines = [ln for ln, _ in rows[1:]]
        bad = np.flatnonzero(np.diff(data[:, 0]) <= 0)
        if bad.size:
            i = int(bad[0]) + 1
            raise MotionError(f"{where}, line {lines[i]}, column 't': times must be strictly "
                              f"increasing ({data[i, 0]:g} follows {data[i - 1, 0]:g})")
        f = data[:, 1:4].copy()
        if cols[1] == "ax":
            f[:, 2] += GRAVITY
        w = data[:, 4:7] if cols[4] == "p" else np.radians(data[:, 4:7])
        return cls(data[:, 0], f, w, Path(path).name)

    def to_csv(self, path: str | Path, comment: str = "") -> Path:
        """Write ``t, fx, fy, fz, p_deg, q_deg, r_deg`` (what :meth:`from_csv` reads back),
        ``comment`` as ``#`` lines above the header."""
        out = Path(path)
        lines = [f"# {ln}".rstrip() for ln in comment.splitlines()]
        lines.append("t,fx,fy,fz,p_deg,q_deg,r_deg")
        wd = np.degrees(self.omega)
        for k in range(self.t.size):
            vals = [self.t[k], *self.f[k], *wd[k]]
            lines.append(",".join(f"{v:.6g}" for v in vals))
        out.write_text("\n".join(lines) + "\n")
        return out


def _columns(names: list[str], where: str) -> list[str]:
    """The seven columns ``t``, three linear, three angular, or a :data:`MotionError`."""
    seen: set[str] = set()
    for c in names:
        if c in seen:
            raise MotionError(f"{where}, column {c!r}: named twice in the header")
        seen.add(c)
    if "t" not in names:
        raise MotionError(f"{where}: header {names}: missing t ({_HEADER_HELP})")
    picked = ["t"]
    for options, what in ((_LINEAR, "linear"), (_ANGULAR, "angular")):
        full = [o for o in options if set(o) <= seen]
        if len(full) > 1:
            raise MotionError(f"{where}: header {names}: both {', '.join(full[0])} and "
                              f"{', '.join(full[1])} (give one {what} set)")
        if not full:
            want = " or ".join(", ".join(o) for o in options)
            partial = [c for o in options if seen & set(o) for c in o if c not in seen]
            missing = f"; missing {', '.join(partial)}" if partial else ""
            raise MotionError(f"{where}: header {names}: no {what} columns ({want}){missing}")
        picked.extend(full[0])
    unknown = [c for c in names if c not in picked]
    if unknown:
        raise MotionError(f"{where}, column {unknown[0]!r}: unknown column (the columns are "
                          f"{', '.join(picked)})")
    return picked


def _number(field: str, key: str) -> float:
    """One field as a finite number (the package's checker, :func:`as_number`)."""
    text = field.strip()
    try:
        value = float(text)
    except ValueError:
        raise MotionError(f"{key}: expected a number, got {text!r}") from None
    return as_number(value, key, max_abs=MAX_MAGNITUDE, error=MotionError)
