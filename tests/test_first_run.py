"""The first answer on a cold cache (`stewart_dnn.cli.first_run`): the kernels executed as
Python give the compiled kernels' answer bit for bit; who decides what, and when."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from stewart_dnn.cli import first_run, main
from stewart_dnn.run import simulate
from stewart_dnn.scenarios import SHIPPED_SCENARIOS

# Every shipped scenario, a few ticks each, with numba's JIT disabled: the kernels run as
# their Python source over numpy arrays.
_INTERPRETED = """
import json, sys
import numpy as np
from numba.core import config
assert config.DISABLE_JIT
from stewart_dnn.run import simulate
out = {}
for name in json.loads(sys.argv[1]):
    res = simulate(name, mode="sampled", duration=0.03)
    for k, v in res.series.items():
        out[name + "/" + k] = np.asarray(v)
np.savez(sys.argv[2], **out)
"""


def test_the_kernels_run_as_python_give_the_compiled_answer_bit_for_bit(tmp_path):
    names = [n for n in SHIPPED_SCENARIOS if not n.startswith("cue_")] or SHIPPED_SCENARIOS
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "MPLBACKEND": "Agg"}
    f = tmp_path / "interpreted.npz"
    done = subprocess.run([sys.executable, "-c", _INTERPRETED, json.dumps(list(names)), str(f)],
                          capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr
    interpreted = np.load(f)
    compared = 0
    for name in names:
        res = simulate(name, mode="sampled", duration=0.03)
        for k, v in res.series.items():
            a, b = np.asarray(v), interpreted[name + "/" + k]
            assert a.shape == b.shape, (name, k)
            # bitwise: the same IEEE operations in the same order (no fastmath anywhere)
            assert np.array_equal(a, b, equal_nan=True), (name, k, np.nanmax(np.abs(a - b)))
            compared += 1
    assert compared >= 10 * len(names)


def test_a_bad_setting_is_refused_naming_the_valid_ones(monkeypatch, capsys):
    monkeypatch.setenv(first_run.KERNELS_ENV, "fast")
    assert main(["simulate", "circle", "--duration", "0.01"]) == 2
    err = capsys.readouterr().err
    assert "STEWART_DNN_KERNELS='fast'" in err and "auto, compiled, interpreted" in err


def test_a_warm_cache_runs_in_this_process(monkeypatch):
    from stewart_dnn.cli.compile import STAGES_OF
    from stewart_dnn.warmup import warm

    warm(STAGES_OF["simulate"])  # loads them: the CI compiles every stage first
    monkeypatch.setattr(subprocess, "Popen", _no_child)
    monkeypatch.delenv(first_run.KERNELS_ENV, raising=False)

    assert first_run.try_interpreted("stewart-dnn simulate circle", STAGES_OF["simulate"]) \
        is None
    monkeypatch.setenv(first_run.KERNELS_ENV, "compiled")
    assert first_run.try_interpreted("stewart-dnn simulate circle", ("sampled run",)) is None


def test_the_child_hands_a_long_run_back_and_compiles_behind_a_short_one(monkeypatch,
                                                                         capsys):
    started: list[list[str]] = []

    class _Recorded:
        def __init__(self, argv, **kw):
            started.append(list(argv))
            assert kw["stdout"] is subprocess.DEVNULL and kw["preexec_fn"] is not None

    monkeypatch.setattr(subprocess, "Popen", _Recorded)
    monkeypatch.setenv("STEWART_DNN_FIRST_RUN", "auto")
    stages = ("controller tick (network)", "sampled run")
    assert first_run.child_goes_ahead(first_run.INTERPRETED_MAX_TICKS + 1, stages) == 75
    assert started == []  # handed back: the parent compiles, nothing in the background
    assert first_run.child_goes_ahead(2001, stages) is None
    assert started == [[sys.executable, "-m", "stewart_dnn", "compile", "--stage", stages[0],
                        "--stage", stages[1]]]
    assert "executes them as Python" in capsys.readouterr().err
    # asked for: any length, no compile
    monkeypatch.setenv("STEWART_DNN_FIRST_RUN", "interpreted")
    assert first_run.child_goes_ahead(10**7, stages) is None and len(started) == 1
    # not such a child: nothing
    monkeypatch.delenv("STEWART_DNN_FIRST_RUN")
    assert first_run.child_goes_ahead(1, stages) is None and len(started) == 1


@pytest.mark.parametrize("code", [0, 2, 75])
def test_the_parent_returns_the_childs_code_or_runs_a_handed_back_run(monkeypatch, code):
    class _Child:
        def __init__(self, argv, env, **kw):
            assert env["NUMBA_DISABLE_JIT"] == "1" and argv[-2:] == ["--duration", "1"]

        def wait(self):
            return code

    monkeypatch.setattr(subprocess, "Popen", _Child)
    monkeypatch.setenv(first_run.KERNELS_ENV, "interpreted")
    got = first_run.try_interpreted("stewart-dnn simulate circle --duration 1", ())
    assert got == (None if code == 75 else code)


def test_a_signal_to_the_parent_alone_reaches_the_child(monkeypatch):
    sent = []

    class _Child:
        calls = 0

        def wait(self, timeout=None):
            _Child.calls += 1
            if _Child.calls == 1:
                raise KeyboardInterrupt  # a SIGTERM (or SIGINT by pid) to the parent
            if timeout is not None and not sent:
                raise subprocess.TimeoutExpired("stewart-dnn", timeout)
            return 130

        def send_signal(self, sig):
            sent.append(sig)

    import signal

    assert first_run._wait(_Child()) == 130
    assert sent == [signal.SIGINT]


def _no_child(*a, **kw):
    raise AssertionError("a child process was started on a warm cache")


# A one-pose command in its own process: its kernels run as Python (numba's JIT off, so
# numba's code generator never starts), and its answer is the compiled kernels' answer.
_ONE_POSE = """
import contextlib, io, json, runpy, sys
sys.argv = ["stewart-dnn", *json.loads(sys.argv[1])]
out = io.StringIO()
with contextlib.redirect_stdout(out):
    try:
        runpy.run_module("stewart_dnn", run_name="__main__")
    except SystemExit as exc:
        code = exc.code
from numba.core import config
print(json.dumps({"code": code, "disabled": bool(config.DISABLE_JIT), "out": out.getvalue()}))
"""


@pytest.mark.parametrize("argv", [["ik", "--geometry", "hobby"], ["analyze"],
                                  ["fk", "--geometry", "hobby", "--servo-deg", "1", "2", "3",
                                   "4", "5", "6"]])
def test_a_one_pose_command_runs_its_kernels_as_python_with_the_same_answer(argv):
    def run(mode: str) -> dict:
        env = {**os.environ, first_run.KERNELS_ENV: mode}
        env.pop("NUMBA_DISABLE_JIT", None)
        done = subprocess.run([sys.executable, "-c", _ONE_POSE, json.dumps(argv)],
                              capture_output=True, text=True, env=env, timeout=300)
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout.splitlines()[-1])

    auto, compiled = run("auto"), run("compiled")
    assert auto["code"] == compiled["code"] == 0
    assert auto["disabled"] and not compiled["disabled"]
    assert auto["out"] == compiled["out"] and auto["out"].strip()


def test_a_library_process_keeps_its_kernels_compiled(monkeypatch):
    # main(argv) is a caller's process (a test, a notebook): numba is read once per process,
    # so the one-pose shortcut is taken only by the CLI's own process
    monkeypatch.delenv("NUMBA_DISABLE_JIT", raising=False)
    assert main(["ik", "--geometry", "hobby"]) == 0
    assert "NUMBA_DISABLE_JIT" not in os.environ
    assert first_run.interpret_one_pose("simulate") is False
