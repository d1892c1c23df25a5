"""A first answer on a machine whose kernels are not compiled yet.

Compiling the kernels a ``simulate`` needs costs about a minute of CPU once per machine;
executing them as Python (numba's ``NUMBA_DISABLE_JIT``) costs a few milliseconds a tick and
performs the same floating-point operations in the same order, so the answer is the same bit
for bit (``tests/test_first_run.py`` compares the series of every shipped scenario but
``cue_car``). On a cold cache ``simulate`` runs itself again in a child process with the
kernels as Python; the child, once it has read the scenario, answers a run of at most
:data:`INTERPRETED_MAX_TICKS` ticks itself while ``stewart-dnn compile`` builds the kernels
in the background (at the lowest priority) for the runs after it, and hands a longer run
back to its parent, which compiles first, as before.

The commands whose work is a few kernel calls at one pose (:data:`ONE_POSE_COMMANDS`:
``ik``, ``fk``, ``analyze``, ``geometry``) run their kernels as Python in their own process
whatever the cache holds: loading compiled code first starts numba's code generator, which
imports its whole runtime (and scipy's BLAS bindings), a larger cost than the kernels' few
calls interpreted (``scripts/startup.py`` prints both ways' CPU).

``STEWART_DNN_KERNELS`` chooses: ``auto`` (the default: as above), ``compiled`` (always
compile first; one-pose commands load the compiled kernels), ``interpreted`` (always run the
kernels as Python, whatever the length; no background compile).
"""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
from collections.abc import Sequence

__all__ = ["KERNELS_ENV", "KERNELS_MODES", "INTERPRETED_MAX_TICKS", "ONE_POSE_COMMANDS",
           "kernels_mode", "interpret_one_pose", "try_interpreted", "child_goes_ahead"]

KERNELS_ENV = "STEWART_DNN_KERNELS"
KERNELS_MODES = ("auto", "compiled", "interpreted")
# The longest run the Python kernels answer on a cold cache: a tick costs them a few
# milliseconds where compiling the tick chain costs about a minute, so beyond a few
# thousand ticks compiling first is the quicker answer.
INTERPRETED_MAX_TICKS = 6000
# the child's exit code that hands a long run back to its parent (BSD's EX_TEMPFAIL)
_COMPILE_FIRST = 75
_CHILD_ENV = "STEWART_DNN_FIRST_RUN"  # set in the child: "auto" or "interpreted"
#: the commands whose kernels run as Python unless ``STEWART_DNN_KERNELS=compiled``
ONE_POSE_COMMANDS = ("ik", "fk", "analyze", "geometry")


def kernels_mode() -> str:
    """The ``STEWART_DNN_KERNELS`` setting (``auto`` when unset); a ValueError names the
    valid ones."""
    mode = os.environ.get(KERNELS_ENV, "auto").strip().lower() or "auto"
    if mode not in KERNELS_MODES:
        raise ValueError(f"{KERNELS_ENV}={os.environ[KERNELS_ENV]!r}: expected one of "
                         f"{', '.join(KERNELS_MODES)}")
    return mode


def interpret_one_pose(command: str) -> bool:
    """For a command of :data:`ONE_POSE_COMMANDS` in a process that has not imported numba
    yet, unless ``STEWART_DNN_KERNELS=compiled``: numba's JIT off for the rest of the process
    (``NUMBA_DISABLE_JIT``, which numba reads when it is imported). Whether it did.

    Only for a process that ends with the command (the CLI's own, :func:`stewart_dnn.cli.main`
    called without arguments): numba reads the setting once, and a library process would
    keep interpreting every kernel after it."""
    if command not in ONE_POSE_COMMANDS or "numba" in sys.modules:
        return False
    if kernels_mode() == "compiled":
        return False
    os.environ["NUMBA_DISABLE_JIT"] = "1"
    return True


def try_interpreted(command_line: str, stages: Sequence[str]) -> int | None:
    """In the parent, before anything is computed: when asked (``interpreted``), or in
    ``auto`` mode when a stage of ``stages`` is not compiled for this machine, run
    ``command_line`` (as :func:`stewart_dnn.cli.main` records it) again in a child process
    with the kernels executed as Python, and return its exit code; ``None`` when this
    process should run the command itself (warm, ``compiled``, or a long run the child
    handed back). Ctrl-C reaches the child (same process group), which keeps its run so far
    as every run does."""
    from numba.core import config

    mode = kernels_mode()
    if config.DISABLE_JIT or mode == "compiled":  # type: ignore[attr-defined]
        return None
    if mode == "auto":
        from ..warmup import cold_stages

        if not cold_stages(stages):
            return None
    argv = shlex.split(command_line)[1:]
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", _CHILD_ENV: mode}
    child = subprocess.Popen([sys.executable, "-m", "stewart_dnn", *argv], env=env)
    code = _wait(child)
    return None if code == _COMPILE_FIRST else code


def _wait(child: subprocess.Popen) -> int:
    """The child's exit code. A Ctrl-C at the terminal reaches the child too (one process
    group): wait for it to keep its run and exit. A signal sent to this process alone (a
    SIGTERM, a SIGINT by pid) is passed on when the child has not ended a second later."""
    while True:
        try:
            return child.wait()
        except KeyboardInterrupt:
            try:
                return child.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                child.send_signal(signal.SIGINT)
            except KeyboardInterrupt:
                continue


def child_goes_ahead(ticks: float, stages: Sequence[str]) -> int | None:
    """In the child of :func:`try_interpreted`, once the scenario is read: ``None`` to go
    ahead with the Python kernels (after starting the background compile of ``stages`` in
    ``auto`` mode and saying so on stderr), or the exit code that hands a run of more than
    :data:`INTERPRETED_MAX_TICKS` ticks back to the parent. Outside such a child: ``None``,
    nothing done."""
    mode = os.environ.get(_CHILD_ENV)
    if mode not in ("auto", "interpreted"):
        return None
    if mode == "auto" and ticks > INTERPRETED_MAX_TICKS:
        return _COMPILE_FIRST
    if mode == "interpreted":
        print(f"stewart-dnn: {KERNELS_ENV}=interpreted: this run executes the kernels as "
              "Python (the same operations, the same answer; a few ms a tick)",
              file=sys.stderr, flush=True)
        return None
    print("stewart-dnn: the kernels are not compiled for this machine yet: this run "
          "executes them as Python (the same operations, the same answer; a few ms a tick) "
          "while they compile in the background for the next runs (`stewart-dnn compile` "
          "shows that progress)", file=sys.stderr, flush=True)
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_DISABLE_JIT", _CHILD_ENV)}
    argv = [sys.executable, "-m", "stewart_dnn", "compile"]
    for stage in stages:
        argv += ["--stage", stage]
    subprocess.Popen(argv, env={**env, KERNELS_ENV: "compiled"}, stdin=subprocess.DEVNULL,
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                     preexec_fn=_lowest_priority if os.name == "posix" else None)
    return None


def _lowest_priority() -> None:
    os.nice(19)
