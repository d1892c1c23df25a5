"""The packed layouts (``_kernels/layout.py``): named segments and columns, the buffers'
read-only accessors, and kernels that address them by name with narrow signatures."""

import ast
import math
import pathlib

import numpy as np
import pytest

from stewart_dnn import Controller, Geometry, KinematicPlant, Scenario, simulate
from stewart_dnn import _kernels as K
from stewart_dnn._kernels import layout
from stewart_dnn.limits import LegSpeedLimit, LockedLeg, StrokeLimit
from stewart_dnn.run import simulate_batch

KERNELS = pathlib.Path(K.__file__).parent
# the one segment whose constant is not SEG_ + its name upper-cased ("B" is SEG_B)
RENAMED = {"b": "SEG_BOUND"}


def test_segment_constants_name_every_segment_once():
    consts = {name: getattr(layout, name) for name in dir(layout) if name.startswith("SEG_")}
    assert sorted(consts.values()) == list(range(len(layout.SEGMENTS)))
    for j, seg in enumerate(layout.SEGMENTS):
        assert consts[RENAMED.get(seg, "SEG_" + seg.upper())] == j, seg
    assert set(layout.segment_shapes(4)) == set(layout.SEGMENTS)


def test_each_segment_is_declared_once():
    # one line per segment (its constant, name and shape); SEGMENTS, the offsets and the
    # shapes are generated from those lines
    tree = ast.parse((KERNELS / "layout.py").read_text())
    decls = [(node.targets[0].id, node.value.args[0].value) for node in tree.body
             if isinstance(node, ast.Assign) and isinstance(node.value, ast.Call)
             and getattr(node.value.func, "id", None) == "_segment"]
    assert [name for _, name in decls] == list(layout.SEGMENTS)
    assert [getattr(layout, const) for const, _ in decls] == list(range(len(decls)))
    literal = [node for node in ast.walk(tree) if isinstance(node, ast.Constant)
               and node.value == "pose_rate_ref"]
    assert len(literal) == 1  # written nowhere else


def test_options_are_written_by_name():
    # the controller fills iopt and fopt slot by slot (I_*, F_*), never by position
    src = (KERNELS.parent / "controller" / "program.py").read_text()
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Subscript):
            target = node.targets[0]
            if ast.unparse(target.value) in ("iopt", "fopt", 'views["iopt"]', 'views["fopt"]'):
                assert isinstance(target.slice, ast.Attribute), ast.unparse(node)


@pytest.mark.parametrize("k", [0, 2, 12, 26])
def test_controller_layout_tiles_the_buffer(k):
    ws, iw, views = layout.controller_layout(k)
    shapes = layout.segment_shapes(k)
    starts = iw[layout.IW_SEG:layout.IW_END + 1]
    assert starts[0] == 0 and starts[-1] == ws.size and iw[layout.IW_K] == k
    for j, name in enumerate(layout.SEGMENTS):
        assert starts[j + 1] - starts[j] == math.prod(shapes[name]), name
        assert views[name].shape == shapes[name] and views[name].base is ws, name
    assert np.all(views["speed_rows"] == -1) and views["speed_rows"].shape == (6, 2)
    views["iopt"][:] = np.arange(layout.I_SIZE)
    np.testing.assert_array_equal(iw[layout.IW_IOPT:layout.IW_IOPT + layout.I_SIZE],
                                  np.arange(layout.I_SIZE))
    # the compiled accessor carves what the Python views see
    for j, name in enumerate(layout.SEGMENTS):
        np.testing.assert_array_equal(layout.segment(ws, iw, j), views[name].ravel())


def test_record_and_plant_columns_tile_their_rows():
    cols = sorted((col, math.prod(shape)) for col, shape in layout.REC_FIELDS.values())
    ends = [c + s for c, s in cols]
    assert cols[0][0] == 0 and [c for c, _ in cols[1:]] == ends[:-1]
    assert ends[-1] == layout.REC_X
    plant = [layout.PLANT_A, layout.PLANT_BP, layout.PLANT_R, layout.PLANT_CAP, layout.PLANT_P,
             layout.PLANT_LO, layout.PLANT_HI, layout.PLANT_TOL, layout.PLANT_WORK,
             layout.PLANT_ACT]
    sizes = [18, 18, 6, 6, layout.POSE_SIZE, 1, 1, 1, layout.PLANT_STEP_WORK, layout.ACT_SIZE]
    assert plant == [0, *np.cumsum(sizes)[:-1].tolist()]
    assert layout.PLANT_SIZE == sum(sizes)
    assert layout.PIN_SIZE == layout.POSE_SIZE + 6 == layout.segment_shapes(0)["pin"][0]


def _calls(tree: ast.AST, name: str):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == name:
            yield node


@pytest.mark.parametrize("module", ["tick.py", "loops.py"])
def test_kernels_address_segments_by_name_with_narrow_signatures(module):
    tree = ast.parse((KERNELS / module).read_text())
    for call in _calls(tree, "segment"):
        arg = call.args[2]
        assert isinstance(arg, ast.Name) and arg.id.startswith("SEG_"), ast.dump(arg)
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef):
            assert len(node.args.args) <= 12, (node.name, len(node.args.args))


def test_packed_accessor_is_read_only_and_live():
    sc = Scenario.load("circle")
    g0 = sc.geometry
    g = Geometry(g0.base_points, g0.platform_points, stroke=(0.5, 1.5))  # one with a stroke
    traj = sc.trajectory
    limits = [StrokeLimit(1e-3), LockedLeg(4), LegSpeedLimit(0.25)]
    ctrl = Controller(g, traj, limits, gain=10.0)
    pk = ctrl.packed
    assert pk.compiled and pk.k == 12 + 2 + 12
    with pytest.raises(ValueError):
        pk.ws[0] = 1.0
    with pytest.raises(ValueError):
        pk.iw[0] = 1
    # the speed rows are the LegSpeedLimit's, after the stroke's 12 and the lock's 2 rows
    rows = pk.iw[layout.IW_SPEED_ROWS:layout.IW_SIZE].reshape(6, 2)
    np.testing.assert_array_equal(rows, np.column_stack([14 + np.arange(6), 20 + np.arange(6)]))
    ctrl.set_leg_speed(2, 0.05)
    b0 = pk.segment("b0")
    assert b0[16] == b0[22] == 0.05 and b0[15] == 0.25
    assert not b0.flags.writeable
    tau = ctrl.step(0.0, sc.initial_pose)
    np.testing.assert_array_equal(pk.segment("tau"), tau)
    # not the compiled tick: the pinv baseline
    assert not Controller(g, traj, [LegSpeedLimit(0.25)], solver="pinv").packed.compiled


def test_plant_packed_is_read_only():
    sc = Scenario.load("circle")
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    ws = plant.packed
    with pytest.raises(ValueError):
        ws[0] = 1.0
    np.testing.assert_array_equal(ws[K.PLANT_P:K.PLANT_P + 3], sc.initial_pose.position)
    np.testing.assert_array_equal(ws[K.PLANT_R:K.PLANT_R + 6], plant.lengths)


def test_single_run_uses_the_sequential_loop(monkeypatch):
    # one scenario has nothing to run in parallel: simulate calls sampled_loop, and a
    # batch of two runs the parallel loop
    sc = Scenario.load("circle").with_overrides(duration=0.02)
    ref = simulate_batch([sc, sc], record="series")

    def refuse(*args):
        raise AssertionError("batch_loop called")

    monkeypatch.setattr(K, "batch_loop", refuse)
    one = simulate(sc, mode="sampled", compare_exact=False)
    for key in ("p", "tau", "tau_solver", "lambda1", "mu", "objective", "kkt_residual"):
        np.testing.assert_array_equal(one.series[key], ref[0].series[key], err_msg=key)
    with pytest.raises(AssertionError, match="batch_loop"):
        simulate_batch([sc, sc])
