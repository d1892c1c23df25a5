"""A controller cannot be poisoned (issue 17): a tick whose inputs are no pose is refused
("invalid_input"), a tick whose state turns non-finite is "failed"; either sends a zero
command, discards the warm state and warns once, and the next good tick is solved afresh.
Arrays of any layout and dtype are converted at the boundary without a compile."""

import types
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stewart_dnn import Controller, ControllerOptions, Geometry, KinematicPlant, Scenario
from stewart_dnn import _kernels as K
from stewart_dnn.bench import nrt_allocations
from stewart_dnn.cli.simulate import run_verdict
from stewart_dnn.controller import REACH_FACTOR, TICK_STATUS, reach_bound
from stewart_dnn.limits import LegSpeedLimit
from stewart_dnn.metrics import compute_metrics, metrics_from_acc
from stewart_dnn.pose import _ORTHO_TOL
from stewart_dnn.trajectories import Circle

P0 = np.array([0.04, 0.06, 1.05])


def _ctrl(**kw) -> Controller:
    # the reproducer of issue 17
    return Controller(Geometry.paper(), Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0),
                      [LegSpeedLimit(0.25)], solver="dnn", gain=50.0,
                      options=ControllerOptions.of(**kw))


def _fresh_tau(t: float, p=P0, R=None, **kw) -> np.ndarray:
    return _ctrl(**kw).step_arrays(t, p, np.eye(3) if R is None else R).copy()


def _glitch_then_recover(c: Controller, p_bad, R_bad, t_bad=0.001):
    """One good tick, the bad one, one good: the bad one's status and command, and the
    good tick after it against a fresh controller's at that tick."""
    c.step_arrays(0.000, P0, np.eye(3))
    assert c.last.status == "optimal"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tau = c.step_arrays(t_bad, p_bad, R_bad).copy()
    status = c.last.status
    assert c.state is not None and np.all(c.state == 0.0)  # the warm state discarded
    after = c.step_arrays(0.002, P0, np.eye(3)).copy()
    assert c.last.status == "optimal"
    np.testing.assert_allclose(after, _fresh_tau(0.002), rtol=0, atol=1e-12)
    return status, tau, caught


def test_statuses_agree_with_the_kernels():
    codes = [K.TICK_OPTIMAL, K.TICK_RELAXED, K.TICK_MAX_ITER, K.TICK_INVALID_INPUT,
             K.TICK_FAILED, K.TICK_APPROXIMATE, K.TICK_INACCURATE]
    assert [TICK_STATUS[c] for c in codes] == ["optimal", "relaxed", "max_iter",
                                               "invalid_input", "failed", "approximate",
                                               "inaccurate"]
    assert len(TICK_STATUS) == len(codes)


def test_the_reproducer_recovers():
    # main at 757257d: τ = 0 "optimal" at the glitch and at every tick after it
    status, tau, caught = _glitch_then_recover(_ctrl(), np.array([1e160, 0, 1.05]), np.eye(3))
    assert status == "invalid_input" and np.all(tau == 0.0)
    assert len(caught) == 1 and issubclass(caught[0].category, RuntimeWarning)
    msg = str(caught[0].message)
    assert "t = 0.001 s" in msg and "measured position" in msg and "base's origin" in msg
    assert "invalid_input" in msg


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e160, 1e154, -1e10])
def test_a_position_that_is_no_pose_is_refused(bad):
    status, tau, caught = _glitch_then_recover(_ctrl(), np.array([0.04, bad, 1.05]),
                                               np.eye(3))
    assert status == "invalid_input" and np.all(tau == 0.0) and len(caught) == 1
    what = "NaN or infinite" if not np.isfinite(bad) else "from the base's origin"
    assert what in str(caught[0].message)


_REFLECTED = np.diag([1.0, 1.0, -1.0])
_SHEARED = np.eye(3) + np.array([[0, 1e-3, 0], [0, 0, 0], [0, 0, 0]])
_NAN_R = np.eye(3)
_NAN_R[1, 1] = np.nan


@pytest.mark.parametrize("R,what", [(np.zeros((3, 3)), "not a rotation"),
                                    (_REFLECTED, "det R = -1"),
                                    (_SHEARED, "not a rotation"),
                                    (2.0 * np.eye(3), "not a rotation"),
                                    (_NAN_R, "NaN or infinite")])
def test_a_rotation_that_is_no_rotation_is_refused(R, what):
    status, tau, caught = _glitch_then_recover(_ctrl(), P0, R)
    assert status == "invalid_input" and np.all(tau == 0.0) and len(caught) == 1
    assert what in str(caught[0].message)


@pytest.mark.parametrize("t", [np.nan, np.inf, -np.inf])
def test_a_time_that_is_not_finite_is_refused(t):
    status, tau, caught = _glitch_then_recover(_ctrl(), P0, np.eye(3), t_bad=t)
    assert status == "invalid_input" and np.all(tau == 0.0)
    assert "not a finite time" in str(caught[0].message)


def test_wrong_shapes_and_types_stay_errors():
    c = _ctrl()
    with pytest.raises(ValueError, match="t: expected a time"):
        c.step_arrays("0.1", P0, np.eye(3))
    with pytest.raises(ValueError, match="position"):
        c.step_arrays(0.0, np.zeros(4), np.eye(3))
    with pytest.raises(ValueError, match="rotation"):
        c.step_arrays(0.0, P0, np.eye(2))


def test_the_guard_bounds_are_the_stated_ones():
    g = Geometry.paper()
    reach = (np.max(np.linalg.norm(g.base_points, axis=1))
             + np.max(np.linalg.norm(g.platform_points, axis=1)) + g.home_height)
    assert reach_bound(g) == pytest.approx(REACH_FACTOR * reach, rel=1e-15)
    # relative to the geometry's size: the same rig in millimetres, 1000× the bound
    mm = Geometry(g.base_points * 1e3, g.platform_points * 1e3, home_height=g.home_height * 1e3)
    assert reach_bound(mm) == pytest.approx(1e3 * reach_bound(g), rel=1e-12)
    bound = reach_bound(g)
    z = np.zeros(3)

    def guard(p, R):
        return K.input_guard(np.asarray(p, float), np.asarray(R, float), z, z, bound,
                             _ORTHO_TOL)

    assert guard([0, 0, bound * (1 - 1e-12)], np.eye(3)) == K.GUARD_OK
    assert guard([0, 0, bound * (1 + 1e-12)], np.eye(3)) == K.GUARD_FAR
    assert guard([0, 0, 1e300], np.eye(3)) == K.GUARD_FAR  # |p|² overflows: still "far"
    for eps, code in ((0.9 * _ORTHO_TOL, K.GUARD_OK), (1.1 * _ORTHO_TOL, K.GUARD_NOT_ROTATION)):
        R = np.eye(3)
        R[0, 0] = np.sqrt(1 + eps)  # (RᵀR)₀₀ − 1 = eps
        assert guard(P0, R) == code
    assert guard(P0, -np.eye(3)) == K.GUARD_NOT_ROTATION  # orthonormal, det −1
    assert K.input_guard(P0, np.eye(3), np.array([np.nan, 0, 0]), z, bound,
                         _ORTHO_TOL) == K.GUARD_REFERENCE


def test_a_corrupt_warm_state_fails_then_recovers():
    # NaN, infinite, or finite but absurd (beyond STATE_BOUND: a warm start whose products
    # overflow)
    for where, bad in ((3, np.nan), (slice(None), np.inf), (0, -np.inf), (slice(None), 1e200),
                       (4, -1e151)):
        c = _ctrl()
        c.step_arrays(0.000, P0, np.eye(3))
        c._v["x"][where] = bad  # a corrupted buffer (a stray write, a bit flip)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            tau = c.step_arrays(0.001, P0, np.eye(3)).copy()
        assert c.last.status == "failed" and np.all(tau == 0.0), (where, bad)
        assert len(caught) == 1 and "NaN or infinite" in str(caught[0].message)
        assert np.all(c._v["x"] == 0) and np.all(c._v["x_rel"] == 0)
        assert np.all(c._v["tick_state"] == 0)
        after = c.step_arrays(0.002, P0, np.eye(3)).copy()
        assert c.last.status == "optimal"
        np.testing.assert_allclose(after, _fresh_tau(0.002), rtol=0, atol=1e-12)


def test_the_warning_is_given_once_per_controller():
    c = _ctrl()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for i in range(5):
            c.step_arrays(i * 1e-3, np.array([np.nan, 0, 1.0]), np.eye(3))
            c.step_arrays(i * 1e-3, P0, np.zeros((3, 3)))
            c.step_arrays(i * 1e-3, P0, np.eye(3))
        c._v["x"][:] = np.inf
        c.step_arrays(0.01, P0, np.eye(3))
        assert c.last.status == "failed"  # reported, but no second warning
    assert len(caught) == 1
    # another controller warns again
    with pytest.warns(RuntimeWarning, match="measured rotation"):
        _ctrl().step_arrays(0.0, P0, np.zeros((3, 3)))


def test_the_first_tick_refused_does_not_fix_the_reference_rotation():
    # orientation_ref = the first measured rotation: a refused first tick does not set it
    R = Rotation.from_rotvec([0.0, 0.02, 0.01]).as_matrix()
    c = _ctrl(orientation_gain=1.0)
    with pytest.warns(RuntimeWarning):
        c.step_arrays(0.000, P0, 1.5 * R)
    assert c.state is None
    tau = c.step_arrays(0.001, P0, R)
    assert c.last.status == "optimal"
    np.testing.assert_allclose(tau, _fresh_tau(0.001, R=R, orientation_gain=1.0), rtol=0,
                               atol=1e-12)


@pytest.mark.parametrize("solver", ["exact", "pinv"])
def test_the_python_path_refuses_alike(solver):
    c = Controller(Geometry.paper(), Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0),
                   [LegSpeedLimit(0.25)], solver=solver, gain=50.0)
    good = c.step_arrays(0.0, P0, np.eye(3)).copy()
    with pytest.warns(RuntimeWarning, match="invalid_input"):
        tau = c.step_arrays(0.001, np.array([1e160, 0, 1.05]), np.eye(3))
    assert c.last.status == "invalid_input" and np.all(tau == 0.0)
    assert np.isnan(c.last.gap_to_exact) and np.isnan(c.last.cond)
    again = c.step_arrays(0.0, P0, np.eye(3))
    assert c.last.status != "invalid_input"
    np.testing.assert_array_equal(again, good)


def test_any_layout_and_dtype_is_converted_without_a_compile():
    R = Rotation.from_rotvec([0.01, -0.02, 0.03]).as_matrix()
    p = P0 + 0.001
    c = _ctrl()
    c.step_arrays(0.0, p, R)  # compiled (or loaded) for C float64
    ref = _ctrl()
    ref.step_arrays(0.0, p, R)
    p_ro, R_ro = p.copy(), R.copy()  # read-only, as a Pose's arrays are
    p_ro.flags.writeable = R_ro.flags.writeable = False
    c.step_arrays(0.0005, p_ro, R_ro)  # both read-only: the other compiled tick (loaded)
    ref.step_arrays(0.0005, p_ro, R_ro)
    before = len(K.controller_tick_packed.signatures)
    wide = np.zeros((3, 6))
    wide[:, ::2] = R
    cols = np.zeros((3, 2))
    cols[:, 0] = p
    R32 = R.astype(np.float32)
    for i, (pp, RR, RC) in enumerate([(p, np.asfortranarray(R), R), (p, wide[:, ::2], R),
                                      (cols[:, 0], R, R), (p, R32, R32.astype(np.float64)),
                                      (p.astype(np.float32), R, R), (list(p), R.tolist(), R),
                                      (p_ro, R, R), (p, R_ro, R), (p_ro, R_ro, R)]):
        t = (i + 1) * 1e-3
        tau = c.step_arrays(t, pp, RR).copy()
        pc = np.array(pp, dtype=np.float32).astype(np.float64) if i == 4 else p
        np.testing.assert_array_equal(tau, ref.step_arrays(t, pc, RC), err_msg=str(i))
        assert c.last.status == "optimal"
    assert len(K.controller_tick_packed.signatures) == before


# ------------------------------------------------------------------ the compiled loop
_SAMPLED = Scenario.load("circle").with_overrides(mode="sampled", solver="dnn", gain=50.0)


def _loop(sc: Scenario, faults, T: int, corrupt_at: int | None = None,
          corrupt_value: float = np.nan):
    """The compiled loop of ``simulate`` on ``sc`` for ``T`` ticks, with fault rows
    ``faults`` (FAULT_*), recording every tick; with ``corrupt_at``, the network state is
    overwritten with ``corrupt_value`` before that tick (the loop run in two chunks)."""
    ctrl = sc.controller().packed
    ws, iw = ctrl.ws.copy(), ctrl.iw.copy()
    plant = KinematicPlant(sc.geometry, sc.initial_pose).packed.copy()
    f = np.array(faults, dtype=float).reshape(-1, K.FAULT_SIZE) if faults else \
        np.full((1, K.FAULT_SIZE), -1.0)
    dt = 1.0 / sc.rate
    ts = np.arange(T) * dt
    traj = np.empty((T, 6))
    traj[:, :3], traj[:, 3:] = sc.trajectory(ts)
    rec = np.zeros((T, K.REC_X + 9 + ctrl.k))
    acc = np.zeros(K.ACC_SIZE)
    x = K.segment_views(ws, iw)["x"]
    cuts = [0, T] if corrupt_at is None else [0, corrupt_at, T]
    for i0, i1 in zip(cuts[:-1], cuts[1:], strict=False):
        if i0 == corrupt_at:
            x[:] = corrupt_value
        st, done = K.sampled_loop(ws, iw, plant, f, dt, traj[i0:i1], i0, T, rec[i0:i1], acc,
                                  True)
        assert st == K.RUN_OK and done == i1 - i0
    return rec, acc


def _col(rec, field):
    col, shape = K.REC_FIELDS[field]
    return rec[:, col:col + int(np.prod(shape))]


def test_the_compiled_loop_recovers_from_glitches_and_equals_the_python_ticks():
    sc = _SAMPLED
    T = 500
    glitches = {100: 1e160, 200: np.nan, 300: -np.inf}
    rec, acc = _loop(sc, [(i, K.FAULT_GLITCH, v) for i, v in glitches.items()], T)
    status = _col(rec, "out")[:, K.O_STATUS]
    bad = np.flatnonzero(status == K.TICK_INVALID_INPUT)
    assert bad.tolist() == sorted(glitches)
    assert np.all(_col(rec, "tau")[bad] == 0.0)
    assert np.all(status[bad + 1] == K.TICK_OPTIMAL)
    assert acc[K.ACC_INVALID_INPUT] == 3 and acc[K.ACC_FAILED] == 0
    m = metrics_from_acc(sc, acc, 0.0)
    assert (m["invalid_input_ticks"], m["failed_ticks"]) == (3, 0)
    assert m["max_error_m"] < 0.01  # the errors are the plant's, not the glitch's
    # the same ticks through step_arrays and the plant, the glitches injected alike
    ctrl = sc.controller()
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    pose = plant.pose
    taus = []
    with pytest.warns(RuntimeWarning):
        for i in range(T):
            p = np.full(3, glitches[i]) if i in glitches else np.array(pose.position)
            taus.append(ctrl.step_arrays(i / sc.rate, p, np.array(pose.rotation)).copy())
            if i < T - 1:
                pose = plant.apply(taus[-1], 1.0 / sc.rate)
    np.testing.assert_allclose(np.array(taus), _col(rec, "tau"), rtol=0, atol=1e-12)
    # a glitch costs one tick of path (the legs hold), which the feedback K then recovers:
    # e^(−K·0.2 s) of 0.2 mm, 200 ticks after the last one
    clean, _ = _loop(sc, [], T)
    P, _ = sc.trajectory(np.arange(T) / sc.rate)
    err, err_clean = (np.linalg.norm(_col(r, "p") - P, axis=1) for r in (rec, clean))
    assert err[101] - err_clean[101] > 1e-4  # the lost tick
    assert abs(err[-1] - err_clean[-1]) < 1e-7


def test_the_compiled_loop_recovers_from_a_corrupt_state():
    sc = _SAMPLED
    rec, acc = _loop(sc, [], 200, corrupt_at=120)
    status = _col(rec, "out")[:, K.O_STATUS]
    assert np.flatnonzero(status != K.TICK_OPTIMAL).tolist() == [120]
    assert status[120] == K.TICK_FAILED and np.all(_col(rec, "tau")[120] == 0.0)
    assert acc[K.ACC_FAILED] == 1
    assert np.all(np.isfinite(rec))


def test_glitch_ticks_allocate_nothing():
    sc = _SAMPLED

    def run(T):
        return lambda: _loop(sc, [(i, K.FAULT_GLITCH, np.nan) for i in range(5, T, 10)], T)

    run(50)()  # compile
    a, b = nrt_allocations(run(100)), nrt_allocations(run(200))
    if a is None:
        pytest.skip("this numba cannot count its allocations")
    assert b - a == 0  # set-up cancels; 10 more glitch ticks and 90 good ones: nothing


# ------------------------------------------------------------------ what reads statuses
def test_metrics_and_the_run_verdict_count_refused_and_failed_ticks(capsys):
    sc = Scenario.load("circle")
    n = 6
    st = np.array([0, 3, 0, 4, 3, 1], dtype=float)
    series = {"t": np.arange(n) * 1e-3, "error": np.zeros((n, 3)), "tau": np.zeros((n, 6)),
              "tau_solver": np.zeros((n, 6)), "objective": np.zeros(n), "status": st,
              "task_residual": np.zeros(n), "cond": np.ones(n)}
    m = compute_metrics(sc, series, 0.0, {})
    assert (m["invalid_input_ticks"], m["failed_ticks"], m["relaxed_ticks"]) == (2, 1, 1)
    res = types.SimpleNamespace(status="ok", series={}, metrics={"invalid_input_ticks": 2,
                                                                 "failed_ticks": 1})
    assert run_verdict(res, strict=True) == 3
    err = capsys.readouterr().err
    assert "2 ticks refused" in err and "1 ticks failed" in err


# ------------------------------------------------------------------ scripts/soak.py
@pytest.fixture(scope="module")
def soak_script():
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "soak", Path(__file__).resolve().parents[1] / "scripts" / "soak.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_soak_recovers_after_every_glitch(soak_script):
    r = soak_script.soak(4000, blocks=2, orientation_gain=1.0, glitch_every=400,
                         log=lambda msg: None, time_check=False)
    # ten glitches, the ten attacks in turn (each once)
    assert r["glitches"] == 10 and r["checked"] == r["recovered"] == 10, r["wrong"]
    # 10 attacks, one each: 7 refused, 2 failed (NaN, 1e200), 1 reset (1e20: "max_iter")
    assert (r["invalid_input_ticks"], r["failed_ticks"], r["unexpected_bad_ticks"]) == (7, 2, 0)
    assert r["ok"] and 0 < r["max_state"] < 1e6


def test_soak_is_not_ok_when_every_tick_is_refused(soak_script):
    # issue 17: `--noise 1e160` printed "ok" while every command was a silent zero
    with pytest.warns(RuntimeWarning, match="from the base's origin"):
        r = soak_script.soak(200, noise=1e160, blocks=1, log=lambda msg: None,
                             time_check=False)
    assert not r["ok"] and r["unexpected_bad_ticks"] == r["invalid_input_ticks"] == 200


@pytest.mark.parametrize("argv", [["--noise", "nan"], ["--noise", "-1"],
                                  ["--orientation-gain", "nan"], ["--ticks", "-5"],
                                  ["--ticks", "1.5"], ["--glitch-every", "0"]])
def test_soak_refuses_bad_arguments(soak_script, argv, capsys):
    with pytest.raises(SystemExit) as exc:
        soak_script.main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2 and f"argument {argv[0]}: expected a " in err, err


def test_a_time_or_array_beyond_float_is_a_value_error():
    # issue 27: step_arrays(10**400, ...) raised OverflowError (documented: ValueError)
    c = _ctrl()
    with pytest.raises(ValueError, match="t: expected a time"):
        c.step_arrays(10**400, P0, np.eye(3))
    with pytest.raises(ValueError, match="position"):
        c.step_arrays(0.0, [10**400, 0, 1], np.eye(3))


@pytest.mark.parametrize("bad", [1e8, 1e20, 1e149])
def test_an_implausible_warm_state_below_the_bound_is_reset(bad):
    # issue 27: a warm state of 1e8 … 1e149 (below STATE_BOUND) ran every later tick out of
    # steps; it cannot be an answer of this QP (far beyond ρ‖α‖₂): reset, and said so
    c = _ctrl()
    c.step_arrays(0.000, P0, np.eye(3))
    c._v["x"][:] = bad
    c.step_arrays(0.001, P0, np.eye(3))
    first = c.last
    assert first.status == "max_iter" and first.state_reset
    assert np.all(np.abs(first.tau) <= 0.25)  # the relaxed answer, clipped: inside the box
    assert np.all(c._v["x"] == 0) and np.all(c._v["x_rel"] == 0)
    tau = c.step_arrays(0.002, P0, np.eye(3)).copy()
    assert c.last.status == "optimal" and not c.last.state_reset
    np.testing.assert_array_equal(tau, _fresh_tau(0.002))  # as a fresh controller's tick
    for t in (0.003, 0.004):
        c.step_arrays(t, P0, np.eye(3))
        assert c.last.status == "optimal" and not c.last.state_reset


def test_a_plausible_state_out_of_steps_is_kept():
    # the reset is for states no answer has: a tick merely out of steps goes on from it
    c = _ctrl(max_iter=3)
    for i in range(5):
        c.step_arrays(0.001 * i, P0, np.eye(3))
        assert c.last.status == "max_iter" and not c.last.state_reset
    assert np.any(c._v["x"] != 0)


def test_the_compiled_loop_counts_state_resets():
    sc = _SAMPLED
    rec, acc = _loop(sc, [], 200, corrupt_at=120, corrupt_value=1e20)
    out = _col(rec, "out")
    assert out[120, K.O_STATUS] == K.TICK_MAX_ITER and out[120, K.O_RESET] == 1.0
    assert np.flatnonzero(out[:, K.O_RESET]).tolist() == [120]
    assert acc[K.ACC_STATE_RESETS] == 1
    assert np.all(out[121:, K.O_STATUS] == K.TICK_OPTIMAL)
