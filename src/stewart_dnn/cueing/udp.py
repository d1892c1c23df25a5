"""A live vehicle-motion stream over UDP: one datagram format, its parser, a receiver.

**The datagram** (68 bytes, little-endian, one sample; ``struct`` format ``<4sHHId3d3d``):

=======  ======  =========  ==========================================================
offset   bytes   type       field
=======  ======  =========  ==========================================================
0        4       char[4]    magic ``b"SDNC"``
4        2       uint16     version, 1
6        2       uint16     flags: bit 0 set — ``fx, fy, fz`` (specific force, gravity
                            included), clear — ``ax, ay, az`` (gravity excluded); bit 1
                            set — ``p_deg, q_deg, r_deg`` (°/s), clear — ``p, q, r``
                            (rad/s); other bits 0
8        4       uint32     sequence number (wraps at 2³²)
12       8       float64    ``t`` (s), strictly increasing
20       24      float64×3  the linear fields (m/s²), body frame at the head
44       24      float64×3  the angular fields, body frame at the head
=======  ======  =========  ==========================================================

The fields and frames are those of the CSV log (:mod:`stewart_dnn.cueing.motion`): x
forward, y left, z up. :func:`encode_datagram` writes one, :func:`parse_datagram` reads one
(a :data:`~stewart_dnn.cueing.MotionError` naming the source, the byte offset and the field
for a wrong size, magic, version, flag or a number that is not finite).
:class:`MotionReceiver` listens on a socket and hands out samples in order.
"""

from __future__ import annotations

import socket
import struct
import time
from dataclasses import dataclass

import numpy as np

from .._validate import MAX_MAGNITUDE, as_number
from .motion import GRAVITY, MotionError

__all__ = ["DATAGRAM", "MAGIC", "VERSION", "SPECIFIC_FORCE", "DEGREES", "MotionSample",
           "encode_datagram", "parse_datagram", "MotionReceiver"]

#: The datagram's ``struct`` layout.
DATAGRAM = struct.Struct("<4sHHId3d3d")
MAGIC = b"SDNC"
VERSION = 1
#: Flag bits: the linear fields are the specific force; the angular ones are in °/s.
SPECIFIC_FORCE, DEGREES = 1, 2

_FIELDS = (("t", 12), ("linear x", 20), ("linear y", 28), ("linear z", 36),
           ("angular x", 44), ("angular y", 52), ("angular z", 60))


@dataclass(frozen=True)
class MotionSample:
    """One sample: time ``t`` (s), specific force ``f`` (3,) (m/s², gravity included) and
    angular velocity ``omega`` (3,) (rad/s), body frame at the head; ``seq`` its number."""

    t: float
    f: np.ndarray
    omega: np.ndarray
    seq: int = 0


def encode_datagram(sample: MotionSample, *, specific_force: bool = True,
                    degrees: bool = False) -> bytes:
    """The datagram of ``sample`` (module docstring), its linear fields as the specific
    force (or, ``specific_force=False``, the acceleration ``f − (0, 0, g)``) and its rates
    in rad/s (or °/s)."""
    lin = np.asarray(sample.f, dtype=np.float64)
    if not specific_force:
        lin = lin - np.array([0.0, 0.0, GRAVITY])
    ang = np.asarray(sample.omega, dtype=np.float64)
    if degrees:
        ang = np.degrees(ang)
    flags = (SPECIFIC_FORCE if specific_force else 0) | (DEGREES if degrees else 0)
    return DATAGRAM.pack(MAGIC, VERSION, flags, int(sample.seq) & 0xFFFFFFFF, float(sample.t),
                         *map(float, lin), *map(float, ang))


def parse_datagram(data: bytes, source: str = "datagram") -> MotionSample:
    """One sample from a datagram (module docstring); ``source`` names it in messages."""
    if len(data) != DATAGRAM.size:
        raise MotionError(f"{source}: {len(data)} bytes, a datagram has {DATAGRAM.size}")
    magic, version, flags, seq, *values = DATAGRAM.unpack(data)
    if magic != MAGIC:
        raise MotionError(f"{source}, byte 0, field 'magic': {magic!r}, expected {MAGIC!r}")
    if version != VERSION:
        raise MotionError(f"{source}, byte 4, field 'version': {version}, expected {VERSION}")
    if flags & ~(SPECIFIC_FORCE | DEGREES):
        raise MotionError(f"{source}, byte 6, field 'flags': unknown bits in {flags:#06x} "
                          f"(known: {SPECIFIC_FORCE | DEGREES:#06x})")
    for (name, offset), v in zip(_FIELDS, values, strict=True):
        as_number(v, f"{source}, byte {offset}, field {name!r}", max_abs=MAX_MAGNITUDE,
                  error=MotionError)
    f = np.array(values[1:4])
    if not flags & SPECIFIC_FORCE:
        f[2] += GRAVITY
    w = np.array(values[4:7])
    if flags & DEGREES:
        w = np.radians(w)
    return MotionSample(float(values[0]), f, w, int(seq))


class MotionReceiver:
    """A UDP socket bound to ``(host, port)`` (``port=0``: any free port, see
    :attr:`address`) receiving datagrams of this format. :meth:`receive` waits at most
    ``timeout`` s for the next sample that is newer than the last one handed out (a later
    sequence number, modulo 2³², and a later ``t``); older ones (reordered, duplicated) and
    malformed ones are dropped and counted (:attr:`dropped`, :attr:`rejected` with
    :attr:`last_error`), or with ``strict=True`` a malformed one raises. Use it as a context
    manager, or call :meth:`close`. :meth:`poll` reads without waiting."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0, timeout: float = 1.0,
                 strict: bool = False) -> None:
        self.timeout = as_number(timeout, "timeout", "pos")
        self.strict = bool(strict)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, int(port)))
        except OSError as exc:
            self._sock.close()
            raise MotionError(f"udp://{host}:{port}: cannot listen ({exc.strerror})") from None
        self._last: MotionSample | None = None
        self.dropped = 0
        self.rejected = 0
        self.last_error = ""

    @property
    def address(self) -> tuple[str, int]:
        """The bound ``(host, port)``."""
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    def receive(self, timeout: float | None = None) -> MotionSample:
        """The next new sample; ``TimeoutError`` if none arrives within ``timeout`` s
        (default: the receiver's)."""
        wait = self.timeout if timeout is None else as_number(timeout, "timeout", "pos")
        deadline = _now() + wait
        while True:
            left = deadline - _now()
            if left <= 0:
                raise TimeoutError(f"udp://{self.address[0]}:{self.address[1]}: no new sample "
                                   f"within {wait:g} s")
            self._sock.settimeout(left)
            try:
                data, peer = self._sock.recvfrom(DATAGRAM.size + 1)
            except TimeoutError:
                continue
            sample = self._accept(data, f"datagram from {peer[0]}:{peer[1]}")
            if sample is not None:
                return sample

    def poll(self) -> MotionSample | None:
        """The newest new sample already arrived, without waiting (``None`` if none): what
        a control loop reads once a tick, holding the last sample between datagrams."""
        newest = None
        self._sock.setblocking(False)
        try:
            while True:
                try:
                    data, peer = self._sock.recvfrom(DATAGRAM.size + 1)
                except (BlockingIOError, InterruptedError):
                    return newest
                sample = self._accept(data, f"datagram from {peer[0]}:{peer[1]}")
                if sample is not None:
                    newest = sample
        finally:
            self._sock.setblocking(True)

    def _accept(self, data: bytes, source: str) -> MotionSample | None:
        """The sample of ``data`` if it is well formed and new (then the last one)."""
        try:
            sample = parse_datagram(data, source)
        except MotionError as exc:
            if self.strict:
                raise
            self.rejected += 1
            self.last_error = str(exc)
            return None
        if self._last is not None and not _newer(sample, self._last):
            self.dropped += 1
            return None
        self._last = sample
        return sample

    def close(self) -> None:
        self._sock.close()

    def __enter__(self) -> MotionReceiver:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _newer(sample: MotionSample, last: MotionSample) -> bool:
    """A later sequence number (serial-number arithmetic, modulo 2³²) and a later time."""
    ahead = (sample.seq - last.seq) & 0xFFFFFFFF
    return 0 < ahead < 1 << 31 and sample.t > last.t


def _now() -> float:
    return time.monotonic()
