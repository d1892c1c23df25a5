"""`stewart-dnn view` and `live` in a real browser: headless Chromium (Debian's, driven by
playwright) loads the page, its WebGL canvas draws the platform, the page's controls reach
the server (the time slider moves the drawn pose; in `live` a slider changes the
controller's η and a moved target moves the platform)."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest

from stewart_dnn import simulate


def test_the_package_and_the_other_commands_do_not_import_viser():
    code = ("import sys, stewart_dnn, stewart_dnn.cli, stewart_dnn.run, "
            "stewart_dnn.animate; stewart_dnn.cli.build_parser(); "
            "print('viser' in sys.modules, 'playwright' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.split() == ["False", "False"]


def test_leg_endpoints_are_the_joints_of_the_pose(paper):
    from stewart_dnn import Pose, leg_lengths
    from stewart_dnn.view.scene import leg_endpoints

    pose = Pose.from_euler([2, -1, 5], position=[0.02, -0.01, 1.05], degrees=True)
    a, b = leg_endpoints(paper, pose.position, pose.rotation)
    assert np.array_equal(a, paper.base_points)
    np.testing.assert_allclose(b, pose.position + paper.platform_points @ pose.rotation.T,
                               atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(b - a, axis=1), leg_lengths(paper, pose),
                               atol=1e-15)


def test_view_and_live_refuse_bad_input_before_serving(tmp_path, capsys):
    from stewart_dnn.cli import main

    assert main(["view", str(tmp_path / "nothing")]) == 2
    assert "no such run directory" in capsys.readouterr().err
    assert main(["view", str(tmp_path)]) == 2  # a directory, but no saved run
    assert "not a saved run" in capsys.readouterr().err
    assert main(["live", "no-such-scenario"]) == 2
    assert "no-such-scenario" in capsys.readouterr().err


# ---------------------------------------------------------------------- what live sets
def _controllers(gain=0.0, **kw):
    from stewart_dnn import Circle, Controller, ControllerOptions, Geometry, LegSpeedLimit

    g = Geometry.paper()
    return [Controller(g, Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0), [LegSpeedLimit(0.25)],
                       gain=gain, options=ControllerOptions.of(**kw)) for _ in range(2)]


def _run(ctrl, n: int = 300):
    from stewart_dnn import Geometry, KinematicPlant, Pose

    robot = KinematicPlant(Geometry.paper(), Pose([0.04, 0.06, 1.05], np.eye(3)))
    out = []
    for k in range(n):
        pose = robot.pose
        tau = ctrl.step_arrays(k * 1e-3, pose.position, pose.rotation)
        assert ctrl.last_status == ctrl.last.status
        out.append(tau.copy())
        robot.apply(tau, 1e-3)
    return np.array(out)


def test_set_gain_is_the_gain_given_at_construction():
    built, changed = _controllers(gain=20.0)[0], _controllers(gain=50.0)[1]
    changed.set_gain(20.0)
    assert changed.gain == 20.0
    assert np.array_equal(_run(built), _run(changed))
    with pytest.raises(ValueError, match="gain"):
        changed.set_gain(-1.0)


def test_set_orientation_gain_is_the_gain_and_reference_given_at_construction():
    from scipy.spatial.transform import Rotation

    R = Rotation.from_euler("xyz", [3, -2, 4], degrees=True).as_matrix()
    built = _controllers(gain=50.0, orientation_gain=5.0, orientation_ref=R)[0]
    changed = _controllers(gain=50.0)[1]
    changed.set_orientation_gain(5.0, R)
    assert changed.orientation_gain == 5.0
    assert np.array_equal(_run(built), _run(changed))
    with pytest.raises(ValueError, match="orientation_gain"):
        changed.set_orientation_gain(float("nan"))
    with pytest.raises(ValueError):
        changed.set_orientation_gain(1.0, np.ones((3, 3)))  # no rotation


def _live(kind: str, scenario: str = "circle"):
    from stewart_dnn.view.live import LiveLoop
    from stewart_dnn.view.process import LiveProcess

    # the process at normal priority: these tests are about the hand-overs, not the jitter
    return (LiveLoop(scenario) if kind == "thread"
            else LiveProcess(scenario, priority="normal")).start()


@pytest.mark.parametrize("kind", ["thread", "process"])
def test_live_loop_applies_the_pages_commands_between_ticks(kind):
    loop = _live(kind)
    try:
        _until(lambda: loop.latest.tick > 0, what="the first snapshot")
        p0 = loop.latest.position.copy()
        assert loop.latest.box.tolist() == [0.25] * 6
        loop.set_eta(0.1)
        loop.set_gain(20.0)
        loop.set_orientation_gain(2.0)
        loop.lock_leg(3)
        _until(lambda: loop.latest.locked == (3,), what="the lock")
        # the controller's bounds, read in the loop (its own process for "process")
        assert loop.latest.box.tolist() == [0.1, 0.1, 0.1, 0.0, 0.1, 0.1]
        assert (loop.latest.gain, loop.latest.orientation_gain) == (20.0, 2.0)
        assert (loop.latest.eta, loop.latest.gain) == (0.1, 20.0)
        loop.lock_leg(3, False)
        _until(lambda: loop.latest.box.tolist() == [0.1] * 6, what="the unlock")
        loop.move_target(p0 + [0.0, 0.0, 0.02])
        _until(lambda: loop.latest.position[2] > p0[2] + 0.019, what="the platform following")
        loop.reset()
        _until(lambda: np.allclose(loop.latest.target, p0), what="the reset")
        assert loop.error is None and loop.fault is None
        assert loop.ticks >= loop.latest.tick > 0 and len(loop.periods(0)) > 0
    finally:
        loop.stop()


@pytest.mark.parametrize("kind", ["thread", "process"])
def test_live_commands_are_checked_where_the_page_calls_them(kind):
    loop = _live(kind)
    try:
        for bad in (lambda: loop.set_eta(float("nan")), lambda: loop.set_gain(-1.0),
                    lambda: loop.move_target([0.0, float("inf"), 1.0]),
                    lambda: loop.move_target([0.0, 0.0, 1.0], np.ones((3, 3))),
                    lambda: loop.lock_leg(6)):
            with pytest.raises(ValueError):
                bad()
        tick = loop.latest.tick
        _until(lambda: loop.latest.tick > tick + 100, what="the loop running on")
        assert loop.error is None and loop.fault is None
    finally:
        loop.stop()


def test_live_process_says_why_it_cannot_start_and_stops_with_the_page():
    from stewart_dnn.errors import ScenarioError, StewartDnnError
    from stewart_dnn.view.process import LiveProcess, raise_priority

    with pytest.raises(ScenarioError):  # read in the caller's process, before any process
        LiveProcess("no-such-scenario")
    with pytest.raises(ValueError, match="priority"):
        LiveProcess("circle", priority="urgent")
    with pytest.raises(ValueError, match="priority"):
        raise_priority("urgent")
    loop = LiveProcess("circle").start()
    try:
        assert loop.priority in ("realtime (SCHED_FIFO 50)", "high (nice -10)", "normal")
        _until(lambda: loop.ticks > 10, what="the loop's first ticks")
        # the page's process gone: its end of the pipe closes, and the loop stops
        loop._commands.close()
        _until(lambda: not loop._process.is_alive(), what="the loop stopping")
        assert loop._process.exitcode == 0
        assert isinstance(loop.error, StewartDnnError)  # not stopped by stop(): said
        assert "exited" in str(loop.error)
    finally:
        loop.stop()  # also after a failed assertion: no loop left running
    assert not loop._process.is_alive()


# ---------------------------------------------------------------------- the browser
def _until(cond, timeout_s: float = 30.0, what: str = "the condition") -> None:
    end = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"{what}: not within {timeout_s:g} s")
        time.sleep(0.05)


@pytest.fixture(scope="module")
def chromium():
    pytest.importorskip("viser", reason="the 'view' extra is not installed (viser)")
    pytest.importorskip("playwright.sync_api",
                        reason="the 'view' extra is not installed (playwright)")
    from stewart_dnn.view import browser

    if browser.chromium_path() is None:
        pytest.skip("no Chromium to drive (apt-get install chromium; .ci/run does)")
    with browser.browser() as b:
        yield b


@pytest.fixture(scope="module")
def circle_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("circle")
    simulate("circle", mode="sampled", compare_exact="off").save(d)
    return d


@pytest.fixture
def view_server(circle_run):
    from stewart_dnn.view.run import serve_run

    server, page = serve_run(circle_run, port=0, block=False)
    try:
        yield server, page
    finally:
        page.close()
        server.stop()


@pytest.mark.slow
def test_view_draws_the_platform_and_its_time_slider_moves_it(chromium, view_server):
    from stewart_dnn.view import browser

    server, view = view_server
    tab = browser.open_page(chromium, server.stewart_guard.url)
    try:
        browser.dismiss_notices(tab)
        browser.wait_for_platform(tab)
        before = browser.canvas_pixels(tab)
        assert view.index == 0
        drawn0 = view.drawn.copy()
        # the slider is the page's first; End moves it to the last sample
        thumb = tab.locator('[role="slider"]').first
        thumb.focus()
        thumb.press("End")
        _until(lambda: view.index == view.n - 1, what="the slider's move reaching the server")
        assert not np.allclose(view.drawn, drawn0)  # the drawn joints moved (server side)
        _until(lambda: np.count_nonzero(np.any(browser.canvas_pixels(tab) != before,
                                               axis=-1)) > 200,
               what="the drawn pose changing on the canvas")
        assert browser.platform_pixels(browser.canvas_pixels(tab)) >= 500
    finally:
        tab.close()


@pytest.fixture
def live_server():
    from stewart_dnn.view.serve import serve_live

    server, page = serve_live("circle", port=0, block=False)
    try:
        yield server, page
    finally:
        page.close()
        server.stop()


def _screen_point(client, point: np.ndarray, width: int, height: int) -> tuple[float, float]:
    """Where the browser's camera (as the client reported it) draws ``point``."""
    cam = client.camera
    pos, at = np.asarray(cam.position), np.asarray(cam.look_at)
    f = (at - pos) / np.linalg.norm(at - pos)
    right = np.cross(f, np.asarray(cam.up_direction))
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    v = np.asarray(point) - pos
    half = np.tan(float(cam.fov) / 2.0)
    x = np.dot(v, right) / (np.dot(v, f) * half * width / height)
    y = np.dot(v, up) / (np.dot(v, f) * half)
    return (x + 1.0) / 2.0 * width, (1.0 - y) / 2.0 * height


@pytest.mark.slow
def test_live_slider_reaches_the_controller_and_a_dragged_target_moves_the_platform(
        chromium, live_server):
    from stewart_dnn.view import browser

    server, live = live_server
    loop = live.loop
    tab = browser.open_page(chromium, server.stewart_guard.url)
    try:
        browser.dismiss_notices(tab)
        browser.wait_for_platform(tab)
        assert loop.error is None and loop.ticks > 0
        # η: the page's first slider, five steps of 0.01 m/s down
        assert np.all(loop.latest.box == 0.25)
        thumb = tab.locator('[role="slider"]').first
        thumb.focus()
        for _ in range(5):
            thumb.press("ArrowLeft")
        _until(lambda: np.allclose(loop.latest.box, 0.20),
               what="the η slider reaching the controller")
        # drag the gizmo's z arrow upwards on the screen
        _until(lambda: len(server.get_clients()) > 0, what="the page's connection")
        client = next(iter(server.get_clients().values()))
        _until(lambda: client.camera.fov > 0, what="the browser's camera")
        p0 = loop.latest.position.copy()
        arrow = p0 + np.array([0.0, 0.0, 0.2 * float(loop.geometry.size)])
        x, y = _screen_point(client, arrow, browser.VIEWPORT["width"],
                             browser.VIEWPORT["height"])
        tab.mouse.move(x, y)
        tab.mouse.down()
        for k in range(1, 11):
            tab.mouse.move(x, y - 4.0 * k)
            time.sleep(0.03)
        tab.mouse.up()
        _until(lambda: loop.latest.target[2] > p0[2] + 1e-3,
               what="the dragged gizmo moving the target")
        assert np.allclose(loop.latest.target[:2], p0[:2], atol=1e-6)  # along z only
        _until(lambda: loop.latest.position[2] > p0[2] + 1e-3,
               what="the platform following the target")
    finally:
        tab.close()


# ---------------------------------------------------------------------- rotary rigs, tools
@pytest.fixture(scope="module")
def viser_server():
    pytest.importorskip("viser", reason="the 'view' extra is not installed (viser)")
    from stewart_dnn.view._server import start_server

    server = start_server("127.0.0.1", 0)
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(scope="module")
def rotary_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("rotary")
    simulate("rotary", compare_exact="off").save(d)
    return d


@pytest.fixture(scope="module")
def pointing_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("pointing")
    simulate("pointing", compare_exact="off").save(d)
    return d


def test_a_rotary_run_is_drawn_as_cranks_and_rods_of_their_lengths(viser_server, rotary_run):
    from stewart_dnn.animate import load_run, speed_colours
    from stewart_dnn.kinematics import fk_tolerance
    from stewart_dnn.view.run import RunView

    run = load_run(rotary_run)
    g, s = run.geometry, run.series
    act = g.actuation
    view = RunView(viser_server, run)
    try:
        for i in (0, view.n // 3, view.n - 1):
            view.show(i)
            segs = view.scene.segments
            assert segs.shape == (12, 2, 3)  # six cranks, then six rods
            cranks, rods = segs[:6], segs[6:]
            np.testing.assert_allclose(cranks[:, 0], act.shaft_points, atol=1e-15)
            np.testing.assert_allclose(cranks[:, 1], act.crank_tips(s["r"][i]), atol=1e-15)
            np.testing.assert_allclose(np.linalg.norm(cranks[:, 1] - cranks[:, 0], axis=1),
                                       act.crank_length, atol=1e-15)
            assert np.array_equal(rods[:, 0], cranks[:, 1])  # a rod hangs from its crank
            np.testing.assert_allclose(rods[:, 1], s["p"][i] + g.platform_points
                                       @ view.rotations[i].T, atol=1e-15)
            # the plant's pose is the FK of its servo angles: the rods are their length
            # to its tolerance
            np.testing.assert_allclose(np.linalg.norm(rods[:, 1] - rods[:, 0], axis=1),
                                       act.rod_length, atol=fk_tolerance(g))
            # a crank and its rod in the leg's colour, |θ̇_i| / ω_max (η is ω_max here)
            rgb = (np.asarray(speed_colours(s["tau"][i], run.eta))[:, :3] * 255).astype(
                np.uint8)
            cols = np.asarray(view.scene.legs.colors)
            assert np.array_equal(cols[:6, 0], rgb) and np.array_equal(cols[6:, 1], rgb)
        assert view.scene.axis is None  # no tool: no tool axis
    finally:
        view.close()


def test_a_pointing_run_draws_its_tool_point_and_axis(viser_server, pointing_run):
    from stewart_dnn.animate import load_run
    from stewart_dnn.scenario import Scenario
    from stewart_dnn.view.run import RunView, run_tool
    from stewart_dnn.view.scene import PlatformScene, quaternion_wxyz, tool_of

    run = load_run(pointing_run)
    tool = run_tool(pointing_run, run)
    assert tool is not None
    offset, axis = tool
    assert offset.tolist() == [0.1, 0.0, 0.0] and axis.tolist() == [1.0, 0.0, 0.0]
    view = RunView(viser_server, run, tool)
    try:
        i = view.n - 1
        view.show(i)
        sc = view.scene
        assert sc.axis is not None
        np.testing.assert_allclose(sc.axis[0], offset)  # from the tool point, along a'
        direction = (sc.axis[1] - sc.axis[0]) / np.linalg.norm(sc.axis[1] - sc.axis[0])
        np.testing.assert_allclose(direction, axis, atol=1e-15)
        # drawn in the platform's frame, posed as the run's sample: in the base frame the
        # axis is R a' from p + R e', kept towards the target as the run measured it
        # (axis_error_deg: the angle to the direction from the desired tool point p_d)
        np.testing.assert_allclose(sc.platform.wxyz, quaternion_wxyz(view.rotations[i]))
        np.testing.assert_allclose(sc.platform.position, run.series["p"][i])
        a_world = view.rotations[i] @ direction
        target = Scenario.load("pointing").tasks[0].target(run.series["t"][i])[0]
        u = target - run.series["p_d"][i]
        u /= np.linalg.norm(u)
        angle = np.degrees(np.arccos(np.clip(a_world @ u, -1.0, 1.0)))
        assert angle == pytest.approx(run.series["axis_error_deg"][i], abs=1e-9)
        assert angle < 0.1
    finally:
        view.close()
    # a pose task: its point, no axis (the platform's frame is drawn, as for every run)
    seat = tool_of(list(Scenario.load("motion_seat").tasks))
    assert seat is not None and seat[1] is None and not np.any(seat[0])
    assert tool_of([]) is None
    scene = PlatformScene(viser_server, Scenario.load("motion_seat").geometry, 0.5,
                          offset=seat[0])
    assert scene.axis is None


# ---------------------------------------------------------------------- live with tasks
@pytest.mark.parametrize("name, rotvec, tol_deg", [
    # a 5° turn of the pose task's R_d about x: the error decays as e^{−K_R t} (K_R = 20/s),
    # 5° e^{−10} = 2.3e-4° after 0.5 s; the bound slows the first ticks a little
    ("motion_seat", [np.radians(5.0), 0.0, 0.0], 1e-3),
    # a 10° turn about z of the pointing task's direction u_d = R_d a' (K_a = 20/s): 10°
    # e^{−10} = 4.5e-4° after 0.5 s, but its first ~0.1 s are relaxed (η = 0.3 m/s binds)
    ("pointing", [0.0, 0.0, np.radians(10.0)], 1e-2),
])
def test_live_gizmo_rotation_turns_the_platform_of_a_task_with_an_orientation(
        name, rotvec, tol_deg):
    from scipy.spatial.transform import Rotation

    from stewart_dnn.view.live import LiveLoop

    loop = LiveLoop(name)
    assert loop.steered == [0] and loop.controller.compiled
    loop.advance(100)
    R0, p0 = loop.pose0.rotation, loop.target0
    Rg = Rotation.from_rotvec(rotvec).as_matrix() @ R0
    loop.move_target(p0, Rg)  # what a rotated gizmo sends
    loop.advance(500)  # 0.5 s at 1 kHz
    pose = loop.plant.pose
    a = loop.scenario.tasks[0].axis if name == "pointing" else None
    if a is None:  # the whole rotation follows
        err = np.linalg.norm(Rotation.from_matrix(Rg @ pose.rotation.T).as_rotvec())
    else:  # the tool axis follows (the roll about it is free)
        err = np.arccos(np.clip((pose.rotation @ a) @ (Rg @ a), -1.0, 1.0))
    assert np.degrees(err) < tol_deg
    # the tool point stayed where the gizmo is (within 0.1 mm)
    assert np.linalg.norm(pose.position + pose.rotation @ loop.offset - p0) < 1e-4
    assert loop.latest.status == "optimal" and loop.error is None and loop.fault is None
    # a moved gizmo moves the tool point; reset puts every reference back
    loop.move_target(p0 + [0.0, 0.0, 0.01], Rg)
    loop.advance(500)
    pose = loop.plant.pose
    assert np.linalg.norm(pose.position + pose.rotation @ loop.offset - p0 - [0, 0, 0.01]) < 1e-4
    loop.reset()
    loop.advance(1)
    assert np.allclose(loop.target.position_now, p0)


def test_hold_reference_rewrites_only_fixed_paths():
    from stewart_dnn import Circle, Controller, Geometry, LegSpeedLimit
    from stewart_dnn.paths import FixedRotation, Point, PosePath, SineRotation
    from stewart_dnn.tasks import PoseTask

    g = Geometry.paper()
    p = np.array([0.0, 0.0, 1.05])
    held = Controller(g, [PoseTask(PosePath(Point(p), FixedRotation()), gain=20.0)],
                      [LegSpeedLimit(0.5)])
    moved = Controller(g, [PoseTask(PosePath(Point(p + [0, 0, 0.01]), FixedRotation(
        np.diag([1.0, -1.0, -1.0]) @ np.diag([-1.0, -1.0, 1.0]))), gain=20.0)],
        [LegSpeedLimit(0.5)])
    # holding the other's point and rotation is building it with them: the same ticks
    held.hold_reference(0, p + [0, 0, 0.01], np.diag([-1.0, 1.0, -1.0]))
    home = g.home()
    for k in range(5):
        assert np.array_equal(held.step_arrays(k * 1e-3, home.position, home.rotation),
                              moved.step_arrays(k * 1e-3, home.position, home.rotation))
    with pytest.raises(ValueError, match="rotation"):
        held.hold_reference(0, rotation=np.ones((3, 3)))  # no rotation
    with pytest.raises(ValueError, match="index"):
        held.hold_reference(1, p)
    sine = Controller(g, [PoseTask(PosePath(Circle(p, 0.05, 0.0, 2.0), SineRotation(2.0)),
                                   gain=20.0)], [LegSpeedLimit(0.5)])
    with pytest.raises(ValueError, match="fixed point"):
        sine.hold_reference(0, p)
    with pytest.raises(ValueError, match="fixed rotation"):
        sine.hold_reference(0, rotation=np.eye(3))
    shorthand = Controller(g, Circle(p, 0.05, 0.0, 2.0), [LegSpeedLimit(0.5)])
    with pytest.raises(ValueError, match="no compiled task program"):
        shorthand.hold_reference(0, p)


@pytest.mark.slow
def test_view_draws_a_rotary_run(chromium, rotary_run):
    from stewart_dnn.view import browser
    from stewart_dnn.view.run import serve_run

    server, view = serve_run(rotary_run, port=0, block=False)
    try:
        tab = browser.open_page(chromium, server.stewart_guard.url)
        try:
            browser.dismiss_notices(tab)
            browser.wait_for_platform(tab)
            assert browser.platform_pixels(browser.canvas_pixels(tab)) >= 500
        finally:
            tab.close()
    finally:
        view.close()
        server.stop()


def test_usable_cpus_are_the_affinity_not_the_machines():
    import os

    from stewart_dnn.view.process import usable_cpus

    assert usable_cpus() == len(os.sched_getaffinity(0)) >= 1


def test_raise_priority_takes_what_is_allowed_and_says_what_it_needs(monkeypatch):
    import os

    from stewart_dnn.errors import StewartDnnError
    from stewart_dnn.view import process

    calls = []

    def refuse(*args):
        calls.append(args)
        raise PermissionError("Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    with pytest.raises(StewartDnnError, match="CAP_SYS_NICE"):
        process.raise_priority("realtime")
    monkeypatch.setattr(os, "setpriority", refuse)
    with pytest.raises(StewartDnnError, match="nice -10"):
        process.raise_priority("high")
    monkeypatch.setattr(process, "usable_cpus", lambda: 2)
    calls.clear()
    assert process.raise_priority("auto") == "normal"  # both refused: the loop runs as is
    assert len(calls) == 2  # SCHED_FIFO asked first, then the nice value
    monkeypatch.setattr(process, "usable_cpus", lambda: 1)  # one usable CPU: never SCHED_FIFO
    calls.clear()
    assert process.raise_priority("auto") == "normal" and len(calls) == 1
    assert process.raise_priority("normal") == "normal" and len(calls) == 1
