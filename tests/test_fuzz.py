"""The fuzz suite (scripts/fuzz.py) with a small n: no traceback, NaN or input over its
work budget (a network solve within the max_iter it was given).

The full run is ``python scripts/fuzz.py --n 10000`` (docs/robustness.md), which also holds
every input to 5 s; here ``--time-limit 0`` leaves the wall time out, since a busy machine
stretches it for correct code. Each group of targets runs in its own process (the script
replaces the functions that would start a simulate / reproduce run) so one group's failure
does not hide another's.
"""

import re
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "fuzz.py"
SUMMARY = re.compile(r"^(\d+) inputs: (\d+) ok, (\d+) rejected with a message, (\d+) tracebacks, "
                     r"(\d+) NaN, (\d+) over budget, (\d+) wrong$", re.M)


@pytest.mark.slow
@pytest.mark.parametrize("targets, n", [("scenario,geometry,cli", 300), ("solve", 300),
                                      ("paths,files,pages", 150)])
def test_fuzz(targets, n):
    # the timeout only keeps a hung process from hanging the suite: 60x a normal run
    p = subprocess.run([sys.executable, str(SCRIPT), "--n", str(n), "--targets", targets,
                        "--seed", "8", "--time-limit", "0"], capture_output=True, text=True,
                       timeout=600)
    m = SUMMARY.search(p.stdout)
    assert m, p.stdout + p.stderr
    total, ok, rejected, tracebacks, nan, over_budget, wrong = map(int, m.groups())
    assert (tracebacks, nan, over_budget, wrong) == (0, 0, 0, 0), p.stdout[-6000:]
    assert "no time limit" in p.stdout
    assert p.returncode == 0
    assert total >= n and ok + rejected == total
    assert ok > 0 and rejected > 0  # both outcomes are exercised


@pytest.fixture(scope="module")
def fuzz():
    """scripts/fuzz.py as a module."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("fuzz_script", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up there
    try:
        spec.loader.exec_module(mod)
        yield mod
    finally:
        del sys.modules[spec.name]


def test_work_over_budget_is_a_failure(fuzz, monkeypatch):
    monkeypatch.setattr(fuzz, "TALLY", fuzz.Tally())

    def over():
        raise fuzz.OverBudget("12 network steps, max_iter = 10")

    fuzz.run_one("solve", over, "input", time_limit=0)
    fuzz.run_one("solve", lambda: True, "input", time_limit=0)
    fuzz.run_one("solve", lambda: False, "input", time_limit=0)
    t = fuzz.TALLY
    assert (t.over_budget, t.ok, t.nan) == (1, 1, 1)
    assert t.failures[0][1:3] == ("over_budget", "12 network steps, max_iter = 10")


def test_a_solve_past_its_max_iter_is_over_budget(fuzz, monkeypatch):
    import dataclasses

    import numpy as np

    spec = dict(A1=np.eye(6), A2=np.eye(3, 6), alpha=np.array([0.1, 0.0, 0.0]),
                B=np.vstack([np.eye(6), -np.eye(6)]), b=np.full(12, 0.25), L1=None, L2=None,
                method="dnn", options={"max_iter": 50})
    assert fuzz.run_solve(spec) is True  # the real network keeps to its budget
    real = fuzz.solve
    monkeypatch.setattr(fuzz, "solve", lambda qp, method, **options: dataclasses.replace(
        real(qp, method, **options), iterations=51))
    with pytest.raises(fuzz.OverBudget, match="51 network steps, max_iter = 50"):
        fuzz.run_solve(spec)


@pytest.mark.slow
def test_fuzz_scaled():
    # the same problem in units from 1e-4 to 1e4: the answers are those at scale 1
    p = subprocess.run([sys.executable, str(SCRIPT), "--n", "14", "--targets", "scaled",
                        "--seed", "8", "--time-limit", "0"], capture_output=True, text=True,
                       timeout=600)
    m = SUMMARY.search(p.stdout)
    assert m, p.stdout + p.stderr
    total, ok, rejected, tracebacks, nan, over_budget, wrong = map(int, m.groups())
    assert (total, ok, wrong) == (14, 14, 0), p.stdout[-6000:]
    assert p.returncode == 0


def test_a_scaled_run_that_differs_is_wrong(fuzz, monkeypatch):
    # the check can fail: a run whose steps at another scale differ is counted wrong
    real = fuzz.sim_mod.simulate
    calls = []

    def off_by_one(sc, **kw):
        res = real(sc, **kw)
        calls.append(sc.geometry.length_unit)
        if len(calls) == 2:  # the scaled run (the first call is the scale-1 reference)
            res.series["iterations"][5] += 1
        return res

    monkeypatch.setattr(fuzz.sim_mod, "simulate", off_by_one)
    monkeypatch.setattr(fuzz, "_AT_SCALE_1", {})
    with pytest.raises(fuzz.Wrong, match="iterations of tick 5"):
        fuzz.run_scaled(("circle", 2.0))
    monkeypatch.setattr(fuzz, "TALLY", fuzz.Tally())
    fuzz.run_one("scaled", lambda: fuzz.run_scaled(("circle", -3.0)), "input", time_limit=0)
    assert fuzz.TALLY.ok == 1
