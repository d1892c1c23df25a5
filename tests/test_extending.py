"""The extension points: docs/extending.md's examples run, and solvers are registry entries
(tasks and limits of your own: test_tasks.py, test_limits.py)."""

import re
from pathlib import Path

import numpy as np
import pytest

from stewart_dnn import Geometry, RedundancyQP, Scenario, Solution
from stewart_dnn import solvers as S
from stewart_dnn.controller import Controller
from stewart_dnn.limits import LegSpeedLimit
from stewart_dnn.qp import RHO
from stewart_dnn.run import simulate
from stewart_dnn.tasks import PositionTask

DOC = Path(__file__).resolve().parents[1] / "docs" / "extending.md"
BLOCKS = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)


@pytest.fixture
def registry():
    """The solver registry as it was, restored after the test (the same dict: METHODS is a
    view of it)."""
    saved = dict(S._SOLVERS)
    yield S._SOLVERS
    S._SOLVERS.clear()
    S._SOLVERS.update(saved)


def test_extending_md_python_blocks_run_in_order(registry):
    assert len(BLOCKS) >= 5
    namespace: dict = {}
    for i, block in enumerate(BLOCKS):
        exec(compile(block, f"docs/extending.md block {i}", "exec"), namespace)


def _qp():
    g = Geometry.paper()
    return RedundancyQP.build(g, g.home(), [PositionTask([0.3, 0.2, 0.1])], [LegSpeedLimit(0.05)])


def _clipped_exact(qp, rho=RHO, shrink=1.0):
    """A solver of our own: daqp's answer, scaled by ``shrink`` (to see it was called)."""
    ex = S.solve_exact(qp, rho=rho)
    return Solution.make(qp, ex.tau * shrink, ex.pose_rate * shrink, ex.lambda1, ex.lambda2,
                         ex.mu, ex.status, ex.iterations, "clipped_exact")


def test_the_builtin_solvers_are_entries_of_the_registry():
    builtin = ("dnn", "exact", "pinv", "penalty", "kennedy_chua", "lvi", "sdnn")
    assert tuple(S.METHODS) == builtin and len(S.METHODS) == 7
    assert S.METHODS[0] == "dnn" and "exact" in S.METHODS and "magic" not in S.METHODS
    assert repr(S.METHODS) == repr(builtin)
    assert S.solver_entry("dnn").fn is S.solve_dnn
    assert S.solver_entry("pinv").fn is S.solve_pinv
    qp = _qp()
    with pytest.raises(ValueError, match=r"pinv takes no options, got \['tol'\]"):
        S.solve(qp, "pinv", tol=1e-9)
    with pytest.raises(ValueError, match="eps: expected a finite positive number"):
        S.solve(qp, "dnn", eps=0.0)
    with pytest.raises(ValueError, match="tol: not an option of 'exact'"):
        S.solve(qp, "exact", tol=1e-9)  # a daqp run: daqp's options are known
    with pytest.raises(ValueError, match="method: expected one of dnn, exact, pinv, penalty, "
                       "kennedy_chua, lvi, sdnn, got 'magic'"):
        S.solve(qp, "magic")


def test_a_registered_solver_is_one_entry_used_everywhere(registry):
    S.register_solver("clipped_exact", _clipped_exact, {"rho": "nonneg", "shrink": "pos"})
    assert tuple(S.METHODS) == ("dnn", "exact", "pinv", *S.NEURAL, "clipped_exact")
    qp = _qp()
    sol = S.solve(qp, "clipped_exact", shrink=0.5)
    exact = S.solve(qp, "exact")
    assert exact.status == "relaxed" and np.abs(exact.tau).max() > 0.04
    np.testing.assert_array_equal(sol.tau, 0.5 * exact.tau)
    assert sol.method == "clipped_exact" and sol.kkt_residual > 1e-3  # computed, not claimed
    with pytest.raises(ValueError, match="shrink: expected a finite positive number"):
        S.solve(qp, "clipped_exact", shrink=0.0)
    with pytest.raises(ValueError, match=r"tol: not an option of 'clipped_exact' "
                                         r"\(allowed: rho, shrink\)"):
        S.solve(qp, "clipped_exact", tol=1.0)
    # the controller and a scenario take it by name, and their ticks are its answers
    sc = Scenario.load("circle").with_overrides(duration=0.02, mode="sampled")
    ctrl = Controller(sc.geometry, sc.trajectory, sc.limits, solver="clipped_exact")
    assert ctrl.step(0.0, sc.initial_pose) is not None
    assert ctrl.last.solution.method == "clipped_exact"
    mine = simulate(sc, solver="clipped_exact")
    exact = simulate(sc, solver="exact")
    np.testing.assert_array_equal(mine.series["tau"], exact.series["tau"])  # shrink = 1
    assert Scenario.load("circle").with_overrides(solver="clipped_exact").solver == \
        "clipped_exact"


@pytest.mark.parametrize("args, match", [
    (("no such", _clipped_exact), "name: expected a solver name"),
    (("dnn", _clipped_exact), "name: a solver 'dnn' is registered already"),
    (("mine", "not a function"), "fn: expected a function"),
    (("mine", _clipped_exact, {"rho": "positive"}), "options: 'rho' has kind 'positive'"),
    (("mine", _clipped_exact, ["rho"]), "options: expected a mapping"),
])
def test_register_solver_refuses_a_bad_entry(registry, args, match):
    with pytest.raises(ValueError, match=match):
        S.register_solver(*args)
    assert "mine" not in S.METHODS


def test_register_solver_replaces_only_when_asked(registry):
    S.register_solver("dnn", _clipped_exact, {"rho": "nonneg", "shrink": "pos"}, replace=True)
    assert S.solve(_qp(), "dnn", shrink=1.0).method == "clipped_exact"
