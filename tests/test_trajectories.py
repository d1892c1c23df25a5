import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stewart_dnn.trajectories import Circle, FromFunction, FromSamples, Infinity, Square


def fd_velocity(traj, t, h=1e-6):
    return (traj.position(t + h) - traj.position(t - h)) / (2 * h)


def local(traj, p, tilt_deg):
    R = Rotation.from_euler("x", tilt_deg, degrees=True).as_matrix()
    return (p - traj.center) @ R


@pytest.mark.parametrize("traj", [
    Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0),
    Infinity([-0.04, 0.06, 1.05], 0.15, 45, 4.0),
])
def test_velocity_is_derivative_and_vectorised(traj):
    t = np.linspace(0.01, 3.9, 50)
    p, v = traj(t)
    assert p.shape == (50, 3) and v.shape == (50, 3)
    np.testing.assert_allclose(v, fd_velocity(traj, t), atol=1e-8)
    p0, v0 = traj(0.7)
    assert p0.shape == (3,) and v0.shape == (3,)
    np.testing.assert_array_equal(p0, traj(np.array([0.7]))[0][0])


def test_circle_geometry():
    c = Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0)
    t = np.linspace(0, 2, 101)
    q = local(c, c.position(t), 45)
    np.testing.assert_allclose(np.linalg.norm(q[:, :2], axis=1), 0.08, atol=1e-15)
    np.testing.assert_allclose(q[:, 2], 0, atol=1e-15)
    np.testing.assert_allclose(c.position(0.0), [0.04, 0.06, 1.05], atol=1e-15)
    np.testing.assert_allclose(c.position(2.0), c.position(0.0), atol=1e-15)  # one lap in 2 s
    np.testing.assert_allclose(np.linalg.norm(c.velocity(t), axis=1), 2 * np.pi * 0.08 / 2)


def test_infinity_is_gerono_lemniscate():
    inf = Infinity([-0.04, 0.06, 1.05], 0.15, 45, 4.0)
    q = local(inf, inf.position(np.linspace(0, 4, 401)), 45)
    x, y = q[:, 0], q[:, 1]
    np.testing.assert_allclose(x**4, 0.15**2 * (x**2 - y**2), atol=1e-15)
    np.testing.assert_allclose(q[:, 2], 0, atol=1e-15)
    assert np.max(np.abs(x)) == pytest.approx(0.15, abs=1e-6)


def test_square_corners_and_speed():
    sq = Square([0.15, 0.075, 0.74], 0.08, 60, 0.3)
    corners = [local(sq, sq.position(t), 60)[:2] for t in (0, 0.3, 0.6, 0.9, 1.2)]
    np.testing.assert_allclose(corners, [[0.04, 0.04], [-0.04, 0.04], [-0.04, -0.04],
                                         [0.04, -0.04], [0.04, 0.04]], atol=1e-12)
    t = np.linspace(0, 2, 1001)
    np.testing.assert_allclose(np.linalg.norm(sq.velocity(t), axis=1), 0.08 / 0.3)
    # Counter-clockwise in the tilted plane: the local z of p × v is positive.
    q, dq = local(sq, sq.position(t), 60), sq.velocity(t) @ Rotation.from_euler(
        "x", 60, degrees=True).as_matrix()
    assert np.all(q[:, 0] * dq[:, 1] - q[:, 1] * dq[:, 0] > 0)
    # Velocity switches at the corners: just before and after 0.3 s differ by 90°.
    v1, v2 = sq.velocity(0.3 - 1e-9), sq.velocity(0.3 + 1e-9)
    assert abs(v1 @ v2) < 1e-12


def test_from_function_and_samples():
    c = Circle([0, 0, 1], 0.1, 30, 1.0)
    f = FromFunction(lambda t: c(t))
    t = np.linspace(0, 1, 7)
    np.testing.assert_allclose(f(t)[0], c(t)[0])
    ts = np.linspace(0, 1, 401)
    s = FromSamples(ts, c.position(ts))
    tq = np.linspace(0.05, 0.95, 37)
    np.testing.assert_allclose(s(tq)[0], c(tq)[0], atol=1e-8)
    np.testing.assert_allclose(s(tq)[1], c(tq)[1], atol=1e-5)
    assert np.all(s.velocity(np.array([1.5])) == 0)


@pytest.mark.parametrize("make, match", [
    (lambda: Circle([0, 0], 0.1), "center"),
    (lambda: Circle([0, 0, 1], -0.1), "radius"),
    (lambda: Infinity([0, 0, 1], 0.1, period=0), "period"),
    (lambda: Square([0, 0, 1], 0.1, edge_time=np.nan), "edge_time"),
    (lambda: FromSamples([0, 0], np.zeros((2, 3))), "increasing"),
    (lambda: FromSamples([0, 1], np.zeros((3, 3))), "p: expected shape"),
])
def test_invalid_trajectories(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_invalid_time():
    with pytest.raises(ValueError, match="t: contains NaN"):
        Circle([0, 0, 1], 0.1)(np.nan)


def _formula(kind, c, size, tilt, T, t):
    """The paths of Sec. VII written out independently of the package."""
    R = Rotation.from_euler("x", tilt, degrees=True).as_matrix()
    t = np.maximum(t, 0.0)
    if kind == "square":
        h = size / 2
        corners = np.array([[h, h], [-h, h], [-h, -h], [h, -h]])
        k = np.floor(t / T)
        i = k.astype(int) % 4
        a, b = corners[i], corners[(i + 1) % 4]
        xy = a + (t / T - k)[:, None] * (b - a)
        dxy = (b - a) / T
    else:
        w = 2 * np.pi / T
        s = w * t
        if kind == "circle":
            xy = size * np.column_stack([np.cos(s), np.sin(s)])
            dxy = w * size * np.column_stack([-np.sin(s), np.cos(s)])
        else:
            xy = size * np.column_stack([np.sin(s), np.sin(s) * np.cos(s)])
            dxy = w * size * np.column_stack([np.cos(s), np.cos(2 * s)])
    z = np.zeros((len(t), 1))
    return c + np.hstack([xy, z]) @ R.T, np.hstack([dxy, z]) @ R.T


@pytest.mark.parametrize("kind, cls", [("circle", Circle), ("infinity", Infinity),
                                       ("square", Square)])
def test_builtin_paths_match_their_formulas(kind, cls):
    rng = np.random.default_rng(3)
    c, size, tilt, T = rng.normal(size=3), 0.13, 37.0, 0.7
    traj = cls(c, size, tilt, T)
    ts = np.concatenate([[-0.5, 0.0], rng.uniform(0, 9, 300)])
    p, v = traj(ts)
    p_ref, v_ref = _formula(kind, c, size, tilt, T, ts)
    np.testing.assert_allclose(p, p_ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-14)


def test_builtin_trajectories_are_read_only():
    circle = Circle([0, 0, 1], 0.1)
    with pytest.raises(AttributeError, match="read-only"):
        circle.radius = 0.2
    with pytest.raises(ValueError):
        circle.center[0] = 1.0
    np.testing.assert_array_equal(circle.position(0.0), [0.1, 0, 1])


@pytest.mark.parametrize("traj", [Circle([0.1, 0, 1], 0.2, 30, 1.5),
                                  Infinity([0, 0.1, 1], 0.1, 45, 3.0),
                                  Square([0, 0, 1], 0.1, 60, 0.3)])
def test_builtin_paths_survive_pickle_and_copies_read_only(traj):
    import copy
    import pickle

    ts = np.linspace(0, 2, 51)
    for other in (pickle.loads(pickle.dumps(traj)), copy.deepcopy(traj), copy.copy(traj)):
        assert type(other) is type(traj)
        np.testing.assert_array_equal(other(ts)[0], traj(ts)[0])
        np.testing.assert_array_equal(other(ts)[1], traj(ts)[1])
        with pytest.raises(ValueError):
            other.center[0] = 5.0
        with pytest.raises(AttributeError):
            del other.center


def test_the_compiled_tick_evaluates_a_builtin_curve_itself_unless_overridden():
    from stewart_dnn._kernels import TRAJ_CIRCLE
    from stewart_dnn.paths import path_code
    from stewart_dnn.trajectories import as_times, curve_code

    c = Circle([0.0, 0.0, 1.0], 0.05, 0.0, 2.0)
    code = curve_code(c)
    assert code is not None and code[0] == TRAJ_CIRCLE and code is path_code(c)

    class Slower(Circle):  # evaluates itself differently: a Python path
        def _eval(self, t):
            return super()._eval(t)

    assert curve_code(Slower([0.0, 0.0, 1.0], 0.05)) is None
    samples = FromSamples([0.0, 1.0], np.zeros((2, 3)))
    assert curve_code(samples) is None and path_code(samples) is not None  # a task's path
    assert curve_code(FromFunction(lambda t: (np.zeros(3), np.zeros(3)))) is None
    ts, scalar = as_times(0.5)
    assert scalar and ts.shape == (1,)
    with pytest.raises(ValueError, match="t: expected a number or a 1-D array"):
        as_times(np.zeros((2, 2)))


def test_the_tilt_matrix_is_scipy_s_to_the_bit():
    """The built-in paths' R_x(tilt) is computed without scipy (a short run's start-up)
    and must stay scipy's own, bit for bit (signed zeros included): the paper's answers
    depend on it."""
    from stewart_dnn.trajectories import _x_rotation

    rng = np.random.default_rng(7)
    for tilt in np.r_[0.0, -0.0, 30.0, -30.0, 90.0, 180.0, -180.0, 720.0,
                      rng.uniform(-400.0, 400.0, 2000)]:
        ref = Rotation.from_euler("x", tilt, degrees=True).as_matrix()
        assert _x_rotation(float(tilt)).tobytes() == ref.tobytes(), tilt
