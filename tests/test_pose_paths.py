"""paths.py: rotation and pose references (fixed, sinusoidal, sampled), evaluated by the
compiled kernels; PoseSamples from arrays and CSV files."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, RotationSpline

from stewart_dnn.paths import (
    FixedRotation,
    Point,
    PosePath,
    PoseSamples,
    RotationSamples,
    SineRotation,
)
from stewart_dnn.trajectories import Circle, FromSamples

RNG = np.random.default_rng(7)


def _samples(n=9, T=2.0):
    # uneven times, none much closer than the others (knots bunched together make the
    # spline swing far from its samples: refused, test_a_swinging_spline_is_refused)
    t = np.concatenate([[0.0], np.cumsum(RNG.uniform(0.5, 1.5, n - 1))]) * T / n
    p = RNG.normal(size=(n, 3)) * 0.05 + [0, 0, 1.0]
    rot = Rotation.from_rotvec(RNG.normal(size=(n, 3)) * 0.3)
    return t, p, rot


def _fd_rate(path, t, h=1e-6):
    """ω from a central difference of the rotation path: log(R(t+h) R(t−h)ᵀ) / 2h."""
    Rp, Rm = path.rotation(t + h), path.rotation(t - h)
    return Rotation.from_matrix(Rp @ Rm.T).as_rotvec() / (2 * h)


@pytest.mark.parametrize("method", ["cubic", "slerp"])
def test_pose_samples_reproduce_the_knots(method):
    t, p, rot = _samples()
    path = PoseSamples(t, p, rot, rotation_method=method)
    P, _ = path(t)
    np.testing.assert_allclose(P, p, atol=1e-12)
    Rs, _ = path.rotation_path(t)
    np.testing.assert_allclose(Rs, rot.as_matrix(), atol=1e-12)


@pytest.mark.parametrize("method", ["cubic", "slerp"])
def test_pose_samples_velocities_are_the_interpolants_derivatives(method):
    t, p, rot = _samples()
    path = PoseSamples(t, p, rot, rotation_method=method)
    # inside the intervals (SLERP's rate jumps at the knots)
    for tq in 0.5 * (t[1:] + t[:-1]):
        h = 1e-6
        fd = (path(tq + h)[0] - path(tq - h)[0]) / (2 * h)
        np.testing.assert_allclose(path(tq)[1], fd, atol=1e-6)
        np.testing.assert_allclose(path.rotation_path.angular_velocity(tq),
                                   _fd_rate(path.rotation_path, tq), atol=1e-6)


def test_cubic_rotation_is_scipys_rotation_spline_and_positions_its_cubic_spline():
    t, p, rot = _samples()
    path = PoseSamples(t, p, rot)
    tq = np.linspace(t[0], t[-1], 37)
    ref = RotationSpline(t, rot)
    np.testing.assert_allclose(path.rotation_path.rotation(tq), ref(tq).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(path(tq)[0], FromSamples(t, p)(tq)[0], atol=1e-12)
    # scipy's angular rate is the body one: ours is R times it (base frame)
    body = ref(tq, 1)
    np.testing.assert_allclose(path.rotation_path.angular_velocity(tq),
                               np.einsum("nij,nj->ni", ref(tq).as_matrix(), body), atol=1e-10)


def test_samples_are_held_outside_their_times():
    t, p, rot = _samples()
    path = PoseSamples(t, p, rot)
    for tq, k in ((-1.0, 0), (t[-1] + 1.0, -1)):
        pp, vv, R, w = path.pose(tq)
        np.testing.assert_allclose(pp, p[k], atol=1e-12)
        np.testing.assert_allclose(R, rot[k].as_matrix(), atol=1e-12)
        assert not np.any(vv) and not np.any(w)


def test_sine_rotation_is_roll_pitch_yaw_and_its_rate_the_derivative():
    path = SineRotation([5.0, 3.0, 2.0], [1.0, 0.5, 2.0], [0.0, 90.0, 30.0],
                        base=Rotation.from_rotvec([0.1, 0.0, 0.2]))
    for tq in (0.0, 0.13, 0.77, 1.9):
        ang = np.array([5.0, 3.0, 2.0]) * np.sin(2 * np.pi * np.array([1.0, 0.5, 2.0]) * tq
                                                  + np.radians([0.0, 90.0, 30.0]))
        R = Rotation.from_euler("xyz", ang, degrees=True).as_matrix() @ \
            Rotation.from_rotvec([0.1, 0.0, 0.2]).as_matrix()
        np.testing.assert_allclose(path.rotation(tq), R, atol=1e-12)
        np.testing.assert_allclose(path.angular_velocity(tq), _fd_rate(path, tq), atol=1e-7)


def test_fixed_paths():
    R = Rotation.from_rotvec([0.2, -0.1, 0.4])
    for given in (R, R.as_matrix(), R.as_quat()):
        Rd, w = FixedRotation(given)(0.7)
        np.testing.assert_allclose(Rd, R.as_matrix(), atol=1e-12)
        assert not np.any(w)
    p, v = Point([1.0, 2.0, 3.0])(np.array([0.0, 5.0]))
    np.testing.assert_array_equal(p, [[1, 2, 3], [1, 2, 3]])
    assert not np.any(v)
    pose = PosePath(Circle([0, 0, 1], 0.1, 0.0, 2.0), FixedRotation(R))
    np.testing.assert_array_equal(pose(0.3)[0], Circle([0, 0, 1], 0.1, 0.0, 2.0)(0.3)[0])


def test_every_rotation_path_has_its_compiled_code():
    from stewart_dnn._kernels import ROT_CONST, ROT_SINE, ROT_SPLINE
    from stewart_dnn.paths import rotation_code

    t, _, rot = _samples()
    for path, kind in ((FixedRotation(), ROT_CONST), (SineRotation(2.0), ROT_SINE),
                       (RotationSamples(t, rot), ROT_SPLINE)):
        code = rotation_code(path)
        assert code[0] == kind and not code.flags.writeable


@pytest.mark.parametrize("make, match", [
    (lambda: PoseSamples([0, 1, 1], np.zeros((3, 3)), np.tile([0, 0, 0, 1.0], (3, 1))),
     r"t: sample times must be strictly increasing; entry 2"),
    (lambda: PoseSamples([0, 1, np.nan], np.zeros((3, 3)), np.tile([0, 0, 0, 1.0], (3, 1))),
     "t: entry 2 is NaN"),
    (lambda: PoseSamples([0, 1], [[0, 0, 0], [0, np.nan, 0]], np.tile([0, 0, 0, 1.0], (2, 1))),
     "positions: sample 1"),
    (lambda: PoseSamples([0, 1], np.zeros((2, 3)), [[0, 0, 0, 1.0], [0, 0, 0, 2.0]]),
     "rotations: sample 1 is a quaternion of norm 2"),
    (lambda: PoseSamples([0, 1], np.zeros((2, 3)), [np.eye(3), 2 * np.eye(3)]),
     "rotations: sample 1: rotation: not orthonormal"),
    (lambda: RotationSamples([0, 1], Rotation.identity(2), method="spline"), "method"),
    (lambda: SineRotation([1, 2]), "amplitude_deg"),
])
def test_bad_samples_are_refused_naming_the_entry(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def _write(tmp_path, text, name="poses.csv"):
    f = tmp_path / name
    f.write_text(text)
    return f


def test_csv_with_quaternions_or_degrees(tmp_path):
    t, p, rot = _samples(5)
    q = rot.as_quat()
    lines = ["# sampled poses", "t,x,y,z,qx,qy,qz,qw"]
    lines += [",".join(f"{v:.17g}" for v in (t[i], *p[i], *q[i])) for i in range(5)]
    path = PoseSamples.from_csv(_write(tmp_path, "\n".join(lines)))
    np.testing.assert_allclose(path(t)[0], p, atol=1e-12)
    np.testing.assert_allclose(path.rotation_path.rotation(t), rot.as_matrix(), atol=1e-12)
    rpy = rot.as_euler("xyz", degrees=True)
    lines = ["t, x, y, z, roll_deg, pitch_deg, yaw_deg"]
    lines += [",".join(f"{v:.17g}" for v in (t[i], *p[i], *rpy[i])) for i in range(5)]
    path = PoseSamples.from_csv(_write(tmp_path, "\n".join(lines), "rpy.csv"), "slerp")
    np.testing.assert_allclose(path.rotation_path.rotation(t), rot.as_matrix(), atol=1e-12)


@pytest.mark.parametrize("text, match", [
    ("t,x,y,z,qx,qy,qz,qw\n0,0,0,1,0,0,0,1\n1,0,0,1,0,0,0,1\n0.5,0,0,1,0,0,0,1\n",
     r"line 4, column 't': times must be strictly increasing"),
    ("t,x,y,z,qx,qy,qz,qw\n0,0,0,1,0,0,0,1\n1,0,zero,1,0,0,0,1\n",
     r"line 3, column 'y': expected a number, got 'zero'"),
    ("t,x,y,z,qx,qy,qz,qw\n0,0,0,1,0,0,0,1\n1,0,nan,1,0,0,0,1\n",
     r"line 3, column 'y': nan is not a finite number"),
    ("t,x,y,z,qx,qy,qz,qw\n0,0,0,1,0,0,0,1\n1,0,0,1,0,0,0,3\n",
     r"line 3: the quaternion .* has norm 3"),
    ("t,x,y,z,qx,qy,qz,qw\n0,0,0,1,0,0,0,1\n1,0,0,1,0,0\n", r"line 3: 6 fields"),
    ("t,x,y,z,roll_deg,pitch_deg,yaw_deg,speed\n0,0,0,1,0,0,0,1\n", "unknown column 'speed'"),
    ("t,x,y,qx,qy,qz,qw\n0,0,0,0,0,0,1\n", "line 1: .*missing z"),
    ("t,x,y,z\n0,0,0,1\n", "no rotation columns"),
    ("# nothing\n", "no header row"),
    ("t,x,y,z,qx,qy,qz,qw\n0,0,0,1,0,0,0,1\n", "at least 2 samples"),
])
def test_bad_csv_is_refused_naming_line_and_column(tmp_path, text, match):
    with pytest.raises(ValueError, match=match):
        PoseSamples.from_csv(_write(tmp_path, text))


def _csv(tmp_path, rows: str, name: str = "p.csv"):
    f = tmp_path / name
    f.write_text("t,x,y,z,qx,qy,qz,qw\n" + rows)
    return f


def test_a_swinging_spline_is_refused_naming_file_and_line(tmp_path):
    # knots at 0, 1e-12 s and 1 s: the spline reaches 2.5e9 m
    f = _csv(tmp_path, "0,0,0,1,0,0,0,1\n1e-12,0.01,0,1,0,0,0,1\n1,0.02,0,1,0,0,0,1\n")
    with pytest.raises(ValueError, match=rf"^{f}, line 3: the spline .* leaves the samples' "
                       r"bounding box by 2.5e\+09 m"):
        PoseSamples.from_csv(f)
    with pytest.raises(ValueError, match="positions: sample 1: the spline"):
        PoseSamples([0, 1e-12, 1], [[0, 0, 1], [0.01, 0, 1], [0.02, 0, 1]], np.eye(3)[None]
                    .repeat(3, 0))


@pytest.mark.parametrize("rows, match", [
    ("0,0,0,1,0,0,0,1\n1e-300,1e300,0,1,0,0,0,1\n1,0.02,0,1,0,0,0,1\n",
     "line 3: the spline to it is not finite"),
    ("0,0,0,1,0,0,0,1\n1e-300,0,0,1,0,0,1,0\n1,0.02,0,1,0,0,0,1\n",
     "line 3: the rotation spline to it is not finite"),
])
def test_scipys_failures_are_said_with_file_and_line(tmp_path, rows, match):
    f = _csv(tmp_path, rows)
    with pytest.raises(ValueError, match=match) as exc:
        PoseSamples.from_csv(f)
    assert str(exc.value).startswith(str(f))
    assert "dydx" not in str(exc.value) and "infs or NaNs" not in str(exc.value)


def test_a_header_line_is_not_echoed(tmp_path):
    secret = "root:x:0:0:root:/root:/bin/bash"
    f = tmp_path / "passwd"
    f.write_text(secret + "\n")
    with pytest.raises(ValueError) as exc:
        PoseSamples.from_csv(f)
    assert secret not in str(exc.value) and "line 1" in str(exc.value)
    f.write_text(f"t,x,y,z,qx,qy,qz,qw,{secret}\n")
    with pytest.raises(ValueError, match="unknown column") as exc:
        PoseSamples.from_csv(f)
    assert secret not in str(exc.value)


def test_a_fifo_or_a_device_as_csv_is_not_a_regular_file(tmp_path):
    import os

    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    for f in (fifo, "/dev/zero"):
        with pytest.raises(ValueError, match="not a regular file"):
            PoseSamples.from_csv(f)


# ---------------------------------------------------------------- position_method (issue 30)
def _heave_step(step=0.010):
    """A 10 mm heave step in 10 Hz samples, 1 m high: z = 1 before t = 1 s, 1 + step after."""
    t = np.linspace(0.0, 2.0, 21)
    p = np.column_stack([np.zeros_like(t), np.zeros_like(t), 1.0 + np.where(t >= 1.0, step, 0)])
    return t, p, Rotation.identity(t.size)


def _step_csv(tmp_path, name="step.csv"):
    t, p, _ = _heave_step()
    rows = "".join(f"{t[i]:.17g},{p[i, 0]:.17g},{p[i, 1]:.17g},{p[i, 2]:.17g},0,0,0,1\n"
                   for i in range(t.size))
    return _csv(tmp_path, rows, name)


def _overshoot(path, step=0.010):
    """How far the heave leaves [1, 1 + step] between the knots, as a fraction of the step."""
    z = path(np.linspace(0.0, 2.0, 20001))[0][:, 2]
    return max(z.max() - (1.0 + step), 1.0 - z.min()) / step


def test_a_step_rings_with_cubic_and_not_with_pchip(tmp_path):
    f = _step_csv(tmp_path)
    # why pchip exists: the not-a-knot spline overshoots a 10 mm step by 1.08 mm each side
    assert 0.10 < _overshoot(PoseSamples.from_csv(f)) < 0.11
    assert _overshoot(PoseSamples.from_csv(f, position_method="pchip")) < 1e-3
    assert _overshoot(PoseSamples.from_csv(f, position_method="linear")) < 1e-3
    t, p, rot = _heave_step()
    assert _overshoot(PoseSamples(t, p, rot, position_method="pchip")) < 1e-3


@pytest.mark.parametrize("method", ["cubic", "pchip", "linear"])
def test_every_position_method_reproduces_the_knots_and_its_rate_is_its_derivative(method):
    t, p, rot = _samples()
    path = PoseSamples(t, p, rot, position_method=method)
    assert path.position_method == method
    np.testing.assert_allclose(path(t)[0], p, atol=1e-12)
    # inside each interval (linear's rate jumps at the knots): central differences, whose
    # error is h² |p'''| / 6 ≈ 1e-13 m/s plus rounding ≈ 1e-16 / 1e-6: 1e-8 covers both
    h = 1e-6
    for tq in np.concatenate([0.5 * (t[1:] + t[:-1]), 0.3 * t[1:] + 0.7 * t[:-1]]):
        fd = (path(tq + h)[0] - path(tq - h)[0]) / (2 * h)
        np.testing.assert_allclose(path(tq)[1], fd, rtol=0, atol=1e-8)


def test_pchip_and_linear_are_scipys_and_numpys_interpolants():
    from scipy.interpolate import PchipInterpolator

    t, p, rot = _samples()
    tq = np.linspace(t[0], t[-1], 301)
    P, V = PoseSamples(t, p, rot, position_method="pchip")(tq)
    ref = PchipInterpolator(t, p, axis=0)
    np.testing.assert_allclose(P, ref(tq), rtol=0, atol=1e-13)
    np.testing.assert_allclose(V, ref(tq, 1), rtol=0, atol=1e-11)
    P, V = PoseSamples(t, p, rot, position_method="linear")(tq)
    for d in range(3):
        np.testing.assert_allclose(P[:, d], np.interp(tq, t, p[:, d]), rtol=0, atol=1e-13)
    # piecewise linear: on each interval the rate is the chord's slope
    i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2)
    np.testing.assert_allclose(V, ((p[1:] - p[:-1]) / np.diff(t)[:, None])[i], rtol=0,
                               atol=1e-12)


@pytest.mark.parametrize("method", ["pchip", "linear"])
def test_the_compiled_tick_follows_the_same_reference_as_the_python_path(method):
    from stewart_dnn import Controller, Geometry
    from stewart_dnn.limits import LegSpeedLimit
    from stewart_dnn.plants import KinematicPlant
    from stewart_dnn.tasks import PoseTask

    from .instances import PythonRows as Rows  # the built-in task's rows, the Python path

    g = Geometry.paper()
    t = np.linspace(0.0, 0.06, 7)  # a 10 mm heave step at 30 ms, crossed by the ticks
    p = np.column_stack([np.zeros(7), np.zeros(7), g.home().position[2]
                         + np.where(t >= 0.03, 0.010, 0.0)])
    task = PoseTask(PoseSamples(t, p, np.repeat(g.home().rotation[None], 7, 0),
                                position_method=method), gain=20.0)
    fast = Controller(g, [task], [LegSpeedLimit(0.5)])
    slow = Controller(g, [Rows(task)], [LegSpeedLimit(0.5)])
    assert fast.compiled and not slow.compiled
    taus = []
    for ctrl in (fast, slow):
        plant = KinematicPlant(g, g.home())
        out = []
        for k in range(60):
            out.append(ctrl.step(k * 1e-3, plant.pose))
            plant.apply(out[-1], 1e-3)
        taus.append(out)
    assert np.ptp(np.asarray(taus[0])) > 1e-3  # the step moved the legs
    np.testing.assert_allclose(taus[0], taus[1], rtol=0, atol=1e-9)


def test_a_bad_position_method_is_refused_naming_the_valid_ones(tmp_path):
    t, p, rot = _samples()
    want = r"position_method: expected one of cubic, pchip, linear, got 'spline'"
    with pytest.raises(ValueError, match=want):
        PoseSamples(t, p, rot, position_method="spline")
    with pytest.raises(ValueError, match=want):
        PoseSamples.from_csv(_step_csv(tmp_path), position_method="spline")


def test_a_scenario_names_the_position_method_and_a_bad_one_exits_2(tmp_path, capsys):
    from stewart_dnn import Scenario, cli

    _step_csv(tmp_path)
    text = ('name = "step"\n[geometry]\npreset = "paper"\n[[tasks]]\nkind = "pose"\n'
            'gain = 20.0\n[tasks.path]\ntype = "samples"\nfile = "step.csv"\n'
            'position_method = "{}"\n[controller]\neta = 0.5\n'
            '[run]\nmode = "sampled"\nduration = 0.01\n')
    for method, ring in (("cubic", True), ("pchip", False), ("linear", False)):
        sc = Scenario.from_toml(text.format(method), base=tmp_path)
        assert (_overshoot(sc.tasks[0].path) > 0.1) == ring
    f = tmp_path / "bad.toml"
    f.write_text(text.format("spline"))
    assert cli.main(["simulate", str(f)]) == 2
    err = capsys.readouterr().err
    assert "position_method: expected one of cubic, pchip, linear, got 'spline'" in err
