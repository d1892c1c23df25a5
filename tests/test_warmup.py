"""The kernels' cache: telling a cold one from a warm one, and warming it (`compile`)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest

from stewart_dnn import Controller, Geometry, LegSpeedLimit
from stewart_dnn.trajectories import Circle
from stewart_dnn.warmup import STAGES, CompileProfile, cold_stages, warm


def _run(args: list[str], cache: str, **extra: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache, "MPLBACKEND": "Agg", **extra}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env,
                          timeout=300)


def test_an_empty_cache_is_cold_for_every_stage_without_compiling(tmp_path):
    code = ("from stewart_dnn.warmup import cold_stages; "
            "print([s.name for s in cold_stages()])")
    out = _run(["-c", code], str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str([s.name for s in STAGES])
    assert not any(tmp_path.rglob("*.nbc"))  # it only read the (absent) index: no compile


def test_a_stage_run_in_this_process_is_warm():
    c = Controller(Geometry.paper(), Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0),
                   [LegSpeedLimit(0.25)], solver="dnn", gain=50.0)
    c.step_arrays(0.0, np.array([0.04, 0.06, 1.05]), np.eye(3))
    assert cold_stages(["controller tick (network)"]) == []


def test_warm_reports_each_stage_and_the_profile_sees_compiles():
    seen = []
    with CompileProfile() as prof:
        done = warm(["inverse kinematics"], lambda i, n, name, s, cold: seen.append((i, n, name)))
    assert seen == [(1, 1, "inverse kinematics")]
    assert [d[0] for d in done] == ["inverse kinematics"] and done[0][1] >= 0
    # in this (warm) process nothing compiles, or only what was not cached: rows are sane
    assert all(excl <= incl + 1e-9 and n >= 1 for _, excl, incl, n in prof.rows())


@pytest.mark.slow
def test_cli_says_when_it_compiles_and_compile_warms_the_cache(tmp_path):
    cache = str(tmp_path)
    # ik loading its kernels compiled (by default a one-pose command runs them as Python,
    # compiling nothing: the second check)
    first = _run(["-m", "stewart_dnn.cli", "ik"], cache, STEWART_DNN_KERNELS="compiled")
    assert first.returncode == 0, first.stderr
    assert "compiling kernels for this machine, once: inverse kinematics" in first.stderr
    again = _run(["-m", "stewart_dnn.cli", "ik"], cache, STEWART_DNN_KERNELS="compiled")
    assert again.returncode == 0 and "compiling" not in again.stderr
    interpreted = _run(["-m", "stewart_dnn.cli", "ik"], str(tmp_path / "empty"))
    assert interpreted.returncode == 0 and "compiling" not in interpreted.stderr
    assert interpreted.stdout == first.stdout
    # a fresh cache: `compile --stage kinematics` compiles it, a second call finds it cached
    fresh = str(tmp_path / "fresh")
    c1 = _run(["-m", "stewart_dnn.cli", "compile", "--stage", "inverse kinematics"], fresh)
    assert c1.returncode == 0, c1.stderr
    assert "[1/1] inverse kinematics: compiled in" in c1.stderr
    c2 = _run(["-m", "stewart_dnn.cli", "compile", "--stage", "inverse kinematics"], fresh)
    assert "[1/1] inverse kinematics: cached in" in c2.stderr


def test_compile_rejects_an_unknown_stage(capsys):
    from stewart_dnn import cli

    with pytest.raises(SystemExit) as exc:
        cli.main(["compile", "--stage", "nonsense"])
    assert exc.value.code == 2


# A fresh process: `compile`'s stages (warm loads them from this machine's cache), then the
# CLI's `simulate NAME` for each shipped task-stack and rotary scenario; prints, per
# scenario, the kernels that gained a compiled version (loaded from the cache or compiled):
# on a new machine after `stewart-dnn compile`, each of these would have compiled.
_AFTER_COMPILE = r"""
import importlib, json, pkgutil, sys
from numba.core.dispatcher import Dispatcher
from stewart_dnn import _kernels as K, cli
from stewart_dnn.warmup import STAGES, warm

names = None if sys.argv[1] == "all" else [s.name for s in STAGES][:int(sys.argv[1])]
warm(names)
disp = {f"{m.name}.{k}": v for m in pkgutil.iter_modules(K.__path__)
        for k, v in vars(importlib.import_module(f"{K.__name__}.{m.name}")).items()
        if isinstance(v, Dispatcher)}
out = {}
for scenario in sys.argv[2:]:
    before = {k: len(d.overloads) for k, d in disp.items()}
    if scenario == "solve":  # every built-in solver from Python, as the library calls it
        import numpy as np
        from stewart_dnn import Circle, Controller, Geometry, LegSpeedLimit, Pose, solve
        from stewart_dnn.solvers import NEURAL
        for eta in (0.3, 0.02):
            c = Controller(Geometry.paper(), Circle([-0.04, 0.06, 1.05], 0.06, 30, 1.0),
                           [LegSpeedLimit(eta)], gain=20.0)
            qp = c.build_qp(0.01, Pose(np.array([0.03, 0.05, 1.04]), np.eye(3)))
            for method in ("dnn", "exact", "pinv", *NEURAL):
                solve(qp, method)
    else:
        assert cli.main(["simulate", scenario, "--duration", "0.02", "--json"]) == 0
    out[scenario] = sorted(k for k, d in disp.items() if len(d.overloads) > before[k])
print("NEW", json.dumps(out))
"""


def _new_after_compile(stages: str, *scenarios: str) -> dict:
    import json

    out = subprocess.run([sys.executable, "-c", _AFTER_COMPILE, stages, *scenarios],
                         capture_output=True, text=True, timeout=1200,
                         env={**os.environ, "MPLBACKEND": "Agg"})
    assert out.returncode == 0, out.stderr
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("NEW ")][-1]
    return json.loads(line[4:])


def test_simulate_of_task_stacks_and_rotary_rigs_compiles_nothing_after_compile():
    # "solve": every built-in solver called from Python on other QPs than the stage's
    names = ("motion_seat", "pointing", "rotary", "rotary_seat", "solve")
    assert _new_after_compile("all", *names) == {n: [] for n in names}
    # the stages before "task stacks" leave the task stack's own kernels to the first run
    before = [s.name for s in STAGES].index("task stacks")
    assert "tasks.task_rows_into" in _new_after_compile(str(before), "motion_seat")["motion_seat"]
    # and the stages before "solvers from Python" leave solve()'s kernels to the first call
    before = [s.name for s in STAGES].index("solvers from Python")
    assert "neural.penalty_run_into" in _new_after_compile(str(before), "solve")["solve"]


def test_stage_slugs_are_shell_words_and_name_their_stage():
    slugs = [s.slug for s in STAGES]
    assert len(set(slugs)) == len(slugs)
    assert all(re.fullmatch(r"[a-z0-9]+(-[a-z0-9]+)*", s) for s in slugs)
    for stage in STAGES:  # compile --stage and cold_stages take either
        assert [s for s in STAGES if s.named({stage.slug})] == [stage]
        assert [s for s in STAGES if s.named({stage.name})] == [stage]
    assert STAGES[9].slug == "neural-solvers-runs"


def test_the_compile_command_lowers_numba_s_level_for_all_but_the_loops():
    """`stewart-dnn compile` in a process of its own compiles the stages at NUMBA_OPT=1
    but the run loops at the process's level, and restores it; with NUMBA_OPT set, or numba
    already imported, every stage at the process's own level."""
    from stewart_dnn.cli.compile import COMPILE_OPT

    code = ("import dataclasses, sys; import stewart_dnn.warmup as w; seen = []; "
            "w.STAGES = tuple(dataclasses.replace(s, run=lambda s=s: seen.append("
            "(s.name, int(sys.modules['numba'].config.OPT)))) for s in w.STAGES); "
            "from stewart_dnn.cli import main; main(['compile']); "
            "print(repr((seen, int(sys.modules['numba'].config.OPT))))")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_OPT"}
    for extra, low in (({}, COMPILE_OPT), ({"NUMBA_OPT": "2"}, 2)):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             env={**env, **extra}, timeout=300)
        assert out.returncode == 0, out.stderr
        seen, after = eval(out.stdout.strip())
        own = int(extra.get("NUMBA_OPT", 3))
        assert after == own
        levels = {name: level for name, level in seen}
        assert levels == {s.name: own if (s.loop or extra) else low for s in STAGES}
        assert {s.name for s in STAGES if s.loop} == {"sampled run", "batch of runs",
                                                       "neural solvers' runs"}
