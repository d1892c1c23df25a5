import os
import signal
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, settings
from hypothesis import strategies as st

from stewart_dnn import Geometry, Pose
from stewart_dnn.pose import so3_exp

# A test fails for a reason, never for the wall time: hypothesis' per-example deadline and
# its "too slow" health check are timings, which a busy machine stretches.
settings.register_profile("stewart-dnn", deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("stewart-dnn")

# A suite started in the background by a non-interactive shell (`.ci/run &`) inherits SIGINT
# ignored, and so would every command the tests start and then interrupt with SIGINT (a
# Ctrl-C): they are to hear it, as from a terminal.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def _log_compiles(path: str) -> None:
    """``STEWART_DNN_LOG_COMPILES=PATH``: a JSON line per numba compile in this process (a
    cache miss: the kernel, its argument types, the test running, the nesting depth and the
    CPU seconds), to find the kernels a test compiles that ``stewart-dnn compile`` did not."""
    import json
    import time

    from numba.core import event

    stack: list[float] = []

    class Log(event.Listener):
        def on_start(self, ev) -> None:
            stack.append(time.process_time())

        def on_end(self, ev) -> None:
            fn = ev.data["dispatcher"].py_func
            row = {"test": os.environ.get("PYTEST_CURRENT_TEST", ""),
                   "kernel": f"{fn.__module__}.{fn.__qualname__}",
                   "args": [str(a) for a in ev.data["args"]], "depth": len(stack) - 1,
                   "cpu_s": round(time.process_time() - stack.pop(), 3)}
            with open(path, "a") as f:
                f.write(json.dumps(row) + "\n")

    event.register("numba:compile", Log())


if os.environ.get("STEWART_DNN_LOG_COMPILES"):
    _log_compiles(os.environ["STEWART_DNN_LOG_COMPILES"])


@pytest.fixture
def paper() -> Geometry:
    return Geometry.paper()


def random_pose_near(geometry: Geometry, rng: np.random.Generator, dp: float = 0.1,
                     dang_deg: float = 15.0) -> Pose:
    """A pose within ±dp (m) per axis and a rotation of at most dang_deg from home."""
    home = geometry.home()
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    ang = np.deg2rad(dang_deg) * rng.uniform(0, 1)
    return Pose(home.position + rng.uniform(-dp, dp, 3), so3_exp(ang * axis))


@st.composite
def symmetric_geometries(draw):
    """Hexapods of the paper's size class (base radius 0.5-1 m), so that ±0.1 m / ±15° stays
    inside one assembly mode's basin from home. On a 0.3 m base with a 0.08 m platform at
    0.23 m, such an offset reaches a pose whose lengths Newton from home resolves into the
    other assembly mode (35° away): both are correct FK solutions. Spreads stay below 45°:
    as both approach 60° the points form two regular hexagons, a family that is near-singular
    across the workspace (Jacobian condition 1e3 at ±0.1 m), where assembly modes crowd."""
    rb = draw(st.floats(0.5, 1.0))
    rp = draw(st.floats(0.4, 0.9)) * rb
    beta = draw(st.floats(5.0, 45.0))
    gamma = draw(st.floats(5.0, 45.0))
    h = draw(st.floats(0.8, 1.4)) * rb
    try:
        return Geometry.symmetric(rb, rp, beta, gamma, home_height=h)
    except ValueError as exc:  # a singular layout is rejected by Geometry; draw another
        assume(False)
        raise AssertionError from exc


HEAVY = ("numpy", "scipy", "numba", "matplotlib")


def imported_by(*argv: str, packages: tuple[str, ...] = HEAVY) -> tuple[int, list[str]]:
    """``stewart-dnn ARGV`` in a fresh interpreter (the entry point as ``python -m
    stewart_dnn`` runs it): its exit code, and which of ``packages`` it imported (sorted)."""
    code = ("import contextlib, io, runpy, sys\n"
            f"sys.argv = ['stewart-dnn', *{list(argv)!r}]\n"
            "try:\n"
            "    with contextlib.redirect_stdout(io.StringIO()):\n"
            "        runpy.run_module('stewart_dnn', run_name='__main__')\n"
            "except SystemExit as exc:\n"
            "    rc = exc.code\n"
            f"print(rc, *sorted({{m.split('.')[0] for m in sys.modules}} & {set(packages)!r}))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120).stdout.split()
    return int(out[0]), out[1:]
