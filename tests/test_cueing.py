"""Motion cueing (stewart_dnn.cueing): filters, washout, inputs (CSV, UDP), measures, runs."""

from __future__ import annotations

import json
import math
import socket
import struct
import time
from importlib import resources

import numpy as np
import pytest

from stewart_dnn import ControllerOptions, Geometry, PoseTask
from stewart_dnn.cueing import (
    GRAVITY,
    ClassicalWashout,
    MotionError,
    MotionReceiver,
    MotionSample,
    RotationChannel,
    TiltCoordination,
    TranslationChannel,
    VehicleMotion,
    WashoutParameters,
    cue_measures,
    encode_datagram,
    head_motion,
    parse_datagram,
    washout_for,
)
from stewart_dnn.cueing.filters import rotation_filter, tilt_filter, translation_filter
from stewart_dnn.cueing.vestibular import CANAL, OTOLITH, canal_filter, otolith_filter
from stewart_dnn.paths import PoseSamples

SCENARIOS = resources.files("stewart_dnn") / "scenarios"
DT = 1e-3


# ---------------------------------------------------------------- frequency responses
def _measured_response(filt, freq: float, settle: float) -> complex:
    """Gain and phase of ``filt``'s own time response to a sampled sine at ``freq`` Hz: the
    output fitted by a sin + cos least-squares over whole periods after ``settle`` s."""
    period = 1.0 / freq
    n_periods = max(2, math.ceil(2.0 / period))
    t0 = math.ceil(settle / period) * period
    t = np.arange(0.0, t0 + n_periods * period, DT)
    y = filt.run(np.sin(2 * np.pi * freq * t))
    keep = t >= t0
    basis = np.column_stack([np.sin(2 * np.pi * freq * t[keep]),
                             np.cos(2 * np.pi * freq * t[keep])])
    (a, b), *_ = np.linalg.lstsq(basis, y[keep], rcond=None)
    return complex(a, b)  # y = Re((a + jb) e^{jωt}) / j-convention: a sin + b cos


def _quad(s: complex, wn: float, z: float) -> complex:
    return s * s + 2 * z * wn * s + wn * wn


# each: the filter, its transfer function written out here, the time its transient needs
_CASES = {
    "translation, third order": (translation_filter(0.5, 2.5, 0.9, 0.4, DT),
                                 lambda s: 0.5 * s / (_quad(s, 2.5, 0.9) * (s + 0.4)), 40.0),
    "translation, second order": (translation_filter(0.3, 3.0, 1.0, 0.0, DT),
                                  lambda s: 0.3 / _quad(s, 3.0, 1.0), 15.0),
    "tilt low-pass": (tilt_filter(5.0, 1.0, DT), lambda s: 25.0 / _quad(s, 5.0, 1.0), 5.0),
    "rotation": (rotation_filter(0.6, 1.0, 1.0, DT),
                 lambda s: 0.6 * s / _quad(s, 1.0, 1.0), 25.0),
    "otolith": (otolith_filter(DT), lambda s: (OTOLITH[0] * s + 1) / (
        (OTOLITH[1] * s + 1) * (OTOLITH[2] * s + 1)), 60.0),
    "canal": (canal_filter(DT), lambda s: CANAL[2] * CANAL[0] * s * s / (
        (CANAL[2] * s + 1) * (CANAL[0] * s + 1) * (CANAL[1] * s + 1)), 700.0),
}


@pytest.mark.parametrize("name", list(_CASES))
def test_frequency_response_matches_transfer_function(name):
    filt, H, settle = _CASES[name]
    for freq in np.geomspace(0.01, 20.0, 8):
        measured = _measured_response(filt, float(freq), settle)
        # a sin(ωt) + b cos(ωt) = |H| sin(ωt + ∠H): a = |H| cos ∠H, b = |H| sin ∠H
        expected = H(2j * np.pi * freq)
        gain = abs(measured) / abs(expected)
        phase = math.degrees(math.atan2(measured.imag, measured.real) - np.angle(expected))
        phase = (phase + 180.0) % 360.0 - 180.0
        assert abs(gain - 1.0) < 0.005, (name, freq, gain)
        assert abs(phase) < 0.5, (name, freq, phase)


def test_frequency_fit_can_fail():
    """The check above sees a wrong transfer function: a 10 % gain error and a 1° lag."""
    filt, H, settle = _CASES["tilt low-pass"]
    measured = _measured_response(filt, 1.0, settle)
    wrong = 1.1 * H(2j * np.pi) * np.exp(-1j * math.radians(1.0))
    assert abs(abs(measured) / abs(wrong) - 1) > 0.05
    assert abs(math.degrees(np.angle(measured / wrong))) > 0.9


# ---------------------------------------------------------------- the washout
def _step_motion(duration: float = 40.0, fx: float = 1.0, t_on: float = 1.0) -> VehicleMotion:
    t = np.round(np.arange(0.0, duration + 1e-9, 0.01), 6)
    f = np.tile([0.0, 0.0, GRAVITY], (t.size, 1))
    f[t >= t_on, 0] = fx
    return VehicleMotion(t, f, np.zeros((t.size, 3)), "step")


def test_sustained_specific_force_is_tilt_coordinated():
    washout = ClassicalWashout(WashoutParameters(), dt=DT)
    run = washout.run(_step_motion())
    pitch = run.angles[:, 1]
    target = -math.asin(1.0 / GRAVITY)  # nose up about +y (y points left)
    assert math.degrees(target) == pytest.approx(-5.85, abs=0.005)
    assert pitch[-1] == pytest.approx(target, abs=1e-6)
    rate = np.abs(np.diff(pitch)) / DT
    assert rate.max() <= math.radians(3.0) * (1 + 1e-9)  # the tilt-rate limit
    assert rate.max() >= math.radians(3.0) * 0.999  # and the limit is what shaped it
    x = run.translation[:, 0]
    assert np.abs(x).max() > 0.02  # an onset cue was given ...
    assert abs(x[-1]) < 1e-4 and np.abs(run.translation[-1]).max() < 1e-4  # ... washed out
    # the specific force at the head (gravity included) of the platform's motion
    k = slice(None, None, 10)
    head = head_motion(run.t[k], run.translation[k], run.rotations[k])
    assert head.f[-100:, 0] == pytest.approx(1.0, rel=0.01)
    assert head.f[-1, 2] == pytest.approx(math.sqrt(GRAVITY ** 2 - 1.0), rel=1e-3)
    assert np.abs(head.f[-100:, 1]).max() < 1e-6


def test_second_order_translation_keeps_an_offset():
    """Why the third order: a second-order high-pass integrated twice holds ``K f/ω_n²``."""
    surge = TranslationChannel(0.5, 2.5, 1.0, 0.0)
    run = ClassicalWashout(WashoutParameters(surge=surge), dt=DT).run(_step_motion(20.0))
    assert run.translation[-1, 0] == pytest.approx(0.5 * 1.0 / 2.5 ** 2, rel=1e-3)


def test_lateral_tilt_sign_and_level_rest():
    t = np.arange(0.0, 20.0, 0.01)
    f = np.tile([0.0, 1.0, GRAVITY], (t.size, 1))
    f[:100, 1] = 0.0
    run = ClassicalWashout(dt=DT).run(VehicleMotion(t, f, np.zeros((t.size, 3))))
    roll = run.angles[-1, 0]
    assert roll == pytest.approx(math.asin(1.0 / GRAVITY), abs=1e-6)  # left force: roll right
    rest = ClassicalWashout(dt=DT).run(VehicleMotion.at_rest(5.0))
    assert np.abs(rest.translation).max() < 1e-12 and np.abs(rest.angles).max() < 1e-12


def _head(m: VehicleMotion, seconds: float) -> VehicleMotion:
    n = int(round(seconds / (m.t[1] - m.t[0]))) + 1
    return VehicleMotion(m.t[:n], m.f[:n], m.omega[:n], m.name)


@pytest.mark.parametrize("rig", ["paper", "hobby"])
def test_offline_and_step_by_step_agree(rig):
    car = VehicleMotion.from_csv(SCENARIOS / "cue_car.csv")
    motion = VehicleMotion(car.t[1200:1500] - 12.0, car.f[1200:1500], car.omega[1200:1500])
    washout = washout_for(Geometry.preset(rig))  # the slalom, 3 s: every channel moving
    run = washout.run(motion)
    assert np.abs(run.angles).max() > 0.01 and np.abs(run.translation).max() > 1e-3
    m = motion.resample(washout.dt)
    washout.reset(m.f[0], m.omega[0])
    X, A = np.empty((m.t.size, 3)), np.empty((m.t.size, 3))
    for k in range(m.t.size):
        X[k], A[k] = washout.step(m.f[k], m.omega[k])
    np.testing.assert_allclose(X, run.translation, rtol=0, atol=1e-12)
    np.testing.assert_allclose(A, run.angles, rtol=0, atol=1e-12)


def test_path_is_a_pose_path_for_pose_task():
    g = Geometry.paper()
    washout = washout_for(g)
    motion = _head(VehicleMotion.from_csv(SCENARIOS / "cue_aircraft.csv"), 16.0)
    path = washout.path(motion)
    assert isinstance(path, PoseSamples)
    run = washout.run(motion)
    p, _, R, _ = path.pose(run.t[::10])
    np.testing.assert_allclose(p, g.home().position + run.translation[::10], atol=1e-12)
    np.testing.assert_allclose(R, run.rotations[::10], atol=1e-9)
    task = PoseTask(path, gain=20.0, offset=washout.head)
    assert task.rows == 6


def test_parameters_are_checked():
    with pytest.raises(ValueError, match="translation.frequency"):
        TranslationChannel(frequency=-1.0)
    with pytest.raises(ValueError, match="rotation.damping"):
        RotationChannel(damping=float("nan"))
    with pytest.raises(ValueError, match="tilt.max_deg"):
        TiltCoordination(max_deg=95.0)
    with pytest.raises(ValueError, match="surge"):
        WashoutParameters(surge=RotationChannel())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="no cueing preset"):
        washout_for(Geometry.symmetric(0.5, 0.3, 20, 20, name="mine"))


# ---------------------------------------------------------------- CSV logs
def _write(tmp_path, text: str, name: str = "log.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_csv_reads_both_forms(tmp_path):
    a = _write(tmp_path, "# comment\nt,ax,ay,az,p_deg,q_deg,r_deg\n0,1,0,0,0,0,10\n"
               "0.01,1,0,0.5,0,0,10\n", "a.csv")
    m = VehicleMotion.from_csv(a)
    np.testing.assert_allclose(m.f[1], [1.0, 0.0, 0.5 + GRAVITY])
    np.testing.assert_allclose(m.omega[0], [0, 0, math.radians(10)])
    b = _write(tmp_path, "r,q,p,fz,fy,fx,t\n0,0,0.1,9.81,0,0,0\n0,0,0.1,9.81,0,2,1\n", "b.csv")
    m = VehicleMotion.from_csv(b)
    np.testing.assert_allclose(m.f[1], [2.0, 0.0, 9.81])
    np.testing.assert_allclose(m.omega[1], [0.1, 0.0, 0.0])
    assert m.name == "b.csv"


_HEADER = "t,fx,fy,fz,p,q,r\n"


@pytest.mark.parametrize("text, where", [
    (_HEADER + "0,0,0,9.81,0,0,0\n0.01,nan,0,9.81,0,0,0\n", "line 3, column 'fx'"),
    (_HEADER + "0,0,0,9.81,0,0,0\n0.01,0,0,inf,0,0,0\n", "line 3, column 'fz'"),
    (_HEADER + "0,0,0,9.81,0,0,0\n0.01,0,0,9.81,0,x,0\n", "line 3, column 'q'"),
    (_HEADER + "0,0,0,9.81,0,0,0\n0,0,0,9.81,0,0,0\n", "line 3, column 't'"),
    (_HEADER + "0,0,0,9.81,0,0,0\n0.01,0,0,9.81,0,0\n", "line 3"),
    (_HEADER + "0,0,0,9.81,0,0,0\n", "at least 2 samples"),
    ("t,fx,fy,fz,p,q,r,fx\n0,0,0,9.81,0,0,0,0\n", "line 1, column 'fx'"),
    ("t,fx,fy,p,q,r\n0,0,0,0,0,0\n", "missing fz"),
    ("t,fx,fy,fz,ax,ay,az,p,q,r\n", "both"),
    ("t,fx,fy,fz,p,q,r,speed\n", "column 'speed'"),
    ("fx,fy,fz,p,q,r\n", "missing t"),
    ("# only a comment\n", "no header"),
])
def test_csv_errors_name_file_line_column(tmp_path, text, where):
    p = _write(tmp_path, text)
    with pytest.raises(MotionError) as info:
        VehicleMotion.from_csv(p)
    assert isinstance(info.value, ValueError)
    assert str(p) in str(info.value) and where in str(info.value), str(info.value)


def test_shipped_logs_are_what_they_say():
    car = VehicleMotion.from_csv(SCENARIOS / "cue_car.csv")
    air = VehicleMotion.from_csv(SCENARIOS / "cue_aircraft.csv")
    for m in (car, air):
        assert np.allclose(np.diff(m.t), 0.01) and m.duration <= 60.0
        np.testing.assert_allclose(m.f[0], [0, 0, GRAVITY], atol=1e-9)  # at rest, level
        np.testing.assert_allclose(m.f[-1], [0, 0, GRAVITY], atol=1e-3)
    # the launch: 3 m/s², and the body's squat (0.25°/(m/s²) nose up) adds g sin 0.75°
    assert car.f[:, 0].max() == pytest.approx(3.0 + GRAVITY * math.sin(math.radians(0.75)),
                                              abs=0.01)
    assert car.f[:, 0].min() < -5.5  # the braking
    assert np.abs(car.f[:, 1]).max() == pytest.approx(4.0, rel=0.1)  # the slalom
    turn = (air.t > 29.5) & (air.t < 34.5)  # coordinated: no side force, fz = g / cos φ
    assert np.abs(air.f[turn, 1]).max() < 0.05
    assert air.f[turn, 2] == pytest.approx(GRAVITY / math.cos(math.radians(25.0)), rel=2e-3)


# ---------------------------------------------------------------- UDP
def _sample(seq: int = 3, t: float = 1.25) -> MotionSample:
    return MotionSample(t, np.array([0.5, -0.25, 9.9]), np.array([0.01, -0.02, 0.03]), seq)


@pytest.mark.parametrize("specific_force", [True, False])
@pytest.mark.parametrize("degrees", [True, False])
def test_datagram_round_trips(specific_force, degrees):
    s = _sample()
    back = parse_datagram(encode_datagram(s, specific_force=specific_force, degrees=degrees))
    assert back.t == s.t and back.seq == s.seq
    np.testing.assert_allclose(back.f, s.f, rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.omega, s.omega, rtol=0, atol=1e-15)


def test_datagram_layout_is_the_documented_one():
    d = encode_datagram(_sample(), specific_force=True, degrees=False)
    assert len(d) == 68 and d[:4] == b"SDNC"
    assert struct.unpack_from("<HHI", d, 4) == (1, 1, 3)
    assert struct.unpack_from("<d", d, 12)[0] == 1.25
    assert struct.unpack_from("<3d", d, 20) == (0.5, -0.25, 9.9)


@pytest.mark.parametrize("mutate, where", [
    (lambda d: d[:-1], "67 bytes"),
    (lambda d: b"XXXX" + d[4:], "byte 0, field 'magic'"),
    (lambda d: d[:4] + struct.pack("<H", 2) + d[6:], "byte 4, field 'version'"),
    (lambda d: d[:6] + struct.pack("<H", 8) + d[8:], "byte 6, field 'flags'"),
    (lambda d: d[:12] + struct.pack("<d", math.nan) + d[20:], "byte 12, field 't'"),
    (lambda d: d[:28] + struct.pack("<d", math.inf) + d[36:], "byte 28, field 'linear y'"),
    (lambda d: d[:60] + struct.pack("<d", 1e300) + d[68:], "byte 60, field 'angular z'"),
])
def test_datagram_rejects_malformed(mutate, where):
    bad = mutate(encode_datagram(_sample()))
    with pytest.raises(MotionError, match="datagram") as info:
        parse_datagram(bad)
    assert where in str(info.value)


def test_receiver_on_loopback_orders_and_times_out():
    with MotionReceiver("127.0.0.1", 0, timeout=0.2) as rx, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        addr = rx.address
        for d in (encode_datagram(_sample(1, 0.0)), b"junk", encode_datagram(_sample(2, 0.01)),
                  encode_datagram(_sample(1, 0.0)), encode_datagram(_sample(3, 0.02))):
            tx.sendto(d, addr)
        got = [rx.receive().seq for _ in range(3)]
        assert got == [1, 2, 3]
        assert rx.rejected == 1 and "4 bytes" in rx.last_error and rx.dropped == 1
        start = time.monotonic()
        with pytest.raises(TimeoutError, match="no new sample"):
            rx.receive(0.1)
        assert time.monotonic() - start < 2.0
    with MotionReceiver(timeout=0.2, strict=True) as rx, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        tx.sendto(b"junk", rx.address)
        with pytest.raises(MotionError, match="4 bytes"):
            rx.receive()


# ---------------------------------------------------------------- measures
def test_measures_of_a_perfect_and_a_reversed_cue():
    car = VehicleMotion.from_csv(SCENARIOS / "cue_car.csv")
    perfect = cue_measures(car, car).summary()
    assert perfect["f_rms"] == 0 and perfect["perceived_omega_peak_deg"] == 0
    assert perfect["false_cues"] == 0 and perfect["spurious_cues"] == 0
    g0 = np.array([0.0, 0.0, GRAVITY])
    reversed_ = VehicleMotion(car.t, g0 - (car.f - g0), -car.omega, "reversed")
    bad = cue_measures(car, reversed_).summary()
    assert bad["false_cues"] >= 5  # launch, braking, the slalom's swings
    assert bad["f_peak"] == pytest.approx(2 * np.abs(car.f - g0).max(), rel=1e-9)


def test_head_motion_of_a_known_motion():
    """A head circling at radius ρ, rate Ω, the platform yawing with it: f = (0, ρΩ², g)
    in the head frame (centripetal, pointing to the centre, +y), ω = (0, 0, Ω)."""
    t = np.arange(0.0, 2.0, 1e-3)
    rho, Om = 0.1, 2.0
    P = rho * np.column_stack([np.cos(Om * t), np.sin(Om * t), np.zeros_like(t)])
    yaw = Om * t + np.pi  # the head's x axis tangent... its y axis towards the centre
    R = np.array([[[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
                  for a in yaw - np.pi / 2])
    m = head_motion(t, P, R)
    inner = slice(5, -5)
    np.testing.assert_allclose(m.f[inner], np.tile([0, rho * Om ** 2, GRAVITY], (t.size - 10, 1)),
                               atol=1e-5)
    np.testing.assert_allclose(m.omega[inner, 2], Om, atol=1e-6)


# ---------------------------------------------------------------- on the rigs
@pytest.mark.parametrize("rig", ["paper", "hobby"])
def test_qp_cueing_stays_inside_the_limits(rig):
    from stewart_dnn.cueing.evaluate import run_qp

    g = Geometry.preset(rig)
    car = VehicleMotion.from_csv(SCENARIOS / "cue_car.csv")
    run = run_qp(g, _head(car, 3.0))  # the launch
    assert run.max_speed_ratio <= 1.0 + 1e-12
    assert run.relaxed_ticks == 0 and run.inside == 1.0
    assert run.measures.summary()["f_rms"] > 0


@pytest.mark.slow
def test_sustained_force_through_the_controller():
    """The 1 m/s² step tracked by PoseTask on the paper's platform: the same tilt, and the
    specific force at the head within 1 % of 1 m/s²."""
    from stewart_dnn.cueing.evaluate import run_qp

    g = Geometry.paper()
    motion = _step_motion(30.0)
    washout = ClassicalWashout(WashoutParameters(), neutral=g.home().position, dt=DT)
    run = run_qp(g, motion, washout.path(motion))
    assert run.max_speed_ratio <= 1.0 and run.relaxed_ticks == 0
    assert run.measures.back_to_neutral == math.inf  # the tilt stays: the force does
    late = run.platform.t > 25.0
    assert run.platform.f[late, 0] == pytest.approx(1.0, rel=0.01)
    assert np.abs(run.platform.f[late, 1]).max() < 1e-3


# ---------------------------------------------------------------- the baseline, the page
def test_scale_and_clip_axes_are_clipped():
    from stewart_dnn.cueing import ScaleAndClip, scale_and_clip

    car = VehicleMotion.from_csv(SCENARIOS / "cue_car.csv")
    axes = ScaleAndClip((0.05, 0.05, 0.05), (0.1, 0.3, 0.02), 1.0, 0.0, 0.5, 6.0)
    path = scale_and_clip(car, axes, [0.0, 0.0, 1.0])
    x = path.positions - [0.0, 0.0, 1.0]
    assert np.abs(x[:, 0]).max() == pytest.approx(0.1)  # braking 6 m/s² × 0.05: clipped
    assert np.abs(x[:, 1]).max() == pytest.approx(0.05 * np.abs(car.f[:, 1]).max())  # not
    pitch = np.array([-math.asin(min(max(fx / GRAVITY, -math.sin(math.radians(6))),
                                     math.sin(math.radians(6)))) for fx in car.f[:, 0]])
    R = path.rotation_path(car.t)[0]
    got = -np.arcsin(R[:, 2, 0])  # R_z R_y(θ) R_x: R[2, 0] = −sin θ
    assert np.abs(got - pitch).max() < 1e-9  # the instant tilt, clipped at 6°
    assert np.abs(pitch).max() == pytest.approx(math.radians(6.0))
    with pytest.raises(ValueError, match="angle_limit_deg"):
        ScaleAndClip(angle_limit_deg=100.0)


def test_play_clipped_holds_the_range_and_the_speed():
    from stewart_dnn import actuator_coordinates
    from stewart_dnn.cueing import play_clipped

    g = Geometry.hobby()
    home = g.home()
    t = np.arange(0.0, 1.0 + 1e-9, 0.01)
    lift = 0.05 * np.minimum(t / 0.2, 1.0)  # 50 mm up: beyond the servos' ±60°
    path = PoseSamples(t, home.position + np.outer(lift, [0, 0, 1]),
                       np.tile(np.eye(3), (t.size, 1, 1)))
    bound = 2.0
    played = play_clipped(g, path, bound, 1.0)
    lo, hi = g.actuator_range
    assert played.q.min() >= lo and played.q.max() <= hi
    assert np.abs(played.tau).max() <= bound
    assert played.q.max() == pytest.approx(hi, abs=1e-6)  # run into the range's end
    assert played.clipped > 500
    assert np.abs(played.q[0] - actuator_coordinates(g, home)).max() < 1e-12


def test_the_pages_example_runs():
    import re
    from pathlib import Path

    page = Path(__file__).resolve().parents[1] / "docs" / "cueing.md"
    blocks = re.findall(r"```python\n(.*?)```", page.read_text(), re.S)
    assert len(blocks) == 1
    import os

    cwd = os.getcwd()
    os.chdir(page.parents[1])
    try:
        exec(compile(blocks[0], str(page), "exec"), {})
    finally:
        os.chdir(cwd)


def _qp_and_baseline(g: Geometry, motion: VehicleMotion, vehicle: str,
                     overdrive: float | None = None, predictive: bool = False) -> dict:
    """The rows of docs/cueing.md's table that the tests judge (``evaluate.compare_rig``
    without the clipped playbacks of the washout): the rig's preset by the QP, with every
    gain times ``overdrive`` by the QP, the predictive cueing by the QP, and scale and
    clip."""
    from stewart_dnn.cueing import scale_and_clip
    from stewart_dnn.cueing.evaluate import CLIP_AXES, run_clipped, run_qp
    from stewart_dnn.cueing.parameters import scaled

    washout = washout_for(g, vehicle=vehicle)
    runs = {"washout + QP": run_qp(g, motion, washout.path(motion))}
    if predictive:
        from stewart_dnn.cueing.presets import predictive_for

        runs["predictive + QP"] = run_qp(g, motion, predictive_for(g, vehicle=vehicle)
                                         .path(motion))
    if overdrive is not None:
        loud = ClassicalWashout(scaled(washout.parameters, overdrive), neutral=washout.neutral,
                                dt=washout.dt)
        runs[f"washout ×{overdrive:g} + QP"] = run_qp(g, motion, loud.path(motion))
    axes = scale_and_clip(motion, CLIP_AXES[g.name], washout.neutral)
    runs["scale and clip"] = run_clipped(g, motion, axes, "scale and clip")
    return runs


@pytest.mark.slow
@pytest.mark.parametrize("rig", ["paper", "hobby"])
def test_the_comparison_on_the_car(rig):
    """docs/cueing.md's table on the car log: no QP run beyond its bound; against scale and
    clip, the washout by the QP has fewer false cues and smaller angular-velocity errors."""
    runs = _qp_and_baseline(Geometry.preset(rig),
                            VehicleMotion.from_csv(SCENARIOS / "cue_car.csv"), "car",
                            overdrive=3.0, predictive=True)
    for name, r in runs.items():
        assert r.max_speed_ratio <= 1.0 + 1e-12, name
    clip = runs["scale and clip"].measures
    for name in ("washout + QP", "predictive + QP"):
        qp = runs[name].measures
        assert qp.false_cues.sum() < clip.false_cues.sum(), name
        assert (qp.summary()["perceived_omega_rms_deg"]
                < clip.summary()["perceived_omega_rms_deg"]), name
        assert runs[name].relaxed_ticks == 0 and runs[name].inside == 1.0, name
    # the plan ahead: a smaller perceived specific-force error than the classical washout's
    # and than scale and clip's, on both rigs (docs/cueing.md, "Predictive cueing")
    ahead = runs["predictive + QP"].measures.summary()["perceived_f_rms"]
    assert ahead < runs["washout + QP"].measures.summary()["perceived_f_rms"]
    assert ahead < clip.summary()["perceived_f_rms"]


@pytest.mark.parametrize("name", ["paper", "hobby", "paper-aircraft", "hobby-aircraft"])
def test_presets_tilt_below_perception_and_wash_out_a_sustained_cue(name):
    """Every preset: the tilt at no more than 3°/s, and a sustained cue (a log the presets
    were not tuned on: 6, 4, 3 m/s² and 10, 10, 15 °/s held 30 s) moving the platform
    within the rig's reach and washed out to neutral."""
    from stewart_dnn.cueing import PRESETS

    params = PRESETS[name]
    assert params.tilt.rate_limit_deg <= 3.0
    t = np.arange(0.0, 31.0 + 1e-9, 0.01)
    on = (t >= 1.0).astype(float)[:, None]
    f = np.array([0.0, 0.0, GRAVITY]) + on * [6.0, 4.0, 3.0]
    run = ClassicalWashout(params, dt=DT).run(VehicleMotion(t, f, on * np.radians([10, 10, 15])))
    reach = {"paper": 0.2, "hobby": 0.03}[name.split("-")[0]]  # m: ~ the legs' excursion
    x = np.abs(run.translation)
    assert x.max() <= reach and x[-1].max() <= 0.05 * reach
    rotation = np.degrees(np.abs(run.angles[:, :2] - run.tilt))  # roll, pitch less the tilt
    yaw = np.degrees(np.abs(run.angles[:, 2]))
    assert max(rotation.max(), yaw.max()) <= 6.0
    assert max(rotation[-1].max(), yaw[-1]) < 0.1
    rate = np.degrees(np.abs(np.diff(run.tilt, axis=0))).max() / DT
    assert rate <= params.tilt.rate_limit_deg * (1 + 1e-9)


def test_washout_for_picks_the_vehicles_preset():
    from stewart_dnn.cueing import PRESETS
    from stewart_dnn.cueing.presets import preset_name

    g = Geometry.hobby()
    assert washout_for(g).parameters is PRESETS["hobby"]
    assert washout_for(g, vehicle="aircraft").parameters is PRESETS["hobby-aircraft"]
    assert preset_name(Geometry.paper(), "aircraft") == "paper-aircraft"
    with pytest.raises(ValueError, match="vehicle: expected one of car, aircraft"):
        washout_for(g, vehicle="boat")


@pytest.mark.parametrize("rig", ["paper", "hobby"])
def test_the_qp_cues_the_take_off_better_than_scale_and_clip(rig):
    """The aircraft's take-off roll (12.5 s): the aircraft preset tracked by the QP feels
    closer to the vehicle than the scale-and-clip baseline on the same rig — the perceived
    specific force and angular velocity — with no more false cues, inside every limit."""
    from stewart_dnn.cueing import scale_and_clip
    from stewart_dnn.cueing.evaluate import CLIP_AXES, run_clipped, run_qp

    g = Geometry.preset(rig)
    take_off = _head(VehicleMotion.from_csv(SCENARIOS / "cue_aircraft.csv"), 12.5)
    qp = run_qp(g, take_off, vehicle="aircraft")
    axes = scale_and_clip(take_off, CLIP_AXES[rig], washout_for(g).neutral)
    clip = run_clipped(g, take_off, axes, "scale and clip")
    a, b = qp.measures.summary(), clip.measures.summary()
    assert qp.max_speed_ratio <= 1.0 + 1e-12 and qp.inside == 1.0 and qp.relaxed_ticks == 0
    assert a["perceived_f_rms"] < 0.9 * b["perceived_f_rms"]
    assert a["perceived_omega_rms_deg"] < b["perceived_omega_rms_deg"]
    assert a["false_cues"] <= b["false_cues"]


@pytest.mark.slow
@pytest.mark.parametrize("rig", ["paper", "hobby"])
def test_the_comparison_on_the_aircraft(rig):
    """docs/cueing.md's table on the aircraft log, its preset: every cue error of the QP
    below the baseline's, fewer false cues, every actuator within its bound."""
    runs = _qp_and_baseline(Geometry.preset(rig),
                            VehicleMotion.from_csv(SCENARIOS / "cue_aircraft.csv"), "aircraft")
    qp, clip = runs["washout + QP"], runs["scale and clip"]
    a, b = qp.measures.summary(), clip.measures.summary()
    assert qp.max_speed_ratio <= 1.0 + 1e-12 and qp.inside == 1.0
    for key in ("perceived_f_rms", "perceived_omega_rms_deg", "f_rms", "omega_rms_deg"):
        assert a[key] <= b[key], key
    assert a["false_cues"] < b["false_cues"]


def test_live_stream_over_loopback_is_tracked_within_the_limits():
    """A 1 m/s² step sent as datagrams, polled once per 10 ticks, stepped by the washout and
    tracked by the controller through CueTask: the platform pitches nose up, every command
    within the bound."""
    from scipy.spatial.transform import Rotation

    from stewart_dnn import Controller, KinematicPlant
    from stewart_dnn.cueing import CueTask, rig_limits

    g = Geometry.paper()
    washout = washout_for(g)
    task = CueTask(washout, gain=20.0)
    ctrl = Controller(g, [task], rig_limits(g), "exact",
                      options=ControllerOptions.of(length_scale=g.size))
    robot = KinematicPlant(g, g.home())
    pose = robot.pose
    with MotionReceiver(timeout=0.5) as rx, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        for k in range(40):
            f = np.array([1.0 if k >= 5 else 0.0, 0.0, GRAVITY])
            tx.sendto(encode_datagram(MotionSample(0.01 * k, f, np.zeros(3), k)), rx.address)
        s = rx.receive()
        task.reset(s.f, s.omega)
        worst = 0.0
        for k in range(250):
            if k % 10 == 0:
                s = rx.poll() or s
            task.update(s.f, s.omega)
            tau = ctrl.step(k * 1e-3, pose)
            worst = max(worst, float(np.abs(tau).max()))
            pose = robot.apply(tau, 1e-3)
        assert s.seq == 39 and rx.dropped == 0  # poll hands out the newest arrived
    assert worst <= 0.25
    pitch = Rotation.from_matrix(pose.rotation).as_euler("xyz")[1]
    assert -math.radians(3.0) * 0.25 < pitch < -math.radians(0.05)  # nose up, ≤ 3°/s
    assert np.linalg.norm(pose.position - task.p_d) < 1e-3


# ---------------------------------------------------------------------- stewart-dnn cue
def _short_log(path):
    t = np.arange(201) * 0.01  # 2 s: a 1 m/s² surge from 0.5 s, a yaw rate from 1 s
    ax = np.where(t >= 0.5, 1.0, 0.0)
    r = np.where(t >= 1.0, 0.1, 0.0)
    rows = np.column_stack([t, ax, 0 * t, 0 * t, 0 * t, 0 * t, r])
    np.savetxt(path, rows, delimiter=",", header="t,ax,ay,az,p,q,r", comments="")
    return path


@pytest.mark.parametrize("rig", ["paper", "hobby"])
def test_the_cue_command_keeps_every_actuator_within_its_bound(tmp_path, capsys, rig):
    from stewart_dnn import cli

    log = _short_log(tmp_path / "surge.csv")
    out = tmp_path / "out"
    code = cli.main(["cue", str(log), "--geometry", rig, "--out", str(out), "--json"])
    rep = json.loads(capsys.readouterr().out)
    assert code == 0 and rep["rig"] == rig and rep["ticks"] == 2001
    assert rep["max_bound_violation"] <= 0.0 < rep["max_speed_ratio"]
    assert rep["cue"]["f_rms"] > 0 and {"false_cues", "back_to_neutral_s"} <= set(rep["cue"])
    assert {"cue.csv", "cue.npz", "cue.png", "series.npz", "metrics.json"} <= {
        p.name for p in out.iterdir()}  # the cue's files and the run's (for `view`)
    saved = np.load(out / "cue.npz")
    assert saved["f"].shape == saved["f_vehicle"].shape == (saved["t"].size, 3)


def test_the_cue_command_refuses_what_it_cannot_run(tmp_path, capsys):
    from stewart_dnn import cli

    assert cli.main(["cue", str(tmp_path / "none.csv")]) == 2
    assert "none.csv" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("t,ax,ay,az,p,q,r\n0,0,0,0,0,0,0\n0.01,nan,0,0,0,0,0\n")
    assert cli.main(["cue", str(bad)]) == 2
    assert "line 3" in capsys.readouterr().err
    g = tmp_path / "g.json"
    paper = Geometry.paper()
    Geometry(paper.base_points, paper.platform_points, name="mine").save(g)  # no preset
    assert cli.main(["cue", str(_short_log(tmp_path / "s.csv")), "--geometry", str(g)]) == 2
    assert "--geometry" in capsys.readouterr().err
