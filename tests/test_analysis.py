"""Design analyses (the analysis package): indices, statics, workspace, singularities, speed
capability."""

import json
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure
from scipy.optimize import linprog

from stewart_dnn import Geometry, KinematicsError, Pose, RedundancyQP, cli, jacobian, leg_vectors
from stewart_dnn import analysis as A
from stewart_dnn.pose import paper_euler_matrix, skew
from tests.conftest import random_pose_near


def random_geometry(rng, stroke=None):
    rb = rng.uniform(0.5, 1.0)
    return Geometry.symmetric(rb, rng.uniform(0.4, 0.9) * rb, rng.uniform(5, 45),
                              rng.uniform(5, 45), stroke=stroke,
                              home_height=rng.uniform(0.8, 1.4) * rb)


def random_poses(g, rng, n, dp=0.1, dang_deg=15.0):
    poses = [random_pose_near(g, rng, dp, dang_deg) for _ in range(n)]
    return np.array([q.position for q in poses]), np.array([q.rotation for q in poses])


def rz(deg):
    return Pose.from_euler([0.0, 0.0, np.deg2rad(deg)]).rotation


# ---------------------------------------------------------------------- indices
def test_indices_match_their_svd_definitions():
    rng = np.random.default_rng(0)
    for g in (Geometry.paper(), random_geometry(rng)):
        P, Rs = random_poses(g, rng, 50)
        for L in (1.0, 0.6):
            out = A.indices(g, P, Rs, length=L)
            for k in range(len(P)):
                J = jacobian(g, Pose(P[k], Rs[k])) @ np.diag([1, 1, 1, 1 / L, 1 / L, 1 / L])
                s = np.linalg.svd(J, compute_uv=False)
                np.testing.assert_allclose(out["singular_values"][k], s, rtol=1e-13)
                assert out["sigma_min"][k] == pytest.approx(s[-1], rel=1e-13)
                assert out["sigma_max"][k] == pytest.approx(s[0], rel=1e-13)
                assert out["condition"][k] == pytest.approx(np.linalg.cond(J), rel=1e-12)
                assert out["lci"][k] == pytest.approx(1 / np.linalg.cond(J), rel=1e-12)
                assert out["manipulability"][k] == pytest.approx(
                    np.sqrt(np.linalg.det(J @ J.T)), rel=1e-10)
    # one rotation for every position, and the default (identity)
    P = np.array([[0.0, 0.0, 1.0], [0.05, 0.0, 1.1]])
    a = A.indices(Geometry.paper(), P)
    b = A.indices(Geometry.paper(), P, np.eye(3))
    np.testing.assert_array_equal(a["condition"], b["condition"])


def test_euler_matrices_are_the_paper_convention():
    rng = np.random.default_rng(1)
    th = rng.uniform(-1.0, 1.0, (20, 3))
    M = A.euler_matrices(th)
    for k in range(len(th)):
        np.testing.assert_allclose(M[k], paper_euler_matrix(th[k]), atol=1e-15)


def test_bad_inputs_name_the_argument():
    g = Geometry.paper()
    with pytest.raises(ValueError, match="positions: no poses"):
        A.indices(g, np.zeros((0, 3)))
    with pytest.raises(ValueError, match="positions: row 1"):
        A.indices(g, [[0, 0, 1.0], [np.nan, 0, 1.0]])
    with pytest.raises(ValueError, match="not orthonormal"):
        A.indices(g, [0, 0, 1.0], 2 * np.eye(3))
    with pytest.raises(ValueError, match="length"):
        A.indices(g, [0, 0, 1.0], length=0.0)
    with pytest.raises(ValueError, match="unknown index 'bogus'"):
        A.workspace(g, [0, 0, 1.0], index="bogus")
    with pytest.raises(KinematicsError, match="zero length"):
        A.indices(g, g.base_points[0] - g.platform_points[0])


# ---------------------------------------------------------------------- statics
def test_leg_forces_and_platform_wrench_round_trip():
    rng = np.random.default_rng(2)
    for g in (Geometry.paper(), random_geometry(rng)):
        P, Rs = random_poses(g, rng, 40)
        w = rng.normal(scale=100.0, size=(40, 6))
        f = A.leg_forces(g, (P, Rs), w)
        back = A.platform_wrench(g, (P, Rs), f)
        assert np.max(np.abs(back - w)) <= 1e-10 * np.max(np.abs(w))
        # one pose in, one (6,) out; the same numbers as the batch
        one = A.leg_forces(g, Pose(P[3], Rs[3]), w[3])
        assert one.shape == (6,)
        np.testing.assert_allclose(one, f[3], rtol=1e-12)
        f2 = rng.normal(scale=50.0, size=6)
        w2 = A.platform_wrench(g, Pose(P[0], Rs[0]), f2)
        assert np.max(np.abs(A.leg_forces(g, Pose(P[0], Rs[0]), w2) - f2)) <= 1e-10 * 50


def test_platform_wrench_is_the_sum_of_leg_forces_along_the_legs():
    """Sign convention: f_i > 0 pushes the platform away from the base along u_i."""
    g = Geometry.paper()
    pose = Pose([0.02, -0.03, 1.05], rz(10.0))
    f = np.array([1.0, 2.0, -3.0, 4.0, 0.5, 6.0])
    d = leg_vectors(g, pose)
    u = d / np.linalg.norm(d, axis=1)[:, None]
    arm = (pose.rotation @ g.platform_points.T).T
    F = (f[:, None] * u).sum(axis=0)
    M = np.cross(arm, f[:, None] * u).sum(axis=0)
    np.testing.assert_allclose(A.platform_wrench(g, pose, f), np.r_[F, M], atol=1e-13)


def test_gravity_forces_carry_the_payload_weight():
    rng = np.random.default_rng(3)
    g = random_geometry(rng)
    mass, com = 12.5, np.array([0.05, -0.02, 0.1])
    poses = [random_pose_near(g, rng) for _ in range(10)]
    f = A.gravity_leg_forces(g, poses, mass, com)
    for k, pose in enumerate(poses):
        d = leg_vectors(g, pose)
        u = d / np.linalg.norm(d, axis=1)[:, None]
        push = f[k][:, None] * u
        weight = mass * A.GRAVITY
        np.testing.assert_allclose(push.sum(axis=0), [0.0, 0.0, weight], atol=1e-9 * weight)
        arm = (pose.rotation @ g.platform_points.T).T
        moment = np.cross(arm, push).sum(axis=0)
        np.testing.assert_allclose(moment, np.cross(pose.rotation @ com, [0, 0, weight]),
                                   atol=1e-9 * weight)
    with pytest.raises(ValueError, match="mass"):
        A.gravity_leg_forces(g, poses, -1.0)


# ---------------------------------------------------------------------- singularities
FICHTER = Geometry.symmetric(1.0, 0.7, 20.0, 30.0)


@pytest.mark.parametrize("h", [0.3, 0.8, 1.5])
@pytest.mark.parametrize("deg", [90.0, -90.0])
def test_fichter_rotation_is_singular_at_any_height(h, deg):
    s = np.linalg.svd(jacobian(FICHTER, Pose([0, 0, h], rz(deg))), compute_uv=False)
    assert s[-1] < 1e-14 * s[0]
    s_off = np.linalg.svd(jacobian(FICHTER, Pose([0, 0, h], rz(deg - 3.0))),
                          compute_uv=False)
    assert s_off[-1] > 1e-3  # 3° away it is not


def test_singularities_finds_fichter_from_a_coarse_scan_and_statics_refuse_it():
    # θz on a 7-point grid over [0, 2] rad: 90° (1.5708) is not a grid point
    box = [0, 0, 0, 0, 0.6, 1.2, 0, 0, 0, 0, 0.0, 2.0]
    res = A.singularities(FICHTER, box, n=7)
    assert res.scan_sigma_min > 1e-2  # the scan alone does not see it
    assert len(res) >= 1
    for p, R, th, s in zip(res.positions, res.rotations, res.angles, res.sigma_min,
                           strict=True):
        true = np.linalg.svd(jacobian(FICHTER, Pose(p, R)), compute_uv=False)[-1]
        assert true <= 1e-8 and s <= 1e-8
        assert abs(abs(th[2]) - np.pi / 2) < 1e-7
        with pytest.raises(KinematicsError, match="condition number"):
            A.leg_forces(FICHTER, Pose(p, R), [0, 0, 100.0, 0, 0, 0])
        with pytest.raises(KinematicsError, match="condition number"):
            A.speed_capability(FICHTER, p, R)
    # and nearby, 3° off, the statics work
    f = A.leg_forces(FICHTER, Pose([0, 0, 0.8], rz(87.0)), [0, 0, 100.0, 0, 0, 0])
    assert np.all(np.isfinite(f))


def test_singularities_box_errors():
    with pytest.raises(ValueError, match="expected 12 numbers"):
        A.singularities(FICHTER, [0, 1, 0, 1, 0, 1], n=3)
    with pytest.raises(ValueError, match="empty"):
        A.singularities(FICHTER, [0, 0, 0, 0, 1.0, 0.5, 0, 0, 0, 0, 0, 1], n=3)


# ---------------------------------------------------------------------- workspace
def brute_force_reachable(g, p, R):
    d = leg_vectors(g, Pose(p, R))
    r = np.linalg.norm(d, axis=1)
    lo, hi = g.stroke
    return bool(np.all((r >= lo) & (r <= hi)) and np.all(d[:, 2] > 0))


def test_workspace_agrees_point_by_point_with_brute_force_ik():
    rng = np.random.default_rng(4)
    g = random_geometry(rng)
    home_r = np.linalg.norm(leg_vectors(g, g.home()), axis=1).mean()
    g = Geometry(g.base_points, g.platform_points, stroke=(0.9 * home_r, 1.1 * home_r),
                 home_height=g.home_height)
    h = g.home_height
    wmap = A.workspace_grid(g, (-0.3, 0.3, -0.3, 0.3, h - 0.3, h + 0.3), 9, rz(5.0),
                            index=("condition", "speed"))
    assert 0.05 < wmap.fraction_reachable < 0.95  # both kinds of points are tested
    pts = wmap.points()
    R = rz(5.0)
    for idx in np.ndindex(wmap.reachable.shape):
        assert wmap.reachable[idx] == brute_force_reachable(g, pts[idx], R), idx
    # the base plane: a platform below its base joints is unreachable even without a stroke
    g2 = Geometry(g.base_points, g.platform_points, home_height=h)
    out = A.workspace(g2, [[0, 0, h], [0, 0, -h]], stroke=False)
    assert out["reachable"].tolist() == [True, False]
    assert out["above_base"].tolist() == [True, False]
    # the indices are those of indices() and speed_capability()
    flat = pts.reshape(-1, 3)[:50]
    ref = A.indices(g, flat, R)["condition"]
    np.testing.assert_allclose(wmap.values["condition"].reshape(-1)[:50], ref, rtol=1e-14)
    sc = A.speed_capability(g, flat, R)["radius_free"]
    np.testing.assert_allclose(wmap.values["speed"].reshape(-1)[:50], sc, rtol=1e-14)
    scaled = A.workspace(g, flat, R, index=("lci", "manipulability"), length=0.4)
    ref = A.indices(g, flat, R, length=0.4)
    np.testing.assert_allclose(scaled["lci"], ref["lci"], rtol=1e-13)
    np.testing.assert_allclose(scaled["manipulability"], ref["manipulability"], rtol=1e-13)
    # without the stroke check every point with legs above the base is reachable
    free = A.workspace(g, pts.reshape(-1, 3), R, stroke=False)
    assert np.all(free["reachable"] == free["above_base"]) and np.all(free["in_stroke"])


def test_orientation_workspace_agrees_with_brute_force():
    g = Geometry.symmetric(0.8, 0.5, 20.0, 30.0, stroke=(0.8, 1.1), home_height=0.9)
    grid = np.deg2rad(np.linspace(-30, 30, 7))
    ang = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), -1).reshape(-1, 3)
    p = np.array([0.02, 0.0, 0.92])
    out = A.orientation_workspace(g, p, ang, index="lci")
    want = [brute_force_reachable(g, p, paper_euler_matrix(a)) for a in ang]
    assert out["reachable"].tolist() == want
    assert 0 < np.mean(want) < 1


@pytest.mark.parametrize("box, match", [
    ((0.1, -0.1, -0.1, 0.1, 0.9, 1.1), "axis 0 is empty"),
    ((-0.1, 0.1, -0.1, 0.1, np.nan, 1.1), "NaN"),
    ((-0.1, 0.1, -0.1, 0.1), "expected 6 numbers"),
])
def test_workspace_grid_rejects_empty_and_nan_boxes(box, match):
    with pytest.raises(ValueError, match=match):
        A.workspace_grid(Geometry.paper(), box, 5)


def test_workspace_figures_are_figure_objects(tmp_path):
    g = Geometry.paper()
    wmap = A.workspace_grid(g, (-0.1, 0.1, -0.1, 0.1, 0.9, 1.1), 5, index="condition")
    figs = A.workspace_figures(wmap, geometry=g)
    assert set(figs) == {"slices", "reachable3d", "speed_gain"}
    assert all(isinstance(f, Figure) for f in figs.values())
    wmap.save(tmp_path / "w.npz")
    data = np.load(tmp_path / "w.npz")
    np.testing.assert_array_equal(data["condition"], wmap.values["condition"])


def test_bench_function_agrees_with_the_loop():
    out = A.workspace_bench(2000, loop_poses=40)
    assert out["n_poses"] == 13 ** 3 and out["loop_poses"] == 40
    assert out["reachable_mismatches"] == 0
    assert out["max_rel_diff_condition"] < 1e-12
    assert 0 < out["fraction_reachable"] < 1


# ---------------------------------------------------------------------- speed capability
def lp_reach(J, A2, d, eta, held=False):
    """max s with s d = A2 π̇, |J π̇| ≤ η (and ω = 0 if held): HiGHS."""
    Aub = np.block([[J, np.zeros((6, 1))], [-J, np.zeros((6, 1))]])
    Aeq = np.hstack([A2, -d[:, None]])
    if held:
        Aeq = np.vstack([Aeq, np.hstack([np.zeros((3, 3)), np.eye(3), np.zeros((3, 1))])])
    res = linprog(np.r_[np.zeros(6), -1.0], A_ub=Aub, b_ub=np.full(12, eta), A_eq=Aeq,
                  b_eq=np.zeros(len(Aeq)), bounds=[(None, None)] * 7, method="highs")
    assert res.status == 0
    return -res.fun


def lp_radius(J, A2, eta):
    """The inscribed radius as the smallest reach along the zonotope's facet normals, found
    here independently (numpy cross products of A2 J⁻¹'s columns), all 15 in one LP: the
    blocks are independent, so maximising their sum maximises each."""
    C = A2 @ np.linalg.inv(J)
    normals = []
    for i in range(6):
        for j in range(i + 1, 6):
            nrm = np.cross(C[:, i], C[:, j])
            if np.linalg.norm(nrm) > 1e-12 * np.linalg.norm(C[:, i]) * np.linalg.norm(C[:, j]):
                normals.append(nrm / np.linalg.norm(nrm))
    m = len(normals)
    Aub = np.zeros((12 * m, 7 * m))
    Aeq = np.zeros((3 * m, 7 * m))
    for f, nrm in enumerate(normals):
        Aub[12 * f:12 * f + 6, 7 * f:7 * f + 6] = J
        Aub[12 * f + 6:12 * f + 12, 7 * f:7 * f + 6] = -J
        Aeq[3 * f:3 * f + 3, 7 * f:7 * f + 6] = A2
        Aeq[3 * f:3 * f + 3, 7 * f + 6] = -nrm
    c = np.zeros(7 * m)
    c[6::7] = -1.0
    res = linprog(c, A_ub=Aub, b_ub=np.full(12 * m, eta), A_eq=Aeq, b_eq=np.zeros(3 * m),
                  bounds=[(None, None)] * (7 * m), method="highs")
    assert res.status == 0
    return res.x[6::7].min()


@pytest.mark.slow
def test_speed_capability_matches_linear_programs_on_500_random_poses():
    rng = np.random.default_rng(5)
    eta = 0.3
    worst = {"radius": 0.0, "free": 0.0, "held": 0.0, "below": np.inf}
    count = 0
    for _ in range(50):
        g = random_geometry(rng)
        P, Rs = random_poses(g, rng, 10)
        offset = rng.uniform(-0.2, 0.2, 3)
        D = rng.normal(size=(10, 3))
        D /= np.linalg.norm(D, axis=1)[:, None]
        out = A.speed_capability(g, P, Rs, eta=eta, offset=offset, direction=D)
        for k in range(10):
            J = jacobian(g, Pose(P[k], Rs[k]))
            A2 = np.hstack([np.eye(3), -skew(Rs[k] @ offset)])
            s_free = lp_reach(J, A2, D[k], eta)
            scale = max(1.0, s_free)
            worst["free"] = max(worst["free"], abs(out["reach_free"][k] - s_free) / scale)
            worst["radius"] = max(worst["radius"],
                                  abs(out["radius_free"][k] - lp_radius(J, A2, eta)) / scale)
            # no direction reaches less far than the inscribed radius
            worst["below"] = min(worst["below"], s_free - out["radius_free"][k])
            if k < 3:
                s_held = lp_reach(J, A2, D[k], eta, held=True)
                worst["held"] = max(worst["held"], abs(out["reach_held"][k] - s_held))
            count += 1
    assert count >= 500
    assert worst["free"] <= 1e-9 and worst["radius"] <= 1e-9 and worst["held"] <= 1e-9, worst
    assert worst["below"] >= -1e-9


def test_speed_with_the_rotation_held_is_eta_and_free_is_at_least_that():
    rng = np.random.default_rng(6)
    for _ in range(10):
        g = random_geometry(rng)
        P, Rs = random_poses(g, rng, 30, dp=0.15, dang_deg=25.0)
        out = A.speed_capability(g, P, Rs, eta=0.7, offset=rng.uniform(-0.1, 0.1, 3))
        np.testing.assert_allclose(out["radius_held"], 0.7, rtol=1e-15)
        assert np.all(out["radius_free"] >= out["radius_held"] * (1 - 1e-15))
        np.testing.assert_allclose(out["gain"], out["radius_free"] / 0.7, rtol=1e-15)


def test_required_speed_bound_is_the_minimum_speed_bound_lp():
    rng = np.random.default_rng(7)
    g = Geometry.paper()
    P, Rs = random_poses(g, rng, 20)
    U = rng.normal(scale=0.2, size=(20, 3))
    need = A.required_speed_bound(g, P, Rs, U)
    A2 = np.hstack([np.eye(3), np.zeros((3, 3))])
    for k in range(20):
        qp = RedundancyQP(jacobian(g, Pose(P[k], Rs[k])), A2, U[k], np.zeros((0, 6)),
                          np.zeros(0))
        assert need["free"][k] == pytest.approx(A.minimum_speed_bound(qp), rel=1e-9)
        J = jacobian(g, Pose(P[k], Rs[k]))
        assert need["held"][k] == pytest.approx(np.max(np.abs(J[:, :3] @ U[k])), rel=1e-12)
    assert A.required_speed_bound(g, P[:1], Rs[:1], np.zeros(3))["free"][0] == 0.0


def test_workspace_speed_is_nan_only_at_near_singular_points():
    p = np.array([[0, 0, 0.8], [0, 0, 0.8]])
    Rs = np.array([rz(90.0), rz(80.0)])
    out = A.workspace(FICHTER, p, Rs, index=("speed", "speed_held", "condition"))
    assert out["near_singular"].tolist() == [True, False]
    assert np.isnan(out["speed"][0]) and np.isfinite(out["speed"][1])
    assert np.all(np.isfinite(out["speed_held"]))


# ---------------------------------------------------------------------- CLI
def run(*args):
    return subprocess.run([sys.executable, "-m", "stewart_dnn", *args], capture_output=True,
                          text=True, timeout=300)


def test_cli_analyze_json(capsys):
    assert cli.main(["analyze", "--position", "0.02", "0", "1.0", "--euler-deg", "3", "0", "5",
                     "--wrench", "0", "0", "100", "0", "0", "0", "--mass", "10",
                     "--direction", "1", "0", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    g = Geometry.paper()
    pose = Pose.from_euler([3, 0, 5], position=[0.02, 0, 1.0], degrees=True)
    assert out["indices"]["condition"] == pytest.approx(np.linalg.cond(jacobian(g, pose)))
    assert np.allclose(out["leg_forces_N"], A.leg_forces(g, pose, [0, 0, 100, 0, 0, 0]))
    sc = out["speed_capability"]
    assert sc["radius_held_m_s"] == pytest.approx(0.25) and sc["gain"] > 1
    assert "reach_free_m_s" in sc and len(out["gravity_leg_forces_N"]) == 6


@pytest.mark.slow
def test_cli_workspace_writes_npz_and_figures(tmp_path, capsys):
    assert cli.main(["workspace", "--box", "-0.1", "0.1", "-0.1", "0.1", "0.9", "1.1",
                     "--n", "5", "--index", "speed_gain", "--out", str(tmp_path)]) == 0
    assert "100.0 % reachable" in capsys.readouterr().out
    names = {p.name for p in tmp_path.iterdir()}
    assert {"workspace.npz", "slices.png", "reachable3d.png", "speed_gain.png"} <= names
    assert np.load(tmp_path / "workspace.npz")["speed_gain"].shape == (5, 5, 5)


def test_cli_workspace_bench_prints_the_ratio(capsys):
    assert cli.main(["workspace", "--bench", "1000"]) == 0
    out = capsys.readouterr().out
    assert "speedup" in out and "0 reachability mismatches" in out


def main_rc(args):
    try:
        return cli.main(args)
    except SystemExit as exc:  # argparse's own errors
        return exc.code


@pytest.mark.parametrize("args, match", [
    (["workspace", "--box", "0.1", "-0.1", "0", "0.1", "0.9", "1.1"], "axis 0 is empty"),
    (["workspace", "--box", "0", "0.1", "0", "0.1", "nan", "1.1"], "NaN"),
    # (workspace without --box: no longer an error, the box defaults to the rig's: issue 30)
    (["workspace", "--box", "0", "0.1", "0", "0.1", "0.9", "1.1", "--n", "0"], "n:"),
    (["workspace", "--geometry", "nowhere.toml", "--box", "0", "1", "0", "1", "0", "1"],
     "nowhere.toml"),
    (["analyze", "--position", "0", "0", "1", "--eta", "-1"], "--eta"),
])
def test_cli_bad_geometry_or_box_exit_2(args, match, capsys):
    assert main_rc(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) >= 1 and match in err[-1]


@pytest.mark.slow
def test_cli_error_is_one_line_without_traceback():
    p = run("workspace", "--box", "0", "0.1", "0", "0.1", "nan", "1.1")
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "NaN" in p.stderr


def test_cli_reads_the_geometry_of_a_scenario_file(capsys):
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "my_hexapod.toml"
    assert cli.main(["analyze", "--geometry", str(path), "--position", "0", "0", "0.5",
                     "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["geometry"] == "lab hexapod" and out["within_stroke"] is True


def test_cli_analyze_bad_geometry_file_exit_2(tmp_path, capsys):
    bad = tmp_path / "g.toml"
    bad.write_text("name = 'x'\nbase_points = [[0, 0, 0]]\nplatform_points = [[0, 0, 0]]\n")
    assert main_rc(["analyze", "--geometry", str(bad), "--position", "0", "0", "1"]) == 2
    assert "base_points" in capsys.readouterr().err



def test_cli_analyze_flags_a_pose_below_the_base(capsys):
    # legs of valid length (the paper's platform has no stroke), but no pose of the machine
    assert cli.main(["analyze", "--position", "0", "0", "-1.05", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["within_stroke"] is True and out["above_base"] is False
    assert cli.main(["analyze", "--position", "0", "0", "-1.05"]) == 0
    assert "below the base" in capsys.readouterr().out
    assert cli.main(["analyze", "--position", "0", "0", "1.05", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["above_base"] is True
    assert A.reachability(Geometry.paper(), [[0, 0, 1.05], [0, 0, -1.05]])["above_base"].tolist() \
        == [True, False]


def test_payload_mass_is_bounded(capsys):
    g = Geometry.paper()
    with pytest.raises(ValueError, match="mass: .*MAX_MAGNITUDE"):
        A.gravity_leg_forces(g, g.home(), 1e300)
    assert np.all(np.isfinite(A.gravity_leg_forces(g, g.home(), 1e6)))
    assert cli.main(["analyze", "--position", "0", "0", "1.0", "--mass", "1e300"]) == 2
    assert "mass" in capsys.readouterr().err


def test_a_rig_in_millimetres_has_the_same_workspace_and_singularities():
    # every length tolerance is relative to the geometry's length unit
    g = Geometry.paper()
    mm = Geometry(1000 * g.base_points, 1000 * g.platform_points, home_height=1000.0)
    P = np.array([[0.0, 0.0, 1.0], [0.1, -0.05, 0.9], [0.0, 0.0, -1.0]])
    a, b = A.workspace(g, P), A.workspace(mm, 1000 * P)
    for key in ("reachable", "above_base", "in_stroke"):
        np.testing.assert_array_equal(a[key], b[key])
    np.testing.assert_allclose(A.indices(mm, 1000 * P, length=1000.0)["condition"],
                               a["condition"], rtol=1e-12)
    box = [0, 0, 0, 0, 0.6, 1.2, 0, 0, 0, 0, 0.0, 2.0]
    fm = A.singularities(FICHTER, box, n=7)
    fichter_mm = Geometry(1000 * FICHTER.base_points, 1000 * FICHTER.platform_points,
                          home_height=1000 * FICHTER.home_height)
    fmm = A.singularities(fichter_mm, [1000 * v if i < 6 else v for i, v in enumerate(box)],
                          n=7, tol=1e-5)
    assert len(fm) > 0 and len(fmm) > 0  # Fichter's rotation is singular at every height
    np.testing.assert_allclose(np.abs(fmm.angles[:, 2]), np.pi / 2, atol=1e-7)
