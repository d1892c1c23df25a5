"""The preferred pose rate (note 9 of docs/paper-notes.md): holding the rotation that the
position task leaves free."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stewart_dnn import (
    Controller,
    ControllerOptions,
    KinematicPlant,
    RedundancyQP,
    Scenario,
    simulate,
    solve,
)
from stewart_dnn import _kernels as K
from stewart_dnn.errors import ScenarioError
from stewart_dnn.pose import paper_euler_matrix
from stewart_dnn.run import simulate_batch


def _final_angle_deg(res) -> float:
    R = paper_euler_matrix(res.series["theta"][-1])
    R0 = paper_euler_matrix(res.series["theta"][0])
    return float(np.degrees(np.linalg.norm(Rotation.from_matrix(R @ R0.T).as_rotvec())))


def test_orientation_gain_keeps_the_rotation_from_wandering():
    base = Scenario.load("circle").with_overrides(duration=20.0)
    free = simulate(base, mode="sampled", compare_exact=False)
    held = simulate(base.with_overrides(orientation_gain=1.0), mode="sampled",
                    compare_exact=False)
    # measured: 1.86° after 10 laps without, growing 0.187° a lap; 0.715° with k = 1, flat
    assert _final_angle_deg(free) > 1.5
    assert _final_angle_deg(held) < 1.0
    # lap after lap (the same phase of each 2-s lap) the held rotation comes back to the
    # same place, while the free one moves on by 0.187° a lap
    laps_held = held.series["theta"][10_000::2000]
    laps_free = free.series["theta"][10_000::2000]
    assert np.ptp(laps_held, axis=0).max() < np.radians(0.01)
    assert np.ptp(laps_free, axis=0).max() > np.radians(0.5)
    # the task is untouched: the same tracking error to 1e-8 m
    assert held.metrics["max_error_after_0.3s_m"] == pytest.approx(
        free.metrics["max_error_after_0.3s_m"], abs=1e-8)


def test_network_and_daqp_agree_with_a_preferred_rate():
    sc = Scenario.load("infinity").with_overrides(eta=0.22, orientation_gain=5.0,
                                                  duration=0.5)
    res = simulate(sc, mode="sampled", compare_exact=True)
    assert res.metrics["max_gap_to_exact"] <= 1e-9
    assert res.metrics["relaxed_ticks"] > 0  # infeasible stretches too: the relaxed QP


def test_preferred_rate_in_every_solver():
    rng = np.random.default_rng(9)
    for _ in range(20):
        A1 = rng.normal(size=(6, 6)) + 3 * np.eye(6)
        A2 = np.hstack([np.eye(3), np.zeros((3, 3))])
        pref = rng.normal(size=6)
        B = np.vstack([np.eye(6), -np.eye(6)])
        qp = RedundancyQP(A1, A2, rng.normal(size=3) * 0.02, B, np.full(12, 0.3),
                          pose_rate_ref=pref)
        dnn, exact = solve(qp, "dnn", tol=1e-11), solve(qp, "exact")
        assert dnn.status == exact.status == "optimal"
        assert dnn.kkt_residual <= 1e-11
        np.testing.assert_allclose(dnn.tau, exact.tau, atol=1e-8)
        # the preferred rate moves the answer: it is the minimiser of the shifted objective
        plain = solve(RedundancyQP(A1, A2, qp.alpha, B, qp.b), "exact")
        assert qp.objective(exact.pose_rate, exact.tau) \
            <= qp.objective(plain.pose_rate, plain.tau) + 1e-12
        free = RedundancyQP(A1, A2, qp.alpha, np.zeros((0, 6)), np.zeros(0),
                            pose_rate_ref=pref)
        pinv = solve(free, "pinv")
        assert pinv.kkt_residual <= 1e-12  # eq (24a) with Λ1(π̇ − π̇_r)
        np.testing.assert_allclose(pinv.tau, solve(free, "exact").tau, atol=1e-9)


def test_so3_log_inverts_exp():
    rng = np.random.default_rng(1)
    E, w = np.empty((3, 3)), np.empty(3)
    vectors = [rng.normal(size=3) * s for s in (1e-9, 1e-5, 0.1, 1.0, 2.5)]
    axis = np.array([1.0, 2.0, 2.0]) / 3
    vectors += [np.array([np.pi - 1e-7, 0, 0]), np.array([0.0, 0.0, 0.0]),
                axis * (np.pi - 1e-3), axis * (np.pi - 9e-7), axis * (np.pi - 1e-9)]
    for v in vectors:
        K.so3_exp_into(v, E)
        K.so3_log_into(E, w)
        np.testing.assert_allclose(w, v, atol=1e-9)
        np.testing.assert_allclose(w, Rotation.from_matrix(E).as_rotvec(), atol=1e-9)


def test_first_tick_sets_the_reference_by_default():
    sc = Scenario.load("circle")
    R0 = Rotation.from_rotvec([0.0, 0.0, 0.05]).as_matrix()
    ctrl = Controller(sc.geometry, sc.trajectory, sc.limits, gain=50.0,
                      options=ControllerOptions.of(orientation_gain=2.0))
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    p = plant.pose.position
    ctrl.step_arrays(0.0, p, R0)
    np.testing.assert_array_equal(ctrl._v["Rref"], R0)
    # the rotation it starts from is preferred: no turning back from it
    np.testing.assert_allclose(ctrl._v["pose_rate_ref"], 0.0, atol=1e-15)
    fixed = Controller(sc.geometry, sc.trajectory, sc.limits, gain=50.0,
                       options=ControllerOptions.of(
                           orientation_gain=2.0, orientation_ref=np.eye(3)))
    fixed.step_arrays(0.0, p, R0)
    np.testing.assert_allclose(fixed._v["pose_rate_ref"][3:], [0.0, 0.0, -0.1], atol=1e-12)


def test_batch_equals_single_with_orientation_gain():
    sc = Scenario.load("square").with_overrides(duration=0.3, orientation_gain=3.0,
                                                mode="sampled")
    single = simulate(sc, mode="sampled", compare_exact=False)
    (batch,) = simulate_batch([sc])
    np.testing.assert_allclose(batch.series["tau"], single.series["tau"], atol=1e-12)


def test_continuous_run_with_orientation_gain():
    base = Scenario.load("circle").with_overrides(duration=1.0)
    held = simulate(base.with_overrides(orientation_gain=5.0), compare_exact=False)
    free = simulate(base, compare_exact=False)
    assert held.status == "ok"
    assert _final_angle_deg(held) < _final_angle_deg(free)


@pytest.mark.parametrize("value, message", [
    (-1.0, "controller.orientation_gain"),
    (5000.0, "k < 2·rate"),
])
def test_orientation_gain_is_validated(value, message):
    with pytest.raises(ScenarioError, match=message):
        Scenario.load("circle").with_overrides(orientation_gain=value, mode="sampled")


def test_orientation_gain_from_a_file(tmp_path):
    from importlib import resources

    text = resources.files("stewart_dnn.scenarios").joinpath("circle.toml").read_text()
    text = text.replace("[controller]\n", "[controller]\norientation_gain = 2.5\n")
    (tmp_path / "s.toml").write_text(text)
    assert Scenario.load(tmp_path / "s.toml").orientation_gain == 2.5


def test_cli_orientation_gain(capsys):
    import json

    from stewart_dnn import cli

    argv = ["simulate", "circle", "--mode", "sampled", "--duration", "0.05", "--json",
            "--orientation-gain", "2"]
    assert cli.main(argv) == 0
    out = json.loads(capsys.readouterr().out.splitlines()[0])
    assert out["orientation_gain"] == 2.0
    with pytest.raises(SystemExit) as exc:  # argparse's bad-value exit
        cli.main(["simulate", "circle", "--orientation-gain", "-1"])
    assert exc.value.code == 2
