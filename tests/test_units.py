"""Any unit, no surprise: the same problem in other units of length gives the same answers
(docs/library.md, "Units").

The paper's runs are scaled by ``s``: every length (geometry, path, η, strokes and margins,
the initial position) times ``s`` and ``length_scale = s``; times stay in seconds. Their
relative errors (error / s), network steps and tick statuses must be those at scale 1.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from stewart_dnn.controller import Controller, ControllerOptions, length_scaled_weight
from stewart_dnn.faults import Fault
from stewart_dnn.geometry import Geometry
from stewart_dnn.kinematics import FK_TOL, fk_tolerance, forward_kinematics, leg_lengths
from stewart_dnn.limits import LegSpeedLimit
from stewart_dnn.pose import Pose
from stewart_dnn.run import simulate
from stewart_dnn.scenario import Scenario
from stewart_dnn.trajectories import Circle, Infinity, Square

SCALES = (1e-3, 1e-2, 1e3, 1e4)
# the paper's three, and one whose ticks are nearly all relaxed on the stroke limit
RUNS = ("circle", "infinity", "square", "tests/data/runtime/stroke.toml")
RELATIVE = ("max_error_m", "max_error_after_transient_m", "max_error_after_0.3s_m")


def scaled_geometry(g: Geometry, s: float) -> Geometry:
    return Geometry(g.base_points * s, g.platform_points * s,
                    stroke=None if g.stroke is None else (g.stroke[0] * s, g.stroke[1] * s),
                    name=f"{g.name} × {s:g}", home_height=g.home_height * s)


def scaled(sc: Scenario, s: float) -> Scenario:
    """``sc`` with every length times ``s`` and the weights' length scale with them."""
    tr = sc.trajectory
    c = np.asarray(tr.center) * s
    path = (Circle(c, tr.radius * s, tr.tilt_deg, tr.period) if isinstance(tr, Circle)
            else Infinity(c, tr.a * s, tr.tilt_deg, tr.period) if isinstance(tr, Infinity)
            else Square(c, tr.side * s, tr.tilt_deg, tr.edge_time))
    faults = tuple(Fault(f.leg, f.at, f.kind, None if f.eta is None else f.eta * s)
                   for f in sc.faults)
    p0 = sc.initial_pose
    return dataclasses.replace(
        sc, geometry=scaled_geometry(sc.geometry, s), trajectory=path, eta=sc.eta * s,
        stroke_margin=sc.stroke_margin * s, faults=faults,
        initial_pose=Pose(p0.position * s, p0.rotation),
        length_scale=s * (sc.length_scale or 1.0))


@pytest.fixture(scope="module")
def at_scale_1() -> dict:
    return {name: simulate(Scenario.load(name), "sampled") for name in RUNS}


@pytest.mark.parametrize("s", SCALES)
@pytest.mark.parametrize("name", RUNS)
def test_a_scaled_run_gives_the_same_relative_errors_steps_and_statuses(name, s, at_scale_1):
    ref = at_scale_1[name]
    res = simulate(scaled(Scenario.load(name), s), "sampled")
    assert res.status == ref.status == "ok", res.message
    for key in RELATIVE:
        assert res.metrics[key] / s == pytest.approx(ref.metrics[key], rel=1e-9), key
    np.testing.assert_array_equal(res.series["iterations"], ref.series["iterations"])
    np.testing.assert_array_equal(res.series["status"], ref.series["status"])
    np.testing.assert_allclose(res.series["p"] / s, ref.series["p"], rtol=0, atol=1e-9)


def test_a_scaled_continuous_run_gives_the_same_relative_errors():
    # the network ODE and the legs integrated together (the ODE's atol in the length unit)
    base = Scenario.load("circle").with_overrides(duration=0.2)
    ref = simulate(base, "continuous")
    for s in (1e-3, 1e4):
        res = simulate(scaled(base, s), "continuous")
        for key in RELATIVE[:2]:
            assert res.metrics[key] / s == pytest.approx(ref.metrics[key], rel=1e-9), (s, key)


def test_the_scaling_is_needed():
    # the test above can fail: with the paper's Λ1 = I the same rig in other units is another
    # problem (scaled by 1e4 the network runs out of steps on most ticks), and it warns
    sc = scaled(Scenario.load("circle"), 1e4)
    with pytest.warns(UserWarning, match="length_scale"):
        res = simulate(dataclasses.replace(sc, length_scale=None, duration=0.05), "sampled")
    assert np.mean(res.series["iterations"] == sc.max_iter) > 0.5


def test_a_millimetre_scenario_file_tracks_as_the_metre_one(at_scale_1):
    # the paper's circle written in millimetres, as a designer would, with the length scale
    text = """
[geometry]
base_points = [[375, 649.5, 0], [375, -649.5, 0], [-750, 0, 0],
               [375, 649.5, 0], [375, -649.5, 0], [-750, 0, 0]]
platform_points = [[738.6, 130.2, 0], [738.6, -130.2, 0], [-482.1, 574.5, 0],
                   [-256.5, 704.8, 0], [-256.5, -704.8, 0], [-482.1, -574.5, 0]]
home_height = 1000.0
[trajectory]
type = "circle"
center = [-40.0, 60.0, 1050.0]
radius = 80.0
tilt_deg = 45.0
period = 2.0
[controller]
eta = 250.0
length_scale = 1000.0
[run]
mode = "sampled"
"""
    sc = Scenario.from_toml(text)
    assert sc.geometry.length_unit == 1000.0 and sc.length_scale == 1000.0
    res, ref = simulate(sc), at_scale_1["circle"]
    assert res.metrics["max_error_m"] / 1000 == pytest.approx(ref.metrics["max_error_m"],
                                                               rel=1e-9)
    np.testing.assert_array_equal(res.series["iterations"], ref.series["iterations"])


def test_a_large_rig_in_millimetres_runs_through():
    # 30 m across, in mm: forward kinematics used to stop at 2 ms (a 1e-12 mm tolerance on
    # 3.6e4 mm legs is below their round-off)
    sc = scaled(Scenario.load("circle"), 3e4).with_overrides(duration=0.2)
    res = simulate(sc, "sampled")
    assert res.status == "ok", res.message
    assert np.all(res.series["iterations"] == 10)


@pytest.mark.parametrize("s", [1e-3, 1e3, 3e4])
def test_forward_kinematics_of_a_scaled_rig_converges(s):
    g = scaled_geometry(Geometry.paper(), s)
    pose = Pose(np.array([0.03, -0.02, 1.05]) * s, Pose.from_euler([3.0, -2.0, 5.0],
                                                                   degrees=True).rotation)
    out = forward_kinematics(g, leg_lengths(g, pose), full_output=True)
    assert out.residual <= fk_tolerance(g) == FK_TOL * g.length_unit
    np.testing.assert_allclose(out.pose.position / s, pose.position / s, rtol=0, atol=1e-10)
    np.testing.assert_allclose(out.pose.rotation, pose.rotation, rtol=0, atol=1e-10)


def test_length_unit_is_the_power_of_ten_nearest_the_size():
    g = Geometry.paper()
    assert g.size == pytest.approx(0.75, rel=1e-4) and g.length_unit == 1.0
    assert fk_tolerance(g) == 1e-12  # the paper's tolerances are the numbers they were
    for s, unit in ((1e-3, 1e-3), (1e-2, 1e-2), (1e3, 1e3), (1e4, 1e4), (3e4, 1e4)):
        assert scaled_geometry(g, s).length_unit == unit


def test_length_scale_weighs_the_rotation_as_a_speed_at_that_distance():
    L = 0.3
    W = np.arange(36.0).reshape(6, 6)
    W = W @ W.T + np.eye(6)
    S = np.diag([1, 1, 1, L, L, L])
    np.testing.assert_allclose(length_scaled_weight(W, L), S @ W @ S, rtol=1e-15)
    np.testing.assert_array_equal(length_scaled_weight(None, L), np.diag([1, 1, 1] + [L * L] * 3))
    np.testing.assert_array_equal(length_scaled_weight(None, None), np.eye(6))
    # the controller's QP weight is exactly that, and the same as writing it out
    g, path = Geometry.paper(), Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0)
    a = Controller(g, path, [LegSpeedLimit(0.25)], gain=50.0,
                   options=ControllerOptions.of(length_scale=L))
    b = Controller(g, path, [LegSpeedLimit(0.25)], gain=50.0,
                   options=ControllerOptions.of(L1=np.diag([1, 1, 1] + [L * L] * 3)))
    pose = Pose([0.04, 0.06, 1.05], np.eye(3))
    np.testing.assert_array_equal(a.step(0.0, pose), b.step(0.0, pose))
    np.testing.assert_array_equal(a.build_qp(0.0, pose).L1, length_scaled_weight(None, L))


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_length_scale_must_be_a_positive_length(bad):
    with pytest.raises(ValueError, match="length_scale"):
        Controller(Geometry.paper(), Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0),
                   options=ControllerOptions.of(length_scale=bad))


def test_identity_weights_warn_only_far_from_metre_scale():
    path = Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Controller(Geometry.paper(), path)  # 0.75 m: no warning
        Controller(scaled_geometry(Geometry.paper(), 1e3), Circle([-40, 60, 1050], 80, 45, 2.0),
                   options=ControllerOptions.of(length_scale=1e3))
        Controller(scaled_geometry(Geometry.paper(), 10.0),
                   Circle([-0.4, 0.6, 10.5], 0.8, 45, 2.0))  # 7.5: within 0.1..10
    for s in (0.1, 20.0):  # sizes 0.075 and 15
        with pytest.warns(UserWarning, match="Λ1 = I on a platform of size"):
            Controller(scaled_geometry(Geometry.paper(), s),
                       Circle(np.array([-0.04, 0.06, 1.05]) * s, 0.08 * s, 45, 2.0))


@pytest.mark.parametrize("name", RUNS)
def test_scenario_scaled_is_this_modules_scaling(name):
    # the library's Scenario.scaled (what scripts/fuzz.py's "scaled" target runs) scales
    # exactly what this module's independent scaled() does, and the paper's bound with them
    sc = Scenario.load(name)
    for s in (1e-3, 3e4):
        a, b = sc.scaled(s), scaled(sc, s)
        for f in ("base_points", "platform_points", "home_height", "stroke", "length_unit"):
            np.testing.assert_array_equal(getattr(a.geometry, f) if getattr(a.geometry, f)
                                          is not None else np.nan,
                                          getattr(b.geometry, f) if getattr(b.geometry, f)
                                          is not None else np.nan, err_msg=f)
        assert type(a.trajectory) is type(b.trajectory)
        for t in (0.0, 0.13, 0.7, 1.9):
            for u, v in zip(a.trajectory(t), b.trajectory(t), strict=True):
                np.testing.assert_array_equal(u, v)
        assert (a.eta, a.stroke_margin, a.length_scale, a.faults) == \
            (b.eta, b.stroke_margin, b.length_scale, b.faults)
        np.testing.assert_array_equal(a.initial_pose.position, b.initial_pose.position)
        assert (a.paper_max_error_m is None) == (sc.paper_max_error_m is None)
        if sc.paper_max_error_m is not None:
            assert a.paper_max_error_m == sc.paper_max_error_m * s


def test_scenario_scaled_refuses_what_it_cannot_scale():
    from stewart_dnn.errors import ScenarioError

    sc = Scenario.load("circle")
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ScenarioError, match="factor"):
            sc.scaled(bad)
    with pytest.raises(ScenarioError, match="only a prismatic rig"):
        Scenario.load("rotary").scaled(1000.0)
