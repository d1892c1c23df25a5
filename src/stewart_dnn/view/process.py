"""The control loop of ``live`` in a process of its own.

In the page's process, the loop (a thread, :meth:`LiveLoop.start`) shares the interpreter
with the web server's and the page's threads: whichever holds the GIL when the loop wakes
makes the tick late. :class:`LiveProcess` runs the same :class:`~.live.LiveLoop` in a
child process (``multiprocessing``'s *spawn*: a fresh interpreter, no threads but the
loop's) and talks to it through two hand-overs, neither of which the loop ever waits on:

* page → loop: the checked commands of :class:`~.live.LiveCommands` go down a pipe; the
  loop polls it between two ticks (``Connection.poll()``: one system call, never blocking)
  and applies what is there;
* loop → page: the loop writes each snapshot (:data:`PUBLISH_HZ`, 60 a second) into memory
  shared with the page's process, under a lock it only *tries* to take: when the page is
  reading at that instant, that snapshot is skipped and the next one written. The tick
  counter and the ring of tick periods are written every tick, without the lock (one
  aligned 8-byte store each; the page reads them as statistics).

The loop's process also asks the kernel for a scheduling priority above the browser's
(:func:`raise_priority`): ``SCHED_FIFO`` where it may (root, ``CAP_SYS_NICE`` or an
``rtprio`` limit), else a nice value of −10 where it may, else none; the page says which it
got. If the page's process dies, the pipe's end closes and the loop stops (no orphan loop).
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import StewartDnnError
from .live import (
    PERIODS,
    STATUSES,
    LiveCommands,
    LiveLoop,
    LiveSetup,
    Snapshot,
    period_stats,
    periods_since,
)

__all__ = ["LiveProcess", "raise_priority", "usable_cpus", "PRIORITIES", "RT_PRIORITY",
           "NICE_HIGH"]

PRIORITIES = ("auto", "realtime", "high", "normal")
RT_PRIORITY = 50  # SCHED_FIFO priority of the loop (1..99; the kernel's own threads: 50, 99)
NICE_HIGH = -10  # nice value where SCHED_FIFO is not allowed (0 normal, −20 highest)
_TEXT = 2000  # bytes of each text field (the loop's error, its last fault)

# The snapshot's fields, in order, and how many float64 each takes in the shared block.
_SNAPSHOT = (("tick", 1), ("t", 1), ("position", 3), ("rotation", 9), ("tau", 6),
             ("target", 3), ("status", 1), ("worst", 1), ("eta", 1), ("gain", 1),
             ("orientation_gain", 1), ("locked", 6), ("lag_s", 1), ("box", 6))
_TICKS = 0  # ticks run so far (written every tick)
_SNAP0 = 1  # where the snapshot starts
_AT: dict[str, slice] = {}
_n = _SNAP0
for _name, _size in _SNAPSHOT:
    _AT[_name] = slice(_n, _n + _size)
    _n += _size
_RING0 = _n  # where the ring of tick periods starts
_FLOATS = _RING0 + PERIODS
del _n, _name, _size


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity: a container or ``taskset`` may allow
    fewer than the machine has)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def raise_priority(asked: str = "auto") -> str:
    """Raise this process's scheduling priority as ``asked`` (:data:`PRIORITIES`) and say
    what it got: ``"realtime (SCHED_FIFO 50)"``, ``"high (nice -10)"`` or ``"normal"``.

    ``auto`` takes the highest allowed, but never ``SCHED_FIFO`` on a single CPU (a loop
    that cannot keep its rate would then starve everything else). ``realtime`` or ``high``
    that the system does not allow is a :class:`StewartDnnError` naming what it needs."""
    if asked not in PRIORITIES:
        raise ValueError(f"priority: expected one of {', '.join(PRIORITIES)}, got {asked!r}")
    if asked == "realtime" or (asked == "auto" and usable_cpus() >= 2):
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(RT_PRIORITY))
            return f"realtime (SCHED_FIFO {RT_PRIORITY})"
        except (AttributeError, PermissionError, OSError) as exc:
            if asked == "realtime":
                raise StewartDnnError(
                    f"priority realtime: SCHED_FIFO refused ({exc}); it needs root, "
                    "CAP_SYS_NICE or an rtprio limit (/etc/security/limits.conf)") from None
    if asked in ("auto", "high"):
        try:
            os.setpriority(os.PRIO_PROCESS, 0, NICE_HIGH)
            return f"high (nice {NICE_HIGH})"
        except (AttributeError, PermissionError, OSError) as exc:
            if asked == "high":
                raise StewartDnnError(
                    f"priority high: nice {NICE_HIGH} refused ({exc}); it needs root, "
                    "CAP_SYS_NICE or a nice limit (/etc/security/limits.conf)") from None
    return "normal"


class _Shared:
    """The block of memory the two processes share: float64 ``floats`` (tick counter,
    snapshot, ring of periods) and bytes ``text`` (the error, the fault), and the lock of
    the snapshot and the text."""

    def __init__(self, floats: Any, text: Any, lock: Any) -> None:
        self.raw = (floats, text, lock)
        self.floats = np.frombuffer(floats, dtype=np.float64)
        self.snapshot = self.floats[_SNAP0:_RING0]
        self.ring = self.floats[_RING0:]
        self.text = np.frombuffer(text, dtype=np.uint8)
        self.lock = lock

    def write(self, s: Snapshot) -> None:
        f = self.floats
        for name, _ in _SNAPSHOT:
            value: Any = getattr(s, name)
            if name in ("status", "worst"):
                value = STATUSES.index(value)
            elif name == "locked":
                value = [leg in value for leg in range(6)]
            f[_AT[name]] = np.ravel(value)

    def read(self) -> Snapshot:
        f = self.floats
        got: dict[str, Any] = {name: f[_AT[name]].copy() for name, _ in _SNAPSHOT}
        got["tick"] = int(got["tick"][0])
        for name in ("t", "eta", "gain", "orientation_gain", "lag_s"):
            got[name] = float(got[name][0])
        for name in ("status", "worst"):
            got[name] = STATUSES[int(got[name][0])]
        got["rotation"] = got["rotation"].reshape(3, 3)
        got["locked"] = tuple(int(i) for i in np.flatnonzero(got["locked"]))
        return Snapshot(**got)

    def write_text(self, field: int, text: str | None) -> None:
        raw = (text or "").encode("utf-8", "replace")[:_TEXT - 1]
        lo = field * _TEXT
        self.text[lo:lo + _TEXT] = 0
        self.text[lo:lo + len(raw)] = np.frombuffer(raw, dtype=np.uint8)

    def read_text(self, field: int) -> str | None:
        raw = self.text[field * _TEXT:(field + 1) * _TEXT].tobytes().split(b"\0", 1)[0]
        return raw.decode("utf-8", "replace") or None


_ERROR, _FAULT = 0, 1


class _LoopInProcess(LiveLoop):
    """The loop as its own process runs it: commands from the pipe, snapshots to the shared
    block."""

    def __init__(self, setup: LiveSetup, conn: Any, shared: _Shared) -> None:
        super().__init__(setup)
        self._conn = conn
        self._shared = shared
        self.periods_ring = shared.ring
        self._fault_written: str | None = None

    def _tick(self, k: int, lag: float) -> None:
        conn = self._conn
        try:
            while conn.poll():
                command = conn.recv()
                if command[0] == "stop":
                    self._stop.set()
                else:
                    self.apply(command)
        except (EOFError, OSError):  # the page's process is gone: so is the loop
            self._stop.set()
        super()._tick(k, lag)
        self._shared.floats[_TICKS] = self.ticks

    def publish(self, snapshot: Snapshot) -> None:
        sh = self._shared
        if not sh.lock.acquire(False):  # the page is reading: skip this one, never wait
            return
        try:
            sh.write(snapshot)
            if self.fault != self._fault_written:
                sh.write_text(_FAULT, self.fault)
                self._fault_written = self.fault
        finally:
            sh.lock.release()
        self.latest = snapshot


def _describe(exc: BaseException) -> str:
    return str(exc) if isinstance(exc, (StewartDnnError, ValueError)) else \
        f"{type(exc).__name__}: {exc}"


def _main(source: str, plant: str, priority: str, conn: Any, ready: Any, floats: Any,
          text: Any, lock: Any) -> None:
    """The loop's process: build the loop, raise the priority, say ready, run."""
    # Ctrl-C reaches every process of the terminal's group: the page's process stops this
    # one through the pipe (stop()), in order, so the loop does not stop on its own.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    shared = _Shared(floats, text, lock)
    try:
        loop = _LoopInProcess(LiveSetup.of(source, plant), conn, shared)
        got = raise_priority(priority)
        loop.publish(loop.latest)
    except BaseException as exc:  # said to the page's process, which raises it
        ready.send(("error", _describe(exc)))
        return
    # What the set-up allocated (numba, scipy, the scenario) is never collected again: the
    # collector's full passes would otherwise walk it, one pause at a time, in the loop.
    gc.freeze()
    ready.send(("ready", got))
    loop.run()
    if loop.error is not None:
        with lock:
            shared.write_text(_ERROR, f"the control loop stopped: {_describe(loop.error)}")


class LiveProcess(LiveCommands):
    """A :class:`~.live.LiveLoop` of ``scenario`` run in a process of its own, at the
    scheduling ``priority`` it may have (:func:`raise_priority`), from :meth:`start` to
    :meth:`stop`: what ``stewart-dnn live`` runs. It answers what the page asks of a loop
    (:attr:`latest`, :attr:`ticks`, :meth:`periods`, :attr:`error`, :attr:`fault`) and takes
    its commands (:class:`~.live.LiveCommands`). The scenario is read and checked here, in
    the caller's process, before any process starts."""

    def __init__(self, scenario: str | Path, plant: str = "kinematic",
                 priority: str = "auto") -> None:
        if priority not in PRIORITIES:
            raise ValueError(f"priority: expected one of {', '.join(PRIORITIES)}, "
                             f"got {priority!r}")
        self.setup = setup = LiveSetup.of(scenario, plant)
        self.scenario = setup.scenario
        self.geometry = setup.scenario.geometry
        self.dt = 1.0 / float(setup.scenario.rate)
        self.pose0 = setup.pose0
        self.steered = list(setup.steered)
        self.offset = setup.offset
        self.target0 = setup.target0.copy()
        self.asked = priority
        self.priority: str | None = None  # what the loop's process got, once started
        ctx = multiprocessing.get_context("spawn")
        self._shared = _Shared(ctx.RawArray("d", _FLOATS), ctx.RawArray("B", 2 * _TEXT),
                               ctx.Lock())
        self._commands_in, self._commands = ctx.Pipe(duplex=False)
        self._ready, self._ready_out = ctx.Pipe(duplex=False)
        self._process = ctx.Process(
            target=_main, name="stewart-dnn-live-loop", daemon=True,
            args=(str(scenario), plant, priority, self._commands_in, self._ready_out,
                  *self._shared.raw))
        self._stopped = False

    def start(self) -> LiveProcess:
        """Start the loop's process and wait until it runs (a cold numba cache: until its
        kernels are compiled); a loop that cannot start is a :class:`StewartDnnError`
        saying why."""
        self._process.start()
        self._commands_in.close()  # the child's ends: closed here, so that either side's
        self._ready_out.close()  # death is an end of file to the other
        try:
            self.priority = self._wait_ready()
        except BaseException:
            self.stop()
            raise
        return self

    def _wait_ready(self) -> str:
        while not self._ready.poll(0.1):
            if not self._process.is_alive() and not self._ready.poll(0):
                raise StewartDnnError("live: the control loop's process exited with code "
                                      f"{self._process.exitcode} before it started")
        try:
            kind, what = self._ready.recv()
        except EOFError:
            kind, what = "error", (
                "the control loop's process ended before it started (its error is above; a "
                "script that starts it needs an `if __name__ == \"__main__\":` guard, as any "
                "program that starts processes with multiprocessing's spawn)")
        if kind == "error":
            self._process.join(timeout=10.0)
            raise StewartDnnError(f"live: {what}")
        return str(what)

    def _command(self, *command: Any) -> None:
        if self._stopped or not self._process.is_alive():
            return  # the loop has gone; the page says why (error)
        try:
            self._commands.send(command)
        except (BrokenPipeError, OSError):
            pass

    def _read(self, what: Any) -> Any:
        """``what(shared)`` under the lock (the page waits at most 0.5 s for it, which the
        loop holds for a few µs; a loop that died holding it is read as it is)."""
        sh = self._shared
        locked = sh.lock.acquire(timeout=0.5)
        try:
            return what(sh)
        finally:
            if locked:
                sh.lock.release()

    @property
    def latest(self) -> Snapshot:
        """The loop's latest snapshot."""
        return self._read(_Shared.read)

    @property
    def eta(self) -> float:
        return self.latest.eta

    @property
    def ticks(self) -> int:
        return int(self._shared.floats[_TICKS])

    @property
    def error(self) -> StewartDnnError | None:
        """What stopped the loop (``None`` while it runs, or once stopped by :meth:`stop`)."""
        text = self._read(lambda sh: sh.read_text(_ERROR))
        if text is not None:
            return StewartDnnError(text)
        if not self._stopped and self._process.exitcode is not None:
            return StewartDnnError("the control loop's process exited with code "
                                   f"{self._process.exitcode}")
        return None

    @property
    def fault(self) -> str | None:
        """What the plant or a command refused last (until a reset)."""
        return self._read(lambda sh: sh.read_text(_FAULT))

    def periods(self, since: int = 0) -> np.ndarray:
        """The tick periods (s) from tick ``since`` on, at most the last 65536."""
        return periods_since(self._shared.ring, self.ticks, since)

    def period_stats(self, since: int = 0) -> dict[str, float]:
        """Median, p99 and max (s) of :meth:`periods` ``(since)``."""
        return period_stats(self.periods(since))

    def stop(self) -> None:
        """Stop the loop and its process (asked, then after 5 s terminated)."""
        if self._stopped:
            return
        self._stopped = True
        if self._process.is_alive():
            try:
                self._commands.send(("stop",))
            except (BrokenPipeError, OSError):
                pass
            deadline = time.monotonic() + 5.0
            while self._process.is_alive() and time.monotonic() < deadline:
                self._process.join(timeout=0.1)
            if self._process.is_alive():
                self._process.terminate()
                self._process.join(timeout=5.0)
        self._commands.close()
        self._ready.close()
